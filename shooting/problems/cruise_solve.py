"""The exact periodic and damped cruise TPBVPs solved by multiple shooting from their seeds.

Cases (``CASES``):

* ``periodic-P1`` ... ``periodic-P4``: exactly periodic h, V, gamma and costates with the
  range-mean Mach number held at the seed's value (MODEL.md item 5); P1 constant speed of
  sound and mass, P2 a(h), P3 varying mass (m not periodic, lam_m(r_f) = 0), P4 also r_f free
  (transversality H~ = J~ + nu M_bar).  Constant mass: phase condition gamma(0) = 0 and the
  lam_gamma periodicity equation dropped (H~ is conserved).  Varying mass: the phase is free by
  default (m(0) = m0 breaks the shift symmetry) or fixed by gamma(0) = 0 (``phase="gamma0"``).
* ``damped-P5``: initial state of the P5 seed; at r_f the K.E./P.E. ratio equal to its initial
  value, h and gamma as the damped profile (Eq. 42) gives them, m free (lam_m(r_f) = 0).

Each solve: the seed (parameterized trajectory, repaired to exact periodicity by the end of
the burn r_d for the periodic cases; least-squares costates), the engine
(:func:`shooting.engine.solve_bvp`, switching points as unknowns), then an independent
DOP853 integration of the converged initial state that gives the histories and the
necessary-condition checks: dH/dalpha = 0, the switching function's sign against the
throttle, H~ constant, closure of the period.  A converged extremal whose switching function
has the wrong sign is reported as such (status 1), not as an optimum.
"""
from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import OptimizeResult, brentq

from ..engine import solve_bvp
from ..errors import InputError
from ..models.config import DEFAULT, ModelConfig
from ..models.steady import optimal_altitude, steady_cruise_mass_varying
from ..models.vehicle import heating_rate_W_cm2, load_factor
from .cases import case_config
from .cruise_seed import (SeedTrajectory, augmented_seed_states, costate_seed, fly_profile, harmonic_profile,
                          rotate_to_burn, specific_energy)
from .cruise_relaxed import discover_arcs
from .cruise_tpbvp import CruiseOCP, R_REF_M, arc_nodes
from .paper import TABLE5

__all__ = ["CruiseCase", "CASES", "CruiseResult", "MESSAGES", "prepare_seed", "solve_case", "polish", "ROUTES",
           "solve_free_range", "continuation_free_range", "range_transversality",
           "compare_with_parameterized",
           "periodic_bc", "damped_bc", "fd_bc_jac", "integrate_solution", "SEED_KEYS"]

SEED_KEYS = ("h_a_m", "h_b_m", "h_c_m", "r_f_m", "M0", "r_u_m", "r_d_m", "eta")


@dataclass(frozen=True)
class CruiseCase:
    """One exact-TPBVP case."""

    name: str
    seed_case: str  #: the parameterization it is seeded from (Table 3)
    kind: str  #: "periodic" or "damped"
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

#: tolerance of the re-solves under the tabulated 1976 standard: its kinks make the shooting
#: Jacobian only piecewise exact and Newton converges linearly there; the residual's noise floor
#: is set by the integrator tolerance below (1e-8), so the defects are asked to 1e-7 (J to ~1e-7)
US1976_TOL = 1e-7
#: integrator options of those re-solves: every kink crossing costs rejected steps (only in the
#: segments crossing it), so the local error tolerance is relaxed to 1e-8 and no nodes are inserted
US1976_OPTIONS = dict(rtol=1e-8, atol=1e-10, refine=False)

#: default phase condition of each periodic case (see :data:`PHASES`)
DEFAULT_PHASE = {"periodic-P1": "gamma0", "periodic-P2": "switch", "periodic-P3": "free", "periodic-P4": "free"}

#: status -> message (what happened, what to try)
MESSAGES = {
    0: "Converged to an extremal that satisfies the necessary conditions checked (dH/dalpha = 0, "
       "switching-function signs, H constant, closure).",
    1: "Converged to an extremal of the WRONG arc structure: the switching function has the wrong "
       "sign on part of an arc, so this is not an optimum. Try: more burn arcs (throttle arcs), "
       "or the relaxed-throttle continuation to discover the arc structure.",
    2: "The multiple-shooting solve did not converge (engine: {detail}). Try: a perturbed or "
       "repaired seed, more nodes, or continuation from an easier case.",
    3: "Converged, but a necessary-condition check failed ({detail}). Try: a tighter integrator "
       "tolerance or more nodes.",
    4: "Degenerate problem: an engine-off glide meets the end conditions, so the minimum fuel is zero "
       "(every such glide is optimal; MODEL.md item 3). J = 0 is bought entirely by the energy drawn "
       "down over the period: compare the energy-corrected fuel per range with steady cruise.",
    5: "Converged to a free-r_f extremal that is a MAXIMUM of J over r_f (the transversality condition "
       "holds at every stationary point), not an optimum; the continuation in r_f toward lower J did not "
       "reach a minimum ({detail}). Try: the fixed-r_f problem, or a wider r_f range.",
}


class CruiseResult(OptimizeResult):
    """Result of :func:`solve_case` (an ``OptimizeResult``; see :meth:`summary` for the keys)."""

    def summary(self) -> dict:
        """The JSON-able summary used by ``shooting solve --json`` (``restart`` holds what
        :func:`polish` needs to re-converge the solution directly)."""
        keys = ["case", "status", "success", "message", "optimal", "J_kg_m", "J_us1976_kg_m",
                "seed_J_kg_m", "seed_J_us1976_kg_m", "seed_periodicity_defect", "energy_corrected_J_kg_m",
                "savings_pct", "savings_vs_seed_pct", "J_ss_kg_m", "steady", "periodicity_defect",
                "engine_residual", "iterations", "nfev", "solve_time_s", "us1976_solve_time_s",
                "r_f_m", "r_u_m", "r_d_m", "switches_m", "mean_mach", "nu", "energy", "checks", "route",
                "continuation", "range_continuation", "r_f_second_order", "phase", "arc_discovery",
                "energy_corrected_savings_pct", "seed_energy_corrected_savings_pct",
                "glide_alpha_law_deg", "parameterized",
                "seed", "paper", "atmosphere", "us1976", "histories_max", "model"]
        out = {k: self[k] for k in keys if k in self}
        if "y0" in self and self.get("ocp") is not None:
            o = self["ocp"]
            out["restart"] = dict(y0=np.asarray(self["y0"]).tolist(), p=np.asarray(self["p"]).tolist(),
                                  throttle=list(o.throttle), mean_mach=o.mean_mach, r_f_m=o.r_f_m,
                                  phase=self.get("phase"))
        return out


# ------------------------------------------------------------------------------------------
# boundary conditions
# ------------------------------------------------------------------------------------------
#: phase conditions of the periodic problems: the crest at r = 0 (gamma(0) = 0, the paper's
#: profiles), the burn starting at r = 0 (Delta(0) = 0; a burn may then cross the crest), or none
#: (varying mass only)
PHASES = ("gamma0", "switch", "free")


def periodic_bc(ocp: CruiseOCP, phase: str = "gamma0"):
    """Boundary conditions of the periodic problem, ``bc(ya, yb, p, ys)`` -> (n + k,).

    h, V, gamma periodic; lam_h, lam_V periodic; lam_gamma periodic unless ``phase="gamma0"``
    (then gamma(0) = 0, or with ``phase="switch"`` Delta(0) = 0, replaces it: with constant mass
    this is the phase condition and the dropped equation is implied by the conserved H~); varying mass: m(0) = m0, lam_m(1) = 0;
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


def ke_pe_ratio(h, V, cfg: ModelConfig):
    """K.E./P.E. = (V^2/2) / (g0 R0 h / (R0 + h)) (MODEL.md; mass cancels)."""
    return 0.5 * V * V / (cfg.g0_m_s2 * cfg.R0_m * h / (cfg.R0_m + h))


def damped_bc(ocp: CruiseOCP, x0, h_f, gamma_f):
    """Boundary conditions of the damped problem: x(0) = x0 (SI, (nx,)), h(1) = h_f,
    gamma(1) = gamma_f, K.E./P.E.(1) = K.E./P.E.(0), lam_m(1) = 0, z_J(0) = z_M(0) = 0,
    Delta = 0 at the switching points."""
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


def fd_bc_jac(bc, step: float = 1e-7):
    """Central-difference ``bc_jac(ya, yb, p, ys)`` -> dya (r, n), dyb (r, n), dp (r, k),
    dys (r, n, n_switch), in the engine's multi-arc convention."""

    def jac(ya, yb, p, ys):
        n, k, ns = ya.size, p.size, ys.shape[1]
        w0 = np.concatenate([ya, yb, p, ys.T.ravel()])

        def split(w):
            return w[:n], w[n:2 * n], w[2 * n:2 * n + k], w[2 * n + k:].reshape(ns, n).T

        cols = []
        for j in range(w0.size):
            d = step * max(1.0, abs(w0[j]))
            wp, wm = w0.copy(), w0.copy()
            wp[j] += d
            wm[j] -= d
            cols.append((bc(*split(wp)) - bc(*split(wm))) / (2.0 * d))
        D = np.array(cols).T
        r = D.shape[0]
        return (D[:, :n], D[:, n:2 * n], D[:, 2 * n:2 * n + k],
                D[:, 2 * n + k:].reshape(r, ns, n).transpose(0, 2, 1))

    return jac


