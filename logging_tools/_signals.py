"""SIGINT/SIGTERM handling that never interrupts a sink in the middle of a write.

:func:`logging_tools.open_sinks` installs :func:`handler` for SIGINT and SIGTERM.
A signal that arrives while a sink is writing (inside :func:`critical`) is held
until the write is complete; then, or at once when no write is in progress, it
is raised as :class:`KeyboardInterrupt` (SIGINT) or :class:`Terminated` (SIGTERM,
a ``SystemExit`` with code 143), so that ``with`` blocks unwind and the sinks
finish their files.
"""
from __future__ import annotations

import contextlib
import signal

__all__ = ["Terminated", "critical", "handler", "exception_for", "state"]


class Terminated(SystemExit):
    """Raised by the SIGTERM handler; exit code ``128 + signum`` (143)."""

    def __init__(self, signum: int = signal.SIGTERM):
        super().__init__(128 + int(signum))
        self.signum = int(signum)

    def __str__(self):
        return f"terminated by {signal.Signals(self.signum).name}"

    def __repr__(self):
        return f"Terminated({signal.Signals(self.signum).name})"


class _State:
    depth = 0  # nesting of critical sections
    pending: int | None = None  # a signal held back by a critical section
    closing = False  # sinks are being finished: hold every signal


state = _State()


def exception_for(signum: int) -> BaseException:
    """The exception a held or delivered signal turns into."""
    if signum == signal.SIGINT:
        return KeyboardInterrupt()
    return Terminated(signum)


@contextlib.contextmanager
def critical():
    """A sink write: signals that arrive meanwhile are raised when it is done."""
    state.depth += 1
    try:
        yield
    finally:
        state.depth -= 1
    if state.depth == 0 and state.pending is not None and not state.closing:
        signum, state.pending = state.pending, None
        raise exception_for(signum)


def handler(signum, frame):  # noqa: ARG001 - signal API
    """Signal handler: hold the signal during a write, raise it otherwise."""
    if state.depth > 0 or state.closing:
        if state.pending is None:
            state.pending = signum
        return
    raise exception_for(signum)
