"""The flight envelope of the parameter optimizations: bounds of the design variables.

In this model the optimization of the profiles has no interior optimum (docs/model.md,
"No interior steady optimum in Mach" and "Table 5 sets are not optima": J falls with the
energy level, so an unbounded search runs to h_c ~ 100 km, M0 ~ 30); it therefore runs
inside an explicit envelope, printed by every command that uses it.
"""
from __future__ import annotations

import numpy as np

from ...errors import InputError

__all__ = ["DEFAULT_ENVELOPE", "ENVELOPE_LIMITS", "THROTTLE", "envelope_for", "format_envelope"]

#: Default flight envelope (bounds of the design variables, SI).  It contains every
#: published Table 5 set; its upper M0 and h_c bounds are where the runaway of the energy
#: level stops (docs/model.md, "Table 5 sets are not optima").  The throttle switches are
#: not bounded separately: the optimizer works with the fractions f_u = r_u / r_f and
#: f_b = (r_d - r_u) / (r_f - r_u) in [0, 1], so that 0 <= r_u <= r_d <= r_f always holds.
DEFAULT_ENVELOPE = {
    "h_a_m": (0.0, 15_000.0),
    "h_b_m": (-5_000.0, 5_000.0),
    "h_c_m": (35_000.0, 50_000.0),
    "r_f_m": (800_000.0, 1_600_000.0),
    "M0": (6.0, 16.0),
    "eta": (0.0, 5.0),
}
#: The throttle switches (optimized as fractions, not bounded by the envelope).
THROTTLE = ("r_u_m", "r_d_m")

#: Where an envelope bound may lie at all: the model's validity (altitudes inside the
#: 0-86 km of the 1976 atmosphere, Mach >= 6 of the fits, a positive period).  A bound
#: outside these limits is an input error, not a failed optimization.
ENVELOPE_LIMITS = {
    "h_a_m": (-86_000.0, 86_000.0),
    "h_b_m": (-86_000.0, 86_000.0),
    "h_c_m": (0.0, 86_000.0),
    "r_f_m": (1_000.0, 20_000_000.0),
    "M0": (6.0, 40.0),
    "eta": (-50.0, 50.0),
}


def envelope_for(case: str, params: dict, envelope: dict | None = None) -> dict:
    """The envelope of ``case``: :data:`DEFAULT_ENVELOPE` overridden by ``envelope``.

    Raises :class:`~shooting.errors.InputError` for an unknown variable, bounds that are not
    finite with lo < hi, or bounds outside :data:`ENVELOPE_LIMITS`.
    """
    env = {**DEFAULT_ENVELOPE, **(envelope or {})}
    for k, (lo, hi) in env.items():
        if k not in DEFAULT_ENVELOPE:
            raise InputError("envelope", f"unknown variable {k!r}", ", ".join(DEFAULT_ENVELOPE))
        if not (np.isfinite(lo) and np.isfinite(hi) and lo < hi):
            raise InputError(f"envelope {k}", f"bounds ({lo:g}, {hi:g})", "finite lo < hi")
        a, b = ENVELOPE_LIMITS[k]
        if lo < a or hi > b:
            raise InputError(f"envelope {k}", f"bounds ({lo:g}, {hi:g}) outside the model's range",
                             f"{a:g} <= lo < hi <= {b:g}")
    return env


def format_envelope(env: dict) -> str:
    """One line per variable: ``name  [lo, hi]``, and the throttle ordering."""
    lines = [f"  {k:<6} [{lo:g}, {hi:g}]" for k, (lo, hi) in env.items()]
    return "\n".join(lines + ["  r_u_m, r_d_m: 0 <= r_u <= r_d <= r_f"])
