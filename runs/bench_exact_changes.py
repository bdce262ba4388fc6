"""The speed changes of the exact stage, one at a time, side by side in one process.

    python runs/bench_exact_changes.py [--out runs/out/bench_exact_changes] [--repeat 1]
                                       [--solves p1 p2 p1-us1976 p1-floquet] [--variants ...]

Variants, each adding one change to the one before (module switches, so that the same process
runs all of them; the order alternates between rounds, so that a change of the machine's load
hits every variant):

* ``before``: alpha* iterations on the complex step of dH/dalpha (``ocp.ALPHA_NEWTON =
  "complex"``), the rates of the right-hand side from a second model evaluation
  (``ocp.SHARED_TERMS = False``), the engine's central-difference Jacobian (``shoot.JACOBIAN =
  "engine"``), the mean-Mach steps seeded with the last solution
  (``continuation.MEAN_MACH_PREDICTOR = "none"``), the r_f steps too
  (``continuation.RANGE_PREDICTOR = "none"``): the code before these changes;
* ``+alpha``: alpha* iterations in real arithmetic (``ALPHA_NEWTON = "real"``);
* ``+shared``: one model evaluation per right-hand side (``SHARED_TERMS = True``);
* ``+jacobian``: the Jacobian of the right-hand side assembled (``JACOBIAN = "assembled"``);
* ``+secant``: the secant predictor of the mean-Mach continuation (``"secant"``);
* ``+range-secant``: the secant predictor of the r_f continuations, in ln r_f, with the step
  aimed at the secant zero of R and the free-r_f solve seeded by interpolation
  (``RANGE_PREDICTOR = "secant"``).
* ``+early-stop``: ``+secant`` (the default r_f predictor, "none") with the engine's early stop
  of a Newton solve whose observed rate cannot reach tol within its budget (``solve_bvp``'s
  ``early_stop=True``, the default, in every solve of ``shoot.ENGINE_OPTIONS``); every other
  variant runs with ``early_stop=False``.
* ``+step-no-fallback``: ``+early-stop`` without the engine's fallback in the continuation steps
  (``continuation.STEP_FALLBACK = False``, the default; every other variant runs with True).
* ``+corrector``: ``+step-no-fallback`` with the continuation steps solved as correctors
  (``continuation.STEP_CORRECTOR = True``, the default; ``solve_bvp(..., corrector=True)``: a step
  fails at once when damped Newton shows it will not converge; every other variant runs with False).

Solves: ``p1`` the seed route of P1; ``p2`` the route of P2 from P1 (model change, re-phasing,
mean-Mach continuation); ``p2-compare``, ``p3-compare`` the comparison of P2 (P3) with its
parameterized optimum (:func:`~shooting.problems.cruise.compare.compare_with_parameterized`:
continuations to its energy level, the smooth-model comparison, the re-solve under the 1976
standard at that level); ``p1-us1976`` P1's re-solve under the 1976 standard; ``p1-floquet`` the
assessment and Floquet multipliers of P1 (right-hand side evaluations only); ``p1-free-range``,
``p2-free-range``, ``p3-free-range`` the free-r_f variants (continuation in r_f from the
fixed-r_f solution, :func:`~shooting.problems.cruise.solve_free_range`); ``p4`` P4's default
route from P3 with its minimum over r_f (the free-r_f extremal the route reaches is a maximum of
J over r_f: continuation in r_f from both sides).  P2 and P3 are solved once, by the default
routes, when a solve needs them.  Per solve and variant: seconds, iterations, residual
evaluations, Jacobians, status, J (and r_f); the speed-up of each variant against the first one
run and against the variant before it.  Writes ``bench_exact_changes.json``; prints a Markdown
table.  Times only, no assertion.
"""
from __future__ import annotations

import argparse
import json
import os
import time

import numpy as np

