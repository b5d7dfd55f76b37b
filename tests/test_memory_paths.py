"""The memory's per-look code paths against the code they replaced (issue 17: the memory stage at
500 agents).

``PreviousLayered`` is a LayeredMemory whose ``observe``, ``_promote``, ``mark_interest``,
``mark_task``, ``_forget_by_limits`` and ``decay`` are the previous implementation, copied verbatim (MemoryEvent
lists sorted and filtered after the fact, the outside set as a sorted array rebuilt per change,
the forget candidates found by a Python pass over the store). Over seeded random looks (with
bodies, the own body, tight layer limits, interest marks and decays, a sink that drops segment
events or not) both give the same events, in the same order, to the caller and to the sink, and
the same layers and store, bit for bit. The new kernels are checked against the expressions they
replaced.
"""

from __future__ import annotations

import numpy as np
import pytest
from test_memory_kernels import FIELDS, _bodies, _looks

from eyehand.memory import LayeredMemory, PromotionRules, Retention, kernels
from eyehand.memory import kernels as _k
from eyehand.memory.base import REASONS, ViewQuery, check_object_id
from eyehand.memory.events import KIND_ORDER, EventKind, EventLog, LazyEvents, MemoryEvent, make_event
from eyehand.memory.iconic import IconicMemory, check_time
from eyehand.memory.layered import LayerEntry, _why
from eyehand.transforms import cartesian_from_spherical
from eyehand.vision.observation import Observation

_NONE = np.zeros(0, dtype=np.int64)


