"""Scenarios are data: built-in ones by name, or a TOML file a user writes.

Schema (every key is checked; an unknown or misspelt key is an error naming the key and line):

```toml
description = "..." # optional: one line, shown by `eyehand list` and `eyehand run`
[world]            # dt (s, default 1/60), duration (s), seed (int, default 0)
[[objects]]        # name, shape (box|sphere|cylinder|capsule|mesh), position [x,y,z] m,
                   # the shape's size: extents | radius | radius+height | p0+p1+radius | path
                   # (a mesh file; relative to the scenario file's folder), scale (mesh: one
                   # factor or [sx,sy,sz]), one orientation: heading_deg | quaternion [w,x,y,z] |
                   # rpy_deg [roll,pitch,yaw] (extrinsic x, y, z), colour "#rrggbb" | [r,g,b] 0..1
[[agents]]         # name, height (m), posture (seated|standing), position [x,y], heading_deg,
                   # hand (right|left), memory (iconic|layered), attention (passive|normal|active),
                   # gaze_deg [azimuth, elevation] (initial line of sight, chest frame),
                   # upper_arm, forearm (m; default Winter's 0.186 H and 0.146 H),
                   # vision (on|off: off is blindfolded from the start)
                   # task [object names] (kept in long-term memory from the first sight)
[[events]]         # see eyehand.world.script: at | when (+delay), do, and the action's keys
[expect.AGENT]     # optional: status, phases (the expected outcome, for checks)
```

``bar-crowd`` is generated (``crowd_scenario(n_agents, seed)``), the rest are TOML files in
``scenarios/builtin``.
"""

from __future__ import annotations

import math
import re
import tomllib
from importlib import resources
from pathlib import Path

from ..validate import WORLD_LIMIT_M, check_name
from ..world.script import check_entry

TOP_KEYS = {"description", "world", "objects", "agents", "events", "expect"}
WORLD_KEYS = {"dt", "duration", "seed"}
OBJECT_KEYS = {
    "name",
    "shape",
    "position",
    "heading_deg",
    "quaternion",
    "rpy_deg",
    "extents",
    "radius",
    "height",
    "p0",
    "p1",
    "path",
    "scale",
    "colour",
}
ORIENTATION_KEYS = ("heading_deg", "quaternion", "rpy_deg")
AGENT_KEYS = {
    "name",
    "height",
    "posture",
    "position",
    "heading_deg",
    "hand",
    "memory",
    "attention",
    "gaze_deg",
    "upper_arm",
    "forearm",
    "vision",
    "task",
}
EXPECT_KEYS = {"status", "phases"}
SHAPES = ("box", "sphere", "cylinder", "capsule", "mesh")
AGENT_CHOICES = {
    "posture": ("seated", "standing"),
    "hand": ("right", "left"),
    "memory": ("layered", "iconic"),
    "attention": ("passive", "normal", "active"),
    "vision": ("on", "off"),  # off: blindfolded from the start (docs/touch.md); script: do = "vision"
}
GENERATED = ("bar-crowd",)
# Documented limits (docs/robustness.md): beyond them a run overflows or exhausts memory.
MAX_DURATION_S = 1e9  # s: 30 years; duration / dt is the tick count, which must stay a finite number
MIN_DT, MAX_DT = 1e-6, 1.0  # s: the attention scheduler counts frames per second; 1 s already blurs a reach
MAX_AGENTS = 10_000  # bar-crowd --agents: each agent renders its own view; a billion is a MemoryError
MAX_TOML_BYTES = 10_000_000  # a scenario is a page of text, not a data dump


class ScenarioError(ValueError):
    """A scenario that cannot be loaded; the message names the key (and line, for files)."""


def builtin_names() -> list[str]:
    files = resources.files("eyehand.scenarios").joinpath("builtin")
    names = sorted(p.name[:-5] for p in files.iterdir() if p.name.endswith(".toml"))
    return names + list(GENERATED)


class _Span(str):
    """The scenario text, remembering the part of it that holds one table (``[world]``, the n-th
    ``[[objects]]``): ``_line_of`` looks for a key there first, so a line number points at the
    offending occurrence of a key, not its first one in the file."""

    start: int
    end: int

    def __new__(cls, text: str, start: int = 0, end: int | None = None):
        obj = super().__new__(cls, text)
        obj.start, obj.end = start, len(text) if end is None else end
        return obj


_HEADER = re.compile(r"^[ \t]*\[", re.M)


