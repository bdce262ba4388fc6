"""Trajectory evaluation along a prescribed altitude profile (parameterizations P1-P5).

Given a parameter set (h_a, h_b, h_c, r_f, M0, r_u, r_d, eta), the altitude h(r) and its
derivatives are known in closed form (:mod:`.profiles`), so gamma(r) and gamma'(r) follow
from Eq. (24); Eq. (26) solved for the angle of attack (the inverse dynamics) leaves the
speed V (and the mass m, Eq. 27) as the only states:

    dV/dr = (T cos(alpha) - D - m g sin(gamma)) / (m V cos(gamma)) (1 + h/R0)   (Eq. 25 * a)
    dm/dr = -T (1 + h/R0) / (g0 I_sp V cos(gamma))                               (Eq. 27)

with V(0) = M0 a(h(0)), m(0) = m0.  For the constant-mass cases (P1, P2) the fuel is
integrated as a quadrature but m = m0 in the dynamics.  With ``mach_equation="printed"``
the state is M and dM/dr = (dV/dr)/a (Eq. 25 as printed); by default (``"consistent"``)
M = V/a(h) exactly.  J is Eq. (39), fuel / r_f.

Two discretizations, both vectorized over a batch of parameter sets:

``"rk4"`` (the reference; the paper's)
    Classical RK4 at a fixed step (150 m by default), the grid split exactly at r_u and r_d
    (each of the three throttle pieces divided into equal steps no longer than the step).
    The RK4 recursion is solved for all steps at once by fixed-point (Picard) sweeps over
    the whole grid -- every sweep evaluates the four stages of all steps in one vectorized
    call each and sums the increments -- until it reproduces itself to rounding; its fixed
    point is the sequential RK4 solution (:func:`rk4_sequential`, kept to show it).
``"chebyshev"`` (fast, default)
    Picard iteration on Chebyshev-Gauss-Lobatto collocation: the range is split at r_u,
    r_d, at every crossing of an atmosphere layer boundary (where the 1976 standard has
    kinks) and uniformly, each piece carries ``n_nodes`` nodes, and every sweep integrates
    the right-hand side spectrally on all pieces of all batch members at once.  Each piece
    is analytic, so a few hundred nodes give J to ~1e-12; the dynamics are non-stiff (the
    Lipschitz constant times r_f is ~0.5), so Picard converges in about 15 sweeps.

Members of a batch are frozen individually when converged, so a batch gives exactly the
numbers of one-by-one evaluation.
"""
from __future__ import annotations

import functools
from dataclasses import dataclass, field

import numpy as np
from numpy.polynomial import chebyshev as _cheb

from ..errors import InputError, check_range
from ..models import atmosphere as _atm
from ..models.config import DEFAULT, ModelConfig
from ..models.dynamics import ALPHA_MAX_DEG, ALPHA_MIN_DEG, air, alpha_for_lift, gamma_from_profile
from ..models.vehicle import aero_forces, fuel_flow_per_range, gravity, heating_rate_W_cm2
from ..models.vehicle import cl_alpha_per_deg, lift_coefficient, load_factor, thrust
from .cases import case_config, case_spec
from .paper import TABLE5
from .profiles import harmonic_profile, layer_crossings

__all__ = ["NAMES", "FREE", "STATE_NAMES", "published_params", "as_params", "params_dict",
           "evaluate_batch", "BatchEvaluation", "trajectory", "Trajectory", "rk4_sequential",
           "DEFAULT_STEP_M", "FAST_OPTIONS"]

#: Parameter names (Table 5, SI units); the column order of parameter arrays (B, 8).
NAMES = ("h_a_m", "h_b_m", "h_c_m", "r_f_m", "M0", "r_u_m", "r_d_m", "eta")
_I = {n: i for i, n in enumerate(NAMES)}
#: Design variables of each case (the paper, "Optimization Results"); the others are held.
FREE = {
    "P1": ("h_a_m", "h_b_m", "h_c_m", "M0", "r_u_m", "r_d_m"),
    "P2": ("h_a_m", "h_b_m", "h_c_m", "M0", "r_u_m", "r_d_m"),
    "P3": ("h_a_m", "h_b_m", "h_c_m", "M0", "r_u_m", "r_d_m"),
    "P4": ("h_a_m", "h_b_m", "h_c_m", "r_f_m", "M0", "r_u_m", "r_d_m"),
    "P5": ("h_a_m", "h_b_m", "h_c_m", "r_f_m", "M0", "r_u_m", "r_d_m", "eta"),
}
#: Telemetry state names of a trajectory (rows of ``Trajectory.as_telemetry()["y"]``).
STATE_NAMES = ["h_m", "mach", "gamma_rad", "mass_kg", "alpha_deg", "throttle"]
DEFAULT_STEP_M = 150.0  #: the paper's RK4 step
#: Lowest angle of attack accepted with the engine off (deg).  The model's [-4.9, 40] deg
#: range comes from the thrust fit (Eq. 35 needs alpha > -5); the lift and drag fits
#: (Eqs. 30-34) have no such limit, and the crest of the published P5 profile needs about
#: -11 deg.  Powered nodes keep the model's range.
UNPOWERED_ALPHA_MIN_DEG = -30.0
#: Options of the fast method: nodes per piece, uniform pieces, sweeps, tolerance.
FAST_OPTIONS = dict(n_nodes=14, n_uniform=8, max_sweeps=80, tol=1e-13)