class PreviousLayered(LayeredMemory):
    """The previous per-look code of LayeredMemory (the reference)."""

    def __init__(self, **kw) -> None:
        super().__init__(**kw)
        self._outside_ids: np.ndarray | None = _NONE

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
        ids_seen, items_seen, looked, in_scene = st.seen_in_cones(self.rules.look_cone, self.rules.scene_cone)
        if self._outside:  # seen: in the iconic layer again
            before = len(self._outside)
            self._outside.difference_update(ids_seen.tolist())
            if len(self._outside) != before:
                self._outside_ids = None
        seen_items = set(items_seen.tolist())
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
        reasons: dict[int, set[str]] = {i: {"looked_at"} for i in items_seen[looked].tolist()}
        scene = set(items_seen[in_scene].tolist())
        if self.rules.promote_moving:
            for oid in st.moved_ids.tolist():  # the look's moved events (built or not)
                reasons.setdefault(st.item_of(oid), set()).add("moving")
        task: set[int] = set()
        if self._task:  # task objects seen while LTM does not hold them: into LTM now
            task = {it for it in map(st.item_of, self._task.intersection(ids_seen.tolist())) if it not in self.ltm}
        mine: list[MemoryEvent] = []
        stm_d, ltm_d = self.stm, self.ltm
        for item in sorted(reasons.keys() | scene | task):
            if item in scene and item not in reasons and item not in task and item not in stm_d:
                f = ltm_d.get(item)
                if f is not None:  # seen again in the scene only: _promote's refresh, inline (the common case)
                    f.refreshed = t
                    f.rehearsals = max(f.rehearsals, 1)
                    f.last_rehearsal = t
                    f.reasons.add("scene")
                    continue
            why = reasons.get(item, {"scene"} if item in scene else set())
            if item in task:
                why = why | {"task"}
            to_ltm = item in scene or (item in task and self.rules.reach_to_ltm)
            stm = item in reasons or (item in task and not self.rules.reach_to_ltm)
            self._promote(item, t, why, to_ltm=to_ltm, out=mine, stm=stm)
        mine += self._forget_by_limits(t)
        mine.sort(key=lambda e: (e.object_id, KIND_ORDER[e.kind]))
        self.events.emit_all(self.store.observed(mine))
        return events + mine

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
            out.append(MemoryEvent(t, EventKind.PROMOTED, oid, self.agent, layer="stm", reason=_why(reasons)))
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
                out.append(MemoryEvent(t, EventKind.PROMOTED, oid, self.agent, layer="ltm", reason=_why(reasons)))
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
        out: list[MemoryEvent] = []
        for item in sorted({self.store.item_of(oid) for oid in now}):
            self._promote(item, t, {"task"}, self.rules.reach_to_ltm, out, stm=not self.rules.reach_to_ltm)
        out += self._forget_by_limits(t)
        out.sort(key=lambda e: (e.object_id, KIND_ORDER[e.kind]))
        self.events.emit_all(self.store.observed(out))
        return now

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
        out: list[MemoryEvent] = []
        self._promote(
            self.store.item_of(object_id),
            t,
            {reason},
            reason in ("reach_target", "task") and self.rules.reach_to_ltm,
            out,
        )
        out += self._forget_by_limits(t)  # capacities hold after every promotion
        out.sort(key=lambda e: (e.object_id, KIND_ORDER[e.kind]))
        self.events.emit_all(self.store.observed(out))
        return True

    def _forget_by_limits(self, t: float) -> list[MemoryEvent]:
        """Apply the layers' limits. ``forgotten`` only where the belief goes (no layer holds it
        any more), ``evicted`` where it leaves one layer and another still holds it."""
        out: list[MemoryEvent] = []
        st = self.store
        # iconic layer (per stored id): by time since seen, then capacity by recency (ties: smaller id kept)
        ids, times, items = st.ids, st.last_seen, st.items
        out_ids = self._outside_ids
        if out_ids is None:
            out_ids = self._outside_ids = np.array(sorted(self._outside), dtype=np.int64) if self._outside else _NONE
        r = self.retention["iconic"]
        left_rows = _k.leaving_iconic(
            ids,
            times,
            out_ids,
            t,
            -1.0 if r.max_age is None else float(r.max_age),
            -1 if r.capacity is None else int(r.capacity),
        )
        left = ids[left_rows].tolist()
        if left:
            self._outside.update(left)
            self._outside_ids = None
        left_layer = dict.fromkeys(left, "iconic")  # id -> the layer it left last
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
        if dropped:
            outside = self._outside
            cand = [
                (oid, int(it))
                for oid, it in zip(ids.tolist(), items.tolist())
                if oid in outside and (oid in left_layer or it in dropped)
            ]
        else:  # only the rows that left the iconic layer (all outside it now), in storage order
            cand = list(zip(left, items[left_rows].tolist()))
        gone = [oid for oid, it in cand if it not in self.stm and it not in self.ltm]
        gone_set = set(gone)
        for oid in left:
            if oid not in gone_set:
                out.append(MemoryEvent(t, EventKind.EVICTED, oid, self.agent, layer="iconic"))
        gone_items = {it for oid, it in cand if oid in gone_set}
        for item, name in dropped.items():
            if item not in gone_items:
                out.append(MemoryEvent(t, EventKind.EVICTED, item, self.agent, layer=name))
        for oid, it in cand:
            if oid in gone_set:
                out.append(
                    MemoryEvent(
                        t, EventKind.FORGOTTEN, oid, self.agent, layer=dropped.get(it, left_layer.get(oid, "iconic"))
                    )
                )
        if gone:
            self._outside.difference_update(gone)
            self._outside_ids = None
            st.forget_ids(gone)
        return out

    def decay(self, time: float) -> list[MemoryEvent]:
        """Apply every layer's age limit at ``time`` without a look."""
        t = check_time("time", time)
        if self._last is not None and t < self._last:
            raise ValueError(f"time must not go back: got {t!r} after {self._last!r}")
        self._last = t
        out = self._forget_by_limits(t)
        out.sort(key=lambda e: (e.object_id, KIND_ORDER[e.kind]))
        self.events.emit_all(self.store.observed(out))
        return out

    # ---------------------------------------------------------------- queries


def _entries(layer: dict) -> dict:
    return {
        k: (e.object_id, e.promoted, e.refreshed, e.rehearsals, sorted(e.reasons), e.last_rehearsal)
        for k, e in layer.items()
    }


def _fields(e: MemoryEvent) -> tuple:
    return (e.time, e.kind, e.object_id, e.agent, e.layer, e.displacement, e.reason)


def _assert_same_memory(a: LayeredMemory, b: LayeredMemory) -> None:
    sa, sb = a.store, b.store
    assert sa._n == sb._n
    n = sa._n
    for name in FIELDS:
        x, y = getattr(sa, name)[:n], getattr(sb, name)[:n]
        assert x.dtype == y.dtype and x.tobytes() == y.tobytes(), name
    assert sa._row == sb._row
    assert sa._view2anchor.tobytes() == sb._view2anchor.tobytes()
    assert sa.moved_ids.tolist() == sb.moved_ids.tolist()
    assert list(a.stm) == list(b.stm) and list(a.ltm) == list(b.ltm)  # the same entries, in the same order
    assert _entries(a.stm) == _entries(b.stm) and _entries(a.ltm) == _entries(b.ltm)
    assert a._outside == b._outside and a._oldest == b._oldest
    # the outside set's mark array holds the same set
    assert set(np.nonzero(a._out_lut)[0].tolist()) == a._outside


