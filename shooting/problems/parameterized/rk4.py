"""The reference discretization: classical RK4 at a fixed step (the paper's, 150 m).

The grid is split exactly at r_u and r_d (each of the three throttle pieces divided into
equal steps no longer than the step).  The RK4 recursion is solved for all steps at once
by fixed-point (Picard) sweeps over the whole grid -- every sweep evaluates the four stages
of all steps in one vectorized call each and sums the increments -- until it reproduces
itself to rounding; its fixed point is the sequential RK4 solution (:func:`rk4_sequential`,
kept to show it).
"""
from __future__ import annotations

import numpy as np

from ...models.config import ModelConfig
from ...models.dynamics import air
from .params import INDEX, prepare, profile_of
from .rhs import nodes_of, rhs
from .sweeps import Solution, sweeps

__all__ = ["DEFAULT_STEP_M", "RK4_OPTIONS", "solve_rk4", "rk4_sequential"]

DEFAULT_STEP_M = 150.0  #: the paper's RK4 step (m)
#: Options of the RK4 sweeps: sweeps, tolerance.
RK4_OPTIONS = dict(max_sweeps=80, tol=1e-13)


def _rk4_edges(P, step_m):
    """Step edges (B, K+1): each throttle piece split into equal steps <= step_m."""
    ru, rd, rf = P[:, INDEX["r_u_m"]], P[:, INDEX["r_d_m"]], P[:, INDEX["r_f_m"]]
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
    """Edges (B, K+1), steps h (B, K), the nodes at left/mid/right of every step, u(0) (B,)."""
    prof = profile_of(P)
    e = _rk4_edges(P, step_m)
    left, right = e[:, :-1], e[:, 1:]
    h = right - left
    mid = left + 0.5 * h
    s = ((mid >= P[:, [INDEX["r_u_m"]]]) & (mid <= P[:, [INDEX["r_d_m"]]]) & (h > 0)).astype(float)
    nodes = [nodes_of(prof, x, s, cfg) for x in (left, mid, right)]
    h0 = prof(np.zeros((P.shape[0], 1)))[0][:, 0]
    vs0 = nodes[0].vscale[:, 0]
    u0 = P[:, INDEX["M0"]] * air(h0, cfg, check=False)[1] / vs0
    return e, h, nodes, u0


def _rk4_increments(nodes, h, u, fuel, alphas, m0, mass_varying, cfg):
    """RK4 increments of all steps from the states at their left edges (arrays (B, K))."""
    nl, nm, nr = nodes
    du1, df1, a1, ok1, V1 = rhs(nl, u, fuel, alphas[0], m0, mass_varying, cfg)
    du2, df2, a2, ok2, V2 = rhs(nm, u + 0.5 * h * du1, fuel + 0.5 * h * df1, alphas[1], m0, mass_varying, cfg)
    du3, df3, a3, ok3, V3 = rhs(nm, u + 0.5 * h * du2, fuel + 0.5 * h * df2, alphas[2], m0, mass_varying, cfg)
    du4, df4, a4, ok4, V4 = rhs(nr, u + h * du3, fuel + h * df3, alphas[3], m0, mass_varying, cfg)
    Du = h / 6.0 * (du1 + 2.0 * du2 + 2.0 * du3 + du4)
    Df = h / 6.0 * (df1 + 2.0 * df2 + 2.0 * df3 + df4)
    ok = ok1 & ok2 & ok3 & ok4
    pos = (V1 > 0) & (V2 > 0) & (V3 > 0) & (V4 > 0)
    return Du, Df, np.stack([a1, a2, a3, a4]), ok, pos


def _accumulate(y0, D):
    """y at all edges (B, K+1) from y0 (B,) and increments D (B, K), summed in step order."""
    return np.cumsum(np.concatenate([y0[:, None], D], axis=1), axis=1)


def solve_rk4(P, cfg, m0, mass_varying, step_m, max_sweeps, tol) -> Solution:
    """The RK4 solution of a batch P (B, 8) at ``step_m`` (m), solved by sweeps."""
    e, h, nodes, u0 = _rk4_setup(P, cfg, step_m)
    B, K = h.shape
    u = np.broadcast_to(u0[:, None], (B, K + 1)).copy()
    fuel = np.zeros((B, K + 1))
    alphas = np.stack([rhs(n, u[:, :-1], fuel[:, :-1], None, m0, mass_varying, cfg)[2] for n in
                       (nodes[0], nodes[1], nodes[1], nodes[2])])
    alphas = np.moveaxis(alphas, 0, 1).copy()  # (B, 4, K) so that members are axis 0

    def step(y, al, idx):
        sub = [n.map(lambda a: a[idx]) for n in nodes]
        Du, Df, al_new, ok, pos = _rk4_increments(sub, h[idx], y[0][:, :-1], y[1][:, :-1],
                                                  np.moveaxis(al, 1, 0), m0, mass_varying, cfg)
        return ((_accumulate(u0[idx], Du), _accumulate(np.zeros(idx.size), Df)), np.moveaxis(al_new, 0, 1),
                ~np.all(pos, axis=1), ~np.all(ok, axis=1))

    (u, fuel), alphas, conv, bad, nt, nsw = sweeps(step, (u, fuel), alphas, max_sweeps, tol,
                                                (np.abs(u0).max(), m0))
    # nodes at the step edges: left edges plus the final point (throttle of the last step)
    prof = profile_of(P)
    s_edge = np.concatenate([nodes[0].s, nodes[2].s[:, -1:]], axis=1)
    nd = nodes_of(prof, e, s_edge, cfg)
    al_edge = np.concatenate([alphas[:, 0], alphas[:, 3, -1:]], axis=1)
    w = np.zeros_like(e)  # trapezoid weights at the edges (for means)
    w[:, :-1] += 0.5 * h
    w[:, 1:] += 0.5 * h
    return Solution(nd, u, fuel, al_edge, conv, bad, nt, nsw, w, K)


def rk4_sequential(params, case: str, cfg: ModelConfig | None = None, step_m: float = DEFAULT_STEP_M):
    """Plain step-by-step RK4 (a Python loop over steps, vectorized over the batch).

    Slow (about 1 ms a step); it exists to show that the sweep-solved RK4 of
    :func:`.evaluation.evaluate_batch` (``method="rk4"``) is the same discrete solution.

    Returns
    -------
    J_kg_m, V_f_m_s : ndarray (B,)
    """
    P, cfg, m0, mv = prepare(params, case, cfg)
    e, h, nodes, u0 = _rk4_setup(P, cfg, step_m)
    B, K = h.shape
    u, fuel = u0.copy(), np.zeros(B)
    al = [None] * 4
    for j in range(K):
        sub = [n.map(lambda a: a[:, j]) for n in nodes]
        Du, Df, a, ok, pos = _rk4_increments(sub, h[:, j], u, fuel, al, m0, mv, cfg)
        al = list(a)
        u, fuel = u + Du, fuel + Df
    V_f = u * nodes[2].vscale[:, -1]
    return fuel / P[:, INDEX["r_f_m"]], V_f