def _section(text: str, header: str, index: int | None = None) -> str:
    """``text`` as a ``_Span`` of the table ``[header]`` or of the ``index``-th (0-based) ``[[header]]``;
    the whole text when it is not found (an inline table, a dict from Python)."""
    if not text:
        return text
    h = re.escape(header).replace(r"\.", r"\s*\.\s*")
    if index is None:
        pat = re.compile(rf"^[ \t]*\[[ \t]*{h}[ \t]*\][ \t]*(#.*)?$", re.M)
        heads = list(pat.finditer(text))[:1]
        i = 0
    else:
        pat = re.compile(rf"^[ \t]*\[\[[ \t]*{h}[ \t]*\]\][ \t]*(#.*)?$", re.M)
        heads = list(pat.finditer(text))
        i = index
    if i >= len(heads):
        return text
    start = heads[i].end()
    nxt = _HEADER.search(text, start)
    return _Span(str(text), start, nxt.start() if nxt else len(text))


def _line_of(text: str, key: str) -> str:
    if not text:
        return ""
    pat = re.compile(rf"^\s*{re.escape(key)}\s*=|^\s*\[+\s*{re.escape(key)}\s*\]+|[{{,]\s*{re.escape(key)}\s*=", re.M)
    m = None
    if isinstance(text, _Span):
        m = pat.search(text, text.start, text.end)
    if m is None:
        m = pat.search(text)
    return f" (line {text.count(chr(10), 0, m.start()) + 1})" if m else ""


def _check_keys(table: dict, allowed: set, where: str, text: str) -> None:
    for k in table:
        if k not in allowed:
            raise ScenarioError(f"{where}: unknown key {k!r}{_line_of(text, k)}; allowed: {', '.join(sorted(allowed))}")


def _finite(v) -> bool:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        return False
    try:
        return math.isfinite(v)
    except OverflowError:  # an int beyond float range (Python callers; TOML ints are 64-bit)
        return False


def _num(v, where, key, text, positive=False, nonneg=False):
    if not _finite(v):
        raise ScenarioError(f"{where}: {key} = {v!r}{_line_of(text, key)} must be a finite number")
    if positive and v <= 0:
        raise ScenarioError(f"{where}: {key} = {v!r}{_line_of(text, key)} must be positive")
    if nonneg and v < 0:
        raise ScenarioError(f"{where}: {key} = {v!r}{_line_of(text, key)} must not be negative")
    return float(v)


def _vec(v, n, where, key, text, limit=None):
    if not isinstance(v, (list, tuple)) or len(v) != n or not all(map(_finite, v)):
        raise ScenarioError(f"{where}: {key} = {v!r}{_line_of(text, key)} must be {n} finite numbers")
    if limit is not None and any(abs(x) > limit for x in v):
        raise ScenarioError(
            f"{where}: {key} = {v!r}{_line_of(text, key)} must lie within {limit:g} m of the "
            f"origin on every axis (the world size limit)"
        )


def _name(v, where, kind, text):
    try:
        check_name(kind, v)
    except ValueError as exc:
        raise ScenarioError(f"{where}: {exc}{_line_of(text, 'name')}") from None


def _str(v, where, key, text, choices=None):
    if not isinstance(v, str) or not v or (choices is not None and v not in choices):
        allowed = f" ({' | '.join(choices)})" if choices else ""
        raise ScenarioError(f"{where}: {key} = {v!r}{_line_of(text, key)} must be a non-empty string{allowed}")


def _tables(data, key, source, text) -> list:
    v = data.get(key, [])
    if not isinstance(v, list) or not all(isinstance(t, dict) for t in v):
        raise ScenarioError(f"{source}: {key} = {v!r}{_line_of(text, key)} must be an array of tables ([[{key}]])")
    return v


def _segment_names() -> frozenset:
    """The body segments of every agent (``alice/head``), the same at any height."""
    global _SEGMENTS
    if _SEGMENTS is None:
        from ..body import build_humanoid

        _SEGMENTS = frozenset(c.segment for c in build_humanoid(1.75).capsules)
    return _SEGMENTS


_SEGMENTS: frozenset | None = None