# ------------------------------------------------------------------------------------------
# seeds
# ------------------------------------------------------------------------------------------
def seed_params(case: CruiseCase) -> dict:
    """The published Table 5 set of the case's parameterization (only the profile keys)."""
    ref = TABLE5[case.seed_case]
    return {k: ref[k] for k in SEED_KEYS if k in ref}


def repair_periodic(params: dict, cfg: ModelConfig, mass_varying: bool, mass0_kg: float,
                    per_arc: int = 300):
    """Adjust r_d (end of the burn) until V(r_f) = V(0) along the profile (brentq).

    Returns
    -------
    params : dict   the repaired set
    seed : SeedTrajectory
    defect_before : float   |M(r_f) - M(0)| of the unrepaired set
    """
    base = fly_profile(params, cfg, mass_varying, mass0_kg, per_arc)

    def g(r_d):
        s = fly_profile(dict(params, r_d_m=r_d), cfg, mass_varying, mass0_kg, per_arc=2)
        return (s.V[-1] - s.V[0]) / s.V[0]

    rd = params["r_d_m"]
    lo, hi = rd - 60e3, min(rd + 120e3, params["r_f_m"] - 1e3)
    glo, ghi = g(lo), g(hi)
    if not glo * ghi < 0:
        raise InputError("seed", f"cannot repair periodicity by r_d in [{lo:.0f}, {hi:.0f}] m",
                         "a parameter set within ~0.3 in Mach of periodic")
    rd_new = brentq(g, lo, hi, xtol=1e-6, rtol=1e-13)
    fixed = dict(params, r_d_m=rd_new)
    return fixed, fly_profile(fixed, cfg, mass_varying, mass0_kg, per_arc), abs(base.mach[-1] - base.mach[0])


def _ocp_for(case: CruiseCase, cfg: ModelConfig, seed: SeedTrajectory, mass0_kg: float,
             throttle=(0.0, 1.0, 0.0)) -> CruiseOCP:
    return CruiseOCP(cfg=cfg, mass_varying=case.mass_varying, mass0_kg=mass0_kg, r_f_m=seed.r_f,
                     free_range=case.free_range, throttle=tuple(throttle),
                     mean_mach=seed.mean_mach if case.kind == "periodic" else None)


def _initial_p(ocp: CruiseOCP, seed: SeedTrajectory):
    p = list(seed.switches / seed.r_f)
    if ocp.i_nu is not None:
        p.append(0.0)
    if ocp.free_range:
        p.append(seed.r_f / R_REF_M)
    return np.array(p)


def guess_from_seed(ocp: CruiseOCP, seed: SeedTrajectory, p, nodes_per_arc: int = 10,
                    terminal: str = "periodic"):
    """Nodes (tau), node states (n, m), parameters and the costate-fit report of a seed."""
    lam0, nu, lam, info = costate_seed(ocp, seed, p, terminal=terminal)
    p = np.array(p, float)
    if ocp.i_nu is not None:
        p[ocp.i_nu] = nu
    tau = seed.r / seed.r_f
    Y = augmented_seed_states(ocp, seed, lam)
    picks = []
    for j in range(ocp.n_switch + 1):
        idx = np.flatnonzero(seed.arc == j)
        picks.append(idx[np.unique(np.linspace(0, idx.size - 1, nodes_per_arc + 1).round().astype(int))])
    picks = np.concatenate(picks)
    _, first = np.unique(tau[picks], return_index=True)  # arc ends coincide with the next arc's start
    cols = picks[first]
    return tau[cols], Y[:, cols], p, info


# ------------------------------------------------------------------------------------------
# independent integration and checks
# ------------------------------------------------------------------------------------------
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


def _defect(ocp: CruiseOCP, y0, y_end, kind: str, ends=None):
    """Relative periodicity defect max(|dh|/h, |dV|/V, |dgamma|/1 rad... scaled) (periodic), or
    the largest relative terminal residual (damped: h(r_f), gamma(r_f), K.E./P.E.(r_f))."""
    sc = ocp.scales
    if kind == "damped":
        h_f, gamma_f, ratio0 = ends
        h, V = y_end[0] * sc.h_m, y_end[1] * sc.V_m_s
        g = y_end[2] * sc.gamma_rad
        return float(max(abs(h / h_f - 1.0), abs(g - gamma_f), abs(ke_pe_ratio(h, V, ocp.cfg) / ratio0 - 1.0)))
    d = np.abs(y_end[:3] - y0[:3]) / np.maximum(np.abs(y0[:3]), 1.0)
    return float(np.max(d))


# ------------------------------------------------------------------------------------------
# the solve
# ------------------------------------------------------------------------------------------
def prepare_seed(case: CruiseCase, cfg: ModelConfig, params: dict | None = None, mass0_kg: float | None = None,
                 repair: bool = True):
    """Seed trajectory of a case in the TPBVP's model ``cfg``.

    Returns ``(params, seed, defect_before)``; periodic cases are repaired to exact periodicity
    (r_d adjusted) unless ``repair=False``.
    """
    params = dict(seed_params(case) if params is None else params)
    m0 = cfg.vehicle.mass0_kg if mass0_kg is None else mass0_kg
    if case.kind == "periodic" and repair:
        return repair_periodic(params, cfg, case.mass_varying, m0)
    seed = fly_profile(params, cfg, case.mass_varying, m0)
    return params, seed, abs(seed.mach[-1] - seed.mach[0])


def _damped_ends(params, seed: SeedTrajectory, cfg):
    r_f = params["r_f_m"]
    h_f, dh_f, _ = harmonic_profile(r_f, params["h_a_m"], params["h_b_m"], params["h_c_m"], r_f, params.get("eta", 0.0))
    gamma_f = float(np.arctan(dh_f / (1.0 + h_f / cfg.R0_m)))
    x0 = (seed.h[0], seed.V[0], seed.gamma[0], seed.m[0])
    return x0, float(h_f), gamma_f


def _engine_solve(ocp, bc, x, y, p, tol, max_iter, sinks, name, verbose, **options):
    return solve_bvp(ocp.fun, bc, x, y, p, switches=list(range(ocp.n_switch)), bc_jac=fd_bc_jac(bc), tol=tol,
                     bc_tol=tol, max_iter=max_iter, sinks=sinks, verbose=verbose, state_names=ocp.state_names,
                     x_name="tau (r / r_f)", name=name, model=ocp.cfg.as_dict(),
                     problem_info={"case": name, "throttle_arcs": list(ocp.throttle)}, **options)


def _J_of(ocp: CruiseOCP, res) -> float:
    """J (kg/m) of an engine result of ``ocp``: the cost accumulator z_J at tau = 1."""
    return float(res.y[ocp.iJ, -1] * ocp.scales.J_kg_m)


def _paper_refs(case: CruiseCase) -> dict:
    """The paper's J_p, J_ss and savings of the case's parameterization (references)."""
    return {k: TABLE5[case.seed_case][k] for k in ("J_p_kg_m", "J_ss_kg_m", "savings_pct")}


def _range_mean_mach(tr) -> float:
    """Range-mean Mach number of a parameterized trajectory (``Trajectory``: r_m, mach)."""
    return float(np.trapezoid(tr.mach, tr.r_m) / (tr.r_m[-1] - tr.r_m[0]))


