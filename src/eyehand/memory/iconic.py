"""The paper's visual ("iconic") memory: one egocentric observation per object, re-expressed as the
view moves (docs/model.md#memory).

Storage is batched: positions live in a fixed *anchor* frame as an (n, 3) float64 array, next to
the current ``view2anchor`` pose. A view motion replaces that pose and recomputes the view-frame
positions of all remembered objects in one matrix product from the anchor copy, so re-expression
never accumulates roundoff over many moves (the view-frame positions are always one rigid transform
away from what was stored). ``Observation`` objects are built on demand as the API view.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import replace
from operator import itemgetter
from typing import Any

import numpy as np

from ..transforms import (
    apply,
    invert,
    spherical_from_cartesian,
)
from ..validate import (
    ROTATION_ATOL,
    TIME_EPS,
    check_choice,
    check_finite_array,
    check_int,
    check_nonnegative,
    check_positive,
    check_rigid_transform,
)
from ..vision.observation import Observation
from . import kernels as _k
from .base import (
    REASONS,
    SENSES,
    Belief,
    NameTable,
    ViewQuery,
    Visibility,
    check_object_id,
    is_vision_percept,
    unpack_percept,
)
from .events import KIND_ORDER, EventKind, EventLog, LazyEvents, MemoryEvent, make_event
from .uncertainty import PositionUncertainty, covariance_along, sample_along

_FRAMES = ("view", "world", "shoulder", "anchor")
_VIS = tuple(Visibility)  # int8 code -> Visibility
_CODE = {v: np.int8(i) for i, v in enumerate(_VIS)}
_COVER_MARGIN = 0.05  # m: Percept.places_covered's default margin (a surface this much nearer covers)
MIN_ABSENT_PIXELS = 8  # last seen this big (pixels) or more: a look that misses it says "absent"
_SEEN, _OUT, _OCC, _ABS, _NOT, _PART = (
    _CODE[v]
    for v in (
        Visibility.SEEN,
        Visibility.OUT_OF_VIEW,
        Visibility.OCCLUDED,
        Visibility.ABSENT,
        Visibility.NOT_SEEN,
        Visibility.PARTIAL,
    )
)
# A new estimate replaces the settled place along a view axis only where its variance is at most a
# quarter of the settled one's (half the sigma): a partial view refines where it is informative.
_REFINE_RATIO = 4.0
_OWN = -1  # item code of the agent's own body segments: never remembered
# on_view_moved takes the exact new pose when the old one matches the tracked pose this closely.
_POSE_MATCH_ATOL = 1e-9  # matrix entries: the same pose up to roundoff (not a length or a time)
# A look's events are gathered as (key, kind, id, displacement, layer) tuples, key = id * _STRIDE +
# the kind's KIND_ORDER (the order events are delivered in), and made into MemoryEvents once, sorted
# (``_deliver``): no per-event method call, keyword dict or enum hash on the way.
_STRIDE = 16
assert len(KIND_ORDER) <= _STRIDE
_FIRST, _AGAIN, _MOVED, _PARTIAL, _LOST, _OCCL, _ABSENT, _FORGOT = (
    EventKind.FIRST_SEEN,
    EventKind.SEEN_AGAIN,
    EventKind.MOVED,
    EventKind.PARTIAL,
    EventKind.LOST,
    EventKind.OCCLUDED,
    EventKind.EXPECTED_BUT_ABSENT,
    EventKind.FORGOTTEN,
)
_O_FIRST, _O_AGAIN, _O_MOVED, _O_PARTIAL, _O_LOST, _O_OCCL, _O_ABSENT, _O_FORGOT = (
    KIND_ORDER[k] for k in (_FIRST, _AGAIN, _MOVED, _PARTIAL, _LOST, _OCCL, _ABSENT, _FORGOT)
)
_KEY = itemgetter(0)
# The fast path gathers a look's events as flag arrays (_Flags) and makes them in one kernel call.
_KIND_OF_ORDER = tuple(EventKind)  # KIND_ORDER code -> kind
_BIT_ORDER = np.array(
    [KIND_ORDER[k] for k in (_FIRST, _AGAIN, _MOVED, _PARTIAL, _LOST, _OCCL, _ABSENT, _FORGOT)], dtype=np.int64
)  # flag bit 1 << b -> its kind's KIND_ORDER
_NO_I = np.zeros(0, dtype=np.int64)
_NO_F = np.zeros(0, dtype=np.float64)


class _Flags:
    """One part of a look's pending events: per row, flag bits (``kernels.F_*``) and the id (and for
    the seen rows the displacement of ``moved``)."""

    __slots__ = ("part", "flags", "ids", "disp")

    def __init__(self, part: int, flags: np.ndarray, ids: np.ndarray, disp: np.ndarray | None = None) -> None:
        self.part, self.flags, self.ids, self.disp = part, flags, ids, disp


def check_time(name: str, value) -> float:
    """A finite time in seconds (float); a ValueError naming ``name`` otherwise."""
    try:
        t = float(value)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a finite number of seconds, got {value!r}") from exc
    if not math.isfinite(t):  # t is a float: math's test, without a ufunc call
        raise ValueError(f"{name} must be a finite number of seconds, got {value!r}")
    return t


def optional_limit(name: str, value, kind=float):
    """None (no limit), an int >= 1 (``kind=int``) or a positive float; a ValueError otherwise."""
    if value is None:
        return None
    if kind is int:
        return check_int(name, value, minimum=1)
    return check_positive(name, value)


def rigid(name: str, value) -> np.ndarray:
    """``check_rigid_transform(name, value)``, a float64 (4, 4) array tested in one kernel call (the
    same test; anything else, or a failing one, goes the validator's way for its message)."""
    if type(value) is np.ndarray and value.dtype == np.float64 and value.shape == (4, 4):
        if _k.rigid_ok(value, ROTATION_ATOL):
            return value
    return check_rigid_transform(name, value)


def observation_arrays(observations) -> tuple:
    """``(ids, sph, times, pixels, cut, sigma)`` arrays of a look's observations: an
    ``ObservationTable`` (already arrays, one time stamp) or a list of ``Observation``."""
    k = len(observations)
    if hasattr(observations, "sph"):  # ObservationTable: already arrays
        tab: Any = observations
        cut: Any = getattr(tab, "cut", None)
        sig: Any = getattr(tab, "sigma", None)
        if cut is None or sig is None:
            cut, sig = np.zeros(k, dtype=np.int64), np.zeros((k, 3))
        times = np.empty(k)
        times.fill(tab.time)
        return tab.ids, tab.sph, times, tab.pixels, cut, sig
    ids = np.fromiter((o.object_id for o in observations), dtype=np.int64, count=k)
    sph = np.array([(o.distance, o.azimuth, o.elevation) for o in observations], dtype=np.float64)
    times = np.fromiter((o.time for o in observations), dtype=np.float64, count=k)
    pix = np.fromiter((o.pixel_count for o in observations), dtype=np.int64, count=k)
    cut = np.fromiter((o.cut for o in observations), dtype=np.int64, count=k)
    sig = np.array([o.sigma_in_view for o in observations], dtype=np.float64).reshape(k, 3)
    return ids, sph, times, pix, cut, sig


class IconicMemory:
    """One agent's visual memory in the paper's sense: at most one observation per object.

    Each entry is the last perceived state (position, time stamp, pixel count). It is a belief:
    an object that moves while unseen stays at its old place in memory until seen again.

    Parameters
    ----------
    names : Mapping[int, str], callable id -> name, or None
        Object names for :meth:`believed_by_name` / :meth:`id_of` (see ``NameTable``).
    events : EventLog or None
        Where events go (a new ``EventLog(sink)`` when None).
    sink : telemetry sink or None
        Passed to the new ``EventLog`` when ``events`` is None (list, recorder or callable).
    agent : hashable or None
        The agent's key, written into every event.
    uncertainty : PositionUncertainty
        Growth of positional uncertainty with time since seen.
    moved_min_distance : float
        Metres; ``moved`` needs a displacement above ``max(moved_min_distance, moved_n_sigma *
        sigma_along)``, ``sigma_along`` the standard deviation along the displacement of the
        settled place (its estimate quality plus its growth with age) and of the new estimate
        combined (docs/memory.md#events). Default 0.10 m (depth estimates from the image box
        vary by a few centimetres with the viewing angle).
    moved_n_sigma : float
        Default 3.
    max_age : float or None
        Seconds; objects not seen for longer are forgotten at the next look (``forgotten`` event).
        None (the paper): never.
    capacity : int or None
        Most objects kept; beyond it the least recently seen are forgotten. None (the paper): no
        limit.
    view2anchor : (4, 4) array or None
        The initial view pose in the anchor frame (identity: the anchor is the first view frame).
        When ``observe``/``on_view_moved`` receive ``eye2world`` poses, the anchor is the world.
    bodies : callable id -> (owner, item_id) or None, or None
        Which ids are body segments: for a segment, its body's owner key and the id that stands
        for the whole body (one memory item); None for an object. Segments whose owner is this
        memory's ``agent`` (its own body) are never remembered. Asked once per id.
    """

    def __init__(
        self,
        *,
        names: Mapping[int, str] | Callable[[int], str | None] | None = None,
        events: EventLog | None = None,
        sink=None,
        agent=None,
        uncertainty: PositionUncertainty | None = None,
        moved_min_distance: float = 0.10,
        moved_n_sigma: float = 3.0,
        max_age: float | None = None,
        capacity: int | None = None,
        view2anchor: np.ndarray | None = None,
        bodies=None,
    ) -> None:
        self.names = NameTable(names)
        if bodies is not None and not callable(bodies):
            raise ValueError(f"bodies must be a callable id -> (owner, item_id) | None, or None, got {bodies!r}")
        self._bodies = bodies
        self._item_lut = np.zeros(64, dtype=np.int64)  # id -> item id; 0 unresolved, _OWN own body
        self._seg_lut = np.zeros(64, dtype=np.int8)  # id -> 1 for a body segment (once resolved)
        self._moved: np.ndarray = _NO_I  # ids of the last look's moved events, ascending
        self.layer_of: Callable[[int], str] = _iconic_layer  # a layered memory names its layers
        # ids -> {id: layer} for the ids whose layer_of is not "iconic" (one call per look instead of
        # one layer_of call per event); used only while layer_of is the function it was given with
        self._layer_exc: Callable[[list[int]], dict[int, str]] = _no_exceptions
        self._layer_exc_for: Callable[[int], str] = _iconic_layer
        if events is not None and sink is not None:
            raise ValueError("give either events (an EventLog) or sink, not both")
        if events is not None and not isinstance(events, EventLog):
            raise ValueError(f"events must be an EventLog, got {events!r}")
        self.events = events if events is not None else EventLog(sink)
        self.agent = agent
        self.uncertainty = uncertainty if uncertainty is not None else PositionUncertainty()
        if not isinstance(self.uncertainty, PositionUncertainty):
            raise ValueError(f"uncertainty must be a PositionUncertainty, got {uncertainty!r}")
        self.moved_min_distance = check_nonnegative("moved_min_distance", moved_min_distance)
        self.moved_n_sigma = check_nonnegative("moved_n_sigma", moved_n_sigma)
        self.max_age = optional_limit("max_age", max_age)
        self.capacity = optional_limit("capacity", capacity, int)
        self._view2anchor = (
            np.eye(4) if view2anchor is None else check_rigid_transform("view2anchor", view2anchor).copy()
        )
        self._anchor2view = invert(self._view2anchor)
        self._last_look: float | None = None
        self._unc_of: PositionUncertainty | None = None
        self._unc = np.zeros(6)
        self._cam_of = None  # the camera _cam holds (a vision Camera: frozen)
        self._cam = np.zeros(10)
        self._n = 0
        self._lut = np.full(64, -1, dtype=np.int64)  # id -> row (-1: not held)
        self._alloc(16)
        # id -> (sense, estimate covariance in the anchor frame) of beliefs from hearing or touch;
        # a look that sees the object takes it out (the belief is then a sight again)
        self._sensed: dict[int, tuple[str, np.ndarray]] = {}

    # ---------------------------------------------------------------- storage
    def _alloc(self, cap: int) -> None:
        n = self._n

        def grow(old, shape, dtype):
            new = np.zeros((cap,) + shape, dtype=dtype)
            if old is not None and n:
                new[:n] = old[:n]
            return new

        g = getattr
        self._ids = grow(g(self, "_ids", None), (), np.int64)
        self._P_anchor = grow(g(self, "_P_anchor", None), (3,), np.float64)  # last seen place
        self._P_view = grow(g(self, "_P_view", None), (3,), np.float64)  # same, current view
        self._P_ref = grow(g(self, "_P_ref", None), (3,), np.float64)  # settled place (moved)
        self._U_anchor = grow(g(self, "_U_anchor", None), (3,), np.float64)  # line of sight when seen
        self._time = grow(g(self, "_time", None), (), np.float64)
        self._dist = grow(g(self, "_dist", None), (), np.float64)
        self._pix = grow(g(self, "_pix", None), (), np.int64)
        self._status = grow(g(self, "_status", None), (), np.int8)
        self._S_ref = grow(g(self, "_S_ref", None), (3, 3), np.float64)  # settled place's estimate cov.
        self._S_est = grow(g(self, "_S_est", None), (3, 3), np.float64)  # belief's estimate covariance
        self._item = grow(g(self, "_item", None), (), np.int64)  # the memory item of the row
        self._ref_cut = grow(g(self, "_ref_cut", None), (), np.bool_)  # settled place from a cut view

    def _remove_rows(self, rows: np.ndarray) -> None:
        if len(rows) == 0:
            return
        rows = np.asarray(rows, dtype=np.int64)
        if self._sensed:  # a forgotten belief leaves no heard/touched mark behind
            clear_sensed(self._sensed, self._ids[rows])
        # the rows before the first removed one keep their places: only the rest move (and their lookup)
        self._n = _k.compact_rows_lut(
            rows,
            self._n,
            self._lut,
            self._ids,
            self._P_anchor,
            self._P_view,
            self._P_ref,
            self._U_anchor,
            self._time,
            self._dist,
            self._pix,
            self._status,
            self._S_ref,
            self._S_est,
            self._item,
            self._ref_cut,
        )

    def __len__(self) -> int:
        return self._n

    def __contains__(self, object_id) -> bool:
        try:
            oid = int(object_id)
        except (TypeError, ValueError, OverflowError):
            return False
        return bool(oid == object_id) and self._row_of(oid) is not None

    def _row_of(self, oid: int) -> int | None:
        """The row holding the id ``oid`` (an int), or None."""
        lut = self._lut
        if 0 <= oid < len(lut):
            r = int(lut[oid])
            if r >= 0:
                return r
        return None

    @property
    def _row(self) -> dict[int, int]:
        """id -> row, as a dict (for checks; the store keeps only the lookup array)."""
        return dict(zip(self._ids[: self._n].tolist(), range(self._n)))

    # ---------------------------------------------------------------- view motion
    @property
    def view_pose(self) -> np.ndarray:
        """Current view pose ``view2anchor`` (4, 4), a copy."""
        return self._view2anchor.copy()

    def set_view_pose(self, view2anchor: np.ndarray) -> None:
        """The view is now at ``view2anchor``: re-express every remembered object (one batched op)."""
        self._set_pose(check_rigid_transform("view2anchor", view2anchor))

    def _set_pose(self, T: np.ndarray) -> None:
        _k.set_pose(
            np.ascontiguousarray(T, dtype=np.float64),
            self._view2anchor,
            self._anchor2view,
            self._P_anchor,
            self._P_view,
            self._n,
        )

    def on_view_moved(self, old_eye2world: np.ndarray, new_eye2world: np.ndarray) -> None:
        """The view frame moved from ``old_eye2world`` to ``new_eye2world`` (the agent's own motion).

        When ``old_eye2world`` is the pose memory already tracks (to 1e-9), the new pose is taken as
        is (exact, nothing accumulates); otherwise the relative motion is composed onto the tracked
        pose.
        """
        old = rigid("old_eye2world", old_eye2world)
        new = rigid("new_eye2world", new_eye2world)
        if _k.pose_close(np.ascontiguousarray(old, dtype=np.float64), self._view2anchor, _POSE_MATCH_ATOL):
            self._set_pose(new)
        else:
            self._set_pose(self._view2anchor @ invert(old) @ new)

    def reexpress(self, old2new: np.ndarray) -> None:
        """The view frame moved by ``old2new`` (maps points in the old view frame to the new one)."""
        T = check_rigid_transform("old2new", old2new)
        self._set_pose(self._view2anchor @ invert(T))

    # ---------------------------------------------------------------- looks
    def observe(
        self, percept, time: float, eye2world: np.ndarray | None = None, view: ViewQuery | None = None
    ) -> list[MemoryEvent] | LazyEvents:
        """Take in one look and return its events (also sent to :attr:`events`).

        Parameters
        ----------
        percept : Percept, Mapping[int, Observation] or iterable of Observation
            What this look saw, in the view frame of this look. A Percept's ``place_in_view`` and
            ``place_covered`` serve as the view query.
        time : float
            Time of the look, seconds (non-decreasing from look to look).
        eye2world : (4, 4) array or None
            The view pose at this look; when given, memory is first re-expressed into it (the
            agent's own motion since the last pose it was told). When None and ``percept`` carries
            an ``eye2world`` (a vision ``Percept`` does: the pose it was rendered from), that one
            is used; with plain observations and no pose, the tracked pose stays.
        view : ViewQuery or None
            Image queries for this look (overrides the percept's). Without one, objects not seen
            get ``Visibility.NOT_SEEN`` and only ``lost`` can fire for them.
        """
        observations, view = unpack_percept(percept, view)
        t = check_time("time", time)
        if self._last_look is not None and t < self._last_look:
            raise ValueError(f"time must not go back: got {t!r} after a look at {self._last_look!r}")
        table = hasattr(observations, "sph")  # a vision ObservationTable: arrays, one time stamp
        if table:
            tab: Any = observations  # a vision ObservationTable: read as arrays (duck-typed)
            if tab.time > t + TIME_EPS:
                raise ValueError(f"observation time {tab.time!r} is after the look time {t!r}")
        else:
            for obs in observations:
                if obs.time > t + TIME_EPS:
                    raise ValueError(f"observation time {obs.time!r} is after the look time {t!r}: {obs!r}")
        if eye2world is None and hasattr(percept, "observations"):
            eye2world = getattr(percept, "eye2world", None)
        if eye2world is not None:
            self._set_pose(rigid("eye2world", eye2world))
        self._last_look = t
        events: list = []  # gathered as flag arrays (see _deliver)
        seen_rows = self._integrate(observations, t, events)
        if self._sensed and len(seen_rows):
            clear_sensed(self._sensed, self._ids[seen_rows])
        self._classify_unseen(seen_rows, t, view, events)
        self._forget_by_limits(t, events)
        return self._deliver(t, events)

    def _gathered(self, pending: list, mute: bool):
        """The flag arrays of ``pending`` (its ``_Flags`` parts) in delivery order: ``gather_events``."""
        parts: list = [(_NO_I, _NO_I, _NO_F), (_NO_I, _NO_I, _NO_F), (_NO_I, _NO_I, _NO_F)]
        for p in pending:
            if type(p) is _Flags:
                parts[p.part] = (p.flags, p.ids, _NO_F if p.disp is None else p.disp)
        (f0, i0, d0), (f1, i1, _), (f2, i2, _) = parts
        return _k.gather_events(f0, i0, d0, f1, i1, f2, i2, _BIT_ORDER, self._seg_lut, mute)

    def _deliver(self, t: float, pending: list) -> list[MemoryEvent] | LazyEvents:
        """Make the gathered events (``_Flags`` parts, or MemoryEvents a subclass appended), in
        delivery order (by id, then kind; ties in the order gathered), send them to
        :attr:`events` and return them.

        With no ready events (the usual case) one kernel call orders them, and while the log wants
        no segment events (``EventLog.segments_wanted``) those are neither made nor sent: the
        returned :class:`LazyEvents` makes them when read."""
        if not pending:
            self._moved = _NO_I
            return []
        agent = self.agent
        if all(type(p) is _Flags for p in pending):
            mute = not self.events.segments_wanted()
            kinds, ids, disp, keep = self._gathered(pending, mute)
            self._moved = ids[kinds == _O_MOVED]
            m = len(kinds)
            if m == 0:
                return []
            K = _KIND_OF_ORDER
            rows = np.nonzero(keep)[0] if mute else None
            il_all = ids.tolist()
            lay = self._layers_now(il_all)  # the layers as at this look, for the later events too
            if rows is None or len(rows) == m:
                kl, il, dl = kinds.tolist(), il_all, disp.tolist()
            else:
                kl, il, dl = kinds[rows].tolist(), ids[rows].tolist(), disp[rows].tolist()
            sent = [
                make_event(
                    t, K[k], oid, agent, "iconic" if k == _O_FORGOT else lay(oid), d if k == _O_MOVED else None, None
                )
                for k, oid, d in zip(kl, il, dl)
            ]
            self.events.emit_all(sent)
            if rows is None or len(rows) == m:
                return sent
            # the rest made only when read
            return LazyEvents(m, lambda: _merge_events(t, agent, kinds, il_all, disp, keep, sent, lay))
        lay = self.layer_of
        flat: list = []  # a subclass's ready events among them: sort everything as tuples
        for p in pending:
            if type(p) is _Flags:
                flat.extend(_expand(p))
            else:
                flat.append((p.object_id * _STRIDE + KIND_ORDER[p.kind], None, p, None, None))
        flat.sort(key=_KEY)
        out = [
            MemoryEvent(t, kind, oid, agent, lay(oid) if layer is None else layer, d) if kind is not None else oid
            for _, kind, oid, d, layer in flat
        ]
        self._moved = np.array([e.object_id for e in out if e.kind is _MOVED], dtype=np.int64)
        self.events.emit_all(out)
        return out

    def set_layer_source(
        self, layer_of: Callable[[int], str], exceptions: Callable[[list[int]], dict[int, str]]
    ) -> None:
        """Name the layers of the events: ``layer_of(id)`` the first layer holding an id, and
        ``exceptions(ids)`` the same answer for many ids at once, as ``{id: layer}`` for those not
        in ``"iconic"`` (a layered memory gives both; they must agree)."""
        self.layer_of = layer_of
        self._layer_exc, self._layer_exc_for = exceptions, layer_of

    def _layers_now(self, ids: list[int]) -> Callable[[int], str]:
        """id -> its layer now, for the ids of a look's events (a snapshot: later changes are not seen)."""
        lay = self.layer_of
        if lay is not self._layer_exc_for:  # set by hand: ask it now, per id
            snap = {oid: lay(oid) for oid in ids}
            return snap.__getitem__
        exc = self._layer_exc(ids)
        if not exc:
            return _iconic_layer
        return lambda oid: exc.get(oid, "iconic")

    def _event(self, t, kind, oid, **kw) -> MemoryEvent:
        if "layer" not in kw:
            kw["layer"] = self.layer_of(int(oid))
        return MemoryEvent(t, kind, int(oid), self.agent, **kw)

    def _unc_params(self) -> np.ndarray:
        """The uncertainty model's parameters as the kernels read them (cached per model)."""
        u = self.uncertainty
        if self._unc_of is not u:
            self._unc = np.array(
                [
                    u.sigma0_depth,
                    u.k_depth,
                    u.exponent,
                    u.lateral_ratio,
                    u.reference_distance,
                    float(u.scale_with_distance),
                ],
                dtype=np.float64,
            )
            self._unc_of = u
        return self._unc

    def _items_of(self, ids: np.ndarray) -> np.ndarray:
        """Item ids of the ids (itself for an object, the body's id for a segment, _OWN for the
        agent's own body); the lookup is asked once per id."""
        items = self._item_lut[ids] if int(ids.max()) < len(self._item_lut) else None
        if items is None or not items.all():
            top, unknown = _k.unknown_items(ids, self._item_lut)
            self._resolve_items(int(top), unknown)
            items = self._item_lut[ids]
        return items

    def _resolve_items(self, top: int, unknown: np.ndarray) -> None:
        """Grow the lookups to hold ``top`` and ask ``bodies`` about the ``unknown`` ids (in order)."""
        if top >= len(self._item_lut):
            size = max(2 * len(self._item_lut), top + 1)
            lut = np.zeros(size, dtype=np.int64)
            lut[: len(self._item_lut)] = self._item_lut
            self._item_lut = lut
            seg = np.zeros(max(size, len(self._seg_lut)), dtype=np.int8)
            seg[: len(self._seg_lut)] = self._seg_lut
            self._seg_lut = seg
        for oid in unknown.tolist():
            b = None if self._bodies is None else self._bodies(oid)
            if b is None:
                item = oid
            else:
                owner, item = b
                if self.agent is not None and owner == self.agent:
                    item = _OWN
                elif type(item) is not int or item < 1:  # an id as the lookup gave it: checked
                    item = check_object_id(item)
                self._seg_lut[oid] = 1
                if item != _OWN:  # the id standing for a body: its events are a body's too
                    if item >= len(self._seg_lut):
                        seg = np.zeros(max(2 * len(self._seg_lut), item + 1), dtype=np.int8)
                        seg[: len(self._seg_lut)] = self._seg_lut
                        self._seg_lut = seg
                    self._seg_lut[item] = 1
            self._item_lut[oid] = item

    def item_of(self, object_id: int) -> int:
        """The memory item ``object_id`` belongs to: itself, or the id standing for its body."""
        oid = check_object_id(object_id)
        lut = self._item_lut
        if oid < len(lut) and lut[oid] != 0:  # asked before
            return int(lut[oid])
        return int(self._items_of(np.array([oid], dtype=np.int64))[0])

    @property
    def moved_ids(self) -> np.ndarray:
        """(m,) int64, ascending: the ids with a ``moved`` event at the last look (empty again
        after a ``decay``, which reports no motion)."""
        return _read_only(self._moved)

    def observed(self, events: list[MemoryEvent]) -> list[MemoryEvent]:
        """``events`` less those about body segments while :attr:`events` wants none
        (``EventLog.segments_wanted``): what a caller that made them should send."""
        muted = self.muted([e.object_id for e in events])
        return events if muted is None else [e for e, m in zip(events, muted) if not m]

    def muted(self, ids: list[int]) -> list[bool] | None:
        """For the ids of events to send: which ones :meth:`observed` would leave out (body
        segments while :attr:`events` wants none), or None when it would leave out none."""
        if not ids or self.events.segments_wanted():
            return None
        seg = self._seg_lut
        n = len(seg)
        return [bool(oid < n and seg[oid]) for oid in ids]

    def forget_held(self, object_ids: list[int]) -> None:
        """Drop remembered objects at once (no event), by ids this memory holds (read from
        :attr:`ids`; see :meth:`forget_ids` for any ids).

        Raises
        ------
        ValueError
            For an id this memory does not hold (nothing is dropped then).
        """
        ids = np.asarray(object_ids, dtype=np.int64).reshape(-1)
        lut = self._lut
        inside = (ids >= 0) & (ids < len(lut))
        rows = np.where(inside, lut[np.where(inside, ids, 0)], -1)
        if len(rows) and (rows < 0).any():
            raise ValueError(f"forget_held: ids not held by this memory: {ids[rows < 0][:5].tolist()}")
        self._remove_rows(rows)

    def is_body(self, object_id: int) -> bool:
        """Is ``object_id`` a segment of a body (another agent's; the own body is never held)?"""
        return self.item_of(object_id) != int(object_id)

    def _integrate(self, observations: list[Observation], t: float, events: list) -> np.ndarray:
        """Store the seen objects; first_seen / seen_again / moved / partial. Returns their rows."""
        k = len(observations)
        if k == 0:
            return np.zeros(0, dtype=np.int64)
        ids, sph, times, pix, cut, sig = observation_arrays(observations)
        ids = np.ascontiguousarray(ids, dtype=np.int64)
        top, unknown = _k.unknown_items(ids, self._item_lut)  # one pass: the largest id, the new ones
        top = int(top)
        if len(unknown) or top >= len(self._item_lut):
            self._resolve_items(top, unknown)
        if top >= len(self._lut):
            lut = np.full(max(2 * len(self._lut), top + 1), -1, dtype=np.int64)
            lut[: len(self._lut)] = self._lut
            self._lut = lut
        if self._n + k > len(self._ids):
            self._alloc(max(2 * len(self._ids), self._n + k))
        rows = np.empty(k, dtype=np.int64)
        flags = np.empty(k, dtype=np.int64)
        disp = np.empty(k, dtype=np.float64)
        n0 = self._n
        self._n = _k.integrate(
            ids,
            self._item_lut,
            np.ascontiguousarray(sph, dtype=np.float64),
            np.ascontiguousarray(times, dtype=np.float64),
            np.ascontiguousarray(pix, dtype=np.int64),
            np.ascontiguousarray(cut, dtype=np.int64),
            np.ascontiguousarray(sig, dtype=np.float64),
            self._lut,
            self._ids,
            self._item,
            self._P_anchor,
            self._P_view,
            self._P_ref,
            self._U_anchor,
            self._time,
            self._dist,
            self._pix,
            self._status,
            self._S_ref,
            self._S_est,
            self._ref_cut,
            n0,
            self._view2anchor,
            self._anchor2view,
            self._unc_params(),
            self.moved_min_distance,
            self.moved_n_sigma,
            _REFINE_RATIO,
            rows,
            flags,
            disp,
        )
        events.append(_Flags(0, flags, ids, disp))
        return rows[rows >= 0]

    def _classify_unseen(self, seen_rows: np.ndarray, t: float, view: ViewQuery | None, events: list) -> None:
        n = self._n
        if n == len(seen_rows):
            return
        if view is not None and is_vision_percept(view):  # the percept's place queries: all in one kernel call
            percept: Any = view
            rows, flags, ids = _k.unseen_look(
                n,
                seen_rows,
                self._P_view,
                percept.ids,
                percept.depth,
                self._camera_params(percept.camera),
                _COVER_MARGIN,
                self._status,
                self._pix,
                self._ids,
                MIN_ABSENT_PIXELS,
            )
            if len(rows):
                events.append(_Flags(1, flags, ids))
            return
        r = _k.unseen_rows(n, seen_rows)
        if len(r) == 0:
            return
        if view is None:
            in_view = covered = np.zeros(len(r), dtype=bool)
        else:
            P = self._P_view[r]
            in_view = _batched(view, "places_in_view", "place_in_view", P)
            covered = np.zeros(len(r), dtype=bool)
            if in_view.any():
                covered[in_view] = _batched(view, "places_covered", "place_covered", P[in_view])
        flags = np.empty(len(r), dtype=np.int64)
        _k.classify_unseen(r, in_view, covered, view is not None, self._status, self._pix, MIN_ABSENT_PIXELS, flags)
        events.append(_Flags(1, flags, self._ids[r]))

    def _camera_params(self, c) -> np.ndarray:
        """A vision camera as ``kernels.query_image`` reads it (kept for the last camera: it is frozen)."""
        if c is not self._cam_of:
            self._cam = np.array(
                [c.cx, c.cy, c.fx, c.fy, float(c.width), float(c.height), c.near, c.far, c.tan_half_h, c.tan_half_v],
                dtype=np.float64,
            )
            self._cam_of = c
        return self._cam

    def _forget_by_limits(self, t: float, events: list) -> None:
        n = self._n
        if n == 0 or (self.max_age is None and self.capacity is None):
            return
        drop = np.zeros(n, dtype=bool)
        if self.max_age is not None:
            drop |= (t - self._time[:n]) > self.max_age
        if self.capacity is not None and int((~drop).sum()) > self.capacity:
            alive = np.nonzero(~drop)[0]
            # most recent first; among equal times the smaller id is kept
            order = np.lexsort((self._ids[alive], -self._time[alive]))
            drop[alive[order[self.capacity :]]] = True
        rows = np.nonzero(drop)[0]
        if len(rows):
            events.append(_Flags(2, np.full(len(rows), _k.F_FORGOT, dtype=np.int64), self._ids[rows].copy()))
        self._remove_rows(rows)

    def decay(self, time: float) -> list[MemoryEvent] | LazyEvents:
        """Apply age forgetting at ``time`` without a look (e.g. while the eyes are closed)."""
        t = check_time("time", time)
        if self._last_look is not None and t < self._last_look:
            raise ValueError(f"time must not go back: got {t!r} after a look at {self._last_look!r}")
        events: list = []
        self._forget_by_limits(t, events)
        return self._deliver(t, events)

    # ---------------------------------------------------------------- queries
    def _query_row(self, object_id) -> int | None:
        oid = check_object_id(object_id)
        r = self._row_of(oid)
        if r is None:
            self.names.check_known(oid)
        return r

    def known_ids(self) -> list[int]:
        """Ids of the remembered objects, ascending."""
        return sorted(self._ids[: self._n].tolist())

    # Read-only row views (storage order, one row per remembered object), for code that works on
    # the whole store at once (LayeredMemory). They change with the next look or forget.
    @property
    def ids(self) -> np.ndarray:
        """(n,) int64: the remembered ids, storage order (``known_ids`` is the sorted list)."""
        return _read_only(self._ids[: self._n])

    @property
    def last_seen(self) -> np.ndarray:
        """(n,) float64, s: when each row's object was last seen."""
        return _read_only(self._time[: self._n])

    @property
    def P_in_view(self) -> np.ndarray:
        """(n, 3) float64, m: each row's believed position in the current view frame."""
        return _read_only(self._P_view[: self._n])

    @property
    def seen_mask(self) -> np.ndarray:
        """(n,) bool: which rows were in the last percept (``Visibility.SEEN``)."""
        st = self._status[: self._n]
        return (st == _SEEN) | (st == _PART)

    @property
    def items(self) -> np.ndarray:
        """(n,) int64: each row's memory item (its own id, or the id standing for its body)."""
        return _read_only(self._item[: self._n])

    def seen_in_cones(self, look_cone: float, scene_cone: float | None):
        """The objects of the last percept (whole or partial), storage order, with their places
        against two cones about the line of sight (view +y), radians (``scene_cone`` None: none).

        Returns ``(ids, items, looked, in_scene)``: (m,) int64, (m,) int64, (m,) bool, (m,) bool
        (``looked``: within ``look_cone``; ``in_scene``: within ``scene_cone``).
        """
        return _k.seen_in_cones(*self._cone_args(look_cone, scene_cone))

    def _cone_args(self, look_cone: float, scene_cone: float | None) -> tuple:
        """The store's columns and the two cones' cosines, as the cone kernels read them."""
        cs = float(np.cos(scene_cone)) if scene_cone is not None else 0.0
        return (
            self._status,
            self._ids,
            self._item,
            self._P_view,
            self._n,
            float(np.cos(look_cone)),
            cs,
            scene_cone is not None,
        )

    def seen_items_in_cones(self, look_cone: float, scene_cone: float | None, outside_lut: np.ndarray):
        """:meth:`seen_in_cones` as a layered memory reads it: ``(items, looked, in_scene, back)``,
        the seen items, those within ``look_cone`` and those within ``scene_cone`` (each (m,)
        int64, ascending, unique), and the seen ids marked in ``outside_lut`` (an id-indexed int8
        array; storage order), whose marks it clears."""
        return _k.seen_items_in_cones(*(*self._cone_args(look_cone, scene_cone), outside_lut))

    def is_seen(self, object_id) -> bool:
        """Was ``object_id`` in the last percept (whole or partial)? False when it is not remembered."""
        r = self._row_of(check_object_id(object_id))
        return r is not None and bool(self._status[r] == _SEEN or self._status[r] == _PART)

    def estimate_covariance(
        self, object_id, frame: str = "view", *, view2world=None, view2shoulder=None
    ) -> np.ndarray | None:
        """Covariance (3, 3) of the believed position from the quality of the looks it came from
        (cut boxes: large along the cut axes), without the growth with age; m**2 in ``frame``."""
        T = self._frame_transform(frame, view2world, view2shoulder)
        r = self._query_row(object_id)
        if r is None:
            return None
        R = self._anchor2view[:3, :3] if T is None else T[:3, :3] @ self._anchor2view[:3, :3]
        return R @ self._S_est[r] @ R.T

    def forget_ids(self, object_ids) -> None:
        """Drop several remembered objects at once (no event); every id must be remembered."""
        ids = [check_object_id(i) for i in object_ids]
        rows = [self._row_of(i) for i in ids]
        missing = [i for i, r in zip(ids, rows) if r is None]
        if missing:
            raise ValueError(f"forget_ids: ids {missing} are not remembered")
        self._remove_rows(np.array(rows, dtype=np.int64))

    def mark_task(self, object_ids, time: float) -> list[int]:
        """Iconic memory has no layers to keep task objects in: checks the arguments, changes
        nothing, returns [] (see :meth:`LayeredMemory.mark_task`)."""
        for i in object_ids:
            check_object_id(i)
        check_time("time", time)
        return []

    def mark_interest(self, object_id, time: float, reason: str = "reach_target") -> bool:
        """Iconic memory has no layers to promote into: checks the arguments, changes nothing.

        Returns whether ``object_id`` is remembered (as :meth:`LayeredMemory.mark_interest`).
        """
        if reason not in REASONS:
            raise ValueError(f"reason must be one of {REASONS}, got {reason!r}")
        check_time("time", time)
        return self.believed(object_id) is not None

    def believed(self, object_id) -> Belief | None:
        """The belief about ``object_id`` in the current view frame.

        Returns None for a well-formed id that is not remembered (never seen, or forgotten).
        Raises ValueError for a malformed id (not an int >= 1) and UnknownObjectError (a
        ValueError) for an id missing from a full names table.
        """
        r = self._query_row(object_id)
        if r is None:
            return None
        b = self._belief(r)
        sensed = self._sensed.get(b.object_id)
        return b if sensed is None else replace(b, sense=sensed[0])

    def _belief(self, r: int, source: str = "iconic") -> Belief:
        return Belief(
            int(self._ids[r]),
            self._P_view[r].copy(),
            float(self._time[r]),
            float(self._dist[r]),
            self._anchor2view[:3, :3] @ self._U_anchor[r],
            int(self._pix[r]),
            _VIS[int(self._status[r])],
            source,
        )

    def id_of(self, name: str) -> int | None:
        """Id of the object called ``name`` (None if the table knows the name but memory does not
        hold it; UnknownObjectError if a full table lacks it)."""
        return self.names.resolve(name, self.known_ids())

    def believed_by_name(self, name: str) -> Belief | None:
        oid = self.id_of(name)
        return None if oid is None else self.believed(oid)

    def observation(self, object_id) -> Observation | None:
        """The remembered observation re-expressed in the current view frame (time = when seen)."""
        b = self.believed(object_id)
        return None if b is None else b.observation

    def observations(self) -> dict[int, Observation]:
        """All remembered observations, current view frame, keyed by id (ascending)."""
        n = self._n
        sph = spherical_from_cartesian(self._P_view[:n])
        out = {}
        for r in np.argsort(self._ids[:n], kind="stable"):
            out[int(self._ids[r])] = Observation(
                int(self._ids[r]),
                float(sph[r, 1]),
                float(sph[r, 2]),
                float(sph[r, 0]),
                float(self._time[r]),
                int(self._pix[r]),
            )
        return out

    def most_recent(self, n: int | None = None) -> list[Observation]:
        """Remembered observations, most recently seen first (ties: smaller id first)."""
        if n is not None:
            n = check_int("n", n, minimum=0)
        obs = self.observations()
        ordered = sorted(obs.values(), key=lambda o: (-o.time, o.object_id))
        return ordered if n is None else ordered[:n]

    def azimuths(self) -> tuple[np.ndarray, np.ndarray]:
        """(ids (n,) int64 ascending, spherical (n, 3) of (distance, azimuth, elevation)) in the view."""
        ids, P = self.positions("view")
        return ids, spherical_from_cartesian(P)

    def positions(self, frame: str = "view", *, view2world=None, view2shoulder=None) -> tuple[np.ndarray, np.ndarray]:
        """All believed positions: (ids (n,) ascending, P (n, 3) metres in ``frame``)."""
        n = self._n
        order = np.argsort(self._ids[:n], kind="stable")
        return self._ids[:n][order].copy(), self._to_frame(self._P_view[:n][order], frame, view2world, view2shoulder)

    def _frame_transform(self, frame, view2world, view2shoulder) -> np.ndarray | None:
        check_choice("frame", frame, _FRAMES)
        if frame == "view":
            return None
        if frame == "anchor":
            return self._view2anchor
        if frame == "world":
            if view2world is None:
                raise ValueError("frame='world' needs view2world (the current eye2world pose)")
            return check_rigid_transform("view2world", view2world)
        if view2shoulder is None:
            raise ValueError("frame='shoulder' needs view2shoulder")
        return check_rigid_transform("view2shoulder", view2shoulder)

    def _to_frame(self, P_view, frame, view2world, view2shoulder) -> np.ndarray:
        T = self._frame_transform(frame, view2world, view2shoulder)
        return np.array(P_view, dtype=np.float64) if T is None else apply(T, P_view)

    def believed_position(
        self, object_id, frame: str = "view", *, view2world=None, view2shoulder=None
    ) -> np.ndarray | None:
        """Where the agent believes ``object_id`` is: (3,) metres in ``frame``, or None.

        ``frame`` is ``"view"`` (current view), ``"world"`` (needs ``view2world``, the current
        eye2world), ``"shoulder"`` (needs ``view2shoulder``) or ``"anchor"`` (memory's own anchor:
        the world when poses were given as eye2world). Errors as in :meth:`believed`.
        """
        T = self._frame_transform(frame, view2world, view2shoulder)
        r = self._query_row(object_id)
        if r is None:
            return None
        p = self._P_view[r].copy()
        return p if T is None else apply(T, p)

    def age(self, object_id, time: float) -> float | None:
        """Seconds since ``object_id`` was last seen, at ``time`` (None if not remembered)."""
        r = self._query_row(object_id)
        if r is None:
            return None
        return self._age(r, time)

    def _age(self, r: int, time) -> float:
        t = check_time("time", time)
        a = t - float(self._time[r])
        if a < -TIME_EPS:
            raise ValueError(f"time {t!r} is before object {int(self._ids[r])} was seen ({float(self._time[r])!r})")
        return max(a, 0.0)

    def sigmas(self, object_id, time: float) -> tuple[float, float] | None:
        """(sigma_depth, sigma_lateral) in metres at ``time`` (see PositionUncertainty)."""
        r = self._query_row(object_id)
        if r is None:
            return None
        sd, sl = self.uncertainty.sigmas(self._age(r, time), self._dist[r])
        return float(sd), float(sl)

    def covariance(
        self, object_id, time: float, frame: str = "view", *, view2world=None, view2shoulder=None
    ) -> np.ndarray | None:
        """Covariance (3, 3) of the believed position at ``time``, square metres, in ``frame``."""
        T = self._frame_transform(frame, view2world, view2shoulder)
        r = self._query_row(object_id)
        if r is None:
            return None
        sd, sl = self.uncertainty.sigmas(self._age(r, time), self._dist[r])
        u_view = self._anchor2view[:3, :3] @ self._U_anchor[r]
        u = u_view if T is None else T[:3, :3] @ u_view
        C = covariance_along(u, sd, sl)
        extra = self._sensed_cov_view(r)
        if extra is not None:  # heard or touched: the sense's own uncertainty on top of the growth with age
            C = C + (extra if T is None else T[:3, :3] @ extra @ T[:3, :3].T)
        return C

    def sample_position(
        self,
        object_id,
        rng: np.random.Generator,
        time: float,
        size: int | None = None,
        frame: str = "view",
        *,
        view2world=None,
        view2shoulder=None,
    ) -> np.ndarray | None:
        """Draw where to reach for a remembered object: N(belief, covariance at ``time``).

        Returns (3,) (``size=None``) or (size, 3) metres in ``frame``; None if not remembered.
        Same ``rng`` state, same draws.
        """
        T = self._frame_transform(frame, view2world, view2shoulder)
        r = self._query_row(object_id)
        if r is None:
            return None
        sd, sl = self.uncertainty.sigmas(self._age(r, time), self._dist[r])
        u_view = self._anchor2view[:3, :3] @ self._U_anchor[r]
        P = sample_along(self._P_view[r], u_view, float(sd), float(sl), rng, size)
        extra = self._sensed_cov_view(r)
        if extra is not None:  # heard or touched: a draw from the sense's own uncertainty added
            L = np.linalg.cholesky(extra + 1e-12 * np.eye(3))
            P = P + (rng.standard_normal(3 if size is None else (int(size), 3)) @ L.T)
        return P if T is None else apply(T, P)

    # ---------------------------------------------------------------- forgetting / events
    def forget(self, object_id=None) -> None:
        """Drop one object (no event), or everything when ``object_id`` is None.

        Forgetting a well-formed id that is not remembered does nothing.
        """
        if object_id is None:
            self._remove_rows(np.arange(self._n))
            return
        r = self._query_row(object_id)
        if r is not None:
            self._remove_rows(np.array([r]))

    def subscribe(self, callback, kinds=None):
        """Call ``callback(event)`` for this memory's events; returns an unsubscribe function."""
        return self.events.subscribe(callback, kinds)

    # ---------------------------------------------------------------- other senses (hearing, touch)
    def _sensed_cov_view(self, r: int) -> np.ndarray | None:
        """The heard or touched belief's own covariance (3, 3) in the current view, or None (a sight)."""
        sensed = self._sensed.get(int(self._ids[r])) if self._sensed else None
        if sensed is None:
            return None
        R = self._anchor2view[:3, :3]
        return R @ sensed[1] @ R.T

    def sense_of(self, object_id) -> str | None:
        """Which sense the belief about ``object_id`` comes from (``"sight"``, ``"heard"``,
        ``"touch"``), or None when it is not remembered."""
        r = self._query_row(object_id)
        if r is None:
            return None
        sensed = self._sensed.get(int(self._ids[r]))
        return "sight" if sensed is None else sensed[0]

    def observe_sensed(
        self,
        object_id,
        p_in_view,
        cov_in_view,
        time: float,
        sense: str,
        eye2world: np.ndarray | None = None,
    ) -> list[MemoryEvent]:
        """Take in one non-visual observation of one object: where it was heard or touched.

        Parameters
        ----------
        object_id : int
            The object (or body segment; the agent's own body is ignored).
        p_in_view : (3,) array
            Where the sense places it, metres, in the view frame at ``time``.
        cov_in_view : (3, 3) array
            Its covariance in the same frame, m**2 (symmetric, positive semi-definite).
        time : float
            When, s (not before the last look).
        sense : {"heard", "touch"}
        eye2world : (4, 4) array, optional
            The view pose then (memory is first re-expressed into it, as for a look).

        Rules (docs/hearing.md#hearing-in-memory): an object not remembered gets a new belief
        (``first_heard`` or ``touched``). For a remembered one, the displacement from its settled
        place is compared with the combined uncertainty (the settled place's, its growth with age,
        and the new one's) as a look does: outside it, the new place replaces the belief
        (``moved``); inside it, the new place replaces the belief only when it is at least as sharp
        as the belief is now, so a heard place never overrides a sharper sight. A touch confirms
        (``touched``). Returns the events (also sent to :attr:`events`).
        """
        oid = check_object_id(object_id)
        check_choice("sense", sense, SENSES[1:])
        p = check_finite_array("p_in_view", p_in_view, (3,)).astype(np.float64)
        C = check_finite_array("cov_in_view", cov_in_view, (3, 3)).astype(np.float64)
        if np.abs(C - C.T).max() > 1e-9 * max(1.0, float(np.abs(C).max())) or np.linalg.eigvalsh(C).min() < -1e-12:
            raise ValueError(f"cov_in_view must be symmetric positive semi-definite, got {C.tolist()!r}")
        t = check_time("time", time)
        if self._last_look is not None and t < self._last_look - TIME_EPS:
            raise ValueError(f"time must not go back: got {t!r} after a look at {self._last_look!r}")
        if eye2world is not None:
            self._set_pose(check_rigid_transform("eye2world", eye2world))
        item = int(self._items_of(np.array([oid], dtype=np.int64))[0])
        if item == _OWN:
            return []
        d = float(np.linalg.norm(p))
        if d <= 0.0:
            raise ValueError(f"p_in_view must not be the eye itself, got {p.tolist()!r}")
        M = self._view2anchor[:3, :3]
        z = apply(self._view2anchor, p)
        S = M @ C @ M.T
        events: list[MemoryEvent] = []
        r = self._row_of(oid)
        new = r is None
        if r is not None:
            disp = z - self._P_ref[r]
            dn = float(np.linalg.norm(disp))
            age = max(t - float(self._time[r]), 0.0)
            sd, sl = self.uncertainty.sigmas(age, self._dist[r])
            grow = covariance_along(self._U_anchor[r], float(sd), float(sl))
            S_old = self._S_ref[r]  # a heard or touched settled place holds that sense's covariance
            if dn > 0.0:
                u = disp / dn
                var_along = float(u @ (S_old + grow + S) @ u)
            else:
                var_along = 0.0
            moved = dn > max(self.moved_min_distance, self.moved_n_sigma * np.sqrt(var_along))
            S_now = self._S_est[r] + grow
            if not moved and np.trace(S) > np.trace(S_now):
                return []  # no sharper than what memory holds: the belief stays
            if moved:
                events.append(self._event(t, EventKind.MOVED, oid, displacement=dn))
        else:
            if self._n + 1 > len(self._ids):
                self._alloc(2 * len(self._ids))
            r = self._n
            top = oid
            if top >= len(self._lut):
                lut = np.full(max(2 * len(self._lut), top + 1), -1, dtype=np.int64)
                lut[: len(self._lut)] = self._lut
                self._lut = lut
            self._ids[r] = oid
            self._item[r] = item
            self._lut[oid] = r
            self._n += 1
            self._status[r] = _NOT
        if sense == "touch":
            events.append(self._event(t, EventKind.TOUCHED, oid))
        elif new:
            events.append(self._event(t, EventKind.FIRST_HEARD, oid))
        self._P_anchor[r] = z
        self._P_view[r] = apply(self._anchor2view, z)
        self._P_ref[r] = z
        self._S_ref[r] = S  # a later sight within this uncertainty is no move
        self._S_est[r] = S
        self._ref_cut[r] = True  # the next sight settles the place where it sees it
        self._U_anchor[r] = (M @ p) / d
        self._time[r] = t
        self._dist[r] = d
        self._pix[r] = 0
        self._sensed[oid] = (sense, S)
        events.sort(key=lambda e: (e.object_id, KIND_ORDER[e.kind]))
        self.events.emit_all(events)
        return events

    def observe_heard(self, object_id, p_in_view, cov_in_view, time: float, eye2world=None) -> list[MemoryEvent]:
        """Where ``object_id`` was heard (an auditory localisation): see :meth:`observe_sensed`."""
        return self.observe_sensed(object_id, p_in_view, cov_in_view, time, "heard", eye2world)

    def observe_touched(
        self, object_id, p_in_view, time: float, sigma: float = 0.005, eye2world=None
    ) -> list[MemoryEvent]:
        """Where a hand felt ``object_id`` (isotropic ``sigma`` m): see :meth:`observe_sensed`."""
        s = check_positive("sigma", sigma)
        return self.observe_sensed(object_id, p_in_view, s * s * np.eye(3), time, "touch", eye2world)


def _expand(p: _Flags) -> list:
    """A ``_Flags`` part as ``(key, kind, id, displacement, layer)`` tuples, in the order gathered."""
    out: list = []
    add = out.append
    news = np.nonzero(p.flags)[0]
    disp = [None] * len(news) if p.disp is None else p.disp[news].tolist()
    for f, oid, d in zip(p.flags[news].tolist(), p.ids[news].tolist(), disp):
        key = oid * _STRIDE
        if f & _k.F_FIRST:
            add((key + _O_FIRST, _FIRST, oid, None, None))
        if f & _k.F_AGAIN:
            add((key + _O_AGAIN, _AGAIN, oid, None, None))
        if f & _k.F_MOVED:
            add((key + _O_MOVED, _MOVED, oid, d, None))
        if f & _k.F_PARTIAL:
            add((key + _O_PARTIAL, _PARTIAL, oid, None, None))
        if f & _k.F_LOST:
            add((key + _O_LOST, _LOST, oid, None, None))
        if f & _k.F_OCCLUDED:
            add((key + _O_OCCL, _OCCL, oid, None, None))
        elif f & _k.F_ABSENT:
            add((key + _O_ABSENT, _ABSENT, oid, None, None))
        if f & _k.F_FORGOT:
            add((key + _O_FORGOT, _FORGOT, oid, None, "iconic"))
    return out


def _merge_events(t: float, agent, kinds, ids: list, disp, keep, sent: list, lay) -> list[MemoryEvent]:
    """The look's events in order: the ``sent`` ones where ``keep``, the others made now from the
    look's flag arrays (``lay``: id -> its layer at the look)."""
    it_sent = iter(sent)
    K = _KIND_OF_ORDER
    out = []
    for k, oid, d, kept in zip(kinds.tolist(), ids, disp.tolist(), keep.tolist()):
        if kept:
            out.append(next(it_sent))
        else:
            out.append(
                make_event(
                    t, K[k], oid, agent, "iconic" if k == _O_FORGOT else lay(oid), d if k == _O_MOVED else None, None
                )
            )
    return out


def _iconic_layer(object_id: int) -> str:
    return "iconic"


def _no_exceptions(ids: list[int]) -> dict[int, str]:
    return {}


def clear_sensed(sensed: dict, ids) -> None:
    """Seen again: these ids' beliefs are sights now (``IconicMemory`` keeps the heard and touched
    ones in ``sensed``, id -> (sense, covariance))."""
    for oid in np.asarray(ids).tolist():
        sensed.pop(int(oid), None)


def _read_only(a: np.ndarray) -> np.ndarray:
    v = a.view()
    v.flags.writeable = False
    return v


def _batched(view, batch_name: str, single_name: str, P: np.ndarray) -> np.ndarray:
    """Ask the view query about the places P (n, 3): batched method if offered, else one by one."""
    fn = getattr(view, batch_name, None)
    if callable(fn):
        out = np.asarray(fn(P), dtype=bool).reshape(-1)
        if out.shape != (len(P),):
            raise ValueError(f"{batch_name} must return {len(P)} booleans, got shape {out.shape}")
        return out
    single = getattr(view, single_name)
    return np.fromiter((bool(single(p)) for p in P), dtype=bool, count=len(P))