# status codes of an evaluation
OK, NO_TRIM, NOT_CONVERGED, NONFINITE, LOW_MACH = 0, 1, 2, 3, 4
MESSAGES = {
    OK: "ok",
    NO_TRIM: "the profile needs more lift than any angle of attack in [-4.9, 40] deg gives "
             "(or less than the lowest): the vehicle cannot fly it",
    NOT_CONVERGED: "the fixed-point sweeps did not converge (raise max_sweeps, or the "
                   "trajectory is near a failure)",
    NONFINITE: "the speed became zero, negative or non-finite along the profile",
    LOW_MACH: "Mach number below the minimum (6) somewhere along the path",
}


# --------------------------------------------------------------------------- parameters

def published_params(case: str) -> dict:
    """The paper's Table 5 parameter set of ``case`` (eta = 0 for P1-P4)."""
    ref = TABLE5[case_spec(case).name]
    return {n: float(ref.get(n, 0.0)) for n in NAMES}


def as_params(params) -> np.ndarray:
    """Parameter sets as an array (B, 8) in the order of :data:`NAMES`.

    Accepts a dict (one set; missing ``eta`` means 0), a list of dicts, or an array (8,)
    or (B, 8).
    """
    if isinstance(params, dict):
        params = [params]
    if isinstance(params, (list, tuple)) and params and isinstance(params[0], dict):
        rows = []
        for d in params:
            unknown = set(d) - set(NAMES)
            if unknown:
                raise InputError("params", f"unknown names {sorted(unknown)}", ", ".join(NAMES))
            missing = [n for n in NAMES if n not in d and n != "eta"]
            if missing:
                raise InputError("params", f"missing {missing}", ", ".join(NAMES))
            rows.append([float(d.get(n, 0.0)) for n in NAMES])
        params = rows
    P = np.atleast_2d(np.asarray(params, dtype=float))
    if P.ndim != 2 or P.shape[1] != len(NAMES):
        raise InputError("params", f"shape {P.shape}", f"(B, {len(NAMES)}) in the order {', '.join(NAMES)}")
    return P


def params_dict(row) -> dict:
    """One parameter row (8,) as a dict of floats."""
    return {n: float(v) for n, v in zip(NAMES, row)}


def _check(P, cfg):
    check_range("r_f_m", P[:, _I["r_f_m"]], 1e3, 1e8, "m")
    check_range("M0", P[:, _I["M0"]], cfg.vehicle.mach_min, 40.0)
    check_range("eta", P[:, _I["eta"]], -10.0, 10.0)
    ru, rd, rf = P[:, _I["r_u_m"]], P[:, _I["r_d_m"]], P[:, _I["r_f_m"]]
    if np.any(ru < 0) or np.any(rd < ru) or np.any(rf < rd):
        b = int(np.flatnonzero((ru < 0) | (rd < ru) | (rf < rd))[0])
        raise InputError("r_u_m, r_d_m", f"r_u = {ru[b]:g}, r_d = {rd[b]:g}, r_f = {rf[b]:g} m",
                         "0 <= r_u <= r_d <= r_f")


def _profile_of(P):
    """profile(r) for r of shape (B, ...) broadcasting against the batch."""
    def prof(r):
        r = np.asarray(r, float)
        sh = (P.shape[0],) + (1,) * (r.ndim - 1)
        c = lambda n: P[:, _I[n]].reshape(sh)
        return harmonic_profile(r, c("h_a_m"), c("h_b_m"), c("h_c_m"), c("r_f_m"), c("eta"))
    return prof


# --------------------------------------------------------------------------- the right-hand side

@dataclass
class _Nodes:
    """Quantities fixed by the profile at the integration nodes (arrays of one shape)."""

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


