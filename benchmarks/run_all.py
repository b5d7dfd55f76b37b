"""Run every benchmark in one process and update its sections of docs/benchmarks.md.

    python benchmarks/run_all.py [--quick] [--out PATH]

Only the sections this script generates are rewritten, each between the markers
``<!-- run_all:begin NAME -->`` and ``<!-- run_all:end NAME -->``; everything else in the file
(hand-written sections, notes between the tables) is kept as it is. A section without markers
yet is found by its heading (the ``# Benchmarks`` header up to the first ``##``, or the
``## <title>`` heading up to the next heading of any level) and replaced and marked; a section found neither
way is appended at the end.

Each benchmark measures its peers in the same run (reach: IKPy, PyBullet; vision: moderngl,
PyBullet TinyRenderer, MuJoCo; memory: a naive per-object re-expression) and reports medians and
p99. ``--quick`` uses fewer targets/frames/sizes (for a smoke run, not for the table of record).
"""

from __future__ import annotations

import argparse
import datetime as _dt
import io
import json
import os
import platform
import re
import sys
from contextlib import redirect_stdout
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def _versions() -> dict:
    from importlib import metadata

    out = {"python": platform.python_version()}
    for dist in ("eyehand", "numpy", "numba", "moderngl", "pybullet", "mujoco", "ikpy", "viser", "ray"):
        try:
            out[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:  # a peer that is not installed is reported, not hidden
            out[dist] = "not installed"
    return out


def _cpu() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


BEGIN = "<!-- run_all:begin {} -->"
END = "<!-- run_all:end {} -->"


def _marked(name: str, text: str) -> str:
    return f"{BEGIN.format(name)}\n{text.rstrip()}\n{END.format(name)}\n"


def _block_end(text: str, pos: int) -> int:
    """Where the unmarked section whose heading line ends at ``pos`` ends: at the next heading
    of any level (``### ...`` notes written by hand under a generated table stay) or marker line,
    not counting lines inside fenced code blocks."""
    fence = False
    i = text.find("\n", pos)
    while i >= 0:
        j = text.find("\n", i + 1)
        line = text[i + 1 : j if j >= 0 else len(text)]
        if line.startswith("```"):
            fence = not fence
        elif not fence and (line.startswith("#") or line.startswith("<!-- run_all:")):
            # a blank line before the next heading belongs to the gap, not the section
            return i + 1
        i = j
    return len(text)


def merge_sections(old: str, sections: list[tuple[str, str]]) -> str:
    """``old`` (the file's text, possibly empty) with each ``(name, text)`` section put in place.

    A section between its markers is replaced; one without markers replaces the unmarked block
    with the same heading (its first line: ``# ...`` for the header, ``## ...`` otherwise),
    which runs to the next heading of any level or marker; otherwise it goes at the end (the header at
    the top). Text outside the sections is kept byte for byte.
    """
    out = old
    for name, text in sections:
        block = _marked(name, text)
        b, e = BEGIN.format(name), END.format(name)
        i = out.find(b)
        if i >= 0:
            j = out.find(e, i)
            if j < 0:
                raise ValueError(f"benchmarks file: {b!r} has no {e!r}")
            j += len(e)
            if out[j : j + 1] == "\n":
                j += 1
            out = out[:i] + block + out[j:]
            continue
        heading = text.lstrip().splitlines()[0] if text.strip() else ""
        m = None
        if heading:
            m = re.search(rf"^{re.escape(heading)}[ \t]*$", out, flags=re.MULTILINE)
        if m is not None and "<!-- run_all:begin" not in out[max(0, m.start() - 40) : m.start()]:
            stop = _block_end(out, m.end())
            out = out[: m.start()] + block + ("\n" if stop < len(out) else "") + out[stop:]
        elif name == "header":
            out = block + ("\n" + out if out else "")
        else:
            out = out.rstrip("\n") + ("\n\n" if out.strip() else "") + block
    return out


def update_file(path, sections: list[tuple[str, str]]) -> str:
    """Merge ``sections`` into the file at ``path`` (created if missing); returns the new text."""
    from eyehand.outputs.atomic import atomic_write_text

    p = Path(path)
    old = p.read_text() if p.is_file() else ""
    text = merge_sections(old, sections)
    atomic_write_text(p, text)
    return text


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--out", default=str(ROOT / "docs" / "benchmarks.md"))
    args = ap.parse_args(argv)
    from eyehand.bench import crowd, memory, reach, vision
    from eyehand.outputs.atomic import atomic_write_text  # the .json next to it

    sections = []
    results = {}
    plan = [
        ("reach", "Reach solve (issue 2)", reach, {"n_targets": 200 if args.quick else 1000}, reach.format_table),
        (
            "vision",
            "Vision: render + scan per agent frame (issue 3)",
            vision,
            {"n_frames": 50 if args.quick else 300},
            vision.format_table,
        ),
        ("memory", "Memory update cost (issue 4)", memory, {"repeats": 50 if args.quick else 300}, memory.table),
        (
            "crowd",
            "Crowd: bar-crowd in real time (issues 5 and 7)",
            crowd,
            {"sizes": (10, 30) if args.quick else (10, 100, 120, 200, 1000)},
            None,
        ),
    ]
    for name, title, mod, kw, fmt in plan:
        print(f"== {title}", flush=True)
        res = mod.run(**kw)
        results[mod.__name__.rsplit(".", 1)[1]] = res
        if fmt is None:
            buf = io.StringIO()
            with redirect_stdout(buf):
                mod.print_table(res)
            text = buf.getvalue()
        else:
            text = fmt(res)
        print(text, flush=True)
        sections.append((name, f"## {title}\n\n```\n{text.rstrip()}\n```\n"))
    long_file = ROOT / "docs" / "benchmarks-long.json"
    if long_file.is_file():
        lr = json.loads(long_file.read_text())
        sections.append(
            (
                "long",
                "## Long run: memory over 10 simulated minutes (issue 7)\n\n"
                "`python benchmarks/bench_crowd.py --long 10` (its latest result, kept in docs/benchmarks-long.json):\n\n"
                "| agents | simulated s | wall s | realtime factor | RSS start MB | RSS end MB | reaches done | reached |\n"
                "|---|---|---|---|---|---|---|---|\n"
                f"| {lr['agents']} | {lr['simulated_s']:.0f} | {lr['wall_s']:.0f} | {lr['realtime_factor']:.2f} | "
                f"{lr['rss_mb_start']:.1f} | {lr['rss_mb_end']:.1f} | {lr['requests_done']} | {lr['reached']} |\n\n"
                "RSS start is after the first 30 simulated seconds. The long run shared the machine with other jobs, so "
                "its realtime factor is lower than the crowd table's.\n",
            )
        )
    v = _versions()
    head = [
        "# Benchmarks",
        "",
        f"Generated by `python benchmarks/run_all.py{' --quick' if args.quick else ''}` on "
        f"{_dt.datetime.now(_dt.UTC).strftime('%Y-%m-%d %H:%M UTC')}.",
        "",
        f"Machine: {_cpu()}, {os.cpu_count()} cores, {platform.platform()}. The machine is shared and noisy:",
        "compare ratios measured in the same run, not absolute numbers across runs.",
        "",
        "Versions: " + ", ".join(f"{k} {val}" for k, val in v.items()),
        "",
    ]
    update_file(args.out, [("header", "\n".join(head))] + sections)
    atomic_write_text(Path(args.out).with_suffix(".json"), json.dumps(results, indent=1, default=float))
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
