"""Benchmark of the exact cruise TPBVP: each solve against one forward integration of its period.

Measures, in one run, for periodic-P1 from its seed (bang-bang, the seed's arcs) and for P1-P4 by
the relaxed-throttle route (arc discovery from each case's own seed, then the bang-bang polish):
the solve time, one forward DOP853 integration of one period of the converged necessary
conditions (states and costates, rtol 1e-10 as in the engine) and their ratio; for P1 also the
re-solve under the tabulated 1976 standard against the smooth solve (the cost of the kinks) and
one vectorized right-hand-side call.  Writes runs/out/bench_cruise.json.
Usage: python runs/bench_cruise.py [--repeat N] [--cases periodic-P1 ...]
"""
import argparse
import json
import os
import time

import numpy as np

from shooting.problems import cruise as cs


def _best(f, repeat):
    ts = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = f()
        ts.append(time.perf_counter() - t0)
    return min(ts), out


def _forward(res, repeat):
    ocp, p, y0 = res["ocp"], res["p"], res["y0"]
    return _best(lambda: cs.integrate_solution(ocp, y0, p, per_arc=2, rtol=1e-10), repeat)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--cases", nargs="*", default=[c for c in cs.CASES if c.startswith("periodic")])
    ap.add_argument("--out", default=os.path.join("runs", "out", "bench_cruise.json"))
    args = ap.parse_args(argv)
    seeds = {}
    t_seed, _ = _best(lambda: cs.solve_case("periodic-P1", both_atmospheres=False, seed_cache={}, max_iter=1), 1)
    t_solve, res = _best(lambda: cs.solve_case("periodic-P1", both_atmospheres=False, seed_cache=seeds), args.repeat)
    t_fwd, tr = _forward(res, args.repeat)
    ocp, p, y0 = res["ocp"], res["p"], res["y0"]
    Y = np.repeat(y0[:, None], 100, axis=1)
    t_rhs, _ = _best(lambda: ocp.rhs(Y, np.zeros(100), p), 20)
    t76, r76 = _best(lambda: cs.solve_case("periodic-P1", seed_cache=seeds), 1)
    out = dict(case="periodic-P1", success=bool(res["success"]), J_kg_m=res.get("J_kg_m"),
               iterations=res["iterations"], nfev=res["nfev"],
               seed_and_first_iteration_s=t_seed, solve_from_cached_seed_s=t_solve,
               engine_solve_s=res["solve_time_s"], forward_period_s=t_fwd, forward_period_nfev=tr["nfev"],
               rhs_100_columns_s=t_rhs, ratio_solve_to_forward=res["solve_time_s"] / t_fwd,
               us1976_resolve_s=r76.get("us1976_solve_time_s"),
               ratio_us1976_resolve_to_smooth_solve=(r76.get("us1976_solve_time_s") or float("nan"))
               / r76["solve_time_s"], cpu_count=os.cpu_count(), relaxed_route=[])
    for name in args.cases:
        t, r = _best(lambda: cs.solve_case(name, route="relaxed", both_atmospheres=False, seed_cache=seeds), 1)
        row = dict(case=name, success=bool(r["success"]), J_kg_m=r.get("J_kg_m"), total_s=t,
                   discovery_s=r["arc_discovery"]["time_s"], polish_iterations=r["iterations"],
                   arcs=list(r["arc_discovery"].get("throttle", ())))
        if r["success"]:
            tf, _ = _forward(r, args.repeat)
            row.update(forward_period_s=tf, ratio_total_to_forward=t / tf)
        out["relaxed_route"].append(row)
        print(json.dumps(row), flush=True)
    os.makedirs(os.path.dirname(args.out), exist_ok=True)
    with open(args.out, "w") as fh:
        json.dump(out, fh, indent=2)
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
