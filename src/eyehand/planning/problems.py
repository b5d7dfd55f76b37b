"""Seeded table-top planning problems for a seated humanoid (the benchmark's and the tests').

The body is ``build_humanoid(1.75)`` in the ``seated`` posture at the world origin facing +y; a
table (top 0.72 m) starts just in front of its resting hands. Three kinds of clutter, in turn:

- ``bottles``: a glass among two to four bottles, one of them near the hand's straight way;
- ``box``: a glass behind a box standing between the resting hand and it;
- ``shelf``: a glass under a shelf board (on two side boards) a few centimetres above it.

The start is the rest posture's right arm; the goal the reach posture that puts the palm point on
the glass centre, solved as the agent's motor does (visual model + CCD correction, the wrist target
moved back along the forearm by the palm offset, a few fixed-point passes). Goals whose palm misses
by more than 1 cm are redrawn; goal postures that penetrate an obstacle for every elbow swivel are
dropped (counted in ``dropped``). The obstacles are the table, the clutter and the body's own
capsules except the reaching arm's; the glass is the target, not an obstacle.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..body import arm_forward_kinematics, build_humanoid, capsules_in_world, forward_kinematics, place, posture
from ..body import shoulder2world as body_shoulder2world
from ..collision import Obstacles, arm_capsules, path_clearance
from ..reach import solve_reach
from ..scene import Scene
from ..transforms import apply, invert, transform
from ..types import Side
from ..validate import check_int
from .params import DEFAULT_SWIVEL_ANGLES
from .swivel import swivel_goals

KINDS = ("bottles", "box", "shelf")
TABLE_TOP_M = 0.72
TABLE_NEAR_EDGE_M = 0.47  # y of the table's near edge: just beyond the resting fingertips
GLASS_RADIUS_M = 0.035
GLASS_HEIGHT_M = 0.15
PALM_FRACTION = 0.45  # palm centre along the hand from the wrist (BehaviourParams.palm_offset_fraction)
PALM_REACHED_M = 0.01
SIDE: Side = "right"
CLUTTER_DRAWS = 8  # clutter draws per glass place before the place is dropped
BOX_HEIGHT_M = (0.025, 0.05)  # low enough that the reaching forearm passes over it at the goal


@dataclass(frozen=True, eq=False)
class Problem:
    """One planning problem (world frame, metres, radians)."""

    index: int
    kind: str
    model: object
    side: str
    shoulder2world: np.ndarray
    q_start: np.ndarray
    q_goal: np.ndarray
    obstacles: Obstacles
    scene: Scene = field(repr=False)
    glass_id: int
    p_target_in_world: np.ndarray


@dataclass(frozen=True, eq=False)
class ProblemSet:
    """``problems`` (list of Problem), ``dropped`` (goals in collision for every swivel), ``redrawn``
    (glass places whose palm could not reach the glass or clutter on the resting hand), ``seed``,
    ``dropped_by_kind`` (kind: count), ``clutter_redrawn`` (clutter draws that left every goal
    posture in collision and were drawn again for the same glass)."""

    problems: list
    dropped: int
    redrawn: int
    seed: int
    dropped_by_kind: dict = field(default_factory=dict)
    clutter_redrawn: int = 0

    def __len__(self) -> int:
        return len(self.problems)

    def __iter__(self):
        return iter(self.problems)

    def __getitem__(self, i):
        return self.problems[i]


class _Body:
    def __init__(self):
        self.model = build_humanoid(1.75)
        self.q = posture(self.model, "seated")
        self.root2world = place(self.model, (0.0, 0.0), 0.0, "seated")
        self.frames = forward_kinematics(self.model, self.q, self.root2world)
        self.sh2w = body_shoulder2world(self.model, self.frames, SIDE)
        self.chain = self.model.arm_chain(SIDE)
        self.q_start = self.q[self.chain.joint_indices].copy()
        P0, P1, R = capsules_in_world(self.model, self.frames)
        s = "_r" if SIDE == "right" else "_l"
        keep = [
            i
            for i, c in enumerate(self.model.capsules)
            if c.segment not in ("upper_arm" + s, "forearm" + s, "hand" + s)
        ]
        self.body_obstacles = Obstacles.from_capsules(P0[keep], P1[keep], R[keep])

    def solve_palm(self, g_in_world: np.ndarray):
        """(q (7,), palm miss m) of the motor's palm-point solve."""
        g_sh = apply(invert(self.sh2w), g_in_world)
        d = PALM_FRACTION * self.model.dims["hand"]
        f = g_sh / max(float(np.linalg.norm(g_sh)), 1e-9)
        res = None
        for _ in range(4):
            res = solve_reach(self.model, g_sh - d * f, side=SIDE, model="visual", corrector="ccd", frame="shoulder")
            f = -arm_forward_kinematics(self.chain, res.q)[7][:3, 2]
        assert res is not None
        hand2sh = arm_forward_kinematics(self.chain, res.q)[7]
        palm = hand2sh[:3, :3] @ np.array([0.0, 0.0, -d]) + hand2sh[:3, 3]
        return res.q.copy(), float(np.linalg.norm(palm - g_sh))