VARIANTS = {"before": ("complex", False, "engine", "none", "none", False, True, False),
            "+alpha": ("real", False, "engine", "none", "none", False, True, False),
            "+shared": ("real", True, "engine", "none", "none", False, True, False),
            "+jacobian": ("real", True, "assembled", "none", "none", False, True, False),
            "+secant": ("real", True, "assembled", "secant", "none", False, True, False),
            "+range-secant": ("real", True, "assembled", "secant", "secant", False, True, False),
            "+early-stop": ("real", True, "assembled", "secant", "none", True, True, False),
            "+step-no-fallback": ("real", True, "assembled", "secant", "none", True, False, False),
            "+corrector": ("real", True, "assembled", "secant", "none", True, False, True)}


def _set(variant):
    from shooting.problems.cruise import continuation, ocp, shoot

    (ocp.ALPHA_NEWTON, ocp.SHARED_TERMS, shoot.JACOBIAN, continuation.MEAN_MACH_PREDICTOR,
     continuation.RANGE_PREDICTOR, early, continuation.STEP_FALLBACK, continuation.STEP_CORRECTOR) = VARIANTS[variant]
    shoot.ENGINE_OPTIONS["early_stop"] = early


def _route(name, prev, seeds):
    from shooting.models.config import DEFAULT
    from shooting.problems.cruise.routes import ROUTES, CaseSetup, case_setup, route_function

    case, cfg, sp, seed, d0, t = case_setup(name, DEFAULT, None, None, seeds)
    r = route_function(ROUTES[name])(CaseSetup(name, case, cfg, sp, seed, d0, t, prev=prev))
    return r.ocp, r.res, r.steps


def _engine_row(ocp, res, steps):
    """The final solve of a route, and its mean-Mach continuation: solves, failed ones, iterations."""
    from shooting.problems.cruise.shoot import J_of

    return dict(status=int(res.status), success=bool(res.success), niter=int(res.niter), nfev=int(res.nfev),
                njev=int(getattr(res, "njev", 0) or 0), J_kg_m=J_of(ocp, res) if res.success else None,
                continuation_solves=len(steps), continuation_failed=sum(not ok for _, ok, _ in steps),
                continuation_iterations=sum(it for _, _, it in steps))


def _us1976(prev):
    from shooting.problems.cruise import CASES
    from shooting.problems.cruise.compare import resolve_us1976
    from shooting.problems.cruise.result import CruiseResult

    out = CruiseResult(dict(prev))
    res = prev["engine"]
    resolve_us1976(out, prev["ocp"], res, np.asarray(res.p, float), CASES[prev["case"]], 1e-10, 40, None,
                   prev["case"], 0)
    u = out["us1976"]
    return dict(status=0 if u["success"] else 3, success=u["success"], niter=u["iterations"], nfev=None, njev=None,
                J_kg_m=u.get("J_kg_m"))


def _compare(prev):
    from shooting.problems.cruise.compare import compare_with_parameterized

    out = compare_with_parameterized(prev)
    ok = bool(out.get("success"))
    return dict(status=0 if ok else 4, success=ok, niter=None, nfev=None, njev=None,
                J_kg_m=out.get("J_exact_us1976_kg_m"), message=str(out.get("message", ""))[:160],
                J_exact_smooth_kg_m=out.get("J_exact_smooth_kg_m"),
                J_smooth_model_kg_m=(out.get("smooth") or {}).get("J_exact_kg_m"))


def _floquet(prev):
    from shooting.problems.cruise import CASES
    from shooting.problems.cruise.assess import assess
    from shooting.problems.cruise.floquet import cruise_floquet
    from shooting.problems.cruise.result import CruiseResult

    out = CruiseResult(dict(prev))
    res = prev["engine"]
    assess(out, prev["ocp"], res.y[:, 0], np.asarray(res.p, float), CASES[prev["case"]])
    fq = cruise_floquet(prev["ocp"], res)
    return dict(status=int(out["status"]), success=bool(fq["success"]), niter=None, nfev=None, njev=None,
                J_kg_m=out["J_kg_m"], max_modulus=fq["state"]["max_modulus"])


