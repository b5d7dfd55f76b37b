"""The world's vision service: one renderer + scanner shared by all agents (single-threaded).

Two cameras: the *peripheral* eye (the agent's whole view: default 128 x 128, 120 x 90 deg) that
feeds memory at the attention rate, and the *inspection* eye (the attention cone of docs/model.md#human-data:
128 x 128 over ``INSPECT_FOV_DEG``) that an agent points at one object to localise its grasp point
before and during a reach (covert attention: it need not be the line of sight).
"""

from __future__ import annotations

import numba
import numpy as np

from ..vision import Camera, Scanner, make_renderer, perceive

INSPECT_FOV_DEG = 20.0
OCCLUDER_MARGIN_M = 0.005  # a neighbour pixel this much nearer than the object's pixel cuts its silhouette


@numba.njit(cache=True, nogil=True)
def silhouette_cut(ids, depth, object_id, margin):
    """``(n, occluded)``: the pixels of ``object_id`` in an id image, and whether a 4-neighbour of
    one of them shows something else (not background) nearer by more than ``margin`` (float32
    arithmetic, as the depth image)."""
    H, W = ids.shape
    n = 0
    occluded = False
    for j in range(H):
        for i in range(W):
            k = ids[j, i]
            if k == object_id:
                n += 1
            elif k != 0 and not occluded:
                d = depth[j, i]
                if i + 1 < W and ids[j, i + 1] == object_id and d < depth[j, i + 1] - margin:
                    occluded = True
                elif i > 0 and ids[j, i - 1] == object_id and d < depth[j, i - 1] - margin:
                    occluded = True
                elif j + 1 < H and ids[j + 1, i] == object_id and d < depth[j + 1, i] - margin:
                    occluded = True
                elif j > 0 and ids[j - 1, i] == object_id and d < depth[j - 1, i] - margin:
                    occluded = True
    return n, occluded


class Eyes:
    def __init__(self, renderer: str | None = None, camera: Camera | None = None):
        self.camera = camera if camera is not None else Camera()
        # level of detail for the peripheral eye: a crowd's far bodies cost a box or nothing
        self.renderer = make_renderer(renderer, self.camera, lod=True)
        self.kind = getattr(self.renderer, "kind", renderer or "builtin")
        self.inspect_camera = Camera(width=128, height=128, fov_h_deg=INSPECT_FOV_DEG, fov_v_deg=INSPECT_FOV_DEG)
        self.inspect_renderer = make_renderer(renderer, self.inspect_camera)
        self.scanner = Scanner()

    def perceive(self, scene, eye2world, t, exclude_ids=()):
        return perceive(self.renderer, scene, eye2world, t, exclude_ids=exclude_ids, scanner=self.scanner)

    def surface_points(self, scene, look2world, object_id: int, exclude_ids=()):
        """Visible surface of ``object_id`` in an inspection look.

        Returns ``(P_in_world (n, 3), occluded)`` or ``(None, False)`` when fewer than 3 pixels
        show it. ``occluded`` is True when a pixel of the object borders a pixel of something
        nearer (another object, a hand): the silhouette is cut, so a box or band estimate from it
        is biased.
        """
        ids, depth = self.inspect_renderer.render(scene, look2world, exclude_ids)
        n, occluded = silhouette_cut(ids, depth, np.int32(object_id), np.float32(OCCLUDER_MARGIN_M))
        if n < 3:
            return None, False
        jj, ii = np.nonzero(ids == object_id)
        cam = self.inspect_camera
        P_view = cam.unproject(ii + 0.5, jj + 0.5, depth[jj, ii].astype(np.float64))
        return P_view @ look2world[:3, :3].T + look2world[:3, 3], occluded
