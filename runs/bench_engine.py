"""Benchmark: shooting.engine.solve_bvp against scipy.integrate.solve_bvp at matched accuracy.

Both solvers get the same problems, guesses and (analytic) Jacobians in one run.
The accuracy of a solve is its error against the exact answer (period or
eigenvalue, or the max-norm error of the dense solution); for scipy the
loosest ``tol`` of a sweep that reaches the accuracy of ours is timed (if none
does, its most accurate one).  Times are the best of ``--repeat`` runs,
interleaved.  Writes ``runs/out/bench_engine.json``.  The problems are the engine's
test problems, ``tests/engine/engine_problems.py``.

Stiff rows (``--stiff-only`` runs just those): scipy's shock layer (eps 1e-3) and a boundary
layer (eps 1e-4) at scipy's defaults (tol 1e-3) for both solvers with each ``integrator``, and
scipy at the loosest tol reaching our error.

Stiff variants (``--stiff-variants``): the same stiff problems (analytic Jacobian, ``integrator``
auto and radau) with the Radau integrator's module switches (``_implicit.NEWTON_START``,
``_implicit.PHI_SCALE``) set one change at a time, interleaved in one process: ``zero+elementwise``
(the Newton iteration of each step started from zero, ``Phi``'s error per entry at ``rtol``: the
algorithm before), ``extrapolated+elementwise``, ``extrapolated+column`` (the default); the
ratio of each to the first.  Merged into the JSON as ``stiff_variant_rows``.

``--base DIR`` (stiff rows): also time an unchanged snapshot of the package (``DIR/shooting``,
imported as ``shooting_base``) in the same interleaved rounds: before and after side by side, with
fun calls, evaluations and nodes of each, and the ratio ``base / ours``.  ``--integrators auto``
and ``--jac-only`` keep the stiff rows short (the DOP853 and finite-difference rows take seconds).

Usage: ``python runs/bench_engine.py [--repeat 7] [--quick] [--stiff-only] [--stiff-variants]
[--base DIR] [--integrators auto,radau,dop853] [--jac-only]``
"""
from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # small dense algebra: threads only add noise

import argparse  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
import scipy  # noqa: E402
from scipy.integrate import solve_bvp as scipy_solve_bvp  # noqa: E402

from shooting.engine import solve_bvp  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "engine"))  # the test problems
import engine_problems as ex  # noqa: E402

OUT = Path(__file__).resolve().parent / "out" / "bench_engine.json"
SCIPY_TOLS = [1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10]


def _error(pr, res):
    """Error of a result against the exact answer (parameter if known, else the dense solution)."""
    if not res.success:
        return float("inf")
    if pr.p_exact is not None:
        return float(np.abs(np.asarray(res.p) - pr.p_exact).max())
    xx = np.linspace(pr.x[0], pr.x[-1], 401)
    return float(np.abs(res.sol(xx) - pr.exact(xx)).max())


class _Counted:
    def __init__(self, fn):
        self.fn, self.n = fn, 0

    def __call__(self, *a):
        self.n += 1
        return self.fn(*a)


def _ours(pr, rtol, jac=True):
    fun = _Counted(pr.fun)
    res = solve_bvp(fun, pr.bc, pr.x, pr.y, pr.p, fun_jac=pr.fun_jac if jac else None,
                    bc_jac=pr.bc_jac if jac else None, rtol=rtol, atol=rtol * 1e-2, tol=max(1e-12, rtol),
                    newton_tol="tol", steps_per_segment=1.0)  # matched accuracy: the integrator's rtol
    return res, fun.n


def _scipy(pr, tol, jac=True):
    fun = _Counted(pr.fun)
    res = scipy_solve_bvp(fun, pr.bc, pr.x, pr.y, pr.p, fun_jac=pr.fun_jac if jac else None,
                          bc_jac=pr.bc_jac if jac else None, tol=tol, max_nodes=200000)
    return res, fun.n


def _best_time(calls, repeat, clock=time.perf_counter):
    """Best time of each call on ``clock`` (wall time by default), interleaved over ``repeat`` rounds."""
    best = [float("inf")] * len(calls)
    for _ in range(repeat):
        for i, c in enumerate(calls):
            t = clock()
            c()
            best[i] = min(best[i], clock() - t)
    return best


