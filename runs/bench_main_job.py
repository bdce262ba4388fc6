"""The main job's exact stage, serial against parallel, and the sweep's points per minute, in one run.

    python runs/bench_main_job.py [--out runs/out/bench_main_job] [--skip-exact] [--skip-sweep]
                                  [--methods] [--cases periodic-P1 ...]

* ``exact``: the exact stage of ``shooting reproduce`` (cases, finish, relaxed discoveries, free
  r_f) with ``jobs=1`` (serially, in this process: the layout before the task graph) and
  ``jobs=2`` (a 2-worker LocalCluster), side by side; the ratio is the speed-up of running the
  independent solves in parallel.
* ``sweep``: the main job's 3 x 3 sweep (its case, mean Mach and r_f around its own) with 1 and 2 workers,
  the case's own solution shared: points per minute.
* ``--methods``: P1-P4 along their default routes with ``method`` newton, hybr, lm (iterations,
  residual evaluations and time of the final solve, J).
Writes ``bench_main_job.json``; prints Markdown tables.  Times only, no assertion.
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import time


def bench_exact(out, cases):
    from shooting.study.exact import run_exact

    rows = {}
    for jobs in (1, 2):
        d = os.path.join(out, f"exact-jobs{jobs}")
        shutil.rmtree(d, ignore_errors=True)
        t0 = time.perf_counter()
        res, extras = run_exact(out_dir=d, cases=cases, jobs=jobs)
        rows[jobs] = dict(seconds=time.perf_counter() - t0, J={k: r.get("J_kg_m") for k, r in res.items()},
                          ok=all(r.get("success") for r in res.values()))
    same = all(abs((rows[1]["J"][k] or 0) - (rows[2]["J"][k] or 0)) <= 1e-9 * abs(rows[1]["J"][k] or 1)
               for k in rows[1]["J"])
    return dict(serial=rows[1], parallel=rows[2], speedup=rows[1]["seconds"] / rows[2]["seconds"], same_J=same)


def bench_sweep(out):
    """The main job's 3 x 3 sweep (its case and axes, ``reproduce.SWEEP_CASE`` / ``SWEEP_DELTAS``) with
    1 and 2 workers: seconds and points per minute (logs and figures written, as in the stage)."""
    from shooting.problems.cruise import solve_case
    from shooting.study.reproduce import SWEEP_CASE, SWEEP_DELTAS
    from shooting.study.sweep import run_sweep

    own = solve_case(SWEEP_CASE, both_atmospheres=False)
    axes = dict(mean_mach=[round(own.mean_mach + d, 4) for d in SWEEP_DELTAS["mean_mach"]],
                range_km=[round(own.r_f_m * f / 1e3, 1) for f in SWEEP_DELTAS["range_factor"]])
    rows = {}
    for w in (1, 2):
        d = os.path.join(out, f"sweep-w{w}")
        shutil.rmtree(d, ignore_errors=True)
        t0 = time.perf_counter()
        s = run_sweep(SWEEP_CASE, axes, out_dir=d, workers=w, progress=None, start=own)
        dt = time.perf_counter() - t0
        rows[w] = dict(seconds=dt, points=len(s["points"]), points_per_minute=60.0 * len(s["points"]) / dt,
                       converged=sum(p["success"] for p in s["points"]))
    return rows


def bench_methods(cases):
    from shooting.problems.cruise import solve_case

    rows = []
    for m in ("newton", "hybr", "lm"):
        sols, seeds = {}, {}
        for c in cases:
            t0 = time.perf_counter()
            r = solve_case(c, both_atmospheres=False, method=m, seed_cache=seeds, solution_cache=sols)
            rows.append(dict(method=m, case=c, success=bool(r.success), iterations=r.get("iterations"),
                             nfev=r.get("nfev"), seconds=time.perf_counter() - t0, J_kg_m=r.get("J_kg_m")))
    return rows


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=os.path.join("runs", "out", "bench_main_job"))
    ap.add_argument("--skip-exact", action="store_true")
    ap.add_argument("--skip-sweep", action="store_true")
    ap.add_argument("--methods", action="store_true")
    ap.add_argument("--cases", nargs="*")
    a = ap.parse_args(argv)
    os.makedirs(a.out, exist_ok=True)
    res = {}
    if not a.skip_exact:
        res["exact"] = e = bench_exact(a.out, a.cases)
        print("| exact stage | seconds |\n|---|---|")
        print(f"| serial (jobs=1) | {e['serial']['seconds']:.1f} |\n| 2-worker LocalCluster | "
              f"{e['parallel']['seconds']:.1f} |\n| speed-up | {e['speedup']:.2f} x (same J: {e['same_J']}) |")
    if not a.skip_sweep:
        res["sweep"] = s = bench_sweep(a.out)
        print("| sweep workers | points | seconds | points / minute |\n|---|---|---|---|")
        for w, r in s.items():
            print(f"| {w} | {r['points']} | {r['seconds']:.1f} | {r['points_per_minute']:.2f} |")
    if a.methods:
        res["methods"] = ms = bench_methods(a.cases or ["periodic-P1", "periodic-P2", "periodic-P3", "periodic-P4"])
        print("| method | case | iterations | evaluations | time s | J kg/m |\n|---|---|---|---|---|---|")
        for r in ms:
            J = "-" if r["J_kg_m"] is None else f"{r['J_kg_m']:.10f}"
            print(f"| {r['method']} | {r['case']} | {r['iterations']} | {r['nfev']} | {r['seconds']:.1f} | {J} |")
    with open(os.path.join(a.out, "bench_main_job.json"), "w") as fh:
        json.dump(res, fh, indent=1, default=str)


if __name__ == "__main__":
    main()
