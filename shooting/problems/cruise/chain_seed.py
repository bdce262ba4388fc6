"""Seeds of the damped chains: Eq. (42) continued over K periods, flown, costates fitted, stacked.

The damped profile h(r) = e^{-eta r / r_f} (h_a cos(2 pi r / r_f) + h_b cos(4 pi r / r_f)) + h_c
(Eq. 42, r_f the period) is continued over K periods with the P5 burn [r_u, r_d] repeated in
every period, flown through the inverse dynamics (V and m integrated by DOP853 along the profile,
as :func:`~.seed.fly_profile` does for one period), and its costates are fitted by the least
squares of :func:`~.seed.costate_seed` (continuous costates, the coasts on both sides of a
cycle boundary merged into one arc; the jumps start at mu = 0).  :func:`stacked_guess` then cuts
the trajectory into the chain's arcs (each coast split at the cycle boundary) on the common
sigma grid of :class:`~.chain.ChainProblem`.
"""
from __future__ import annotations

import dataclasses

import numpy as np
from scipy.integrate import solve_ivp

from ...errors import InputError
from ...models.config import ModelConfig
from ...models.dynamics import air, inverse_dynamics, rates_on_profile
from ..averages import range_mean
from ..profiles import harmonic_profile
from .chain import NY
from .seed import SeedTrajectory, augmented_seed_states, costate_seed

__all__ = ["eta_for_end_altitude", "fly_chain_profile", "chain_seed_states", "stacked_guess"]


def eta_for_end_altitude(params: dict, h_end_m: float, periods: int) -> float:
    """eta of Eq. (42) with h(K r_f) = ``h_end_m``: e^{-eta K} (h_a + h_b) + h_c = h_end."""
    amp = params["h_a_m"] + params["h_b_m"]
    ratio = (h_end_m - params["h_c_m"]) / amp
    if not 0.0 < ratio <= 1.0 + 1e-12:
        raise InputError("drawdown", f"end altitude {h_end_m:.0f} m outside the damped profile's reach "
                         f"({params['h_c_m']:.0f}, {params['h_c_m'] + amp:.0f}] m", "a smaller energy drawdown")
    return float(-np.log(min(ratio, 1.0)) / periods)


def _edges(params: dict, periods: int):
    """Arc edges (m) of the merged-coast structure and the throttle of each arc (2K + 1 arcs)."""
    rf, ru, rd = params["r_f_m"], params["r_u_m"], params["r_d_m"]
    edges, thr = [0.0], []
    for k in range(periods):
        edges += [k * rf + ru, k * rf + rd]
        thr += [0.0, 1.0]
    return np.array(edges + [periods * rf]), thr + [0.0]


def fly_chain_profile(params: dict, periods: int, cfg: ModelConfig, mass0_kg: float,
                      per_arc: int = 200) -> SeedTrajectory:
    """The K-period damped profile flown by the inverse dynamics (arcs: the merged-coast structure).

    ``params``: ``h_a_m, h_b_m, h_c_m, r_f_m`` (the period), ``eta``, ``M0``, ``r_u_m``, ``r_d_m``.
    The returned seed has ``r_f`` = the total range K r_f and ``switches`` its 2K switching points (m).
    """
    pr = dict(params)
    prof = lambda r: harmonic_profile(r, pr["h_a_m"], pr["h_b_m"], pr["h_c_m"], pr["r_f_m"], pr["eta"])  # noqa: E731
    edges, thr = _edges(pr, periods)
    state = np.array([pr["M0"] * float(air(prof(0.0)[0], cfg)[1]), mass0_kg])
    rows, ok_all = [], True
    for j, s in enumerate(thr):

        def rhs(r, y, s=s):
            h, dh, d2h = prof(r)
            fp = inverse_dynamics(h, dh, d2h, y[0], y[1], s, cfg)[4]
            return [float(v) for v in rates_on_profile(fp, cfg)]

        rr = np.linspace(edges[j], edges[j + 1], per_arc)
        sol = solve_ivp(rhs, (edges[j], edges[j + 1]), state, method="DOP853", rtol=1e-11, atol=1e-9, t_eval=rr)
        ok_all &= bool(sol.success) and sol.y.shape[1] == rr.size
        if not ok_all:
            raise InputError("seed", f"the {periods}-period damped profile cannot be flown (arc {j}: {sol.message})",
                             "a smaller drawdown or fewer periods")
        state = sol.y[:, -1]
        h, dh, d2h = prof(rr)
        al, gam, _, ok, fp = inverse_dynamics(h, dh, d2h, sol.y[0], sol.y[1], s, cfg)
        fuel = -rates_on_profile(fp, cfg)[1]
        rows.append((rr, np.full(rr.size, j), h, sol.y[0], gam, sol.y[1], al, np.full(rr.size, s), fp.mach, fuel))
    r, arc, h, V, gam, m, al, s, M, fuel = [np.concatenate(c) for c in zip(*rows)]
    return SeedTrajectory(pr, r, arc, h, V, gam, m, al, s, M, fuel, range_mean(r, fuel, arc), range_mean(r, M, arc),
                          float(edges[-1]), ok_all, edges[1:-1])


def chain_seed_states(ocp, seed: SeedTrajectory):
    """Augmented states (NY, K) along a flown chain seed with least-squares costates.

    ``ocp``: the chain's :class:`~.ocp.CruiseOCP` (``r_f_m`` the range scale r_ref).  Returns
    ``(r (K,), arc (K,), Y (NY, K), fit_info)``.
    """
    thr = tuple(float(v) for v in np.r_[[0.0], np.tile([1.0, 0.0], seed.switches.size // 2)])
    o = dataclasses.replace(ocp, throttle=thr)
    sd = dataclasses.replace(seed, r_f=ocp.r_f_m)  # tau = r / r_ref in the costate fit
    lam0, _, lam, info = costate_seed(o, sd, np.zeros(o.k), terminal="free_mass")
    return seed.r, seed.arc, augmented_seed_states(o, sd, lam), info


def stacked_guess(r, Y, arc_edges_m, r_ref: float, nodes: int = 9):
    """Stacked node states (NY A, nodes) and sigma nodes of a chain from a trajectory.

    ``r`` (K,), ``Y`` (NY, K): the trajectory (range nondecreasing, repeated points at arc ends
    allowed); ``arc_edges_m`` (A + 1,): the chain's arc edges.  z_J, z_M restart at 0 on every arc.
    Returns ``(sigma (nodes,), y (NY A, nodes), lengths (A,) / r_ref)``.
    """
    sigma = np.linspace(0.0, 1.0, nodes)
    rr, first = np.unique(r, return_index=True)  # one sample per range (the later arc's start dropped)
    YY = Y[:, first]
    blocks = []
    for a, b in zip(arc_edges_m[:-1], arc_edges_m[1:]):
        q = a + sigma * (b - a)
        blk = np.array([np.interp(q, rr, row) for row in YY])
        blk[8:] -= blk[8:, :1]
        blocks.append(blk)
    return sigma, np.concatenate(blocks, axis=0), np.diff(arc_edges_m) / r_ref