PROBLEMS = {
    "van_der_pol_mu1 (periodic)": lambda: ex.van_der_pol(1.0, m=20),
    "kepler_e0.5 (periodic)": lambda: ex.kepler(0.5, m=12),
    "kepler_e0.5 near guess (periodic)": lambda: ex.kepler(0.5, m=12, guess="ellipse"),
    "kepler_e0 (periodic)": lambda: ex.kepler(0.0, m=12),
    "bratu_lam3": lambda: ex.bratu(3.0, m=10),
    "sturm_liouville": lambda: ex.sturm_liouville(m=10),
}


def bench_problem(name, make, rtols, repeat, jac=True):
    pr = make()
    rows = []
    for rtol in rtols:
        res, nfun = _ours(pr, rtol, jac)
        err = _error(pr, res)
        # loosest scipy tol that reaches our error
        chosen = None
        sweep = []
        for tol in SCIPY_TOLS:
            sres, snfun = _scipy(pr, tol, jac)
            serr = _error(pr, sres)
            sweep.append({"tol": tol, "error": serr, "success": bool(sres.success)})
            if sres.success and serr <= err:
                chosen = (tol, sres, snfun, serr)
                break
        matched = chosen is not None
        if chosen is None:
            ok = [s for s in sweep if s["success"]]
            tol = min(ok, key=lambda s: s["error"])["tol"] if ok else SCIPY_TOLS[-1]
            sres, snfun = _scipy(pr, tol, jac)
            chosen = (tol, sres, snfun, _error(pr, sres))
        tol, sres, snfun, serr = chosen
        t_ours, t_scipy = _best_time([lambda: _ours(pr, rtol, jac), lambda: _scipy(pr, tol, jac)], repeat)
        row = {
            "problem": name, "analytic_jacobians": jac,
            "ours": {"rtol": rtol, "time_s": t_ours, "error": err, "status": int(res.status),
                     "niter": int(res.niter), "nfev": int(res.nfev), "njev": int(res.njev),
                     "fun_calls": nfun, "nodes": int(res.x.size)},
            "scipy": {"tol": tol, "time_s": t_scipy, "error": serr, "status": int(sres.status),
                      "niter": int(sres.niter), "fun_calls": snfun, "nodes": int(sres.x.size),
                      "matched_accuracy": matched},
            "scipy_sweep": sweep,
            "time_ratio_scipy_over_ours": t_scipy / t_ours,
        }
        rows.append(row)
        print(f"{name:34s} jac={'y' if jac else 'n'} rtol={rtol:.0e}  ours {t_ours * 1e3:7.2f} ms err {err:8.1e} "
              f"it {res.niter:2d} nfev {res.nfev:3d} m {res.x.size:4d} | scipy tol={tol:.0e} "
              f"{t_scipy * 1e3:7.2f} ms err {serr:8.1e} it {sres.niter:2d} m {sres.x.size:5d}"
              f"{'' if matched else ' (not matched)'} | scipy/ours {t_scipy / t_ours:5.2f}")
    return rows


#: poor guesses (globalization): the mu = 1 cycle shape for larger mu; reference periods from
#: converged solves at rtol 1e-10 (ours and scipy's agree to 1e-8)
POOR_GUESSES = {
    "van_der_pol_mu3 from the mu1 cycle, T0 8.9": (lambda: ex.van_der_pol(3.0, m=20, period_guess=8.9), 8.8590955),
    "van_der_pol_mu5 from the mu1 cycle, T0 7.5": (lambda: ex.van_der_pol(5.0, m=20, period_guess=7.5), 11.6122307),
    "van_der_pol_mu5 from the mu1 cycle, T0 8.9": (lambda: ex.van_der_pol(5.0, m=20, period_guess=8.9), 11.6122307),
}


def _fallback_time(res):
    """Wall time from the first evaluation of the fallback to the end (None without fallback)."""
    if not res.fallback:
        return None
    first = next((h for h in res.history if h["n_nodes"] == res.fallback["nodes"]), None)
    return None if first is None else res.history[-1]["wall_time_s"] - first["wall_time_s"]


