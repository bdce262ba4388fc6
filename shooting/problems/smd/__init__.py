"""Spring-mass-damper analogy of damped periodic cruise (paper, Eqs. 1-22, Table 2).

==============  ============================================================================
model           the nondimensional oscillator, its exact flow, the cost (Eq. 16), the
                energy ratio (Eq. 11) and the defects of the three variants
optimization    SLSQP over the switching times, :class:`SMDStatus`, repair, the ζ fit
paper           the paper's Table 2 (references only)
==============  ============================================================================
"""
from .model import (FREE_NAMES, TWO_PI, VARIANTS, SMDParams, check_zeta, cost, damping_coefficients, defects,
                    energy_ratio, evaluate, propagate, trajectory, variant_defect)
from .optimization import MESSAGES, X0_BOUNDS, SMDResult, SMDStatus, fit_zeta, optimize, repair

__all__ = [
    "SMDParams", "VARIANTS", "FREE_NAMES", "TWO_PI", "X0_BOUNDS", "check_zeta", "damping_coefficients",
    "propagate", "trajectory", "cost", "energy_ratio", "evaluate", "defects", "variant_defect", "optimize",
    "repair", "fit_zeta", "SMDResult", "SMDStatus", "MESSAGES",
]
