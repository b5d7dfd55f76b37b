"""An agent's motor system: the arm and trunk trajectories that the reach commands plan.

It holds the efference copy the policy reads back through the body sense (the current arm plan,
its goal and the solver's status for it, the lean plan). Plans are minimum-jerk trajectories
started from the current position, velocity and acceleration, so a re-target mid-movement is
smooth (docs/motion.md).
"""

from __future__ import annotations

import numpy as np

from ..behaviour.params import BehaviourParams
from ..body import BodyModel, arm_forward_kinematics, shoulder2world
from ..collision import Obstacles, arm_capsules, path_clearance
from ..motion import Trajectory, ViaTrajectory, fitts_duration
from ..planning import ArmPath, PlannerParams, plan_arm_path
from ..planning.kernel import point_jacobian
from ..reach import ReachResult, solve_reach
from ..transforms import apply, invert
from ..types import ArmModel, Corrector, Side

LEAN_FLEXION_RAD = np.radians(10.0)  # a little forward flexion while leaning sideways
PALM_REACHED_M = 0.01  # a plan whose palm lands this close to the goal reaches it
LIFT_SIZES_M = (0.04, 0.07, 0.10, 0.14, 0.18)  # the last-resort bounce lifts the palm about this much
LIFT_SAMPLES = 41
TIGHT_CLEARANCE_M = 0.008  # the second try's margin: between a glass and the table, say