def _nodes(prof, r, s, cfg: ModelConfig) -> _Nodes:
    h, dh, d2h = prof(r)
    _atm._check_altitude(h)
    gam, dgam = gamma_from_profile(h, dh, d2h, cfg)
    rho, a, _ = air(h, cfg, check=False)
    k = 1.0 + h / cfg.R0_m
    cg = np.cos(gam)
    c_v2 = cg * (dgam / k - 1.0 / (cfg.R0_m + h))
    vscale = a if cfg.mach_equation == "printed" and cfg.speed_of_sound == "local" else np.ones_like(a)
    s = np.broadcast_to(s, h.shape)
    return _Nodes(r, h, gam, cg, np.sin(gam), k, rho, a, gravity(h, cfg), s, c_v2, vscale)


def _forces(nd: _Nodes, u, fuel, alpha0, m0, mass_varying, cfg):
    """Angle of attack (inverse dynamics, Eq. 26) and forces at the nodes for states (u, fuel).

    Unpowered nodes (s = 0): L = F gives alpha in closed form, alpha = (F/(q S) - C_L0)/C_La
    (Eq. 31), not clipped: the thrust fit's alpha > -5 deg limit does not apply with the
    engine off (the flag ``ok`` is False only where it is below ``UNPOWERED_ALPHA_MIN_DEG``).
    Powered nodes: the safeguarded Newton of :func:`alpha_for_lift` (thrust term included).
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


def _rhs(nd: _Nodes, u, fuel, alpha0, m0, mass_varying, cfg):
    """du/dr, dfuel/dr, alpha, ok, V at the nodes (Eqs. 25, 27)."""
    V, m, M, q, alpha, ok, L, D, T = _forces(nd, u, fuel, alpha0, m0, mass_varying, cfg)
    ar = np.deg2rad(alpha)
    dV = (T * np.cos(ar) - D - m * nd.g * nd.sin_g) / (m * V * nd.cos_g) * nd.k
    dfuel = fuel_flow_per_range(T, V, nd.gamma, nd.h, cfg)
    return dV / nd.vscale, dfuel, alpha, ok, V


# --------------------------------------------------------------------------- the fast method

@functools.lru_cache(maxsize=8)
def _chebyshev(n: int):
    """Chebyshev-Gauss-Lobatto nodes t (n,) ascending on [-1, 1] and the integration matrix
    S (n, n) with sum_j S[i, j] p(t_j) = integral_{-1}^{t_i} p for polynomials of degree < n."""
    t = -np.cos(np.pi * np.arange(n) / (n - 1))
    V = _cheb.chebvander(t, n - 1)
    Vint = np.column_stack([_cheb.chebval(t, _cheb.chebint(np.eye(n)[j], lbnd=-1.0)) for j in range(n)])
    S = np.linalg.solve(V.T, Vint.T).T
    S[0] = 0.0
    return t, S


def _kink_levels(cfg):
    """Geometric altitudes of the atmosphere's layer boundaries."""
    H = _atm.H_BASE_GP_M[1:-1]
    if not cfg.geopotential:
        return H
    r0 = _atm.R0_GEOPOTENTIAL
    return r0 * H / (r0 - H)


def _fast_grid(P, cfg, n_nodes, n_uniform):
    """Pieces (B, npc) split at r_u, r_d, the layer crossings and uniformly; nodes (B, npc, n)."""
    prof = _profile_of(P)
    rf = P[:, _I["r_f_m"]]
    cross, _ = layer_crossings(prof, rf, _kink_levels(cfg))
    uni = rf[:, None] * np.linspace(0.0, 1.0, n_uniform + 1)
    edges = np.sort(np.concatenate([uni, P[:, [_I["r_u_m"], _I["r_d_m"]]], cross], axis=1), axis=1)
    left, right = edges[:, :-1], edges[:, 1:]
    t, S = _chebyshev(n_nodes)
    half = 0.5 * (right - left)
    r = left[..., None] + (t + 1.0) * half[..., None]
    mid = 0.5 * (left + right)
    s = ((mid >= P[:, [_I["r_u_m"]]]) & (mid <= P[:, [_I["r_d_m"]]]) & (right > left)).astype(float)
    return prof, r, s[..., None], half, S


def _cumulative(f, half, S):
    """Integral from 0 of f (B, npc, n) at every node: spectral per piece plus piece offsets."""
    loc = np.einsum("ij,bpj->bpi", S, f) * half[..., None]
    tot = loc[:, :, -1]
    off = np.cumsum(tot, axis=1) - tot
    return loc + off[..., None]


