"""Issue 18: nothing written outside --out, one run per folder, --force only on run folders, clean
commit failures, and signals that clean up (docs/robustness.md, "Output folders and signals")."""

from __future__ import annotations

import errno
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from eyehand.cli import main
from eyehand.util import atomic
from eyehand.util.atomic import MARKER, discard_out_folder, path_inside, prepare_out_folder, safe_file_name

HOSTILE = [
    "../X",
    "/abs/path/X",
    "..",
    ".",
    "a/../../X",
    "a\\..\\X",
    ".hidden",
    "\x1b[31mred",
    "tab\there",
    "nul\x00x",
    "x" * 65,
    "",
    " lead",
    "ünï",
    "al/ice",
    "C:\\X",
    "~/X",
    "a\nb",
    "\u202eevil",
]


def scenario_text(agent: str, obj: str = "glass") -> str:
    return f"""
[world]
duration = 0.3
[[objects]]
name = {json.dumps(obj)}
shape = "sphere"
radius = 0.05
position = [0.2, 0.5, 0.8]
[[agents]]
name = {json.dumps(agent)}
"""


def listing(*folders: Path) -> dict:
    return {str(f): sorted(p.name for p in f.iterdir()) for f in folders}


def test_hostile_agent_names_refused_and_nothing_written_outside_out(tmp_path, capsys):
    work = tmp_path / "work"
    work.mkdir()
    outside = [tmp_path, work, Path("/abs/path").parent if Path("/abs").exists() else tmp_path]
    before = listing(*outside)
    for k, name in enumerate(HOSTILE):
        f = work / f"s{k}.toml"
        f.write_text(scenario_text(name), encoding="utf-8")
        out = work / f"out{k}"
        assert main(["run", str(f), "--out", str(out), "--quiet"]) == 2, name
        err = capsys.readouterr().err
        assert "agent name" in err and "\x1b" not in err and "\u202e" not in err, (name, err)
        assert not out.exists()
        f.unlink()
    assert listing(*outside) == before
    assert not Path("/abs/path/X.bvh").exists()


def test_safe_file_names_and_path_inside(tmp_path):
    for name in HOSTILE:
        if name == "nul\x00x":
            continue
        fn = safe_file_name(name, ".bvh")
        p = path_inside(tmp_path, fn)
        assert p.parent == tmp_path and not fn.startswith(".") and "/" not in fn and "\\" not in fn, (name, fn)
        assert len(fn) <= 64 + 4
    assert safe_file_name("alice", ".bvh") == "alice.bvh" and safe_file_name("agent 3") == "agent 3"
    for bad in ("../x.bvh", "/etc/x", "..", "a/b"):
        with pytest.raises(ValueError, match="would leave the folder"):
            path_inside(tmp_path, bad)
    (tmp_path / "link").symlink_to("/tmp")
    with pytest.raises(ValueError, match="would leave the folder"):
        path_inside(tmp_path, "link")


def test_exports_map_names_bypassing_the_check_to_safe_files(tmp_path, monkeypatch):
    """Defence in depth: even if a hostile name got into a world, every export stays in its folder."""
    import eyehand.world.world as world_mod
    from eyehand import World
    from eyehand.outputs.export import write_run_outputs

    monkeypatch.setattr(world_mod, "check_name", lambda kind, v: v)
    w = World(seed=0)
    w.add_object("glass", "sphere", radius=0.05, position=(0.2, 0.5, 0.8))
    names = ["../X", "/abs/path/X", "a\\..\\Y", "..", "x" * 200]
    for i, n in enumerate(names):
        w.add_agent(n, position=(2.0 * i, 0.0))
    w.run(0.1)
    folder = tmp_path / "out"
    folder.mkdir()
    before = listing(tmp_path)
    written = write_run_outputs(w, folder)
    assert listing(tmp_path) == before
    for p in written:
        assert Path(os.path.realpath(p)).is_relative_to(folder.resolve()), p
    bvhs = sorted(p.name for p in folder.glob("*.bvh"))
    assert len(bvhs) == len(names) and all("/" not in b and not b.startswith(".") for b in bvhs), bvhs
    assert not Path("/abs/path/X.bvh").exists() and not (tmp_path / "X.bvh").exists()


# --- one run per folder -------------------------------------------------------------------------


