"""Input errors: one line naming the field and its allowed range (CLI exit code 2)."""
from __future__ import annotations

__all__ = ["InputError", "check_range"]


class InputError(ValueError):
    """Invalid user input.

    The message is one line of the form ``"<field>: <problem> (allowed: <range>)"``;
    the CLI prints it as ``shooting <command>: error: <message>`` and exits with code 2
    (as it does the telemetry package's ``logging_tools.errors.LogFileError``).
    """

    def __init__(self, field: str, problem: str, allowed: str | None = None):
        self.field = field
        self.problem = problem
        self.allowed = allowed
        msg = f"{field}: {problem}"
        if allowed:
            msg += f" (allowed: {allowed})"
        super().__init__(msg)


def check_range(field: str, value, lo=None, hi=None, unit: str = "", lo_open=False, hi_open=False):
    """Raise :class:`InputError` unless ``lo <= value <= hi`` (all elements, NaN rejected).

    Returns ``value`` so it can be used inline.
    """
    import numpy as np

    v = np.asarray(value)
    if np.iscomplexobj(v):
        v = v.real
    u = f" {unit}" if unit else ""
    lo_s = "-inf" if lo is None else f"{lo:g}"
    hi_s = "inf" if hi is None else f"{hi:g}"
    allowed = f"{'(' if lo_open else '['}{lo_s}, {hi_s}{')' if hi_open else ']'}{u}"
    if not np.all(np.isfinite(v)):
        shown = v.flat[np.flatnonzero(~np.isfinite(v))[0]] if v.ndim else v
        raise InputError(field, f"must be a finite number, got {float(shown)}", allowed)
    bad = np.zeros(v.shape, bool)
    if lo is not None:
        bad |= (v <= lo) if lo_open else (v < lo)
    if hi is not None:
        bad |= (v >= hi) if hi_open else (v > hi)
    if np.any(bad):
        shown = v[bad].flat[0] if v.ndim else float(v)
        raise InputError(field, f"{shown:g}{u} is out of range", allowed)
    return value