def _sweeps(step, y, alpha, max_sweeps, tol, scale):
    """Fixed-point sweeps y <- step(y); members (axis 0) frozen when their update < tol.

    ``step(y, alpha, idx) -> (y_new, alpha_new, bad, no_trim)``; ``y`` is a tuple of arrays
    (B, ...); ``bad`` (speed not positive) stops a member, ``no_trim`` (an angle of attack
    outside its range, clipped) is only recorded: intermediate sweeps may need lift the
    converged trajectory does not.
    Returns y, alpha, converged (B,), bad (B,), no_trim of the last sweep (B,), sweeps (B,).
    """
    B = y[0].shape[0]
    active = np.ones(B, bool)
    conv = np.zeros(B, bool)
    bad_all = np.zeros(B, bool)
    no_trim = np.zeros(B, bool)
    nsw = np.zeros(B, int)
    red = lambda x: np.max(np.abs(x).reshape(x.shape[0], -1), axis=1)
    for _ in range(max_sweeps):
        idx = np.flatnonzero(active)
        y_new, al_new, bad, nt = step(tuple(v[idx] for v in y), alpha[idx], idx)
        no_trim[idx] = nt
        upd = np.zeros(idx.size)
        for v_old, v_new, sc in zip(y, y_new, scale):
            upd = np.maximum(upd, red(v_new - v_old[idx]) / sc)
        bad = bad | ~np.isfinite(upd)
        for v, vn in zip(y, y_new):
            v[idx] = vn
        alpha[idx] = al_new
        nsw[idx] += 1
        done = (upd <= tol) | bad
        conv[idx[done & ~bad]] = True
        bad_all[idx[bad]] = True
        active[idx[done]] = False
        if not active.any():
            break
    return y, alpha, conv, bad_all, no_trim, nsw


def _solve_fast(P, cfg, m0, mass_varying, n_nodes, n_uniform, max_sweeps, tol):
    prof, r, s, half, S = _fast_grid(P, cfg, n_nodes, n_uniform)
    nd = _nodes(prof, r, s, cfg)
    B = P.shape[0]
    u0 = (P[:, _I["M0"]] * air(nd.h[:, 0, 0], cfg, check=False)[1] / nd.vscale[:, 0, 0])[:, None, None]
    u = np.broadcast_to(u0, r.shape).copy()
    fuel = np.zeros_like(r)
    alpha = np.zeros_like(r)
    _, _, alpha, _, _ = _rhs(nd, u, fuel, None, m0, mass_varying, cfg)

    def step(y, al, idx):
        sub = _Nodes(*(getattr(nd, f)[idx] for f in nd.__dataclass_fields__))
        du, dfu, al_new, ok, V = _rhs(sub, y[0], y[1], al, m0, mass_varying, cfg)
        nt = ~np.all(ok.reshape(idx.size, -1), axis=1)
        bad = ~np.all(V.reshape(idx.size, -1) > 0, axis=1)
        return (u0[idx] + _cumulative(du, half[idx], S), _cumulative(dfu, half[idx], S)), al_new, bad, nt

    (u, fuel), alpha, conv, bad, nt, nsw = _sweeps(step, (u, fuel), alpha, max_sweeps, tol,
                                                (np.abs(u0[:, 0, 0]).max(), m0))
    w = S[-1] * half[..., None]  # Clenshaw-Curtis weights of every node, (B, npc, n)
    return _Solution(nd, u, fuel, alpha, conv, bad, nt, nsw, w, r.reshape(B, -1).shape[1])


# --------------------------------------------------------------------------- the RK4 reference

def _rk4_edges(P, step_m):
    """Step edges (B, K+1): each throttle piece split into equal steps <= step_m."""
    ru, rd, rf = P[:, _I["r_u_m"]], P[:, _I["r_d_m"]], P[:, _I["r_f_m"]]
    bounds = np.stack([np.zeros_like(rf), ru, rd, rf], axis=1)
    n = np.ceil(np.diff(bounds, axis=1) / step_m - 1e-9).astype(int)
    K = int(n.sum(axis=1).max())
    edges = np.empty((P.shape[0], K + 1))
    for b in range(P.shape[0]):
        parts = [np.linspace(bounds[b, i], bounds[b, i + 1], n[b, i] + 1)[:-1] for i in range(3) if n[b, i]]
        e = np.concatenate(parts + [[rf[b]]])
        edges[b] = np.concatenate([e, np.full(K + 1 - e.size, rf[b])])
    return edges


def _rk4_setup(P, cfg, step_m):
    prof = _profile_of(P)
    e = _rk4_edges(P, step_m)
    left, right = e[:, :-1], e[:, 1:]
    h = right - left
    mid = left + 0.5 * h
    s = ((mid >= P[:, [_I["r_u_m"]]]) & (mid <= P[:, [_I["r_d_m"]]]) & (h > 0)).astype(float)
    nodes = [_nodes(prof, x, s, cfg) for x in (left, mid, right)]
    h0 = prof(np.zeros((P.shape[0], 1)))[0][:, 0]
    vs0 = nodes[0].vscale[:, 0]
    u0 = P[:, _I["M0"]] * air(h0, cfg, check=False)[1] / vs0
    return e, h, nodes, u0


