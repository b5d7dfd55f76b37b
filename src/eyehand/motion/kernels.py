"""The per-tick evaluation of a quintic movement (and its bounce) as numba loops.

``position_at`` runs for every moving arm and head on every tick; eleven numpy operations on a
7-vector cost more than the arithmetic. These loops do the same operations in the same order per
element (Horner's scheme as written in numpy), so the result is the same bit for bit. Imported by
:mod:`eyehand.motion.trajectory` on the first per-tick evaluation, not with the package."""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True, nogil=True)
def quintic_at(b: np.ndarray, tau: float, out: np.ndarray) -> None:
    """``out[i] = ((((b5 tau + b4) tau + b3) tau + b2) tau + b1) tau + b0`` for the columns of ``b`` (6, n)."""
    for i in range(b.shape[1]):
        out[i] = ((((b[5, i] * tau + b[4, i]) * tau + b[3, i]) * tau + b[2, i]) * tau + b[1, i]) * tau + b[0, i]


@numba.njit(cache=True, nogil=True)
def quintic_via_at(b: np.ndarray, tau: float, bump: float, via: np.ndarray, out: np.ndarray) -> None:
    """:func:`quintic_at` plus ``bump * via[i]`` (a via movement's bounce)."""
    for i in range(b.shape[1]):
        q = ((((b[5, i] * tau + b[4, i]) * tau + b[3, i]) * tau + b[2, i]) * tau + b[1, i]) * tau + b[0, i]
        out[i] = q + bump * via[i]
