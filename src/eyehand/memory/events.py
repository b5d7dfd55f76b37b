"""Memory events: what changed in an agent's belief at a look, with time stamps.

Events are plain frozen dataclasses. An :class:`EventLog` keeps them, calls subscribers (plain
callables) and forwards every event to an optional telemetry sink (the world loop's recorder).
"""

from __future__ import annotations

from collections.abc import Callable, Hashable, Iterable, Sequence
from dataclasses import dataclass
from enum import Enum


class EventKind(str, Enum):
    """Kinds of memory event (the string value is what telemetry writes)."""

    FIRST_SEEN = "first_seen"
    """Seen while not in memory (never seen, or forgotten since)."""
    SEEN_AGAIN = "seen_again"
    """Seen while in memory after at least one look in which it was not seen."""
    MOVED = "moved"
    """Seen farther from its settled place than the combined uncertainty allows (``IconicMemory``)."""
    PARTIAL = "partial"
    """Seen with its image box cut (image border or a nearer surface), on entering that state."""
    LOST = "lost"
    """Seen on the previous look, not seen on this one."""
    EXPECTED_BUT_ABSENT = "expected_but_absent"
    """Its remembered place is in view, not covered by anything nearer, and it is not seen."""
    OCCLUDED = "occluded"
    """Its remembered place is in view but covered by a surface nearer than the remembered distance."""
    FORGOTTEN = "forgotten"
    """The belief is gone: dropped by age or capacity from the last layer holding it (``layer``);
    not for an explicit ``forget`` call."""
    PROMOTED = "promoted"
    """Entered a world-space layer (``layer`` says which: ``"stm"`` or ``"ltm"``)."""
    EVICTED = "evicted"
    """Left one layer (``layer``) by age or capacity while another layer still holds the belief."""
    FIRST_HEARD = "first_heard"
    """Heard while not in memory: a belief from hearing alone (``Belief.sense == "heard"``)."""
    TOUCHED = "touched"
    """Touched by a hand: the belief is now the felt place (``Belief.sense == "touch"``)."""


# Order of kinds for one object within one look (events are sorted by object id, then by this).
KIND_ORDER = {kind: i for i, kind in enumerate(EventKind)}


@dataclass(frozen=True, slots=True)
class MemoryEvent:
    """One change in an agent's memory.

    Attributes
    ----------
    time : float
        Simulation time of the look (or call) that produced the event, seconds.
    kind : EventKind
    object_id : int
    agent : hashable or None
        The agent's key, as given to the memory (``None`` when the memory has no key).
    layer : str or None
        The layer the event is about: for ``promoted`` the layer entered, for ``evicted`` and
        ``forgotten`` the layer left, otherwise the first layer holding the belief (``"iconic"``,
        ``"stm"`` or ``"ltm"``). ``None`` only for events made by hand.
    displacement : float or None
        For ``moved``: distance in metres between the settled place and the new place.
    reason : str or None
        For ``promoted`` (a layered memory's): why, the promotion's reasons sorted and joined by
        ``+`` (``"looked_at"``, ``"scene"``, ``"moving"``, ``"reach_target"``, ``"task"``,
        ``"user"``), e.g. ``"scene+task"``.
    """

    time: float
    kind: EventKind
    object_id: int
    agent: Hashable | None = None
    layer: str | None = None
    displacement: float | None = None
    reason: str | None = None


Subscriber = Callable[[MemoryEvent], None]

_NEW = object.__new__
_SET = tuple(
    MemoryEvent.__dict__[f].__set__ for f in ("time", "kind", "object_id", "agent", "layer", "displacement", "reason")
)


def make_event(time: float, kind: EventKind, object_id: int, agent, layer, displacement, reason) -> MemoryEvent:
    """``MemoryEvent(time, kind, object_id, agent, layer, displacement, reason)``, the fields as
    given (no conversion: for the memories' own well-formed values), made in about half the time
    of the dataclass's frozen ``__init__``. Raises TypeError for a ``kind`` that is not an
    :class:`EventKind`."""
    if type(kind) is not EventKind:
        raise TypeError(f"kind must be an EventKind, got {kind!r}")
    e = _NEW(MemoryEvent)
    s0, s1, s2, s3, s4, s5, s6 = _SET
    s0(e, time)
    s1(e, kind)
    s2(e, object_id)
    s3(e, agent)
    s4(e, layer)
    s5(e, displacement)
    s6(e, reason)
    return e