def _range_row(out):
    """A free-r_f result (or a case with r_f free): final solve, r_f, and every r_f path's solves."""
    paths = [out.get("range_continuation", {}).get("steps", [])]
    paths += [c["steps"] for c in (out.get("r_f_second_order") or {}).get("continuations", [])]
    steps = [st for path in paths for st in path[1:] if "probe" not in st]  # not the start, not the probe
    ok = bool(out.get("success"))
    return dict(status=int(out["status"]), success=ok, niter=int(out.get("iterations", 0)),
                nfev=int(out.get("nfev", 0)), njev=None, J_kg_m=out.get("J_kg_m") if ok else None,
                r_f_m=out.get("r_f_m") if ok else None, message=out.get("message", "")[:160],
                continuation_solves=len(steps), continuation_failed=sum(not st["success"] for st in steps),
                continuation_iterations=sum(st["iterations"] for st in steps))


def run_one(kind, sols, seeds):
    from shooting.problems.cruise import solve_case, solve_free_range

    p1 = sols["periodic-P1"]
    if kind == "p1":
        return _engine_row(*_route("periodic-P1", None, seeds))
    if kind == "p2":
        return _engine_row(*_route("periodic-P2", p1, seeds))
    if kind == "p1-us1976":
        return _us1976(p1)
    if kind.endswith("-compare"):
        return _compare(sols["periodic-" + kind.split("-")[0].upper()])
    if kind == "p1-floquet":
        return _floquet(p1)
    if kind.endswith("-free-range"):
        name = "periodic-" + kind.split("-")[0].upper()
        return _range_row(solve_free_range(name, prev=sols[name]))
    if kind == "p4":
        return _range_row(solve_case("periodic-P4", both_atmospheres=False, floquet=False, seed_cache=seeds,
                                     solution_cache={"periodic-P3": sols["periodic-P3"]}))
    raise ValueError(kind)


def bench(solves, repeat, names=None):
    """Rows (one per solve, variant and round)."""
    from shooting.problems.cruise import solve_case

    from shooting.problems.cruise import continuation, ocp, shoot

    defaults = (ocp.ALPHA_NEWTON, ocp.SHARED_TERMS, shoot.JACOBIAN, continuation.MEAN_MACH_PREDICTOR,
                continuation.RANGE_PREDICTOR, dict(shoot.ENGINE_OPTIONS), continuation.STEP_FALLBACK,
                continuation.STEP_CORRECTOR)
    seeds, sols = {}, {}
    names = list(names or VARIANTS)
    _set(names[0])
    # the starts: P1 (p2, us1976, floquet, p1-free-range), and P2, P3 by the default routes when needed
    need = {"periodic-P1"}
    if any(k.startswith("p2-") for k in solves):
        need.add("periodic-P2")
    if any(k in ("p3-free-range", "p4", "p3-compare") for k in solves):
        need |= {"periodic-P2", "periodic-P3"}
    for name in ("periodic-P1", "periodic-P2", "periodic-P3"):
        if name in need:
            sols[name] = solve_case(name, both_atmospheres=False, seed_cache=seeds, solution_cache=dict(sols),
                                    floquet=False)
            print(name, sols[name]["status"], sols[name].get("J_kg_m"), flush=True)
    rows = []
    for rnd in range(repeat):
        for v in (names if rnd % 2 == 0 else names[::-1]):
            _set(v)
            for kind in solves:
                t0 = time.perf_counter()
                row = run_one(kind, sols, seeds)
                rows.append(dict(solve=kind, variant=v, round=rnd, seconds=time.perf_counter() - t0, **row))
                print(rows[-1], flush=True)
    (ocp.ALPHA_NEWTON, ocp.SHARED_TERMS, shoot.JACOBIAN, continuation.MEAN_MACH_PREDICTOR,
     continuation.RANGE_PREDICTOR, engine_options, continuation.STEP_FALLBACK,
     continuation.STEP_CORRECTOR) = defaults  # the defaults again
    shoot.ENGINE_OPTIONS.clear()
    shoot.ENGINE_OPTIONS.update(engine_options)
    return rows


