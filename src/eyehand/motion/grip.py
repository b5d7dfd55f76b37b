"""Grip aperture over a reach-to-grasp (Jeannerod 1984), as pure functions.

The thumb-finger aperture opens from its resting value to a peak wider than the object, then
closes on it: the peak is about the object's width plus 2-3 cm and comes at about 60-70% of the
movement time, and the hand closes to the object's width at contact.

- Jeannerod M. (1984). The timing of natural prehension movements. *Journal of Motor Behavior*
  16(3), 235-254.
- Jeannerod M. (1981). Intersegmental coordination during reaching at natural visual objects. In
  Long J. & Baddeley A. (Eds.), *Attention and Performance IX*, 153-168. Erlbaum.

Both parts of the profile are quintic (minimum-jerk) blends with zero velocity at their ends, so
the aperture is smooth and its maximum is exactly the peak, at exactly ``peak_fraction``. Widths
are metres, times seconds; ``s`` is the normalised time of the movement (0 at hand onset, 1 at
contact).
"""

from __future__ import annotations

import numpy as np

from ..validate import check_finite_array, check_nonnegative, check_positive

REST_APERTURE_M = 0.02  # a relaxed hand: thumb and index about 2 cm apart
PEAK_MARGIN_M = 0.025  # peak = width + 2-3 cm (Jeannerod 1984)
PEAK_FRACTION = 0.65  # the peak at 60-70% of the movement time (Jeannerod 1984)
MAX_APERTURE_M = 0.25  # about the widest thumb-to-index span of an adult hand


def _blend(u):
    u = np.clip(u, 0.0, 1.0)
    return u * u * u * (10.0 + u * (-15.0 + 6.0 * u))


def check_grip(width: float, rest: float, margin: float, peak_fraction: float) -> tuple[float, float, float, float]:
    """Validated (width, rest, margin, peak_fraction); ``ValueError`` names the bad value."""
    width = check_nonnegative("width", width)
    rest = check_nonnegative("rest", rest)
    margin = check_nonnegative("margin", margin)
    pf = float(check_finite_array("peak_fraction", peak_fraction, ()))
    if not 0.0 < pf < 1.0:
        raise ValueError(f"peak_fraction must be within (0, 1), got {peak_fraction!r}")
    if width + margin > MAX_APERTURE_M:
        raise ValueError(
            f"width + margin = {width + margin:g} m is wider than a hand opens ({MAX_APERTURE_M:g} m): "
            f"width {width!r}, margin {margin!r}"
        )
    return float(width), float(rest), float(margin), pf


def peak_aperture(width: float, margin: float = PEAK_MARGIN_M) -> float:
    """The maximum grip aperture for an object ``width`` m wide: width + margin, m."""
    w, _, m, _ = check_grip(width, 0.0, margin, PEAK_FRACTION)
    return w + m


def aperture(
    s,
    width: float,
    *,
    rest: float = REST_APERTURE_M,
    margin: float = PEAK_MARGIN_M,
    peak_fraction: float = PEAK_FRACTION,
):
    """Grip aperture (m) at normalised movement time ``s`` (scalar or array; clipped to [0, 1]).

    From ``rest`` at ``s = 0`` it opens to ``width + margin`` at ``s = peak_fraction``, then closes
    to ``width`` at ``s = 1`` (contact); after contact it stays at ``width``.
    """
    width, rest, margin, pf = check_grip(width, rest, margin, peak_fraction)
    s = check_finite_array("s", s)
    peak = width + margin
    opening = rest + (peak - rest) * _blend(s / pf)
    closing = peak + (width - peak) * _blend((s - pf) / (1.0 - pf))
    out = np.where(s <= pf, opening, closing)
    return float(out) if out.ndim == 0 else out


def aperture_at(
    t: float,
    t0: float,
    t_end: float,
    width: float,
    *,
    rest: float = REST_APERTURE_M,
    margin: float = PEAK_MARGIN_M,
    peak_fraction: float = PEAK_FRACTION,
) -> float:
    """Grip aperture (m) at time ``t`` of a reach from hand onset ``t0`` to contact ``t_end`` (s)."""
    span = check_positive("t_end - t0", float(t_end) - float(t0))
    s = (float(check_finite_array("t", t, ())) - float(t0)) / span
    return float(aperture(s, width, rest=rest, margin=margin, peak_fraction=peak_fraction))


def opening(u, width: float, *, margin: float = PEAK_MARGIN_M, rest: float = REST_APERTURE_M, closed: bool = False):
    """The release: from ``width`` open to ``width + margin`` (``u`` in [0, 1]); with ``closed``,
    from that back to ``rest`` instead (the hand relaxing on its way back)."""
    width, rest, margin, _ = check_grip(width, rest, margin, PEAK_FRACTION)
    u = check_finite_array("u", u)
    a, b = (width + margin, rest) if closed else (width, width + margin)
    out = a + (b - a) * _blend(u)
    return float(out) if out.ndim == 0 else out
