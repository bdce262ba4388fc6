"""A chain (or one damped period) solved by the engine, integrated independently and checked.

:func:`engine_solve_chain` is the one engine call of the damped family, the chains and the
unconstrained baseline (pinned :data:`~.shoot.ENGINE_OPTIONS`, the block-diagonal ``fun_jac`` and
batched ``bc_jac`` of :class:`~.chain.ChainProblem`).  :func:`integrate_chain` integrates every arc
independently of the engine (DOP853, rtol 1e-12) from its converged start; :func:`chain_report`
evaluates the boundary conditions at those independent ends (junction, cycle-boundary and terminal
residuals), the necessary conditions period by period (:func:`~.conditions.necessary_conditions`),
and the figures of every cycle (range, fuel, specific energy and K.E./P.E. at both ends).
"""
from __future__ import annotations

import functools

import numpy as np
from scipy.integrate import solve_ivp

from ...engine import Telemetry, solve_bvp
from ...models.energy import ke_pe_ratio, specific_energy_J_kg
from ..averages import range_mean
from .assess import energy_change, histories_extremes
from .chain import NY, ChainProblem
from .conditions import histories, necessary_conditions
from .shoot import ENGINE_OPTIONS
from .telemetry import chain_physical, with_physical

__all__ = ["engine_solve_chain", "integrate_chain", "chain_report", "resample_chain", "CHAIN_TOL"]

#: independent-integration residual of every boundary condition below which a chain counts as solved
CHAIN_TOL = 1e-9
#: the engine's ``ode_blocks`` of a chain: every arc's copy of the NY augmented states is its own
#: subsystem (block-diagonal variational equations and Jacobian); None: dense (side-by-side benchmarks)
CHAIN_BLOCKS = NY


def engine_solve_chain(prob: ChainProblem, x, y, p, tol: float = 1e-10, max_iter: int = 40, sinks=None,
                       name: str = "damped chain", **options):
    """Engine result of ``prob`` from sigma nodes ``x`` (m,), stacked states ``y`` (n, m), ``p`` (k,);
    ``options`` go to :func:`~shooting.engine.solve_bvp` (e.g. ``fallback``, ``corrector``)."""
    names = [f"{v}[{j}]" for j in range(prob.A) for v in prob.ocp.state_names]
    tel = Telemetry(sinks=with_physical(sinks, functools.partial(chain_physical, prob)), state_names=names, x_name="sigma (fraction of each arc)", name=name,
                    problem={"case": name, "throttle_arcs": list(prob.throttles), "periods": prob.K,
                             "relax": prob.relax}, model=prob.ocp.cfg.as_dict())
    return solve_bvp(prob.fun, prob.bc, x, y, p, fun_jac=prob.fun_jac(), bc_jac=prob.bc_jac, tol=tol, bc_tol=tol,
                     max_iter=max_iter, telemetry=tel, ode_blocks=CHAIN_BLOCKS, **{**ENGINE_OPTIONS, **options})


def resample_chain(res, nodes: int = 9):
    """Nodes and node states for the next solve of a continuation (from the dense output)."""
    x = np.linspace(0.0, 1.0, nodes)
    return x, np.asarray(res.sol(x), float), np.asarray(res.p, float)


def integrate_chain(prob: ChainProblem, Y0, p, per_arc: int = 200, rtol: float = 1e-12) -> dict:
    """Every arc integrated from its own start ``Y0`` (n,) (DOP853 in tau = r / r_ref).

    Returns ``success``, ``message``, ``tau`` (samples, global r / r_ref), ``arc``, ``Y`` (NY, S),
    ``starts`` and ``ends`` (n,) stacked.
    """
    o = prob.ocp
    L = prob.lengths_m(p) / prob.r_ref
    edges = np.concatenate([[0.0], np.cumsum(L)])
    starts = prob.arcs(np.asarray(Y0, float))
    ends, taus, Ys, arcs = [], [], [], []
    for j, s in enumerate(prob.throttles):
        sv = np.array([s])
        f = lambda t, yy, sv=sv: o.rhs(yy[:, None], sv, np.zeros(0))[:, 0]  # noqa: E731
        sol = solve_ivp(f, (edges[j], edges[j + 1]), starts[j], method="DOP853", rtol=rtol, atol=rtol * 1e-2,
                        dense_output=True)
        if not sol.success:
            return dict(success=False, message=f"arc {j}: {sol.message}")
        t = np.linspace(edges[j], edges[j + 1], per_arc)
        ends.append(sol.y[:, -1])
        taus.append(t)
        Ys.append(sol.sol(t))
        arcs.append(np.full(per_arc, j))
    return dict(success=True, message="ok", tau=np.concatenate(taus), arc=np.concatenate(arcs),
                Y=np.concatenate(Ys, axis=1), starts=np.asarray(Y0, float), ends=np.concatenate(ends))