CONFIGS = [
    dict(iconic=Retention(0.5, 8), stm=Retention(2.0, 2), ltm=Retention(5.0, 4)),
    dict(iconic=Retention(1.0, 12), stm=Retention(3.0, 3), ltm=Retention(4.0, 6), rules=PromotionRules(scene_cone=0.9)),
    dict(
        iconic=Retention(None, 6), stm=Retention(None, 2), ltm=Retention(None, 3), rules=PromotionRules(scene_cone=None)
    ),
    dict(),  # the defaults (design limits, rarely reached here)
]


@pytest.mark.parametrize("drops", [True, False])
@pytest.mark.parametrize("config", range(len(CONFIGS)))
@pytest.mark.parametrize("seed", range(4))
def test_layered_memory_matches_the_previous_code_over_random_looks(seed, config, drops):
    kw = dict(agent="me", bodies=_bodies, moved_min_distance=0.05, **CONFIGS[config])
    sinks: tuple[list, list] = ([], [])
    logs = [EventLog(sink=s.append, keep=False) for s in sinks]
    for log in logs:
        log.drops_segments = drops
    new, ref = LayeredMemory(events=logs[0], **kw), PreviousLayered(events=logs[1], **kw)
    rng = np.random.default_rng(1000 + seed)
    n_events = n_lazy = n_layered = 0
    shift, last = 0.0, 0.0  # the decays' time, added to the later looks
    for i, (t, moves, obs, view) in enumerate(_looks(seed, 90)):
        t = max(t + shift, last)
        if i == 30:
            for m in (new, ref):
                m.mark_task([3, 51], t)
        for m in (new, ref):
            for old_pose, new_pose in zip(moves[:-1], moves[1:]):
                m.on_view_moved(old_pose, new_pose)
        e1 = new.observe(obs, t, eye2world=moves[-1], view=view)
        e2 = ref.observe(obs, t, eye2world=moves[-1], view=view)
        n_lazy += isinstance(e1, LazyEvents)
        assert len(e1) == len(e2) and bool(e1) == bool(e2)
        assert [_fields(e) for e in e1] == [_fields(e) for e in e2]
        assert sinks[0] == sinks[1] and [_fields(e) for e in sinks[0]] == [_fields(e) for e in sinks[1]]
        n_events += len(e1)
        n_layered += sum(e.kind in (EventKind.PROMOTED, EventKind.EVICTED, EventKind.FORGOTTEN) for e in e1)
        _assert_same_memory(new, ref)
        known = new.known_ids()
        if known and rng.random() < 0.15:  # the behaviour's interest marks
            oid = int(rng.choice(known))
            reason = str(rng.choice(["reach_target", "looked_at", "user", "task"]))
            assert new.mark_interest(oid, t, reason) == ref.mark_interest(oid, t, reason)
        if rng.random() < 0.1:  # eyes closed a while
            dt = float(rng.choice([0.0, 0.3, 3.0]))
            shift += dt
            last = t + dt
            d1, d2 = new.decay(last), ref.decay(last)
            assert [_fields(e) for e in d1] == [_fields(e) for e in d2]
        assert [_fields(e) for e in sinks[0]] == [_fields(e) for e in sinks[1]]
        del sinks[0][:], sinks[1][:]
        _assert_same_memory(new, ref)
    assert n_events > 100
    if config < 2:
        assert n_layered > 20
    if drops:
        assert n_lazy > 3


@pytest.mark.parametrize("seed", range(10))
def test_leaving_iconic_on_the_mark_array_is_the_sorted_array_kernel(seed):
    rng = np.random.default_rng(seed)
    for _ in range(40):
        n = int(rng.integers(0, 40))
        ids = rng.choice(np.arange(1, 200), size=n, replace=False).astype(np.int64)
        times = rng.choice([0.0, 0.5, 1.0, 1.5, 2.0], size=n).astype(np.float64)
        outside = np.unique(rng.choice(np.arange(1, 260), size=int(rng.integers(0, 30)))).astype(np.int64)
        lut = np.zeros(int(rng.integers(1, 300)), dtype=np.int8)  # ids beyond its end are inside
        outside_in = outside[outside < len(lut)]
        lut[outside_in] = 1
        t = float(rng.choice([1.0, 2.0, 3.0]))
        max_age = float(rng.choice([-1.0, 0.0, 0.7, 1.5]))
        capacity = int(rng.choice([-1, 0, 3, 10, 50]))
        got = kernels.leaving_iconic_lut(ids, times, lut, t, max_age, capacity)
        want = kernels.leaving_iconic(ids, times, outside_in, t, max_age, capacity)
        assert got.tolist() == want.tolist()


