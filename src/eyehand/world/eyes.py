"""The world's vision service: one renderer + scanner shared by all agents (single-threaded).

Two cameras: the *peripheral* eye (the agent's whole view: default 128 x 128, 120 x 90 deg) that
feeds memory at the attention rate, and the *inspection* eye (the attention cone of human-data.md:
128 x 128 over ``INSPECT_FOV_DEG``) that an agent points at one object to localise its grasp point
before and during a reach (covert attention: it need not be the line of sight).
"""
from __future__ import annotations

import numpy as np

from ..vision import Camera, Scanner, make_renderer, perceive

INSPECT_FOV_DEG = 20.0


class Eyes:
    def __init__(self, renderer: str | None = None, camera: Camera | None = None):
        self.camera = camera if camera is not None else Camera()
        self.renderer = make_renderer(renderer, self.camera)
        self.kind = getattr(self.renderer, "kind", renderer or "builtin")
        self.inspect_camera = Camera(width=128, height=128, fov_h_deg=INSPECT_FOV_DEG, fov_v_deg=INSPECT_FOV_DEG)
        self.inspect_renderer = make_renderer(renderer, self.inspect_camera)
        self.scanner = Scanner()

    def perceive(self, scene, eye2world, t, exclude_ids=()):
        return perceive(self.renderer, scene, eye2world, t, exclude_ids=exclude_ids, scanner=self.scanner)

    def surface_points(self, scene, look2world, object_id: int, exclude_ids=()):
        """World points (n, 3) of ``object_id``'s visible surface in an inspection look, or None."""
        ids, depth = self.inspect_renderer.render(scene, look2world, exclude_ids)
        jj, ii = np.nonzero(ids == object_id)
        if jj.size < 3:
            return None
        cam = self.inspect_camera
        P_view = cam.unproject(ii + 0.5, jj + 0.5, depth[jj, ii].astype(np.float64))
        return P_view @ look2world[:3, :3].T + look2world[:3, 3]