def summary(rows):
    """Per solve and variant: seconds (summed over rounds), speed-ups, J (and r_f) difference to the
    first variant run."""
    out = {}
    variants = list(dict.fromkeys(r["variant"] for r in rows if r["round"] == 0))
    for kind in dict.fromkeys(r["solve"] for r in rows):
        d, prev_t = {}, None
        base = [r for r in rows if r["solve"] == kind and r["variant"] == variants[0]]
        for v in VARIANTS:
            rs = [r for r in rows if r["solve"] == kind and r["variant"] == v]
            if not rs:
                continue
            t = sum(r["seconds"] for r in rs)
            J0, J = base[0]["J_kg_m"], rs[0]["J_kg_m"]
            rf0, rf = base[0].get("r_f_m"), rs[0].get("r_f_m")
            d[v] = dict(seconds=t, speedup_vs_before=sum(r["seconds"] for r in base) / t,
                        speedup_vs_previous=None if prev_t is None else prev_t / t,
                        niter=rs[0]["niter"], nfev=rs[0]["nfev"], njev=rs[0]["njev"],
                        continuation=[rs[0].get(f"continuation_{k}") for k in ("solves", "failed", "iterations")],
                        same_status=all(r["status"] == base[0]["status"] for r in rs),
                        J_rel_diff=None if not (J0 and J) else abs(J / J0 - 1),
                        r_f_rel_diff=None if not (rf0 and rf) else abs(rf / rf0 - 1))
            prev_t = t
        out[kind] = d
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=os.path.join("runs", "out", "bench_exact_changes"))
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--solves", nargs="*", default=["p1", "p2", "p1-us1976", "p1-floquet"])
    ap.add_argument("--variants", nargs="*", default=list(VARIANTS), choices=list(VARIANTS),
                    help="the variants to run (the first is the reference of the speed-ups)")
    a = ap.parse_args(argv)
    os.makedirs(a.out, exist_ok=True)
    t0, load0 = time.perf_counter(), os.getloadavg()
    rows = bench(a.solves, a.repeat, a.variants)
    s = summary(rows)
    with open(os.path.join(a.out, "bench_exact_changes.json"), "w") as fh:
        json.dump(dict(rows=rows, summary=s, wall_s=time.perf_counter() - t0, load_before=load0,
                       load_after=os.getloadavg()), fh, indent=1)
    print(f"(reference of the speed-ups: {a.variants[0]})")
    print("| solve | variant | seconds | x vs first | x vs previous | iterations | Jacobians "
          "| continuation solves / failed / iterations | J rel. diff | r_f rel. diff | same status |\n"
          "|---|---|---|---|---|---|---|---|---|---|---|")
    for k, d in s.items():
        for v, r in d.items():
            prev = "-" if r["speedup_vs_previous"] is None else f"{r['speedup_vs_previous']:.2f}"
            rel = "-" if r["J_rel_diff"] is None else f"{r['J_rel_diff']:.1e}"
            rrel = "-" if r["r_f_rel_diff"] is None else f"{r['r_f_rel_diff']:.1e}"
            cont = "-" if r["continuation"][0] is None else " / ".join(str(c) for c in r["continuation"])
            print(f"| {k} | {v} | {r['seconds']:.1f} | {r['speedup_vs_before']:.2f} | {prev} | {r['niter']} "
                  f"| {r['njev']} | {cont} | {rel} | {rrel} | {r['same_status']} |")


if __name__ == "__main__":
    main()
