"""Reading a recorded run (``eyehand run --out DIR``) back for the replay viewer.

The bodies and objects come from ``scene.glb`` (eyehand's own export, see
:mod:`eyehand.outputs.gltf`): every object node and every body segment node holds its pose in the
eyehand world frame (under the one root node that turns z-up into Y-up), sampled at every tick, so
walking agents, moved, added and removed objects replay exactly without re-running anything.
Phases, targets, attention and the line of sight come from ``telemetry.csv``; the memory markers
and their state (``partial`` included) from ``beliefs.csv`` (sampled every few ticks); sounds, what
was heard and touches from ``senses.csv`` (optional: older runs have none); the scenario name from
``summary.json``.
"""

from __future__ import annotations

import csv
import json
import math
import os
import stat
import struct
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..validate import TIME_EPS
from .net import ViewerError

REQUIRED = ("summary.json", "telemetry.csv", "scene.glb")
MAX_NAME_CHARS = 200
"""Longest agent or object name a replay accepts (the shown strings are cut to this too)."""
MAX_FILE_BYTES = 2 << 30
"""Largest file of a run folder the replay reads (2 GiB)."""
MAX_SENSE_ROWS = 200_000
"""Most rows of ``senses.csv`` a replay takes (the world keeps at most 10 000 sounds)."""
HIDDEN_BELOW_Z = -500.0  # the export parks absent objects at z = -1000
_COMPONENTS = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT4": 16}
_DTYPES = {5126: np.float32, 5125: np.uint32, 5123: np.uint16, 5121: np.uint8}


@dataclass
class Track:
    """One rigid part over time: triangles in its own frame and its poses in the world."""

    name: str
    vertices: np.ndarray  # (V, 3) float32, part frame, m
    faces: np.ndarray  # (F, 3) uint32
    poses: np.ndarray  # (n_times, 4, 4) float64, part2world

    def visible(self, k: int) -> bool:
        return bool(self.poses[k, 2, 3] > HIDDEN_BELOW_Z)


@dataclass
class AgentTrack:
    name: str
    segments: list  # of Track (segments with a mesh)
    eye2world: np.ndarray  # (n_times, 4, 4) cyclopean eye: eye_r rotation, midpoint of the eyes
    phase: list = field(default_factory=list)  # per tick
    target: list = field(default_factory=list)
    attention: list = field(default_factory=list)
    beliefs: list = field(default_factory=list)  # sorted (time, {object: (3,) believed position})
    belief_states: list = field(default_factory=list)  # sorted (time, {object: state}), as beliefs


@dataclass
class Recording:
    folder: Path
    summary: dict
    times: np.ndarray  # (n,) s
    objects: list  # of Track
    agents: dict  # name -> AgentTrack
    dt: float | None = None  # summary.json's tick, s (checked: positive, finite)
    sounds: list = field(default_factory=list)  # of eyehand.viewer.senses.SoundMark
    heard: list = field(default_factory=list)  # of HeardMark (agents of the recording only)
    touches: list = field(default_factory=list)  # of TouchMark (agents of the recording only)

    @property
    def scenario(self) -> str:
        return str(self.summary.get("scenario", "?"))

    def index_at(self, t: float) -> int:
        """The last sample at or before ``t`` (the first one before the start)."""
        return int(np.clip(np.searchsorted(self.times, t + TIME_EPS, side="right") - 1, 0, len(self.times) - 1))


def _matrix(translation, rotation_xyzw) -> np.ndarray:
    x, y, z, w = (float(v) for v in rotation_xyzw)
    n = np.sqrt(w * w + x * x + y * y + z * z)
    w, x, y, z = w / n, x / n, y / n, z / n
    T = np.eye(4)
    T[:3, :3] = [
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ]
    T[:3, 3] = translation
    return T


def _matrices(trans: np.ndarray, quat_xyzw: np.ndarray) -> np.ndarray:
    q = np.asarray(quat_xyzw, dtype=np.float64)
    q = q / np.linalg.norm(q, axis=1, keepdims=True)
    x, y, z, w = q.T
    T = np.tile(np.eye(4), (len(q), 1, 1))
    T[:, 0, 0] = 1 - 2 * (y * y + z * z)
    T[:, 0, 1] = 2 * (x * y - z * w)
    T[:, 0, 2] = 2 * (x * z + y * w)
    T[:, 1, 0] = 2 * (x * y + z * w)
    T[:, 1, 1] = 1 - 2 * (x * x + z * z)
    T[:, 1, 2] = 2 * (y * z - x * w)
    T[:, 2, 0] = 2 * (x * z - y * w)
    T[:, 2, 1] = 2 * (y * z + x * w)
    T[:, 2, 2] = 1 - 2 * (x * x + y * y)
    T[:, :3, 3] = trans
    return T


