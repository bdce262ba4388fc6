"""Boundary conditions of the cruise TPBVPs as pluggable residuals, and the checks of a solution.

``periodic_bc(ocp, phase)`` and ``damped_bc(ocp, x0, h_f, gamma_f)`` give the engine's multi-arc
``bc(ya, yb, p, ys)`` (docs/cruise_tpbvp.md, "Boundary conditions"); the engine differences them
for their Jacobian.  A converged solution is then integrated independently of the engine
(DOP853, :func:`integrate_solution`) and checked against the necessary conditions
(:func:`necessary_conditions`: dH/dalpha = 0, the switching function's sign against the throttle,
H~ constant, no singular arc) and for closure (:func:`closure_defect`).
"""
from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

from ...errors import InputError
from ...models.energy import ke_pe_ratio
from ...models.vehicle import heating_rate_W_cm2, load_factor
from ..profiles import harmonic_profile
from .ocp import CruiseOCP

__all__ = ["PHASES", "periodic_bc", "damped_bc", "damped_ends", "integrate_solution", "histories",
           "necessary_conditions", "closure_defect"]


#: phase conditions of the periodic problems: the crest at r = 0 (gamma(0) = 0, the paper's
#: profiles), the burn starting at r = 0 (Delta(0) = 0; a burn may then cross the crest), or none
#: (varying mass only)
PHASES = ("gamma0", "switch", "free")


def periodic_bc(ocp: CruiseOCP, phase: str = "gamma0"):
    """Boundary conditions of the periodic problem, ``bc(ya, yb, p, ys)`` -> (n + k,).

    h, V, gamma periodic; lam_h, lam_V periodic; lam_gamma periodic unless ``phase="gamma0"``
    (then gamma(0) = 0, or with ``phase="switch"`` Delta(0) = 0, replaces it: with constant mass
    this is the phase condition and the dropped equation is implied by the conserved H~); varying
    mass: m(0) = m0, lam_m(1) = 0;
    z_J(0) = z_M(0) = 0, z_M(1) = M_bar; r_f free: H~(0) = z_J(1) + nu M_bar; Delta = 0 at
    every switching point.
    """
    nx = ocp.nx
    if phase not in PHASES:
        raise InputError("phase", f"unknown value {phase!r}", " | ".join(PHASES))
    if phase == "free" and not ocp.mass_varying:
        raise InputError("phase", "free phase with constant mass leaves the shift symmetry unfixed",
                         "gamma0 or switch for constant mass")
    if phase == "switch" and ocp.throttle[0] != 1.0:
        raise InputError("phase", "switch phase needs the first arc to be a burn", "throttle (1, 0, ...)")
    lam_per = [nx, nx + 1] + ([nx + 2] if phase == "free" else [])
    m0 = ocp.mass0_kg / ocp.scales.mass_kg

    def bc(ya, yb, p, ys):
        r = [yb[i] - ya[i] for i in (0, 1, 2)] + [yb[i] - ya[i] for i in lam_per]
        if phase == "gamma0":
            r.append(ya[2])
        elif phase == "switch":
            r.append(ocp.switching_function(ya[:, None], p)[0][0])
        if ocp.mass_varying:
            r += [ya[3] - m0, yb[2 * nx - 1]]
        r += [ya[ocp.iJ], ya[ocp.iM], yb[ocp.iM] - ocp.mean_mach]
        if ocp.free_range:
            H0 = ocp.hamiltonian_value(ya[:, None], ocp.throttle[0], p)[0]
            r.append(H0 - yb[ocp.iJ] - ocp.nu(p) * ocp.mean_mach)
        if ocp.n_switch:
            r += list(ocp.switching_function(ys, p)[0])
        return np.array(r, float)

    return bc


