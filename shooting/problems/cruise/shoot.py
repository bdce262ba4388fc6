"""The engine call of the cruise problems and the node grids handed from one solve to the next.

Every bang-bang solve of the package goes through :func:`engine_solve`: the multi-arc engine
(:func:`shooting.engine.solve_bvp`, the switching points ``p[:n_switch]`` as unknowns, the
Jacobian of ``bc`` by the engine's central differences) with the problem's telemetry metadata,
and the Jacobian of the right-hand side assembled by :mod:`.jacobian` (``JACOBIAN = "assembled"``;
``"engine"``: the engine's central differences of the whole right-hand side, the former way,
kept for side-by-side benchmarks).
"""
from __future__ import annotations

import numpy as np

from ...engine import Telemetry, solve_bvp
from .jacobian import CruiseJacobian
from .ocp import CruiseOCP, arc_nodes

__all__ = ["X_NAME", "ENGINE_OPTIONS", "engine_solve", "telemetry_for", "J_of", "resampled_guess", "strip_switch_nodes"]

#: the independent variable of every cruise TPBVP
X_NAME = "tau (r / r_f)"

#: the engine settings every cruise solve uses unless it overrides them: ``tol`` is a bound on the
#: scaled continuity defects and boundary residuals (``newton_tol="tol"``, not an rms-residual
#: bound), DOP853 at rtol 1e-10 / atol 1e-12, one integrator step per segment to place the nodes
ENGINE_OPTIONS = dict(newton_tol="tol", rtol=1e-10, atol=1e-12, steps_per_segment=1.0, integrator="dop853")

#: how the Jacobian of the right-hand side is formed: "assembled" (:mod:`.jacobian`: one alpha*
#: solve per point) or "engine" (central differences over 2 n + 1 columns, each solving alpha*)
JACOBIAN = "assembled"


def telemetry_for(ocp: CruiseOCP, name: str, sinks=None, **problem) -> Telemetry:
    """Telemetry of a solve of ``ocp`` named ``name`` (``problem``: further metadata).

    The sinks are wrapped so that every record with states also carries the physical
    quantities against range (:mod:`shooting.problems.cruise.telemetry`).
    """
    from .telemetry import cruise_converter, with_physical

    return Telemetry(sinks=with_physical(sinks, cruise_converter(ocp)), state_names=ocp.state_names, x_name=X_NAME,
                     name=name, problem={"case": name, **problem}, model=ocp.cfg.as_dict())


def engine_solve(ocp: CruiseOCP, bc, x, y, p, tol: float, max_iter: int, sinks, name: str, verbose: int = 0,
                 method: str = "newton", **options):
    """Solve the bang-bang problem ``ocp`` with boundary conditions ``bc`` from nodes ``x`` (m,),
    node states ``y`` (n, m) and parameters ``p`` (k,).

    ``tol`` is both the engine's continuity and boundary tolerance; ``method`` the root solver
    ("newton": the engine's sparse Newton; "hybr" / "lm": ``scipy.optimize.root`` with the
    analytic shooting Jacobian); ``options`` go to :func:`~shooting.engine.solve_bvp` (e.g.
    ``rtol``, ``refine``); the right-hand side's Jacobian as :data:`JACOBIAN` says.  Returns the
    engine result.
    """
    fun_jac = CruiseJacobian(ocp) if JACOBIAN == "assembled" else None
    return solve_bvp(ocp.fun, bc, x, y, p, fun_jac=fun_jac, switches=list(range(ocp.n_switch)), tol=tol, bc_tol=tol,
                     max_iter=max_iter, verbose=verbose, method=method,
                     telemetry=telemetry_for(ocp, name, sinks, throttle_arcs=list(ocp.throttle)),
                     **{**ENGINE_OPTIONS, **options})


def J_of(ocp: CruiseOCP, res) -> float:
    """J (kg/m) of an engine result of ``ocp``: the cost accumulator z_J at tau = 1."""
    return float(res.y[ocp.iJ, -1] * ocp.scales.J_kg_m)


def resampled_guess(res, ns: int, per_arc: int = 12):
    """Nodes (m,) and node states (n, m) for the next solve of a continuation, from an engine result.

    ``per_arc`` nodes evenly spaced in each arc (switching points excluded: the engine places
    them from ``p``), states from the result's dense output, so that the nodes the engine
    inserted for one step do not accumulate along the path.
    """
    x = arc_nodes(res.p[:ns], per_arc)
    return x, np.asarray(res.sol(x), float)


def strip_switch_nodes(x, y, p, ns: int):
    """Nodes ``x`` (m,) and states ``y`` (n, m) without the nodes at the switching points
    ``p[:ns]`` (the engine inserts those itself); the ends are kept."""
    sw = p[:ns]
    keep = np.ones(x.size, bool)
    for s in sw:
        keep &= np.abs(x - s) > 1e-12
    keep[0] = keep[-1] = True
    return x[keep], y[:, keep]
