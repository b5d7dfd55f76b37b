"""benchmarks/run_all.py rewrites only its own marked sections of docs/benchmarks.md."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def run_all():
    spec = importlib.util.spec_from_file_location("run_all", ROOT / "benchmarks" / "run_all.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _sections(tag: str):
    return [
        ("header", f"# Benchmarks\n\nGenerated {tag}.\n"),
        ("reach", f"## Reach solve (issue 2)\n\n```\nreach table {tag}\n```\n"),
        ("vision", f"## Vision: render + scan per agent frame (issue 3)\n\n```\nvision table {tag}\n```\n"),
        (
            "crowd",
            f"## Crowd: bar-crowd in real time (issues 5 and 7)\n\n```\ncrowd table {tag}\n# not a heading\n```\n",
        ),
        ("new", f"## A section the file does not have yet\n\n{tag}\n"),
    ]


def test_the_real_file_keeps_its_hand_written_sections(run_all, tmp_path):
    """On a copy of docs/benchmarks.md (no markers yet): the generated sections are replaced and
    marked, every hand-written section and note is kept, and a second run changes only the tables."""
    src = (ROOT / "docs" / "benchmarks.md").read_text()
    path = tmp_path / "benchmarks.md"
    path.write_text(src)
    hand = [
        line
        for line in src.splitlines()
        if line.startswith("#") and not line.startswith(("# Benchmarks", "## Reach", "## Vision", "## Crowd"))
    ]
    assert len(hand) >= 3  # the file does have hand-written sections (### Issue 17 ..., ## Arm planning ...)
    one = run_all.update_file(path, _sections("TAGONE"))
    for line in hand:
        assert one.count(line) == src.count(line), line
    for name, text in _sections("TAGONE"):
        assert one.count(f"<!-- run_all:begin {name} -->\n{text.rstrip()}\n<!-- run_all:end {name} -->") == 1
    assert "reach table TAGONE" in one and "vision table TAGONE" in one and "crowd table TAGONE" in one
    # the old generated tables are gone, the hand-written text between sections is kept
    assert "backend     median ms" not in one
    before_crowd_notes = src.index("### Issue 17")
    assert src[before_crowd_notes : src.index("## Arm planning")] in one
    assert one.startswith("<!-- run_all:begin header -->\n# Benchmarks")
    two = run_all.update_file(path, _sections("TAGTWO"))
    assert two == one.replace("TAGONE", "TAGTWO")
    assert path.read_text() == two


def test_merge_into_an_empty_file_and_bad_markers(run_all):
    text = run_all.merge_sections("", _sections("x"))
    assert text.startswith("<!-- run_all:begin header -->")
    assert text.index("reach table x") < text.index("vision table x") < text.index("crowd table x")
    assert run_all.merge_sections(text, _sections("x")) == text  # idempotent
    with pytest.raises(ValueError, match="run_all:end reach"):
        run_all.merge_sections("<!-- run_all:begin reach -->\nold\n", _sections("y"))
