"""Benchmark: where the time of ``solve_bvp`` goes on small problems, beside scipy.

Each problem is solved at the solvers' defaults (no analytic Jacobians unless
the problem says so): scipy's test problems of ``scipy/integrate/tests/test_bvp.py``
(exp, Sturm-Liouville, nonlinear BC, Emden with its singular term, the big
problems with 60 states), and the poor guesses of the engine's test problems
(Van der Pol mu = 5 from the mu = 1 cycle, Kepler e = 0.5 from a circle).
Per problem: the time of ours and of scipy's (best of ``--repeat``, interleaved,
in this one process; ``--clock cpu``, the default, is the process CPU time, which
other jobs on a shared machine disturb far less than the wall time), ``niter``,
``nfev``, the calls of ``fun``, the error against the exact solution (scipy's test
problems: the max-norm over 201 points of the components with an exact solution),
and a cProfile of ours with the internal time grouped by engine module
(numpy/scipy time is charged to the engine function that called it, the
user's ``fun``/``bc`` to ``user``) and the top functions by that time.

``--base DIR``: also time an unchanged snapshot of the package (``DIR/shooting``,
e.g. from ``git archive HEAD``) side by side, loaded under another name.
Writes ``runs/out/bench_overhead.json``.

Usage: ``python runs/bench_overhead.py [--repeat 7] [--base /tmp/base] [--only exp,vdp5] [--clock wall]``
"""
from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # small dense algebra: threads only add noise

import argparse  # noqa: E402
import cProfile  # noqa: E402
import importlib.util  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import pstats  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402
from collections import defaultdict  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
import scipy  # noqa: E402
from scipy.integrate import solve_bvp as scipy_solve_bvp  # noqa: E402
from scipy.integrate.tests import test_bvp as sp_tests  # noqa: E402  scipy's own test problems

from shooting.engine import solve_bvp  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests" / "engine"))  # the engine's test problems
import engine_problems as ex  # noqa: E402

OUT = ROOT / "runs" / "out" / "bench_overhead.json"


# -- the problems: keyword arguments shared by both solvers, plus ours-only and scipy-only ones
def _scipy_problems():
    t = sp_tests
    x5, xpi = np.linspace(0, 1, 5), np.linspace(0, np.pi, 5)
    emden_y = np.vstack([np.full(10, (3 / 4) ** 0.5), np.full(10, 1e-4)])
    return {
        "exp (no params)": dict(fun=t.exp_fun, bc=t.exp_bc, x=x5, y=np.zeros((2, 5))),
        "sturm_liouville": dict(fun=t.sl_fun, bc=t.sl_bc, x=xpi, y=np.ones((2, 5)), p=[0.5]),
        "nonlinear_bc": dict(fun=t.nonlin_bc_fun, bc=t.nonlin_bc_bc, x=np.linspace(0, 0.1, 5),
                             y=np.zeros((2, 5))),
        "emden (singular term)": dict(fun=t.emden_fun, bc=t.emden_bc, x=np.linspace(0, 1, 10), y=emden_y,
                                      S=np.array([[0.0, 0.0], [0.0, -2.0]])),
        "big n=60": dict(fun=t.big_fun, bc=t.big_bc, x=x5, y=np.zeros((60, 5))),
        "big n=60 with parameters": dict(fun=t.big_fun_with_parameters, bc=t.big_bc_with_parameters, x=xpi,
                                         y=np.ones((60, 5)), p=[0.5, 0.5]),
    }


def _poor_guess_problems():
    """Poor guesses with analytic Jacobians; reference periods (``p_ref``) from tight solves."""
    vdp = ex.van_der_pol(5.0, m=20, period_guess=7.5)
    kep = ex.kepler(0.5, m=12)
    return {
        "van_der_pol mu=5 from the mu=1 cycle (T0 7.5)": (vdp.args(True), 11.6122307),
        "kepler e=0.5 from a circle": (kep.args(True), 2 * np.pi),
    }