def resampled_guess(res, ns: int, per_arc: int = 12):
    """Nodes and node states for the next solve of a continuation, from an engine result.

    ``per_arc`` nodes evenly spaced in each arc (switching points excluded: the engine places
    them from ``p``), states from the result's dense output, so that the nodes the engine
    inserted for one step do not accumulate along the path.
    """
    x = arc_nodes(res.p[:ns], per_arc)
    return x, np.asarray(res.sol(x), float)


def _strip_switch_nodes(x, y, p, ns):
    sw = p[:ns]
    keep = np.ones(x.size, bool)
    for s in sw:
        keep &= np.abs(x - s) > 1e-12
    keep[0] = keep[-1] = True
    return x[keep], y[:, keep]


#: how each case is reached: from its own seed, or by continuation from the solution of another
#: case (the route of MODEL.md / issue 6: constant to variable speed of sound, constant to varying
#: mass, fixed to free r_f), then in the mean Mach number down to the seed's energy level
ROUTES = {"periodic-P1": "seed", "periodic-P2": "periodic-P1", "periodic-P3": "periodic-P2",
          "periodic-P4": "periodic-P3", "damped-P5": "glide"}


def _case_setup(name, base, params, free_range, seed_cache):
    if name not in CASES:
        raise InputError("case", f"unknown case {name!r}", " | ".join(CASES))
    case = CASES[name]
    if free_range is not None:
        case = dataclasses.replace(case, free_range=bool(free_range))
    cfg = case_config(case.seed_case, base).replace(atmosphere="smooth")
    key = (case.name, cfg, None if params is None else tuple(sorted(params.items())))
    t0 = time.perf_counter()
    if seed_cache is not None and key in seed_cache:
        sp, seed, defect0 = seed_cache[key]
    else:
        sp, seed, defect0 = prepare_seed(case, cfg, params, cfg.vehicle.mass0_kg)
        if seed_cache is not None:
            seed_cache[key] = (sp, seed, defect0)
    return case, cfg, sp, seed, defect0, time.perf_counter() - t0


def rotate_to_switch(ocp: CruiseOCP, y0, p, n_nodes: int = 40):
    """A converged (coast, burn, coast) constant-mass periodic solution re-phased so that r = 0
    is the start of the burn: the (burn, coast) problem with ``phase="switch"``.

    Returns ``(ocp_switch, x, y, p)`` (nodes from an integration of the solution).
    """
    tr = integrate_solution(ocp, y0, p, per_arc=n_nodes)
    tau, Y, arc = tr["tau"], tr["Y"], tr["arc"]
    tu, td = ocp.switches(p)
    parts = [(arc == 1, -tu), (arc == 2, -tu), (arc == 0, 1.0 - tu)]
    t = np.concatenate([tau[c] + sh for c, sh in parts])
    Yr = np.concatenate([Y[:, c] for c, _ in parts], axis=1)
    t, first = np.unique(np.round(t, 13), return_index=True)
    Yr = Yr[:, first]
    for i in (ocp.iJ, ocp.iM):  # the accumulators restart at the new origin
        total = tr["y_end"][i]
        Yr[i] = np.mod(Yr[i] - Yr[i, 0], total)
        Yr[i, -1] = total
    o = dataclasses.replace(ocp, throttle=(1.0, 0.0))
    ps = np.concatenate([[td - tu], p[ocp.n_switch:]])
    x, y = _strip_switch_nodes(t, Yr, ps, 1)
    return o, x, y, ps


def _adapt(prev: "CruiseResult", ocp_new: CruiseOCP):
    """Initial guess for ``ocp_new`` (same arcs) from a converged solution of another case."""
    o, x, y, p = prev["ocp"], prev.engine.x, prev.engine.y, prev["p"]
    x, y = _strip_switch_nodes(x, y, p, o.n_switch)
    if ocp_new.mass_varying and not o.mass_varying:
        sc = o.scales
        m = (o.mass0_kg - o.r_f(p) * sc.J_kg_m * y[o.iJ]) / sc.mass_kg
        y = np.concatenate([y[:3], m[None], y[3:6], np.zeros((1, y.shape[1])), y[6:]], axis=0)
    pn = list(p[:o.n_switch])
    if ocp_new.i_nu is not None:
        pn.append(o.nu(p))
    if ocp_new.free_range:
        pn.append(o.r_f(p) / R_REF_M)
    return x, y, np.array(pn)


def _mean_mach_along(prev: "CruiseResult", cfg: ModelConfig) -> float:
    """Range-mean Mach number of a solution's (h, V) history under another model ``cfg``."""
    from ..models.dynamics import air

    h = prev["histories"]
    M = h["V_m_s"] / air(h["h_m"], cfg)[1]
    tot = 0.0
    for j in np.unique(h["arc"]):
        sel = h["arc"] == j
        tot += np.trapezoid(M[sel], h["tau"][sel])
    return float(tot)


def continuation_mean_mach(ocp: CruiseOCP, phase: str, x, y, p, target: float, tol: float, max_iter: int,
                           step: float = 0.2, min_step: float = 0.005, verbose: int = 0, log=None):
    """Solve at mean Mach ``ocp.mean_mach``, then step it to ``target`` (halving on failure).

    Returns ``(ocp, engine result, steps)``; ``steps`` lists (M_bar, success, iterations).
    """
    steps = []
    res = _engine_solve(ocp, periodic_bc(ocp, phase), x, y, p, tol, max_iter, None, "continuation", verbose)
    steps.append((ocp.mean_mach, bool(res.success), int(res.niter)))
    if not res.success:
        return ocp, res, steps
    M = ocp.mean_mach
    h = np.sign(target - M) * step
    while abs(target - M) > 1e-13:
        Mn = M + h if abs(target - M) > abs(h) else target
        o = dataclasses.replace(ocp, mean_mach=float(Mn))
        xx, yy = resampled_guess(res, o.n_switch)
        # a continuation step converges in ~5 iterations or the step is too long: fail fast and halve it
        r = _engine_solve(o, periodic_bc(o, phase), xx, yy, res.p, tol, min(max_iter, 15), None, "continuation",
                          verbose)
        steps.append((float(Mn), bool(r.success), int(r.niter)))
        if log:
            log(f"continuation: mean Mach {Mn:.4f}: {'ok' if r.success else 'failed'} ({r.niter} iterations)")
        if r.success:
            M, ocp, res = Mn, o, r
            h *= 1.5 if r.niter <= 5 else 1.0
        else:
            h /= 2.0
            if abs(h) < min_step:
                return o, r, steps
    return ocp, res, steps


def range_transversality(ocp: CruiseOCP, y0, y_end, p) -> float:
    """R = H~(0) - J~ - nu M_bar, the derivative dJ~/d(ln r_f) of a fixed-r_f periodic extremal.

    With x~' = r_f f and the mean Mach number held, dJ~/dr_f = int lam~^T f dtau
    = (H~ - J~ - nu M_bar) / r_f (H~ is constant); R = 0 is the transversality condition of
    the free-r_f problem.  R < 0: a longer period lowers J.
    """
    H0 = ocp.hamiltonian_value(np.asarray(y0, float)[:, None], ocp.throttle[0], p)[0]
    return float(H0 - y_end[ocp.iJ] - ocp.nu(p) * ocp.mean_mach)


#: bounds of the r_f continuation toward the free-r_f optimum, relative to the seed's r_f
RANGE_BOUNDS = (0.4, 2.5)


