"""Benchmark: an exponentially dichotomic problem, ours beside scipy (and an unchanged snapshot).

``eps y'' + x y' = 0`` on [-1, 1], ``y(-1) = -1``, ``y(1) = 1``, exact ``y = erf(x / sqrt(2 eps)) /
erf(1 / sqrt(2 eps))``, straight-line guess on 11 nodes: the transition matrix grows like
``exp(1 / 2 eps)`` over [-1, 0] (e^5000 at eps = 1e-4, e^10000 at 5e-5).  Per case: process CPU
time (best of ``--repeat``, interleaved in this one process), status, nodes, evaluations, the
max-norm error over 401 points, and the RuntimeWarnings that reached the caller.

``--base DIR``: also an unchanged snapshot of the package (``DIR/shooting``, loaded as
``shooting_base``), side by side, with the ratio ``base / ours``; a base solve is stopped after
``--timeout`` seconds (wall clock; then its time is a lower bound).
Writes ``runs/out/bench_dichotomy.json``.

Usage: ``python runs/bench_dichotomy.py [--repeat 3] [--base DIR] [--timeout 120] [--cases 0,1,5] [--out F]``
"""
from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import signal  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
from scipy.integrate import solve_bvp as scipy_solve_bvp  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "engine"))  # the engine's test problems
from bench_overhead import best_of, case_arguments, load_snapshot, side_by_side, with_ratios, write_rows  # noqa: E402
from engine_problems import turning_point  # noqa: E402

from shooting import solve_bvp  # noqa: E402

#: (eps, options of ours); scipy runs at its defaults
CASES = [(1e-3, {}), (1e-4, {}), (1e-4, {"tol": 1e-6}), (5e-5, {"fallback": False}), (5e-5, {}),
         (5e-5, {"max_nodes": 5000})]
XT = np.linspace(-1.0, 1.0, 401)


class _Timeout(BaseException):
    pass


def _alarm(signum, frame):
    raise _Timeout


def timed(solver, eps, options, timeout=None):
    """One solve: a row dict (CPU time, status, nodes, nfev, error, RuntimeWarnings)."""
    fun, bc, x, y, exact = turning_point(eps)
    if timeout:
        signal.signal(signal.SIGALRM, _alarm)
        signal.alarm(int(timeout))
    t = time.process_time()
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            res = solver(fun, bc, x, y, **options)
        cpu = time.process_time() - t
    except _Timeout:
        return {"time_s": time.process_time() - t, "timeout": True}
    finally:
        if timeout:
            signal.alarm(0)
    return {"time_s": cpu, "status": int(res.status), "nodes": int(res.x.size),
            "nfev": int(getattr(res, "nfev", 0)), "error": float(np.abs(res.sol(XT)[0] - exact(XT)).max()),
            "runtime_warnings": sum(issubclass(w.category, RuntimeWarning) for w in caught)}


def bench(repeat, base_solver, timeout, cases=None):
    rows = []
    for eps, options in [CASES[i] for i in (range(len(CASES)) if cases is None else cases)]:
        solvers = {"ours": (solve_bvp, options), "scipy": (scipy_solve_bvp, {})}
        if base_solver is not None:
            solvers["base"] = (base_solver, options)
        best = best_of(solvers, repeat, lambda key, solver, opts: timed(solver, eps, opts, timeout if key == "base"
                                                                          else None), 5.0, ("base",))
        row = with_ratios({"eps": eps, "options": options, **best})
        rows.append(row)
        print(_line(row), flush=True)
    return rows


def _short(r):
    if r.get("timeout"):
        return f"timeout after {r['time_s']:.1f} s"
    return (f"{r['time_s'] * 1e3:8.1f} ms, status {r['status']}, {r['nodes']} nodes, nfev {r['nfev']}, "
            f"err {r['error']:.1e}, warnings {r['runtime_warnings']}")


def _line(row):
    return side_by_side(f"eps={row['eps']:g} {row['options'] or ''}", row, _short)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    case_arguments(ap, "bench_dichotomy")
    ap.add_argument("--timeout", type=float, default=120.0, help="seconds (wall) for one base solve")
    args = ap.parse_args(argv)
    cases = None if args.cases is None else [int(c) for c in args.cases.split(",")]
    rows = bench(args.repeat, load_snapshot(args.base) if args.base else None, args.timeout, cases)
    write_rows(args, "bench_dichotomy", rows)


if __name__ == "__main__":
    main()
