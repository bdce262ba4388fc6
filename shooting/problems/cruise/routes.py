"""How each exact case is reached: one function per route, chosen from a table.

A route takes the prepared case (:class:`CaseSetup`) and returns what it :class:`Reached`: the
problem solved, the engine result and its boundary conditions (or, for the glide and a failed
discovery, the final result).  :data:`ROUTES` gives each case its default route:

* ``"seed"``: the bang-bang problem from the case's own parameterized seed, in its arc structure;
* ``"relaxed"``: the arc structure discovered from the seed by the relaxed-throttle continuation
  (:mod:`~shooting.problems.cruise.relaxed`), then polished as the bang-bang problem;
* another case's name: continuation from that case's converged solution (constant to variable
  speed of sound, constant to varying mass, fixed to free r_f), then in the mean Mach number
  down to this case's seed level (docs/cruise_tpbvp.md, "How each case is reached (routes)");
* ``"glide"``: the damped case, whose minimum is a zero-fuel glide (docs/model.md, "P5 is degenerate").
"""
from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field

import numpy as np

from ...errors import InputError
from ...models.config import ModelConfig
from ...models.dynamics import air
from ...models.energy import ke_pe_ratio
from ..cases import case_config
from ..averages import range_mean
from .assess import histories_extremes, seed_energy, steady_at
from .cases import CASES, DEFAULT_PHASE, CruiseCase, paper_refs
from .conditions import damped_bc, damped_ends, integrate_solution, periodic_bc
from .continuation import continuation_mean_mach
from .glide import solve_glide
from .ocp import R_REF_M, CruiseOCP
from .relaxed import discover_arcs
from .result import MESSAGES, CruiseResult, CruiseStatus
from .seed import SeedTrajectory, guess_from_seed, initial_p, ocp_for, prepare_seed, rotate_to_burn
from .shoot import engine_solve, strip_switch_nodes

__all__ = ["ROUTES", "ROUTE_FUNCTIONS", "CaseSetup", "Reached", "SolveOptions", "case_setup", "check_route",
           "route_function", "base_result", "rotate_to_switch"]

#: the default route of each case
ROUTES = {"periodic-P1": "seed", "periodic-P2": "periodic-P1", "periodic-P3": "periodic-P2",
          "periodic-P4": "periodic-P3", "damped-P5": "glide"}


@dataclass(frozen=True)
class SolveOptions:
    """Numerical options of a case's solves.

    tol : engine tolerance (scaled continuity defects and boundary residuals);
    max_iter : engine iterations of a solve from a seed; nodes_per_arc : nodes of a seed guess;
    verbose : engine verbosity; method : the engine's root solver of every solve ("newton",
    "hybr", "lm").
    """

    tol: float = 1e-10
    max_iter: int = 40
    nodes_per_arc: int = 10
    verbose: int = 0
    method: str = "newton"


@dataclass
class CaseSetup:
    """A case prepared for its route: model, seed, options, and what the route may use."""

    name: str
    case: CruiseCase
    cfg: ModelConfig  #: the case's model, smooth atmosphere
    params: dict  #: the seed's parameter set (repaired for periodic cases)
    seed: SeedTrajectory
    defect0: float  #: |M(r_f) - M(0)| of the unrepaired set
    t_seed: float  #: seed preparation time, s
    opts: SolveOptions = field(default_factory=SolveOptions)
    phase: str | None = None  #: the phase asked for (None: the route's default)
    sinks: object = None
    log: object = None
    perturb: object = None
    prev: CruiseResult | None = None  #: the solution a continuation route starts from

    @property
    def m0(self) -> float:
        return self.cfg.vehicle.mass0_kg


@dataclass
class Reached:
    """What a route reached: the problem, its engine result and boundary conditions, the phase."""

    ocp: CruiseOCP | None = None
    res: object = None
    bc: object = None
    phase: str | None = None
    fit: dict | None = None  #: the seed's costate-fit report
    steps: list = field(default_factory=list)  #: the mean-Mach continuation (M_bar, success, iterations)
    disc: dict | None = None  #: the relaxed-throttle discovery
    final: CruiseResult | None = None  #: a complete result (the route needs no further stage)