def _z_J_of_ends(prob, ends):
    """Fuel (kg) of every arc from the cost accumulators at the arc ends."""
    sc = prob.ocp.scales
    return prob.arcs(ends)[:, 8] * sc.J_kg_m * prob.r_ref


def chain_report(prob: ChainProblem, tr: dict, p) -> dict:
    """Residuals, checks, cycles and totals of an integrated chain ``tr`` (:func:`integrate_chain`)."""
    o, cfg = prob.ocp, prob.ocp.cfg
    res = prob.bc(tr["starts"], tr["ends"], p)
    hist = histories(o, dict(tau=tr["tau"], arc=tr["arc"], Y=tr["Y"]), np.zeros(0))
    per = np.asarray(prob.period_of_arc)
    period_of_sample = per[tr["arc"]]
    checks = []
    for kk in range(prob.K):
        sel = period_of_sample == kk
        checks.append(necessary_conditions(o, {key: v[..., sel] if isinstance(v, np.ndarray) and v.shape[-1] == sel.size
                                               else v for key, v in hist.items()}))
    L = prob.lengths_m(p)
    edges = np.concatenate([[0.0], np.cumsum(L)])
    fuel_arc = _z_J_of_ends(prob, tr["ends"])
    St, En = prob.arcs(tr["starts"]), prob.arcs(tr["ends"])
    sc = o.scales
    cycles = []
    for kk in range(prob.K):
        idx = np.flatnonzero(per == kk)
        a, b = St[idx[0]], En[idx[-1]]
        ha, Va, hb, Vb = a[0] * sc.h_m, a[1] * sc.V_m_s, b[0] * sc.h_m, b[1] * sc.V_m_s
        cycles.append(dict(r_start_m=float(edges[idx[0]]), r_end_m=float(edges[idx[-1] + 1]),
                           fuel_kg=float(np.sum(fuel_arc[idx])),
                           specific_energy_start_J_kg=float(specific_energy_J_kg(ha, Va, cfg)),
                           specific_energy_end_J_kg=float(specific_energy_J_kg(hb, Vb, cfg)),
                           ke_pe_start=float(ke_pe_ratio(ha, Va, cfg)), ke_pe_end=float(ke_pe_ratio(hb, Vb, cfg)),
                           burn_m=float(np.sum(L[idx] * np.asarray(prob.throttles)[idx]))))
    R = float(edges[-1])
    fuel = float(np.sum(fuel_arc))
    r_m = hist["r_m"]
    mean = lambda key: range_mean(r_m, hist[key], hist["arc"])  # noqa: E731
    energy = energy_change(hist["h_m"][0], hist["V_m_s"][0], hist["h_m"][-1], hist["V_m_s"][-1],
                           mean("mass_kg"), mean("V_m_s"), cfg)
    junc = prob.junctions
    cb = [j for j in range(prob.A - 1) if junc[j] is not None]
    ratio_res = [float(prob.psi(En[j][:, None])[0]) for j in cb] + [float(prob.psi(En[-1][:, None])[0])]
    passed = all(c["passed"] for c in checks)
    return dict(bc_residual_max=float(np.max(np.abs(res))), cycle_ratio_residuals=ratio_res,
                checks=dict(passed=passed, per_period=checks,
                            dH_dalpha_max_deg=max(c["dH_dalpha_max_deg"] for c in checks),
                            switching_sign_ok=all(c["switching_sign_ok"] for c in checks),
                            hamiltonian_relative_variation=max(c["hamiltonian_relative_variation"] for c in checks),
                            singular_arc=any(c["singular_arc"] for c in checks)),
                cycles=cycles, fuel_kg=fuel, range_m=R, J_kg_m=fuel / R,
                energy=energy, energy_corrected_J_kg_m=(fuel + energy["fuel_equivalent_kg"]) / R,
                mean_mach=float(mean("mach")), lengths_m=L.tolist(), mu=prob.mu(p).tolist(),
                histories=hist, histories_max=histories_extremes(hist))
