"""Benchmark of the exact cruise TPBVP (periodic-P1): the solve against one forward integration.

Measures, in one run: the seed (repair + least-squares costates), the multiple-shooting solve from
the seed, one forward DOP853 integration of one period of the converged necessary conditions
(states and costates, rtol 1e-10 as in the engine), and one vectorized right-hand-side call; writes
runs/out/bench_cruise.json with the times and the ratio solve / forward integration.
Usage: python runs/bench_cruise.py [--repeat N]
"""
import argparse
import json
import os
import time

import numpy as np

from shooting.problems import cruise_solve as cs


def _best(f, repeat):
    ts = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = f()
        ts.append(time.perf_counter() - t0)
    return min(ts), out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--out", default=os.path.join("runs", "out", "bench_cruise.json"))
    args = ap.parse_args(argv)
    seeds = {}
    t_seed, _ = _best(lambda: cs.solve_case("periodic-P1", both_atmospheres=False, seed_cache={}, max_iter=1), 1)
    t_solve, res = _best(lambda: cs.solve_case("periodic-P1", both_atmospheres=False, seed_cache=seeds), args.repeat)
    ocp, p, y0 = res["ocp"], res["p"], res["y0"]
    t_fwd, tr = _best(lambda: cs.integrate_solution(ocp, y0, p, per_arc=2, rtol=1e-10), args.repeat)
    Y = np.repeat(y0[:, None], 100, axis=1)
    s = np.zeros(100)
    t_rhs, _ = _best(lambda: ocp.rhs(Y, s, p), 20)
    out = dict(case="periodic-P1", success=bool(res["success"]), J_kg_m=res.get("J_kg_m"),
               iterations=res["iterations"], nfev=res["nfev"],
               seed_and_first_iteration_s=t_seed, solve_from_cached_seed_s=t_solve,
               engine_solve_s=res["solve_time_s"], forward_period_s=t_fwd, forward_period_nfev=tr["nfev"],
               rhs_100_columns_s=t_rhs, ratio_solve_to_forward=res["solve_time_s"] / t_fwd,
               cpu_count=os.cpu_count())
    os.makedirs(os.path.dirname(args.out), exist_ok=True)
    with open(args.out, "w") as fh:
        json.dump(out, fh, indent=2)
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
