"""SIGINT, SIGTERM and SIGHUP for ``eyehand run`` and ``eyehand study``: one clean way out.

Each signal raises :class:`Interrupted` (a ``KeyboardInterrupt``, so every cleanup that handles
Ctrl-C handles all three: the temporary output folder is removed, the lock released, the workers
stopped) and the command exits with ``128 + signum`` (130, 143, 129).

A library may swallow the exception: trimesh wraps an import in ``except BaseException``, and a
later import of its may then fail with some other error (a ``TypeError`` on the placeholder it
kept). So the signal is also remembered: :func:`check` (called after the heavy imports, on every
tick and before the commit) raises it again, and the command treats any error that comes while a
signal is :func:`pending` as that signal. A second signal while the first one is being handled is
ignored, so that the cleanup itself is not cut short.
"""

from __future__ import annotations

import signal
from collections.abc import Iterator
from contextlib import contextmanager

SIGNALS = tuple(getattr(signal, n) for n in ("SIGINT", "SIGTERM", "SIGHUP") if hasattr(signal, n))

_pending: int | None = None


class Interrupted(KeyboardInterrupt):
    """A run or study stopped by a signal; ``signum`` is the signal's number."""

    def __init__(self, signum: int):
        super().__init__(signum)
        self.signum = signum

    @property
    def exit_code(self) -> int:
        return 128 + self.signum

    def __str__(self) -> str:
        return f"interrupted by {signal.Signals(self.signum).name}"


def _handler(signum, frame) -> None:
    global _pending
    if _pending is not None:
        return  # already on the way out
    _pending = signum
    raise Interrupted(signum)


def pending() -> int | None:
    """The signal that came during the block, if one did (its exception may have been swallowed,
    or turned into another error by the library that swallowed it)."""
    return _pending


def check() -> None:
    """Raise :class:`Interrupted` if a signal came and its exception was swallowed."""
    if _pending is not None:
        raise Interrupted(_pending)


@contextmanager
def handling_signals() -> Iterator[None]:
    """Install the handlers (main thread only) for the block; restore the old ones after it."""
    global _pending
    _pending = None
    old = {}
    try:
        for s in SIGNALS:
            old[s] = signal.signal(s, _handler)
    except ValueError:  # not the main thread: leave the signals alone
        pass
    try:
        yield
    finally:
        for s, h in old.items():
            signal.signal(s, h)
        _pending = None