@pytest.mark.parametrize("seed", range(10))
def test_losing_rows_kernel_is_the_python_pass_it_replaced(seed):
    rng = np.random.default_rng(seed)
    for _ in range(40):
        n = int(rng.integers(0, 40))
        ids = rng.choice(np.arange(1, 120), size=n, replace=False).astype(np.int64)
        items = np.where(rng.random(n) < 0.5, ids, rng.choice([50, 60, 70], size=n)).astype(np.int64)
        outside = set(rng.choice(np.arange(1, 130), size=int(rng.integers(0, 60))).tolist())
        left_rows = np.array(sorted(r for r in range(n) if rng.random() < 0.3), dtype=np.int64)
        outside |= set(ids[left_rows].tolist())  # the rows that left are outside now
        dropped = set(rng.choice([50, 60, 70, 5, 7], size=int(rng.integers(0, 4))).tolist())
        lut = np.zeros(int(rng.integers(1, 140)), dtype=np.int8)
        outside = {i for i in outside if i < len(lut)} | {i for i in ids[left_rows].tolist() if i >= len(lut)}
        big = max([len(lut)] + [i + 1 for i in outside])
        lut = np.zeros(big, dtype=np.int8)
        lut[sorted(outside)] = 1
        left = set(ids[left_rows].tolist())
        want = [
            r
            for r, (oid, it) in enumerate(zip(ids.tolist(), items.tolist()))
            if oid in outside and (oid in left or it in dropped)
        ]
        got = kernels.losing_rows(ids, items, lut, left_rows, np.array(sorted(dropped), dtype=np.int64))
        assert got.tolist() == want


def test_unknown_items_and_mark_ids_kernels():
    rng = np.random.default_rng(5)
    for _ in range(50):
        lut = rng.choice([0, 0, 3, -1, 7], size=int(rng.integers(1, 60))).astype(np.int64)
        ids = rng.choice(np.arange(1, 90), size=int(rng.integers(1, 30)), replace=False).astype(np.int64)
        top, unknown = kernels.unknown_items(ids, lut)
        assert top == ids.max()
        assert unknown.tolist() == [i for i in ids.tolist() if i >= len(lut) or lut[i] == 0]
        marks = rng.integers(0, 2, size=50).astype(np.int8)
        want = marks.copy()
        want[ids[ids < 50]] = 0
        kernels.mark_ids(marks, ids, 0)
        assert marks.tolist() == want.tolist()


def test_look_points_made_in_the_kernel_are_cartesian_from_spherical_bit_for_bit():
    """With the identity pose the stored places are the view-frame points themselves: the
    kernel's sin/cos products equal ``cartesian_from_spherical``'s, bit for bit."""
    rng = np.random.default_rng(11)
    for _ in range(20):
        k = int(rng.integers(1, 200))
        sph = np.column_stack([rng.uniform(0.2, 20.0, k), rng.uniform(-np.pi, np.pi, k), rng.uniform(-1.5, 1.5, k)])
        obs = [Observation(i + 1, float(a), float(e), float(d), 0.0, 10) for i, (d, a, e) in enumerate(sph)]
        m = IconicMemory()
        m.observe(obs, 0.0)
        want = cartesian_from_spherical(np.array([(o.distance, o.azimuth, o.elevation) for o in obs]))
        assert m._P_anchor[:k].tobytes() == want.tobytes()
        assert m._P_view[:k].tobytes() == want.tobytes()
        assert m._dist[:k].tobytes() == sph[:, 0].tobytes()


def test_make_event_is_the_dataclass_event():
    for args in [
        (1.5, EventKind.MOVED, 7, "a", "iconic", 0.25, None),
        (0.0, EventKind.PROMOTED, 3, None, "ltm", None, "scene+task"),
        (2.0, EventKind.FORGOTTEN, 9, ("x", 1), "stm", None, None),
    ]:
        a, b = make_event(*args), MemoryEvent(*args)
        assert type(a) is MemoryEvent and a == b and hash(a) == hash(b) and repr(a) == repr(b)
        with pytest.raises(AttributeError):
            a.time = 3.0  # frozen as the dataclass is


