"""The referee: the only code that reads the scene's truth about targets, to score and to record.

Agents plan from their own percepts and memory; the referee says how far the hand really is from
the target's true grasp point (a request's ``final_error`` and ``retarget_distance``, telemetry's
``hand_to_grasp_m``) and where a remembered object really is (``beliefs.csv``).
"""

from __future__ import annotations

import numpy as np

from ..behaviour.grasp import palm_aim, true_grasp_point
from ..behaviour.phases import ReachRequest
from ..scene import Scene


class Referee:
    def __init__(self, scene: Scene):
        self.scene = scene

    def true_position(self, object_id: int) -> np.ndarray | None:
        """The object's true centre in the world, m (None once it left the scene)."""
        if object_id not in self.scene:
            return None
        return self.scene.pose(object_id)[:3, 3].copy()

    def grasp_error(self, agent, request: ReachRequest) -> float | None:
        """True distance (m) of the reaching hand's palm point to where it grasps the target: the
        grasp standoff out from the true grasp point, like the agent's own aim (None
        when no hand is chosen yet or the target has left the scene)."""
        oid = request.target_id
        if request.hand is None or oid not in self.scene:
            return None
        obj = self.scene.get(oid)
        sh = agent.shoulder_in_world(request.hand)
        g = palm_aim(true_grasp_point(obj, self.scene.pose(oid), sh), sh, agent.grasp_standoff)
        err = float(np.linalg.norm(agent.hand_point_in_world(request.hand) - g))
        return err if np.isfinite(err) else None
