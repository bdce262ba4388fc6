"""Telemetry observer interface: what solvers emit, and the do-nothing default.

A *sink* observes one solve.  Solvers (the multiple-shooting engine, the
parameterized optimizers) call, in this order::

    sink.start(info)        # once, before the first iterate
    sink.iterate(record)    # once per iterate (every residual evaluation)
    sink.log(level, text)   # any time between start and finish
    sink.finish(final)      # once, on every path: converged, failed, interrupted

Solvers never import mcap or rerun; sinks never import the solvers (they import only this
module, which depends on nothing).  The
payloads are plain dicts of JSON-able values and numpy arrays:

``info`` (start)
    ``solver`` : str, e.g. ``"shooting.solve_bvp"`` or ``"parameterized.P3"``.
    ``problem`` : dict, free-form problem metadata (name, n, k, ...).
    ``options`` : dict, solver options.
    ``model`` : dict or None, the model configuration (``ModelConfig.as_dict()``).
    ``state_names`` : list of str, length n (``["h_m", "V_m_s", ...]``).
    ``x_name`` : str, name of the independent variable with unit (``"range_m"``).

``record`` (iterate)
    ``iteration`` : int, 0-based count of residual evaluations (or optimizer iterations).
    ``residual_norm`` : float, the 2-norm of the whole residual (or the objective
    for an optimizer, with ``objective`` set too).
    ``residual_norms`` : dict[str, float], norms by block, e.g.
    ``{"continuity": ..., "boundary": ...}``.
    ``step_norm`` : float or None.
    ``wall_time_s`` : float, seconds since ``start``.
    ``nodes`` : optional dict ``{"x": (m,), "y": (n, m)}``, the iterate's node states.
    ``p`` : optional (k,) array of unknown parameters.
    ``trajectory`` : optional dict ``{"x": (K,), "y": (n, K)}``, dense states of the iterate.
    Further scalar keys (``objective``, ``constraint_violation``, ...) are allowed.

``final`` (finish)
    ``status`` : int, ``success`` : bool, ``message`` : str, ``niter`` : int.
    ``trajectory`` : dict ``{"x": (K,), "y": (n, K)}`` (optional on failure).
    ``nodes``, ``p`` as above; further scalar or array summary keys allowed.

Every array is float64; sinks must store them exactly (bit for bit).
"""
from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any, Mapping, Protocol, Sequence, runtime_checkable

import numpy as np

__all__ = ["Sink", "NullSink", "Tee", "as_sink", "Telemetry", "PhysicalSink", "with_physical"]


@runtime_checkable
class Sink(Protocol):
    """The observer protocol every telemetry sink implements."""

    def start(self, info: Mapping[str, Any]) -> None: ...

    def iterate(self, record: Mapping[str, Any]) -> None: ...

    def log(self, level: str, text: str) -> None: ...

    def finish(self, final: Mapping[str, Any]) -> None: ...


class NullSink:
    """Do-nothing sink: the default wherever a solver takes ``sinks``."""

    def start(self, info: Mapping[str, Any]) -> None:
        pass

    def iterate(self, record: Mapping[str, Any]) -> None:
        pass

    def log(self, level: str, text: str) -> None:
        pass

    def finish(self, final: Mapping[str, Any]) -> None:
        pass


class Tee:
    """Fan one event stream out to several sinks, in order."""

    def __init__(self, sinks: Sequence[Sink]):
        self.sinks = list(sinks)

    def start(self, info):
        for s in self.sinks:
            s.start(info)

    def iterate(self, record):
        for s in self.sinks:
            s.iterate(record)

    def log(self, level, text):
        for s in self.sinks:
            s.log(level, text)

    def finish(self, final):
        for s in self.sinks:
            s.finish(final)


def as_sink(sinks) -> Sink:
    """Normalize ``None``, one sink or a sequence of sinks to a single sink."""
    if sinks is None:
        return NullSink()
    if isinstance(sinks, (list, tuple)):
        if len(sinks) == 1:
            return sinks[0]
        return Tee(sinks)
    return sinks


@dataclass(frozen=True)
class Telemetry:
    """What a solve tells its sinks besides the iterates: one object instead of seven keywords.

    Parameters
    ----------
    sinks : sink or sequence of sinks, optional
        Where the events go (:func:`as_sink`); ``None`` is the do-nothing :class:`NullSink`.
    trajectory : bool
        Also send the dense trajectory of every iterate (costly; the final one is always sent).
    state_names : sequence of str, optional
        One name per state, with its unit (``["h_m", "V_m_s", ...]``); default ``y0, y1, ...``.
    x_name : str
        Name of the independent variable with its unit (``"range_m"``).
    name : str, optional
        Name of the run (default: the name of ``fun``).
    problem : mapping, optional
        Further problem metadata merged into ``info["problem"]`` (``{"case": "periodic-P1"}``).
    model : mapping, optional
        The model configuration (``ModelConfig.as_dict()``).
    """

    sinks: Any = None
    trajectory: bool = False
    state_names: Sequence[str] | None = None
    x_name: str = "x"
    name: str | None = None
    problem: Mapping[str, Any] | None = None
    model: Mapping[str, Any] | None = None

    def with_sinks(self, sinks) -> "Telemetry":
        """A copy sending to ``sinks`` instead (``None`` keeps the current ones)."""
        return self if sinks is None else replace(self, sinks=sinks)


class PhysicalSink:
    """Sink adapter: forwards every event to ``inner``, adding a ``physical`` block to every record
    that carries states (``trajectory`` or ``nodes``): quantities a person reads, with units in
    their names, computed from the solver's (possibly scaled) states.

    Parameters
    ----------
    inner : Sink
        The sinks the engine would have written to.
    convert : callable
        ``convert(tau (K,), Y (n, K), p (k,) or None) -> {name: (K,)}``.
    x_name : str
        The key of the block's abscissa (sent as ``info["physical_x"]``).
    """

    def __init__(self, inner, convert, x_name: str = "x"):
        self.inner = inner
        self.convert = convert
        self.x_name = x_name

    def _with_physical(self, record: Mapping[str, Any]) -> dict:
        rec = dict(record)
        states = rec.get("trajectory") or rec.get("nodes")
        if isinstance(states, Mapping) and "x" in states and "y" in states:
            try:
                with np.errstate(all="ignore"):
                    rec["physical"] = self.convert(states["x"], states["y"], rec.get("p"))
            except Exception:  # noqa: BLE001 - a far-off iterate: log it without the block
                pass
        return rec

    def start(self, info):
        self.inner.start({**dict(info), "physical_x": self.x_name})

    def iterate(self, record):
        self.inner.iterate(self._with_physical(record))

    def log(self, level, text):
        self.inner.log(level, text)

    def finish(self, final):
        self.inner.finish(self._with_physical(final))


def with_physical(sinks, convert, x_name: str = "x"):
    """``sinks`` wrapped in a :class:`PhysicalSink`, or ``sinks`` itself when nothing listens."""
    if sinks is None or isinstance(sinks, NullSink):
        return sinks
    return PhysicalSink(as_sink(sinks), convert, x_name)