def _check_names(data: dict, text: str, source: str) -> None:
    """Object and agent names: unique, and no object named like an agent (a look target must say
    one thing); an ``add`` event names a new object (one name, one object per run)."""
    objects: dict[str, str] = {}
    for i, o in enumerate(data.get("objects", [])):
        where = f"{source} [[objects]] #{i + 1}"
        if o["name"] in objects:
            raise ScenarioError(
                f"{where}: name = {o['name']!r}{_line_of(_section(text, 'objects', i), 'name')} is "
                f"already the name of {objects[o['name']]}"
            )
        objects[o["name"]] = where
    agents: dict[str, str] = {}
    for i, a in enumerate(data.get("agents", [])):
        where = f"{source} [[agents]] #{i + 1}"
        at = _section(text, "agents", i)
        if a["name"] in agents:
            raise ScenarioError(
                f"{where}: name = {a['name']!r}{_line_of(at, 'name')} is already the name of {agents[a['name']]}"
            )
        if a["name"] in objects:
            raise ScenarioError(
                f"{where}: agent name = {a['name']!r}{_line_of(at, 'name')} is also the name of "
                f"{objects[a['name']]}: a look target {a['name']!r} would be ambiguous"
            )
        agents[a["name"]] = where
    for i, e in enumerate(data.get("events", [])):
        if e["do"] != "add":
            continue
        where = f"{source} [[events]] #{i + 1}"
        et = _section(text, "events", i)
        name = e["object"]
        try:
            check_name("object", name)
        except ValueError as exc:
            raise ScenarioError(f"{where}: {exc}{_line_of(et, 'object')}") from None
        other = objects.get(name) or agents.get(name)
        if other is not None:
            raise ScenarioError(
                f"{where}: add object = {name!r}{_line_of(et, 'object')} is already the name of "
                f"{other}; an added object needs a new name"
            )
        objects[name] = where


def _task(v, objects: set, where: str, text: str) -> None:
    """An agent's ``task``: a list of names of the scenario's objects."""
    if not isinstance(v, list) or not all(isinstance(x, str) and x for x in v):
        raise ScenarioError(f"{where}: task = {v!r}{_line_of(text, 'task')} must be a list of object names")
    for x in v:
        if x not in objects:
            raise ScenarioError(
                f"{where}: unknown object {x!r} in task{_line_of(text, 'task')}; known: {', '.join(sorted(objects)) or '(none)'}"
            )


def _check_references(data: dict, text: str, source: str) -> None:
    """Names used by events must exist, so that a typo fails now and not when the event fires."""
    from ..attention.levels import AttentionLevel
    from ..behaviour.phases import Phase

    events = data.get("events", [])
    objects = {o["name"] for o in data.get("objects", [])} | {e["object"] for e in events if e["do"] == "add"}
    agents = {a["name"] for a in data.get("agents", [])}
    known = {
        "agent": (agents, "agent"),
        "object": (objects, "object"),
        "target": (objects, "object"),
        "hand": ({"right", "left"}, "hand"),
        "level": ({lv.value for lv in AttentionLevel}, "attention level"),
        "source": (objects | agents, "object or agent"),
        "place": (objects, "object"),
    }
    for i, e in enumerate(events):
        where = f"{source} [[events]] #{i + 1}"
        et = _section(text, "events", i)
        for key, (names, what) in known.items():
            if key == "object" and e["do"] == "add":
                continue
            look = key == "target" and e["do"] == "look"  # an agent, or one of its segments, too
            allowed = set(names) | agents if look else set(names)
            if key not in e or not isinstance(e[key], str) or e[key] in allowed:
                continue
            agent, sep, segment = e[key].partition("/")
            if look and sep and agent in agents:
                if segment in _segment_names():
                    continue
                raise ScenarioError(
                    f"{where}: unknown body segment {segment!r} in look target = {e[key]!r}"
                    f"{_line_of(et, key)}; an agent's segments: {', '.join(sorted(_segment_names()))}"
                )
            raise ScenarioError(
                f"{where}: unknown {what} {key} = {e[key]!r}{_line_of(et, key)}; "
                f"known: {', '.join(sorted(allowed)) or '(none)'}"
            )
        if "when" in e:
            ((kind, arg),) = e["when"].items()
            agent = arg[0] if kind == "phase" else arg
            if agent not in agents:
                raise ScenarioError(
                    f"{where}: unknown agent {agent!r} in when = {e['when']!r}{_line_of(et, 'when')}; "
                    f"known: {', '.join(sorted(agents)) or '(none)'}"
                )
            if kind == "phase" and arg[1] not in {ph.value for ph in Phase}:
                raise ScenarioError(
                    f"{where}: unknown phase {arg[1]!r} in when = {e['when']!r}{_line_of(et, 'when')}; "
                    f"known: {', '.join(ph.value for ph in Phase)}"
                )