def _scene(kind: str, rng: np.random.Generator, glass_xy: np.ndarray, hand_xy: np.ndarray):
    sc = Scene()
    top = TABLE_TOP_M
    sc.add_box((1.4, 0.8, 0.04), transform(t=(0.0, TABLE_NEAR_EDGE_M + 0.4, top - 0.02)), name="table")
    gid = sc.add_cylinder(
        GLASS_RADIUS_M, GLASS_HEIGHT_M, transform(t=(*glass_xy, top + GLASS_HEIGHT_M / 2)), name="glass"
    )
    way = glass_xy - hand_xy
    dist = float(np.linalg.norm(way))
    u = way / max(dist, 1e-9)
    perp = np.array([-u[1], u[0]])
    if kind == "bottles":
        n = int(rng.integers(2, 5))
        placed = [glass_xy]
        for k in range(n):
            for _ in range(50):
                r = rng.uniform(0.03, 0.045)
                if k == 0:  # one near the straight way, a little off it
                    xy = glass_xy - u * rng.uniform(0.09, 0.16) + perp * rng.uniform(-0.06, 0.06)
                else:
                    xy = glass_xy + rng.uniform(-0.25, 0.25, 2)
                if xy[1] - r < TABLE_NEAR_EDGE_M + 0.01:
                    continue
                if all(np.linalg.norm(xy - p) > r + GLASS_RADIUS_M + 0.02 for p in placed):
                    h = rng.uniform(0.2, 0.3)
                    sc.add_cylinder(r, h, transform(t=(*xy, top + h / 2)), name=f"bottle_{k}")
                    placed.append(xy)
                    break
    elif kind == "box":
        w, d, h = rng.uniform(0.10, 0.22), rng.uniform(0.03, 0.05), rng.uniform(BOX_HEIGHT_M[0], BOX_HEIGHT_M[1])
        back = rng.uniform(0.01, 0.05) + GLASS_RADIUS_M + d / 2
        xy = glass_xy - u * back + perp * rng.uniform(-0.03, 0.03)
        yaw = np.arctan2(u[0], u[1]) * -1.0
        R = np.array([[np.cos(yaw), -np.sin(yaw), 0], [np.sin(yaw), np.cos(yaw), 0], [0, 0, 1.0]])
        sc.add_box((w, d, h), transform(R, (*xy, top + h / 2)), name="box")
    else:  # shelf
        gap = rng.uniform(0.04, 0.10)
        z = top + GLASS_HEIGHT_M + gap + 0.01
        w, dd = rng.uniform(0.35, 0.6), rng.uniform(0.2, 0.3)
        cx = glass_xy[0] + rng.uniform(-0.08, 0.08)
        cy = glass_xy[1] + rng.uniform(-0.02, 0.08)
        sc.add_box((w, dd, 0.02), transform(t=(cx, cy, z)), name="shelf")
        for s in (-1, 1):
            sc.add_box(
                (0.02, dd, z - top - 0.01),
                transform(t=(cx + s * (w / 2 - 0.01), cy, top + (z - top - 0.01) / 2)),
                name=f"shelf_side_{s}",
            )
    return sc, gid


def table_top_problems(n: int = 500, seed: int = 0, *, swivel_angles=DEFAULT_SWIVEL_ANGLES) -> ProblemSet:
    """``n`` seeded problems (kinds in turn), see the module docstring."""
    n = check_int("n", n, minimum=1)
    seed = check_int("seed", seed, minimum=0)
    rng = np.random.default_rng(seed)
    body = _Body()
    hand_xy = np.asarray(arm_forward_kinematics(body.chain, body.q_start)[7][:3, 3])
    hand_xy = apply(body.sh2w, hand_xy)[:2]
    out: list[Problem] = []
    dropped = redrawn = clutter_redrawn = 0
    by_kind: dict[str, int] = {}
    i = 0
    while len(out) < n:
        kind = KINDS[len(out) % len(KINDS)]  # the kinds in turn over the kept problems
        i += 1
        if i > 50 * n:
            raise RuntimeError("could not generate the problems (too many redraws)")
        glass_xy = np.array([rng.uniform(-0.02, 0.42), rng.uniform(TABLE_NEAR_EDGE_M + 0.06, 0.66)])
        g = np.array([*glass_xy, TABLE_TOP_M + GLASS_HEIGHT_M / 2])
        q_goal, miss = body.solve_palm(g)
        if miss > PALM_REACHED_M:
            redrawn += 1
            continue
        cands = np.vstack([q_goal[None], swivel_goals(body.model, SIDE, q_goal, swivel_angles)])
        P0, P1, R = arm_capsules(body.model, SIDE, body.sh2w, cands)
        Ps0, Ps1, Rs = arm_capsules(body.model, SIDE, body.sh2w, body.q_start[None])
        found = None
        for _ in range(CLUTTER_DRAWS):  # the clutter is redrawn for this glass before it is dropped
            sc, gid = _scene(kind, rng, glass_xy, hand_xy)
            obs = Obstacles.concatenate([Obstacles.from_scene(sc, exclude_ids=(gid,)), body.body_obstacles])
            if np.any(path_clearance(Ps0, Ps1, Rs, obs) < 0.0):  # clutter on the resting hand
                continue
            if np.any(np.all(path_clearance(P0, P1, R, obs) >= 0.0, axis=1)):
                found = (sc, gid, obs)
                break
            clutter_redrawn += 1
        if found is None:
            dropped += 1
            by_kind[kind] = by_kind.get(kind, 0) + 1
            continue
        sc, gid, obs = found
        out.append(Problem(len(out), kind, body.model, SIDE, body.sh2w, body.q_start, q_goal, obs, sc, gid, g))
    return ProblemSet(out, dropped, redrawn, seed, by_kind, clutter_redrawn)
