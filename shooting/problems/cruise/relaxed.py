"""Discovery of the throttle arc structure from a relaxed (regularized) throttle.

The number and order of the burn arcs of the optimum need not be those of the seed.  The
bang-bang problem is therefore first replaced by its *relaxed* version, which has no arc
structure at all: at every point the vehicle mixes the engine-off
flight (throttle 0, its own alpha*_0) and the full-throttle flight (throttle 1, alpha*_1)
with weight s in [0, 1] (a relaxed, "chattering" control), and an entropy term
eps [s ln s + (1 - s) ln(1 - s)] is added to the running cost:

    H_eps = (1 - s) H~(alpha*_0, 0) + s H~(alpha*_1, 1) + eps [s ln s + (1 - s) ln(1 - s)].

Its minimum over s is unique and smooth,

    s(tau) = 1 / (1 + exp(Delta / eps)),  Delta = H~(alpha*_1, 1) - H~(alpha*_0, 0)

(Delta is the switching function of :meth:`~shooting.problems.cruise.ocp.CruiseOCP.switching_function`),
and by the envelope theorem the costates obey lam~' = -[(1 - s) dH~_0/dx~ + s dH~_1/dx~].  The
relaxed TPBVP is a single-arc problem with the same boundary conditions as the bang-bang one.
It is solved from the seed at a large eps and continued toward eps -> 0; the burn arcs are
where s > 1/2, the switching points where Delta crosses zero.  A stretch where s stays strictly
between 0 and 1 while eps shrinks (Delta ~ 0 on an interval) is a singular-arc candidate and is
reported as such.  The structure found is then polished as the exact bang-bang problem with its
switching points as unknowns (:func:`shooting.problems.cruise.solve_case`, ``route="relaxed"``).
"""
from __future__ import annotations

import dataclasses
import functools
import time
from dataclasses import dataclass

import numpy as np
from scipy.interpolate import interp1d
from scipy.special import expit

from ...engine import Telemetry, solve_bvp
from ...errors import InputError
from .ocp import CruiseOCP, arc_nodes
from .seed import augmented_seed_states, costate_seed
from .shoot import ENGINE_OPTIONS, X_NAME
from .telemetry import relaxed_physical, with_physical

__all__ = ["RelaxedCruise", "relaxed_guess", "solve_relaxed", "arc_structure", "discover_arcs",
           "probe_structure", "EPS_SCHEDULE", "ARC_NAMES"]

#: eps path of the continuation, relative to max |Delta| along the seed
EPS_SCHEDULE = (0.3, 0.1, 0.03, 0.01, 0.003)
#: a throttle strictly inside (S_LOW, 1 - S_LOW) counts as intermediate
S_LOW = 0.05
#: names of the bang-bang arcs by throttle
ARC_NAMES = {0.0: "coast", 1.0: "burn"}


@dataclass(frozen=True)
class RelaxedCruise:
    """The relaxed, entropy-regularized cruise problem (single arc).

    Parameters
    ----------
    ocp : CruiseOCP
        The bang-bang problem whose model, scales, mass and energy-level constraint are used
        (its throttle arcs are ignored; ``free_range`` is not supported here).
    eps : float
        Regularization weight, in units of the scaled Hamiltonian H~.
    """

    ocp: CruiseOCP
    eps: float

    def __post_init__(self):
        if not (self.eps > 0.0 and np.isfinite(self.eps)):
            raise InputError("eps", f"{self.eps!r}", "a finite number > 0")
        if self.ocp.free_range:
            raise InputError("free_range", "the relaxed problem keeps r_f fixed", "free_range=False")

    def controls(self, Y, p):
        """Relaxed controls at augmented states ``Y`` (n, m).

        Returns
        -------
        s : ndarray (m,)   throttle weight
        alpha_off, alpha_on : ndarray (m,)   alpha* (deg) of the two flights
        Delta : ndarray (m,)   switching function
        """
        Delta, a0, a1 = self.ocp.switching_function(Y, p)
        return expit(-Delta / self.eps), a0, a1, Delta

    def rhs(self, Y, p):
        """dY/dtau (n, m): the s-weighted mixture of the two flights' state and costate rates."""
        Y = np.asarray(Y, float)
        m = Y.shape[1]
        s, a0, a1, _ = self.controls(Y, p)
        F0 = self.ocp.rhs(Y, np.zeros(m), p, alpha=a0)
        F1 = self.ocp.rhs(Y, np.ones(m), p, alpha=a1)
        return F0 + s * (F1 - F0)

    def fun(self, x, Y, p):
        """Engine/scipy right-hand side ``fun(x, y, p)``."""
        return self.rhs(Y, p)