def damped_bc(ocp: CruiseOCP, x0, h_f, gamma_f):
    """Boundary conditions of the damped problem, ``bc(ya, yb, p, ys)`` -> (n + k,).

    x(0) = x0 (SI, (nx,)), h(1) = h_f (m), gamma(1) = gamma_f (rad), K.E./P.E.(1) = K.E./P.E.(0)
    (docs/model.md, "K.E./P.E."), lam_m(1) = 0, z_J(0) = z_M(0) = 0, Delta = 0 at the
    switching points.
    """
    nx, sc, cfg = ocp.nx, ocp.scales, ocp.cfg
    x0s = ocp.scale_state(*x0)
    ratio0 = ke_pe_ratio(x0[0], x0[1], cfg)

    def bc(ya, yb, p, ys):
        h, V = yb[0] * sc.h_m, yb[1] * sc.V_m_s
        r = [ya[i] - x0s[i] for i in range(nx)]
        r += [yb[0] - h_f / sc.h_m, yb[2] - gamma_f / sc.gamma_rad, ke_pe_ratio(h, V, cfg) / ratio0 - 1.0]
        r += [yb[2 * nx - 1], ya[ocp.iJ], ya[ocp.iM]]
        if ocp.n_switch:
            r += list(ocp.switching_function(ys, p)[0])
        return np.array(r, float)

    return bc


def damped_ends(params: dict, seed, cfg):
    """End conditions of the damped problem from its parameter set and seed.

    Returns ``(x0, h_f, gamma_f)``: the seed's initial state (h m, V m/s, gamma rad, m kg), and
    h (m) and gamma (rad) of the damped profile (Eq. 42) at r_f.
    """
    r_f = params["r_f_m"]
    h_f, dh_f, _ = harmonic_profile(r_f, params["h_a_m"], params["h_b_m"], params["h_c_m"], r_f, params.get("eta", 0.0))
    gamma_f = float(np.arctan(dh_f / (1.0 + h_f / cfg.R0_m)))
    x0 = (seed.h[0], seed.V[0], seed.gamma[0], seed.m[0])
    return x0, float(h_f), gamma_f


def integrate_solution(ocp: CruiseOCP, y0, p, per_arc: int = 400, rtol: float = 1e-12):
    """Integrate the necessary conditions forward from ``y0`` across the arcs (DOP853).

    Independent of the shooting engine: checks the closure of the period and gives the
    histories.  Returns a dict of arrays over a grid of ``per_arc`` samples per arc (``tau``,
    ``arc``, ``Y`` (n, K)) and ``y_end`` (n,).
    """
    edges = np.concatenate([[0.0], ocp.switches(p), [1.0]])
    y = np.array(y0, float)
    taus, Ys, arcs = [], [], []
    nfev = 0
    for j, s in enumerate(ocp.throttle):
        sv = np.array([s])

        def f(t, yy, sv=sv):
            return ocp.rhs(yy[:, None], sv, p)[:, 0]

        sol = solve_ivp(f, (edges[j], edges[j + 1]), y, method="DOP853", rtol=rtol, atol=rtol * 1e-2,
                        dense_output=True)
        nfev += sol.nfev
        if not sol.success:
            return dict(success=False, message=sol.message)
        y = sol.y[:, -1]
        t = np.linspace(edges[j], edges[j + 1], per_arc)
        taus.append(t)
        Ys.append(sol.sol(t))
        arcs.append(np.full(per_arc, j))
    return dict(success=True, tau=np.concatenate(taus), arc=np.concatenate(arcs), Y=np.concatenate(Ys, axis=1),
                y_end=y, nfev=nfev)


