"""The live viewer: a running :class:`~eyehand.world.World` drawn in the browser with viser.

Threads. :meth:`LiveViewer.run` is the simulation thread: each wall-clock frame it executes the
commands the GUI queued, advances the world by whole ticks (at most ``max_ticks_per_frame``), and
sends the changed poses and images to every connected browser in one atomic batch. GUI callbacks
(viser's threads) only enqueue commands, so the world is only ever touched by one thread.
Browsers may come and go: the loop does not wait for any of them.
"""

from __future__ import annotations

import html
import re
import time
from typing import Any

import numpy as np

from .commands import (
    MOVE_LIMITS,
    CommandQueue,
    checked_name,
    checked_number,
    checked_position,
)
from .images import (
    VIEW2CAMERA_OPENCV,
    depth_grey,
    false_colour,
    frustum_shape,
    ghost_opacity,
    ticks_this_frame,
    wxyz_position,
)
from .senses import LEGEND, PARTIAL_COLOR, SenseMarks, marks_from_rows

FRAME_RATE = 30.0
"""Wall-clock frames per second the loop aims at."""
MAX_TICKS_PER_FRAME = 4
"""Most simulation ticks per wall frame: with dt = 1/60 s at 30 frames/s the simulation runs at
most 2x real time; when ticks or the browser are slower, simulated time slows down instead of
piling up (no spiral)."""
SPEED_RANGE = (0.1, 4.0)
RAY_LENGTH = 1.5  # m, the drawn gaze ray
PALETTE = ((230, 120, 80), (80, 150, 230), (110, 190, 90), (200, 110, 200), (220, 190, 70), (90, 200, 200))
OBJECT_COLOR = (160, 170, 190)
GOAL_COLOR = (255, 40, 40)


MAX_SHOWN_CHARS = 200
"""Longest user string the panel shows (names, messages, replayed columns), as in error messages;
longer ones are cut with "...", so one huge value cannot be resent to every browser each frame."""
_CONTROL = re.compile(r"[\x00-\x1f\x7f-\x9f]")


def shown(text, limit: int = MAX_SHOWN_CHARS) -> str:
    """``str(text)`` cut to ``limit`` characters, control characters replaced by U+FFFD."""
    s = str(text)
    s = s if len(s) <= limit else s[: limit - 3] + "..."
    return _CONTROL.sub("\ufffd", s)


def _md(text) -> str:
    """Escape a user string (agent or object name, anything read from a run folder) for the
    markdown panel, which renders raw HTML: cut, then HTML- and markdown-escaped."""
    s = html.escape(shown(text), quote=False)
    for ch in "\\`*_[]#|~":
        s = s.replace(ch, "\\" + ch)
    return s


def object_colour(o) -> tuple[int, int, int]:
    """An object's own colour (``colour`` key, or its mesh file's), else the viewer default."""
    return OBJECT_COLOR if o.colour is None else tuple(round(255 * c) for c in o.colour)


def is_partial(belief) -> bool:
    """Is a belief in the ``partial`` state (last seen with its image box cut)?"""
    return str(getattr(belief.visibility, "value", belief.visibility)) == "partial"


def request_state(agent, t: float) -> tuple[str, str, str]:
    """(phase, status, target) of an agent's current or latest reach request, as telemetry does."""
    r = agent.active_request or (agent.requests[-1] if agent.requests else None)
    if r is None:
        return "idle", "-", "-"
    phase = r.phase_at(t)
    status = "running" if r.status is None else r.status.value
    return phase, status, r.target


def run_frames(viewer, stop=None, max_frames: int | None = None) -> None:
    """Call ``viewer.frame(wall_dt)`` at ``viewer.frame_rate`` until ``stop`` is set or
    ``max_frames`` frames ran (the live and the replay viewer share this loop)."""
    period = 1.0 / viewer.frame_rate
    last = time.perf_counter()
    count = 0
    while (stop is None or not stop.is_set()) and (max_frames is None or count < max_frames):
        now = time.perf_counter()
        viewer.frame(now - last)
        last = now
        count += 1
        spare = period - (time.perf_counter() - now)
        if spare > 0:
            (stop.wait if stop is not None else time.sleep)(spare)


