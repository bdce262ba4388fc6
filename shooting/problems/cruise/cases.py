"""The exact cruise cases: which problem, seeded from which parameterization, phased how.

* ``periodic-P1`` ... ``periodic-P4``: exactly periodic h, V, gamma and costates with the
  range-mean Mach number held at the seed's value (docs/cruise_tpbvp.md, "Energy level"); P1
  constant speed of sound and mass, P2 a(h), P3 varying mass (m not periodic, lam_m(r_f) = 0),
  P4 also r_f free (transversality H~ = J~ + nu M_bar).
* ``damped-P5``: initial state of the P5 seed; at r_f the K.E./P.E. ratio equal to its initial
  value, h and gamma as the damped profile (Eq. 42) gives them, m free (lam_m(r_f) = 0).
"""
from __future__ import annotations

from dataclasses import dataclass

from ...errors import check_range
from ..paper import TABLE5

__all__ = ["CruiseCase", "CASES", "DEFAULT_PHASE", "SEED_KEYS", "MEAN_MACH_RANGE", "RANGE_M_RANGE", "paper_refs",
           "check_level"]

#: the energy levels (range-mean Mach numbers) a periodic case may be asked for: at least the
#: vehicle's lowest Mach number (``ModelConfig.vehicle.mach_min``, 6: the aerodynamic and
#: propulsion fits' validity, paper after Eq. 36) plus the 1.0 the Mach number swings below its
#: mean over a cycle, and at most 16, the upper M0 bound of the flight envelope of the
#: parameterized optimizations (where the energy-level runaway of the Table 5 sets stops,
#: docs/model.md, "Table 5 sets are not optima"), beyond which no seed or steady reference exists
MEAN_MACH_RANGE = (7.0, 16.0)
#: the fixed ranges r_f (m) a periodic case may be asked for: positive, at most the 20,000 km of
#: the parameterized envelope's limits (half the Earth's circumference)
RANGE_M_RANGE = (0.0, 20_000_000.0)

#: the profile keys of a Table 5 parameter set (Eqs. 41, 42 and the burn [r_u, r_d])
SEED_KEYS = ("h_a_m", "h_b_m", "h_c_m", "r_f_m", "M0", "r_u_m", "r_d_m", "eta")


@dataclass(frozen=True)
class CruiseCase:
    """One exact-TPBVP case.

    Attributes
    ----------
    name : str
        Key of :data:`CASES`.
    seed_case : str
        The parameterization it is seeded from (Table 3: "P1" ... "P5").
    kind : {"periodic", "damped"}
    mass_varying : bool
        m is a state (Eq. 27).
    free_range : bool
        r_f is an unknown (transversality condition).
    description : str
    """

    name: str
    seed_case: str
    kind: str
    mass_varying: bool
    free_range: bool
    description: str


CASES = {
    "periodic-P1": CruiseCase("periodic-P1", "P1", "periodic", False, False,
                              "constant speed of sound and mass, r_f fixed, mean Mach fixed"),
    "periodic-P2": CruiseCase("periodic-P2", "P2", "periodic", False, False,
                              "a(h), constant mass, r_f fixed, mean Mach fixed"),
    "periodic-P3": CruiseCase("periodic-P3", "P3", "periodic", True, False,
                              "a(h), varying mass (m not periodic), r_f fixed, mean Mach fixed"),
    "periodic-P4": CruiseCase("periodic-P4", "P4", "periodic", True, True,
                              "a(h), varying mass, r_f free (transversality), mean Mach fixed"),
    "damped-P5": CruiseCase("damped-P5", "P5", "damped", True, False,
                            "initial state of P5, K.E./P.E.(r_f) = K.E./P.E.(0), h and gamma at r_f "
                            "from Eq. 42, r_f fixed"),
}

#: default phase condition of each periodic case (see :data:`~.conditions.PHASES`)
DEFAULT_PHASE = {"periodic-P1": "gamma0", "periodic-P2": "switch", "periodic-P3": "free", "periodic-P4": "free"}


def check_level(mean_mach=None, range_m=None, cfg=None) -> None:
    """Raise InputError (one line, field and range) for a mean Mach number outside
    :data:`MEAN_MACH_RANGE` (its lower end raised with ``cfg.vehicle.mach_min``) or a range r_f
    outside :data:`RANGE_M_RANGE` (open at 0)."""
    lo, hi = MEAN_MACH_RANGE
    if cfg is not None:
        lo = max(lo, cfg.vehicle.mach_min + 1.0)
    if mean_mach is not None:
        check_range("--mean-mach", mean_mach, lo, hi)
    if range_m is not None:
        check_range("--range-km", range_m / 1e3, RANGE_M_RANGE[0] / 1e3, RANGE_M_RANGE[1] / 1e3, "km", lo_open=True)


def paper_refs(case: CruiseCase) -> dict:
    """The paper's J_p, J_ss (kg/m) and savings (%) of the case's parameterization (Table 5;
    references, not targets)."""
    return {k: TABLE5[case.seed_case][k] for k in ("J_p_kg_m", "J_ss_kg_m", "savings_pct")}