def _rk4_increments(nodes, h, u, fuel, alphas, m0, mass_varying, cfg):
    """RK4 increments of all steps from the states at their left edges (arrays (B, K))."""
    nl, nm, nr = nodes
    du1, df1, a1, ok1, V1 = _rhs(nl, u, fuel, alphas[0], m0, mass_varying, cfg)
    du2, df2, a2, ok2, V2 = _rhs(nm, u + 0.5 * h * du1, fuel + 0.5 * h * df1, alphas[1], m0, mass_varying, cfg)
    du3, df3, a3, ok3, V3 = _rhs(nm, u + 0.5 * h * du2, fuel + 0.5 * h * df2, alphas[2], m0, mass_varying, cfg)
    du4, df4, a4, ok4, V4 = _rhs(nr, u + h * du3, fuel + h * df3, alphas[3], m0, mass_varying, cfg)
    Du = h / 6.0 * (du1 + 2.0 * du2 + 2.0 * du3 + du4)
    Df = h / 6.0 * (df1 + 2.0 * df2 + 2.0 * df3 + df4)
    ok = ok1 & ok2 & ok3 & ok4
    pos = (V1 > 0) & (V2 > 0) & (V3 > 0) & (V4 > 0)
    return Du, Df, np.stack([a1, a2, a3, a4]), ok, pos


def _accumulate(y0, D):
    """y at all edges (B, K+1) from y0 (B,) and increments D (B, K), summed in step order."""
    return np.cumsum(np.concatenate([y0[:, None], D], axis=1), axis=1)


def _solve_rk4(P, cfg, m0, mass_varying, step_m, max_sweeps, tol):
    e, h, nodes, u0 = _rk4_setup(P, cfg, step_m)
    B, K = h.shape
    u = np.broadcast_to(u0[:, None], (B, K + 1)).copy()
    fuel = np.zeros((B, K + 1))
    alphas = np.stack([_rhs(n, u[:, :-1], fuel[:, :-1], None, m0, mass_varying, cfg)[2] for n in
                       (nodes[0], nodes[1], nodes[1], nodes[2])])
    alphas = np.moveaxis(alphas, 0, 1).copy()  # (B, 4, K) so that members are axis 0

    def step(y, al, idx):
        sub = [_Nodes(*(getattr(n, f)[idx] for f in n.__dataclass_fields__)) for n in nodes]
        Du, Df, al_new, ok, pos = _rk4_increments(sub, h[idx], y[0][:, :-1], y[1][:, :-1],
                                                  np.moveaxis(al, 1, 0), m0, mass_varying, cfg)
        return ((_accumulate(u0[idx], Du), _accumulate(np.zeros(idx.size), Df)), np.moveaxis(al_new, 0, 1),
                ~np.all(pos, axis=1), ~np.all(ok, axis=1))

    (u, fuel), alphas, conv, bad, nt, nsw = _sweeps(step, (u, fuel), alphas, max_sweeps, tol,
                                                 (np.abs(u0).max(), m0))
    # nodes at the step edges: left edges plus the final point (throttle of the last step)
    prof = _profile_of(P)
    s_edge = np.concatenate([nodes[0].s, nodes[2].s[:, -1:]], axis=1)
    nd = _nodes(prof, e, s_edge, cfg)
    al_edge = np.concatenate([alphas[:, 0], alphas[:, 3, -1:]], axis=1)
    w = np.zeros_like(e)  # trapezoid weights at the edges (for means)
    w[:, :-1] += 0.5 * h
    w[:, 1:] += 0.5 * h
    return _Solution(nd, u, fuel, al_edge, conv, bad, nt, nsw, w, K)


def rk4_sequential(params, case: str, cfg: ModelConfig | None = None, step_m: float = DEFAULT_STEP_M):
    """Plain step-by-step RK4 (a Python loop over steps, vectorized over the batch).

    Slow (about 1 ms a step); it exists to show that the sweep-solved RK4 of
    :func:`evaluate_batch` (``method="rk4"``) is the same discrete solution.

    Returns
    -------
    J_kg_m, V_f_m_s : ndarray (B,)
    """
    P, cfg, m0, mv = _prepare(params, case, cfg)
    e, h, nodes, u0 = _rk4_setup(P, cfg, step_m)
    B, K = h.shape
    u, fuel = u0.copy(), np.zeros(B)
    al = [None] * 4
    for j in range(K):
        sub = [_Nodes(*(getattr(n, f)[:, j] for f in n.__dataclass_fields__)) for n in nodes]
        Du, Df, a, ok, pos = _rk4_increments(sub, h[:, j], u, fuel, al, m0, mv, cfg)
        al = list(a)
        u, fuel = u + Du, fuel + Df
    V_f = u * nodes[2].vscale[:, -1]
    return fuel / P[:, _I["r_f_m"]], V_f