def regular_file(path) -> Path:
    """``path`` if it is a regular file of at most :data:`MAX_FILE_BYTES`, checked before it is
    opened (a FIFO or a device would block the reader for ever); ViewerError naming it otherwise."""
    p = Path(path)
    try:
        st = os.stat(p)
    except OSError as exc:
        raise ViewerError(f"{str(p)!r} cannot be read: {exc.strerror or exc}") from None
    if not stat.S_ISREG(st.st_mode):
        raise ViewerError(
            f"{str(p)!r} is not a regular file (a FIFO, device or folder); a replay reads only "
            f"the files eyehand run writes"
        )
    if st.st_size > MAX_FILE_BYTES:
        raise ViewerError(f"{str(p)!r} is {st.st_size} bytes, more than the replay reads ({MAX_FILE_BYTES})")
    return p


def _json(text: str, what: str):
    try:
        return json.loads(text)
    except RecursionError:
        raise ViewerError(f"{what} is nested too deeply to be an eyehand file") from None
    except ValueError as exc:
        raise ViewerError(f"{what} is not valid JSON: {exc}") from None


def read_glb(path) -> tuple[dict, bytes]:
    """(JSON dict, BIN chunk) of a binary glTF file; ViewerError if it is not one."""
    data = regular_file(path).read_bytes()
    if len(data) < 20 or data[:4] != b"glTF":
        raise ViewerError(f"{str(path)!r} is not a binary glTF (.glb) file")
    _, _, total = struct.unpack_from("<4sII", data, 0)
    off, doc, blob = 12, None, b""
    while off + 8 <= min(total, len(data)):
        length, kind = struct.unpack_from("<I4s", data, off)
        chunk = data[off + 8 : off + 8 + length]
        if kind == b"JSON":
            doc = _json(chunk.decode("utf-8"), f"the JSON chunk of {str(path)!r}")
        elif kind == b"BIN\0":
            blob = chunk
        off += 8 + length
    if not isinstance(doc, dict):
        raise ViewerError(f"{str(path)!r} has no JSON chunk")
    for i, b in enumerate(doc.get("buffers") or []):
        if not isinstance(b, dict) or "uri" in b:  # eyehand's export has only the BIN chunk
            raise ViewerError(
                f"{str(path)!r}: buffer {i} refers to an external file; the replay reads only the .glb's own BIN chunk"
            )
    return doc, blob


def _accessor(doc: dict, blob: bytes, index: int) -> np.ndarray:
    acc = doc["accessors"][index]
    view = doc["bufferViews"][acc["bufferView"]]
    dtype = np.dtype(_DTYPES[acc["componentType"]])
    ncomp = _COMPONENTS[acc["type"]]
    start = view.get("byteOffset", 0) + acc.get("byteOffset", 0)
    stride = view.get("byteStride")
    count = acc["count"]
    for key, v in (("count", count), ("byteOffset", start)):
        if isinstance(v, bool) or not isinstance(v, int) or v < 0:
            raise ViewerError(f"glTF accessor {index}: {key} must be a non-negative integer, got {v!r}")
    if stride and stride != ncomp * dtype.itemsize:
        raise ViewerError("interleaved glTF buffers are not supported (not an eyehand export?)")
    if start + count * ncomp * dtype.itemsize > len(blob):
        raise ViewerError(
            f"glTF accessor {index}: {count} elements from byte {start} run past the {len(blob)}-byte buffer"
        )
    arr = np.frombuffer(blob, dtype=dtype, count=count * ncomp, offset=start)
    return arr.reshape(count, ncomp) if ncomp > 1 else arr


def _mesh(doc, blob, mesh_index) -> tuple[np.ndarray, np.ndarray]:
    Vs, Fs, base = [], [], 0
    for prim in doc["meshes"][mesh_index]["primitives"]:
        V = _accessor(doc, blob, prim["attributes"]["POSITION"]).astype(np.float32)
        F = _accessor(doc, blob, prim["indices"]).astype(np.uint32).reshape(-1, 3)
        Vs.append(V)
        Fs.append(F + base)
        base += len(V)
    return np.concatenate(Vs), np.concatenate(Fs)