def case_setup(name: str, base: ModelConfig, params, free_range, seed_cache) -> tuple:
    """``(case, cfg, params, seed, defect0, t_seed)`` of a case (seeds memoized in ``seed_cache``)."""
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


def base_result(s: CaseSetup, **fields) -> CruiseResult:
    """The fields every result of a case has (case, seed, model, paper references), and ``fields``."""
    return CruiseResult(case=s.name, kind=s.case.kind, seed_trajectory=s.seed, seed_params=s.params,
                        seed_time_s=s.t_seed, atmosphere="smooth", model=s.cfg.as_dict(), seed_J_kg_m=s.seed.J_kg_m,
                        seed_periodicity_defect=float(s.defect0), paper=paper_refs(s.case), **fields)


# ------------------------------------------------------------------------------------------
# the routes
# ------------------------------------------------------------------------------------------
def route_seed(s: CaseSetup) -> Reached:
    """The bang-bang problem from the case's own seed (periodic: rotated to the burn for phase "switch")."""
    seed, case = s.seed, s.case
    if case.kind == "periodic":
        phase = s.phase or DEFAULT_PHASE[s.name]
        if phase == "switch":
            seed = rotate_to_burn(seed, s.m0)
        ocp = ocp_for(case, s.cfg, seed, s.m0, (1.0, 0.0) if phase == "switch" else (0.0, 1.0, 0.0))
        bc, terminal = periodic_bc(ocp, phase), "periodic"
    else:
        phase = s.phase
        ocp = ocp_for(case, s.cfg, seed, s.m0)
        bc, terminal = damped_bc(ocp, *damped_ends(s.params, seed, s.cfg)), "free_mass"
    x, y, p, fit = guess_from_seed(ocp, seed, initial_p(ocp, seed), s.opts.nodes_per_arc, terminal)
    if s.perturb is not None:
        x, y, p = s.perturb(x, y, p)
    res = engine_solve(ocp, bc, x, y, p, s.opts.tol, s.opts.max_iter, s.sinks, s.name, s.opts.verbose,
                       method=s.opts.method)
    return Reached(ocp=ocp, res=res, bc=bc, phase=phase, fit=fit)


def discovery_summary(disc: dict) -> dict:
    """The JSON-able part of :func:`~.relaxed.discover_arcs`'s result."""
    keys = ("success", "complete", "message", "steps", "structure", "singular_arc", "throttle", "eps_final",
            "delta_scale", "time_s")
    return {k: disc[k] for k in keys if k in disc}


def route_relaxed(s: CaseSetup) -> Reached:
    """The arcs discovered by the relaxed-throttle continuation from the seed, polished as the
    bang-bang problem.  The crest is at r = 0 (phase "gamma0", also for varying mass, where
    m(0) = m0 breaks the shift symmetry only weakly and a free phase leaves Newton ill-conditioned)."""
    t0 = time.perf_counter()
    phase = s.phase or "gamma0"
    ocp0 = ocp_for(s.case, s.cfg, s.seed, s.m0)
    ocp_fixed = dataclasses.replace(ocp0, free_range=False)
    disc = discover_arcs(ocp_fixed, s.seed, initial_p(ocp_fixed, s.seed), lambda o: periodic_bc(o, phase),
                         log=s.log, name=s.name, sinks=s.sinks, method=s.opts.method)
    if not disc["success"]:
        steps = disc.get("steps", [])
        out = base_result(s, route="relaxed", solve_time_s=time.perf_counter() - t0,
                          iterations=sum(st["iterations"] for st in steps), nfev=0, continuation=[],
                          seed=dict(params=s.params, mean_mach=s.seed.mean_mach, repaired=True),
                          arc_discovery=discovery_summary(disc), status=CruiseStatus.NOT_CONVERGED, success=False,
                          optimal=False, message=MESSAGES[CruiseStatus.NOT_CONVERGED].format(detail=disc["message"]))
        return Reached(final=out)
    ocp = dataclasses.replace(ocp0, throttle=disc["throttle"])
    x, y, p = disc["x"], disc["y"], disc["p"]
    if ocp.free_range:
        p = np.concatenate([p, [s.seed.r_f / R_REF_M]])
    if s.perturb is not None:
        x, y, p = s.perturb(x, y, p)
    bc = periodic_bc(ocp, phase)
    res = engine_solve(ocp, bc, x, y, p, s.opts.tol, s.opts.max_iter, s.sinks, s.name, s.opts.verbose,
                       method=s.opts.method)
    return Reached(ocp=ocp, res=res, bc=bc, phase=phase, disc=disc)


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
    x, y = strip_switch_nodes(t, Yr, ps, 1)
    return o, x, y, ps