# --------------------------------------------------------------------------- results

@dataclass
class _Solution:
    nd: _Nodes
    u: np.ndarray
    fuel: np.ndarray
    alpha: np.ndarray
    converged: np.ndarray
    bad: np.ndarray
    no_trim: np.ndarray
    sweeps: np.ndarray
    weights: np.ndarray
    n_points: int


def _prepare(params, case, cfg):
    spec = case_spec(case)
    cfg = case_config(spec.name, DEFAULT if cfg is None else cfg)
    P = as_params(params)
    _check(P, cfg)
    return P, cfg, cfg.vehicle.mass0_kg, spec.mass_varying


def _specific_energy(V, h, cfg):
    """e = V^2/2 + potential above sea level (g0 R0 h/(R0+h), or g0 h with constant g)."""
    pe = cfg.g0_m_s2 * h if cfg.gravity == "constant" else cfg.g0_m_s2 * cfg.R0_m * h / (cfg.R0_m + h)
    return 0.5 * V * V, pe


@dataclass
class BatchEvaluation:
    """Evaluation of B parameter sets (all arrays (B,) unless noted).

    Attributes
    ----------
    params : ndarray (B, 8)
        In the order of :data:`NAMES`.
    case, method : str
    J_kg_m : ndarray
        Eq. (39): fuel burned / r_f.  NaN where ``status != 0`` except LOW_MACH.
    fuel_kg, mass_final_kg : ndarray
    mach0, mach_f, V0_m_s, V_f_m_s, h0_m, h_f_m : ndarray
    mach_defect : ndarray
        M(r_f) - M(0) (signed).
    energy_ratio_defect : ndarray
        [K.E./P.E.](r_f) / [K.E./P.E.](0) - 1 (signed).
    periodicity_defect : ndarray
        |mach_defect| for P1-P4, |energy_ratio_defect| for P5 (the case's constraint).
    constraint : ndarray
        The signed equality-constraint value (mach_defect, or energy_ratio_defect for P5).
    delta_e_J_kg : ndarray
        Specific mechanical energy e(0) - e(r_f) (J/kg, > 0: energy lost over the period).
    fuel_equivalent_kg : ndarray
        m(r_f) delta_e / (g0 I_sp V_mean): fuel that would restore the lost energy.
    energy_corrected_J_kg_m : ndarray
        (fuel + fuel_equivalent) / r_f; equals J for an exactly periodic trajectory.
    mach_min, mach_mean, V_mean_m_s : ndarray
        Path minimum (at the nodes) and range-means.
    alpha_min_deg, alpha_max_deg, load_factor_max, heating_max_W_cm2 : ndarray
    alpha_margin_deg : ndarray
        Smallest distance of alpha to its range along the path: [-4.9, 40] deg powered,
        [UNPOWERED_ALPHA_MIN_DEG, 40] unpowered (> 0 inside; the optimizer keeps it >= 0).
    status : ndarray of int
        0 ok, 1 no trim, 2 not converged, 3 non-finite, 4 Mach below 6 (numbers still given).
    message : list of str
    sweeps : ndarray of int
    n_points : int
        Integration nodes (or steps) per trajectory.
    """

    params: np.ndarray
    case: str
    method: str
    J_kg_m: np.ndarray
    fuel_kg: np.ndarray
    mass_final_kg: np.ndarray
    mach0: np.ndarray
    mach_f: np.ndarray
    V0_m_s: np.ndarray
    V_f_m_s: np.ndarray
    h0_m: np.ndarray
    h_f_m: np.ndarray
    mach_defect: np.ndarray
    energy_ratio_defect: np.ndarray
    periodicity_defect: np.ndarray
    constraint: np.ndarray
    delta_e_J_kg: np.ndarray
    fuel_equivalent_kg: np.ndarray
    energy_corrected_J_kg_m: np.ndarray
    mach_min: np.ndarray
    mach_mean: np.ndarray
    V_mean_m_s: np.ndarray
    alpha_min_deg: np.ndarray
    alpha_margin_deg: np.ndarray
    alpha_max_deg: np.ndarray
    load_factor_max: np.ndarray
    heating_max_W_cm2: np.ndarray
    status: np.ndarray
    message: list
    sweeps: np.ndarray
    n_points: int
    model: dict = field(repr=False, default_factory=dict)
    _sol: object = field(repr=False, default=None)

    def row(self, b: int = 0) -> dict:
        """Member ``b`` as a JSON-able dict of scalars (params by name)."""
        out = {"params": params_dict(self.params[b])}
        for k, v in self.__dict__.items():
            if k in ("params", "model", "_sol", "case", "method", "n_points"):
                continue
            out[k] = v[b] if isinstance(v, list) else (v[b].item() if np.ndim(v) else v)
        out.update(case=self.case, method=self.method, n_points=self.n_points)
        return out


