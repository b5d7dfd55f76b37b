"""Bodies do not pass through things: checked on the exported scene.glb, independently of the planner.

The measure (tests/glb_contacts.py) reads only the .glb: node meshes, split into convex pieces, and
their animation tracks. First it is checked on a body posed into a table by a known depth.
"""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from glb_contacts import worst_penetrations

from eyehand.body import build_humanoid, capsules_in_world, forward_kinematics_batch, seated_posture
from eyehand.outputs.gltf import write_glb
from eyehand.run import run_scenario
from eyehand.scenarios.loader import builtin_names
from eyehand.transforms import heading2world

MAX_PENETRATION_M = 0.005


@pytest.mark.parametrize("sink", [0.0, 0.02, 0.028])
def test_the_measure_finds_a_known_depth(sink, tmp_path):
    """A seated body whose forearms lie on a table top (their underside a little above it), with the
    table raised by ``sink``: the forearm is ``sink - gap`` inside it. (The vertex measure is the
    distance to the nearest face of the piece, so a segment right through a thin slab reads as less
    than its true depth: the sinks stay within the 4 cm slab's half thickness of the underside.)"""
    m = build_humanoid(1.75)
    q, root_z = seated_posture(m, seat_top=0.42, table_top=0.72)
    F = forward_kinematics_batch(m, q[None], heading2world((0.0, 0.0, root_z), 0.0)[None])
    P0, P1, R = capsules_in_world(m, F[0])
    i = [c.segment for c in m.capsules].index("forearm_r")
    gap = min(P0[i][2], P1[i][2]) - R[i] - 0.72  # the forearm's underside above the top
    top = 0.72 + sink
    T = np.eye(4)
    T[:3, 3] = (0.0, 0.62, top - 0.02)
    table = ("table", trimesh.creation.box(extents=(1.0, 0.7, 0.04)), T)
    path = write_glb(tmp_path / "s.glb", [table], [("a", m, F)], [0.0])
    got = {b: d for d, _, a, b in worst_penetrations(path, ["a"]) if a == "a_forearm_r"}
    want = sink - gap
    if want <= 0:
        assert "table" not in got
    else:
        # the hull of a tessellated capsule lies inside the true capsule by < 1 mm
        assert got["table"] == pytest.approx(want, abs=1.5e-3)


@pytest.mark.parametrize("name", [n for n in builtin_names() if n != "bar-crowd"])
def test_no_body_sinks_into_anything(name, tmp_path):
    out = tmp_path / name
    summary = run_scenario(name, out=str(out), exports=True, echo=None)
    agents = list(summary["agents"])
    worst = worst_penetrations(out / "scene.glb", agents)
    deep = [(round(d, 4), round(t, 2), a, b) for d, t, a, b in worst if d > MAX_PENETRATION_M]
    assert not deep, f"{name}: penetrations deeper than {MAX_PENETRATION_M} m: {deep[:10]}"