def _intermediate_fraction(s) -> float:
    """Fraction of the samples ``s`` of the throttle strictly inside (S_LOW, 1 - S_LOW)."""
    return float(np.mean((s > S_LOW) & (s < 1.0 - S_LOW)))


def _single_arc(ocp: CruiseOCP) -> CruiseOCP:
    return dataclasses.replace(ocp, throttle=(0.0,))


def relaxed_guess(ocp: CruiseOCP, seed, p_seed, n_nodes: int = 41, terminal: str = "periodic"):
    """Nodes (tau, (m,)), node states (n, m) and parameters [nu] of the relaxed problem from a seed.

    The costates are the least-squares fit along the seed
    (:func:`shooting.problems.cruise.seed.costate_seed`, with the seed's bang-bang throttle),
    ``p_seed`` the bang-bang problem's parameters (switching points, nu).
    """
    lam0, nu, lam, info = costate_seed(ocp, seed, p_seed, terminal=terminal)
    tau = seed.r / seed.r_f
    Y = augmented_seed_states(ocp, seed, lam)
    t_u, first = np.unique(tau, return_index=True)  # the seed grid repeats the switching points
    x = np.linspace(0.0, 1.0, n_nodes)
    y = interp1d(t_u, Y[:, first], axis=1, kind="linear")(x)
    p = np.array([nu]) if ocp.i_nu is not None else np.zeros(0)
    return x, y, p, info


def _bc_single(ocp_single, bc_factory):
    bc = bc_factory(ocp_single)

    def bc1(ya, yb, p):  # single-arc problem: no switching points
        return bc(ya, yb, p, np.zeros((ya.size, 0)))
    return bc1


def solve_relaxed(ocp: CruiseOCP, bc_factory, x, y, p, eps_abs, *, tol: float = 1e-8, max_iter: int = 40,
                  sinks=None, name: str = "relaxed", log=None, method: str = "newton"):
    """Continue the relaxed problem through the eps values ``eps_abs`` (decreasing).

    ``bc_factory(ocp_single)`` gives the bang-bang boundary conditions ``bc(ya, yb, p, ys)`` of the
    single-arc problem (e.g. ``lambda o: periodic_bc(o, "gamma0")``).  Each step starts from the
    previous solution; a failed step ends the path (the last converged eps is kept).  ``method``:
    the engine's root solver ("newton", "hybr", "lm").

    Returns
    -------
    steps : list of dict   eps, success, iterations, message, intermediate_fraction
    last : (RelaxedCruise, engine result) or None   the last converged solve
    """
    o1 = _single_arc(ocp)
    bc = _bc_single(o1, bc_factory)
    steps, last = [], None
    for eps in eps_abs:
        prob = RelaxedCruise(o1, float(eps))
        t0 = time.perf_counter()
        tel = Telemetry(sinks=with_physical(sinks, functools.partial(relaxed_physical, prob)),
                        state_names=o1.state_names, x_name=X_NAME, name=f"{name} eps={eps:.3g}",
                        model=o1.cfg.as_dict(), problem={"case": name, "relaxed_eps": float(eps)})
        r = solve_bvp(prob.fun, bc, x, y, p, tol=tol, bc_tol=tol, max_iter=max_iter, telemetry=tel,
                      method=method, **ENGINE_OPTIONS)
        step = dict(eps=float(eps), success=bool(r.success), iterations=int(r.niter), message=r.message,
                    time_s=time.perf_counter() - t0)
        if log:
            log(f"{name}: relaxed throttle eps = {eps:.3g}: {'converged' if r.success else 'FAILED'} "
                f"in {r.niter} iterations")
        if not r.success:
            steps.append(step)
            break
        tt = np.linspace(0.0, 1.0, 2001)
        s = prob.controls(r.sol(tt), r.p)[0]
        step["intermediate_fraction"] = _intermediate_fraction(s)
        steps.append(step)
        last = (prob, r)
        x, y, p = r.x, r.y, r.p
    return steps, last