def _path(sol: _Solution, cfg, m0, mass_varying):
    """Flight quantities at every node, arrays (B, K) (flattened pieces)."""
    B = sol.u.shape[0]
    flat = lambda x: np.asarray(x).reshape(B, -1)
    nd = _Nodes(*(flat(getattr(sol.nd, f)) for f in sol.nd.__dataclass_fields__))
    u, fuel, al = flat(sol.u), flat(sol.fuel), flat(sol.alpha)
    V, m, M, q, alpha, ok, L, D, T = _forces(nd, u, fuel, al, m0, mass_varying, cfg)
    return nd, V, m, M, alpha, L, D, T, fuel


def _summarize(P, case, method, sol: _Solution, cfg, m0, mass_varying) -> BatchEvaluation:
    spec = case_spec(case)
    nd, V, m, M, alpha, L, D, T, fuel = _path(sol, cfg, m0, mass_varying)
    B = P.shape[0]
    w = sol.weights.reshape(B, -1)
    rf = P[:, _I["r_f_m"]]
    Vm = np.sum(w * V, axis=1) / rf
    ke, pe = _specific_energy(V[:, [0, -1]], nd.h[:, [0, -1]], cfg)
    ratio = ke / pe
    er_def = ratio[:, 1] / ratio[:, 0] - 1.0
    de = (ke[:, 0] + pe[:, 0]) - (ke[:, 1] + pe[:, 1])
    fuel_f = fuel[:, -1]
    mf = m0 - fuel_f
    feq = mf * de / (cfg.g0_m_s2 * cfg.isp_s * Vm)
    mdef = M[:, -1] - M[:, 0]
    cons = er_def if spec.damped else mdef
    status = np.where(sol.no_trim, NO_TRIM, np.where(~sol.converged, NOT_CONVERGED, OK))
    finite = np.all(np.isfinite(V), axis=1) & np.all(V > 0, axis=1)
    status = np.where(~finite | sol.bad, NONFINITE, status)
    status = np.where((status == OK) & (np.min(M, axis=1) < cfg.vehicle.mach_min), LOW_MACH, status)
    nan = np.where((status == OK) | (status == LOW_MACH), 1.0, np.nan)
    n_load = load_factor(T, D, L, alpha, m, cfg)
    heat = heating_rate_W_cm2(nd.rho, V)
    lo = np.where(nd.s > 0, ALPHA_MIN_DEG, UNPOWERED_ALPHA_MIN_DEG)
    margin = np.min(np.minimum(alpha - lo, ALPHA_MAX_DEG - alpha), axis=1)
    J = fuel_f / rf * nan
    return BatchEvaluation(
        params=P, case=spec.name, method=method, J_kg_m=J, fuel_kg=fuel_f * nan,
        mass_final_kg=mf * nan, mach0=M[:, 0], mach_f=M[:, -1] * nan, V0_m_s=V[:, 0],
        V_f_m_s=V[:, -1] * nan, h0_m=nd.h[:, 0], h_f_m=nd.h[:, -1], mach_defect=mdef * nan,
        energy_ratio_defect=er_def * nan, periodicity_defect=np.abs(cons) * nan, constraint=cons * nan,
        delta_e_J_kg=de * nan, fuel_equivalent_kg=feq * nan,
        energy_corrected_J_kg_m=(fuel_f + feq) / rf * nan, mach_min=np.min(M, axis=1) * nan,
        mach_mean=np.sum(w * M, axis=1) / rf * nan, V_mean_m_s=Vm * nan,
        alpha_min_deg=np.min(alpha, axis=1) * nan, alpha_margin_deg=margin * nan, alpha_max_deg=np.max(alpha, axis=1) * nan,
        load_factor_max=np.max(n_load, axis=1) * nan, heating_max_W_cm2=np.max(heat, axis=1) * nan,
        status=status, message=[MESSAGES[int(c)] for c in status], sweeps=sol.sweeps,
        n_points=sol.n_points, model=cfg.as_dict(), _sol=sol)


