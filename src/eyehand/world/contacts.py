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

from dataclasses import dataclass

import numpy as np

from ..collision import Obstacles, rigid_inverse

NEAR_M = 1.0  # obstacles whose bounding sphere comes this close to the shoulder are considered (arm + hand < 0.9 m)
NEAR_SLACK_M = 0.3  # a cached candidate set holds while the shoulder stays this close to where it was built
MOVING_SLACK_M = 1.0  # room in the cached set for objects that move meanwhile (a body walks < 1 m in NEAR_REFRESH_S)
NEAR_REFRESH_S = 0.5  # a cached candidate set is rebuilt after this much simulated time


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


class WorldGeometry:
    """Packed obstacles of a scene, rebuilt on ``geometry_version``; each query re-poses only the
    candidates near the asking agent."""

    def __init__(self, scene):
        self.scene = scene
        self._geometry_version = -1
        self._all = Obstacles.empty()
        self._owner = np.zeros(0, dtype=object)  # agent name per obstacle, "" for objects
        self._near_cache: dict[str, tuple] = {}  # agent -> (place, slots, bounds, ids, body?, built at)
        self._all_posed: tuple | None = None  # (scene pose version, world2object (n, 4, 4), centres (n, 3))
        self._now = 0.0

    def tick(self, t: float) -> None:
        """The world's clock (s): a cached candidate set is rebuilt after ``NEAR_REFRESH_S``."""
        self._now = float(t)

    def _refresh(self) -> Obstacles:
        """The packed shapes, rebuilt when objects are added or removed (poses are applied per query)."""
        sc = self.scene
        if sc.geometry_version != self._geometry_version:
            self._all = Obstacles.from_scene(sc)  # slot order: obstacle i is the scene's slot i
            self._owner = np.array([o.owner[0] if o.owner is not None else "" for o in sc.objects], dtype=object)
            self._geometry_version = sc.geometry_version
            self._near_cache.clear()
            self._all_posed = None
        return self._all

    def _posed_all(self) -> tuple[np.ndarray, np.ndarray]:
        """Every obstacle's world-to-object transform and bounding-sphere centre at the scene's
        current poses, computed once per pose change (as ``Obstacles.with_poses``, whose
        arithmetic is per obstacle: a candidate's values are the same as re-posing it alone)."""
        version = self.scene.pose_version
        if self._all_posed is None or self._all_posed[0] != version:
            T = self.scene.poses
            allobs = self._all
            centre = np.einsum("nij,nj->ni", T[:, :3, :3], allobs.local_centre) + T[:, :3, 3]
            self._all_posed = (version, rigid_inverse(T), centre)
        return self._all_posed[1], self._all_posed[2]

    def near(self, p_in_world, agent_name: str, *, known_ids=None, exclude_ids=()) -> Obstacles:
        """Obstacles within ``NEAR_M`` of ``p_in_world`` that are not ``agent_name``'s own body nor in
        ``exclude_ids``; with ``known_ids`` (a set), only those objects and other bodies; at their
        current poses.

        The candidates near a place are kept per agent until the geometry changes, the place moves
        by more than ``NEAR_SLACK_M`` (a seated agent's shoulder stays put) or ``NEAR_REFRESH_S``
        pass, with room (``MOVING_SLACK_M``) for the objects that move in the meantime (other
        bodies, a carried glass); only they are re-posed."""
        allobs = self._refresh()
        if len(allobs) == 0:
            return allobs
        p = np.asarray(p_in_world, dtype=float)
        w2o, centre = self._posed_all()
        hit = self._near_cache.get(agent_name)
        if hit is None or np.linalg.norm(hit[0] - p) > NEAR_SLACK_M or self._now - hit[5] > NEAR_REFRESH_S:
            d = np.linalg.norm(centre - p, axis=1) - allobs.bound
            idx = np.flatnonzero((d < NEAR_M + NEAR_SLACK_M + MOVING_SLACK_M) & (self._owner != agent_name))
            hit = (p.copy(), idx, allobs.bound[idx], allobs.ids[idx], self._owner[idx] != "", self._now)
            self._near_cache[agent_name] = hit
        _, idx, bound, ids, is_body, _ = hit
        c = centre[idx]
        keep = np.linalg.norm(c - p, axis=1) - bound < NEAR_M
        if exclude_ids:
            for oid in exclude_ids:
                keep &= ids != oid
        if known_ids is not None:
            known = known_ids if isinstance(known_ids, (set, frozenset)) else set(known_ids)
            keep &= is_body | np.array([i in known for i in ids.tolist()], dtype=bool)
        sel = idx[np.flatnonzero(keep)]
        return allobs.take(sel, w2o[sel], centre[sel])  # the kept candidates at the current poses
