"""The haptic search: where the hand feels for an object it cannot see (docs/touch.md).

A reach without sight goes to the remembered place (the memory reach); if the hand has not touched
the object by then, the palm follows a small Archimedean spiral around that place, level, at the
object's remembered height and never lower than just above the support's top, until touch finds
the object or the time budget ends. Exploring a surface with the hand by such sweeping movements
is what people do when they search by touch (Lederman & Klatzky 1987, "Hand movements: a window
into haptic object recognition", Cognitive Psychology 19: 342-368); the spiral's pitch about one
hand width means the sweep leaves no gap an object of a glass's size fits in.

Pure functions: the policy counts the points, the agent turns point ``k`` into a palm goal.
"""

from __future__ import annotations

import math

import numpy as np

from ..validate import check_finite_array, check_positive


def spiral_offsets(pitch_m: float, spacing_m: float, radius_m: float, start_angle: float = 0.0) -> np.ndarray:
    """Horizontal offsets (n, 2) of the search's palm points from the remembered place, m.

    An Archimedean spiral ``r = pitch * theta / (2 pi)`` from the centre (the first point) out to
    ``radius_m``, with points about ``spacing_m`` apart along it, starting at ``start_angle``
    (rad, from +x toward +y).
    """
    pitch = check_positive("pitch_m", pitch_m)
    step = check_positive("spacing_m", spacing_m)
    rmax = check_positive("radius_m", radius_m)
    a0 = float(check_finite_array("start_angle", start_angle, ()))
    out = [(0.0, 0.0)]
    theta = 2.0 * math.pi * step / pitch  # the first point out: one spacing from the centre
    while True:
        r = pitch * theta / (2.0 * math.pi)
        if r > rmax + 1e-12:
            break
        out.append((r * math.cos(theta + a0), r * math.sin(theta + a0)))
        theta += step / max(r, step)  # equal arc length along the spiral
    return np.array(out, dtype=np.float64)


def palm_point(
    centre_in_world, offset, object_z: float, support_top: float, hand_radius: float, clearance: float
) -> np.ndarray:
    """The palm goal (3,) of one search point: ``centre`` + the offset, at the object's
    remembered height, but at least ``hand_radius + clearance`` above the support's top (the
    hand never goes through the table)."""
    c = check_finite_array("centre_in_world", centre_in_world, (3,))
    o = check_finite_array("offset", offset, (2,))
    z = max(float(object_z), float(support_top) + float(hand_radius) + float(clearance))
    return np.array([c[0] + o[0], c[1] + o[1], z], dtype=np.float64)
