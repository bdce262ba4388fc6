"""Plain-number payloads of the MCAP ``/plot/*`` channels, for Foxglove's Plot panel.

The exact records (``/solver/*``) store arrays as base64, which Foxglove cannot plot.  These
channels repeat what a person plots as JSON numbers (non-finite values as ``null``), arrays of
numbers by field, field names a message path can address (:func:`labels.field_name`):

``/plot/convergence`` (one per iterate)
    ``run``, ``label``, ``iteration``, ``residual_norm``, ``log10_residual_norm``, ``step_norm``,
    ``log10_step_norm``, ``log10_<block>`` per block norm, and the further numeric keys of the
    record (``n_nodes``, ``objective``, ...).  Foxglove has no logarithmic axis: plot the
    ``log10_*`` fields against ``iteration``.
``/plot/trajectory`` (one per iterate that carries states) and ``/plot/final`` (the final trajectory)
    ``run``, ``label``, ``iteration`` (iterates), ``x_name`` (the abscissa field: ``range_km``
    when the problem sends physical quantities, else the solver's ``x_name``), one array per
    quantity (``altitude_km``, ``mach``, ...), and ``states``: the solver's own (scaled)
    states by name.  E.g. ``/plot/final.altitude_km[:]`` against ``/plot/final.range_km[:]``
    (Plot panel, x axis "path (current)").
"""
from __future__ import annotations

import math

import numpy as np

from .labels import PHYSICAL_KEY, RANGE_KEY, field_name

__all__ = ["numbers", "convergence_payload", "trajectory_payload", "PLOT_TOPICS"]

#: the plain-number topics (see the module docstring)
PLOT_TOPICS = ("/plot/convergence", "/plot/trajectory", "/plot/final")

_SKIP = frozenset(("iteration", "residual_norm", "residual_norms", "step_norm", "run"))


def _num(v):
    try:
        f = float(v)
    except (TypeError, ValueError):
        return None
    return f if math.isfinite(f) else None


def _log10(v):
    f = _num(v)
    return math.log10(f) if f is not None and f > 0 else None


def numbers(a) -> list:
    """A 1-D float array as a list of JSON numbers (``None`` where not finite)."""
    a = np.asarray(a, dtype=float).ravel()
    out = a.tolist()
    if not np.isfinite(a).all():
        out = [v if math.isfinite(v) else None for v in out]
    return out


def convergence_payload(run: int, label: str, record: dict) -> dict:
    """The ``/plot/convergence`` message of an iterate record."""
    out = {"run": run, "label": label, "iteration": int(record["iteration"]),
           "residual_norm": _num(record.get("residual_norm")),
           "log10_residual_norm": _log10(record.get("residual_norm")),
           "step_norm": _num(record.get("step_norm")), "log10_step_norm": _log10(record.get("step_norm"))}
    for block, v in (record.get("residual_norms") or {}).items():
        out[f"log10_{field_name(str(block))}"] = _log10(v)
    for k, v in record.items():
        if k in _SKIP or isinstance(v, (bool, np.bool_, dict, list, str, np.ndarray)) or v is None:
            continue
        if isinstance(v, (int, float, np.number)):
            out[field_name(k)] = _num(v)
    return out


def _named(states: dict, names: list[str]) -> dict:
    """The states of a trajectory by name: ``{field: numbers}`` (stacked ``y`` split by row)."""
    y = np.atleast_2d(np.asarray(states.get("y", np.empty((0, 0))), dtype=float))
    x = np.asarray(states["x"], dtype=float).ravel()
    out = {}
    for i in range(y.shape[0]):
        out[field_name(names[i] if i < len(names) else f"y{i}")] = numbers(y[i])
    for k, v in states.items():
        v = np.asarray(v)
        if k not in ("x", "y") and v.shape == x.shape and v.dtype.kind in "fiu":
            out[field_name(k)] = numbers(v)
    return out


def trajectory_payload(run: int, label: str, states: dict | None, physical: dict | None,
                       names: list[str], x_name: str, iteration: int | None = None) -> dict | None:
    """The ``/plot/trajectory`` (``iteration`` given) or ``/plot/final`` message, or None
    when the record has no states."""
    if states is None and physical is None:
        return None
    out = {"run": run, "label": label}
    if iteration is not None:
        out["iteration"] = int(iteration)
    if physical is not None:
        out["x_name"] = "range_km" if "range_km" in physical else field_name(next(iter(physical)))
        out.update({field_name(k): numbers(v) for k, v in physical.items()})
        if states is not None:
            out["states"] = {field_name(x_name): numbers(states["x"]), **_named(states, names)}
        return out
    xf = field_name(x_name)
    out["x_name"] = xf
    out[xf] = numbers(states["x"])
    if RANGE_KEY in states:
        out["range_km"] = numbers(np.asarray(states[RANGE_KEY], float) * 1e-3)
    out.update(_named(states, names))
    return out


def physical_of(states: dict) -> dict | None:
    """The ``physical`` block of a split record's states, if any."""
    return states.get(PHYSICAL_KEY)