def continuation_free_range(prev: "CruiseResult", tol: float = 1e-10, max_iter: int = 30, factor: float = 1.1,
                            bounds=RANGE_BOUNDS, verbose: int = 0, log=None, sinks=None):
    """From a converged fixed-r_f periodic solution to the free-r_f one.

    r_f is stepped by ``factor`` in the direction that lowers J (the sign of
    :func:`range_transversality`), each step a fixed-r_f solve, until R changes sign; the
    free-r_f problem (transversality H~ = J~ + nu M_bar) is then solved from the bracketing
    solution at the secant estimate of r_f.  If R keeps its sign up to ``bounds`` (times the
    starting r_f), J has no interior minimum in r_f there and no free-r_f optimum is returned.
    Every solve of the path (fixed-r_f steps, the free-r_f solve) is streamed to ``sinks``.

    Returns
    -------
    ocp : CruiseOCP   (free_range=True on success)
    res : engine result or None
    steps : list of dict   r_f_m, success, iterations, J_kg_m, transversality
    message : str
    """
    o, phase = prev["ocp"], prev["phase"]
    x, y = _strip_switch_nodes(prev.engine.x, prev.engine.y, prev["p"], o.n_switch)
    p = np.asarray(prev["p"], float)
    r_f0 = o.r_f(p)
    R = range_transversality(o, y[:, 0], prev.engine.y[:, -1], p)
    steps = [dict(r_f_m=r_f0, success=True, iterations=0, J_kg_m=float(prev["J_kg_m"]), transversality=R)]
    direction = 1.0 if R < 0 else -1.0
    lo, hi = bounds[0] * r_f0, bounds[1] * r_f0
    last = (o, x, y, p, R)
    last_res = prev.engine
    lstep = np.log(factor)
    while True:
        r_f = float(np.clip(o.r_f_m * np.exp(direction * lstep), lo, hi))
        if r_f == o.r_f_m:
            return o, None, steps, (f"dJ/dr_f of the fixed-r_f extremal keeps its sign from r_f = {r_f0:.0f} m "
                                    f"to the bound {r_f:.0f} m ({bounds} x r_f): no interior minimum in r_f there "
                                    f"(J {steps[0]['J_kg_m']:.7f} -> {steps[-1]['J_kg_m']:.7f} kg/m)")
        on = dataclasses.replace(o, r_f_m=r_f)
        r = _engine_solve(on, periodic_bc(on, phase), x, y, p, tol, min(max_iter, 15), sinks,
                          f"{prev['case']} (r_f continuation, {r_f:.0f} m)", verbose)
        if not r.success or r.niter > 20:  # failed, or only by the engine's fallback: halve the step
            steps.append(dict(r_f_m=r_f, success=bool(r.success), iterations=int(r.niter)))
            lstep /= 2.0
            if lstep < np.log(1.005):
                J_last = [st["J_kg_m"] for st in steps if "J_kg_m" in st][-1]
                from .cruise_relaxed import probe_structure

                # the relaxed problem has no switching point to pin the phase on
                probe = probe_structure(o, last_res, lambda oo: periodic_bc(oo, "gamma0" if phase == "switch"
                                                                             else phase))
                steps.append(dict(r_f_m=o.r_f_m, probe=probe))
                return o, None, steps, (f"the continuation in r_f stalled at r_f = {o.r_f_m:.0f} m "
                                        f"(J {J_last:.7f} kg/m, still decreasing toward "
                                        f"{'longer' if direction > 0 else 'shorter'} periods): steps of 0.5 % "
                                        f"in r_f no longer converge directly (last: {r.niter} iterations); "
                                        + probe["message"])
            continue
        if r.niter <= 6:
            lstep = min(1.5 * lstep, np.log(1.25))
        elif r.niter > 10:
            lstep /= 1.5
        Rn = range_transversality(on, r.y[:, 0], r.y[:, -1], r.p)
        steps.append(dict(r_f_m=float(r_f), success=True, iterations=int(r.niter),
                          J_kg_m=_J_of(on, r), transversality=Rn))
        if log:
            log(f"range continuation: r_f {r_f:.0f} m, dJ~/dln r_f {Rn:+.3e} ({r.niter} iterations)")
        x, y = resampled_guess(r, on.n_switch)
        o, p, last_res = on, np.asarray(r.p, float), r
        if np.sign(Rn) != np.sign(last[4]):
            break
        last = (o, x, y, p, Rn)
    # secant estimate of the zero of R in ln r_f, then the free-r_f problem from the nearer solution
    (o1, x1, y1, p1, R1), R2 = last, Rn
    l1, l2 = np.log(o1.r_f_m), np.log(o.r_f_m)
    r_est = float(np.exp(l2 - R2 * (l2 - l1) / (R2 - R1)))
    if abs(R1) < abs(R2):
        o, x, y, p = o1, x1, y1, p1
    of = dataclasses.replace(o, free_range=True, r_f_m=r_est)
    pf = np.concatenate([p, [r_est / R_REF_M]])
    r = _engine_solve(of, periodic_bc(of, phase), x, y, pf, tol, max_iter, sinks,
                      f"{prev['case']} (free r_f)", verbose)
    steps.append(dict(r_f_m=float(of.r_f(r.p)) if r.success else r_est, success=bool(r.success),
                      iterations=int(r.niter), free=True))
    if not r.success:
        return of, None, steps, f"the free-r_f solve from r_f = {r_est:.0f} m failed: {r.message}"
    return of, r, steps, f"free r_f reached by continuation in r_f ({len(steps) - 2} fixed-r_f steps)"


def continuation_to_range(ocp: CruiseOCP, phase: str, res, target_m: float, tol: float = 1e-10,
                          max_iter: int = 30, max_step: float = 0.05, min_step: float = 0.002):
    """A free-r_f solution ``res`` of ``ocp`` with r_f then held fixed and stepped to ``target_m``
    (steps in ln r_f of at most ``max_step``, halved on failure).

    Returns ``(ocp_fixed, engine result or None, steps)``.
    """
    p = np.asarray(res.p, float)
    rf = float(ocp.r_f(p))
    o = dataclasses.replace(ocp, free_range=False, r_f_m=rf) if ocp.free_range else ocp
    p = p[:-1] if ocp.free_range else p
    x, y = resampled_guess(res, ocp.n_switch)
    steps, last, h = [], None, max_step
    while True:
        gap = np.log(target_m / o.r_f_m)
        if abs(gap) < 1e-12 and last is not None:
            return o, last, steps
        r_new = float(o.r_f_m * np.exp(np.clip(gap, -h, h)))
        on = dataclasses.replace(o, r_f_m=r_new)
        r = _engine_solve(on, periodic_bc(on, phase), x, y, p, tol, min(max_iter, 15), None,
                          f"r_f continuation to {target_m:.0f} m", 0)
        steps.append(dict(r_f_m=r_new, success=bool(r.success), iterations=int(r.niter)))
        if r.success:
            o, last, p = on, r, np.asarray(r.p, float)
            x, y = resampled_guess(r, on.n_switch)
            if abs(np.log(target_m / r_new)) < 1e-12:
                return o, last, steps
        else:
            h /= 2.0
            if h < min_step:
                return o, None, steps


def r_f_second_order(ocp: CruiseOCP, res, phase: str, tol: float = 1e-10, rel: float = 0.03, name: str = "") -> dict:
    """Is a free-r_f extremal a minimum of J over r_f?  The slope R = dJ~/d ln r_f
    (:func:`range_transversality`) of the fixed-r_f extremals at r_f e^{-rel} and r_f e^{+rel}:
    R_minus < 0 < R_plus is a minimum, R_minus > 0 > R_plus a maximum.

    Returns a dict with ``kind`` ("minimum", "maximum" or "inconclusive"), ``R_minus``,
    ``R_plus``, ``J_minus_kg_m``, ``J_plus_kg_m`` and ``sides`` (the two (ocp, engine result)
    pairs, for a continuation from them; not JSON).
    """
    p = np.asarray(res.p, float)
    rf = ocp.r_f(p)
    x, y = resampled_guess(res, ocp.n_switch)
    out, sides = dict(rel=rel, r_f_m=float(rf)), []
    for sgn, key in ((-1, "minus"), (1, "plus")):
        on = dataclasses.replace(ocp, free_range=False, r_f_m=float(rf * np.exp(sgn * rel)))
        r = _engine_solve(on, periodic_bc(on, phase), x, y, p[:-1], tol, 15, None,
                          f"{name} (fixed r_f {on.r_f_m:.0f} m, second-order check)", 0)
        if not r.success:
            out.update(kind="inconclusive", message=f"the fixed-r_f solve at {on.r_f_m:.0f} m failed: {r.message}")
            out["sides"] = sides
            return out
        out[f"R_{key}"] = range_transversality(on, r.y[:, 0], r.y[:, -1], r.p)
        out[f"J_{key}_kg_m"] = _J_of(on, r)
        sides.append((on, r))
    Rm, Rp = out["R_minus"], out["R_plus"]
    out["kind"] = "minimum" if Rm < 0 < Rp else "maximum" if Rm > 0 > Rp else "inconclusive"
    out["sides"] = sides
    return out