def arc_structure(prob: RelaxedCruise, sol, p, n_samples: int = 4001) -> dict:
    """Burn arcs and switching points of a converged relaxed solution.

    Returns
    -------
    dict with ``throttle`` (tuple of 0.0 / 1.0 per arc), ``switches_tau`` (interior switching
    points, zeros of Delta by linear interpolation), ``burn_fraction`` (of the range),
    ``intermediate_fraction`` (range fraction with S_LOW < s < 1 - S_LOW) and the sampled
    ``tau``, ``s``, ``Delta``.
    """
    tau = np.linspace(0.0, 1.0, n_samples)
    s, _, _, D = prob.controls(sol(tau), p)
    burn = s > 0.5
    idx = np.flatnonzero(burn[1:] != burn[:-1])
    sw = [float(tau[i] - D[i] * (tau[i + 1] - tau[i]) / (D[i + 1] - D[i])) for i in idx]
    throttle = [1.0 if burn[0] else 0.0]
    for _ in idx:
        throttle.append(1.0 - throttle[-1])
    return dict(throttle=tuple(throttle), switches_tau=sw, burn_fraction=float(np.mean(burn)),
                intermediate_fraction=_intermediate_fraction(s), tau=tau, s=s, Delta=D)


def _singular_candidate(fractions) -> bool:
    """A singular-arc candidate: the intermediate-throttle fraction of the range does not shrink
    with eps (more than 2 % of the range, and less than a 40 % drop over the last eps step)."""
    fr = list(fractions)
    return bool(len(fr) >= 2 and fr[-1] > 0.02 and fr[-1] > 0.6 * fr[-2])


def probe_structure(ocp: CruiseOCP, res, bc_factory, schedule=(0.1, 0.03, 0.01, 0.003), n_nodes: int = 41,
                    tol: float = 1e-8, max_iter: int = 30, method: str = "newton") -> dict:
    """The relaxed throttle started from a converged bang-bang solution ``res`` of ``ocp``.

    Says whether the arcs of that solution survive relaxation and whether the throttle stays
    intermediate as eps shrinks (a singular-arc candidate), e.g. where a continuation stalls.

    Returns
    -------
    dict: ``success``, ``throttle``, ``switches_tau``, ``intermediate_fraction`` (per eps),
    ``singular_arc``, ``message``.
    """
    x = np.linspace(0.0, 1.0, n_nodes)
    y = np.asarray(res.sol(x), float)
    p_bb = np.asarray(res.p, float)
    scale = float(np.max(np.abs(ocp.switching_function(y, p_bb)[0])))
    p = np.array([ocp.nu(p_bb)]) if ocp.i_nu is not None else np.zeros(0)
    o = dataclasses.replace(ocp, free_range=False, r_f_m=float(ocp.r_f(p_bb)))
    steps, last = solve_relaxed(o, bc_factory, x, y, p, [f * scale for f in schedule], tol=tol, max_iter=max_iter,
                                name="probe", method=method)
    if last is None:
        return dict(success=False, message=f"the relaxed problem did not converge: {steps[0]['message']}")
    st = arc_structure(last[0], last[1].sol, last[1].p)
    fr = [s_["intermediate_fraction"] for s_ in steps if s_["success"]]
    singular = _singular_candidate(fr)
    arcs = ", ".join(ARC_NAMES[t] for t in st["throttle"])
    msg = (f"the relaxed throttle there gives the arcs ({arcs}), intermediate on "
           f"{100 * fr[-1]:.0f} % of the range at eps = {schedule[len(fr) - 1]:g} max|Delta|")
    if singular:
        msg += ": a singular-arc candidate (Delta ~ 0 on an interval)"
    return dict(success=True, throttle=st["throttle"], switches_tau=st["switches_tau"], intermediate_fraction=fr,
                singular_arc=singular, message=msg)