def histories(ocp: CruiseOCP, traj: dict, p) -> dict:
    """Physical histories along an integrated solution (SI; alpha in degrees)."""
    Y, arc = traj["Y"], traj["arc"]
    s = ocp.arc_throttle(arc)
    al, Haa, ok = ocp.alpha_star(Y, s, p)
    Ha = ocp.alpha_derivatives(Y, al, s, p)[0]
    D, _, _ = ocp.switching_function(Y, p)
    H = ocp.hamiltonian(Y[:ocp.iJ], al, s, p)
    fp, L, f, M = ocp.terms(Y[:ocp.nx], al, s)
    rf = ocp.r_f(p)
    return dict(r_m=traj["tau"] * rf, tau=traj["tau"], arc=arc, throttle=s, h_m=fp.h_m, V_m_s=fp.V_m_s,
                gamma_rad=fp.gamma_rad, mass_kg=fp.mass_kg, alpha_deg=al, mach=M,
                lift_to_drag=fp.L_N / fp.D_N,
                load_factor=load_factor(fp.T_N, fp.D_N, fp.L_N, al, fp.mass_kg, ocp.cfg),
                heating_W_cm2=heating_rate_W_cm2(fp.rho_kg_m3, fp.V_m_s), fuel_kg_m=L * ocp.scales.J_kg_m,
                switching_function=D, hamiltonian=H, dH_dalpha_deg=Ha / Haa, H_aa=Haa, alpha_ok=ok,
                costates=Y[ocp.nx:2 * ocp.nx])


def necessary_conditions(ocp: CruiseOCP, hist: dict, tol_delta: float = 1e-7) -> dict:
    """Checks along a solution: dH/dalpha = 0, Delta's sign against s, H~ constant, singular arcs.

    ``tol_delta`` is relative to max |Delta|: values of the wrong sign smaller than that
    (near the switching points, rounding) are not counted.
    """
    D, s = hist["switching_function"], hist["throttle"]
    scale = float(np.max(np.abs(D)))
    wrong = np.where(s > 0.5, D, -D)  # > 0 where the sign is wrong
    worst = float(np.max(wrong))
    frac_wrong = float(np.mean(wrong > tol_delta * scale))
    H = hist["hamiltonian"]
    Hvar = float((H.max() - H.min()) / max(abs(np.mean(H)), 1e-300))
    small = np.abs(D) < 1e-6 * scale
    # a singular arc: |Delta| ~ 0 on a run of > 1 % of the samples
    run, longest = 0, 0
    for v in small:
        run = run + 1 if v else 0
        longest = max(longest, run)
    singular = longest > 0.01 * D.size
    out = dict(dH_dalpha_max_deg=float(np.max(np.abs(hist["dH_dalpha_deg"]))),
               alpha_minimum=bool(np.all(hist["alpha_ok"])),
               switching_wrong_sign_max=worst / scale, switching_wrong_sign_fraction=frac_wrong,
               switching_sign_ok=frac_wrong == 0.0, hamiltonian_relative_variation=Hvar,
               singular_arc=bool(singular))
    out["passed"] = bool(out["dH_dalpha_max_deg"] < 1e-8 and out["alpha_minimum"] and out["switching_sign_ok"]
                         and Hvar < 1e-7 and not singular)
    return out


def closure_defect(ocp: CruiseOCP, y0, y_end, kind: str, ends=None) -> float:
    """Relative periodicity defect max(|dh|/h, |dV|/V, |dgamma|/1 rad... scaled) (periodic), or
    the largest relative terminal residual (damped: h(r_f), gamma(r_f), K.E./P.E.(r_f); ``ends`` =
    (h_f m, gamma_f rad, K.E./P.E.(0))).  ``y0``, ``y_end``: augmented states (n,) at tau = 0, 1."""
    sc = ocp.scales
    if kind == "damped":
        h_f, gamma_f, ratio0 = ends
        h, V = y_end[0] * sc.h_m, y_end[1] * sc.V_m_s
        g = y_end[2] * sc.gamma_rad
        return float(max(abs(h / h_f - 1.0), abs(g - gamma_f), abs(ke_pe_ratio(h, V, ocp.cfg) / ratio0 - 1.0)))
    d = np.abs(y_end[:3] - y0[:3]) / np.maximum(np.abs(y0[:3]), 1.0)
    return float(np.max(d))
