"""The world's collision geometry for the agents: what an arm must avoid, and what it bumps into.

One :class:`WorldGeometry` per world packs every scene object (body segments included) into
:class:`eyehand.collision.Obstacles` once per geometry change and re-poses them at most once per
tick, when an agent first asks. An agent asks for the obstacles near it:

- to **plan** an arm movement (:mod:`eyehand.planning`), only what it knows: the objects its memory
  holds (seen at some time) and the other bodies; the target is left out (the hand goes to it);
- to **guard** a movement, everything (the truth): an arm stops at the first contact, which is
  reported as a :class:`ContactEvent` (an obstacle it had never seen, or one its plan did not
  expect, such as the table under a remembered glass that was not where memory had it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from ..collision import Obstacles
from ..validate import check_int

NEAR_M = 1.0  # obstacles whose bounding sphere comes this close to the shoulder are considered (arm + hand < 0.9 m)
NEAR_SLACK_M = 0.3  # a cached candidate set holds while the shoulder stays this close to where it was built
MOVING_SLACK_M = 1.0  # room in the cached set for objects that move meanwhile (a body walks < 1 m in NEAR_REFRESH_S)
NEAR_REFRESH_S = 0.5  # a cached candidate set is rebuilt after this much simulated time
_NO_IDS = np.zeros(0, dtype=np.int64)


@dataclass(frozen=True)
class ContactEvent:
    """An arm stopped against something at ``time`` (s): ``segment`` of the agent's body, the
    ``object_id`` it touched, ``depth_m`` how far the unguarded movement would have gone in, and
    whether the agent ``expected`` it (the object was among its planning obstacles)."""

    time: float
    segment: str
    object_id: int
    depth_m: float
    expected: bool

    @property
    def kind(self) -> str:  # the event stream's kind column (telemetry's events.csv)
        return "contact"


@numba.njit(cache=True, nogil=True, inline="always")
def _centre(T, local_centre, s, i):
    """Row ``i`` of slot ``s``'s world bounding-sphere centre: the sum of ``Obstacles.with_poses``'
    einsum (an accumulator from 0.0, so the sign of a zero is the same), then the translation."""
    return (((0.0 + T[i, 0] * local_centre[s, 0]) + T[i, 1] * local_centre[s, 1]) + T[i, 2] * local_centre[s, 2]) + T[
        i, 3
    ]


@numba.njit(cache=True, nogil=True, inline="always")
def _inverse_pose(T, w2o, r):
    """Row ``r`` of ``w2o``: the inverse of the rigid ``T``, byte for byte ``collision.rigid_inverse``
    (its einsum's sum from 0.0, so the sign of a zero is the same)."""
    tx, ty, tz = T[0, 3], T[1, 3], T[2, 3]
    for i in range(3):
        for j in range(3):
            w2o[r, i, j] = T[j, i]
        w2o[r, i, 3] = -(((0.0 + T[0, i] * tx) + T[1, i] * ty) + T[2, i] * tz)
        w2o[r, 3, i] = 0.0
    w2o[r, 3, 3] = 1.0


@numba.njit(cache=True, nogil=True)
def candidates_near(poses, local_centre, bound, owner, own, p, limit, out):
    """Slots (ascending, into ``out``; returns how many) whose bounding sphere comes within
    ``limit`` of ``p`` and whose owner code is not ``own``."""
    n = 0
    for s in range(bound.shape[0]):
        if owner[s] == own:
            continue
        T = poses[s]
        dx = _centre(T, local_centre, s, 0) - p[0]
        dy = _centre(T, local_centre, s, 1) - p[1]
        dz = _centre(T, local_centre, s, 2) - p[2]
        if math.sqrt(dx * dx + dy * dy + dz * dz) - bound[s] < limit:
            out[n] = s
            n += 1
    return n


@numba.njit(cache=True, nogil=True)
def near_kept(poses, idx, local_centre, bound, ids, exclude, p, radius, keep, w2o, centre):
    """The cached candidates ``idx`` whose bounding sphere (at the current ``poses``) comes within
    ``radius`` of ``p`` and whose id is not in ``exclude``: their positions in ``idx`` into ``keep``
    (ascending; returns how many), their inverse poses and centres into ``w2o``, ``centre``: byte
    for byte ``collision.rigid_inverse`` and ``Obstacles.with_poses`` (their einsums' sums in the
    same order, from 0.0), and the distance as ``np.linalg.norm(c - p, axis=1)`` sums it:
    ((x0^2 + x1^2) + x2^2)."""
    k = 0
    for r in range(idx.shape[0]):
        s = idx[r]
        T = poses[s]
        c0 = _centre(T, local_centre, s, 0)
        c1 = _centre(T, local_centre, s, 1)
        c2 = _centre(T, local_centre, s, 2)
        d0 = c0 - p[0]
        d1 = c1 - p[1]
        d2 = c2 - p[2]
        if not math.sqrt((d0 * d0 + d1 * d1) + d2 * d2) - bound[r] < radius:
            continue
        skip = False
        for e in range(exclude.shape[0]):
            if ids[r] == exclude[e]:
                skip = True
        if skip:
            continue
        keep[k] = r
        centre[k, 0] = c0
        centre[k, 1] = c1
        centre[k, 2] = c2
        _inverse_pose(T, w2o, k)
        k += 1
    return k


class WorldGeometry:
    """Packed obstacles of a scene, rebuilt on ``geometry_version``; each query re-poses only the
    candidates near the asking agent."""

    def __init__(self, scene):
        self.scene = scene
        self._geometry_version = -1
        self._all = Obstacles.empty()
        self._owner = np.zeros(0, dtype=np.int64)  # per obstacle: its agent's code, 0 for objects
        self._owner_codes: dict[str, int] = {"": 0}
        self._near_cache: dict[str, tuple] = {}  # agent -> (place, slots, bounds, ids, body?, built at)
        self._kept: dict[str, tuple] = {}  # agent -> its last guard query's (slots, obstacles)
        self._now = 0.0

    def tick(self, t: float) -> None:
        """The world's clock (s): a cached candidate set is rebuilt after ``NEAR_REFRESH_S``."""
        self._now = float(t)

    def _refresh(self) -> Obstacles:
        """The packed shapes, rebuilt when objects are added or removed (poses are applied per query)."""
        sc = self.scene
        if sc.geometry_version != self._geometry_version:
            self._all = Obstacles.from_scene(sc)  # slot order: obstacle i is the scene's slot i
            owners = [o.owner[0] if o.owner is not None else "" for o in sc.objects]
            codes: dict[str, int] = {"": 0}
            self._owner = np.array([codes.setdefault(n, len(codes)) for n in owners], dtype=np.int64)
            self._owner_codes = codes
            self._geometry_version = sc.geometry_version
            self._near_cache.clear()
            self._kept.clear()
        return self._all

    def near(self, p_in_world, agent_name: str, *, known_ids=None, exclude_ids=()) -> Obstacles:
        """Obstacles within ``NEAR_M`` of ``p_in_world`` that are not ``agent_name``'s own body nor in
        ``exclude_ids``; with ``known_ids`` (a set), only those objects and other bodies; at their
        current poses.

        The candidates near a place are kept per agent until the geometry changes, the place moves
        by more than ``NEAR_SLACK_M`` (a seated agent's shoulder stays put) or ``NEAR_REFRESH_S``
        pass, with room (``MOVING_SLACK_M``) for the objects that move in the meantime (other
        bodies, a carried glass); only they are re-posed, at each query."""
        allobs = self._refresh()
        if len(allobs) == 0:
            return allobs
        p = np.asarray(p_in_world, dtype=float)
        hit = self._near_cache.get(agent_name)
        if hit is None or np.linalg.norm(hit[0] - p) > NEAR_SLACK_M or self._now - hit[5] > NEAR_REFRESH_S:
            own = self._owner_codes.get(agent_name, -1)
            out = np.empty(len(allobs), dtype=np.int64)
            limit = NEAR_M + NEAR_SLACK_M + MOVING_SLACK_M
            n = candidates_near(self.scene.poses, allobs.local_centre, allobs.bound, self._owner, own, p, limit, out)
            idx = out[:n].copy()
            hit = (p.copy(), idx, allobs.bound[idx], allobs.ids[idx], self._owner[idx] != 0, self._now)
            self._near_cache[agent_name] = hit
        _, idx, bound, ids, is_body, _ = hit
        excl = np.array([check_int("exclude_ids", i) for i in exclude_ids], dtype=np.int64) if exclude_ids else _NO_IDS
        m = len(idx)
        keep_at, w2o, c = np.empty(m, dtype=np.int64), np.empty((m, 4, 4)), np.empty((m, 3))
        n = near_kept(self.scene.poses, idx, allobs.local_centre, bound, ids, excl, p, NEAR_M, keep_at, w2o, c)
        if known_ids is not None:  # the planner's query: of those, only other bodies and known objects
            known = known_ids if isinstance(known_ids, (set, frozenset)) else set(known_ids)
            k = np.flatnonzero(
                np.array([bool(is_body[r]) or int(ids[r]) in known for r in keep_at[:n].tolist()], dtype=bool)
            )
            return allobs.take(idx[keep_at[k]], w2o[k], c[k])
        # the guard's query (every tick of a moving arm)
        slots = idx[keep_at[:n]]
        last = self._kept.get(agent_name)
        if last is None or not np.array_equal(last[0], slots):
            obstacles = allobs.take(slots, w2o[:n], c[:n])
            self._kept[agent_name] = (slots, obstacles)
            return obstacles
        # the same obstacles as this agent's last guard query (an arm moves for many ticks past the
        # same furniture): only their poses are new
        return last[1].reposed(w2o[:n], c[:n])