def _exact_errors():
    """name -> ``error(result)``: max-norm error against the exact solution of scipy's problems."""
    t = sp_tests

    def err(a, b, exact, rows):
        xx = np.linspace(a, b, 201)
        return lambda res: float(np.abs(np.real(res.sol(xx))[rows] - exact(xx)).max())
    return {
        "exp (no params)": err(0, 1, t.exp_sol, 0),
        "sturm_liouville": err(0, np.pi, lambda x: t.sl_sol(x, [1.0]), 0),
        # the line through the solution of the two Butler-Volmer equations to 40 digits (scipy's
        # nonlin_bc_sol rounds the slope to 8 digits, 1.1308709: an error floor of ~8e-8)
        "nonlinear_bc": err(0, 0.1, lambda x: -0.13426437448537159358 - 1.1308716060662070661 * x, 0),
        "emden (singular term)": err(0, 1, t.emden_sol, 0),
        "big n=60": err(0, 1, lambda x: np.tile(t.big_sol(x, 30), (30, 1)), slice(None, None, 2)),
        "big n=60 with parameters": err(0, np.pi, lambda x: t.big_sol_with_parameters(x, [1.0, 1.0]),
                                        slice(0, 4, 2)),
    }


def problems():
    """name -> (solve_bvp keyword arguments, reference p[0] or None)."""
    out = {name: (kw, None) for name, kw in _scipy_problems().items()}
    out.update(_poor_guess_problems())
    return out


class Counted:
    """``fun`` with a call counter (the same wrapper for both solvers)."""

    def __init__(self, fn):
        self.fn, self.n = fn, 0

    def __call__(self, *a):
        self.n += 1
        return self.fn(*a)


def run(solver, kw):
    """One solve: (result, calls of fun)."""
    fun = Counted(kw["fun"])
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore")
        res = solver(**{**kw, "fun": fun})
    return res, fun.n


def best_times(calls, repeat, clock="cpu"):
    """Best time of each call, interleaved over ``repeat`` rounds (one process).

    ``clock="wall"``: :func:`bench_engine._best_time`, the timing rule of the engine
    benchmarks; ``"cpu"``: the same rule on the process CPU time (``time.process_time``).
    """
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from bench_engine import _best_time

    return _best_time(calls, repeat, time.process_time if clock == "cpu" else time.perf_counter)


# -- profile grouping ----------------------------------------------------------------------
def _group_of(filename, user_files):
    """The group of a profiled function: an engine module name, ``user``, or None (library)."""
    f = filename.replace("\\", "/")
    if "/shooting/engine/" in f:
        return Path(f).stem
    if f in user_files:
        return "user"
    if "/shooting/" in f or "/logging_tools/" in f:
        return Path(f).parent.name + "/" + Path(f).stem
    return None


def grouped_profile(stats, user_files, top=12):
    """Internal time per group and the top functions, library time charged to its callers.

    ``stats``: a :class:`pstats.Stats`.  A library function's internal time goes to
    its callers in proportion to the time spent under each, walking up until an
    engine or user function.  Returns ``(groups {name: s}, top [(name, s)], total s)``.
    """
    raw = stats.stats  # func -> (cc, nc, tt, ct, callers{caller: (cc, nc, tt, ct)})
    own = defaultdict(float)

    def charge(func, amount, depth=0):
        g = _group_of(func[0], user_files)
        if g is not None or depth > 30:
            own[func if g is not None else ("<library>", 0, "library")] += amount
            return
        callers = raw.get(func, (0, 0, 0, 0, {}))[4]
        weights = {c: v[3] for c, v in callers.items() if c != func}
        tot = sum(weights.values())
        if not weights or tot <= 0:
            own[("<library>", 0, "library")] += amount
            return
        for c, wgt in weights.items():
            charge(c, amount * wgt / tot, depth + 1)

    for func, (_cc, _nc, tt, _ct, _callers) in raw.items():
        charge(func, tt)
    groups = defaultdict(float)
    for func, t in own.items():
        groups[_group_of(func[0], user_files) or "library"] += t
    named = sorted(((f"{_group_of(f[0], user_files) or 'library'}:{f[2]}", t) for f, t in own.items()),
                   key=lambda r: -r[1])
    return dict(sorted(groups.items(), key=lambda r: -r[1])), named[:top], float(sum(own.values()))


def profile_ours(solver, kw, rounds, user_files):
    """cProfile of ``rounds`` solves; per-solve seconds by group and top functions."""
    prof = cProfile.Profile()
    prof.enable()
    for _ in range(rounds):
        run(solver, kw)
    prof.disable()
    groups, top, total = grouped_profile(pstats.Stats(prof), user_files)
    return ({g: t / rounds for g, t in groups.items()}, [(n, t / rounds) for n, t in top], total / rounds)


