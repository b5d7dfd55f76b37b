"""The replay viewer: a recorded run (:mod:`eyehand.viewer.recording`) with a time slider.

Same threading rule as the live viewer: GUI callbacks enqueue, :meth:`ReplayViewer.run` (the one
playback thread) executes and draws.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..validate import TIME_EPS
from .commands import CommandQueue, checked_name, checked_number
from .images import VIEW2CAMERA_OPENCV, frustum_shape, wxyz_position
from .live import (
    FRAME_RATE,
    OBJECT_COLOR,
    PALETTE,
    RAY_LENGTH,
    SPEED_RANGE,
    _md,
    run_frames,
)
from .senses import LEGEND, PARTIAL_COLOR, SenseMarks

GHOST_OPACITY = 0.35  # beliefs.csv has no time-of-seeing: markers do not fade in a replay


class ReplayViewer:
    """Play a :class:`~eyehand.viewer.recording.Recording` in a viser server."""

    def __init__(self, recording, server, *, frame_rate: float = FRAME_RATE, wait_for_client: bool = False):
        from ..vision import Camera

        self.rec = recording
        self.server = server
        self.frame_rate = float(frame_rate)
        self.commands = CommandQueue()
        self.t = float(recording.times[0])
        self.playing = not wait_for_client
        self.speed = 1.0
        self.selected = next(iter(recording.agents), None)
        self.frames = 0
        self._k = None
        self._ghosts: dict[str, Any] = {}
        self._ghost_owner = None
        sc = server.scene
        sc.add_grid("/floor", width=12.0, height=12.0, plane="xy", cell_size=0.5)
        self._objects = []
        for i, o in enumerate(recording.objects):
            q, p = wxyz_position(o.poses[0])
            self._objects.append(
                (
                    o,
                    sc.add_mesh_simple(
                        f"/objects/o{i}",
                        o.vertices,
                        o.faces,
                        color=OBJECT_COLOR,
                        wxyz=q,
                        position=p,
                        visible=o.visible(0),
                    ),
                )
            )
        fov, aspect = frustum_shape(Camera())
        cam = np.eye(4)
        cam[:3, :3] = VIEW2CAMERA_OPENCV
        q_cam, _ = wxyz_position(cam)
        self._segments = []
        self._eyes = {}
        for k, (name, a) in enumerate(recording.agents.items()):
            color = PALETTE[k % len(PALETTE)]
            for j, s in enumerate(a.segments):
                q, p = wxyz_position(s.poses[0])
                self._segments.append(
                    (s, sc.add_mesh_simple(f"/bodies/a{k}/s{j}", s.vertices, s.faces, color=color, wxyz=q, position=p))
                )
            q, p = wxyz_position(a.eye2world[0])
            self._eyes[name] = (a, sc.add_frame(f"/eyes/a{k}", show_axes=False, wxyz=q, position=p))
            sc.add_line_segments(
                f"/eyes/a{k}/ray", np.array([[[0.0, 0.0, 0.0], [0.0, RAY_LENGTH, 0.0]]]), colors=color, thickness=0.006
            )
            sc.add_camera_frustum(
                f"/eyes/a{k}/frustum", fov=fov, aspect=aspect, scale=0.15, color=color, thickness=0.004, wxyz=q_cam
            )
        self.senses = SenseMarks(sc, {name: PALETTE[k % len(PALETTE)] for k, name in enumerate(recording.agents)})
        self.senses.add(recording.sounds, recording.heard, recording.touches)
        objs = [o.poses[0, :3, 3] for o in recording.objects if o.visible(0)]
        look = np.mean(objs, axis=0) if objs else np.array([0.0, 0.5, 0.8])
        server.initial_camera.position = (float(look[0]) + 1.0, float(look[1]) - 2.4, float(look[2]) + 1.4)
        server.initial_camera.look_at = tuple(float(v) for v in look)

        gui = server.gui
        put = self.commands.put
        t0, t1 = float(recording.times[0]), float(recording.times[-1])
        dt = recording.dt or (float(np.median(np.diff(recording.times))) if len(recording.times) > 1 else 0.01)
        dt = dt if dt > 0 else 0.01  # repeated times: any positive slider step
        # scene.glb's times are float32, beliefs.csv's rounded to 1 us: a sample is "at" a tick
        # within half a tick
        self._half_tick = max(0.5 * dt, TIME_EPS)
        self.status_md = gui.add_markdown("loading")
        with gui.add_folder("Replay"):
            self.play_cb = gui.add_checkbox("Playing", initial_value=self.playing)
            self.time_sl = gui.add_slider("Time (s)", min=t0, max=max(t1, t0 + dt), step=dt, initial_value=t0)
            self.speed_sl = gui.add_slider("Speed", min=SPEED_RANGE[0], max=SPEED_RANGE[1], step=0.1, initial_value=1.0)
            agents = list(recording.agents) or ["(no agent)"]
            self.agent_dd = gui.add_dropdown("Agent", agents)
        with gui.add_folder("Legend", expand_by_default=False):
            self.legend_md = gui.add_markdown(LEGEND)

        def from_client(fn):
            def cb(event):
                if event.client is not None:
                    fn(event)

            return cb

        self.play_cb.on_update(from_client(lambda e: put("play", bool(e.target.value))))
        self.time_sl.on_update(from_client(lambda e: put("seek", e.target.value)))
        self.speed_sl.on_update(from_client(lambda e: put("speed", e.target.value)))
        self.agent_dd.on_update(from_client(lambda e: put("select", e.target.value)))
        guard = getattr(server, "eyehand_guard", None)
        if guard is not None:  # clients may set these values, nothing else
            for h in (self.play_cb, self.time_sl, self.speed_sl, self.agent_dd):
                guard.expose(h)
        self._waiting = bool(wait_for_client)
        if self._waiting:
            server.on_client_connect(lambda client: put("connected"))
        self.draw()

    def execute(self, cmd) -> None:
        k, a = cmd.kind, cmd.args
        times = self.rec.times
        try:
            if k == "play":
                self.playing = bool(a[0])
                self._waiting = False
                if self.playing and self.t >= float(times[-1]):
                    self.t = float(times[0])  # play again from the start
            elif k == "connected":
                if self._waiting:
                    self._waiting = False
                    self.playing = True
            elif k == "seek":
                self.t = checked_number(a[0], float(times[0]), float(times[-1]), "time")
                self.playing = False
            elif k == "speed":
                self.speed = checked_number(a[0], *SPEED_RANGE, "speed")
            elif k == "select":
                self.selected = checked_name(a[0], set(self.rec.agents), "agent")
        except (ValueError, IndexError, TypeError):
            pass
        if self.play_cb.value != self.playing:
            self.play_cb.value = self.playing

    def frame(self, wall_dt: float) -> None:
        for cmd in self.commands.drain():
            self.execute(cmd)
        if self.playing:
            t_end = float(self.rec.times[-1])
            self.t = min(self.t + min(wall_dt, 0.25) * self.speed, t_end)
            if self.t >= t_end:
                self.playing = False
                self.play_cb.value = False
            self.time_sl.value = round(self.t, 6)
        self.frames += 1
        self.draw()

    def run(self, stop=None, max_frames: int | None = None) -> None:
        run_frames(self, stop, max_frames)

    def draw(self) -> None:
        k = self.rec.index_at(self.t)
        changed = k != self._k or self._ghost_owner != self.selected
        if changed:
            with self.server.atomic():
                for tr, h in self._objects + self._segments:
                    if self._k is None or not np.array_equal(tr.poses[k], tr.poses[self._k]):
                        h.wxyz, h.position = wxyz_position(tr.poses[k])
                    vis = tr.visible(k)
                    if h.visible != vis:
                        h.visible = vis
                for a, h in self._eyes.values():
                    h.wxyz, h.position = wxyz_position(a.eye2world[k])
                self._draw_memory()
                self.senses.draw(float(self.rec.times[k]), self.selected)
            self._k = k
        lines = [
            f"**{_md(self.rec.scenario)}** (replay) t = {self.rec.times[k]:.2f} s of {self.rec.times[-1]:.2f} s, "
            + ("playing" if self.playing else "paused")
        ]
        for name, a in self.rec.agents.items():
            if k < len(a.phase):
                mark = "&#9654; " if name == self.selected else ""
                lines.append(
                    f"{mark}**{_md(name)}** phase: {_md(a.phase[k])}, target: {_md(a.target[k] or '-')}, "
                    f"attention: {_md(a.attention[k])}"
                )
        lines += [_md(x) for x in self.senses.shown(float(self.rec.times[k]))]
        text = "  \n".join(lines)
        if text != getattr(self, "_status_text", None):
            self.status_md.content = text
            self._status_text = text

    def _draw_memory(self) -> None:
        sc = self.server.scene
        if self._ghost_owner != self.selected:
            for h in self._ghosts.values():
                h.remove()
            self._ghosts = {}
            self._ghost_owner = self.selected
        a = self.rec.agents.get(self.selected)
        if a is None or not a.beliefs:
            return
        t = float(self.rec.times[self.rec.index_at(self.t)])
        i = int(np.searchsorted([b[0] for b in a.beliefs], t + self._half_tick, side="right")) - 1
        current = a.beliefs[i][1] if i >= 0 else {}
        states = a.belief_states[i][1] if 0 <= i < len(a.belief_states) else {}
        meshes = {o.name: o for o in self.rec.objects}
        color = PALETTE[list(self.rec.agents).index(a.name) % len(PALETTE)]
        for name, p in current.items():
            o = meshes.get(name)
            if o is None:
                continue
            partial = states.get(name) == "partial"
            h = self._ghosts.get(name)
            if h is None:
                self._ghosts[name] = sc.add_mesh_simple(
                    f"/memory/o{list(meshes).index(name)}",
                    o.vertices,
                    o.faces,
                    color=PARTIAL_COLOR if partial else color,
                    wireframe=partial,
                    opacity=GHOST_OPACITY,
                    position=tuple(float(v) for v in p),
                    cast_shadow=False,
                    receive_shadow=False,
                )
            else:
                h.position = tuple(float(v) for v in p)
                if not h.visible:
                    h.visible = True
                if h.wireframe != partial:
                    h.wireframe = partial
                    h.color = PARTIAL_COLOR if partial else color
        for name, h in self._ghosts.items():
            if name not in current and h.visible:
                h.visible = False
