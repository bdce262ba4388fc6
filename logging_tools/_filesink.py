"""Bookkeeping shared by the file sinks: runs, abort on close, signal-safe writes.

A file sink may observe several solves in a row (``start ... finish`` repeated:
a table command logging every row to one file); each is a *run*, numbered from
0.  With ``close_on_finish=True`` (the default when a sink is made directly and
handed to one solver) the file is finished by ``finish``; :func:`open_sinks`
makes its sinks with ``close_on_finish=False`` and closes them when its ``with``
block ends.  :meth:`FileSink.close` finishes the file on every path: a run that
was started but not finished gets a final record with ``status: null``,
``success: false`` and a message saying why; one ended by SIGINT or SIGTERM gets
``status: -1`` (:data:`INTERRUPTED`, as the engine's) and a warning log line, whichever of
the solver or the file closes it.
"""
from __future__ import annotations

import atexit
import os
import time
import weakref
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from ._signals import critical
from .labels import PHYSICAL_KEY

__all__ = ["FileSink", "split_record", "as_states"]

_OPEN: "weakref.WeakSet[FileSink]" = weakref.WeakSet()

#: the status of a run ended by SIGINT or SIGTERM (the engine's ``Status.INTERRUPTED``)
INTERRUPTED = -1

#: keys of an iterate or final record that hold arrays of states
STATE_KEYS = ("nodes", "trajectory")


def as_states(d) -> dict:
    """``{"x": (K,), "y": (n, K), ...}`` with every value as a numpy array (dtype kept)."""
    return {str(k): np.asarray(v) for k, v in d.items()}


def split_record(record: Mapping[str, Any]) -> tuple[dict, dict]:
    """Split a record into its scalar part and its state part (``nodes``, ``trajectory``, ``p``,
    and ``physical``: named ``(K,)`` arrays of physical quantities a problem adds)."""
    scalars, states = {}, {}
    for k, v in record.items():
        if k in STATE_KEYS and v is not None:
            states[k] = as_states(v)
        elif k == PHYSICAL_KEY and isinstance(v, Mapping):
            states[k] = as_states(v)
        elif k == "p" and v is not None:
            states[k] = np.asarray(v)
        else:
            scalars[k] = v
    return scalars, states


class FileSink:
    """Base class of :class:`McapSink` and :class:`RerunSink` (see module docstring).

    Subclasses implement ``_start(info)``, ``_iterate(record)``, ``_log(level, text)``,
    ``_finish(final)`` and ``_close()``; the public methods add run bookkeeping,
    defaults for missing record keys, and hold signals during writes.
    """

    def __init__(self, path, *, name: str = "solve", close_on_finish: bool = True):
        self.path = Path(os.fspath(path))
        self.name = str(name)
        self.close_on_finish = bool(close_on_finish)
        self.run = -1  # index of the current (or last) run
        self.active = False  # between start and finish
        self.closed = False
        self.n_iterates = 0  # iterates of the current run
        self.info: dict = {}
        self._said_interrupted = False
        self._t0 = time.perf_counter()
        self._last_ns = 0
        _OPEN.add(self)

    # -- helpers for subclasses ---------------------------------------------------------
    def _now_ns(self) -> int:
        """Wall-clock nanoseconds, never decreasing within this file."""
        self._last_ns = max(time.time_ns(), self._last_ns)
        return self._last_ns

    @property
    def label(self) -> str:
        """Human label of the current run: the problem name (or case) if any, else the solver or sink name."""
        problem = self.info.get("problem") or {}
        return str(problem.get("name") or problem.get("case") or self.info.get("solver") or self.name)

    # -- the Sink protocol ------------------------------------------------------------------
    def start(self, info: Mapping[str, Any]) -> None:
        with critical():
            if self.closed:
                raise RuntimeError(f"{self.path}: the sink is closed; make a new one")
            if self.active:
                self._abort("a new solve started before this one called finish")
            self.run += 1
            self.active = True
            self.n_iterates = 0
            self._said_interrupted = False
            self._t0 = time.perf_counter()
            self.info = {
                "solver": "unknown", "problem": {}, "options": {}, "model": None,
                "state_names": [], "x_name": "x", **dict(info),
            }
            self._start(self.info)

    def iterate(self, record: Mapping[str, Any]) -> None:
        if not self.active:  # a solver that forgot start: keep the data anyway
            self.start({"solver": "unknown"})
        with critical():
            rec = dict(record)
            rec.setdefault("iteration", self.n_iterates)
            rec.setdefault("residual_norms", {})
            rec.setdefault("step_norm", None)
            rec.setdefault("wall_time_s", time.perf_counter() - self._t0)
            self._iterate(rec)
            self.n_iterates += 1

    def log(self, level: str, text: str) -> None:
        if self.closed:
            return
        with critical():
            self._said_interrupted |= "interrupt" in str(text).lower()
            self._log(str(level), str(text))

    def finish(self, final: Mapping[str, Any]) -> None:
        if self.closed:
            return
        if not self.active:
            self.start({"solver": "unknown"})
        with critical():
            fin = dict(final)
            fin.setdefault("status", None)
            fin.setdefault("success", fin["status"] == 0)
            fin.setdefault("message", "")
            fin.setdefault("niter", self.n_iterates)
            msg = str(fin["message"] or "")
            if (fin["status"] == INTERRUPTED and not self._said_interrupted
                    and ("interrupt" in msg.lower() or "SIG" in msg or "Terminated" in msg)):
                self._log("warning", f"solve interrupted (status {INTERRUPTED}): {msg}")
            self._log("info", f"{self.label}: finished with status {fin['status']} "
                              f"({'success' if fin['success'] else 'not converged'}) after {fin['niter']} "
                              f"iteration(s): {msg}")
            self._finish(fin)
            self.active = False
        if self.close_on_finish:
            self.close()

    # -- closing ----------------------------------------------------------------------------
    def _abort(self, reason: str, interrupted: bool = False) -> None:
        if interrupted:
            self._log("warning", f"solve interrupted: {reason}")
            self._finish({"status": INTERRUPTED, "success": False, "message": f"interrupted: {reason}",
                          "niter": self.n_iterates})
        else:
            self._log("error", f"solve aborted: {reason}")
            self._finish({"status": None, "success": False, "message": f"aborted: {reason}",
                          "niter": self.n_iterates})
        self.active = False

    def close(self, reason: str | None = None, *, interrupted: bool = False) -> None:
        """Finish the file (idempotent); an unfinished run is recorded as aborted for ``reason``
        (status None), or with ``interrupted`` (SIGINT, SIGTERM) as interrupted (status
        :data:`INTERRUPTED`, with a warning log line)."""
        if self.closed:
            return
        with critical():
            try:
                if self.active:
                    self._abort(reason or "the log was closed before the solver called finish", interrupted)
            finally:
                self.closed = True
                _OPEN.discard(self)
                self._close()

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        self.close(None if exc_type is None else f"{exc_type.__name__}: {exc}")
        return False


@atexit.register
def _close_all_at_exit():  # pragma: no cover - exercised by subprocess tests
    for sink in list(_OPEN):
        try:
            sink.close("the process exited before the solver called finish")
        except Exception:  # noqa: BLE001 - best effort at interpreter exit
            pass