class LiveViewer:
    """Draw and drive one world in a viser server.

    Parameters
    ----------
    world : World
        Built and ready (``eyehand.scenarios.build_world``); best with ``record=False`` so a long
        session does not accumulate telemetry.
    server : viser.ViserServer
    title : str
        Scenario name shown in the panel.
    duration : float, optional
        The scenario's duration, s (shown; the world keeps running after it).
    wait_for_client : bool
        Start paused and run from the moment the first browser connects (so the start of the
        scenario is not missed); after that the simulation runs whether browsers come or go.
    """

    def __init__(
        self,
        world,
        server,
        *,
        title: str = "",
        duration: float | None = None,
        frame_rate: float = FRAME_RATE,
        max_ticks_per_frame: int = MAX_TICKS_PER_FRAME,
        wait_for_client: bool = False,
    ):
        self.world = world
        self.server = server
        self.title = title
        self.duration = duration
        self.frame_rate = float(frame_rate)
        self.max_ticks_per_frame = int(max_ticks_per_frame)
        self.commands = CommandQueue()
        self.paused = bool(wait_for_client)
        self.waiting = bool(wait_for_client)
        self.speed = 1.0
        self.selected = next(iter(world.agents), None)
        self.target: str | None = None  # object of the object dropdown (where the gizmo sits)
        self.gizmo_on = False
        self.dragging = False
        self.raw_codec = False
        self.message = ""
        self.frames = 0
        self.capped_frames = 0
        self._debt = 0.0
        self._pending_steps = 0
        self._rate = (time.perf_counter(), world.time, 1.0)  # for the measured sim/wall rate
        self._objects: dict[int, list] = {}  # id -> [handle, last pose]
        self._bodies: dict[int, Any] = {}
        self._body_last: dict[str, np.ndarray] = {}
        self._eyes: dict[str, Any] = {}
        self._goals: dict[str, Any] = {}
        self._goal_labels: dict[str, Any] = {}
        self._ghosts: dict[int, list] = {}  # id -> [handle, last position, last opacity]
        self._ghost_owner = None
        self._shown_percept: tuple | None = (None, None, None)
        from ..world.telemetry import SENSE_COLUMNS, SenseLog

        self._sense_columns = SENSE_COLUMNS
        self._sense_log = SenseLog(world)  # sounds, heard, touches from now on (drained every frame)
        world.add_listener(self._sense_log)
        self.senses = SenseMarks(server.scene, {name: PALETTE[k % len(PALETTE)] for k, name in enumerate(world.agents)})
        self._build_scene()
        self._build_gui()
        self.draw()

    # ------------------------------------------------------------------ names the page offers
    def object_names(self) -> list[str]:
        """Non-body objects now in the scene (the reach / look / drag targets)."""
        return [o.name for o in self.world.scene.objects if o.owner is None]

    def _object_by_id(self, oid):
        """A scene object by id, including one that was removed (memory may still hold it)."""
        return self.world.object_by_id(oid)

    # ------------------------------------------------------------------ building
    def _build_scene(self) -> None:
        sc = self.server.scene
        w = self.world
        sc.add_grid("/floor", width=12.0, height=12.0, plane="xy", cell_size=0.5)
        for o in w.scene.objects:
            if o.owner is None:
                self._add_object(o)
        cam = w.camera
        fov, aspect = frustum_shape(cam)
        q_cam, _p = wxyz_position(
            np.block([[VIEW2CAMERA_OPENCV, np.zeros((3, 1))], [np.zeros((1, 3)), np.ones((1, 1))]])
        )
        for k, (name, a) in enumerate(w.agents.items()):
            color = PALETTE[k % len(PALETTE)]
            for oid in a.body_ids:
                o = w.scene.get(int(oid))
                q, p = wxyz_position(w.scene.pose(int(oid)))
                self._bodies[int(oid)] = sc.add_mesh_simple(
                    f"/bodies/a{k}/s{int(oid)}", o.mesh.vertices, o.mesh.faces, color=color, wxyz=q, position=p
                )
            self._body_last[name] = a.frames2world[a.body_frames].copy()
            q, p = wxyz_position(a.eye2world)
            eye = sc.add_frame(f"/eyes/a{k}", show_axes=False, wxyz=q, position=p)
            sc.add_line_segments(
                f"/eyes/a{k}/ray", np.array([[[0.0, 0.0, 0.0], [0.0, RAY_LENGTH, 0.0]]]), colors=color, thickness=0.006
            )
            sc.add_camera_frustum(
                f"/eyes/a{k}/frustum", fov=fov, aspect=aspect, scale=0.15, color=color, thickness=0.004, wxyz=q_cam
            )
            self._eyes[name] = eye
            self._goals[name] = sc.add_icosphere(f"/goals/a{k}", radius=0.018, color=GOAL_COLOR, visible=False)
            self._goal_labels[name] = sc.add_label(
                f"/goals/a{k}/label", "", position=(0.0, 0.0, 0.04), font_screen_scale=0.7
            )
        self._gizmo = sc.add_transform_controls(
            "/gizmo", scale=0.3, disable_rotations=True, translation_limits=MOVE_LIMITS, visible=False
        )

        @self._gizmo.on_update
        def _(event) -> None:
            phase = getattr(event, "phase", "update")
            if phase in ("start", "end"):
                self.commands.put("drag", phase)
            self.commands.put("move", tuple(float(v) for v in event.target.position))

        # a view from behind and above the agents, toward the objects
        objs = [w.scene.pose(o.object_id)[:3, 3] for o in w.scene.objects if o.owner is None]
        look = np.mean(objs, axis=0) if objs else np.array([0.0, 0.5, 0.8])
        roots = [a.root2world[:3, 3] for a in w.agents.values()]
        base = np.mean(roots, axis=0) if roots else look - np.array([0.0, 1.0, 0.0])
        d = base[:2] - look[:2]
        d = d / max(np.linalg.norm(d), 1e-6)
        side = np.array([d[1], -d[0]])  # to the agents' right
        eye = np.array([look[0] + 1.9 * d[0] + 0.9 * side[0], look[1] + 1.9 * d[1] + 0.9 * side[1], look[2] + 1.1])
        self.server.initial_camera.position = tuple(float(v) for v in eye)
        self.server.initial_camera.look_at = tuple(float(v) for v in look)

    def _add_object(self, o) -> None:
        q, p = wxyz_position(self.world.scene.pose(o.object_id))
        h = self.server.scene.add_mesh_simple(
            f"/objects/o{o.object_id}", o.mesh.vertices, o.mesh.faces, color=object_colour(o), wxyz=q, position=p
        )
        self._objects[o.object_id] = [h, self.world.scene.pose(o.object_id)]

    def _build_gui(self) -> None:
        gui = self.server.gui
        put = self.commands.put
        agents = list(self.world.agents) or ["(no agent)"]
        objects = self.object_names() or ["(no object)"]
        self.target = objects[0] if self.object_names() else None
        self.status_md = gui.add_markdown("starting")
        with gui.add_folder("Simulation"):
            self.pause_cb = gui.add_checkbox("Paused", initial_value=self.paused)
            self.step_btn = gui.add_button("Step one tick")
            self.speed_sl = gui.add_slider("Speed", min=SPEED_RANGE[0], max=SPEED_RANGE[1], step=0.1, initial_value=1.0)
        with gui.add_folder("Agent"):
            self.agent_dd = gui.add_dropdown("Agent", agents, initial_value=self.selected or agents[0])
            self.object_dd = gui.add_dropdown("Object", objects)
            self.reach_btn = gui.add_button("Reach for object")
            self.look_btn = gui.add_button("Look at object")
            self.forget_btn = gui.add_button("Forget everything")
            self.gizmo_cb = gui.add_checkbox("Drag object (gizmo)", initial_value=False)
        with gui.add_folder("Eye of the selected agent"):
            self.raw_cb = gui.add_checkbox("Raw codec bytes", initial_value=False)
            cam = self.world.camera
            blank = np.zeros((cam.height, cam.width, 3), dtype=np.uint8)
            self.ids_img = gui.add_image(blank, label="false colour (ids)", format="png")
            self.depth_img = gui.add_image(blank, label="depth", format="png")
        with gui.add_folder("Legend", expand_by_default=False):
            self.legend_md = gui.add_markdown(LEGEND)

        # callbacks: enqueue only (event.client is None for our own server-side assignments)
        def from_client(fn):
            def cb(event):
                if event.client is not None:
                    fn(event)

            return cb

        self.pause_cb.on_update(from_client(lambda e: put("pause", bool(e.target.value))))
        self.step_btn.on_click(from_client(lambda e: put("step")))
        self.speed_sl.on_update(from_client(lambda e: put("speed", e.target.value)))
        self.agent_dd.on_update(from_client(lambda e: put("select", e.target.value)))
        self.object_dd.on_update(from_client(lambda e: put("target", e.target.value)))
        self.reach_btn.on_click(from_client(lambda e: put("reach", self.agent_dd.value, self.object_dd.value)))
        self.look_btn.on_click(from_client(lambda e: put("look", self.agent_dd.value, self.object_dd.value)))
        self.forget_btn.on_click(from_client(lambda e: put("forget", self.agent_dd.value)))
        self.gizmo_cb.on_update(from_client(lambda e: put("gizmo", bool(e.target.value))))
        self.raw_cb.on_update(from_client(lambda e: put("raw", bool(e.target.value))))
        if self.waiting:
            self.server.on_client_connect(lambda client: put("connected"))
        guard = getattr(self.server, "eyehand_guard", None)
        if guard is not None:  # clients may set these values and drag the gizmo, nothing else
            for h in (
                self.pause_cb,
                self.step_btn,
                self.speed_sl,
                self.agent_dd,
                self.object_dd,
                self.reach_btn,
                self.look_btn,
                self.forget_btn,
                self.gizmo_cb,
                self.raw_cb,
            ):
                guard.expose(h)
            guard.expose_gizmo("/gizmo")

    # ------------------------------------------------------------------ commands (sim thread)
    def execute(self, cmd) -> None:
        """Run one command against the world (simulation thread only); bad values are reported."""
        w = self.world
        k, a = cmd.kind, cmd.args
        try:
            if k == "pause":
                self.paused = bool(a[0])
                self.waiting = False
            elif k == "connected":
                if self.waiting:  # the first browser starts the run
                    self.waiting = False
                    self.paused = False
            elif k == "step":
                self.paused = True
                self.waiting = False
                self._pending_steps += 1
            elif k == "speed":
                self.speed = checked_number(a[0], *SPEED_RANGE, "speed")
            elif k == "select":
                self.selected = checked_name(a[0], set(w.agents), "agent")
            elif k == "target":
                self.target = checked_name(a[0], set(self.object_names()), "object")
                self._place_gizmo(force=True)
            elif k == "gizmo":
                self.gizmo_on = bool(a[0])
                self._place_gizmo(force=True)
            elif k == "drag":
                self.dragging = a[0] == "start"
            elif k == "move":
                if self.gizmo_on and self.target in self.object_names():
                    w.move_object(self.target, checked_position(a[0]))
            elif k in ("reach", "look"):
                agent = w.agent(checked_name(a[0], set(w.agents), "agent"))
                name = checked_name(a[1], set(self.object_names()), "object")
                if k == "reach":
                    agent.reach(name)
                    self.message = f"{agent.name}: reach for {name}"
                else:
                    agent.look_at(name)
                    self.message = f"{agent.name}: look at {name}"
            elif k == "forget":
                agent = w.agent(checked_name(a[0], set(w.agents), "agent"))
                agent.forget()
                self.message = f"{agent.name}: forgot everything"
            elif k == "raw":
                self.raw_codec = bool(a[0])
                self._shown_percept = (None, None, None)
        except (ValueError, IndexError, TypeError) as exc:
            self.message = shown(f"ignored {k}: {exc}")
        if self.pause_cb.value != self.paused:
            self.pause_cb.value = self.paused

    def _place_gizmo(self, force: bool = False) -> None:
        g = self._gizmo
        names = self.object_names()
        on = self.gizmo_on and self.target in names
        if g.visible != on:
            g.visible = on
        if on and not self.dragging:
            p = self.world.scene.pose(self.world.scene.by_name(self.target).object_id)[:3, 3]
            if force or np.max(np.abs(np.asarray(g.position) - p)) > 1e-4:
                g.position = tuple(float(v) for v in p)

    # ------------------------------------------------------------------ the loop
    def frame(self, wall_dt: float) -> int:
        """One wall-clock frame: commands, up to ``max_ticks_per_frame`` ticks, drawing.
        Returns the number of ticks run."""
        for cmd in self.commands.drain():
            self.execute(cmd)
        w = self.world
        if self.paused:
            n = min(self._pending_steps, self.max_ticks_per_frame)
            self._pending_steps -= n
            self._debt = 0.0
        else:
            self._pending_steps = 0
            n, self._debt, capped = ticks_this_frame(self._debt, wall_dt, self.speed, w.dt, self.max_ticks_per_frame)
            self.capped_frames += int(capped)
        for _ in range(n):
            w.step()
        self.frames += 1
        self.draw()
        return n

    def run(self, stop=None, max_frames: int | None = None) -> None:
        """Run frames at ``frame_rate`` until ``stop`` (a ``threading.Event``) is set, ``max_frames``
        frames ran, or KeyboardInterrupt."""
        run_frames(self, stop, max_frames)

    # ------------------------------------------------------------------ drawing
    def draw(self) -> None:
        """Send what changed since the last frame (one atomic batch for all clients)."""
        rows = self._sense_log.drain()
        if rows:
            cols = self._sense_columns
            self.senses.add(*marks_from_rows(dict(zip(cols, r)) for r in rows))
        with self.server.atomic():
            self._draw_objects()
            self._draw_bodies()
            self._draw_goals()
            self._draw_memory()
            self.senses.prune(self.world.time)
            self.senses.draw(self.world.time, self.selected)
            self._place_gizmo()
        self._draw_eye_images()
        self._draw_status()

    def _draw_objects(self) -> None:
        scene = self.world.scene
        present = {o.object_id for o in scene.objects if o.owner is None}
        for oid in present - set(self._objects):
            self._add_object(scene.get(oid))
        for oid, entry in self._objects.items():
            h, last = entry
            if oid not in present:
                if h.visible:
                    h.visible = False
                continue
            if not h.visible:
                h.visible = True
            T = scene.pose(oid)
            if not np.array_equal(T, last):
                h.wxyz, h.position = wxyz_position(T)
                entry[1] = T
        names = self.object_names()
        if names and tuple(names) != tuple(self.object_dd.options):
            self.object_dd.options = names
            if self.target not in names:
                self.target = names[0]

    def _draw_bodies(self) -> None:
        for name, a in self.world.agents.items():
            F = a.frames2world[a.body_frames]
            last = self._body_last[name]
            moved = np.nonzero(np.any(np.abs(F - last) > 1e-7, axis=(1, 2)))[0]
            if moved.size == 0:
                continue
            Q, P = wxyz_position(F[moved])
            for j, q, p in zip(moved, Q, P):
                h = self._bodies[int(a.body_ids[j])]
                h.wxyz, h.position = q, p
            last[moved] = F[moved]
        # the eyes can turn while the head stays still
        for name, a in self.world.agents.items():
            eye = self._eyes[name]
            q, p = wxyz_position(a.eye2world)
            if np.max(np.abs(np.asarray(eye.wxyz) - q)) > 1e-6 or np.max(np.abs(np.asarray(eye.position) - p)) > 1e-6:
                eye.wxyz, eye.position = q, p

    def _draw_goals(self) -> None:
        for name, a in self.world.agents.items():
            g = a.reach_goal_in_world
            h = self._goals[name]
            if g is None:
                if h.visible:
                    h.visible = False
                continue
            p = np.asarray(g, dtype=float)
            if not h.visible or np.max(np.abs(np.asarray(h.position) - p)) > 1e-5:
                h.position = tuple(float(v) for v in p)
                h.visible = True
            text = shown(f"{name}: {a.active_request.target} grasp point")
            if self._goal_labels[name].text != text:
                self._goal_labels[name].text = text

    def _draw_memory(self) -> None:
        """Ghosts of the selected agent's beliefs: its objects at the believed places, fading; a
        belief in the ``partial`` state is an amber wireframe."""
        sc = self.server.scene
        if self._ghost_owner != self.selected:
            for h, *_ in self._ghosts.values():
                h.remove()
            self._ghosts = {}
            self._ghost_owner = self.selected
        a = self.world.agents.get(self.selected)
        seen = set()
        if a is not None:
            color = PALETTE[list(self.world.agents).index(a.name) % len(PALETTE)]
            for oid in a.memory.known_ids():
                obj = self._object_by_id(oid)
                if obj is None or obj.owner is not None:
                    continue
                b = a.memory.believed(oid)
                p = a.believed_in_world(oid)
                if b is None or p is None:
                    continue
                seen.add(oid)
                op = round(ghost_opacity(self.world.time - b.time) / 0.05) * 0.05
                partial = is_partial(b)
                entry = self._ghosts.get(oid)
                if entry is None:
                    h = sc.add_mesh_simple(
                        f"/memory/o{oid}",
                        obj.mesh.vertices,
                        obj.mesh.faces,
                        color=PARTIAL_COLOR if partial else color,
                        wireframe=partial,
                        opacity=op,
                        position=tuple(float(v) for v in p),
                        cast_shadow=False,
                        receive_shadow=False,
                    )
                    self._ghosts[oid] = [h, p.copy(), op]
                    continue
                h, last_p, last_op = entry
                if h.wireframe != partial:
                    h.wireframe = partial
                    h.color = PARTIAL_COLOR if partial else color
                if not h.visible:
                    h.visible = True
                if np.max(np.abs(p - last_p)) > 1e-3:
                    h.position = tuple(float(v) for v in p)
                    entry[1] = p.copy()
                if abs(op - last_op) > 1e-9:
                    h.opacity = op
                    entry[2] = op
        for oid, (h, *_rest) in self._ghosts.items():
            if oid not in seen and h.visible:
                h.visible = False

    def _draw_eye_images(self) -> None:
        a = self.world.agents.get(self.selected)
        p = a.percept if a is not None else None
        key = (self.selected, id(p), self.raw_codec)
        if p is None or key == self._shown_percept:
            return
        self._shown_percept = key
        self.ids_img.image = false_colour(p.ids, spread=not self.raw_codec)
        self.depth_img.image = depth_grey(p.depth)

    def _draw_status(self) -> None:
        w = self.world
        now = time.perf_counter()
        t0, s0, rate = self._rate
        if now - t0 >= 1.0:
            rate = (w.time - s0) / (now - t0)
            self._rate = (now, w.time, rate)
        state = (
            "waiting for a browser"
            if self.waiting
            else "paused"
            if self.paused
            else f"running x{self.speed:.1f} (measured {rate:.2f})"
        )
        dur = f" of {self.duration:g} s" if self.duration is not None else ""
        lines = [f"**{_md(self.title)}** t = {w.time:.2f} s{dur}, {state}"]
        for name, a in w.agents.items():
            phase, status, target = request_state(a, w.time)
            mark = "&#9654; " if name == self.selected else ""
            n_mem = sum(1 for i in a.memory.known_ids() if (o := self._object_by_id(i)) is not None and o.owner is None)
            lines.append(
                f"{mark}**{_md(name)}** phase: {phase}, status: {status}, target: {_md(target)}, "
                f"attention: {a.attention}, remembers {n_mem} objects"
            )
        sel = w.agents.get(self.selected)
        if sel is not None and sel.requests:
            r = sel.requests[-1]
            steps = " > ".join(f"{ph.value} {t:.2f}" for t, ph in r.timeline)
            end = "" if r.status is None else f" = {r.status.value}"
            lines.append(
                f"{_md(sel.name)} reach {_md(r.target)} ({r.hand or '?'} hand) at {r.requested_at:.2f} s: {steps}{end}"
            )
        lines += [_md(x) for x in self.senses.shown(w.time)]
        if self.message:
            lines.append(f"*{_md(self.message)}*")
        text = "  \n".join(lines)
        if text != getattr(self, "_status_text", None):
            self.status_md.content = text
            self._status_text = text
