"""The fast discretization: Picard iteration on Chebyshev-Gauss-Lobatto collocation.

The range is split at r_u, r_d, at every crossing of an atmosphere layer boundary (where
the 1976 standard has kinks) and uniformly; each piece carries ``n_nodes`` nodes, and every
sweep integrates the right-hand side spectrally on all pieces of all batch members at once.
Each piece is analytic, so a few hundred nodes give J to ~1e-12; the dynamics are
non-stiff (the Lipschitz constant times r_f is ~0.5), so Picard converges in about 15
sweeps.
"""
from __future__ import annotations

import functools

import numpy as np
from numpy.polynomial import chebyshev as _cheb

from ...models import atmosphere as _atm
from ...models.dynamics import air
from ..profiles import layer_crossings
from .params import INDEX, profile_of
from .rhs import nodes_of, rhs
from .sweeps import Solution, sweeps

__all__ = ["FAST_OPTIONS", "solve_fast", "kink_levels"]

#: Options of the fast method: nodes per piece, uniform pieces, sweeps, tolerance.
FAST_OPTIONS = dict(n_nodes=14, n_uniform=8, max_sweeps=80, tol=1e-13)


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


def kink_levels(cfg):
    """Geometric altitudes (m) of the atmosphere's layer boundaries."""
    H = _atm.H_BASE_GP_M[1:-1]
    if not cfg.geopotential:
        return H
    r0 = _atm.R0_GEOPOTENTIAL
    return r0 * H / (r0 - H)


def _fast_grid(P, cfg, n_nodes, n_uniform):
    """Pieces (B, npc) split at r_u, r_d, the layer crossings and uniformly; nodes (B, npc, n)."""
    prof = profile_of(P)
    rf = P[:, INDEX["r_f_m"]]
    cross, _ = layer_crossings(prof, rf, kink_levels(cfg))
    uni = rf[:, None] * np.linspace(0.0, 1.0, n_uniform + 1)
    edges = np.sort(np.concatenate([uni, P[:, [INDEX["r_u_m"], INDEX["r_d_m"]]], cross], axis=1), axis=1)
    left, right = edges[:, :-1], edges[:, 1:]
    t, S = _chebyshev(n_nodes)
    half = 0.5 * (right - left)
    r = left[..., None] + (t + 1.0) * half[..., None]
    mid = 0.5 * (left + right)
    s = ((mid >= P[:, [INDEX["r_u_m"]]]) & (mid <= P[:, [INDEX["r_d_m"]]]) & (right > left)).astype(float)
    return prof, r, s[..., None], half, S


def _cumulative(f, half, S):
    """Integral from 0 of f (B, npc, n) at every node: spectral per piece plus piece offsets."""
    loc = np.einsum("ij,bpj->bpi", S, f) * half[..., None]
    tot = loc[:, :, -1]
    off = np.cumsum(tot, axis=1) - tot
    return loc + off[..., None]


def solve_fast(P, cfg, m0, mass_varying, n_nodes, n_uniform, max_sweeps, tol) -> Solution:
    """The collocation solution of a batch P (B, 8) (options: :data:`FAST_OPTIONS`)."""
    prof, r, s, half, S = _fast_grid(P, cfg, n_nodes, n_uniform)
    nd = nodes_of(prof, r, s, cfg)
    B = P.shape[0]
    u0 = (P[:, INDEX["M0"]] * air(nd.h[:, 0, 0], cfg, check=False)[1] / nd.vscale[:, 0, 0])[:, None, None]
    u = np.broadcast_to(u0, r.shape).copy()
    fuel = np.zeros_like(r)
    _, _, alpha, _, _ = rhs(nd, u, fuel, None, m0, mass_varying, cfg)

    def step(y, al, idx):
        sub = nd.map(lambda a: a[idx])
        du, dfu, al_new, ok, V = rhs(sub, y[0], y[1], al, m0, mass_varying, cfg)
        nt = ~np.all(ok.reshape(idx.size, -1), axis=1)
        bad = ~np.all(V.reshape(idx.size, -1) > 0, axis=1)
        return (u0[idx] + _cumulative(du, half[idx], S), _cumulative(dfu, half[idx], S)), al_new, bad, nt

    (u, fuel), alpha, conv, bad, nt, nsw = sweeps(step, (u, fuel), alpha, max_sweeps, tol,
                                               (np.abs(u0[:, 0, 0]).max(), m0))
    w = S[-1] * half[..., None]  # Clenshaw-Curtis weights of every node, (B, npc, n)
    return Solution(nd, u, fuel, alpha, conv, bad, nt, nsw, w, r.reshape(B, -1).shape[1])