class Motor:
    """Arm (7 joints per side) and trunk (lateral, flexion) trajectories. ``arm_side`` is the arm
    that reaches now (the last one planned); the other may still be on its way back to rest."""

    def __init__(self, model: BodyModel, params: BehaviourParams):
        self.model = model
        self.params = params
        self.arms: dict[Side, Trajectory | ViaTrajectory] = {}
        self.planner = PlannerParams()  # the clearance margin kept along a path (a few cm)
        self.planner_tight = PlannerParams(clearance_m=TIGHT_CLEARANCE_M)  # where the margin leaves no path
        self.last_path: ArmPath | None = None  # the planner's last ArmPath (its problem and answer, for inspection)
        self.stopped_by: int | None = None  # what stopped the reaching arm's movement short (the contact guard)
        self.last_via: np.ndarray | None = None  # the bounce of the latest arm movement (None: a straight one)
        self.arm_side: Side | None = None
        self.spine: Trajectory | None = None
        self.spine_idx = np.array([model.index("spine_lateral"), model.index("spine_flexion")])
        self.goal_in_world: np.ndarray | None = None  # where the palm point aims, as the agent believes
        self.goal_surface: np.ndarray | None = None  # the grasp point on the surface it aims at
        self.goal_status: str | None = None
        self.goal_foveal = False  # the goal came from a foveal look (not the peripheral box centre)
        self.half_width = 0.0  # of the current target, m (for Fitts' law)
        self._chains: dict = {}
        self._miss: tuple | None = None  # plan_miss: (arm plan, side, chest bytes, goal bytes, miss, params)

    # --- queries (the efference copy)
    def chain(self, side: Side):
        c = self._chains.get(side)
        if c is None:  # built once per side (not on every call, as setdefault would)
            c = self._chains[side] = self.model.arm_chain(side)
        return c

    @property
    def arm(self) -> Trajectory | ViaTrajectory | None:
        """The reaching arm's trajectory (None before any plan)."""
        return None if self.arm_side is None else self.arms.get(self.arm_side)

    @property
    def arm_plan(self) -> tuple[float, float] | None:
        return None if self.arm is None else (self.arm.t0, self.arm.duration)

    @property
    def spine_plan_end(self) -> float | None:
        return None if self.spine is None else self.spine.t0 + self.spine.duration

    def moving(self, t: float) -> bool:
        """Is a trajectory still under way at ``t``?"""
        for a in self.arms.values():  # a loop, not any(generator): asked for every agent every tick
            if t <= a.t_end + 1e-9:
                return True
        return self.spine is not None and t <= self.spine.t_end + 1e-9

    # --- planning
    def arm_state(self, t: float, side: Side, q: np.ndarray):
        """Current (q, qd, qdd) of an arm's 7 joints (continuous across plans)."""
        traj = self.arms.get(side)
        if traj is not None:
            return traj.sample(t)
        q7 = q[self.chain(side).joint_indices].copy()
        return q7, np.zeros(7), np.zeros(7)

    def plan_arm(
        self,
        t: float,
        side: Side,
        q7_goal: np.ndarray,
        duration: float,
        q: np.ndarray,
        *,
        shoulder2world: np.ndarray | None = None,
        obstacles: Obstacles | None = None,
    ) -> str:
        """Plan the arm from its current state to rest at ``q7_goal`` in ``duration`` s. With
        ``obstacles`` (and the shoulder frame), around them (:func:`eyehand.planning.plan_arm_path`):
        returns the plan's status (``straight``, ``via``, or ``goal_in_collision`` / ``no_path``,
        when the direct movement is kept and the contact guard stops it at the first contact)."""
        q0, v0, a0 = self.arm_state(t, side, q)
        self.stopped_by = None
        status = "straight"
        traj: Trajectory | ViaTrajectory = Trajectory(q0, q7_goal, duration, t0=t, velocity=v0, acceleration=a0)
        if obstacles is not None and len(obstacles) and shoulder2world is not None:
            for params in (self.planner, self.planner_tight):  # the margin first, then a tight squeeze
                path = plan_arm_path(
                    self.model,
                    side,
                    shoulder2world,
                    q0,
                    q7_goal,
                    obstacles,
                    params,
                    velocity=v0,
                    acceleration=a0,
                    duration=duration,
                )
                status = path.status
                self.last_path = path
                if path.ok:
                    traj = path.trajectory(duration, t0=t)
                    break
            else:
                lifted = self._lift_via(side, shoulder2world, q0, v0, a0, q7_goal, duration, t, obstacles)
                if lifted is not None:
                    traj, status = lifted, "via"
        self.last_via = traj.via if isinstance(traj, ViaTrajectory) else None
        self.arms[side] = traj
        self.arm_side = side
        return status

    def _lift_via(self, side, sh2w, q0, v0, a0, q7_goal, duration, t, obstacles):
        """The last resort before a direct movement: the bounce that lifts the hand (and pulls it
        back a little) at mid-movement, ``J^T`` of an upward (and backward) push on the palm, in
        growing sizes; the first whose path keeps every capsule out of the obstacles at
        ``LIFT_SAMPLES`` samples (clearance >= the smallest of 0 and its two ends' own values: an arm
        resting on the table, a goal touching the glass) wins. Returns the trajectory or None."""
        chain = self.chain(side)
        frames = arm_forward_kinematics(chain, q0)
        palm = frames[7][:3, :3] @ np.asarray(self.params.palm_in_hand(self.model)) + frames[7][:3, 3]
        J = np.empty((3, 7))  # the palm's Jacobian, world frame (the planner's kernel)
        point_jacobian(chain.origins, chain.axes, sh2w, np.asarray(q0, dtype=float), 7, apply(sh2w, palm), J)
        Rs = sh2w[:3, :3]
        up = np.array([0.0, 0.0, 1.0])
        back = -(palm - np.array([0.0, 0.0, palm[2]]))  # back toward the shoulder, in its frame
        back = Rs @ (back / max(float(np.linalg.norm(back)), 1e-9))
        taus = np.linspace(0.0, 1.0, LIFT_SAMPLES)
        P0, P1, R = arm_capsules(self.model, side, sh2w, np.array([q0, q7_goal]))
        # an arm resting on the table, or a goal touching the glass: no worse than its own ends
        floor = min(float(path_clearance(P0, P1, R, obstacles).min()), 0.0)
        for push in (up, up + 0.5 * back, up - 0.5 * back):
            d = np.linalg.lstsq(J, push / np.linalg.norm(push), rcond=None)[0]  # joint rates per m of push
            for lift in LIFT_SIZES_M:
                via = np.clip(lift * d, -1.2, 1.2)
                try:
                    traj = ViaTrajectory(q0, q7_goal, duration, t0=t, velocity=v0, acceleration=a0, via=via)
                except ValueError:
                    continue
                Q = np.clip(np.array([traj.position_at(t + s * duration) for s in taus]), chain.lower, chain.upper)
                P0, P1, R = arm_capsules(self.model, side, sh2w, Q)
                if path_clearance(P0, P1, R, obstacles).min() >= floor - 1e-4:
                    return traj
        return None

    def hold_arm(self, t: float, side: Side, q7: np.ndarray, duration: float) -> None:
        """Hold the arm at ``q7`` from ``t`` for ``duration`` s (pushed out of an obstacle's way)."""
        self.arms[side] = Trajectory(q7, q7, duration, t0=t)

    def stop_arm(self, t: float, side: Side, q7: np.ndarray) -> None:
        """Hold the arm at ``q7`` from ``t`` (a contact stopped it) until its plan would have ended."""
        traj = self.arms[side]
        self.arms[side] = Trajectory(q7, q7, max(traj.t_end - t, 1e-3), t0=t)

    def fitts(self, distance: float, width: float | None = None) -> float:
        """Movement time for ``distance`` m to a target ``width`` m wide (default: the target's)."""
        p = self.params
        W = max(2.0 * self.half_width if width is None else width, 0.02)
        return max(p.min_duration, fitts_duration(max(distance, W / 2.0 + 1e-6), W, a=p.fitts_a, b=p.fitts_b))

    def solve(
        self,
        g_in_world: np.ndarray,
        frames2world: np.ndarray,
        side: Side,
        model: ArmModel,
        corrector: Corrector | None,
        *,
        hand_pitch: float | None = None,
    ) -> ReachResult:
        """Solve so that the palm point (not the wrist) lands on ``g_in_world``.

        The solvers place the wrist; the palm lies ``d`` further along the hand, in line with the
        forearm (neutral wrist). The wrist target is ``g - d * f`` with ``f`` the forearm
        direction of the solution, found by a few fixed-point passes (one for the open-loop
        memory reach, which is inaccurate anyway). With ``hand_pitch`` (rad) the hand's axes are
        given too: level (0) or pitched down that much along the horizontal approach.
        """
        sh2w = shoulder2world(self.model, frames2world, side)
        g_sh = apply(invert(sh2w), g_in_world)
        d = self.params.palm_offset_fraction * self.model.dims["hand"]
        f = g_sh / max(np.linalg.norm(g_sh), 1e-9)
        chain = self.chain(side)
        if hand_pitch is not None and corrector is not None:
            # the hand level (or pitched down ``hand_pitch``), pointing along the horizontal approach:
            # hand axes x = the approach's right, y = up, z = back along it (the hand's long axis is -z)
            Rs = sh2w[:3, :3]
            fw = Rs @ f
            fw[2] = 0.0
            n = float(np.linalg.norm(fw))
            if n > 1e-9:
                fw /= n
                up = np.array([0.0, 0.0, 1.0])
                fw = np.cos(hand_pitch) * fw - np.sin(hand_pitch) * up  # pitched down by hand_pitch
                z = -fw
                x = np.cross(up, z)
                x /= np.linalg.norm(x)
                R = Rs.T @ np.column_stack([x, np.cross(z, x), z])
                f_sh = Rs.T @ fw
                return solve_reach(
                    self.model,
                    g_sh - d * f_sh,
                    side=side,
                    model=model,
                    corrector=corrector,
                    frame="shoulder",
                    orientation=R,
                )
        res = None
        for _ in range(1 if corrector is None else 4):
            res = solve_reach(self.model, g_sh - d * f, side=side, model=model, corrector=corrector, frame="shoulder")
            f = -arm_forward_kinematics(chain, res.q)[7][:3, 2]  # the hand's long axis (palm side)
        assert res is not None
        return res

    def goal_status_of(self, res: ReachResult, g_in_world: np.ndarray, frames2world: np.ndarray, side: Side) -> str:
        """The plan's status judged at the palm point: ``reached`` when it lands within
        ``PALM_REACHED_M`` of the goal, else ``out_of_reach`` (the solver judges the wrist target,
        and the palm-in-line-with-the-forearm fixed point may have no solution: a target low
        behind the shoulder), or the solver's own status when it is not about distance."""
        if res.q is None or res.status == "open_loop":
            return res.status
        miss = float(np.linalg.norm(self.palm_in_world(res.q, side, frames2world) - g_in_world))
        if miss <= PALM_REACHED_M:
            return "reached"
        # at a joint limit the solver's status says why; otherwise the palm is out of reach
        return res.status if res.status in ("limited", "max_iterations") else "out_of_reach"

    def palm_in_world(self, q7: np.ndarray, side: Side, frames2world: np.ndarray) -> np.ndarray:
        """The palm point (world m) with arm ``side`` at ``q7`` and the rest of the body as in
        ``frames2world`` (the arm's own FK from the shoulder)."""
        sh2w = shoulder2world(self.model, frames2world, side)
        hand2sh = arm_forward_kinematics(self.chain(side), q7)[7]
        palm_in_sh = hand2sh[:3, :3] @ np.asarray(self.params.palm_in_hand(self.model)) + hand2sh[:3, 3]
        return apply(sh2w, palm_in_sh)

    def lean(
        self, t: float, lateral: float, q: np.ndarray, flexion: float | None = None, duration: float | None = None
    ) -> None:
        """Trunk to ``lateral`` rad (with a little forward flexion while leaning) or, given, to
        ``flexion`` rad forward (a stoop to reach low), over ``duration`` (default the lean's)."""
        if self.spine is not None:
            q0, v0, a0 = self.spine.sample(t)
        else:
            q0, v0, a0 = q[self.spine_idx].copy(), np.zeros(2), np.zeros(2)
        if flexion is None:
            flexion = LEAN_FLEXION_RAD if lateral != 0.0 else 0.0
        goal = np.array([lateral, flexion])
        T = self.params.lean_duration if duration is None else duration
        self.spine = Trajectory(q0, goal, T, t0=t, velocity=v0, acceleration=a0)

    def plan_miss(self, frames2world: np.ndarray) -> float | None:
        """Distance (m) from the goal at which the reaching arm's planned end posture puts the
        palm with the body as it is now (None without a plan or a goal)."""
        arm, side, g = self.arm, self.arm_side, self.goal_in_world
        if arm is None or side is None or g is None:
            return None
        # asked every tick of a reach: the answer depends only on the plan, the chest frame and the goal
        chest, goal = frames2world[self.model.segments["chest"]].tobytes(), g.tobytes()
        last = self._miss
        if (
            last is not None
            and last[0] is arm
            and last[5] is self.params  # the palm point comes from them
            and last[1] == side
            and last[2] == chest
            and last[3] == goal
        ):
            return last[4]
        miss = float(np.linalg.norm(self.palm_in_world(arm.goal, side, frames2world) - g))
        self._miss = (arm, side, chest, goal, miss, self.params)
        return miss

    # --- the act stage
    def apply(self, t: float, q: np.ndarray) -> None:
        """Write the planned joint angles at ``t`` into ``q``."""
        for side, traj in self.arms.items():
            c = self.chain(side)  # a re-targeted quintic can overshoot a limit slightly
            q[c.joint_indices] = np.clip(traj.position_at(t), c.lower, c.upper)
        if self.spine is not None:
            q[self.spine_idx] = self.spine.position_at(t)
