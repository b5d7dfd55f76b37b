"""The memory-model interface, the belief record, and the small protocols memory code calls.

A memory model is anything that satisfies :class:`MemoryModel` (a ``typing.Protocol``): the
paper's :class:`~eyehand.memory.IconicMemory` and the richer
:class:`~eyehand.memory.LayeredMemory` are two implementations; docs/memory.md shows a third.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from enum import Enum
from typing import Protocol, runtime_checkable

import numpy as np

from ..transforms import spherical_from_cartesian
from ..validate import check_int
from ..vision.observation import Observation


class UnknownObjectError(KeyError, ValueError):
    """An object id or name the scene does not know (a ``ValueError`` and a ``KeyError``)."""

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0]) if self.args else ""


class Visibility(str, Enum):
    """What the last look said about a remembered object."""

    SEEN = "seen"
    """In the last percept."""
    OUT_OF_VIEW = "out_of_view"
    """Not seen, and its remembered place is outside the view."""
    OCCLUDED = "occluded"
    """Not seen; its remembered place is in view but covered by something nearer."""
    ABSENT = "absent"
    """Not seen; its remembered place is in view and uncovered (``expected_but_absent``)."""
    NOT_SEEN = "not_seen"
    """Not seen, and the look came without a view query to say why."""
    PARTIAL = "partial"
    """In the last percept, its image box cut by the image border or a nearer surface."""


@runtime_checkable
class ViewQuery(Protocol):
    """Image queries about a place, for the look just taken (the vision ``Percept`` provides them).

    ``p_in_view`` is a (3,) point in metres in the view frame of that look. A query object may also
    offer the batched ``places_in_view(P_in_view) -> (n,) bool`` and ``places_covered(P_in_view)``
    with ``P_in_view`` of shape (n, 3); memory uses them when present.
    """

    def place_in_view(self, p_in_view: np.ndarray) -> bool:
        """Is the place inside the view frustum (and not behind the eye)?"""
        ...

    def place_covered(self, p_in_view: np.ndarray) -> bool:
        """Does the depth image show a surface nearer than the place, where the place projects?"""
        ...


@dataclass(frozen=True, slots=True)
class Belief:
    """Where an agent believes an object is, now.

    Attributes
    ----------
    object_id : int
    p_in_view : (3,) float64 array
        Believed position in the **current** view frame, metres (re-expressed from the agent's own
        motion since the object was seen).
    time : float
        When the object was last seen, seconds.
    distance_at_seeing : float
        Eye-object distance when last seen, metres (sets the uncertainty scale).
    u_in_view : (3,) float64 array
        Unit line of sight (eye -> object) at the time of seeing, expressed in the current view frame
        (the long axis of the uncertainty ellipsoid).
    pixel_count : int
        Pixels of the object in the image it was last seen in.
    visibility : Visibility
        What the last look said.
    source : str
        Which store holds it: ``"iconic"``, ``"stm"`` or ``"ltm"``.
    sense : str
        Which sense the belief comes from: ``"sight"``, ``"heard"`` (an auditory localisation, with
        its larger uncertainty) or ``"touch"`` (a hand contact). ``time`` is then when it was heard
        or touched, and ``visibility`` says what the looks since then said.
    """

    object_id: int
    p_in_view: np.ndarray
    time: float
    distance_at_seeing: float
    u_in_view: np.ndarray
    pixel_count: int
    visibility: Visibility
    source: str = "iconic"
    sense: str = "sight"

    @property
    def observation(self) -> Observation:
        """The belief as an egocentric observation in the current view frame (time = when seen)."""
        r, chi, psi = spherical_from_cartesian(self.p_in_view)
        return Observation(self.object_id, float(chi), float(psi), float(r), self.time, self.pixel_count)


# Why the behaviour marks an object as interesting (``MemoryModel.mark_interest``).
REASONS = ("reach_target", "looked_at", "moving", "user", "task")

# The senses a belief can come from (``Belief.sense``).
SENSES = ("sight", "heard", "touch")


@runtime_checkable
class MemoryModel(Protocol):
    """What the rest of eyehand (the world, the reach policy, the studies) needs from a memory model.

    Positions are egocentric: metres in the agent's **current view frame** (docs/conventions.md).
    ``eye2world`` transforms are the agent's own estimate of its view pose (from its body state),
    never the objects' true positions. Object ids are ints >= 1; a malformed id is a ValueError.
    """

    def observe(
        self, percept, time: float, eye2world: np.ndarray | None = None, view: ViewQuery | None = None
    ) -> Sequence:
        """Take in one look.

        Parameters
        ----------
        percept : Percept, Mapping[int, Observation] or iterable of Observation
            What the look saw (see :func:`unpack_percept`).
        time : float
            When the look was taken, s; never earlier than the previous look.
        eye2world : (4, 4) float64 array, optional
            The view pose of the look (view frame -> world), rigid.
        view : ViewQuery, optional
            Image queries for the look (in view, covered), to tell occluded from absent.

        Returns
        -------
        sequence of MemoryEvent
            The events of this look (may be empty): a list, or a list-like
            :class:`~eyehand.memory.events.LazyEvents` (built when read).
        """
        ...

    def on_view_moved(self, old_eye2world: np.ndarray, new_eye2world: np.ndarray) -> None:
        """The view frame moved from ``old_eye2world`` to ``new_eye2world`` ((4, 4) rigid, view ->
        world): re-express every belief in the new view frame."""
        ...

    def reexpress(self, old2new: np.ndarray) -> None:
        """The view frame moved by the rigid (4, 4) ``old2new`` (maps old-view points to the new view)."""
        ...

    def believed(self, object_id: int) -> Belief | None:
        """The belief about one object (current view frame), or None if it is not remembered."""
        ...

    def known_ids(self) -> list[int]:
        """Ids of the remembered objects, ascending."""
        ...

    def forget(self, object_id: int | None = None) -> None:
        """Drop one object (no event; an id not remembered is ignored), or everything when None."""
        ...

    def age(self, object_id: int, time: float) -> float | None:
        """Seconds from the last sight of ``object_id`` to ``time``; None if it is not remembered."""
        ...

    def sample_position(
        self, object_id: int, rng: np.random.Generator, time: float, size: int | None = None
    ) -> np.ndarray | None:
        """Where to reach for a remembered object: one draw of its believed position at ``time``.

        Parameters
        ----------
        object_id : int
        rng : numpy.random.Generator
            The agent's generator (same state, same draws).
        time : float
            Now, s (a model with uncertainty widens it with the age of the belief).
        size : int, optional
            Number of draws.

        Returns
        -------
        (3,) or (size, 3) float64 array, or None
            Metres, current view frame; None if the object is not remembered. A model without
            uncertainty returns the believed position itself.
        """
        ...

    def mark_interest(self, object_id: int, time: float, reason: str = "reach_target") -> bool:
        """The behaviour cares about ``object_id`` (``reason`` one of ``REASONS``) at ``time`` (s).

        A layered model keeps it longer; a model without layers changes nothing. Returns whether
        the object is remembered.
        """
        ...


# --------------------------------------------------------------------------------------------
# Small shared helpers


def check_object_id(object_id) -> int:
    """A well-formed scene object id: an int >= 1 (0 is the background). ValueError otherwise."""
    return check_int("object_id (0 is the background)", object_id, minimum=1)


class NameTable:
    """Object names from a lookup the memory receives (it never reads the scene itself).

    ``names`` is a ``Mapping[int, str]`` (full table: unknown ids and names are detected), a callable
    ``id -> str | None`` (names are resolved among remembered objects only), or None (no names).
    """

    def __init__(self, names: Mapping[int, str] | Callable[[int], str | None] | None) -> None:
        if names is not None and not isinstance(names, Mapping) and not callable(names):
            raise ValueError(f"names must be a Mapping[int, str], a callable id -> name, or None, got {names!r}")
        self._names = names

    @property
    def is_table(self) -> bool:
        return isinstance(self._names, Mapping)

    def check_known(self, object_id: int) -> None:
        """With a full table, raise UnknownObjectError for an id the scene does not have."""
        if isinstance(self._names, Mapping) and object_id not in self._names:
            raise UnknownObjectError(f"object id {object_id} is not in the scene's name table")

    def name_of(self, object_id: int) -> str | None:
        if self._names is None:
            return None
        if isinstance(self._names, Mapping):
            return self._names.get(object_id)
        return self._names(object_id)

    def resolve(self, name, remembered: Iterable[int]) -> int | None:
        """The id named ``name``: among remembered objects first, then in the full table.

        Returns None for a name the table knows but memory does not hold (and, with a callable
        lookup, for any name not held). Raises UnknownObjectError for a name a full table lacks.
        """
        if not isinstance(name, str) or not name:
            raise ValueError(f"name must be a non-empty str, got {name!r}")
        if self._names is None:
            raise ValueError(f"cannot look up {name!r}: this memory was given no names lookup")
        for oid in remembered:
            if self.name_of(oid) == name:
                return oid
        if isinstance(self._names, Mapping):
            if name in self._names.values():
                return None
            raise UnknownObjectError(f"no object named {name!r} in the scene's name table")
        return None


def unpack_percept(percept, view: ViewQuery | None) -> tuple[list[Observation], ViewQuery | None]:
    """Observations and the image-query object from what one look delivered.

    For a vision ``Percept`` the observations come back as its ``ObservationTable`` (arrays
    ``ids``, ``sph``, ``pixels`` and one ``time``), unchecked: the scan made them.

    Accepts a Percept-like object (``.observations``: Mapping id -> Observation; its
    ``place_in_view``/``place_covered`` become the view query unless ``view`` is given), a Mapping
    id -> Observation, or an iterable of Observations. Checks types, ids and duplicates.
    """
    if is_vision_percept(percept):
        # Trusted fast path: the scan built these (unique ids >= 1, finite, distance > near > 0),
        # and a crowd look carries hundreds of them: skip the per-observation checks.
        return percept.observations, (percept if view is None else _checked_view(view))
    if hasattr(percept, "observations"):
        source = percept.observations
        if view is None and hasattr(percept, "place_in_view") and hasattr(percept, "place_covered"):
            view = percept
    else:
        source = percept
    if isinstance(source, Mapping):
        items = list(source.items())
        for key, obs in items:
            if not isinstance(obs, Observation):
                raise ValueError(f"percept values must be Observation, got {obs!r} for key {key!r}")
            if key != obs.object_id:
                raise ValueError(f"percept key {key!r} does not match its observation's object_id {obs.object_id!r}")
        observations = [obs for _, obs in items]
    else:
        try:
            observations = list(source)
        except TypeError as exc:
            raise ValueError(
                f"percept must be a Percept, a Mapping id -> Observation or an iterable of "
                f"Observations, got {percept!r}"
            ) from exc
    seen: set[int] = set()
    for obs in observations:
        if not isinstance(obs, Observation):
            raise ValueError(f"percept must contain Observation objects, got {obs!r}")
        oid = check_object_id(obs.object_id)
        if oid in seen:
            raise ValueError(f"object id {oid} appears twice in one percept")
        seen.add(oid)
        if not (_finite(obs.azimuth) and _finite(obs.elevation) and _finite(obs.distance) and _finite(obs.time)):
            raise ValueError(f"observation must be finite, got {obs!r}")
        if obs.distance <= 0.0:
            raise ValueError(f"observation distance must be > 0 m, got {obs!r}")
    return observations, (None if view is None else _checked_view(view))


def _finite(v) -> bool:
    """np.isfinite(v) for one number, in plain Python for a float (the usual case)."""
    if type(v) is float:
        return math.isfinite(v)
    return bool(np.isfinite(v))


def _checked_view(view):
    if not (callable(getattr(view, "place_in_view", None)) and callable(getattr(view, "place_covered", None))):
        raise ValueError(f"view must offer place_in_view(p_in_view) and place_covered(p_in_view), got {view!r}")
    return view


def is_vision_percept(obj) -> bool:
    """Is ``obj`` a vision ``Percept`` (exactly that type: its queries and arrays are trusted)?"""
    global _PERCEPT
    if _PERCEPT is None:
        from ..vision.percept import Percept

        _PERCEPT = Percept
    return type(obj) is _PERCEPT


_PERCEPT: type | None = None  # vision.percept.Percept, imported on first use (memory stays light)


def observations_from_points(ids, P_in_view, time: float, pixel_count: int = 0) -> dict[int, Observation]:
    """Observations made by geometry (no image): one per point, in the view frame.

    Parameters
    ----------
    ids : (n,) ints >= 1
    P_in_view : (n, 3) float array
        Metres, view frame of the look; no point at the eye.
    time : float
        Seconds, stamped on every observation.
    pixel_count : int
        Stamped on every observation (0: not from an image).

    Returns
    -------
    dict id -> Observation, in the order given.
    """
    from ..validate import check_points

    P, _ = check_points("P_in_view", P_in_view)
    id_list = [check_object_id(i) for i in np.atleast_1d(np.asarray(ids, dtype=object))]
    if len(id_list) != len(P):
        raise ValueError(f"ids ({len(id_list)}) and P_in_view ({len(P)}) must have the same length")
    sph = spherical_from_cartesian(P)
    if np.any(sph[:, 0] <= 0.0):
        raise ValueError(f"P_in_view must not contain the eye itself (distance 0): {P.tolist()!r}")
    t = float(time)
    return {
        oid: Observation(oid, float(s[1]), float(s[2]), float(s[0]), t, int(pixel_count))
        for oid, s in zip(id_list, sph)
    }