def test_lazy_plus_lazy_makes_nothing_until_read():
    made: list[str] = []
    e1, e2, e3 = (MemoryEvent(1.0, EventKind.LOST, i) for i in (1, 2, 3))

    def maker(name, events):
        def make():
            made.append(name)
            return list(events)

        return make

    a, b = LazyEvents(2, maker("a", [e1, e2])), LazyEvents(1, maker("b", [e3]))
    c = a + b
    assert isinstance(c, LazyEvents) and len(c) == 3 and bool(c) and made == []
    assert list(c) == [e1, e2, e3] and sorted(made) == ["a", "b"]
    assert c == [e1, e2, e3] and c != (e1, e2, e3)
    assert list([e3] + LazyEvents(1, maker("d", [e1]))) == [e3, e1]


def test_forget_held_is_forget_ids():
    a, b = IconicMemory(), IconicMemory()
    obs = [Observation(i, 0.1 * i, 0.0, 1.0 + i, 0.0, 20) for i in range(1, 30)]
    for m in (a, b):
        m.observe(obs, 0.0)
    drop = [5, 1, 17, 29, 12]
    a.forget_ids(drop)
    b.forget_held(drop)
    assert a._n == b._n and a._row == b._row
    for name in FIELDS:
        assert getattr(a, name)[: a._n].tobytes() == getattr(b, name)[: b._n].tobytes()


@pytest.mark.parametrize("seed", range(8))
def test_unseen_look_kernel_is_the_three_calls_it_fused(seed):
    """``unseen_look`` = ``unseen_rows`` + ``query_image`` + ``classify_unseen`` (+ the rows' ids)."""
    rng = np.random.default_rng(seed)
    h, w = 24, 32
    cam = np.array([w / 2, h / 2, 20.0, 20.0, float(w), float(h), 0.1, 30.0, 0.8, 0.6])
    for _ in range(30):
        n = int(rng.integers(0, 50))
        P = rng.normal(0.0, 2.0, (n + 5, 3)) + (0.0, 3.0, 0.0)
        ids_img = rng.choice([0, 0, 3, 9], size=(h, w)).astype(np.int32)
        depth = rng.uniform(0.5, 8.0, (h, w)).astype(np.float32)
        status = rng.integers(0, 6, n + 5).astype(np.int8)
        pix = rng.choice([0, 2, 8, 40], n + 5).astype(np.int64)
        st_ids = rng.permutation(np.arange(1, n + 6)).astype(np.int64)
        seen = np.sort(rng.choice(np.arange(n), size=int(rng.integers(0, n + 1)), replace=False)).astype(np.int64)
        s1, s2 = status.copy(), status.copy()
        rows, flags, ids = kernels.unseen_look(n, seen, P, ids_img, depth, cam, 0.05, s1, pix, st_ids, 8)
        r = kernels.unseen_rows(n, seen)
        in_view, covered = np.empty(len(r), dtype=bool), np.empty(len(r), dtype=bool)
        kernels.query_image(r, P, ids_img, depth, cam, 0.05, in_view, covered)
        f = np.empty(len(r), dtype=np.int64)
        kernels.classify_unseen(r, in_view, covered, True, s2, pix, 8, f)
        assert rows.tolist() == r.tolist() and flags.tolist() == f.tolist() and ids.tolist() == st_ids[r].tolist()
        assert s1.tolist() == s2.tolist()


@pytest.mark.parametrize("seed", range(8))
def test_seen_items_in_cones_is_seen_in_cones_without_duplicates(seed):
    rng = np.random.default_rng(seed)
    for _ in range(30):
        n = int(rng.integers(0, 60))
        status = rng.integers(0, 6, n + 3).astype(np.int8)
        ids = rng.permutation(np.arange(1, n + 4)).astype(np.int64)
        items = np.where(rng.random(n + 3) < 0.5, ids, rng.choice([70, 80, 90], n + 3)).astype(np.int64)
        P = rng.normal(0.0, 1.0, (n + 3, 3)) + (0.0, 1.0, 0.0)
        lut = rng.integers(0, 2, int(rng.integers(1, n + 8))).astype(np.int8)
        cl, cs, has = float(np.cos(0.2)), float(np.cos(0.6)), bool(rng.random() < 0.8)
        i0, it0, lk0, sc0 = kernels.seen_in_cones(status, ids, items, P, n, cl, cs, has)
        want_lut = lut.copy()
        back_want = [i for i in i0.tolist() if i < len(lut) and lut[i]]
        want_lut[back_want] = 0
        it, lk, sc, back = kernels.seen_items_in_cones(status, ids, items, P, n, cl, cs, has, lut)
        assert it.tolist() == sorted(set(it0.tolist()))
        assert lk.tolist() == sorted(set(it0[lk0].tolist())) and sc.tolist() == sorted(set(it0[sc0].tolist()))
        assert back.tolist() == back_want and lut.tolist() == want_lut.tolist()