def _check_placement(o: dict, where: str, text: str) -> None:
    """Orientation, scale, colour and mesh path of one [[objects]] table."""
    from ..scene.placement import check_colour, check_scale, rotation_from

    given = [k for k in ORIENTATION_KEYS if k in o]
    if len(given) > 1:
        raise ScenarioError(
            f"{where}: give one orientation, not {' and '.join(given)}"
            f"{_line_of(text, given[1])}: " + ", ".join(f"{k} = {o[k]!r}" for k in given)
        )
    if "heading_deg" in o:
        _num(o["heading_deg"], where, "heading_deg", text)
    for k in ("quaternion", "rpy_deg"):
        if k in o:
            try:
                rotation_from(**{k: o[k]})
            except ValueError as exc:
                raise ScenarioError(f"{where}: {exc}{_line_of(text, k)}") from None
    if "scale" in o:
        if o["shape"] != "mesh":
            raise ScenarioError(
                f"{where}: scale = {o['scale']!r}{_line_of(text, 'scale')} applies to shape = 'mesh' "
                f"only; give a {o['shape']}'s size directly"
            )
        try:
            check_scale(o["scale"])
        except ValueError as exc:
            raise ScenarioError(f"{where}: scale = {o['scale']!r}{_line_of(text, 'scale')}: {exc}") from None
    if "colour" in o:
        try:
            check_colour(o["colour"])
        except ValueError as exc:
            raise ScenarioError(f"{where}: {exc}{_line_of(text, 'colour')}") from None
    if "path" in o:
        _str(o["path"], where, "path", text)
    elif o["shape"] == "mesh":
        raise ScenarioError(f"{where}: missing key 'path' (the mesh file) for shape = 'mesh'")


def _resolve_mesh_paths(data: dict, folder: Path, text: str, source: str) -> None:
    """Relative mesh paths are taken from the scenario file's folder (not the current directory),
    so a scenario and its meshes can move together; every file must exist now."""
    tables = [(f"{source} [[objects]] #{i + 1}", o) for i, o in enumerate(data.get("objects", []))]
    tables += [
        (f"{source} [[events]] #{i + 1}", e) for i, e in enumerate(data.get("events", [])) if e.get("do") == "add"
    ]
    for where, t in tables:
        if "path" not in t:
            continue
        given = Path(t["path"]).expanduser()
        resolved = (given if given.is_absolute() else folder / given).resolve()
        if not resolved.is_file():
            raise ScenarioError(
                f"{where}: path = {t['path']!r}{_line_of(text, 'path')}: mesh file {str(resolved)!r} "
                f"does not exist (a relative path is taken from the scenario file's folder)"
            )
        t["path"] = str(resolved)


