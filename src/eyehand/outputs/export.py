"""Everything ``eyehand run --out DIR`` writes besides ``summary.json``.

- ``telemetry.csv``: the tidy per-tick table (see ``eyehand.world.telemetry``), CSV because it
  needs no extra library and every tool reads it; ``beliefs.csv``: belief vs truth per remembered
  object; ``events.csv``: memory events; ``senses.csv``: sounds, what was heard, touches.
- ``<agent>.bvh``: each agent's skeleton and motion at the simulation rate (Y up, metres). Agent
  names become file names through ``safe_file_name`` and the path is checked to stay inside the
  folder (names are already checked when the agent is added; this is the second line of defence).
- ``scene.glb``: the scene and every body, segment-animated (glTF 2.0 binary, Y up).
- ``plots/``: joint angles, hand speed, hand-to-grasp distance with the phases shaded, belief error.

Each file is written atomically (temporary file, then rename).
"""

from __future__ import annotations

import csv
import io
from pathlib import Path

import numpy as np

from ..util.atomic import atomic_write_text, path_inside, safe_file_name

HIDDEN_Z = -1000.0  # objects absent at a sample (not yet added, or removed) are parked far below the floor


def _csv_text(header, rows) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    for r in rows:
        w.writerow(
            [
                "" if isinstance(v, float) and not np.isfinite(v) else (round(v, 6) if isinstance(v, float) else v)
                for v in r
            ]
        )
    return buf.getvalue()


def telemetry_csv(world) -> str:
    tel = world.telemetry
    names = list(world.agents)
    joint_names = {n: world.agents[n].model.joint_names for n in names}
    first = joint_names[names[0]] if names else ()
    header = list(tel.COLUMNS) + [f"q_{j}" for j in first]
    counters = {n: 0 for n in names}
    rows = []
    for r in tel.rows:
        agent = r[1]
        q = tel.q[agent][counters[agent]]
        counters[agent] += 1
        rows.append(list(r) + [float(v) for v in q])
    return _csv_text(header, rows)


def agent_file_names(names, suffix: str) -> dict[str, str]:
    """One safe, distinct file name per agent name (``safe_file_name``; ``~2``, ``~3`` on a clash)."""
    out: dict[str, str] = {}
    used: set[str] = set()
    for n in names:
        stem = safe_file_name(n)
        cand, k = stem, 1
        while cand.lower() in used:  # case-insensitive file systems too
            k += 1
            cand = f"{stem}~{k}"
        used.add(cand.lower())
        out[n] = cand + suffix
    return out


def write_run_outputs(world, folder) -> list[Path]:
    """Write telemetry, BVH, glTF and plots of a finished world into ``folder``; returns the paths."""
    from ..body import forward_kinematics_batch
    from .bvh import write_bvh
    from .gltf import GltfBody, GltfObject, write_glb
    from .plots import write_plots

    folder = Path(folder)
    tel = world.telemetry
    if tel is None:
        raise ValueError("the world was run with record=False: there is no telemetry to export")
    written = [
        atomic_write_text(folder / "telemetry.csv", telemetry_csv(world)),
        atomic_write_text(folder / "beliefs.csv", _csv_text(tel.BELIEF_COLUMNS, tel.beliefs)),
        atomic_write_text(folder / "events.csv", _csv_text(tel.EVENT_COLUMNS, tel.events)),
    ]
    for file_name, (header, rows) in tel.extra_tables().items():  # senses.csv
        written.append(atomic_write_text(folder / file_name, _csv_text(header, rows)))
    times = np.asarray(tel.times)
    if len(times) == 0:
        return written
    bodies = []
    bvh_names = agent_file_names(world.agents, ".bvh")
    for name, a in world.agents.items():
        Q = np.asarray(tel.q[name])
        roots = np.asarray(tel.roots[name])
        written.append(write_bvh(path_inside(folder, bvh_names[name]), a.model, Q, roots, world.dt))
        bodies.append(GltfBody(name, a.model, forward_kinematics_batch(a.model, Q, roots)))
    objects = []
    for o_name, by_tick in tel.object_poses.items():
        obj = world.scene.by_name(o_name) if any(x.name == o_name for x in world.scene.objects) else None
        mesh = obj.mesh if obj is not None else getattr(world.removed_objects.get(o_name), "mesh", None)
        if mesh is None:
            continue
        P = np.tile(np.eye(4), (len(times), 1, 1))
        P[:, 2, 3] = HIDDEN_Z
        for k, T in by_tick.items():
            P[k] = T
        objects.append(GltfObject(o_name, mesh, P))
    written.append(write_glb(folder / "scene.glb", objects, bodies, times))
    written += write_plots(world, folder / "plots")
    return written