def _ensure_minimum_in_range(ocp: CruiseOCP, res, phase: str, name: str, tol: float, max_iter: int, sinks=None,
                             log=None):
    """A free-r_f extremal checked by :func:`r_f_second_order`; at a maximum of J, the continuation
    in r_f (:func:`continuation_free_range`) is run from both sides and the lower minimum taken.

    Returns ``(ocp, res, check)``; ``check`` is JSON-able, with ``kind`` of the returned extremal.
    """
    chk = r_f_second_order(ocp, res, phase, tol, name=name)
    sides = chk.pop("sides")
    if chk["kind"] != "maximum":
        return ocp, res, chk
    if log:
        log(f"{name}: the free-r_f extremal at r_f = {chk['r_f_m']:.0f} m is a maximum of J over r_f; "
            "continuation in r_f from both sides")
    best, tried = None, []
    for on, r in sides:
        prev = CruiseResult(ocp=on, phase=phase, engine=r, p=np.asarray(r.p, float), case=name,
                            J_kg_m=_J_of(on, r))
        o2, r2, steps, msg = continuation_free_range(prev, tol, max_iter, log=log, sinks=sinks)
        tried.append(dict(start_r_f_m=on.r_f_m, message=msg, steps=steps))
        if r2 is not None:
            J2 = _J_of(o2, r2)
            if best is None or J2 < best[2]:
                best = (o2, r2, J2)
    chk["maximum_at"] = dict(r_f_m=chk["r_f_m"], J_kg_m=_J_of(ocp, res))
    chk["continuations"] = tried
    if best is None:
        chk["message"] = "; ".join(t["message"] for t in tried)
        return ocp, res, chk
    o2, r2, _ = best
    chk2 = r_f_second_order(o2, r2, phase, tol, name=name)
    chk2.pop("sides")
    chk.update({k: chk2[k] for k in ("kind", "r_f_m", "R_minus", "R_plus", "J_minus_kg_m", "J_plus_kg_m")
                if k in chk2})
    return o2, r2, chk


def solve_free_range(name: str, base: ModelConfig = DEFAULT, *, prev: "CruiseResult | None" = None,
                     tol: float = 1e-10, max_iter: int = 40, sinks=None, seed_cache=None, solution_cache=None,
                     log=None, verbose: int = 0, **kw) -> CruiseResult:
    """The free-r_f variant of a fixed-r_f periodic case (P1-P3): its fixed-r_f solution
    (``prev``, or :func:`solve_case` with the keywords ``kw``), then :func:`continuation_free_range`.
    Key ``range_continuation`` holds the r_f path; without an interior minimum in r_f the result
    has status 2 and says so.  (No re-solve under the 1976 standard for this variant.)"""
    if prev is None:
        prev = solve_case(name, base, tol=tol, max_iter=max_iter, both_atmospheres=False, seed_cache=seed_cache,
                          solution_cache=solution_cache, log=log, verbose=verbose, **kw)
    if not prev.success:
        return prev
    t0 = time.perf_counter()
    ocp, res, steps, msg = continuation_free_range(prev, tol, max_iter, verbose=verbose, log=log, sinks=sinks)
    out = CruiseResult({k: v for k, v in prev.items() if k not in ("checks", "histories", "y0", "p")})
    out.update(route=f"{prev['route']} + r_f continuation", range_continuation=dict(steps=steps, message=msg),
               solve_time_s=prev["solve_time_s"] + time.perf_counter() - t0)
    if res is None:
        out.update(status=2, success=False, optimal=False, message=MESSAGES[2].format(detail=msg))
        return out
    out.update(ocp=ocp, engine=res, iterations=int(res.niter), nfev=int(res.nfev),
               engine_residual=float(res.residual_norm))
    _finish(out, ocp, periodic_bc(ocp, prev["phase"]), res.y[:, 0], np.asarray(res.p, float), CASES[name])
    return out


