"""The world loop: objects, agents, a clock, scripted events, staged ticks.

Each tick is staged like Mesa's ``agents.do(...)``: scripted events due now, then **every** agent
perceives (if its attention schedule says so), then every agent decides (the pure reach policy),
then every agent acts (its commands, then motion), then the scene is updated with the new body
poses and the listeners hear of the tick. So all agents see the same world state. The same seed
gives the same run bit for bit on the built-in renderer (vision timings are wall clock and are kept
out of everything that feeds decisions).
"""

from __future__ import annotations

import os
from collections.abc import Callable, Hashable, Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from time import perf_counter as _clock
from types import MappingProxyType
from typing import Any, Protocol

import numpy as np

from ..attention import AttentionScheduler
from ..attention.levels import check_level
from ..behaviour.grasp import palm_aim, true_grasp_point
from ..body import eye2world_bodies, forward_kinematics_bodies
from ..hearing import Sound
from ..memory import EventLog, IconicMemory, LayeredMemory
from ..memory.base import MemoryModel
from ..scene import Scene
from ..scene.scene import SceneObject
from ..transforms import invert, rot_axis_angle, rot_z, transform
from ..types import Side
from ..validate import (
    check_finite_array,
    check_name,
    check_nonnegative,
    check_positive,
    check_world_point,
)
from .agent import Agent
from .contacts import WorldGeometry
from .event_truth import EventTruth
from .eyes import Eyes
from .referee import Referee
from .script import Script
from .sounds import SoundField
from .telemetry import Telemetry

STAGES = ("vision", "memory", "behaviour", "motion", "scene", "hearing")
GRASP_CONTACT_M = 0.03  # a closing hand holds an object when its palm is this close to the object's surface
SUPPORT_SLACK_M = 0.03  # a released object settles on a surface at most this far below its base
SET_DOWN_DB = 60.0  # a glass set down on a table, dB SPL at 1 m (a clink; bar-clink's barman sets it down at 70)
SET_DOWN_S = 0.3
DROPPED_DB = 75.0  # released higher than DROP_M above what is under it: it falls and clatters
DROP_M = 0.02


@dataclass(frozen=True)
class Hold:
    """An object in an agent's hand: the object-in-hand transform is fixed at grasp time, and each
    tick after the act stage the object's pose is the hand frame's times it (docs/grasping.md)."""

    agent: str
    side: Side
    object_id: int
    object2hand: np.ndarray  # (4, 4) float64
    upright: np.ndarray  # (3, 3): the object's world rotation when it was grasped (it stands so again)


class Listener(Protocol):
    """What a world listener may implement (both optional): telemetry, the viewer, a recorder."""

    def on_tick(self, world: World) -> None:
        """Called after each tick, once the scene holds the new poses."""

    def on_event(self, agent: str, event: Any, object_name: str | None) -> None:
        """Called for each memory event of an agent (``event`` is a MemoryEvent)."""