def load_scene_glb(path):
    """Objects and bodies of an eyehand ``scene.glb``.

    Returns ``(times (n,), objects [Track], bodies {name: {segment: (mesh or None, poses (n, 4, 4))}})``.
    """
    doc, blob = read_glb(path)
    nodes = doc.get("nodes", [])
    roots = [nodes[i] for i in doc["scenes"][doc.get("scene", 0)]["nodes"]]
    root = next((r for r in roots if r.get("name") == "eyehand_world"), None)
    if root is None:
        raise ViewerError(f"{str(path)!r} has no eyehand_world root node (not an eyehand export)")
    channels: dict[int, dict] = {}
    times = None
    for anim in doc.get("animations", []):
        for ch in anim["channels"]:
            s = anim["samplers"][ch["sampler"]]
            t = _accessor(doc, blob, s["input"]).astype(np.float64)
            times = t if times is None else times
            channels.setdefault(ch["target"]["node"], {})[ch["target"]["path"]] = _accessor(doc, blob, s["output"])
    if times is None:
        times = np.zeros(1)
    if times.ndim != 1 or len(times) == 0 or not np.all(np.isfinite(times)) or np.any(np.diff(times) < 0):
        raise ViewerError(
            f"{str(path)!r}: the animation's time accessor must hold at least one finite, "
            f"non-decreasing time, got {len(times)} values"
        )
    n = len(times)
    for node_channels in channels.values():
        for key, arr in node_channels.items():
            if len(arr) != n or not np.all(np.isfinite(arr)):
                raise ViewerError(
                    f"{str(path)!r}: a {key} track must have {n} finite samples (one per time), got {len(arr)}"
                )

    def poses(i: int) -> np.ndarray:
        node = nodes[i]
        ch = channels.get(i, {})
        tr = ch.get("translation")
        rot = ch.get("rotation")
        if tr is None and rot is None:
            return np.repeat(
                _matrix(node.get("translation", (0, 0, 0)), node.get("rotation", (0, 0, 0, 1)))[None], n, axis=0
            )
        tr = np.asarray(tr if tr is not None else np.tile(node.get("translation", (0, 0, 0)), (n, 1)), dtype=np.float64)
        rot = rot if rot is not None else np.tile(node.get("rotation", (0, 0, 0, 1)), (n, 1))
        return _matrices(tr, rot)

    objects, bodies = [], {}
    for i in root.get("children", []):
        node = nodes[i]
        if "mesh" in node:
            V, F = _mesh(doc, blob, node["mesh"])
            objects.append(Track(node.get("name", f"object{i}"), V, F, poses(i)))
        elif node.get("children"):
            gname = node.get("name", f"body{i}")
            body = (node.get("extras") or {}).get("eyehand_name", gname)  # names three.js keeps: outputs.gltf
            segs = {}
            for c in node["children"]:
                cn = nodes[c]
                seg = cn.get("name", "").removeprefix(f"{gname}_")
                mesh = _mesh(doc, blob, cn["mesh"]) if "mesh" in cn else None
                segs[seg] = (mesh, poses(c))
            bodies[body] = segs
    return times, objects, bodies


def _read_csv(path: Path) -> list[dict]:
    """Rows of a CSV file (``_line`` holds each row's line number); ViewerError naming the file
    and the line of a malformed row (a field over the csv module's 128 kB limit included)."""
    rows = []
    with regular_file(path).open(newline="", encoding="utf-8") as f:
        reader = csv.DictReader(f)
        try:
            for r in reader:
                r["_line"] = reader.line_num
                rows.append(r)
        except csv.Error as exc:
            raise ViewerError(f"{str(path)!r} line {reader.line_num}: {exc}") from None
    return rows


def _vocabulary():
    from ..attention import AttentionLevel
    from ..behaviour.phases import Phase

    return frozenset(["idle", *(p.value for p in Phase)]), frozenset(a.value for a in AttentionLevel)


def _checked_name(value, what: str, where: str) -> str:
    if not isinstance(value, str) or not 0 < len(value) <= MAX_NAME_CHARS:
        shown = repr(value) if len(str(value)) <= 60 else repr(str(value)[:57]) + "..."
        raise ViewerError(f"{where}: {what} {shown} must be a name of 1..{MAX_NAME_CHARS} characters")
    return value


def _checked_dt(summary: dict, where: str):
    dt = summary.get("dt")
    if dt is None:
        return None
    if isinstance(dt, bool) or not isinstance(dt, (int, float)) or not math.isfinite(dt) or dt <= 0:
        raise ViewerError(f"{where}: dt must be a positive finite number (s), got {str(dt)[:60]!r}")
    return float(dt)