def side_by_side(label, row, short):
    """The printed lines of one benchmark row: ``label``, then ours, scipy's (and the snapshot's,
    with its time ratio), each summarized by ``short(record)``."""
    text = f"{label}\n  ours  {short(row['ours'])}\n  scipy {short(row['scipy'])}"
    if "base" in row:
        text += f"\n  base  {short(row['base'])}\n  base/ours {row['time_ratio_base_over_ours']:.2f}"
    return text


def best_of(solvers, repeat, run, once_after_s, once):
    """Best (least ``time_s``) of ``repeat`` interleaved rounds of every solver: ``solvers`` maps a
    key to ``(solver, options)``, ``run(key, solver, options) -> record`` times one solve; a key in
    ``once`` whose best so far took more than ``once_after_s`` seconds is not timed again.  Returns
    ``{key: best record}``."""
    best = {}
    for _ in range(repeat):
        for key, (solver, opts) in solvers.items():
            if key in once and best.get(key, {}).get("time_s", 0.0) > once_after_s:
                continue  # a slow solve is timed once
            rec = run(key, solver, opts)
            if key not in best or rec["time_s"] < best[key]["time_s"]:
                best[key] = rec
    return best


def with_ratios(row):
    """``row`` (with ``ours``, ``scipy`` and maybe ``base`` records) with the time ratios against ours."""
    if "base" in row:
        row["time_ratio_base_over_ours"] = row["base"]["time_s"] / row["ours"]["time_s"]
    row["time_ratio_scipy_over_ours"] = row["scipy"]["time_s"] / row["ours"]["time_s"]
    return row


def case_arguments(ap, name):
    """The options shared by the side-by-side benchmarks (``--repeat``, ``--base``, ``--cases``,
    ``--out``, default ``runs/out/<name>.json``) added to the parser ``ap``."""
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--base", default=None, help="directory holding an unchanged snapshot of shooting/")
    ap.add_argument("--cases", default=None, help="comma-separated indices into CASES (default: all)")
    ap.add_argument("--out", default=None, help=f"JSON file (default runs/out/{name}.json)")


def write_rows(args, name, rows):
    """``rows`` of a side-by-side benchmark as JSON (``args.out`` or ``runs/out/<name>.json``)."""
    out = Path(__file__).resolve().parent / "out"
    out.mkdir(exist_ok=True)
    path = Path(args.out) if args.out else out / f"{name}.json"
    path.write_text(json.dumps({"repeat": args.repeat, "clock": "process CPU time", "rows": rows,
                                "load_average": os.getloadavg()}, indent=1))
    print(f"wrote {path}")


def load_snapshot(base):
    """``solve_bvp`` of the package snapshot ``base/shooting``, imported as ``shooting_base``."""
    init = Path(base) / "shooting" / "__init__.py"
    spec = importlib.util.spec_from_file_location("shooting_base", init,
                                                  submodule_search_locations=[str(init.parent)])
    mod = importlib.util.module_from_spec(spec)
    sys.modules["shooting_base"] = mod
    spec.loader.exec_module(mod)
    return importlib.import_module("shooting_base.engine").solve_bvp


def _p_error(res, p_ref):
    if p_ref is None or not res.success or res.p is None:
        return None
    return float(abs(np.real(res.p[0]) - p_ref))