def bench_poor_guess(name, make, period, repeat, jac=True, max_iter=50):
    """Ours (defaults: Newton, then the hybr fallback when it fails) and scipy (tol 1e-6) from
    the same poor guess."""
    pr = make()

    def ours():
        return solve_bvp(**pr.args(jac), max_iter=max_iter)

    def theirs():
        return scipy_solve_bvp(pr.fun, pr.bc, pr.x, pr.y, pr.p, fun_jac=pr.fun_jac if jac else None,
                               bc_jac=pr.bc_jac if jac else None, tol=1e-6, max_nodes=200000)
    res, sres = ours(), theirs()
    t_ours, t_scipy = _best_time([ours, theirs], repeat)

    def err(r):
        return float(abs(r.p[0] - period)) if r.success else float("inf")
    row = {"problem": name, "analytic_jacobians": jac, "poor_guess": True,
           "ours": {"time_s": t_ours, "success": bool(res.success), "status": int(res.status),
                    "period": float(res.p[0]), "error": err(res), "niter": int(res.niter),
                    "nfev": int(res.nfev), "njev": int(res.njev), "nodes": int(res.x.size),
                    "max_iter": max_iter, "fallback": res.fallback,
                    "fallback_time_s": _fallback_time(res)},
           "scipy": {"tol": 1e-6, "time_s": t_scipy, "success": bool(sres.success), "status": int(sres.status),
                     "period": float(sres.p[0]), "error": err(sres), "niter": int(sres.niter),
                     "nodes": int(sres.x.size)},
           "time_ratio_scipy_over_ours": t_scipy / t_ours}
    fb = row["ours"]["fallback_time_s"]
    print(f"{name:44s} jac={'y' if jac else 'n'}  ours {t_ours * 1e3:8.1f} ms status {res.status} "
          f"T {res.p[0]:.7f} it {res.niter:3d} nfev {res.nfev:3d} m {res.x.size:4d}"
          f"{'' if fb is None else f' (fallback {fb:.2f} s)'} | scipy {t_scipy * 1e3:7.1f} ms "
          f"status {sres.status} T {sres.p[0]:.7f} m {sres.x.size:5d} | scipy/ours {t_scipy / t_ours:5.2f}")
    return row


def _stiff_problems():
    """(name, fun, fun_jac, bc, x, y, exact) of the stiff rows (tests/engine/test_stiff.py)."""
    import test_stiff as st
    out = []
    for eps in (1e-3,):
        fun, jac, exact = st.shock(eps)
        out.append((f"shock_layer eps={eps:g}", fun, jac, st.shock_bc, np.linspace(-1, 1, 5), exact))
    fun, jac, exact = st.layer(1e-4)
    out.append(("boundary_layer eps=1e-4", fun, jac, st.layer_bc, np.linspace(0, 1, 5), exact))
    return out


def load_snapshot(base):
    """``solve_bvp`` of the package snapshot ``base/shooting`` (``bench_overhead.load_snapshot``)."""
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from bench_overhead import load_snapshot as load

    return load(base)