def load_recording(folder) -> Recording:
    """A run folder -> :class:`Recording`. Only reads; ViewerError naming what is wrong."""
    d = Path(folder)
    if not d.is_dir():
        raise ViewerError(f"--replay {str(d)!r} is not a folder (expected the --out folder of eyehand run)")
    missing = [f for f in REQUIRED if not (d / f).exists()]
    if missing:
        raise ViewerError(
            f"--replay {str(d)!r} is not a recorded run: missing {', '.join(missing)} "
            f"(write one with: eyehand run SCENARIO --out {d})"
        )
    try:
        summary = _json(
            regular_file(d / "summary.json").read_text(encoding="utf-8"), f"--replay {str(d)!r}: summary.json"
        )
        if not isinstance(summary, dict):
            raise TypeError("summary.json is not a JSON object")
        dt = _checked_dt(summary, f"--replay {str(d)!r}: summary.json")
        if not isinstance(summary.get("scenario", "?"), str):
            raise TypeError(f"summary.json: scenario must be a string, got {str(summary['scenario'])[:60]!r}")
        times, objects, bodies = load_scene_glb(d / "scene.glb")
        rows = _read_csv(d / "telemetry.csv")
        belief_rows = _read_csv(d / "beliefs.csv") if (d / "beliefs.csv").exists() else []
        sense_rows = _read_csv(d / "senses.csv") if (d / "senses.csv").exists() else []
    except ViewerError:
        raise
    except (
        OSError,
        ValueError,
        KeyError,
        IndexError,
        TypeError,
        AttributeError,
        UnicodeDecodeError,
        struct.error,
        RecursionError,
        MemoryError,
    ) as exc:
        raise ViewerError(f"--replay {str(d)!r}: cannot read the recording: {_cut(str(exc), 300)}") from None
    where = f"--replay {str(d)!r}"
    for o in objects:
        _checked_name(o.name, "object name", f"{where}: scene.glb")
    agents: dict[str, AgentTrack] = {}
    for name, segs in bodies.items():
        _checked_name(name, "agent name", f"{where}: scene.glb")
        if "eye_r" not in segs or "eye_l" not in segs:
            raise ViewerError(f"--replay {str(d)!r}: body {name!r} in scene.glb has no eye nodes")
        eye = segs["eye_r"][1].copy()
        eye[:, :3, 3] = 0.5 * (segs["eye_r"][1][:, :3, 3] + segs["eye_l"][1][:, :3, 3])
        tracks = [Track(f"{name}.{s}", m[0], m[1], P) for s, (m, P) in segs.items() if m is not None]
        agents[name] = AgentTrack(name, tracks, eye)
    phases, levels = _vocabulary()
    for r in rows:
        a = agents.get(r.get("agent") or "")
        if a is None:
            continue
        at = f"{where}: telemetry.csv line {r['_line']}"
        phase, level, target = r.get("phase"), r.get("attention"), r.get("target") or ""
        if phase not in phases:
            raise ViewerError(f"{at}: phase {_cut(phase)} is not one of {', '.join(sorted(phases))}")
        if level not in levels:
            raise ViewerError(f"{at}: attention {_cut(level)} is not one of {', '.join(sorted(levels))}")
        if target:
            _checked_name(target, "target", at)
        a.phase.append(phase)
        a.target.append(target)
        a.attention.append(level)
    by_time: dict[str, dict[float, dict]] = {}
    states: dict[str, dict[float, dict]] = {}
    try:
        for r in belief_rows:
            p = np.array([float(r["believed_x"]), float(r["believed_y"]), float(r["believed_z"])])
            if not np.all(np.isfinite(p)):
                raise ValueError(f"line {r['_line']}: believed position {p.tolist()} is not finite")
            by_time.setdefault(r["agent"], {}).setdefault(float(r["time"]), {})[r["object"]] = p
            state = r.get("state") or "seen"  # older runs: no state column
            states.setdefault(r["agent"], {}).setdefault(float(r["time"]), {})[r["object"]] = str(state)[:40]
    except (KeyError, ValueError) as exc:
        raise ViewerError(f"--replay {str(d)!r}: bad beliefs.csv: {exc}") from None
    for name, a in agents.items():
        a.beliefs = sorted(by_time.get(name, {}).items())
        a.belief_states = sorted(states.get(name, {}).items())
    rec = Recording(d, summary, times, objects, agents, dt)
    _read_senses(rec, sense_rows, where)
    return rec


def _read_senses(rec: Recording, rows: list, where: str) -> None:
    """``senses.csv`` rows -> the recording's sound, heard and touch marks (ViewerError naming
    the file for a row that is not numbers where numbers belong, or too many rows)."""
    from .senses import marks_from_rows

    if len(rows) > MAX_SENSE_ROWS:
        raise ViewerError(f"{where}: senses.csv has {len(rows)} rows, more than the replay reads ({MAX_SENSE_ROWS})")
    for r in rows:
        at = f"{where}: senses.csv line {r['_line']}"
        if r.get("agent"):
            _checked_name(r["agent"], "agent", at)
        if r.get("object"):
            _checked_name(r["object"], "object", at)
    try:
        sounds, heard, touches = marks_from_rows(rows)
    except (ValueError, OverflowError) as exc:
        raise ViewerError(f"{where}: bad senses.csv: {_cut(str(exc), 200)}") from None
    rec.sounds = sounds
    rec.heard = [h for h in heard if h.agent in rec.agents]
    rec.touches = [m for m in touches if m.agent in rec.agents]


def _cut(value, n: int = 60) -> str:
    text = repr(value)
    return text if len(text) <= n else text[: n - 3] + "..."