def bench(name, kw, p_ref, repeat, rounds, base_solver, user_files, clock="cpu"):
    res, nfun = run(solve_bvp, kw)
    sres, snfun = run(scipy_solve_bvp, {k: v for k, v in kw.items() if k in _SCIPY_KEYS})
    calls = [lambda: run(solve_bvp, kw), lambda: run(scipy_solve_bvp, {k: v for k, v in kw.items()
                                                                       if k in _SCIPY_KEYS})]
    if base_solver is not None:
        bres, bnfun = run(base_solver, kw)
        calls.append(lambda: run(base_solver, kw))
    times = best_times(calls, repeat, clock)
    error = _exact_errors().get(name)
    groups, top, prof_total = profile_ours(solve_bvp, kw, rounds, user_files)
    row = {
        "problem": name,
        "ours": {"time_s": times[0], "status": int(res.status), "niter": int(res.niter), "nfev": int(res.nfev),
                 "njev": int(res.njev), "fun_calls": nfun, "nodes": int(res.x.size),
                 "p_error": _p_error(res, p_ref), "fallback": bool(res.fallback),
                 "error": error(res) if error else None},
        "scipy": {"time_s": times[1], "status": int(sres.status), "niter": int(sres.niter), "fun_calls": snfun,
                  "nodes": int(sres.x.size), "p_error": _p_error(sres, p_ref),
                  "error": error(sres) if error else None},
        "ratio_scipy_over_ours": times[1] / times[0],
        "profile": {"per_solve_s": prof_total, "groups_s": groups, "top": top},
    }
    line = (f"{name:46s} ours {times[0] * 1e3:8.2f} ms it {res.niter:3d} nfev {res.nfev:4d} fun {nfun:5d} "
            f"st {res.status} | scipy {times[1] * 1e3:8.2f} ms it {sres.niter:2d} fun {snfun:4d} st {sres.status}"
            f" | scipy/ours {times[1] / times[0]:5.2f}")
    if error:
        line += f" | err ours {row['ours']['error']:.1e} scipy {row['scipy']['error']:.1e}"
    if base_solver is not None:
        row["base"] = {"time_s": times[2], "status": int(bres.status), "niter": int(bres.niter),
                       "nfev": int(bres.nfev), "fun_calls": bnfun, "p_error": _p_error(bres, p_ref),
                       "error": error(bres) if error else None}
        row["ratio_base_over_ours"] = times[2] / times[0]
        line += f" | base {times[2] * 1e3:8.2f} ms fun {bnfun:5d}, base/ours {times[2] / times[0]:5.2f}"
    print(line)
    print("    " + ", ".join(f"{g} {t * 1e3:.2f}" for g, t in list(groups.items())[:8]) + " (ms, profiled)")
    return row


_SCIPY_KEYS = ("fun", "bc", "x", "y", "p", "S", "fun_jac", "bc_jac", "tol", "max_nodes")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--rounds", type=int, default=5, help="profiled solves per problem")
    ap.add_argument("--base", default=None, help="directory holding an unchanged snapshot of shooting/")
    ap.add_argument("--only", default=None, help="comma-separated substrings of problem names")
    ap.add_argument("--out", default=str(OUT))
    ap.add_argument("--clock", choices=("cpu", "wall"), default="cpu",
                    help="process CPU time (default: robust on a shared machine) or wall time")
    args = ap.parse_args(argv)
    base_solver = load_snapshot(args.base) if args.base else None
    user_files = {str(Path(sp_tests.__file__).resolve()), str(Path(ex.__file__).resolve()),
                  str(Path(__file__).resolve())}
    rows = []
    for name, (kw, p_ref) in problems().items():
        if args.only and not any(s in name for s in args.only.split(",")):
            continue
        slow = "mu=5" in name
        rows.append(bench(name, kw, p_ref, max(2, args.repeat // 3) if slow else args.repeat,
                          1 if slow else args.rounds, base_solver, user_files, args.clock))
    small = [r["ratio_scipy_over_ours"] for r in rows if r["problem"] in _scipy_problems()]
    summary = {"geomean_ratio_scipy_over_ours_scipy_problems":
               float(np.exp(np.mean(np.log(small)))) if small else None}
    if base_solver is not None:
        summary["geomean_ratio_base_over_ours"] = float(np.exp(np.mean(np.log(
            [r["ratio_base_over_ours"] for r in rows]))))
    out = {
        "benchmark": "solve_bvp per-call overhead and poor guesses, beside scipy.integrate.solve_bvp",
        "environment": {"python": platform.python_version(), "numpy": np.__version__, "scipy": scipy.__version__,
                        "machine": platform.machine(), "cpus": os.cpu_count(),
                        "load_average": list(os.getloadavg()) if hasattr(os, "getloadavg") else None,
                        "OPENBLAS_NUM_THREADS": os.environ.get("OPENBLAS_NUM_THREADS"),
                        "package": str(Path(sys.modules["shooting"].__file__).parent), "base": args.base},
        "repeat": args.repeat, "clock": args.clock, "rows": rows, "summary": summary,
    }
    path = Path(args.out)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(out, indent=2))
    print(json.dumps(summary, indent=2))
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