def _adapt(prev: CruiseResult, ocp_new: CruiseOCP):
    """Initial guess for ``ocp_new`` (same arcs) from a converged solution of another case
    (with varying mass the mass follows from the accumulated fuel, lam_m starts at 0)."""
    o, x, y, p = prev["ocp"], prev.engine.x, prev.engine.y, prev["p"]
    x, y = strip_switch_nodes(x, y, p, o.n_switch)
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


def _mean_mach_along(prev: CruiseResult, cfg: ModelConfig) -> float:
    """Range-mean Mach number of a solution's (h, V) history under another model ``cfg``."""
    h = prev["histories"]
    return range_mean(h["tau"], h["V_m_s"] / air(h["h_m"], cfg)[1], h["arc"])


def route_continued(s: CaseSetup) -> Reached:
    """From the converged solution ``s.prev`` of another case: 1. the new model at that solution's
    energy level, in its arcs and phase; 2. constant mass: re-phased so that the burn starts at
    r = 0 (a burn may then grow across the crest); 3. the mean Mach stepped to the seed's level."""
    prev, opts = s.prev, s.opts
    M_start = _mean_mach_along(prev, s.cfg)
    ocp = ocp_for(s.case, s.cfg, s.seed, s.m0, prev["ocp"].throttle)
    ocp = dataclasses.replace(ocp, mean_mach=M_start, r_f_m=prev["r_f_m"])
    x, y, p = _adapt(prev, ocp)
    if s.log:
        s.log(f"{s.name}: continuation from {prev['case']} (mean Mach {M_start:.4f} -> {s.seed.mean_mach:.4f})")
    phase = prev["phase"]
    res = engine_solve(ocp, periodic_bc(ocp, phase), x, y, p, opts.tol, opts.max_iter, None, s.name, opts.verbose,
                       method=opts.method)
    steps = [(M_start, bool(res.success), int(res.niter))]
    if res.success:
        if ocp.n_switch == 2 and not ocp.mass_varying:
            ocp, x, y, p = rotate_to_switch(ocp, res.y[:, 0], res.p)
            phase = "switch"
        else:
            x, y = strip_switch_nodes(res.x, res.y, res.p, ocp.n_switch)
            p = res.p
        ocp, res, more = continuation_mean_mach(ocp, phase, x, y, p, s.seed.mean_mach, opts.tol, opts.max_iter,
                                                verbose=opts.verbose, log=s.log, method=opts.method)
        steps += more
    bc = periodic_bc(ocp, phase)
    if res.success and s.sinks is not None:  # the final solve once more, logged
        xx, yy = strip_switch_nodes(res.x, res.y, res.p, ocp.n_switch)
        res = engine_solve(ocp, bc, xx, yy, res.p, opts.tol, opts.max_iter, s.sinks, s.name, opts.verbose,
                           method=opts.method)
    return Reached(ocp=ocp, res=res, bc=bc, phase=phase, steps=steps)