@pytest.mark.parametrize("seed", range(6))
def test_compact_rows_lut_is_compact_rows_and_the_lookup_update(seed):
    rng = np.random.default_rng(seed)
    for _ in range(30):
        n = int(rng.integers(1, 40))
        cap = n + 4

        def store():
            r = np.random.default_rng(seed * 1000 + n)
            return [
                r.permutation(np.arange(1, cap + 1)).astype(np.int64),
                *(r.normal(size=(cap, 3)) for _ in range(4)),
                r.normal(size=cap),
                r.normal(size=cap),
                r.integers(0, 50, cap).astype(np.int64),
                r.integers(0, 6, cap).astype(np.int8),
                r.normal(size=(cap, 3, 3)),
                r.normal(size=(cap, 3, 3)),
                r.integers(1, 99, cap).astype(np.int64),
                r.random(cap) < 0.5,
            ]

        a, b = store(), store()
        lut_a = np.full(cap + 10, -1, dtype=np.int64)
        lut_a[a[0][:n]] = np.arange(n)
        lut_b = lut_a.copy()
        rows = rng.choice(np.arange(n), size=int(rng.integers(1, n + 1)), replace=False).astype(np.int64)
        removed = b[0][rows].tolist()
        m_b = kernels.compact_rows(rows, n, *b)
        lut_b[removed] = -1
        lut_b[b[0][int(rows.min()) : m_b]] = np.arange(int(rows.min()), m_b)
        m_a = kernels.compact_rows_lut(rows, n, lut_a, *a)
        assert m_a == m_b and lut_a.tolist() == lut_b.tolist()
        for x, y in zip(a, b):
            assert x[:m_a].tobytes() == y[:m_b].tobytes()


@pytest.mark.parametrize("drops", [True, False])
def test_event_layers_are_the_layers_at_delivery(drops, monkeypatch):
    """Each store event's layer (taken from one snapshot per look, made lazily for muted events) is
    the layer its id had when the look's events were delivered: ``_first_layer`` asked per id."""
    checked = outside = 0
    for seed in range(3):
        for cfg in (
            dict(iconic=Retention(0.5, 8), stm=Retention(2.0, 2), ltm=Retention(5.0, 4)),
            dict(
                iconic=Retention(1.0, 12),
                stm=Retention(3.0, 3),
                ltm=Retention(4.0, 6),
                rules=PromotionRules(scene_cone=0.9),
            ),
        ):
            log = EventLog(sink=[].append, keep=False)
            log.drops_segments = drops
            mem = LayeredMemory(events=log, agent="me", bodies=_bodies, moved_min_distance=0.05, **cfg)
            st = mem.store
            deliver = st._deliver
            snap: dict = {}

            def at_delivery(t, pending, deliver=deliver, mem=mem, st=st, snap=snap):
                snap.clear()
                snap.update({int(o): mem._first_layer(int(o)) for o in st.ids.tolist()})
                return deliver(t, pending)

            monkeypatch.setattr(st, "_deliver", at_delivery)
            last = 0.0
            for t, moves, obs, view in _looks(seed, 60):
                t = max(t, last)
                last = t
                for a, b in zip(moves[:-1], moves[1:]):
                    mem.on_view_moved(a, b)
                for e in mem.observe(obs, t, eye2world=moves[-1], view=view):
                    if e.kind in (EventKind.PROMOTED, EventKind.EVICTED, EventKind.FORGOTTEN) or e.layer is None:
                        continue
                    if e.object_id in snap:
                        assert e.layer == snap[e.object_id], (seed, t, e)
                        checked += 1
                        outside += e.layer != "iconic"
    assert checked > 1000 and outside > 100  # events of every layer were compared
