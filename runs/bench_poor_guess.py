"""Benchmark: poor guesses where the Newton iteration's trials blow up or its polish damps, ours
beside scipy (and an unchanged snapshot).

Cases (scipy's defaults for both solvers unless the case says otherwise):

* the interior shock ``eps y'' + y y' - y = 0``, ``y(0) = -1``, ``y(1) = 1``, straight-line guess on
  11 nodes, at eps = 1e-2, 3e-3, 1e-3 (scipy fails at 1e-3 too), and at 3e-3 with ``fun_jac``,
  ``bc_jac`` and ``tol=1e-6``;
* measles (seasonally forced SIR, periodic ``y(0) = y(1)``), constant guess on 11 nodes: the
  fallback runs, then its Newton polish;
* Falkner-Skan ``f''' + f f'' + (1 - f'^2) / 2 = 0`` from MATLAB fsbvp's guess on 5 nodes.

Per case and solver: process CPU time (best of ``--repeat``, interleaved in this one process),
status, iterations, evaluations, nodes, the polish iterations after a fallback, and the error
``max |sol - ref| / (1 + |ref|)`` over 401 points against scipy at tol 1e-8 (Falkner-Skan: of
``f''(0)``).  ``--base DIR``: an unchanged snapshot of the package (``DIR/shooting``, loaded as
``shooting_base``) side by side, with the ratio ``base / ours``.
Writes ``runs/out/bench_poor_guess.json``.

Usage: ``python runs/bench_poor_guess.py [--repeat 3] [--base DIR] [--cases 0,1] [--out F]``
"""
from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
from scipy.integrate import solve_bvp as scipy_solve_bvp  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "engine"))  # the engine's test problems
from bench_overhead import best_of, case_arguments, load_snapshot, side_by_side, with_ratios, write_rows  # noqa: E402
from engine_problems import interior_shock, measles as measles_problem  # noqa: E402

from shooting import solve_bvp  # noqa: E402


def shock(eps, jac=False):
    """Problem dict of the interior shock at ``eps`` (with the analytic Jacobians when ``jac``)."""
    fun, fun_jac, bc, bc_jac, x, y = interior_shock(eps)
    args = dict(fun=fun, bc=bc, x=x, y=y)
    options = dict(fun_jac=fun_jac, bc_jac=bc_jac, tol=1e-6) if jac else {}
    return {"args": args, "options": options, "ref_jac": fun_jac}


def measles():
    fun, bc, x, y = measles_problem()
    return {"args": dict(fun=fun, bc=bc, x=x, y=y), "options": {}}


def falkner_skan(beta=0.5):
    def fun(x, y):
        return np.vstack([y[1], y[2], -y[0] * y[2] - beta * (1 - y[1] ** 2)])

    def bc(ya, yb):
        return np.array([ya[0], ya[1], yb[1] - 1.0])
    x = np.linspace(0.0, 6.0, 5)
    return {"args": dict(fun=fun, bc=bc, x=x, y=np.vstack([np.zeros(5), np.zeros(5), np.ones(5)])),
            "options": {}, "scalar": lambda res: res.sol(0.0)[2]}


CASES = [("shock eps=1e-2", lambda: shock(1e-2)), ("shock eps=3e-3", lambda: shock(3e-3)),
         ("shock eps=1e-3", lambda: shock(1e-3)), ("shock eps=3e-3 +jac tol=1e-6", lambda: shock(3e-3, True)),
         ("measles", measles), ("falkner-skan b=0.5", falkner_skan)]


def reference(case):
    """scipy at tol 1e-8 from the same guess (None when that fails)."""
    a = case["args"]
    kw = {"fun_jac": case["ref_jac"]} if "ref_jac" in case else {}
    ref = scipy_solve_bvp(a["fun"], a["bc"], a["x"], a["y"], tol=1e-8, max_nodes=100000, **kw)
    return ref if ref.status == 0 else None


def error(res, case, ref):
    if ref is None or res.status != 0:
        return None
    if "scalar" in case:
        return float(abs(case["scalar"](res) - case["scalar"](ref)))
    xt = np.linspace(res.x[0], res.x[-1], 401)
    r = ref.sol(xt)
    return float(np.max(np.abs(res.sol(xt) - r) / (1.0 + np.abs(r))))


def timed(solver, case, options, ref):
    a = case["args"]
    t = time.process_time()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = solver(a["fun"], a["bc"], a["x"], a["y"], **options)
    cpu = time.process_time() - t
    row = {"time_s": cpu, "status": int(res.status), "niter": int(res.niter), "nodes": int(res.x.size),
           "error": error(res, case, ref)}
    if hasattr(res, "nfev"):
        row["nfev"] = int(res.nfev)
    fb = getattr(res, "fallback", None)
    if fb:
        row["fallback"] = [{k: v for k, v in at.items() if k != "detail"} for at in fb["attempts"]]
    return row


def bench(repeat, base_solver, cases=None):
    rows = []
    for name, make in [CASES[i] for i in (range(len(CASES)) if cases is None else cases)]:
        case = make()
        ref = reference(case)
        options = case["options"]
        scipy_options = {k: v for k, v in options.items() if k in ("fun_jac", "bc_jac", "tol")}
        solvers = {"ours": (solve_bvp, options), "scipy": (scipy_solve_bvp, scipy_options)}
        if base_solver is not None:
            solvers["base"] = (base_solver, options)
        best = best_of(solvers, repeat, lambda key, solver, opts: timed(solver, case, opts, ref), 3.0,
                       ("ours", "base"))
        row = with_ratios({"case": name, **best})
        rows.append(row)
        print(_line(row), flush=True)
    return rows


def _short(r):
    err = "-" if r["error"] is None else f"{r['error']:.1e}"
    text = (f"{r['time_s'] * 1e3:8.1f} ms, status {r['status']}, {r['niter']:3d} it, {r['nodes']:4d} nodes, "
            f"err {err}")
    if "nfev" in r:
        text += f", nfev {r['nfev']}"
    for at in r.get("fallback", []):
        text += f", fallback {at['method']} {at['status']}"
        if "polish" in at:
            text += f" (polish {at['polish']['niter']} it)"
    return text


def _line(row):
    return side_by_side(row['case'], row, _short)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    case_arguments(ap, "bench_poor_guess")
    args = ap.parse_args(argv)
    cases = None if args.cases is None else [int(c) for c in args.cases.split(",")]
    rows = bench(args.repeat, load_snapshot(args.base) if args.base else None, cases)
    write_rows(args, "bench_poor_guess", rows)


if __name__ == "__main__":
    main()
