"""The right-hand side along a prescribed profile: inverse dynamics and the two states.

With h(r) known in closed form, gamma(r) and gamma'(r) follow from Eq. (24); Eq. (26)
solved for the angle of attack (the inverse dynamics) leaves the speed V and the fuel
burned as the only states:

    dV/dr = (T cos(alpha) - D - m g sin(gamma)) / (m V cos(gamma)) (1 + h/R0)   (Eq. 25 * a)
    dm/dr = -T (1 + h/R0) / (g0 I_sp V cos(gamma))                               (Eq. 27)

With ``mach_equation="printed"`` the state is M and dM/dr = (dV/dr)/a (Eq. 25 as printed);
the state ``u`` is then V / a (``vscale`` = a), else V (``vscale`` = 1).
"""
from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from ...models import atmosphere as _atm
from ...models.config import ModelConfig
from ...models.dynamics import air, alpha_for_lift, gamma_from_profile
from ...models.vehicle import aero_forces, cl_alpha_per_deg, fuel_flow_per_range, gravity, lift_coefficient
from ...models.vehicle import thrust

__all__ = ["Nodes", "nodes_of", "forces", "rhs", "UNPOWERED_ALPHA_MIN_DEG"]

#: Lowest angle of attack accepted with the engine off (deg).  The model's [-4.9, 40] deg
#: range comes from the thrust fit (Eq. 35 needs alpha > -5); the lift and drag fits
#: (Eqs. 30-34) have no such limit, and the crest of the published P5 profile needs about
#: -11 deg.  Powered nodes keep the model's range.
UNPOWERED_ALPHA_MIN_DEG = -30.0


@dataclass
class Nodes:
    """Quantities fixed by the profile at the integration nodes (arrays of one shape, SI)."""

    r: np.ndarray
    h: np.ndarray
    gamma: np.ndarray
    cos_g: np.ndarray
    sin_g: np.ndarray
    k: np.ndarray  # 1 + h/R0
    rho: np.ndarray
    a: np.ndarray
    g: np.ndarray
    s: np.ndarray  # throttle
    c_v2: np.ndarray  # normal-force coefficient of m V^2 (Eq. 26 solved for L + T sin(alpha))
    vscale: np.ndarray  # V = u * vscale (1 for the V state, a for the printed-Mach state)

    def map(self, fn) -> "Nodes":
        """The nodes with ``fn`` applied to every array (e.g. a selection of batch members)."""
        return Nodes(*(fn(getattr(self, f.name)) for f in fields(self)))


def nodes_of(prof, r, s, cfg: ModelConfig) -> Nodes:
    """:class:`Nodes` of the profile ``prof`` at ranges ``r`` with throttle ``s`` (broadcast)."""
    h, dh, d2h = prof(r)
    _atm._check_altitude(h)
    gam, dgam = gamma_from_profile(h, dh, d2h, cfg)
    rho, a, _ = air(h, cfg, check=False)
    k = 1.0 + h / cfg.R0_m
    cg = np.cos(gam)
    c_v2 = cg * (dgam / k - 1.0 / (cfg.R0_m + h))
    vscale = a if cfg.mach_equation == "printed" and cfg.speed_of_sound == "local" else np.ones_like(a)
    s = np.broadcast_to(s, h.shape)
    return Nodes(r, h, gam, cg, np.sin(gam), k, rho, a, gravity(h, cfg), s, c_v2, vscale)


def forces(nd: Nodes, u, fuel, alpha0, m0, mass_varying, cfg):
    """Angle of attack (inverse dynamics, Eq. 26) and forces at the nodes for states (u, fuel).

    Unpowered nodes (s = 0): L = F gives alpha in closed form, alpha = (F/(q S) - C_L0)/C_La
    (Eq. 31), not clipped: the thrust fit's alpha > -5 deg limit does not apply with the
    engine off (the flag ``ok`` is False only where it is below ``UNPOWERED_ALPHA_MIN_DEG``).
    Powered nodes: the safeguarded Newton of :func:`alpha_for_lift` (thrust term included).

    Returns
    -------
    V (m/s), m (kg), M, q (Pa), alpha (deg), ok (bool), L, D, T (N) : arrays of the nodes' shape
    """
    V = u * nd.vscale
    m = m0 - fuel if mass_varying else np.full_like(V, m0)
    M = V / nd.a
    q = 0.5 * nd.rho * V * V
    F = m * (V * V * nd.c_v2 + nd.g * nd.cos_g)
    alpha = (F / (q * cfg.vehicle.wing_area_m2) - lift_coefficient(M, 0.0)) / cl_alpha_per_deg(M)
    ok = alpha >= UNPOWERED_ALPHA_MIN_DEG
    on = nd.s > 0
    T = np.zeros_like(V)
    if on.any():
        a0 = None if alpha0 is None else alpha0[on]
        # tol_deg=0: the Newton loop stops early only when every element is exactly
        # stationary, so each result is independent of the rest of the batch
        al_on, ok_on = alpha_for_lift(F[on], q[on], M[on], nd.s[on], cfg, a0, tol_deg=0.0, maxiter=4)
        alpha[on], ok[on] = al_on, ok_on
        T[on] = thrust(q[on], M[on], al_on, nd.s[on], cfg)
    L, D = aero_forces(q, M, alpha, cfg)
    return V, m, M, q, alpha, ok, L, D, T


def rhs(nd: Nodes, u, fuel, alpha0, m0, mass_varying, cfg):
    """du/dr, dfuel/dr (kg/m), alpha (deg), ok, V (m/s) at the nodes (Eqs. 25, 27)."""
    V, m, M, q, alpha, ok, L, D, T = forces(nd, u, fuel, alpha0, m0, mass_varying, cfg)
    ar = np.deg2rad(alpha)
    dV = (T * np.cos(ar) - D - m * nd.g * nd.sin_g) / (m * V * nd.cos_g) * nd.k
    dfuel = fuel_flow_per_range(T, V, nd.gamma, nd.h, cfg)
    return dV / nd.vscale, dfuel, alpha, ok, V
