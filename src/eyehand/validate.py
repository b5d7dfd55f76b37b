"""Validators shared by every public entry point.

Each ``check_*`` returns the validated value (as a float64 array where arrays are involved) or
raises ``ValueError`` whose message names the parameter and shows the bad value.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Any

import numpy as np

# Tolerances, each for one purpose (both are far below any physical quantity of the model):
TIME_EPS = 1e-9  # s: slack when comparing times built by summing dt (0.1 + 0.2 > 0.3 in floats)
TINY = 1e-9  # m (or unitless for unit vectors): a length below this has no usable direction
ROTATION_ATOL = 1e-6  # max |R R^T - I| of a rotation: float32-rounded rotations (glTF, GL) pass


def show_value(value: Any) -> str:
    """``repr(value)`` cut to 200 characters, for error messages that show the bad value."""
    text = repr(value)
    return text if len(text) <= 200 else text[:197] + "..."


_show = show_value


def check_finite_array(name: str, value: Any, shape: tuple[int, ...] | None = None) -> np.ndarray:
    """Float64 array of the given shape (``-1`` for any length, ``None`` for any shape), all finite."""
    if type(value) is float and not shape:  # the hot path: a Python float (times, durations)
        if math.isfinite(value):
            return np.asarray(value, dtype=np.float64)
        raise ValueError(f"{name} must be finite, got {_show(value)}")
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError, OverflowError) as exc:  # OverflowError: an int beyond float range
        raise ValueError(f"{name} must be numeric, got {_show(value)}") from exc
    if shape is not None:
        ok = arr.ndim == len(shape) and all(s == -1 or s == n for s, n in zip(shape, arr.shape))
        if not ok:
            raise ValueError(f"{name} must have shape {shape}, got shape {arr.shape}: {_show(value)}")
    if not np.isfinite(arr).all():
        raise ValueError(f"{name} must be finite, got {_show(value)}")
    return arr


def check_point(name: str, value: Any) -> np.ndarray:
    """A single 3-vector, finite."""
    return check_finite_array(name, value, (3,))


def check_points(name: str, value: Any) -> tuple[np.ndarray, bool]:
    """A 3-vector or an (n, 3) batch; returns the (n, 3) array and whether the input was single."""
    arr = check_finite_array(name, value)
    if arr.ndim == 1 and arr.shape == (3,):
        return arr[None, :], True
    if arr.ndim == 2 and arr.shape[1] == 3:
        return arr, False
    raise ValueError(f"{name} must have shape (3,) or (n, 3), got shape {arr.shape}: {_show(value)}")


def check_positive(name: str, value: Any) -> float:
    """A finite number > 0, as a float."""
    try:
        v = float(value)
    except (TypeError, ValueError, OverflowError) as exc:
        raise ValueError(f"{name} must be a positive number, got {_show(value)}") from exc
    if not np.isfinite(v) or v <= 0.0:
        raise ValueError(f"{name} must be a positive finite number, got {_show(value)}")
    return v


def check_nonnegative(name: str, value: Any) -> float:
    """A finite number >= 0, as a float."""
    try:
        v = float(value)
    except (TypeError, ValueError, OverflowError) as exc:
        raise ValueError(f"{name} must be a non-negative number, got {_show(value)}") from exc
    if not np.isfinite(v) or v < 0.0:
        raise ValueError(f"{name} must be a non-negative finite number, got {_show(value)}")
    return v


def check_choice(name: str, value: Any, choices: Iterable[str]) -> str:
    """``value`` itself if it is one of ``choices``."""
    choices = tuple(choices)
    try:
        ok = value in choices
    except (TypeError, ValueError):  # e.g. an array, whose == is elementwise
        ok = False
    if not ok:
        raise ValueError(f"{name} must be one of {choices}, got {_show(value)}")
    return value


def check_int(name: str, value: Any, *, minimum: int | None = None, maximum: int | None = None) -> int:
    """An integer (Python or numpy, not a bool) in ``minimum..maximum`` (either end optional), as an int.

    The message says what was wanted: "a positive integer" (``minimum=1``), "a non-negative
    integer" (``minimum=0``), "an integer >= m", "an integer in m..M" or "an integer".
    """
    ok = not isinstance(value, (bool, np.bool_)) and isinstance(value, (int, np.integer))
    if ok:
        v = int(value)
        ok = (minimum is None or v >= minimum) and (maximum is None or v <= maximum)
    if not ok:
        if maximum is not None:
            want = f"an integer in {minimum}..{maximum}" if minimum is not None else f"an integer <= {maximum}"
        else:
            want = {None: "an integer", 0: "a non-negative integer", 1: "a positive integer"}.get(
                minimum, f"an integer >= {minimum}"
            )
        raise ValueError(f"{name} must be {want}, got {_show(value)}")
    return v


def _rotation_ok(R: np.ndarray) -> bool:
    """Orthonormal within ROTATION_ATOL and det > 0, for one finite (3, 3) matrix (scalar det: hot path)."""
    E = R @ R.T
    E[0, 0] -= 1.0
    E[1, 1] -= 1.0
    E[2, 2] -= 1.0
    (a, b, c), (d, e, f), (g, h, i) = R.tolist()
    det = a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g)
    return bool(np.abs(E).max() <= ROTATION_ATOL) and det > 0.0


def check_rotation(name: str, value: Any) -> np.ndarray:
    """A proper rotation (3, 3): finite, orthonormal within ``ROTATION_ATOL``, determinant +1."""
    R = check_finite_array(name, value, (3, 3))
    if not _rotation_ok(R):
        raise ValueError(f"{name} must be a proper rotation matrix, got {_show(value)}")
    return R


def _rigid_rows_ok(rows: list) -> bool:
    """The test of ``check_rigid_transform`` on a (4, 4) nested list of finite floats (plain
    Python: it runs on every pose a memory or a renderer is handed, many a tick)."""
    (a, b, c, _), (d, e, f, _), (g, h, i, _), last = rows
    if last != [0.0, 0.0, 0.0, 1.0]:
        return False
    tol = ROTATION_ATOL
    if (
        abs(a * a + b * b + c * c - 1.0) > tol
        or abs(d * d + e * e + f * f - 1.0) > tol
        or abs(g * g + h * h + i * i - 1.0) > tol
        or abs(a * d + b * e + c * f) > tol
        or abs(a * g + b * h + c * i) > tol
        or abs(d * g + e * h + f * i) > tol
    ):
        return False
    return a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g) > 0.0


def check_rigid_transform(name: str, value: Any) -> np.ndarray:
    """A rigid (4, 4) transform: finite, a proper rotation (``check_rotation``), last row (0, 0, 0, 1)."""
    if isinstance(value, np.ndarray) and value.dtype == np.float64 and value.shape == (4, 4):
        rows = value.tolist()  # the fast path for the common case; anything else takes the full one
        if all(map(math.isfinite, rows[0] + rows[1] + rows[2] + rows[3])) and _rigid_rows_ok(rows):
            return value
    T = check_finite_array(name, value, (4, 4))
    if not (_rotation_ok(T[:3, :3]) and T[3].tolist() == [0.0, 0.0, 0.0, 1.0]):
        raise ValueError(f"{name} is not a rigid transform (proper rotation, last row (0, 0, 0, 1)): {_show(value)}")
    return T


def rigid_transform_mask(T: np.ndarray) -> np.ndarray:
    """Which of the finite (..., 4, 4) transforms ``T`` are rigid (the test of ``check_rigid_transform``).

    Returns a bool array of shape ``T.shape[:-2]``.
    """
    R = T[..., :3, :3]
    err = np.abs(R @ np.swapaxes(R, -1, -2) - np.eye(3)).max(axis=(-1, -2), initial=0.0)
    last = np.all(T[..., 3, :] == (0.0, 0.0, 0.0, 1.0), axis=-1)
    return (err <= ROTATION_ATOL) & (np.linalg.det(R) > 0.0) & last


def check_rigid_transforms(name: str, value: Any) -> np.ndarray:
    """A batch (..., 4, 4) of rigid transforms; the message names the index of the first bad one."""
    T = check_finite_array(name, value)
    if T.ndim < 2 or T.shape[-2:] != (4, 4):
        raise ValueError(f"{name} must have shape (..., 4, 4), got shape {T.shape}")
    bad = ~rigid_transform_mask(T)
    if np.any(bad):
        idx = tuple(int(i) for i in np.argwhere(bad)[0])
        raise ValueError(f"{name}{list(idx)} is not a rigid transform: {_show(T[idx].tolist())}")
    return T


# --- names and world size (names become file names and terminal output; see docs/robustness.md) ---

MAX_NAME_LENGTH = 64
NAME_CHARS = "ASCII letters, digits, '_', '-', '.' and space"
_NAME_RE = None
WORLD_LIMIT_M = 1e4  # m: |coordinate| of an object or agent in the world; 10 km is far beyond any scene,
# and far below where squared distances (1e154 m) and float32 GL poses (1e38) break


def printable(text: str) -> str:
    """``text`` with control characters (ANSI escapes, C0/C1, DEL; newline and tab kept) shown as
    ``\\x1b``-style escapes, for anything printed to a terminal."""
    out = []
    for ch in str(text):
        o = ord(ch)
        if (o < 32 and ch not in "\n\t") or 127 <= o < 160 or ch in "\u2028\u2029\u202e\u2066\u2067\u2068\u2069":
            out.append(ch.encode("unicode_escape").decode("ascii"))
        else:
            out.append(ch)
    return "".join(out)


def check_name(kind: str, value: Any) -> str:
    """An agent or object name: 1 to ``MAX_NAME_LENGTH`` characters of ``NAME_CHARS``, not starting
    with a dot or a space. Names become file names (``NAME.bvh``) and terminal lines, so a ``/``,
    a backslash, ``..`` or an escape sequence must never get through."""
    import re

    global _NAME_RE
    if _NAME_RE is None:
        _NAME_RE = re.compile(r"[A-Za-z0-9_-][A-Za-z0-9_. -]*")
    if not isinstance(value, str) or not value:
        raise ValueError(f"{kind} name must be a non-empty string, got {_show(value)}")
    if len(value) > MAX_NAME_LENGTH:
        raise ValueError(f"{kind} name must be at most {MAX_NAME_LENGTH} characters, got {len(value)}: {_show(value)}")
    if not _NAME_RE.fullmatch(value):
        raise ValueError(
            f"{kind} name {_show(value)} may hold only {NAME_CHARS}, and may not start with '.' or a space"
        )
    return value


def check_world_point(name: str, value: Any, shape: tuple[int, ...] = (3,)) -> np.ndarray:
    """A finite point (or (x, y)) in the world with every |coordinate| <= ``WORLD_LIMIT_M``."""
    p = check_finite_array(name, value, shape)
    if np.any(np.abs(p) > WORLD_LIMIT_M):
        raise ValueError(
            f"{name} must lie within {WORLD_LIMIT_M:g} m of the origin on every axis "
            f"(the world size limit), got {_show(value)}"
        )
    return p