def solve_case(name: str, base: ModelConfig = DEFAULT, *, route: str | None = None, params: dict | None = None,
               phase: str | None = None, free_range: bool | None = None, tol: float = 1e-10, max_iter: int = 40,
               nodes_per_arc: int = 10, sinks=None, both_atmospheres: bool = True, seed_cache: dict | None = None,
               solution_cache: dict | None = None, perturb=None, verbose: int = 0, log=None,
               compare: bool = False) -> CruiseResult:
    """Solve one exact case.

    Parameters
    ----------
    name : str
        A key of :data:`CASES`.
    base : ModelConfig
        Model options (the case sets the speed of sound; the TPBVP uses ``atmosphere="smooth"``).
    route : str, optional
        ``"seed"`` (the bang-bang problem from the case's own parameterized seed, in the seed's
        arc structure), ``"relaxed"`` (the arc structure discovered from the seed by the
        relaxed-throttle continuation of :mod:`shooting.problems.cruise_relaxed`, then polished
        as the bang-bang problem; periodic cases, phase "gamma0"; result key ``arc_discovery``)
        or another case's name (continuation from its solution: model change, then the mean
        Mach stepped to this case's seed level).  Default :data:`ROUTES`.
    params : dict, optional
        Seed parameter set (Table 5 keys); default the published set of the parameterization.
    phase : {"gamma0", "switch", "free"}, optional
        Periodic cases: phase condition (default :data:`DEFAULT_PHASE`; continuation routes
        use "switch").
    free_range : bool, optional
        Override the case's r_f (fixed or free).
    tol : float
        Engine tolerance (scaled continuity defects and boundary residuals).
    sinks : telemetry sink(s), optional
        Given to the final solve (and the us1976 re-solve).
    both_atmospheres : bool
        Also re-solve under the tabulated 1976 standard (continuation from the smooth solution).
    seed_cache, solution_cache : dict, optional
        Memos of prepared seeds and of solutions (continuation routes reuse them).
    perturb : callable, optional
        ``perturb(x, y, p) -> (x, y, p)`` applied to the initial guess (robustness tests).
    log : callable, optional
        ``log(text)`` for progress messages.
    compare : bool
        Periodic cases: also solve at the energy level of the parameterized optimum and compare
        (:func:`compare_with_parameterized`; result key ``parameterized``).

    Returns
    -------
    CruiseResult
    """
    if free_range and name in CASES and CASES[name].kind == "damped":
        raise InputError("free_range", "the damped case's r_f is part of its end conditions", "periodic cases")
    if free_range and name in CASES and not CASES[name].free_range:
        return solve_free_range(name, base, route=route, params=params, phase=phase, tol=tol, max_iter=max_iter,
                                nodes_per_arc=nodes_per_arc, sinks=sinks, seed_cache=seed_cache,
                                solution_cache=None, perturb=perturb, verbose=verbose, log=log)
    case, cfg, sp, seed, defect0, t_seed = _case_setup(name, base, params, free_range, seed_cache)
    m0 = cfg.vehicle.mass0_kg
    route = route or ROUTES[name]
    fit, steps = None, []
    t0 = time.perf_counter()
    if route == "glide":
        if case.kind != "damped":
            raise InputError("route", "glide for a periodic case", "seed, relaxed or a case name")
        return _glide_result(name, case, cfg, sp, seed, defect0, t_seed, sinks)
    disc = None
    if route == "relaxed":
        if case.kind != "periodic":
            raise InputError("route", "relaxed for the damped case (its minimum is a zero-fuel glide)", "glide")
        # the crest at r = 0 (also for varying mass, where m(0) = m0 breaks the shift symmetry only
        # weakly and a free phase leaves Newton ill-conditioned)
        phase = phase or "gamma0"
        ocp0 = _ocp_for(case, cfg, seed, m0)
        ocp_fixed = dataclasses.replace(ocp0, free_range=False)
        disc = discover_arcs(ocp_fixed, seed, _initial_p(ocp_fixed, seed), lambda o: periodic_bc(o, phase),
                             log=log, name=name, sinks=sinks)
        if not disc["success"]:
            return _failed_discovery(name, case, cfg, sp, seed, defect0, t_seed, disc, time.perf_counter() - t0)
        ocp = dataclasses.replace(ocp0, throttle=disc["throttle"])
        x, y, p = disc["x"], disc["y"], disc["p"]
        if ocp.free_range:
            p = np.concatenate([p, [seed.r_f / R_REF_M]])
        if perturb is not None:
            x, y, p = perturb(x, y, p)
        bc = periodic_bc(ocp, phase)
        res = _engine_solve(ocp, bc, x, y, p, tol, max_iter, sinks, name, verbose)
    elif route == "seed":
        if case.kind == "periodic":
            phase = phase or DEFAULT_PHASE[name]
            if phase == "switch":
                seed = rotate_to_burn(seed, m0)
            ocp = _ocp_for(case, cfg, seed, m0, (1.0, 0.0) if phase == "switch" else (0.0, 1.0, 0.0))
            bc = periodic_bc(ocp, phase)
            terminal = "periodic"
        else:
            ocp = _ocp_for(case, cfg, seed, m0)
            x0, h_f, gamma_f = _damped_ends(sp, seed, cfg)
            bc = damped_bc(ocp, x0, h_f, gamma_f)
            terminal = "free_mass"
        x, y, p, fit = guess_from_seed(ocp, seed, _initial_p(ocp, seed), nodes_per_arc, terminal)
        if perturb is not None:
            x, y, p = perturb(x, y, p)
        res = _engine_solve(ocp, bc, x, y, p, tol, max_iter, sinks, name, verbose)
    else:
        if case.kind != "periodic":
            raise InputError("route", f"{route!r} for a damped case", "seed")
        if solution_cache is not None and route in solution_cache:
            prev = solution_cache[route]
        else:
            prev = solve_case(route, base, tol=tol, max_iter=max_iter, nodes_per_arc=nodes_per_arc,
                              both_atmospheres=False, seed_cache=seed_cache, solution_cache=solution_cache,
                              verbose=verbose, log=log)
        if not prev.success:
            raise InputError("route", f"the solution of {route} it starts from failed ({prev.message})",
                             "a converged case")
        # 1. the new model at the previous solution's energy level, in its arcs and phase
        M_start = _mean_mach_along(prev, cfg)
        ocp = _ocp_for(case, cfg, seed, m0, prev["ocp"].throttle)
        ocp = dataclasses.replace(ocp, mean_mach=M_start, r_f_m=prev["r_f_m"])
        x, y, p = _adapt(prev, ocp)
        if log:
            log(f"{name}: continuation from {route} (mean Mach {M_start:.4f} -> {seed.mean_mach:.4f})")
        res = _engine_solve(ocp, periodic_bc(ocp, prev["phase"]), x, y, p, tol, max_iter, None, name, verbose)
        steps.append((M_start, bool(res.success), int(res.niter)))
        phase = prev["phase"]
        if res.success:
            # 2. re-phased so that the burn starts at r = 0 (a burn may then grow across the crest)
            if ocp.n_switch == 2 and not ocp.mass_varying:
                ocp, x, y, p = rotate_to_switch(ocp, res.y[:, 0], res.p)
                phase = "switch"
            else:
                x, y = _strip_switch_nodes(res.x, res.y, res.p, ocp.n_switch)
                p = res.p
            # 3. the mean Mach number stepped to the seed's energy level
            ocp, res, more = continuation_mean_mach(ocp, phase, x, y, p, seed.mean_mach, tol, max_iter,
                                                    verbose=verbose, log=log)
            steps += more
        bc = periodic_bc(ocp, phase)
        if res.success and sinks is not None:  # the final solve once more, logged
            xx, yy = _strip_switch_nodes(res.x, res.y, res.p, ocp.n_switch)
            res = _engine_solve(ocp, bc, xx, yy, res.p, tol, max_iter, sinks, name, verbose)
    r_f_check = None
    if res.success and ocp.free_range and case.kind == "periodic":  # a minimum over r_f, not just stationary
        ocp, res, r_f_check = _ensure_minimum_in_range(ocp, res, phase, name, tol, max_iter, sinks, log)
        bc = periodic_bc(ocp, phase)
    t_solve = time.perf_counter() - t0
    out = CruiseResult(case=name, kind=case.kind, ocp=ocp, engine=res, seed_trajectory=seed, seed_fit=fit,
                       seed_params=sp, seed_time_s=t_seed, solve_time_s=t_solve, iterations=int(res.niter),
                       nfev=int(res.nfev), engine_residual=float(res.residual_norm), atmosphere="smooth",
                       model=cfg.as_dict(), phase=phase if case.kind == "periodic" else None, route=route,
                       continuation=[dict(mean_mach=a, success=b, iterations=c) for a, b, c in steps])
    out["seed_J_kg_m"] = seed.J_kg_m
    out["seed_periodicity_defect"] = float(defect0)
    out["paper"] = _paper_refs(case)
    out["seed"] = dict(params=sp, mean_mach=seed.mean_mach, costate_fit=fit, repaired=case.kind == "periodic")
    if disc is not None:
        out["arc_discovery"] = _discovery_summary(disc)
    if not res.success:
        out.update(status=2, success=False, optimal=False, message=MESSAGES[2].format(detail=res.message))
        return out
    p = np.asarray(res.p, float)
    _finish(out, ocp, bc, res.y[:, 0], p, case)
    if r_f_check is not None:
        out["r_f_second_order"] = r_f_check
        if r_f_check["kind"] == "maximum" and out["status"] == 0:
            out.update(status=5, success=False, optimal=False,
                       message=MESSAGES[5].format(detail=r_f_check.get("message", "")))
    if solution_cache is not None and out.success:
        solution_cache[name] = out
    if both_atmospheres:
        _us1976(out, ocp, bc, res, p, case, tol, max_iter, sinks, name, verbose)
    if compare and out.success and case.kind == "periodic":
        out["parameterized"] = compare_with_parameterized(out, base, tol=tol, log=log)
    return out


def _discovery_summary(disc: dict) -> dict:
    """The JSON-able part of :func:`~shooting.problems.cruise_relaxed.discover_arcs`'s result."""
    keys = ("success", "complete", "message", "steps", "structure", "singular_arc", "throttle", "eps_final",
            "delta_scale", "time_s")
    return {k: disc[k] for k in keys if k in disc}


def _failed_discovery(name, case, cfg, sp, seed, defect0, t_seed, disc, t_solve):
    """Result of a relaxed route whose continuation did not converge (status 2, no engine result)."""
    steps = disc.get("steps", [])
    out = CruiseResult(case=name, kind=case.kind, route="relaxed", seed_trajectory=seed, seed_params=sp,
                       seed_time_s=t_seed, solve_time_s=t_solve, iterations=sum(s["iterations"] for s in steps),
                       nfev=0, atmosphere="smooth", model=cfg.as_dict(), seed_J_kg_m=seed.J_kg_m,
                       seed_periodicity_defect=float(defect0), continuation=[],
                       paper=_paper_refs(case),
                       seed=dict(params=sp, mean_mach=seed.mean_mach, repaired=True),
                       arc_discovery=_discovery_summary(disc))
    out.update(status=2, success=False, optimal=False, message=MESSAGES[2].format(detail=disc["message"]))
    return out