def test_a_second_run_to_a_locked_folder_fails_with_rc_2(tmp_path, capsys):
    out = tmp_path / "out"
    dest, tmp = prepare_out_folder(str(out), False)  # a run in progress holds the lock
    try:
        assert (tmp_path / ".out.lock").is_file()
        assert main(["run", "bar-visible", "--out", str(out), "--no-exports", "--quiet"]) == 2
        err = capsys.readouterr().err
        assert "in use by another eyehand run" in err and str(out) in err
        assert main(["study", "crowd", "--trials", "1", "--out", str(out)]) == 2
        assert "in use by another eyehand run" in capsys.readouterr().err
    finally:
        discard_out_folder(tmp)
    assert sorted(p.name for p in tmp_path.iterdir()) == []  # lock file and temporary folder gone
    assert main(["run", "bar-visible", "--out", str(out), "--no-exports", "--quiet", "--duration", "0.1"]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_two_concurrent_cli_runs_one_wins_the_other_exits_2(tmp_path):
    out = tmp_path / "out"
    code = "import sys; from eyehand.cli import main; sys.exit(main(sys.argv[1:]))"
    args = ["run", "bar-visible", "--out", str(out), "--quiet", "--duration", "1"]
    procs = [
        subprocess.Popen([sys.executable, "-c", code, *args, "--seed", str(s)], stderr=subprocess.PIPE, text=True)
        for s in (1, 2)
    ]
    results = [(p.wait(timeout=300), p.stderr.read()) for p in procs]
    codes = sorted(rc for rc, _ in results)
    assert codes == [0, 2], results  # before the lock: both 0, the later one deleting the earlier's output
    loser = next(err for rc, err in results if rc == 2)
    assert "in use by another eyehand run" in loser or "is not empty" in loser, loser
    winner_seed = 1 if results[0][0] == 0 else 2
    assert json.loads((out / "summary.json").read_text())["seed"] == winner_seed
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


# --- --force ------------------------------------------------------------------------------------


def test_force_refuses_a_folder_that_is_not_a_run(tmp_path, capsys):
    proj = tmp_path / "proj"
    proj.mkdir()
    (proj / "my.toml").write_text(scenario_text("alice"))
    (proj / "notes.txt").write_text("keep me")
    assert main(["run", str(proj / "my.toml"), "--out", str(proj), "--force", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "not an eyehand run folder" in err and str(proj) in err
    assert sorted(p.name for p in proj.iterdir()) == ["my.toml", "notes.txt"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["proj"]
    # a run folder carries the marker, so it can be replaced
    out = tmp_path / "run"
    assert main(["run", str(proj / "my.toml"), "--out", str(out), "--quiet", "--no-exports"]) == 0
    assert (out / MARKER).is_file()
    assert (
        main(["run", str(proj / "my.toml"), "--out", str(out), "--quiet", "--no-exports", "--force", "--seed", "3"])
        == 0
    )
    assert json.loads((out / "summary.json").read_text())["seed"] == 3


# --- commit failures ----------------------------------------------------------------------------


def run_into(out, *extra) -> int:
    return main(["run", "bar-visible", "--out", str(out), "--quiet", "--no-exports", "--duration", "0.1", *extra])


def test_commit_failures_rc_2_old_folder_intact(tmp_path, monkeypatch, capsys):
    out = tmp_path / "out"
    assert run_into(out, "--seed", "1") == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    cases = {
        errno.ENOSPC: "No space left on device",
        errno.EBUSY: "Device or resource busy",
        errno.EXDEV: "Invalid cross-device link",
    }
    for code, text in cases.items():

        def failing(a, b, code=code):
            raise OSError(code, os.strerror(code))

        monkeypatch.setattr(atomic, "_rename", failing)
        assert run_into(out, "--force", "--seed", "2") == 2
        err = capsys.readouterr().err
        assert str(out) in err and text in err and "Traceback" not in err, err
        assert {p.name: p.read_bytes() for p in out.iterdir()} == before
        assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]  # no .tmp-, .old- or .lock left
        monkeypatch.undo()

    # a full disk while the outputs are written
    def full(path):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(atomic, "_fsync_file", full)
    assert run_into(out, "--force", "--seed", "2") == 2
    err = capsys.readouterr().err
    assert "No space left on device" in err and str(out) in err
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_mount_point_and_dangling_symlink_refused(tmp_path, monkeypatch, capsys):
    mnt = tmp_path / "mnt"
    mnt.mkdir()
    real_ismount = os.path.ismount
    monkeypatch.setattr(os.path, "ismount", lambda p: Path(p) == mnt or real_ismount(p))
    assert run_into(mnt) == 2
    assert "is a mount point" in capsys.readouterr().err
    monkeypatch.undo()
    link = tmp_path / "dangling"
    link.symlink_to(tmp_path / "nowhere" / "x")
    assert run_into(link) == 2
    err = capsys.readouterr().err
    assert "dangling symlink" in err and str(link) in err
    assert link.is_symlink() and os.readlink(link) == str(tmp_path / "nowhere" / "x")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["dangling", "mnt"]


def test_symlink_to_another_file_system_is_followed_and_left_alone(tmp_path):
    shm = Path("/dev/shm")
    if not shm.is_dir() or os.stat(shm).st_dev == os.stat(tmp_path).st_dev:
        pytest.skip("needs /dev/shm on another file system")
    target_parent = Path(os.path.realpath(shm)) / f"eyehand-test-{os.getpid()}"
    target_parent.mkdir()
    try:
        target = target_parent / "real"
        target.mkdir()  # (a link to nothing is refused: test_mount_point_and_dangling_symlink_refused)
        link = tmp_path / "out"
        link.symlink_to(target)
        assert run_into(link, "--seed", "1") == 0  # the empty target is replaced by the run
        assert link.is_symlink() and os.readlink(link) == str(target)
        assert json.loads((target / "summary.json").read_text())["seed"] == 1
        assert run_into(link, "--force", "--seed", "2") == 0  # replaced through the link, across file systems
        assert link.is_symlink() and os.readlink(link) == str(target)
        assert json.loads((target / "summary.json").read_text())["seed"] == 2
        assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]
        assert sorted(p.name for p in target_parent.iterdir()) == ["real"]
    finally:
        import shutil

        shutil.rmtree(target_parent, ignore_errors=True)


def test_a_250_character_folder_name_works(tmp_path):
    out = tmp_path / ("r" * 250)
    assert run_into(out) == 0 and (out / "summary.json").is_file()
    assert run_into(out, "--force", "--seed", "4") == 0
    assert json.loads((out / "summary.json").read_text())["seed"] == 4
    assert sorted(p.name for p in tmp_path.iterdir()) == [out.name]


# --- signals ------------------------------------------------------------------------------------


def _swallow_a_sigint(then):
    """A stand-in for ``build_world`` that signals itself and swallows the interrupt, as trimesh
    does around an import (``except BaseException``), then calls ``then(*args, **kw)``."""

    def swallowing(*a, **kw):
        try:
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.5)
        except BaseException:  # noqa: BLE001 - what trimesh does
            pass
        return then(*a, **kw)

    return swallowing


def test_a_signal_swallowed_during_the_imports_still_stops_the_run(tmp_path, monkeypatch, capsys):
    """trimesh wraps an import in ``except BaseException``: the signal is remembered and re-raised."""
    import eyehand.scenarios as scen

    monkeypatch.setattr(scen, "build_world", _swallow_a_sigint(scen.build_world))
    # the handler before the run (default_int_handler; SIG_IGN in a job started with `&` by a shell
    # without job control): the CLI must put it back
    before = signal.getsignal(signal.SIGINT)
    out = tmp_path / "out"
    assert main(["run", "bar-visible", "--out", str(out), "--quiet"]) == 130
    assert "interrupted by SIGINT" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == []
    assert signal.getsignal(signal.SIGINT) is before  # restored


def _eyehand(*args):
    code = "import sys; from eyehand.cli import main; sys.exit(main(sys.argv[1:]))"
    return subprocess.Popen(
        [sys.executable, "-c", code, *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGHUP, signal.SIGINT])
def test_run_signalled_mid_run_cleans_up_and_exits_128_plus_signum(tmp_path, sig):
    out = tmp_path / "out"
    p = _eyehand("run", "bar-crowd", "--agents", "5", "--quiet", "--out", str(out))
    deadline = time.monotonic() + 200
    while time.monotonic() < deadline and p.poll() is None:
        if any(q.name.startswith(".out.tmp-") for q in tmp_path.iterdir()):
            break
        time.sleep(0.01)
    assert p.poll() is None, "the run ended before the signal"
    time.sleep(0.3)
    p.send_signal(sig)
    _, err = p.communicate(timeout=60)
    assert p.returncode == 128 + sig, err
    assert f"interrupted by {signal.Signals(sig).name}" in err and "Traceback" not in err
    assert sorted(q.name for q in tmp_path.iterdir()) == []  # no DIR, no .out.tmp-*, no .out.lock


def test_a_swallowed_signal_that_comes_back_as_another_error_still_stops_the_run(tmp_path, monkeypatch, capsys):
    """trimesh keeps a placeholder for an import a signal interrupted, and a later import of its
    fails on it (``TypeError: unsupported operand type(s) for |: 'ExceptionWrapper' and
    'NoneType'``): an error while a signal is pending is that signal, exit 128 + signum."""
    import eyehand.scenarios as scen

    def placeholder_fails(*a, **kw):
        raise TypeError("unsupported operand type(s) for |: 'ExceptionWrapper' and 'NoneType'")

    monkeypatch.setattr(scen, "build_world", _swallow_a_sigint(placeholder_fails))
    out = tmp_path / "out"
    assert main(["run", "bar-visible", "--out", str(out), "--quiet"]) == 130
    err = capsys.readouterr().err
    assert "interrupted by SIGINT" in err and "Traceback" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == []


def test_an_error_without_a_signal_is_not_taken_for_one(tmp_path, monkeypatch):
    import eyehand.scenarios as scen

    def failing(*a, **kw):
        raise TypeError("a genuine bug")

    monkeypatch.setattr(scen, "build_world", failing)
    with pytest.raises(TypeError, match="a genuine bug"):
        main(["run", "bar-visible", "--out", str(tmp_path / "out"), "--quiet"])


def test_sigint_in_the_first_second_is_not_swallowed(tmp_path):
    for k, delay in enumerate((0.4, 0.8, 1.2)):
        out = tmp_path / f"out{k}"
        p = _eyehand("run", "bar-remembered", "--quiet", "--out", str(out))
        time.sleep(delay)
        p.send_signal(signal.SIGINT)
        _, err = p.communicate(timeout=120)
        # 130 from eyehand's handler; -SIGINT if the signal came before main() (Python's own exit)
        assert p.returncode in (130, -signal.SIGINT), (delay, p.returncode, err)
        assert not out.exists()
    assert sorted(q.name for q in tmp_path.iterdir()) == []


def _descendants(pid: int) -> set[int]:
    kids: dict[int, list[int]] = {}
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                ppid = int((d / "stat").read_text().rsplit(")", 1)[1].split()[1])
            except (OSError, IndexError, ValueError):
                continue
            kids.setdefault(ppid, []).append(int(d.name))
    out, todo = set(), [pid]
    while todo:
        for c in kids.get(todo.pop(), []):
            if c not in out:
                out.add(c)
                todo.append(c)
    return out


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


@pytest.mark.long
@pytest.mark.skipif(not Path("/proc").is_dir(), reason="reads /proc")
@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM])
def test_study_workers_die_with_their_driver(tmp_path, sig):
    p = _eyehand("study", "pointing", "--trials", "50", "--workers", "2", "--out", str(tmp_path / "out"))
    deadline = time.monotonic() + 120
    kids: set[int] = set()
    while time.monotonic() < deadline:
        kids = _descendants(p.pid)
        if len(kids) >= 3:  # the forkserver (or resource tracker) and two workers
            break
        time.sleep(0.2)
    assert len(kids) >= 3, kids
    time.sleep(1.0)
    kids = _descendants(p.pid)
    p.send_signal(sig)
    p.communicate(timeout=60)
    if sig == signal.SIGTERM:
        assert p.returncode == 128 + sig
    deadline = time.monotonic() + 15
    while time.monotonic() < deadline and any(_alive(k) for k in kids):
        time.sleep(0.2)
    assert not [k for k in kids if _alive(k)], "orphan processes outlived the study driver"
    if sig == signal.SIGTERM:  # cleaned up; a SIGKILL leaves the hidden temporary folder and lock file
        assert sorted(q.name for q in tmp_path.iterdir()) == []


def test_a_hung_trial_times_out_and_is_retried_once(tmp_path):
    from eyehand.study import run_study

    faults = {"hang_once_seeds": [1], "marker_dir": str(tmp_path)}
    t0 = time.perf_counter()
    res = run_study(
        "pointing",
        trials=3,
        options={"postures": ("seated",), "repeats": 2},
        executor="local",
        workers=2,
        faults=faults,
        trial_timeout_s=8.0,
    )
    wall = time.perf_counter() - t0
    assert res.summary["failed_trials"] == []
    retried = res.summary["retried_trials"]
    assert [r["seed"] for r in retried] == [1] and "timed out after 8 s" in retried[0]["first_error"], retried
    assert res.summary["n_succeeded"] == res.summary["n_trials"]
    assert wall < 200
    with pytest.raises(ValueError, match="trial_timeout_s"):
        run_study("pointing", trials=1, trial_timeout_s=0)
