"""Beyond the paper: iconic memory plus world-space short-term and long-term memory.

One belief per object lives in a single batched store (an :class:`IconicMemory` anchored in the
world frame when poses are given as ``eye2world``). Three *layers* decide how long a belief is
kept; an object stays believed while any layer holds it:

- **iconic**: every seen object, forgotten ``iconic.max_age`` s after it was last seen, at most
  ``iconic.capacity`` objects (least recently seen go first);
- **stm** (working memory): the items looked at or seen moving, by the heuristics of
  :class:`PromotionRules`; forgotten ``stm.max_age`` s after they were last *refreshed* (seen, or
  promoted again), at most ``stm.capacity`` items (least recently refreshed go first);
- **ltm** (scene memory, kept for minutes): the items seen near a fixation, reach targets, task
  objects, and STM items rehearsed ``ltm_rehearsals`` times; same forgetting with the ``ltm``
  limits.

STM and LTM hold *items*: an object, or a whole body (all its segments are one item, whichever of
them is seen); the agent's own body is never held (``bodies`` lookup, see ``IconicMemory``).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from operator import itemgetter

import numpy as np

from ..validate import check_nonnegative, check_positive
from . import kernels as _k
from .base import REASONS, Belief, ViewQuery, check_object_id
from .events import KIND_ORDER, EventKind, EventLog, LazyEvents, MemoryEvent, make_event
from .iconic import IconicMemory, check_time, optional_limit
from .uncertainty import PositionUncertainty

LAYERS = ("iconic", "stm", "ltm")
_PROMOTED, _EVICTED, _FORGOTTEN = EventKind.PROMOTED, EventKind.EVICTED, EventKind.FORGOTTEN
_O_PROMOTED, _O_EVICTED, _O_FORGOTTEN = (KIND_ORDER[k] for k in (_PROMOTED, _EVICTED, _FORGOTTEN))
_BY_ID_KIND = itemgetter(0, 1)  # a pending event's (id, kind order)


@dataclass(frozen=True, slots=True)
class Retention:
    """Forgetting limits of one layer: ``max_age`` seconds (None: no limit), ``capacity`` objects
    (None: no limit)."""

    max_age: float | None = None
    capacity: int | None = None

    def __post_init__(self) -> None:
        optional_limit("max_age", self.max_age)
        optional_limit("capacity", self.capacity, int)


@dataclass(frozen=True, slots=True)
class PromotionRules:
    """Which objects become objects of interest (promoted to STM), and when STM becomes LTM.

    Attributes
    ----------
    look_cone : float
        Radians. A seen object whose direction is within this angle of the line of sight (view +y)
        is *looked at* and promoted to STM. Default 10 degrees (half of a 20-degree attention
        cone; docs/model.md#human-data: 10-30 degrees, fovea about 5).
    scene_cone : float or None
        Radians. A seen object within this angle of the line of sight enters LTM, the scene
        memory: people keep the objects of a scene they looked at for minutes (Hollingworth &
        Henderson 2002) and reach for them from memory (Tatler & Land 2011). Default 30 degrees
        (the wide end of the attention cone). None: only rehearsal, reach targets and task
        objects enter LTM.
    promote_moving : bool
        Promote an object when a ``moved`` event fires for it. Default True.
    ltm_rehearsals : int
        An STM object rehearsed this many times in all enters LTM. Default 3.
    rehearsal_interval : float
        Seconds; a promotion of an object already in STM counts as a new rehearsal only this long
        after the last counted one, so three glances a second apart, or two seconds of sustained
        looking, make an LTM object, but three consecutive looks at 10 Hz do not. Default 1.0.
    reach_to_ltm : bool
        ``mark_interest(..., reason="reach_target")`` or ``reason="task"`` puts the object in LTM at
        once. Default True.
    """

    look_cone: float = float(np.radians(10.0))
    scene_cone: float | None = float(np.radians(30.0))
    promote_moving: bool = True
    ltm_rehearsals: int = 3
    rehearsal_interval: float = 1.0
    reach_to_ltm: bool = True

    def __post_init__(self) -> None:
        check_positive("look_cone", self.look_cone)
        if self.look_cone > np.pi:
            raise ValueError(f"look_cone must be <= pi rad, got {self.look_cone!r}")
        if self.scene_cone is not None and not 0.0 < check_positive("scene_cone", self.scene_cone) <= np.pi:
            raise ValueError(f"scene_cone must be in (0, pi] rad or None, got {self.scene_cone!r}")
        optional_limit("ltm_rehearsals", self.ltm_rehearsals, int)
        check_nonnegative("rehearsal_interval", self.rehearsal_interval)


@dataclass(slots=True)
class LayerEntry:
    """Bookkeeping of one object in a world layer (positions live in the shared store)."""

    object_id: int
    promoted: float
    refreshed: float
    rehearsals: int = 1
    reasons: set[str] = field(default_factory=set)
    last_rehearsal: float = 0.0


class LayeredMemory:
    """Iconic memory plus world STM and LTM (a :class:`~eyehand.memory.MemoryModel`).

    Parameters
    ----------
    names, events, sink, agent, uncertainty, moved_min_distance, moved_n_sigma
        As for :class:`IconicMemory`.
    iconic : Retention
        Default ``Retention(max_age=10.0, capacity=256)`` (design default).
    stm : Retention
        Default ``Retention(max_age=20.0, capacity=4)``: visual working memory holds about 3-4
        objects (Luck & Vogel 1997); unrehearsed short-term recall fades within about 20 s
        (Peterson & Peterson 1959).
    ltm : Retention
        Default ``Retention(max_age=600.0, capacity=100)``: the objects of a scene looked at are
        remembered for minutes and longer (Hollingworth & Henderson 2002); 10 minutes and 100
        items are design defaults.
    rules : PromotionRules
    bodies : callable or None
        As for :class:`IconicMemory` (body segments -> one item per body; the own body skipped).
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
        iconic: Retention = Retention(10.0, 256),
        stm: Retention = Retention(20.0, 4),
        ltm: Retention = Retention(600.0, 100),
        rules: PromotionRules = PromotionRules(),
        view2anchor: np.ndarray | None = None,
        bodies=None,
    ) -> None:
        for name, value, kind in (
            ("iconic", iconic, Retention),
            ("stm", stm, Retention),
            ("ltm", ltm, Retention),
            ("rules", rules, PromotionRules),
        ):
            if not isinstance(value, kind):
                raise ValueError(f"{name} must be a {kind.__name__}, got {value!r}")
        self.store = IconicMemory(
            names=names,
            events=events,
            sink=sink,
            agent=agent,
            uncertainty=uncertainty,
            moved_min_distance=moved_min_distance,
            moved_n_sigma=moved_n_sigma,
            view2anchor=view2anchor,
            bodies=bodies,
        )
        self.store.set_layer_source(self._first_layer, self._layer_exceptions)
        self.events = self.store.events
        self.agent = agent
        self.retention = {"iconic": iconic, "stm": stm, "ltm": ltm}
        self.rules = rules
        self.stm: dict[int, LayerEntry] = {}
        self.ltm: dict[int, LayerEntry] = {}
        # ids in the store but no longer in the iconic layer (held by STM/LTM only): a small set
        self._outside: set[int] = set()
        self._out_lut = np.zeros(64, dtype=np.int8)  # id -> 1 while in _outside (the same set, for kernels)
        # a lower bound of the entries' ``refreshed`` per world layer (it only grows): no entry is
        # older than the age limit while the bound is not (the age scan is skipped)
        self._oldest = {"stm": np.inf, "ltm": np.inf}
        self._last: float | None = None
        self._task: set[int] = set()  # ids the agent's task names (mark_task)

    # ---------------------------------------------------------------- view motion
    @property
    def view_pose(self) -> np.ndarray:
        return self.store.view_pose

    def set_view_pose(self, view2anchor: np.ndarray) -> None:
        self.store.set_view_pose(view2anchor)

    def on_view_moved(self, old_eye2world: np.ndarray, new_eye2world: np.ndarray) -> None:
        self.store.on_view_moved(old_eye2world, new_eye2world)

    def reexpress(self, old2new: np.ndarray) -> None:
        self.store.reexpress(old2new)

    # ---------------------------------------------------------------- looks
    def observe(
        self, percept, time: float, eye2world: np.ndarray | None = None, view: ViewQuery | None = None
    ) -> list[MemoryEvent] | LazyEvents:
        """Take in one look (see :meth:`IconicMemory.observe`), then promote and forget.

        Returns the store's events followed by this memory's ``promoted``/``forgotten`` events
        (a :class:`LazyEvents` where the store's is one).
        """
        t = check_time("time", time)
        if self._last is not None and t < self._last:
            raise ValueError(f"time must not go back: got {t!r} after {self._last!r}")
        events = self.store.observe(percept, t, eye2world, view)
        self._last = t
        st = self.store
        items_u, looked_u, scene_u, back = st.seen_items_in_cones(
            self.rules.look_cone, self.rules.scene_cone, self._out_lut
        )
        if len(back):  # seen: in the iconic layer again (their marks are cleared)
            self._outside.difference_update(back.tolist())
        seen_items = set(items_u.tolist())
        for layer in (self.stm, self.ltm):
            if len(layer) <= len(seen_items):
                for item, entry in layer.items():
                    if item in seen_items:
                        entry.refreshed = t
            else:
                for item in seen_items:
                    found = layer.get(item)
                    if found is not None:
                        found.refreshed = t
        reasons: dict[int, set[str]] = {i: {"looked_at"} for i in looked_u.tolist()}
        scene = set(scene_u.tolist())
        if self.rules.promote_moving:
            for oid in st.moved_ids.tolist():  # the look's moved events (built or not)
                reasons.setdefault(st.item_of(oid), set()).add("moving")
        task: set[int] = set()
        if self._task:  # task objects seen while LTM does not hold them: into LTM now
            task = {it for it in map(st.item_of, filter(st.is_seen, self._task)) if it not in self.ltm}
        mine: list[tuple] = []
        stm_d, ltm_d = self.stm, self.ltm
        # seen again in the scene only, held by LTM and not STM: _promote's refresh (the common case;
        # it makes no entry and no event, so it need not wait for the others' order)
        refresh = scene.difference(reasons, task, stm_d).intersection(ltm_d)
        for item in refresh:
            f = ltm_d[item]
            f.refreshed = t
            if f.rehearsals < 1:
                f.rehearsals = 1
            f.last_rehearsal = t
            f.reasons.add("scene")
        rest = (reasons.keys() | scene | task) - refresh if refresh else reasons.keys() | scene | task
        for item in sorted(rest):
            why = reasons.get(item, {"scene"} if item in scene else set())
            if item in task:
                why = why | {"task"}
            to_ltm = item in scene or (item in task and self.rules.reach_to_ltm)
            stm = item in reasons or (item in task and not self.rules.reach_to_ltm)
            self._promote(item, t, why, to_ltm=to_ltm, out=mine, stm=stm)
        mine += self._forget_by_limits(t)
        if not mine:
            return events
        return events + self._send_lazy(t, mine)

    def _send_lazy(self, t: float, pending: list[tuple]) -> list[MemoryEvent] | LazyEvents:
        """Make this memory's pending events (``(id, kind order, kind, layer, reason)`` tuples) in
        delivery order (by id, then kind; ties in the order made), send those the log wants
        (``IconicMemory.muted``) and return them all; those not sent are made only when read (a
        :class:`LazyEvents`)."""
        pending.sort(key=_BY_ID_KIND)
        agent = self.agent
        muted = self.store.muted([p[0] for p in pending])
        if muted is None:
            out = [make_event(t, kind, oid, agent, layer, None, why) for oid, _, kind, layer, why in pending]
            self.events.emit_all(out)
            return out
        sent = [
            make_event(t, kind, oid, agent, layer, None, why)
            for (oid, _, kind, layer, why), m in zip(pending, muted)
            if not m
        ]
        self.events.emit_all(sent)
        if len(sent) == len(pending):
            return sent

        def make() -> list[MemoryEvent]:
            it = iter(sent)
            return [
                next(it) if not m else make_event(t, kind, oid, agent, layer, None, why)
                for (oid, _, kind, layer, why), m in zip(pending, muted)
            ]

        return LazyEvents(len(pending), make)

    def _first_layer(self, object_id: int) -> str:
        """The first layer holding ``object_id`` (``"iconic"`` for one just seen or not held)."""
        if object_id not in self._outside:
            return "iconic"
        item = self.store.item_of(object_id)
        return "stm" if item in self.stm else ("ltm" if item in self.ltm else "iconic")

    def _layer_exceptions(self, ids: list[int]) -> dict[int, str]:
        """``{id: _first_layer(id)}`` for the ids not in the iconic layer (all others: "iconic")."""
        if not self._outside:
            return {}
        return {oid: self._first_layer(oid) for oid in self._outside.intersection(ids)}

    def _promote(self, oid: int, t: float, reasons: set[str], to_ltm: bool, out: list, stm: bool = True) -> None:
        e = self.stm.get(oid)
        if e is None and not stm and to_ltm:
            f = self.ltm.get(oid)
            if f is not None:  # seen again in the scene: refresh its scene-memory entry
                f.refreshed = t
                f.rehearsals = max(f.rehearsals, 1)
                f.last_rehearsal = t
                f.reasons |= reasons
                return
        if e is None and not stm:  # straight into the scene memory
            e = LayerEntry(oid, t, t, 1, set(reasons), t)
        elif e is None:
            e = self.stm[oid] = LayerEntry(oid, t, t, 1, set(reasons), t)
            self._oldest["stm"] = min(self._oldest["stm"], t)
            out.append((oid, _O_PROMOTED, _PROMOTED, "stm", _why(reasons)))
        else:
            if t - e.last_rehearsal >= self.rules.rehearsal_interval:
                e.rehearsals += 1
                e.last_rehearsal = t
            e.refreshed = t
            e.reasons |= reasons
        if to_ltm or e.rehearsals >= self.rules.ltm_rehearsals:
            f = self.ltm.get(oid)
            if f is None:
                self.ltm[oid] = LayerEntry(oid, t, t, e.rehearsals, set(e.reasons), e.last_rehearsal)
                self._oldest["ltm"] = min(self._oldest["ltm"], t)
                out.append((oid, _O_PROMOTED, _PROMOTED, "ltm", _why(reasons)))
            else:
                f.refreshed = t
                f.rehearsals = max(f.rehearsals, e.rehearsals)
                f.last_rehearsal = e.last_rehearsal
                f.reasons |= e.reasons

    def mark_task(self, object_ids, time: float) -> list[int]:
        """Mark ``object_ids`` as the objects the agent's task names (reason ``"task"``).

        A task object enters LTM (the scene memory, with a ``promoted`` event, ``reason="task"``)
        at once if it is remembered, else when it is first seen, and again whenever it is seen
        while LTM no longer holds it (with ``rules.reach_to_ltm`` False: STM instead). It does not
        enter STM by being named.
        The marks add up over calls. Returns the ids promoted now, ascending.
        """
        t = check_time("time", time)
        ids = sorted({check_object_id(i) for i in object_ids})
        if self._last is not None and t < self._last:
            raise ValueError(f"time must not go back: got {t!r} after {self._last!r}")
        self._task.update(ids)
        now = [oid for oid in ids if self.store.believed(oid) is not None]
        if not now:
            return []
        self._last = t
        out: list[tuple] = []
        for item in sorted({self.store.item_of(oid) for oid in now}):
            self._promote(item, t, {"task"}, self.rules.reach_to_ltm, out, stm=not self.rules.reach_to_ltm)
        out += self._forget_by_limits(t)
        self._send_lazy(t, out)
        return now

    @property
    def task_objects(self) -> frozenset[int]:
        """The ids marked by :meth:`mark_task`."""
        return frozenset(self._task)

    def mark_interest(self, object_id, time: float, reason: str = "reach_target") -> bool:
        """Promote a remembered object because the behaviour cares about it (e.g. a reach request).

        ``reason`` is one of ``"reach_target"``, ``"looked_at"``, ``"moving"``, ``"user"``,
        ``"task"`` (an object the agent's task names); a reach target or a task object also enters
        LTM when ``rules.reach_to_ltm``. A body segment promotes its whole body (one item). Returns False (and does nothing) when
        the object is not remembered; errors for bad ids as in :meth:`believed`.
        """
        if reason not in REASONS:
            raise ValueError(f"reason must be one of {REASONS}, got {reason!r}")
        t = check_time("time", time)
        if self.store.believed(object_id) is None:
            return False
        if self._last is not None and t < self._last:
            raise ValueError(f"time must not go back: got {t!r} after {self._last!r}")
        self._last = t
        out: list[tuple] = []
        self._promote(
            self.store.item_of(object_id),
            t,
            {reason},
            reason in ("reach_target", "task") and self.rules.reach_to_ltm,
            out,
        )
        out += self._forget_by_limits(t)  # capacities hold after every promotion
        self._send_lazy(t, out)
        return True

    def _forget_by_limits(self, t: float) -> list[tuple]:
        """Apply the layers' limits. ``forgotten`` only where the belief goes (no layer holds it
        any more), ``evicted`` where it leaves one layer and another still holds it. Returns the
        events as ``(id, kind order, kind, layer, None)`` tuples (see :meth:`_send`)."""
        out: list[tuple] = []
        st = self.store
        # iconic layer (per stored id): by time since seen, then capacity by recency (ties: smaller id kept)
        ids, times, items = st.ids, st.last_seen, st.items
        r = self.retention["iconic"]
        left_rows = _k.leaving_iconic_lut(
            ids,
            times,
            self._out_lut,
            t,
            -1.0 if r.max_age is None else float(r.max_age),
            -1 if r.capacity is None else int(r.capacity),
        )
        left = ids[left_rows].tolist()
        if left:
            self._outside.update(left)
            self._mark_outside(left)
        dropped: dict[int, str] = {}  # item -> the world layer it left last
        for name, layer in (("stm", self.stm), ("ltm", self.ltm)):
            r = self.retention[name]
            drop = []
            if r.max_age is not None and t - self._oldest[name] > r.max_age:
                drop = [oid for oid, e in layer.items() if t - e.refreshed > r.max_age]
                for oid in drop:
                    del layer[oid]
                self._oldest[name] = min((e.refreshed for e in layer.values()), default=np.inf)
            if r.capacity is not None and len(layer) > r.capacity:
                ranked = sorted(layer.values(), key=lambda e: (-e.refreshed, -e.rehearsals, e.object_id))
                for e in ranked[r.capacity :]:
                    del layer[e.object_id]
                    drop.append(e.object_id)
            for item in drop:
                dropped[item] = name
        if not left and not dropped:
            return out
        # which stored ids lose their belief: outside the iconic layer, their item in no world layer
        if dropped:  # the rows outside it that just left it or whose item was dropped, storage order
            rows = _k.losing_rows(ids, items, self._out_lut, left_rows, np.array(sorted(dropped), dtype=np.int64))
            cand = list(zip(ids[rows].tolist(), items[rows].tolist()))
        else:  # only the rows that left the iconic layer (all outside it now), in storage order
            cand = list(zip(left, items[left_rows].tolist()))
        stm_d, ltm_d = self.stm, self.ltm
        gone = [oid for oid, it in cand if it not in stm_d and it not in ltm_d]
        if len(gone) == len(cand) and not dropped:  # all of them forgotten (the common case)
            out.extend((oid, _O_FORGOTTEN, _FORGOTTEN, "iconic", None) for oid in gone)
        else:
            gone_set = set(gone)
            left_layer = dict.fromkeys(left, "iconic")  # id -> the layer it left last
            for oid in left:
                if oid not in gone_set:
                    out.append((oid, _O_EVICTED, _EVICTED, "iconic", None))
            gone_items = {it for oid, it in cand if oid in gone_set}
            for item, name in dropped.items():
                if item not in gone_items:
                    out.append((item, _O_EVICTED, _EVICTED, name, None))
            for oid, it in cand:
                if oid in gone_set:
                    out.append((oid, _O_FORGOTTEN, _FORGOTTEN, dropped.get(it, left_layer.get(oid, "iconic")), None))
        if gone:
            self._outside.difference_update(gone)
            _k.mark_ids(self._out_lut, np.array(gone, dtype=np.int64), 0)
            st.forget_held(gone)
        return out

    def _mark_outside(self, ids: list[int]) -> None:
        """Set the ids' marks in ``_out_lut`` (grown to hold them)."""
        top = max(ids)
        if top >= len(self._out_lut):
            lut = np.zeros(max(2 * len(self._out_lut), top + 1), dtype=np.int8)
            lut[: len(self._out_lut)] = self._out_lut
            self._out_lut = lut
        self._out_lut[ids] = 1

    def decay(self, time: float) -> list[MemoryEvent]:
        """Apply every layer's age limit at ``time`` without a look."""
        t = check_time("time", time)
        if self._last is not None and t < self._last:
            raise ValueError(f"time must not go back: got {t!r} after {self._last!r}")
        self._last = t
        out = self._forget_by_limits(t)
        return list(self._send_lazy(t, out)) if out else []

    # ---------------------------------------------------------------- queries
    def layers_of(self, object_id) -> tuple[str, ...]:
        """The layers holding ``object_id`` (empty if none)."""
        oid = check_object_id(object_id)
        if oid not in self.store:
            return ()
        item = self.store.item_of(oid)
        iconic = oid not in self._outside
        return tuple(name for name, held in zip(LAYERS, (iconic, item in self.stm, item in self.ltm)) if held)

    def layer_ids(self, layer: str) -> list[int]:
        """Ids held by ``layer`` ("iconic", "stm" or "ltm"), ascending (for STM and LTM: the items,
        a body by the id that stands for it)."""
        if layer not in LAYERS:
            raise ValueError(f"layer must be one of {LAYERS}, got {layer!r}")
        if layer == "iconic":
            return [oid for oid in self.store.known_ids() if oid not in self._outside]
        return sorted(self.stm if layer == "stm" else self.ltm)

    def believed(self, object_id) -> Belief | None:
        """As :meth:`IconicMemory.believed`; ``source`` is the first layer holding it
        ("iconic", then "stm", then "ltm")."""
        b = self.store.believed(object_id)
        if b is None:
            return None
        if b.object_id not in self._outside:
            return b  # the iconic layer holds it: the store's belief, source "iconic", as it is
        return replace(b, source=self.layers_of(object_id)[0])

    def forget(self, object_id=None) -> None:
        """Drop one object from every layer (no event), or everything when None."""
        self.store.forget(object_id)
        if object_id is None:
            self._outside.clear()
            self._out_lut[:] = 0
            self.stm.clear()
            self.ltm.clear()
            return
        oid = check_object_id(object_id)
        self._outside.discard(oid)
        if oid < len(self._out_lut):
            self._out_lut[oid] = 0
        item = self.store.item_of(oid)
        if item == oid or not any(self.store.item_of(i) == item for i in self.store.known_ids()):
            self.stm.pop(item, None)  # a body item stays while some of its segments are held
            self.ltm.pop(item, None)

    def known_ids(self) -> list[int]:
        return self.store.known_ids()

    def __len__(self) -> int:
        return len(self.store)

    def __contains__(self, object_id) -> bool:
        return object_id in self.store

    # Thin delegation: positions live in the store.
    def believed_position(self, object_id, frame: str = "view", **transforms):
        return self.store.believed_position(object_id, frame, **transforms)

    def positions(self, frame: str = "view", **transforms):
        return self.store.positions(frame, **transforms)

    def observation(self, object_id):
        return self.store.observation(object_id)

    def observations(self):
        return self.store.observations()

    def most_recent(self, n: int | None = None):
        return self.store.most_recent(n)

    def id_of(self, name: str):
        return self.store.id_of(name)

    def believed_by_name(self, name: str):
        oid = self.id_of(name)
        return None if oid is None else self.believed(oid)

    def age(self, object_id, time: float):
        return self.store.age(object_id, time)

    def sigmas(self, object_id, time: float):
        return self.store.sigmas(object_id, time)

    def covariance(self, object_id, time: float, frame: str = "view", **transforms):
        return self.store.covariance(object_id, time, frame, **transforms)

    def sample_position(self, object_id, rng, time: float, size: int | None = None, frame: str = "view", **transforms):
        return self.store.sample_position(object_id, rng, time, size, frame, **transforms)

    def subscribe(self, callback, kinds=None):
        return self.events.subscribe(callback, kinds)

    # ---------------------------------------------------------------- other senses (hearing, touch)
    def sense_of(self, object_id) -> str | None:
        """``"sight"``, ``"heard"`` or ``"touch"`` (see :meth:`IconicMemory.sense_of`), or None."""
        return self.store.sense_of(object_id)

    def observe_sensed(self, object_id, p_in_view, cov_in_view, time: float, sense: str, eye2world=None) -> list:
        """A heard or touched place (:meth:`IconicMemory.observe_sensed`): the belief is in the
        iconic layer again and refreshes the STM/LTM entries of its item; a touch promotes it as
        an object acted upon (``reach_target``)."""
        t = check_time("time", time)
        if self._last is not None and t < self._last:
            raise ValueError(f"time must not go back: got {t!r} after {self._last!r}")
        events = self.store.observe_sensed(object_id, p_in_view, cov_in_view, t, sense, eye2world)
        oid = check_object_id(object_id)
        if oid not in self.store:
            return events
        self._last = t
        self._outside.discard(oid)
        if oid < len(self._out_lut):
            self._out_lut[oid] = 0
        item = self.store.item_of(oid)
        for layer in (self.stm, self.ltm):
            entry = layer.get(item)
            if entry is not None:
                entry.refreshed = t
        mine: list[tuple] = []
        if sense == "touch":
            self._promote(item, t, {"reach_target"}, self.rules.reach_to_ltm, mine)
        mine += self._forget_by_limits(t)
        return events + list(self._send_lazy(t, mine))

    def observe_heard(self, object_id, p_in_view, cov_in_view, time: float, eye2world=None) -> list:
        """Where ``object_id`` was heard: see :meth:`observe_sensed`."""
        return self.observe_sensed(object_id, p_in_view, cov_in_view, time, "heard", eye2world)

    def observe_touched(self, object_id, p_in_view, time: float, sigma: float = 0.005, eye2world=None) -> list:
        """Where a hand felt ``object_id``: see :meth:`observe_sensed`."""
        s = check_positive("sigma", sigma)
        return self.observe_sensed(object_id, p_in_view, s * s * np.eye(3), time, "touch", eye2world)


def _why(reasons: set[str]) -> str:
    """A promotion's reasons as one string (sorted, joined by ``+``)."""
    return "+".join(sorted(reasons))