def discover_arcs(ocp: CruiseOCP, seed, p_seed, bc_factory, *, terminal: str = "periodic",
                  schedule=EPS_SCHEDULE, n_nodes: int = 41, nodes_per_arc: int = 10, tol: float = 1e-8,
                  max_iter: int = 40, log=None, name: str = "relaxed", sinks=None, method: str = "newton") -> dict:
    """Relaxed-throttle continuation from a seed, and the arc structure it finds.

    Parameters
    ----------
    ocp : CruiseOCP
        The bang-bang problem (model, mass, energy level; r_f fixed).
    seed : SeedTrajectory
    p_seed : ndarray
        The bang-bang parameters of the seed (switching points / r_f, nu) for the costate fit.
    bc_factory : callable
        ``bc_factory(ocp) -> bc(ya, yb, p, ys)`` (the boundary conditions, any arc structure).
    schedule : sequence of float
        eps values relative to max |Delta| along the seed's costate fit (decreasing).
    n_nodes : int
        Nodes of the relaxed problem's initial mesh (uniform in tau).
    nodes_per_arc : int
        Nodes per arc of the bang-bang guess returned.
    tol, max_iter, method : engine tolerance, iteration budget and root solver of each relaxed solve.
    sinks : telemetry sink(s), optional
        Every relaxed solve of the eps path is streamed to them (one solve per eps).

    Returns
    -------
    dict: ``success``, ``message``, ``steps`` (the eps path), ``structure`` (:func:`arc_structure`
    at the last converged eps, without the sampled arrays), ``singular_arc`` (bool),
    ``x``, ``y``, ``p`` (the bang-bang guess: relaxed nodes, [switching points, nu]),
    ``throttle``, ``time_s``.
    """
    t0 = time.perf_counter()
    x, y, p, fit = relaxed_guess(ocp, seed, p_seed, n_nodes, terminal)
    D = ocp.switching_function(y, p_seed)[0]
    scale = float(np.max(np.abs(D)))
    eps_abs = [f * scale for f in schedule]
    steps, last = solve_relaxed(ocp, bc_factory, x, y, p, eps_abs, tol=tol, max_iter=max_iter, log=log, name=name,
                                sinks=sinks, method=method)
    out = dict(steps=steps, delta_scale=scale, costate_fit=fit)
    if last is None:
        out.update(success=False, message=f"the relaxed problem did not converge at eps = {eps_abs[0]:.3g}: "
                                          f"{steps[0]['message']}", time_s=time.perf_counter() - t0)
        return out
    prob, r = last
    st = arc_structure(prob, r.sol, r.p)
    fr = [s_["intermediate_fraction"] for s_ in steps if s_["success"]]
    singular = _singular_candidate(fr)
    ns = len(st["switches_tau"])
    # the bang-bang guess: nodes_per_arc nodes in each arc from the relaxed dense output (the
    # relaxed solve refines its mesh around the steep throttle transitions; the polish needs none)
    x_bb = arc_nodes(st["switches_tau"], nodes_per_arc)
    p_bb = np.concatenate([st["switches_tau"], np.asarray(r.p, float)])
    complete = steps[-1]["success"] and len(steps) == len(eps_abs)
    msg = (f"relaxed throttle continued to eps = {prob.eps:.3g} ({len(fr)} of {len(eps_abs)} steps): "
           f"{ns} switching points, arcs {st['throttle']}")
    if singular:
        msg += "; the throttle stays intermediate on an interval as eps shrinks: singular-arc candidate"
    out.update(success=bool(ns > 0 or st["burn_fraction"] in (0.0, 1.0)), complete=bool(complete), message=msg,
               structure={k: v for k, v in st.items() if k not in ("tau", "s", "Delta")}, singular_arc=singular,
               throttle=st["throttle"], x=x_bb, y=r.sol(x_bb), p=p_bb, eps_final=prob.eps,
               time_s=time.perf_counter() - t0)
    return out
