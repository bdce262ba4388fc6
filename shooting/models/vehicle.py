"""Modified HL-20 aerodynamics, scramjet, gravity, load factor, heating, fuel flow.

Curve fits of Chuang and Morimoto as printed in the paper, Eqs. (28)-(40).  The fits
take the angle of attack in **degrees** (docs/model.md, "Angle of attack in degrees": only
degrees reproduce the paper's L/D = 4.18 at alpha = 5.36 deg, M = 14.419); sin/cos take
radians.  Every function
is vectorized (scalars or arrays, broadcast) and complex-safe (complex-step
derivatives pass through).
"""
from __future__ import annotations

import numpy as np

from .config import DEFAULT, ModelConfig

__all__ = [
    "induced_drag_factor", "cl0", "cl_alpha_per_deg", "lift_coefficient", "drag_coefficient",
    "thrust_coefficient_max", "thrust_coefficient_max_dalpha", "dynamic_pressure", "aero_forces", "thrust", "gravity",
    "load_factor", "heating_rate_W_cm2", "fuel_flow_per_range",
]


def induced_drag_factor(mach):
    """K(M) = 1.85 [1 - exp(-0.2356 M)], Eq. (32)."""
    return 1.85 * (1.0 - np.exp(-0.2356 * mach))


def cl0(mach):
    """C_L0(M) = arctan[10 (M - 1)] / (20 pi) - 0.035, Eq. (33)."""
    return np.arctan(10.0 * (mach - 1.0)) / (20.0 * np.pi) - 0.035


def cl_alpha_per_deg(mach):
    """C_L_alpha(M) = 0.057 exp(-0.654 M) + 0.014, per degree, Eq. (34)."""
    return 0.057 * np.exp(-0.654 * mach) + 0.014


def lift_coefficient(mach, alpha_deg):
    """C_L = C_L0(M) + C_L_alpha(M) alpha, Eq. (31), alpha in degrees."""
    return cl0(mach) + cl_alpha_per_deg(mach) * alpha_deg


def drag_coefficient(mach, alpha_deg, cfg: ModelConfig = DEFAULT):
    """C_D = C_D0 + K(M) C_L^2, Eq. (30)."""
    CL = lift_coefficient(mach, alpha_deg)
    return cfg.vehicle.cd0 + induced_drag_factor(mach) * CL * CL


def thrust_coefficient_max(mach, alpha_deg, cfg: ModelConfig = DEFAULT):
    """C_T,max(M, alpha), Eq. (35), alpha in degrees.

    ``15 (alpha+5)^0.25 / M^1.15 * exp(-(M^0.08/200) [(alpha+5) - 35/M^0.6]^2)`` with the
    default ``thrust_prefactor="exponent"``; ``15 (alpha+5) 0.25 / M^1.15 * exp(...)`` with
    ``"factor"`` (docs/model.md, "Eq. (35) prefactor").  Requires alpha > -5 deg.
    """
    ap5 = alpha_deg + 5.0
    if cfg.thrust_prefactor == "exponent":
        pre = 15.0 * ap5 ** 0.25
    else:
        pre = 15.0 * ap5 * 0.25
    return pre / mach ** 1.15 * np.exp(-(mach ** 0.08) / 200.0 * (ap5 - 35.0 / mach ** 0.6) ** 2)


def thrust_coefficient_max_dalpha(mach, alpha_deg, cfg: ModelConfig = DEFAULT):
    """Analytic derivative dC_T,max/d(alpha_deg) of Eq. (35) (per degree)."""
    ap5 = alpha_deg + 5.0
    c = mach ** 0.08 / 200.0
    p = 0.25 if cfg.thrust_prefactor == "exponent" else 1.0
    return thrust_coefficient_max(mach, alpha_deg, cfg) * (p / ap5 - 2.0 * c * (ap5 - 35.0 / mach ** 0.6))


def dynamic_pressure(rho, V):
    """q = rho V^2 / 2 (Pa)."""
    return 0.5 * rho * V * V


def aero_forces(q, mach, alpha_deg, cfg: ModelConfig = DEFAULT):
    """Lift and drag (N), Eqs. (28)-(31).

    Returns
    -------
    L_N, D_N : ndarray
    """
    CL = lift_coefficient(mach, alpha_deg)
    CD = cfg.vehicle.cd0 + induced_drag_factor(mach) * CL * CL
    S = cfg.vehicle.wing_area_m2
    return q * CL * S, q * CD * S


def thrust(q, mach, alpha_deg, throttle, cfg: ModelConfig = DEFAULT):
    """Thrust T = s q C_T,max(M, alpha) A_e (N), Eq. (36); throttle s in [0, 1]."""
    return throttle * q * thrust_coefficient_max(mach, alpha_deg, cfg) * cfg.vehicle.engine_area_m2


def gravity(h_m, cfg: ModelConfig = DEFAULT):
    """Gravitational acceleration in the equations of motion (m/s^2).

    ``g0 (R0/(R0+h))^2`` (default ``gravity="inverse-square"``) or ``g0`` (``"constant"``).
    """
    if cfg.gravity == "constant":
        return cfg.g0_m_s2 * np.ones_like(h_m, dtype=np.result_type(h_m, float))
    r = cfg.R0_m / (cfg.R0_m + h_m)
    return cfg.g0_m_s2 * r * r


def load_factor(T_N, D_N, L_N, alpha_deg, mass_kg, cfg: ModelConfig = DEFAULT):
    """Load factor n in units of g0, Eq. (37).

    n = sqrt((T cos alpha - D)^2 + (L + T sin alpha)^2) / (m g0).
    """
    a = np.deg2rad(alpha_deg)
    fx = T_N * np.cos(a) - D_N
    fz = L_N + T_N * np.sin(a)
    return np.sqrt(fx * fx + fz * fz) / (mass_kg * cfg.g0_m_s2)


def heating_rate_W_cm2(rho, V):
    """Stagnation heating rate, 10-cm nose, Eq. (38): 5.188e-8 rho^0.5 V^3 (W/cm^2).

    rho in kg/m^3, V in m/s (docs/model.md, "Heating rate": reproduces 320 and 301 W/cm^2 at
    the paper's steady points).
    """
    return 5.188e-8 * np.sqrt(rho) * V ** 3


def fuel_flow_per_range(T_N, V, gamma_rad, h_m, cfg: ModelConfig = DEFAULT):
    """Fuel mass per unit range, -dm/dr (kg/m): the integrand of Eq. (39), Eq. (27).

    T (1 + h/R0) / (g0 I_sp V cos gamma), with V = M a; g0 (not g(h)) by the definition of
    specific impulse.  With gamma = 0 this is Eq. (40).
    """
    return T_N * (1.0 + h_m / cfg.R0_m) / (cfg.g0_m_s2 * cfg.isp_s * V * np.cos(gamma_rad))