def bench_stiff(repeat, integrators=("auto", "radau", "dop853"), base_solver=None, jacs=(True, False)):
    """Stiff rows: scipy's defaults (tol 1e-3) for both solvers, each of our integrators;
    and scipy at the loosest tol reaching our error (matched accuracy); with ``base_solver``
    the unchanged package too, in the same rounds."""
    rows = []
    for name, fun, jac, bc, x, exact in _stiff_problems():
        y = np.zeros((2, x.size))
        xx = np.linspace(x[0], x[-1], 2001)
        for use_jac in jacs:
            fj = jac if use_jac else None

            def err(r):
                return float(np.abs(r.sol(xx)[0] - exact(xx)).max()) if r.success else float("inf")

            def theirs(tol):
                f = _Counted(fun)
                return scipy_solve_bvp(f, bc, x, y, fun_jac=fj, tol=tol, max_nodes=200000), f.n
            sres, snf = theirs(1e-3)
            for integ in integrators:
                def ours():
                    f = _Counted(fun)
                    return solve_bvp(f, bc, x, y, fun_jac=fj, integrator=integ), f.n
                def before():
                    f = _Counted(fun)
                    return base_solver(f, bc, x, y, fun_jac=fj, integrator=integ), f.n
                res, nf = ours()
                e = err(res)
                matched = next((t for t in SCIPY_TOLS if err(theirs(t)[0]) <= e), None)
                mres, mnf = theirs(matched) if matched is not None else (None, None)
                calls = [ours, lambda: theirs(1e-3)] + ([lambda: theirs(matched)] if matched else [])
                if base_solver is not None:
                    bres, bnf = before()
                    calls.append(before)
                times = _best_time(calls, repeat)
                row = {"problem": name, "stiff": True, "analytic_jacobians": use_jac, "integrator": integ,
                       "ours": {"tol": 1e-3, "time_s": times[0], "error": e, "status": int(res.status),
                                "niter": int(res.niter), "nfev": int(res.nfev), "fun_calls": nf,
                                "nodes": int(res.x.size), "implicit_segments": int(res.implicit_segments)},
                       "scipy_default": {"tol": 1e-3, "time_s": times[1], "error": err(sres),
                                         "status": int(sres.status), "fun_calls": snf, "nodes": int(sres.x.size)},
                       "scipy_matched": None if mres is None else {
                           "tol": matched, "time_s": times[2], "error": err(mres), "status": int(mres.status),
                           "fun_calls": mnf, "nodes": int(mres.x.size)},
                       "time_ratio_scipy_over_ours_default": times[1] / times[0],
                       "time_ratio_scipy_over_ours_matched": None if mres is None else times[2] / times[0]}
                row["ours"]["evaluations"] = len(res.history)
                if base_solver is not None:
                    row["base"] = {"time_s": times[-1], "error": err(bres), "status": int(bres.status),
                                   "niter": int(bres.niter), "nfev": int(bres.nfev), "evaluations": len(bres.history),
                                   "fun_calls": bnf, "nodes": int(bres.x.size)}
                    row["time_ratio_base_over_ours"] = times[-1] / times[0]
                    row["time_ratio_scipy_over_base_default"] = times[1] / times[-1]
                    print(f"{'':26s}   before {times[-1] * 1e3:8.1f} ms err {err(bres):8.1e} m {bres.x.size:4d} "
                          f"calls {bnf:6d} evals {len(bres.history):3d} | after {times[0] * 1e3:8.1f} ms calls {nf:6d} "
                          f"evals {len(res.history):3d} | before/after {times[-1] / times[0]:.2f} | scipy/before "
                          f"{times[1] / times[-1]:.3f} scipy/after {times[1] / times[0]:.3f}")
                rows.append(row)
                print(f"{name:26s} jac={'y' if use_jac else 'n'} {integ:6s} ours {times[0] * 1e3:8.1f} ms "
                      f"err {e:8.1e} m {res.x.size:4d} calls {nf:6d} impl {res.implicit_segments:3d} | scipy "
                      f"tol 1e-3 {times[1] * 1e3:7.1f} ms err {err(sres):8.1e} m {sres.x.size:4d} calls {snf:5d}"
                      f" | matched tol {matched} ratio "
                      f"{'-' if mres is None else f'{times[2] / times[0]:.3f}'} | default ratio "
                      f"{times[1] / times[0]:.3f}")
    return rows


#: (name, NEWTON_START, PHI_SCALE) of ``--stiff-variants``, each adding one change
STIFF_VARIANTS = [("zero+elementwise", "zero", "elementwise"),
                  ("extrapolated+elementwise", "extrapolated", "elementwise"),
                  ("extrapolated+column", "extrapolated", "column")]


def bench_stiff_variants(repeat, integrators=("auto", "radau")):
    """The Radau switches one change at a time on the stiff problems (analytic Jacobian)."""
    from shooting.engine import _implicit
    saved = (_implicit.NEWTON_START, _implicit.PHI_SCALE)
    rows = []
    try:
        for name, fun, jac, bc, x, exact in _stiff_problems():
            y = np.zeros((2, x.size))
            xx = np.linspace(x[0], x[-1], 2001)
            for integ in integrators:
                def run(variant):
                    _implicit.NEWTON_START, _implicit.PHI_SCALE = variant[1], variant[2]
                    f = _Counted(fun)
                    return solve_bvp(f, bc, x, y, fun_jac=jac, integrator=integ), f.n
                first = [run(v) for v in STIFF_VARIANTS]
                times = _best_time([lambda v=v: run(v) for v in STIFF_VARIANTS], repeat)
                for v, (res, nf), t in zip(STIFF_VARIANTS, first, times):
                    e = float(np.abs(res.sol(xx)[0] - exact(xx)).max()) if res.success else float("inf")
                    row = {"problem": name, "integrator": integ, "variant": v[0], "newton_start": v[1],
                           "phi_scale": v[2], "time_s": t, "fun_calls": nf, "error": e,
                           "status": int(res.status), "nfev": int(res.nfev), "nodes": int(res.x.size),
                           "time_ratio_to_first": t / times[0]}
                    rows.append(row)
                    print(f"{name:26s} {integ:6s} {v[0]:26s} {t * 1e3:8.1f} ms calls {nf:6d} err {e:8.1e} "
                          f"nfev {res.nfev:3d} m {res.x.size:4d} | time / first {t / times[0]:.3f}")
    finally:
        _implicit.NEWTON_START, _implicit.PHI_SCALE = saved
    return rows