def validate(data: dict, text: str = "", source: str = "scenario") -> dict:
    """Check a scenario dict (as parsed from TOML); returns it. Raises ScenarioError."""
    if not isinstance(data, dict):
        raise ScenarioError(f"{source}: a scenario must be a table, got {data!r}")
    _check_keys(data, TOP_KEYS, source, text)
    if "description" in data:
        _str(data["description"], source, "description", text)
    for key in ("world", "expect"):
        if not isinstance(data.get(key, {}), dict):
            raise ScenarioError(f"{source}: {key} = {data[key]!r}{_line_of(text, key)} must be a table ([{key}])")
    for key in ("objects", "agents", "events"):
        _tables(data, key, source, text)
    w = data.get("world", {})
    wt = _section(text, "world")
    _check_keys(w, WORLD_KEYS, f"{source} [world]", wt)
    if "dt" in w:
        dt = _num(w["dt"], f"{source} [world]", "dt", wt, positive=True)
        if not MIN_DT <= dt <= MAX_DT:
            raise ScenarioError(
                f"{source} [world]: dt = {w['dt']!r}{_line_of(wt, 'dt')} must be in {MIN_DT:g}..{MAX_DT:g} s"
            )
    if "duration" in w:
        d = _num(w["duration"], f"{source} [world]", "duration", wt, nonneg=True)
        if d > MAX_DURATION_S:
            raise ScenarioError(
                f"{source} [world]: duration = {w['duration']!r}{_line_of(wt, 'duration')} must be "
                f"at most {MAX_DURATION_S:g} s"
            )
    if "seed" in w and (isinstance(w["seed"], bool) or not isinstance(w["seed"], int) or w["seed"] < 0):
        raise ScenarioError(
            f"{source} [world]: seed = {w['seed']!r}{_line_of(wt, 'seed')} must be a non-negative integer"
        )
    for i, o in enumerate(data.get("objects", [])):
        where = f"{source} [[objects]] #{i + 1}"
        text_all, text = text, _section(text, "objects", i)  # line numbers from this table
        _check_keys(o, OBJECT_KEYS, where, text)
        for k in ("name", "shape", "position"):
            if k not in o:
                raise ScenarioError(f"{where}: missing key {k!r}")
        _name(o["name"], where, "object", text)
        _str(o["shape"], where, "shape", text, SHAPES)
        _vec(o["position"], 3, where, "position", text, limit=WORLD_LIMIT_M)
        for k in ("radius", "height"):
            if k in o:
                _num(o[k], where, k, text, positive=True)
                if o[k] > WORLD_LIMIT_M:
                    raise ScenarioError(
                        f"{where}: {k} = {o[k]!r}{_line_of(text, k)} must be at most "
                        f"{WORLD_LIMIT_M:g} m (the world size limit)"
                    )
        for k in ("extents", "p0", "p1"):
            if k in o:
                _vec(o[k], 3, where, k, text, limit=WORLD_LIMIT_M)
        _check_placement(o, where, text)
        text = text_all
    for i, a in enumerate(data.get("agents", [])):
        where = f"{source} [[agents]] #{i + 1}"
        text_all, text = text, _section(text, "agents", i)
        if "gaze" in a:  # the unit rule: degrees only in keys named *_deg
            raise ScenarioError(
                f"{where}: the key is gaze_deg = [azimuth, elevation] (degrees), not 'gaze'{_line_of(text, 'gaze')}"
            )
        _check_keys(a, AGENT_KEYS, where, text)
        if "name" not in a:
            raise ScenarioError(f"{where}: missing key 'name'")
        _name(a["name"], where, "agent", text)
        for k in ("height", "upper_arm", "forearm"):
            if k in a:
                _num(a[k], where, k, text, positive=True)
        if "heading_deg" in a:
            _num(a["heading_deg"], where, "heading_deg", text)
        if "position" in a:
            _vec(a["position"], 2, where, "position", text, limit=WORLD_LIMIT_M)
        if "gaze_deg" in a:
            _vec(a["gaze_deg"], 2, where, "gaze_deg", text)
        for k, choices in AGENT_CHOICES.items():
            if k in a:
                _str(a[k], where, k, text, choices)
        if "task" in a:
            _task(a["task"], {o["name"] for o in data.get("objects", [])}, where, text)
        text = text_all
    for i, e in enumerate(data.get("events", [])):
        where = f"{source} [[events]] #{i + 1}"
        et = _section(text, "events", i)
        try:
            check_entry(e, where)
        except ValueError as exc:
            bad = re.findall(r"key\(s\) ([\w, ]+)|do = '(\w+)'|: (\w+) = ", str(exc))
            key = next((x for t in bad for x in t if x), "")
            raise ScenarioError(f"{exc}{_line_of(et, key.split(',')[0].strip()) if key else ''}") from None
    _check_names(data, text, source)
    _check_references(data, text, source)
    for agent, exp in data.get("expect", {}).items():
        xt = _section(text, f"expect.{agent}")
        if not isinstance(exp, dict):
            raise ScenarioError(f"{source} [expect.{agent}] must be a table, got {exp!r}")
        _check_keys(exp, EXPECT_KEYS, f"{source} [expect.{agent}]", xt)
        if "status" in exp:
            _str(exp["status"], f"{source} [expect.{agent}]", "status", xt)
        ph = exp.get("phases", [])
        if not isinstance(ph, list) or not all(isinstance(x, str) for x in ph):
            raise ScenarioError(
                f"{source} [expect.{agent}]: phases = {ph!r}{_line_of(xt, 'phases')} must be a list of strings"
            )
    return data


