"""``eyehand run``: a scenario headless, its timeline, and its output folder.

The output folder is written whole or not at all: everything goes into a temporary sibling folder
which is renamed to ``--out`` at the end. An existing non-empty ``--out`` is refused unless
``force=True``, which replaces it whole (the old folder is removed only after the new one is
complete).
"""
from __future__ import annotations

import json
import os
import shutil
import tempfile
from pathlib import Path


class RunError(RuntimeError):
    pass


def _prepare_out(out: str | None, force: bool) -> tuple[Path | None, Path | None]:
    if out is None:
        return None, None
    dest = Path(out)
    if dest.exists() and not dest.is_dir():
        raise RunError(f"--out {str(dest)!r} exists and is not a folder")
    if dest.is_dir() and any(dest.iterdir()) and not force:
        raise RunError(f"--out {str(dest)!r} is not empty; pass --force to replace it whole")
    parent = dest.resolve().parent
    if not parent.is_dir():
        raise RunError(f"the parent folder of --out {str(dest)!r} does not exist")
    if not os.access(parent, os.W_OK):
        raise RunError(f"cannot write into {str(parent)!r} (for --out {str(dest)!r})")
    tmp = Path(tempfile.mkdtemp(prefix=f".{dest.name}.tmp-", dir=parent))
    os.chmod(tmp, 0o755)  # mkdtemp makes it private; the result is an ordinary folder
    return dest, tmp


def _commit_out(dest: Path, tmp: Path) -> None:
    if dest.exists():
        old = dest.with_name(f".{dest.name}.old-{os.getpid()}")
        os.replace(dest, old)
        os.replace(tmp, dest)
        shutil.rmtree(old, ignore_errors=True)
    else:
        os.replace(tmp, dest)


def timeline_lines(world) -> list[str]:
    """A readable timeline: time, agent, event or phase, sorted by time."""
    rows = []
    for a in world.agents.values():
        for r in a.requests:
            for t, ph in r.timeline:
                rows.append((t, a.name, f"reach {r.target}: {ph.value}"))
            if r.status is not None:
                err = "" if r.final_error is None else f" (hand-to-grasp {100 * r.final_error:.1f} cm)"
                rows.append((r.ended_at, a.name, f"reach {r.target}: {r.status.value}{err}"))
        for t, kind, name in a.events:
            if name is not None and "/" in name:
                continue  # body segments: too many lines; they are in summary.json
            rows.append((t, a.name, f"memory {kind}: {name}"))
    rows.sort(key=lambda r: (r[0], r[1]))
    return [f"{t:8.3f} s  {agent:10s} {what}" for t, agent, what in rows]


def check_expectations(data: dict, world) -> list[str]:
    failures = []
    for agent, exp in data.get("expect", {}).items():
        a = world.agents.get(agent)
        if a is None or not a.requests:
            failures.append(f"{agent}: no reach request")
            continue
        r = a.requests[-1]
        if "status" in exp and (r.status is None or r.status.value != exp["status"]):
            failures.append(f"{agent}: status {None if r.status is None else r.status.value!r}, expected {exp['status']!r}")
        if "phases" in exp and r.phases() != list(exp["phases"]):
            failures.append(f"{agent}: phases {r.phases()}, expected {list(exp['phases'])}")
    return failures


def run_scenario(scenario: str, *, out: str | None = None, renderer: str | None = None, seed: int | None = None,
                 agents: int | None = None, duration: float | None = None, force: bool = False,
                 exports: bool = True, echo=print) -> dict:
    """Run a scenario; returns the summary dict (also written to ``out/summary.json``)."""
    from .scenarios import build_world, load
    from .scenarios import duration as scenario_duration

    data = load(scenario, agents=agents, seed=seed or 0)
    dest, tmp = _prepare_out(out, force)  # refuse bad folders before any work
    try:
        world = build_world(data, seed=seed, renderer=renderer, record=bool(out) and exports)
        T = scenario_duration(data) if duration is None else float(duration)
        if T < 0:
            raise ValueError(f"duration must not be negative, got {duration!r}")
        world.run(T)
        summary = world.summary()
        summary["scenario"] = data.get("name", scenario)
        summary["renderer"] = world._vision.kind
        summary["check_failures"] = check_expectations(data, world)
        if echo is not None:
            for line in timeline_lines(world):
                echo(line)
        if tmp is not None:
            (tmp / "summary.json").write_text(json.dumps(summary, indent=1, sort_keys=True), encoding="utf-8")
            if exports:
                from .outputs.export import write_run_outputs

                write_run_outputs(world, tmp)
            _commit_out(dest, tmp)
            if echo is not None:
                echo(f"wrote {dest}")
        return summary
    except BaseException:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)
        raise