def route_glide(s: CaseSetup) -> Reached:
    """damped-P5: the zero-fuel glide that meets the end conditions (:func:`~.glide.solve_glide`);
    J = 0, reported with the energy drawn down and the energy-corrected J against steady cruise."""
    cfg, sp, seed = s.cfg, s.params, s.seed
    x0, h_f, gamma_f = damped_ends(sp, seed, cfg)
    ratio0 = ke_pe_ratio(x0[0], x0[1], cfg)
    t0 = time.perf_counter()
    g = solve_glide(cfg, x0, h_f, gamma_f, ratio0, sp["r_f_m"], seed=seed, sinks=s.sinks, method=s.opts.method)
    se = seed_energy(seed, cfg)
    out = base_result(s, route="glide", solve_time_s=time.perf_counter() - t0, iterations=g["iterations"], nfev=0,
                      continuation=[],
                      seed=dict(params=sp, mean_mach=seed.mean_mach, repaired=False, energy=se,
                                ke_pe_end_over_start=float(ke_pe_ratio(seed.h[-1], seed.V[-1], cfg) / ratio0)))
    if not g["success"]:
        out.update(status=CruiseStatus.NOT_CONVERGED, success=False, optimal=False,
                   message=MESSAGES[CruiseStatus.NOT_CONVERGED].format(detail=g["message"]))
        return Reached(final=out)
    hist = g["histories"]
    mach = range_mean(hist["r_m"], hist["mach"])
    steady = steady_at(cfg, cfg.vehicle.mass0_kg, True, mach, sp["r_f_m"])
    Jss, Jc = steady["J_ss_kg_m"], g["energy_corrected_J_kg_m"]
    saving = lambda J: None if Jss is None else 100.0 * (1.0 - J / Jss)  # noqa: E731
    out.update(status=CruiseStatus.DEGENERATE_GLIDE, success=True, optimal=True,
               message=MESSAGES[CruiseStatus.DEGENERATE_GLIDE], J_kg_m=0.0, energy_corrected_J_kg_m=Jc,
               periodicity_defect=g["terminal_defect"], energy=g["energy"], histories=hist, r_f_m=sp["r_f_m"],
               switches_m=[], r_u_m=None, r_d_m=None, mean_mach=mach, steady=steady, J_ss_kg_m=Jss,
               savings_pct=None if Jss is None else 100.0, energy_corrected_savings_pct=saving(Jc),
               seed_energy_corrected_savings_pct=saving(se["energy_corrected_J_kg_m"]),
               savings_vs_seed_pct=100.0, glide_alpha_law_deg=g["params"],
               checks=dict(terminal_defect=g["terminal_defect"], fuel_nonnegative_bound="J = 0 is the global minimum"),
               histories_max=histories_extremes(hist))
    return Reached(final=out)


#: route name -> route function (any case name: :func:`route_continued`)
ROUTE_FUNCTIONS = {"seed": route_seed, "relaxed": route_relaxed, "glide": route_glide}

#: the kind of case each route is for (None: both)
_ROUTE_KIND = {"seed": None, "relaxed": "periodic", "glide": "damped"}
_WRONG_KIND = {"relaxed": ("relaxed for the damped case (its minimum is a zero-fuel glide)", "glide"),
               "glide": ("glide for a periodic case", "seed, relaxed or a case name")}


def check_route(route: str, case: CruiseCase) -> None:
    """Raise InputError unless ``route`` exists and suits the kind of ``case``."""
    if route in CASES:
        if case.kind != "periodic":
            raise InputError("route", f"{route!r} for a damped case", "seed")
        return
    if route not in ROUTE_FUNCTIONS:
        raise InputError("route", f"unknown route {route!r}", " | ".join(list(ROUTE_FUNCTIONS) + list(CASES)))
    kind = _ROUTE_KIND[route]
    if kind is not None and case.kind != kind:
        raise InputError("route", *_WRONG_KIND[route])


def route_function(route: str):
    """The function of a route name (:data:`ROUTE_FUNCTIONS`, or :func:`route_continued` for a case)."""
    return route_continued if route in CASES else ROUTE_FUNCTIONS[route]
