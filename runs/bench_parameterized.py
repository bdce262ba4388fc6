"""Speed of the parameterized-case evaluation and optimizations, side by side in one run.

Measured (median of repeats, wall clock, this process):

* one trajectory, fast Chebyshev-Picard method, evaluated alone and amortized in batches of
  8, 16 and 32 parameter sets (the published P3 set, perturbed);
* the reference RK4 at 150 m solved by sweeps over the grid (one set and a batch of 16) and,
  once, the plain step-by-step RK4 loop at 150 m (a Python loop over 8,000 steps);
* one batched central-difference gradient (P4: 7 variables, 15 trajectories in one batch);
* every optimization of Table 5 (both modes, all cases) and the whole of ``table5_results``
  (no figures).

Accuracy beside the speed: J of the fast method against RK4 150 m (relative).
Writes ``runs/out/bench_parameterized.json``.  ``--quick`` skips the step-by-step RK4 and the
full Table 5.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from shooting.problems import parameterized as pz  # noqa: E402
from shooting.problems.parameterized.problem import Problem  # noqa: E402
from shooting.study.table5 import table5_results  # noqa: E402


def _time(fn, repeat=5):
    ts = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t)
    return statistics.median(ts), ts


def _batch(n, case="P3"):
    P = np.repeat(pz.as_params(pz.published_params(case)), n, axis=0)
    rng = np.random.default_rng(0)
    P[:, 0] += rng.uniform(-300, 300, n)
    P[:, 6] += rng.uniform(-5e3, 5e3, n)
    return P


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--out", default=os.path.join("runs", "out", "bench_parameterized.json"))
    args = ap.parse_args(argv)
    out = dict(machine=dict(python=sys.version.split()[0], platform=platform.platform(),
                            cpus=os.cpu_count(), load_avg=os.getloadavg()), results={})
    R = out["results"]

    p = pz.published_params("P3")
    pz.evaluate_batch(p, "P3")  # warm up
    t1, _ = _time(lambda: pz.evaluate_batch(p, "P3"), 9)
    R["fast_one_trajectory_s"] = t1
    for n in (8, 16, 32):
        P = _batch(n)
        t, _ = _time(lambda: pz.evaluate_batch(P, "P3"), 5)
        R[f"fast_batch{n}_s"] = t
        R[f"fast_batch{n}_per_trajectory_s"] = t / n
    t, _ = _time(lambda: pz.evaluate_batch(p, "P3", method="rk4"), 3)
    R["rk4_150m_sweeps_one_s"] = t
    P16 = _batch(16)
    t, _ = _time(lambda: pz.evaluate_batch(P16, "P3", method="rk4"), 3)
    R["rk4_150m_sweeps_batch16_per_trajectory_s"] = t / 16
    acc = {}
    for case in ("P1", "P2", "P3", "P4", "P5"):
        q = pz.published_params(case)
        a = pz.evaluate_batch(q, case).J_kg_m[0]
        b = pz.evaluate_batch(q, case, method="rk4").J_kg_m[0]
        acc[case] = float(a / b - 1)
    R["fast_vs_rk4_150m_J_rel"] = acc
    R["fast_points_per_trajectory"] = int(pz.evaluate_batch(p, "P3").n_points)
    if not args.quick:
        t = time.perf_counter()
        pz.rk4_sequential(p, "P3", step_m=150.0)
        R["rk4_150m_step_by_step_one_s"] = time.perf_counter() - t

    # one batched gradient (P4, 7 variables)
    rep = pz.repair("P4", pz.published_params("P4"))["params"]
    env = pz.envelope_for("P4", rep)
    pb = Problem("P4", rep, pz.FREE["P4"], env, None, {}, 1e-5)
    x = pb.x_of(pz.as_params(rep)[0])

    def grad():
        pb._grad_cache.clear()
        pb.gradients(x)
    t, _ = _time(grad, 5)
    R["gradient_P4_7vars_15traj_s"] = t

    # optimizations
    opts = {}
    for case in ("P1", "P2", "P3", "P4", "P5"):
        for mode in pz.MODES:
            t = time.perf_counter()
            s = pz.parameterized_optimum(case, mode, use_cache=False)
            res = s["result"]
            opts[f"{case}_{mode}"] = dict(wall_s=time.perf_counter() - t, success=bool(res.success),
                                          nit=int(res.nit), trajectories=int(res.nfev), J_kg_m=res.J_kg_m)
    R["optimizations"] = opts
    if not args.quick:
        t = time.perf_counter()
        table5_results()
        R["table5_results_s"] = time.perf_counter() - t
    R["targets"] = dict(one_trajectory_amortized_s=3e-3, table5_s=60.0)
    R["ratios"] = dict(
        rk4_sweeps_over_fast_one=R["rk4_150m_sweeps_one_s"] / t1,
        fast_one_over_batch16_per_trajectory=t1 / R["fast_batch16_per_trajectory_s"])
    if "rk4_150m_step_by_step_one_s" in R:
        R["ratios"]["rk4_step_by_step_over_fast_one"] = R["rk4_150m_step_by_step_one_s"] / t1
    os.makedirs(os.path.dirname(args.out), exist_ok=True)
    with open(args.out, "w") as f:
        json.dump(out, f, indent=1)
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
