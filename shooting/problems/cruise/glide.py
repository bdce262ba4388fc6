"""The damped, K.E./P.E.-matched problem (P5): a zero-fuel glide that meets its end conditions.

The exact P5 problem (initial state of the P5 seed; at r_f, h and gamma from Eq. 42 and
K.E./P.E.(r_f) = K.E./P.E.(0), which fixes V(r_f); minimum fuel) is degenerate in this model
(docs/model.md, "P5 is degenerate"): the end conditions ask for *less* energy than an unpowered glide keeps, so
an engine-off trajectory reaches them and the minimum fuel is zero.  This module shows it
constructively: it solves, with the multiple-shooting engine, the glide (s = 0) whose angle of
attack follows alpha(tau) = a + b tau + c sin(pi tau), tau = r / r_f, with (a, b, c) the
unknown parameters and the three end conditions as boundary conditions.  The result reports
J = 0, the energy change over the period and the energy-corrected fuel per range (docs/model.md,
"P5 is degenerate"), which is the fair figure to compare with steady cruise.
"""
from __future__ import annotations

import numpy as np

from ...engine import solve_bvp
from ...models.config import ModelConfig
from ...models.dynamics import eom_range_V, flight_point
from ...models.energy import ke_pe_ratio, specific_energy_J_kg
from ...models.vehicle import heating_rate_W_cm2, load_factor
from ..averages import range_mean
from .seed import SeedTrajectory
from .shoot import ENGINE_OPTIONS, X_NAME
from .telemetry import glide_telemetry

__all__ = ["solve_glide"]


def _alpha(tau, q):
    """The glide's angle-of-attack law alpha(tau) = a + b tau + c sin(pi tau) (deg), q = (a, b, c)."""
    return q[0] + q[1] * tau + q[2] * np.sin(np.pi * tau)


def solve_glide(cfg: ModelConfig, x0, h_f: float, gamma_f: float, ratio0: float, r_f: float,
                seed: SeedTrajectory | None = None, sinks=None, tol: float = 1e-10, method: str = "newton") -> dict:
    """Engine-off trajectory from ``x0`` = (h, V, gamma, m) meeting h(r_f) = h_f,
    gamma(r_f) = gamma_f and K.E./P.E.(r_f) = ``ratio0``.

    Returns
    -------
    dict
        ``success``, ``message``, ``params`` (a, b, c in degrees), ``histories`` (r_m, h_m, V_m_s,
        gamma_rad, mass_kg, alpha_deg, mach), ``terminal_defect``, ``energy`` (e0, ef, delta_e,
        fuel_equivalent_kg), ``J_kg_m`` (= 0), ``energy_corrected_J_kg_m``, ``iterations``.
    """
    scale = np.array([1e4, 1e3, 0.05, 1e4])
    y0s = np.asarray(x0, float) / scale

    def fun(tau, y, q):
        h, V, g, m = (y.T * scale).T
        rates = eom_range_V(h, V, g, m, _alpha(tau, q), 0.0, cfg, check=False)
        return r_f * np.array(rates) / scale[:, None]

    def bc(ya, yb, q):
        h, V, g = yb[0] * scale[0], yb[1] * scale[1], yb[2] * scale[2]
        return np.concatenate([ya - y0s, [h / h_f - 1.0, g - gamma_f, ke_pe_ratio(h, V, cfg) / ratio0 - 1.0]])

    tau = np.linspace(0.0, 1.0, 21)
    if seed is not None:
        guess = np.array([np.interp(tau * seed.r_f, seed.r, v) for v in (seed.h, seed.V, seed.gamma, seed.m)])
        a0 = float(np.mean(seed.alpha_deg[seed.s == 0]))
    else:
        guess = np.repeat(np.asarray(x0, float)[:, None], tau.size, axis=1)
        a0 = 5.5
    guess[3] = x0[3]  # no fuel burnt
    y = guess / scale[:, None]
    tel = glide_telemetry(cfg, r_f, scale, _alpha, sinks, "damped-P5 glide", X_NAME)
    res = solve_bvp(fun, bc, tau, y, np.array([a0, 0.0, 0.0]), tol=tol, max_iter=40, telemetry=tel,
                    method=method, **ENGINE_OPTIONS)
    out = dict(success=bool(res.success), message=res.message, iterations=int(res.niter))
    if not res.success:
        return out
    q = np.asarray(res.p, float)
    tt = np.linspace(0.0, 1.0, 801)
    Y = (res.sol(tt).T * scale).T
    h, V, g, m = Y
    al = _alpha(tt, q)
    fp = flight_point(h, V, g, m, al, 0.0, cfg)
    mach = fp.mach
    e0 = float(specific_energy_J_kg(h[0], V[0], cfg))
    ef = float(specific_energy_J_kg(h[-1], V[-1], cfg))
    fuel_eq = float(range_mean(tt, m) * (e0 - ef) / (cfg.g0_m_s2 * cfg.isp_s * range_mean(tt, V)))
    out.update(params=dict(a_deg=q[0], b_deg=q[1], c_deg=q[2]), J_kg_m=0.0,
               terminal_defect=float(np.max(np.abs(bc(res.sol(0.0), res.sol(1.0), q)))),
               energy=dict(e0_J_kg=e0, ef_J_kg=ef, delta_e_J_kg=e0 - ef, fuel_equivalent_kg=fuel_eq,
                           relative_change=(ef - e0) / e0),
               energy_corrected_J_kg_m=fuel_eq / r_f,
               histories=dict(r_m=tt * r_f, tau=tt, h_m=h, V_m_s=V, gamma_rad=g, mass_kg=m, alpha_deg=al, mach=mach,
                              throttle=0.0 * tt, lift_to_drag=fp.L_N / fp.D_N,
                              load_factor=load_factor(fp.T_N, fp.D_N, fp.L_N, al, m, cfg),
                              heating_W_cm2=heating_rate_W_cm2(fp.rho_kg_m3, V)))
    return out
