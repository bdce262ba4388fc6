"""Published reference values of the spring-mass-damper example (paper, Table 2).

These numbers are copied from the paper and are **references only**: they are
never printed as if computed.  Every output that shows them labels them
``paper`` and puts our computed value and the difference beside them.

The paper's column headings are ``x(0) = x(2π)`` and ``x(0) ≠ x(2π)``; the
second is the K.E./P.E.-matched case (Eq. 22).  Here they are keyed by the
variant names of :mod:`shooting.problems.smd`: ``"x_periodic"`` and
``"energy_ratio"``.  All values are nondimensional (Eqs. 17–19); times in rad.
"""
from __future__ import annotations

from types import MappingProxyType

__all__ = ["TABLE2", "TABLE2_COST_RTOL", "TABLE2_COLUMN_LABELS", "TABLE2_SOURCE"]

TABLE2_SOURCE = "paper, Table 2 (nondimensional parameters for mass-spring-damper optimization example)"

#: The paper's column headings, by variant.
TABLE2_COLUMN_LABELS = MappingProxyType({
    "x_periodic": "x(0) = x(2π)",
    "energy_ratio": "x(0) ≠ x(2π)  (K.E./P.E. matched, Eq. 22)",
})


def _row(x0, v0, F, tau_on, tau_off, cost):
    return MappingProxyType({
        "x0": x0,          # X_nd,initial
        "v0": v0,          # Ẋ_nd,initial
        "F": F,            # F_nd
        "tau_on": tau_on,  # rad
        "tau_off": tau_off,
        "tau_f": "2π",
        "cost": cost,      # J, Eq. (16)
    })


#: Table 2 of the paper, by variant (references, not results).
TABLE2 = MappingProxyType({
    "x_periodic": _row(3.657e-3, 0.0, 6.626e-3, 4.590, 4.890, 1.580e-4),
    "energy_ratio": _row(2.331e-3, 0.0, 6.626e-3, 3.711, 3.726, 7.933e-6),
})

#: Tolerance of the acceptance test of Table 2: our cost of the published set
#: within 2 % (relative) of the paper's cost.
TABLE2_COST_RTOL = 0.02