def load(name_or_path: str, *, agents: int | None = None, seed: int = 0) -> dict:
    """A scenario dict from a built-in name or a TOML path (validated)."""
    if name_or_path == "bar-crowd":
        from .crowd import crowd_scenario

        n = 20 if agents is None else agents
        if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= MAX_AGENTS:
            raise ScenarioError(f"bar-crowd: agents = {n!r} must be an integer in 1..{MAX_AGENTS}")
        return crowd_scenario(n, seed=seed)
    p = Path(name_or_path)
    if p.suffix == ".toml" or p.exists():
        if not p.is_file():
            raise ScenarioError(f"scenario file {str(p)!r} does not exist")
        try:
            text = p.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            raise ScenarioError(f"scenario file {str(p)!r} cannot be read as UTF-8 text: {exc}") from None
        source = str(p)
    else:
        files = resources.files("eyehand.scenarios").joinpath("builtin")
        f = files.joinpath(f"{name_or_path}.toml")
        if not f.is_file():
            raise ScenarioError(f"unknown scenario {name_or_path!r}; built-in: {', '.join(builtin_names())}")
        text = f.read_text(encoding="utf-8")
        source = name_or_path
    if len(text) > MAX_TOML_BYTES:
        raise ScenarioError(
            f"{source}: the file is {len(text)} characters long; a scenario may have at most {MAX_TOML_BYTES}"
        )
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{source}: not valid TOML: {exc}") from None
    except RecursionError:  # tomllib parses nested arrays and tables recursively
        raise ScenarioError(f"{source}: not a usable scenario: arrays or tables are nested too deeply") from None
    data = validate(data, text, source)
    folder = p.resolve().parent if source == str(p) else Path(str(files))
    _resolve_mesh_paths(data, folder, text, source)
    data.setdefault("name", p.stem if p.suffix == ".toml" else name_or_path)
    return data


def build_world(
    data: dict,
    *,
    seed: int | None = None,
    renderer: str | None = None,
    record: bool = True,
    threads: int | None = None,
    score_events: bool = True,
):
    """A World populated from a validated scenario dict (objects, agents, events); ``score_events``:
    see :class:`~eyehand.world.World`."""
    import numpy as np

    from ..world import World

    w = data.get("world", {})
    world = World(
        seed=int(seed if seed is not None else w.get("seed", 0)),
        dt=float(w.get("dt", 1.0 / 60.0)),
        renderer=renderer,
        record=record,
        threads=threads,
        score_events=score_events,
    )
    for o in data.get("objects", []):
        keys = {
            k: o[k]
            for k in ("extents", "radius", "height", "p0", "p1", "path", "scale", "colour", *ORIENTATION_KEYS)
            if k in o
        }
        world.add_object(o["name"], o["shape"], position=o["position"], **keys)
    for a in data.get("agents", []):
        ag = world.add_agent(
            a["name"],
            height=a.get("height", 1.75),
            position=a.get("position", (0.0, 0.0)),
            heading=np.radians(a.get("heading_deg", 0.0)),
            posture_name=a.get("posture", "seated"),
            hand=a.get("hand", "right"),
            memory=a.get("memory", "layered"),
            attention=a.get("attention", "passive"),
            upper_arm=a.get("upper_arm"),
            forearm=a.get("forearm"),
        )
        if "gaze_deg" in a:
            az, el = a["gaze_deg"]
            ag.set_gaze_now(np.radians(az), np.radians(el))
        if a.get("vision", "on") == "off":
            world.set_vision(False, agent=a["name"])
    world.update_scene()
    for i, e in enumerate(data.get("events", [])):
        world.script.add(e, where=f"[[events]] #{i + 1}")
    for name, targets in task_objects(data).items():
        world.agent(name).set_task(targets)
    return world


def task_objects(data: dict) -> dict[str, list[str]]:
    """The objects each agent's task names: its ``task`` key, then the targets of its scripted
    ``reach`` and ``pick_up`` requests and the named ``place`` of its ``put_down`` (objects in the
    scene from the start; one added by the script is marked when its request comes, as any reach
    target). Agent name -> object names, in order of first mention, without repeats."""
    start = {o["name"] for o in data.get("objects", [])}
    out: dict[str, list[str]] = {}
    for a in data.get("agents", []):
        for name in a.get("task", []):
            out.setdefault(a["name"], [])
            if name not in out[a["name"]]:
                out[a["name"]].append(name)
    for e in data.get("events", []):
        name = e.get("target") if e.get("do") in ("reach", "pick_up") else None
        if e.get("do") == "put_down" and isinstance(e.get("place"), str):
            name = e["place"]
        if name in start:
            names = out.setdefault(e["agent"], [])
            if name not in names:
                names.append(name)
    return out


def duration(data: dict) -> float:
    return float(data.get("world", {}).get("duration", 10.0))