def compare_with_parameterized(res: "CruiseResult", base: ModelConfig = DEFAULT, *, mode: str = "fixed_M0",
                               tol: float = 1e-10, max_iter: int = 30, log=None) -> dict:
    """The exact optimum at the energy level of the parameterized optimum (issue 3), side by side.

    The parameterized optimum (``shooting.problems.parameterized.parameterized_optimum``,
    ``mode`` "fixed_M0": M0 held at the paper's value) is evaluated in the 1976 standard; its
    range-mean Mach number M_p is the energy level.  The exact solution is continued in the
    mean Mach number to M_p (smooth atmosphere) and re-solved under the 1976 standard, so
    that both J are in the same model at the same energy level and r_f.  An optimal solution
    cannot lose to a suboptimal one: ``not_worse`` says whether that holds.  Key ``smooth``: the
    same comparison entirely in the smooth atmosphere (the parameterized optimum re-optimized
    there, the exact solution continued to its energy level), available where the re-solve under
    the tabulated standard stalls on its kinks.
    """
    from .parameterized import parameterized_optimum

    case = CASES[res["case"]]
    d = parameterized_optimum(case.seed_case, mode, None if base == DEFAULT else case_config(case.seed_case, base))
    tr = d["trajectory"]
    M_p = _range_mean_mach(tr)
    J_p = float(d["summary"]["J_kg_m"])
    out = dict(mode=mode, source=d["source"], params=d["params"], J_kg_m=J_p, mean_mach=M_p,
               r_f_m=float(d["params"]["r_f_m"]))
    if not res.get("success") or res["kind"] != "periodic":
        return out
    ocp, p = res["ocp"], res["p"]
    x, y = _strip_switch_nodes(res.engine.x, res.engine.y, p, ocp.n_switch)
    if ocp.free_range:  # compare at the parameterized optimum's r_f (held fixed), as well as its energy level
        if log:
            log(f"{res['case']}: r_f fixed and continued to the parameterized optimum's {out['r_f_m']:.0f} m")
        ocp, rr, rsteps = continuation_to_range(ocp, res["phase"], res.engine, out["r_f_m"], tol, max_iter)
        out["range_continuation"] = rsteps
        if rr is None or not rr.success:
            out.update(success=False, message="the continuation to the parameterized optimum's r_f failed")
            return out
        p = np.asarray(rr.p, float)
        x, y = resampled_guess(rr, ocp.n_switch)
    if log:
        log(f"{res['case']}: continuation to the parameterized optimum's mean Mach {M_p:.4f}")
    o, r, steps = continuation_mean_mach(ocp, res["phase"], x, y, p, M_p, tol, max_iter, log=log)
    out["continuation"] = [dict(mean_mach=a, success=b, iterations=c) for a, b, c in steps]
    if not r.success:
        out.update(success=False, message=r.message)
        return out
    out["J_exact_smooth_kg_m"] = _J_of(o, r)
    traj = integrate_solution(o, r.y[:, 0], np.asarray(r.p, float))
    if traj["success"]:
        chk = necessary_conditions(o, histories(o, traj, np.asarray(r.p, float)))
        chk["closure_defect"] = _defect(o, r.y[:, 0], traj["y_end"], "periodic")
        out["checks"] = chk
        out["optimal"] = bool(chk["passed"] and chk["closure_defect"] < 1e-9)
    out["smooth"] = _compare_in_smooth_model(case, base, mode, o, r, res["phase"], tol, max_iter, d["params"])
    o76 = dataclasses.replace(o, cfg=o.cfg.replace(atmosphere="us1976"))
    xx, yy = resampled_guess(r, o.n_switch)
    r76 = _engine_solve(o76, periodic_bc(o76, res["phase"]), xx, yy, r.p, max(tol, US1976_TOL), 10, None,
                        res["case"] + " (us1976, parameterized level)", 0, **US1976_OPTIONS)
    out["success"] = bool(r76.success)
    if r76.success:
        J76 = _J_of(o, r76)
        out.update(J_exact_us1976_kg_m=J76, savings_vs_parameterized_pct=100.0 * (1.0 - J76 / J_p),
                   not_worse=bool(J76 <= J_p * (1.0 + 1e-9)), r_f_exact_m=float(o76.r_f(r76.p)))
    else:
        out["message"] = r76.message
    return out


def _compare_in_smooth_model(case, base, mode, o, r, phase, tol, max_iter, params76) -> dict:
    """The parameterized optimum re-optimized in the smooth atmosphere (the TPBVP's model) and the
    exact solution continued to its energy level: both J in one model, at one energy level and r_f.
    ``params76``: the parameterized optimum under the 1976 standard (the retry's start)."""
    from .param_opt import optimize
    from .parameterized import parameterized_optimum, trajectory

    cfg_s = case_config(case.seed_case, base).replace(atmosphere="smooth")
    d = parameterized_optimum(case.seed_case, mode, cfg_s)
    params, opt = d["params"], d["result"]
    if opt is not None and not opt.success:  # from the published set; retry from the US 1976 optimum
        opt = optimize(case.seed_case, params76, cfg_s, fixed=("M0",) if mode == "fixed_M0" else ())
        params = dict(opt.params)
    if opt is not None and not opt.success:
        return dict(success=False, message=f"the parameterized optimization in the smooth atmosphere failed: "
                                           f"{opt.message}")
    tr = trajectory(params, case.seed_case, cfg_s)
    M_s = _range_mean_mach(tr)
    J_s = float(tr.summary["J_kg_m"])
    out = dict(J_parameterized_kg_m=J_s, mean_mach=M_s, params=params)
    x, y = resampled_guess(r, o.n_switch)
    o2, r2, _ = continuation_mean_mach(o, phase, x, y, np.asarray(r.p, float), M_s, tol, max_iter)
    out["success"] = bool(r2.success)
    if r2.success:
        J = _J_of(o2, r2)
        out.update(J_exact_kg_m=J, savings_vs_parameterized_pct=100.0 * (1.0 - J / J_s),
                   not_worse=bool(J <= J_s * (1.0 + 1e-9)))
    else:
        out["message"] = r2.message
    return out


def polish(name: str, restart: dict, base: ModelConfig = DEFAULT, *, tol: float = 1e-10, max_iter: int = 20,
           sinks=None, n_nodes: int = 12, seed_cache: dict | None = None, verbose: int = 0) -> CruiseResult:
    """Re-converge a periodic case from a stored solution (``CruiseResult.summary()["restart"]``).

    The initial state ``y0`` and parameters ``p`` are integrated forward to give the nodes; the
    engine then converges in a few iterations.  The result is checked like :func:`solve_case`'s.
    """
    case, cfg, sp, seed, defect0, t_seed = _case_setup(name, base, None, None, seed_cache)
    if case.kind != "periodic":
        raise InputError("case", f"{name!r} is not periodic", "periodic-P1 ... periodic-P4")
    ocp = _ocp_for(case, cfg, seed, cfg.vehicle.mass0_kg, tuple(restart["throttle"]))
    ocp = dataclasses.replace(ocp, mean_mach=restart["mean_mach"], r_f_m=restart["r_f_m"])
    y0, p = np.asarray(restart["y0"], float), np.asarray(restart["p"], float)
    tr = integrate_solution(ocp, y0, p, per_arc=n_nodes)
    x, idx = np.unique(np.round(tr["tau"], 13), return_index=True)
    x, y = _strip_switch_nodes(x, tr["Y"][:, idx], p, ocp.n_switch)
    bc = periodic_bc(ocp, restart["phase"])
    t0 = time.perf_counter()
    res = _engine_solve(ocp, bc, x, y, p, tol, max_iter, sinks, name, verbose)
    out = CruiseResult(case=name, kind=case.kind, ocp=ocp, engine=res, seed_trajectory=seed, seed_params=sp,
                       seed_time_s=t_seed, solve_time_s=time.perf_counter() - t0, iterations=int(res.niter),
                       nfev=int(res.nfev), engine_residual=float(res.residual_norm), atmosphere="smooth",
                       model=cfg.as_dict(), phase=restart["phase"], route="restart", continuation=[],
                       seed_J_kg_m=seed.J_kg_m, seed_periodicity_defect=float(defect0),
                       paper=_paper_refs(case),
                       seed=dict(params=sp, mean_mach=seed.mean_mach, repaired=True))
    if not res.success:
        out.update(status=2, success=False, optimal=False, message=MESSAGES[2].format(detail=res.message))
        return out
    _finish(out, ocp, bc, res.y[:, 0], np.asarray(res.p, float), case)
    return out


def _seed_energy(seed: SeedTrajectory, cfg: ModelConfig):
    """Energy change of a seed trajectory and its energy-corrected fuel per range."""
    e0 = float(specific_energy(seed.h[0], seed.V[0], cfg))
    ef = float(specific_energy(seed.h[-1], seed.V[-1], cfg))
    eq = float(np.mean(seed.m) * (e0 - ef) / (cfg.g0_m_s2 * cfg.isp_s * np.mean(seed.V)))
    return dict(e0_J_kg=e0, ef_J_kg=ef, delta_e_J_kg=e0 - ef, fuel_equivalent_kg=eq,
                energy_corrected_J_kg_m=seed.J_kg_m + eq / seed.r_f, relative_change=(ef - e0) / e0)