class EventLog:
    """Keeps events, calls subscribers and forwards to a telemetry sink.

    Parameters
    ----------
    sink : list, object with ``record(event)`` or ``append(event)``, callable, or None
        Every event is forwarded to it, in order (the world loop passes its recorder).
    keep : bool
        Keep the events in :attr:`events` (default True). Turn off for long runs with a sink.

    Attributes
    ----------
    drops_segments : bool
        Set by whoever owns the sink when the sink throws away the events about body segments (the
        world's sink does while no world listener hears events). While it is set and nothing else
        could see such an event (not kept, no subscriber, no subclass ``emit``),
        :meth:`segments_wanted` is False and a memory neither builds nor sends them (its
        ``observe`` then returns a :class:`LazyEvents`, which builds them only when read).
    """

    def __init__(self, sink=None, keep: bool = True) -> None:
        if sink is None:
            self._forward = None
        elif hasattr(sink, "record") and callable(sink.record):
            self._forward = sink.record
        elif hasattr(sink, "append") and callable(sink.append):
            self._forward = sink.append
        elif callable(sink):
            self._forward = sink
        else:
            raise ValueError(f"sink must be a list, a recorder with record(event) or a callable, got {sink!r}")
        self.sink = sink
        self.keep = bool(keep)
        self.events: list[MemoryEvent] = []
        self._subscribers: list[tuple[Subscriber, frozenset[EventKind] | None]] = []
        self.drops_segments = False

    def segments_wanted(self) -> bool:
        """Could anyone see an event about a body segment sent here? (See :attr:`drops_segments`.)"""
        cls = type(self)
        return (
            not self.drops_segments
            or self.keep
            or bool(self._subscribers)
            or cls.emit is not EventLog.emit
            or cls.emit_all is not EventLog.emit_all  # a subclass's own delivery sees everything
        )

    def subscribe(self, callback: Subscriber, kinds: Iterable[EventKind | str] | None = None) -> Callable[[], None]:
        """Call ``callback(event)`` for every event (or only those of ``kinds``).

        Returns a function that unsubscribes.
        """
        if not callable(callback):
            raise ValueError(f"callback must be callable, got {callback!r}")
        wanted = None
        if kinds is not None:
            try:
                wanted = frozenset(EventKind(k) for k in kinds)
            except ValueError as exc:
                raise ValueError(
                    f"kinds must be EventKind values {[k.value for k in EventKind]}, got {kinds!r}"
                ) from exc
        entry = (callback, wanted)
        self._subscribers.append(entry)

        def unsubscribe() -> None:
            if entry in self._subscribers:
                self._subscribers.remove(entry)

        return unsubscribe

    def emit(self, event: MemoryEvent) -> None:
        if self.keep:
            self.events.append(event)
        if self._forward is not None:
            self._forward(event)
        for callback, wanted in tuple(self._subscribers):
            if wanted is None or event.kind in wanted:
                callback(event)

    def emit_all(self, events: Iterable[MemoryEvent]) -> None:
        """``emit`` each event in order (one loop, the same calls as ``emit`` makes)."""
        if type(self).emit is not EventLog.emit:  # a subclass's own emit
            for event in events:
                self.emit(event)
            return
        for event in events:
            if self.keep:
                self.events.append(event)
            forward = self._forward
            if forward is not None:
                forward(event)
            if self._subscribers:
                for callback, wanted in tuple(self._subscribers):
                    if wanted is None or event.kind in wanted:
                        callback(event)

    def of_kind(self, kind: EventKind | str, object_id: int | None = None) -> list[MemoryEvent]:
        """Kept events of one kind (optionally for one object), in order."""
        k = EventKind(kind)
        return [e for e in self.events if e.kind is k and (object_id is None or e.object_id == object_id)]

    def clear(self) -> None:
        self.events.clear()

    def __len__(self) -> int:
        return len(self.events)

    def __iter__(self):
        return iter(self.events)


class LazyEvents(Sequence):
    """A look's events, in order, where some are built only when read.

    What ``observe`` returns while its :class:`EventLog` wants no body-segment events
    (:meth:`EventLog.segments_wanted` False): the same events, equal field for field and in the same
    order as the list it returns otherwise, but those about segments are made on first access
    (``len`` and truth need none). The events sent to the log are the same objects as here.
    ``+`` with a list or another sequence gives another ``LazyEvents``. It compares like a list
    (equal to a list of the same events, never to a tuple) and does not pickle (it holds the
    function that makes the events: ``list(events)`` does).
    """

    __slots__ = ("_n", "_make", "_made")

    def __init__(self, n: int, make: Callable[[], list[MemoryEvent]]) -> None:
        self._n = n
        self._make: Callable[[], list[MemoryEvent]] | None = make
        self._made: list[MemoryEvent] | None = None

    def _list(self) -> list[MemoryEvent]:
        if self._made is None:
            assert self._make is not None
            self._made, self._make = self._make(), None
        return self._made

    def __len__(self) -> int:
        return self._n

    def __getitem__(self, i):
        return self._list()[i]

    def __iter__(self):
        return iter(self._list())

    def __eq__(self, other) -> bool:
        if isinstance(other, (list, LazyEvents)):  # as a list: never equal to a tuple
            return self._list() == list(other)
        return NotImplemented

    __hash__ = None  # type: ignore[assignment]  # unhashable, as a list

    def __add__(self, other) -> LazyEvents:
        if isinstance(other, LazyEvents):  # both made when read
            return LazyEvents(self._n + len(other), lambda: self._list() + other._list())
        tail = list(other)
        return LazyEvents(self._n + len(tail), lambda: self._list() + tail)

    def __radd__(self, other) -> LazyEvents:
        head = list(other)
        return LazyEvents(len(head) + self._n, lambda: head + self._list())

    def __repr__(self) -> str:
        return f"LazyEvents({self._list()!r})"