def _merge_rows(key, rows, load_key):
    """Write ``rows`` under ``key`` into the existing JSON (the other rows kept), with the load average."""
    old = json.loads(OUT.read_text()) if OUT.exists() else {}
    old[key] = rows
    old.setdefault("environment", {})[load_key] = list(os.getloadavg())
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text(json.dumps(old, indent=2))
    print(f"wrote {OUT}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=7, help="timing rounds (best of)")
    ap.add_argument("--quick", action="store_true", help="one accuracy level, 3 rounds")
    ap.add_argument("--stiff-only", action="store_true",
                    help="only the stiff rows (merged into an existing JSON's other rows)")
    ap.add_argument("--stiff-variants", action="store_true",
                    help="only the Radau switches on the stiff problems (merged into an existing JSON)")
    ap.add_argument("--base", default=None, help="directory holding an unchanged snapshot of shooting/ (stiff rows)")
    ap.add_argument("--integrators", default="auto,radau,dop853", help="integrators of the stiff rows")
    ap.add_argument("--jac-only", action="store_true", help="stiff rows with the analytic Jacobian only")
    args = ap.parse_args(argv)
    stiff_kw = dict(integrators=tuple(args.integrators.split(",")), jacs=(True,) if args.jac_only else (True, False),
                    base_solver=load_snapshot(args.base) if args.base else None)
    if args.stiff_variants:
        _merge_rows("stiff_variant_rows", bench_stiff_variants(min(args.repeat, 3)), "stiff_variants_load_average")
        return 0
    if args.stiff_only:
        _merge_rows("stiff_rows", bench_stiff(min(args.repeat, 3), **stiff_kw), "stiff_load_average")
        return 0
    rtols = [1e-10] if args.quick else [1e-8, 1e-10]
    repeat = 3 if args.quick else args.repeat
    rows = []
    for name, make in PROBLEMS.items():
        for jac in (True, False):
            rows += bench_problem(name, make, rtols, repeat, jac)
    poor = [bench_poor_guess(name, make, period, min(repeat, 3), jac)
            for name, (make, period) in POOR_GUESSES.items() for jac in (True, False)]
    stiff = bench_stiff(min(repeat, 3), **stiff_kw)
    periodic = [r for r in rows if "periodic" in r["problem"] and r["scipy"]["matched_accuracy"]]
    ratios = [r["time_ratio_scipy_over_ours"] for r in periodic]
    summary = {
        "periodic_geomean_ratio_scipy_over_ours": float(np.exp(np.mean(np.log(ratios)))) if ratios else None,
        "periodic_min_ratio": min(ratios) if ratios else None,
        "all_geomean_ratio": float(np.exp(np.mean(np.log([r["time_ratio_scipy_over_ours"] for r in rows])))),
    }
    out = {
        "benchmark": "shooting.engine.solve_bvp vs scipy.integrate.solve_bvp",
        "environment": {"python": platform.python_version(), "numpy": np.__version__, "scipy": scipy.__version__,
                        "machine": platform.machine(), "cpus": os.cpu_count(),
                        "load_average": list(os.getloadavg()) if hasattr(os, "getloadavg") else None,
                        "OPENBLAS_NUM_THREADS": os.environ.get("OPENBLAS_NUM_THREADS")},
        "repeat": repeat, "rows": rows, "poor_guess_rows": poor, "stiff_rows": stiff, "summary": summary,
    }
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text(json.dumps(out, indent=2))
    print(json.dumps(summary, indent=2))
    print(f"wrote {OUT}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