def _glide_result(name, case, cfg, sp, seed, defect0, t_seed, sinks):
    """damped-P5: the zero-fuel glide that meets the end conditions (see cruise_damped)."""
    from .cruise_damped import solve_glide

    x0, h_f, gamma_f = _damped_ends(sp, seed, cfg)
    ratio0 = ke_pe_ratio(x0[0], x0[1], cfg)
    t0 = time.perf_counter()
    g = solve_glide(cfg, x0, h_f, gamma_f, ratio0, sp["r_f_m"], seed=seed, sinks=sinks)
    out = CruiseResult(case=name, kind=case.kind, route="glide", seed_trajectory=seed, seed_params=sp,
                       seed_time_s=t_seed, solve_time_s=time.perf_counter() - t0, iterations=g["iterations"],
                       nfev=0, atmosphere="smooth", model=cfg.as_dict(), seed_J_kg_m=seed.J_kg_m,
                       seed_periodicity_defect=float(defect0), continuation=[],
                       paper=_paper_refs(case))
    se = _seed_energy(seed, cfg)
    out["seed"] = dict(params=sp, mean_mach=seed.mean_mach, repaired=False, energy=se,
                       ke_pe_end_over_start=float(ke_pe_ratio(seed.h[-1], seed.V[-1], cfg) / ratio0))
    if not g["success"]:
        out.update(status=2, success=False, optimal=False, message=MESSAGES[2].format(detail=g["message"]))
        return out
    hist = g["histories"]
    mach = float(np.trapezoid(hist["mach"], hist["tau"]))
    steady = dict(mach=mach)
    opt = optimal_altitude(mach, cfg, cfg.vehicle.mass0_kg)
    sc = steady_cruise_mass_varying(opt.h_m, mach, sp["r_f_m"], cfg, cfg.vehicle.mass0_kg)
    steady.update(h_m=opt.h_m, J_ss_kg_m=sc.fuel_per_range_kg_m if sc.feasible else None, range_m=sp["r_f_m"])
    Jss = steady["J_ss_kg_m"]
    Jc = g["energy_corrected_J_kg_m"]
    out.update(status=4, success=True, optimal=True, message=MESSAGES[4], J_kg_m=0.0, energy_corrected_J_kg_m=Jc,
               periodicity_defect=g["terminal_defect"], energy=g["energy"], histories=hist, r_f_m=sp["r_f_m"],
               switches_m=[], r_u_m=None, r_d_m=None, mean_mach=mach, steady=steady, J_ss_kg_m=Jss,
               savings_pct=None if Jss is None else 100.0,
               energy_corrected_savings_pct=None if Jss is None else 100.0 * (1.0 - Jc / Jss),
               seed_energy_corrected_savings_pct=None if Jss is None else
               100.0 * (1.0 - se["energy_corrected_J_kg_m"] / Jss),
               savings_vs_seed_pct=100.0, glide_alpha_law_deg=g["params"],
               checks=dict(terminal_defect=g["terminal_defect"], fuel_nonnegative_bound="J = 0 is the global minimum"),
               histories_max=dict(heating_W_cm2=float(hist["heating_W_cm2"].max()),
                                  load_factor=float(hist["load_factor"].max()),
                                  alpha_deg_range=[float(hist["alpha_deg"].min()), float(hist["alpha_deg"].max())],
                                  h_m_range=[float(hist["h_m"].min()), float(hist["h_m"].max())],
                                  mach_range=[float(hist["mach"].min()), float(hist["mach"].max())]))
    return out


def _finish(out, ocp, bc, y0, p, case):
    traj = integrate_solution(ocp, y0, p)
    if not traj["success"]:
        out.update(status=3, success=False, optimal=False,
                   message=MESSAGES[3].format(detail=f"independent integration failed: {traj['message']}"))
        return
    hist = histories(ocp, traj, p)
    checks = necessary_conditions(ocp, hist)
    y_end = traj["y_end"]
    ends = None
    if case.kind == "damped":
        x0, h_f, gamma_f = _damped_ends(out["seed_params"], out["seed_trajectory"], ocp.cfg)
        ends = (h_f, gamma_f, ke_pe_ratio(x0[0], x0[1], ocp.cfg))
    defect = _defect(ocp, y0, y_end, case.kind, ends)
    checks["closure_defect"] = defect
    sc, cfg = ocp.scales, ocp.cfg
    J = float(y_end[ocp.iJ] * sc.J_kg_m)
    rf = ocp.r_f(p)
    e0 = float(specific_energy(hist["h_m"][0], hist["V_m_s"][0], cfg))
    ef = float(specific_energy(hist["h_m"][-1], hist["V_m_s"][-1], cfg))
    m_mean = float(np.mean(hist["mass_kg"]))
    V_mean = float(np.mean(hist["V_m_s"]))
    fuel_equiv = m_mean * (e0 - ef) / (cfg.g0_m_s2 * cfg.isp_s * V_mean)
    Jc = J + fuel_equiv / rf
    sw = ocp.switches(p) * rf
    steady = _steady(ocp, case, float(np.mean(hist["mach"])), rf)
    out.update(J_kg_m=J, energy_corrected_J_kg_m=Jc, periodicity_defect=defect, checks=checks,
               r_f_m=rf, switches_m=sw.tolist(), r_u_m=float(sw[0]) if sw.size else None,
               r_d_m=float(sw[-1]) if sw.size else None, nu=float(ocp.nu(p)),
               mean_mach=float(np.mean(hist["mach"])) if case.kind == "damped" else ocp.mean_mach,
               energy=dict(e0_J_kg=e0, ef_J_kg=ef, delta_e_J_kg=e0 - ef, fuel_equivalent_kg=fuel_equiv,
                           relative_change=(ef - e0) / e0),
               steady=steady, J_ss_kg_m=steady.get("J_ss_kg_m"), histories=hist,
               histories_max=dict(heating_W_cm2=float(hist["heating_W_cm2"].max()),
                                  load_factor=float(hist["load_factor"].max()),
                                  alpha_deg_range=[float(hist["alpha_deg"].min()), float(hist["alpha_deg"].max())],
                                  h_m_range=[float(hist["h_m"].min()), float(hist["h_m"].max())],
                                  mach_range=[float(hist["mach"].min()), float(hist["mach"].max())]),
               y0=np.array(y0), p=p)
    out["savings_vs_seed_pct"] = 100.0 * (1.0 - J / out["seed_J_kg_m"])
    Jss = steady.get("J_ss_kg_m")
    out["savings_pct"] = None if Jss is None else 100.0 * (1.0 - J / Jss)
    ok_checks = checks["passed"] and defect < 1e-9
    if not checks["switching_sign_ok"]:
        status = 1
    elif not ok_checks:
        status = 3
    else:
        status = 0
    detail = ", ".join(k for k, v in [("dH/dalpha", checks["dH_dalpha_max_deg"] >= 1e-8),
                                      ("H constant", checks["hamiltonian_relative_variation"] >= 1e-7),
                                      ("singular arc", checks["singular_arc"]),
                                      ("closure", defect >= 1e-9)] if v)
    out.update(status=status, success=status == 0, optimal=status == 0,
               message=MESSAGES[status].format(detail=detail))


def _steady(ocp: CruiseOCP, case: CruiseCase, mach: float, r_f: float) -> dict:
    """Steady cruise at the solution's mean Mach, optimal altitude, same model."""
    cfg = ocp.cfg
    opt = optimal_altitude(mach, cfg, ocp.mass0_kg)
    d = dict(mach=mach, h_m=opt.h_m, message=opt.message)
    if case.mass_varying:
        sc = steady_cruise_mass_varying(opt.h_m, mach, r_f, cfg, ocp.mass0_kg)
        d.update(J_ss_kg_m=sc.fuel_per_range_kg_m if sc.feasible else None, range_m=r_f)
    else:
        d.update(J_ss_kg_m=opt.fuel_per_range_kg_m)
    return d


def _us1976(out, ocp, bc_smooth, res, p, case, tol, max_iter, sinks, name, verbose):
    """Re-solve under the tabulated 1976 standard from the smooth solution (continuation)."""
    ocp76 = dataclasses.replace(ocp, cfg=ocp.cfg.replace(atmosphere="us1976"))
    if case.kind == "periodic":
        bc = periodic_bc(ocp76, out["phase"])
    else:
        x0, h_f, gamma_f = _damped_ends(out["seed_params"], out["seed_trajectory"], ocp.cfg)
        bc = damped_bc(ocp76, x0, h_f, gamma_f)
    x, y = resampled_guess(res, ocp.n_switch)  # the smooth solve's refined mesh is not needed
    t0 = time.perf_counter()
    r76 = _engine_solve(ocp76, bc, x, y, p, max(tol, US1976_TOL), min(max_iter, 15), sinks, name + " (us1976)",
                        verbose, **US1976_OPTIONS)
    out["us1976_solve_time_s"] = time.perf_counter() - t0
    seed76 = fly_profile(out["seed_params"], ocp76.cfg, case.mass_varying, ocp.mass0_kg)
    out["seed_J_us1976_kg_m"] = seed76.J_kg_m
    info = dict(success=bool(r76.success), message=r76.message, iterations=int(r76.niter),
                seed_periodicity_defect=float(abs(seed76.mach[-1] - seed76.mach[0])))
    if r76.success:
        p76 = np.asarray(r76.p, float)
        info.update(J_kg_m=_J_of(ocp, r76),
                    switches_m=(ocp76.switches(p76) * ocp76.r_f(p76)).tolist())
        out["J_us1976_kg_m"] = info["J_kg_m"]
    out["us1976"] = info