class World:
    """A simulation.

    Parameters
    ----------
    seed : int
        Seeds every random draw of the run (agents get independent child streams).
    dt : float
        Tick length, s (default 1/60).
    renderer : str, optional
        ``"builtin"`` (default) or ``"gl"``; default from ``EYEHAND_RENDERER``.
    score_events : bool
        Score every memory event against the scene's truth (``world.event_truth``, in the summary;
        reporting only, never read by the behaviour; off for benchmarks of the simulation itself).
    record : bool
        Keep per-tick telemetry (joint angles, hand, gaze, phase, beliefs) for exports.
    threads : int, optional
        Threads that render the agents' views of one tick in parallel (built-in renderer; its
        kernels release the GIL). Default: 2 on a machine with 2 or more cores, else 1. Percepts
        are a pure function of the scene and the eye pose, and memory is updated afterwards in
        agent order, so the run is the same whatever the thread count.
    """

    def __init__(
        self,
        seed: int = 0,
        dt: float = 1.0 / 60.0,
        renderer: str | None = None,
        camera=None,
        record: bool = True,
        score_events: bool = True,
        threads: int | None = None,
    ):
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
        self.seed = int(seed)
        self.dt = check_positive("dt", dt)
        if self.dt < 1e-6:  # the attention scheduler counts frames per second in Python ints
            raise ValueError(f"dt must be at least 1e-6 s, got {dt!r}")
        self.time = 0.0
        self.steps = 0
        self.scene = Scene()
        self.referee = Referee(self.scene)
        self.geometry = WorldGeometry(self.scene)  # collision geometry for planning and contacts
        self._hand_ids: frozenset[int] = frozenset()
        self._hand_ids_version = -1
        self._hand_lut, self._hand_lut_version = np.zeros(1, dtype=bool), -1
        self._agents: dict[str, Agent] = {}
        self._topologies: dict[
            str, tuple
        ] = {}  # agent -> its body's topology (bodies that differ only in size share it)
        self.scheduler = AttentionScheduler(self.dt)
        self._eyes = Eyes(renderer, camera)
        if threads is None:
            threads = 2 if (os.cpu_count() or 1) >= 2 and self._eyes.kind == "builtin" else 1
        if isinstance(threads, bool) or not isinstance(threads, int) or not 1 <= threads <= 64:
            raise ValueError(f"threads must be an integer in 1..64, got {threads!r}")  # each has its own renderers
        if threads > 1 and self._eyes.kind != "builtin":
            raise ValueError(
                f"threads = {threads} needs the builtin renderer (GL contexts are per thread), "
                f"got renderer {self._eyes.kind!r}"
            )
        self.threads = threads
        self._worker_eyes = [Eyes(renderer, camera) for _ in range(threads - 1)]
        self._pool: ThreadPoolExecutor | None = None
        self.script = Script(self)
        self.sounds = SoundField()
        self._lights = True  # vision off for everyone (lights out) when False
        self._blindfolded: set[str] = set()
        self._deferred_looks: set[str] = set()  # vision fell due in a saccade: look once the eyes land
        self._listeners: list = []
        self._memory_logs: list[EventLog] = []  # the logs of the memories made here (sink: to_agent)
        self.hears_events = False  # a listener with on_event is registered (notify_event has work)
        self._body_items: dict[int, tuple] = {}  # body_of's answers for segments, for every agent's memory
        # reporting only: scores memory events against the truth (off for benchmarks of the simulation)
        self.event_truth = EventTruth(self) if score_events else None
        if self.event_truth is not None:
            self.add_listener(self.event_truth)
        self.telemetry = Telemetry(self) if record else None
        if self.telemetry is not None:
            self.add_listener(self.telemetry)
        self._seedseq = np.random.SeedSequence(self.seed)
        self.stage_seconds = dict.fromkeys(STAGES, 0.0)
        """Wall-clock seconds spent per stage (for benchmarks; never used by the simulation)."""
        self._removed: dict[str, SceneObject] = {}  # objects that left the scene: agents may still ask for them
        self._holds: dict[int, Hold] = {}  # object id -> the hand holding it

    # ------------------------------------------------------------------ read-only views
    @property
    def agents(self) -> Mapping[str, Agent]:
        """The agents by name, in creation order (read-only: add them with :meth:`add_agent`)."""
        return MappingProxyType(self._agents)

    @property
    def eyes(self) -> Eyes:
        """The vision service (renderer, scanner, cameras) the agents share."""
        return self._eyes

    @property
    def camera(self):
        """The agents' peripheral eye camera."""
        return self._eyes.camera

    @property
    def renderer_kind(self) -> str:
        return self._eyes.kind

    @property
    def removed_objects(self) -> Mapping[str, SceneObject]:
        """Objects that left the scene, by name (agents may still remember them)."""
        return MappingProxyType(self._removed)

    @property
    def holds(self) -> Mapping[int, Hold]:
        """The objects held in a hand, by object id (read-only)."""
        return MappingProxyType(self._holds)

    def holder_of(self, name: str) -> tuple[str, Side] | None:
        """(agent, hand) holding the object named ``name``, None when it is free."""
        h = self._holds.get(self.object_named(name).object_id)
        return None if h is None else (h.agent, h.side)

    def hand_segment_ids(self) -> frozenset[int]:
        """Scene ids of every body's hand segments (cached until the geometry changes)."""
        sc = self.scene
        if self._hand_ids_version != sc.geometry_version:
            self._hand_ids = frozenset(
                o.object_id for o in sc.objects if o.owner is not None and o.owner[1] in ("hand_r", "hand_l")
            )
            self._hand_ids_version = sc.geometry_version
        return self._hand_ids

    def hand_segment_lut(self) -> np.ndarray:
        """``hand_segment_ids`` as a boolean table indexed by id (cached until the geometry changes):
        one array lookup per observation table instead of a set test per id."""
        sc = self.scene
        if self._hand_lut_version != sc.geometry_version:
            ids = np.fromiter(self.hand_segment_ids(), dtype=np.int64)
            lut = np.zeros(int(ids.max()) + 1 if len(ids) else 1, dtype=bool)
            lut[ids] = True
            self._hand_lut, self._hand_lut_version = lut, sc.geometry_version
        return self._hand_lut

    # ------------------------------------------------------------------ holding (touch and physics)
    def grasp(self, agent: Agent, side: Side, object_id: int) -> str:
        """Close ``agent``'s hand ``side`` on ``object_id``: ``held`` when the palm point is within
        ``GRASP_CONTACT_M`` of where it grasps (the grasp standoff out from the surface on the hand's
        side, as the hand touches it) and no hand holds it,
        ``held_by_other`` when another hand does, ``missed`` otherwise (or when this hand already
        holds something: one object a hand)."""
        h = self._holds.get(object_id)
        if h is not None:
            return "held" if (h.agent, h.side) == (agent.name, side) else "held_by_other"
        if object_id not in self.scene or agent.holding(side) is not None:
            return "missed"
        obj = self.scene.get(object_id)
        if obj.owner is not None:
            return "missed"
        pose = self.scene.pose(object_id)
        sh = agent.shoulder_in_world(side)
        g = palm_aim(true_grasp_point(obj, pose, sh), sh, agent.grasp_standoff)  # the palm where it grasps
        if float(np.linalg.norm(agent.hand_point_in_world(side) - g)) > GRASP_CONTACT_M:
            return "missed"
        hand2world = agent.hand_frame_in_world(side)
        self._holds[object_id] = Hold(agent.name, side, object_id, invert(hand2world) @ pose, pose[:3, :3].copy())
        agent.state.held[side] = object_id
        return "held"

    def release(self, object_id: int, settle: bool = True) -> None:
        """Let go of a held object. With ``settle`` it stands upright (as it stood when grasped)
        with its base on the highest surface at most ``SUPPORT_SLACK_M`` below it (else the floor),
        at the xy its base centre has now."""
        h = self._holds.pop(object_id, None)
        if h is None:
            raise ValueError(f"object {self.name_of(object_id)!r} is not held")
        a = self._agents.get(h.agent)
        if a is not None:
            a.state.held.pop(h.side, None)
        if not settle or object_id not in self.scene:
            return
        pose = self.scene.pose(object_id)
        V_up = self.scene.get(object_id).mesh.vertices @ h.upright.T  # upright, about its origin
        base_up = np.array([V_up[:, 0].mean(), V_up[:, 1].mean(), V_up[:, 2].min()])
        base_now = pose[:3, :3] @ (h.upright.T @ base_up) + pose[:3, 3]  # the same body point, now
        top = self.support_height(base_now, exclude=object_id)
        p = np.array([base_now[0], base_now[1], top]) - base_up
        self.scene.set_pose(object_id, transform(h.upright, p))
        # set down on a support (or dropped on the floor): a clink (docs/hearing.md#sounds)
        name = self.scene.get(object_id).name
        drop = float(base_now[2] - top)
        self.emit_sound(SET_DOWN_DB if drop < DROP_M else DROPPED_DB, SET_DOWN_S, source=name, kind="impact")

    def support_height(self, p_in_world, exclude: int | None = None) -> float:
        """The top (m) of the highest object under world point ``p_in_world`` (its xy inside the
        object's horizontal extent, its top at most ``SUPPORT_SLACK_M`` above the point), else 0
        (the floor). Body segments do not support."""
        x, y, z = (float(v) for v in p_in_world)
        best = 0.0
        for o in self.scene.objects:
            if o.owner is not None or o.object_id == exclude or o.object_id in self._holds:
                continue
            V = self.scene.world_vertices(o.object_id)
            lo, hi = V.min(axis=0), V.max(axis=0)
            if lo[0] <= x <= hi[0] and lo[1] <= y <= hi[1] and hi[2] <= z + SUPPORT_SLACK_M:
                best = max(best, float(hi[2]))
        return best

    def _carry_held(self) -> None:
        """Held objects follow their hands (after the act stage, before the scene update)."""
        for h in list(self._holds.values()):
            a = self._agents.get(h.agent)
            if a is None or h.object_id not in self.scene:
                self._holds.pop(h.object_id, None)
                continue
            self.scene.set_pose(h.object_id, a.hand_frame_in_world(h.side) @ h.object2hand)

    def add_listener(self, listener) -> None:
        """Register an object with ``on_tick(world)`` and/or ``on_event(agent, event, name)``."""
        if not (callable(getattr(listener, "on_tick", None)) or callable(getattr(listener, "on_event", None))):
            raise ValueError(f"a listener needs an on_tick or on_event method, got {listener!r}")
        self._listeners.append(listener)
        self._tell_memory_logs()

    def remove_listener(self, listener) -> None:
        self._listeners.remove(listener)
        self._tell_memory_logs()

    def _tell_memory_logs(self) -> None:
        """The agents' sink drops body-segment events unless a listener hears events: tell the logs
        (while none does, memory does not make them; from the first listener on it does)."""
        drops = not any(callable(getattr(li, "on_event", None)) for li in self._listeners)
        self.hears_events = not drops
        for log in self._memory_logs:
            log.drops_segments = drops

    def notify_event(self, agent: str, event, object_name: str | None) -> None:
        """Pass an agent's memory event to the listeners."""
        for li in self._listeners:
            f = getattr(li, "on_event", None)
            if f is not None:
                f(agent, event, object_name)

    # ------------------------------------------------------------------ building
    def add_object(
        self,
        name: str,
        shape: str,
        *,
        position=(0.0, 0.0, 0.0),
        heading_deg: float | None = None,
        quaternion=None,
        rpy_deg=None,
        scale=None,
        colour=None,
        object_id: int | None = None,
        **size,
    ) -> int:
        """Add an object; returns its id. ``shape`` is box(extents), sphere(radius),
        cylinder(radius, height), capsule(p0, p1, radius) or mesh(path). ``position`` is the
        object's origin in the world (m; a primitive's centre, a mesh file's own origin).

        Orientation, at most one of: ``heading_deg`` (about world z), ``quaternion`` (w, x, y, z),
        ``rpy_deg`` (roll, pitch, yaw: extrinsic x, then y, then z; see
        :mod:`eyehand.scene.placement`). ``scale`` (mesh only): a positive factor or three, per
        object axis. ``colour``: ``"#rrggbb"`` or three floats in [0, 1], for the viewer.

        ``name``: see :func:`eyehand.validate.check_name` (it becomes file and node names); not an
        agent's name, and not the name of an object removed earlier (one name, one object per run).
        Every |coordinate| of ``position`` is at most ``WORLD_LIMIT_M`` (1e4 m)."""
        from ..scene.placement import rotation_from

        check_name("object", name)  # names become file and node names: no '/', '..', escapes
        if name in self._agents:
            raise ValueError(f"object name {name!r} is an agent's name: a look target {name!r} would be ambiguous")
        if name in self._removed:  # one name, one object for the whole run (exports track objects by name)
            raise ValueError(
                f"object name {name!r} belonged to an object removed earlier in this world; "
                f"give the new object another name"
            )
        pos = check_world_point("position", position, (3,))
        if heading_deg is None and quaternion is None and rpy_deg is None:
            heading_deg = 0.0  # rot_z(0), as before orientations existed: runs stay bit for bit
        try:
            R = rotation_from(heading_deg=heading_deg, quaternion=quaternion, rpy_deg=rpy_deg)
        except ValueError as exc:
            raise ValueError(f"object {name!r}: {exc}") from None
        T = transform(R, pos)
        if scale is not None and shape != "mesh":
            raise ValueError(
                f"object {name!r}: scale = {scale!r} applies to shape 'mesh' only; give a {shape}'s size directly"
            )
        s = self.scene
        look = {"name": name, "object_id": object_id, "colour": colour}
        try:
            if shape == "box":
                return s.add_box(size.pop("extents"), T, **look, **size)
            if shape == "sphere":
                return s.add_sphere(size.pop("radius"), T, **look, **size)
            if shape == "cylinder":
                return s.add_cylinder(size.pop("radius"), size.pop("height"), T, **look, **size)
            if shape == "capsule":
                return s.add_capsule(size.pop("p0"), size.pop("p1"), size.pop("radius"), T, **look, **size)
            if shape == "mesh":
                return s.add_mesh(size.pop("path"), T, scale=scale, **look, **size)
        except KeyError as exc:
            raise ValueError(f"object {name!r} of shape {shape!r} needs the size parameter {exc.args[0]!r}") from None
        except TypeError as exc:
            raise ValueError(f"object {name!r}: bad parameters {sorted(size)}: {exc}") from None
        raise ValueError(f"unknown shape {shape!r} for object {name!r}; known: box, sphere, cylinder, capsule, mesh")

    def _object_named_in_scene(self, name: str) -> bool:
        try:
            self.scene.by_name(name)  # the scene's name table: no scan of every object per agent added
        except ValueError:
            return False
        return True

    def add_agent(
        self, name: str, *, memory: str | MemoryModel = "layered", attention: str = "passive", **kwargs
    ) -> Agent:
        """Add an agent. ``memory``: ``"layered"`` (default), ``"iconic"`` or a
        :class:`~eyehand.memory.base.MemoryModel`; ``attention``: its level; the other keyword
        arguments are :class:`~eyehand.world.agent.Agent`'s (``height`` m, ``position`` (x, y) m,
        ``heading`` rad, ``posture_name``, ``hand``, ``params``, ``upper_arm``, ``forearm``).
        ``name`` as for :meth:`add_object` (it names ``NAME.bvh``), not an object's name;
        ``position`` within ``WORLD_LIMIT_M``."""
        check_name("agent", name)
        if name in self._agents:
            raise ValueError(f"an agent named {name!r} already exists")
        if name in self._removed or self._object_named_in_scene(name):
            raise ValueError(f"agent name {name!r} is an object's name: a look target {name!r} would be ambiguous")
        if kwargs.get("position") is not None:
            check_world_point("position", kwargs["position"], (2,))
        level = check_level(attention).value  # before anything is added
        mem = self._make_memory(memory, name)
        child = self._seedseq.spawn(1)[0]  # child streams in creation order: same scenario, same streams
        agent = Agent(self, name, memory=mem, rng=np.random.default_rng(child), **kwargs)
        for cap in agent.model.capsules:  # every segment name free before any is added
            seg = f"{name}/{cap.segment}"
            if not self._object_named_in_scene(seg):
                continue
            raise ValueError(f"object name {seg!r} is taken: agent {name!r} needs it for a body segment")
        ids, frames = [], []
        for cap in agent.model.capsules:
            oid = self.scene.add_capsule(
                cap.p0,
                cap.p1,
                cap.radius,
                agent.frames2world[cap.frame],
                name=f"{name}/{cap.segment}",
                owner=(name, cap.segment),
            )
            ids.append(oid)
            frames.append(cap.frame)
            if cap.segment == "head":
                agent.head_id = oid
        agent.body_ids = np.asarray(ids, dtype=np.int64)
        agent.body_frames = np.asarray(frames, dtype=np.int64)
        self._agents[name] = agent
        self._topologies[name] = (agent.model.joint_parent.tobytes(), agent.model.joint_axis.tobytes())
        self.scheduler.register(name, level)
        return agent

    def agent(self, name: str) -> Agent:
        try:
            return self._agents[name]
        except (KeyError, TypeError):
            raise ValueError(f"unknown agent {name!r}; agents: {', '.join(self._agents) or '(none)'}") from None

    def move_object(self, name: str, position, heading_deg: float | None = None) -> None:
        """Teleport an object (a barman moving the glass). Agents' beliefs do not follow. A held
        object is let go first (the hand is empty afterwards)."""
        oid = self.object_named(name).object_id
        pos = check_finite_array("position", position, (3,))
        if oid in self._holds:
            self.release(oid, settle=False)
        T = self.scene.pose(oid)
        T[:3, 3] = pos
        if heading_deg is not None:
            T[:3, :3] = rot_z(np.radians(float(check_finite_array("heading_deg", heading_deg, ()))))
        self.scene.set_pose(oid, T)

    def remove_object(self, name: str) -> None:
        """Remove an object (the barman takes the glass). Agents' memories keep their beliefs."""
        obj = self.object_named(name)
        if obj.owner is not None:  # the body would lose a segment and every later tick fail
            raise ValueError(
                f"{name!r} is a body segment of agent {obj.owner[0]!r}, not an object: it cannot be removed"
            )
        if obj.object_id not in self.scene:
            raise ValueError(f"object {name!r} was already removed")
        if obj.object_id in self._holds:  # the hand lets go first
            self.release(obj.object_id, settle=False)
        self._removed[obj.name] = obj
        self.scene.remove(obj.object_id)

    # ------------------------------------------------------------------ vision off (lights out, blindfolds)
    def set_vision(self, on: bool, agent: str | None = None) -> None:
        """Lights on or out for every agent (``agent`` None), or one agent's blindfold on or off.
        While an agent's vision is off it takes no looks: nothing enters its memory by sight."""
        if not isinstance(on, (bool, np.bool_)):
            raise TypeError(f"on must be a bool, got {on!r}")
        if agent is None:
            self._lights = bool(on)
            return
        self.agent(agent)  # a known agent
        if on:
            self._blindfolded.discard(agent)
        else:
            self._blindfolded.add(agent)

    def vision_on(self, agent: str) -> bool:
        """Can ``agent`` see now (the lights are on and it is not blindfolded)?"""
        return self._lights and agent not in self._blindfolded

    def knock_over(self, name: str, heading_deg: float = 0.0, level_db: float = DROPPED_DB) -> None:
        """``name`` falls over toward the world heading ``heading_deg`` (0: +y, 90: +x): its up axis
        turned 90 degrees down onto what is under it, with a clatter (an impact sound)."""
        obj = self.object_named(name)
        oid = obj.object_id
        if oid not in self.scene:
            raise ValueError(f"object {name!r} has left the scene")
        if oid in self._holds:
            raise ValueError(f"object {name!r} is held: it cannot fall")
        h = np.radians(float(check_finite_array("heading_deg", heading_deg, ())))
        d = np.array([np.sin(h), np.cos(h), 0.0])
        T = self.scene.pose(oid)
        centre = T[:3, :3] @ np.asarray(obj.mesh.center) + T[:3, 3]
        R = rot_axis_angle(np.cross([0.0, 0.0, 1.0], d), np.pi / 2) @ T[:3, :3]
        p = centre - R @ np.asarray(obj.mesh.center)  # about its centre
        V = obj.mesh.vertices @ R.T + p
        top = self.support_height([centre[0], centre[1], V[:, 2].min()], exclude=oid)
        p[2] += top - V[:, 2].min()
        self.scene.set_pose(oid, transform(R, p))
        self.emit_sound(level_db, 0.5, source=name, kind="impact")

    def emit_sound(
        self, level_db: float, duration: float, *, source: str | None = None, position=None, kind: str = "other"
    ) -> Sound:
        """A sound now: from ``source`` (an object's centre or an agent's head, by name) and/or at a
        world ``position`` (3,) m (where it sounds, when the source's centre is not: footsteps);
        ``level_db`` dB SPL at 1 m; ``duration`` s; ``kind`` speech, impact, footstep or other.
        Agents hear it from the next perceive stage on."""
        source_id = 0
        if source is None and position is None:
            raise ValueError("a sound needs a source (an object or agent name) or a position")
        if source is not None:
            if source in self._agents:
                a = self._agents[source]
                source_id, p = a.head_id, a.eye2world[:3, 3]
            else:
                obj = self.object_named(source)
                if obj.object_id not in self.scene:
                    raise ValueError(f"sound source {source!r} has left the scene")
                source_id, p = obj.object_id, self.scene.pose(obj.object_id)[:3, 3]
        if position is not None:
            p = check_world_point("position", position, (3,))
        return self.sounds.add(
            Sound(
                (float(p[0]), float(p[1]), float(p[2])),
                level_db,
                self.time,
                duration,
                kind,
                source or "",
                int(source_id),
            )
        )

    def object_named(self, name: str):
        """A scene object by name, including one that was removed (agents may remember it)."""
        if not isinstance(name, str):
            raise ValueError(f"object name must be a string, got {name!r}")
        try:
            return self.scene.by_name(name)
        except (KeyError, ValueError):
            if name in self._removed:
                return self._removed[name]
            known = [o.name for o in self.scene.objects if o.owner is None]
            raise ValueError(f"unknown object {name!r}; objects: {', '.join(known) or '(none)'}") from None

    def object_by_id(self, object_id: int):
        """A scene object by id, including one that was removed (None if there never was one)."""
        if object_id in self.scene:
            return self.scene.get(object_id)
        for obj in self._removed.values():
            if obj.object_id == object_id:
                return obj
        return None

    def name_of(self, object_id: int) -> str | None:
        """The name of an object id, including removed objects (None if unknown)."""
        obj = self.object_by_id(object_id)
        return None if obj is None else obj.name

    # ------------------------------------------------------------------ running
    def step(self) -> None:
        """One staged tick: script, perceive, decide, act, update the scene, tell the listeners."""
        t = self.time
        cost = self.stage_seconds
        self.script.run_due(t)
        if self.sounds.sounds:  # propagation, localisation, orienting, memory of what was heard
            th = _clock()
            self.sounds.deliver(self, t)
            cost["hearing"] += _clock() - th
        agents = list(self._agents.values())
        self._perceive(self._looking(self.scheduler.due(self.steps)), t)
        self.geometry.tick(t)
        t0 = _clock()
        for a in agents:
            a.decide(t)
        t1 = _clock()
        cost["behaviour"] += t1 - t0
        t_next = t + self.dt
        for a in agents:
            a.act(t_next)
        self._pose_moving([a for a in agents if a.state.pose_due], t_next)
        t2 = _clock()
        for a in agents:
            a.update_memory_frame()
        t3 = _clock()
        if self._holds:
            self._carry_held()
        self.update_scene()
        cost["motion"] += t2 - t1
        cost["memory"] += t3 - t2
        cost["scene"] += _clock() - t3
        self.steps += 1
        self.time = self.steps * self.dt  # no accumulated round-off
        for li in self._listeners:
            f = getattr(li, "on_tick", None)
            if f is not None:
                f(self)

    def _pose_moving(self, movers: list[Agent], t_next: float) -> None:
        """Forward kinematics and view frames of this tick's moving bodies, one kernel call per
        body topology (the same arithmetic per body as ``forward_kinematics``), then each agent's
        contact guard (``Agent.posed``)."""
        groups: dict[tuple, list[Agent]] = {}
        for a in movers:
            groups.setdefault(self._topologies[a.name], []).append(a)
        for group in groups.values():
            m = group[0].model
            F = forward_kinematics_bodies(
                m.joint_parent,
                m.joint_axis,
                np.stack([a.model.joint_origin for a in group]),
                np.stack([a.state.q for a in group]),
                np.stack([a.state.root2world for a in group]),
            )
            E = eye2world_bodies(m.segments["eye_r"], m.segments["eye_l"], F)
            for i, a in enumerate(group):
                a.state.frames2world[:] = F[i]
                a.posed(t_next, E[i])

    def run(self, seconds: float, progress: Callable[[], None] | None = None) -> None:
        """Advance by ``seconds`` of simulated time (rounded to whole ticks)."""
        n = int(round(check_nonnegative("seconds", seconds) / self.dt))
        for _ in range(n):
            self.step()
            if progress is not None:
                progress()

    def run_until(self, condition: Callable[[World], bool], timeout: float) -> bool:
        """Step until ``condition(world)`` is true or ``timeout`` simulated seconds pass."""
        end = self.time + check_nonnegative("timeout", timeout)
        while self.time < end - 1e-12:
            if condition(self):
                return True
            self.step()
        return bool(condition(self))

    def _looking(self, due: Sequence[Hashable]) -> list[Agent]:
        """The agents that look this tick: those the attention schedule says, unless their eyes
        are in flight (saccadic suppression: they look as soon as the eyes land instead)."""
        out = []
        names = set(due)
        deferred = self._deferred_looks
        for name in due:
            a = self._agents[str(name)]  # the scheduler's keys are the agents' names
            if a.params.saccadic_suppression and a.gaze.in_saccade:
                deferred.add(a.name)
            else:
                deferred.discard(a.name)
                out.append(a)
        if deferred:
            for a in self._agents.values():  # in agent order, as before
                if a.name in deferred and a.name not in names and not a.gaze.in_saccade:
                    deferred.discard(a.name)
                    out.append(a)
        if not self._lights or self._blindfolded:  # vision off: no look, nothing enters memory by sight
            out = [a for a in out if self.vision_on(a.name)]
        return out

    def _perceive(self, due: list[Agent], t: float) -> None:
        """Render the due agents' views (in parallel when threads > 1), then update their memories
        in order. (Memory updates overlapping the renders were tried: the main thread's Python and
        the workers' glue then contend for the GIL, and the stage got slower.)"""
        cost = self.stage_seconds
        if not due:
            return
        t0 = _clock()
        percepts: list[Any]
        if self.threads == 1 or len(due) < 2:
            percepts = [a.look(t) for a in due]
        else:
            if self._pool is None:
                self._pool = ThreadPoolExecutor(max_workers=self.threads - 1, thread_name_prefix="eyehand-vision")
            self.scene.packed()  # build shared packed geometry once, before the threads read it
            k = self.threads
            groups = [due[i::k] for i in range(k)]

            def work(group, eyes):
                return [a.look(t, eyes) for a in group]

            futures = [self._pool.submit(work, g, e) for g, e in zip(groups[1:], self._worker_eyes)]
            results = [work(groups[0], self._eyes)] + [f.result() for f in futures]
            percepts = [None] * len(due)
            for i, r in enumerate(results):
                percepts[i::k] = r
        t1 = _clock()
        for a, p in zip(due, percepts):
            a.perceive(t, p)
        cost["vision"] += t1 - t0
        cost["memory"] += _clock() - t1

    def close(self) -> None:
        """Stop the vision worker threads (also done when the world is garbage collected)."""
        if self._pool is not None:
            self._pool.shutdown(wait=True)
            self._pool = None

    def __del__(self):
        pool = getattr(self, "_pool", None)
        if pool is not None:
            pool.shutdown(wait=False)

    def update_scene(self) -> None:
        """Copy the bodies that moved into the scene (the world does it every tick; call it after
        posing agents by hand, e.g. with ``set_gaze_now``, before the first tick)."""
        ids = []
        poses = []
        for a in self._agents.values():
            if a.moved:
                ids.append(a.body_ids)
                poses.append(a.frames2world[a.body_frames])
        if ids:
            self.scene.set_poses(np.concatenate(ids), np.concatenate(poses))

    def _make_memory(self, kind, agent_name: str) -> MemoryModel:
        names = self.name_of

        def to_agent(ev):  # every event, those of mark_interest included, reaches the agent's list
            self._agents[agent_name].record_event(ev)

        to_agent.delivers_to_agent = True  # type: ignore[attr-defined]  # Agent.perceive: no second copy

        known = self._body_items

        def body_of(oid):  # a segment -> (owner, the body's head id: one memory item per body)
            if oid in known:  # a segment is never removed (its id stays its own): asked once per world
                return known[oid]
            obj = self.object_by_id(oid)
            if obj is None or obj.owner is None:
                return None
            a = self._agents.get(obj.owner[0])
            if a is None or not a.head_id:  # the body is still being built: ask again later
                return obj.owner[0], oid
            known[oid] = out = (obj.owner[0], a.head_id)
            return out

        if kind in ("iconic", "layered"):
            log = EventLog(to_agent, keep=False)
            log.drops_segments = not self.hears_events  # as _tell_memory_logs sets the others
            self._memory_logs.append(log)
            model = IconicMemory if kind == "iconic" else LayeredMemory
            return model(names=names, events=log, agent=agent_name, bodies=body_of)
        if isinstance(kind, MemoryModel):
            return kind
        raise ValueError(f"memory must be 'iconic', 'layered' or a memory model object, got {kind!r}")

    def summary(self) -> dict:
        return {
            "seed": self.seed,
            "dt": self.dt,
            "time": round(self.time, 6),
            "steps": self.steps,
            "agents": {n: a.summary() for n, a in self._agents.items()},
            "event_truth": None if self.event_truth is None else self.event_truth.summary(),
        }