def evaluate_batch(params, case: str, cfg: ModelConfig | None = None, method: str = "chebyshev",
                   step_m: float = DEFAULT_STEP_M, **options) -> BatchEvaluation:
    """Evaluate a batch of parameter sets of ``case`` along their profiles, all at once.

    Parameters
    ----------
    params : dict, list of dicts or array (B, 8)
        Parameter sets (:data:`NAMES`, SI).  For P1-P4 ``eta`` is used as given (0 in the
        paper); r_f is whatever the set says.
    case : {"P1", ..., "P5"}
        Selects the speed-of-sound option (constant for P1), constant or varying mass, and
        the constraint (periodic Mach, or the energy ratio for P5).
    cfg : ModelConfig, optional
        Base model (default :data:`shooting.models.config.DEFAULT`); the case's speed-of-
        sound option is applied on top.
    method : {"chebyshev", "rk4"}
        Fast spectral Picard (default) or the reference RK4 at ``step_m``.
    step_m : float
        RK4 step (m), 150 by default.
    **options
        Fast method: ``n_nodes``, ``n_uniform``, ``max_sweeps``, ``tol`` (:data:`FAST_OPTIONS`);
        RK4: ``max_sweeps``, ``tol``.

    Returns
    -------
    BatchEvaluation
    """
    P, cfg, m0, mv = _prepare(params, case, cfg)
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):  # failures get a status
        return _evaluate(P, case, cfg, m0, mv, method, step_m, options)


def _evaluate(P, case, cfg, m0, mv, method, step_m, options):
    if method == "chebyshev":
        opt = {**FAST_OPTIONS, **options}
        sol = _solve_fast(P, cfg, m0, mv, **opt)
    elif method == "rk4":
        check_range("step_m", step_m, 1.0, 1e5, "m")
        opt = {"max_sweeps": 80, "tol": 1e-13, **options}
        sol = _solve_rk4(P, cfg, m0, mv, step_m, **opt)
    else:
        raise InputError("method", f"unknown method {method!r}", "chebyshev | rk4")
    return _summarize(P, case, method, sol, cfg, m0, mv)


# --------------------------------------------------------------------------- dense trajectories

@dataclass
class Trajectory:
    """One evaluated trajectory with dense arrays against range (all (K,), SI, alpha in deg).

    ``summary`` is :meth:`BatchEvaluation.row` of the same evaluation.
    """

    r_m: np.ndarray
    h_m: np.ndarray
    V_m_s: np.ndarray
    mach: np.ndarray
    gamma_rad: np.ndarray
    mass_kg: np.ndarray
    alpha_deg: np.ndarray
    throttle: np.ndarray
    lift_to_drag: np.ndarray
    load_factor: np.ndarray
    heating_W_cm2: np.ndarray
    drag_N: np.ndarray
    fuel_kg: np.ndarray
    summary: dict

    def as_telemetry(self) -> dict:
        """``{"x": r (K,), "y": (6, K)}`` with rows :data:`STATE_NAMES`."""
        return {"x": self.r_m, "y": np.vstack([self.h_m, self.mach, self.gamma_rad, self.mass_kg,
                                               self.alpha_deg, self.throttle])}

    def arrays(self) -> dict:
        return {k: v for k, v in self.__dict__.items() if isinstance(v, np.ndarray)}


def trajectory(params, case: str, cfg: ModelConfig | None = None, method: str = "chebyshev",
               step_m: float = DEFAULT_STEP_M, **options) -> Trajectory:
    """Evaluate one parameter set and return the dense trajectory at the integration nodes.

    The nodes are sorted by range; a piece boundary appears twice (at r_u and r_d with the
    throttle before and after the switch), so the arrays show the bang-bang throttle exactly.
    """
    ev = evaluate_batch(params, case, cfg, method, step_m, **options)
    if ev.params.shape[0] != 1:
        raise InputError("params", f"{ev.params.shape[0]} sets given", "exactly one parameter set")
    P, cfg, m0, mv = _prepare(params, case, cfg)
    nd, V, m, M, alpha, L, D, T, fuel = _path(ev._sol, cfg, m0, mv)
    r = nd.r[0]
    keep = np.ones(r.size, bool)
    if method == "chebyshev":  # drop repeated nodes at joins with equal throttle (and empty pieces)
        dup = np.diff(r) == 0
        same = np.diff(nd.s[0]) == 0
        keep[1:] = ~(dup & same)
    cut = lambda x: np.asarray(x)[0][keep]
    n_load = load_factor(T, D, L, alpha, m, cfg)
    return Trajectory(cut(nd.r), cut(nd.h), cut(V), cut(M), cut(nd.gamma), cut(m), cut(alpha), cut(nd.s),
                      cut(L / D), cut(n_load), cut(heating_rate_W_cm2(nd.rho, V)), cut(D), cut(fuel),
                      ev.row(0))
