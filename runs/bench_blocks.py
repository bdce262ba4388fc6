"""Benchmark: ``ode_blocks`` (block-diagonal variational equations) against the dense form, side by side.

Two kinds of problem, each solved with ``ode_blocks`` and without it, alternating, in this one
process (best of ``--repeat`` by process CPU time, which other jobs on a shared machine disturb
less than the wall time):

* **chains**: the stored damped chains (tests/problems/data/chain_K2_phi0_restart.json,
  chain_K4_phi0_restart.json: K = 2 and K = 4 periods, 8 and 12 arcs, 80 and 120 stacked states),
  re-solved by the engine call of the chains (:func:`~shooting.problems.cruise.chain_solve.engine_solve_chain`)
  from the stored solution with every unknown perturbed by a relative 1e-3 (same perturbation
  for both forms); the converged J and fuel must agree;
* **copies**: ``nb`` copies of a nonlinear two-state problem (Bratu, one shared parameter),
  ``nb`` = 4, 16, 64, with an analytic ``fun_jac`` and without (``integrator="auto"``: the
  sensitivities by differences of the flow, 2 copies per block state instead of per state).

Writes ``runs/out/bench_blocks.json``.  Usage: ``python runs/bench_blocks.py [--repeat 2] [--only chains|copies]``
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

from shooting.engine import solve_bvp  # noqa: E402
from shooting.problems.cruise import chain_solve as cs  # noqa: E402
from shooting.problems.cruise.chain import NY  # noqa: E402
from shooting.problems.cruise.damped import chain_problem, damped_setup  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "tests" / "problems" / "data"
OUT = ROOT / "runs" / "out" / "bench_blocks.json"


def _cpu():
    return time.process_time()


def _chain_case(setup, name):
    rs = json.loads((DATA / name).read_text())
    x, y, p = (np.asarray(rs[k], float) for k in ("x", "y", "p"))
    thr, per = rs["throttles"], rs["period_of_arc"]
    pp = [tuple(t for t, k in zip(thr, per) if k == kk) for kk in range(max(per) + 1)]
    prob = chain_problem(setup, int(rs["periods"]), setup.e0_J_kg, per_period=pp)
    rng = np.random.default_rng(0)
    y2 = y * (1 + 1e-3 * rng.standard_normal(y.shape))
    p2 = p * (1 + 1e-3 * rng.standard_normal(p.shape))

    def run(blocks):
        cs.CHAIN_BLOCKS = blocks
        try:
            return cs.engine_solve_chain(prob, x, y2, p2)
        finally:
            cs.CHAIN_BLOCKS = NY
    return dict(name=f"chain K={rs['periods']} ({prob.A} arcs, n={y.shape[0]}, {x.size} nodes)", block=NY,
                run=run, n=int(y.shape[0]))


def _copies_case(nb, jac):
    lam = np.linspace(0.5, 3.0, nb)

    def fun(x, y, p):
        Y = y.reshape(nb, 2, -1)
        return np.stack([Y[:, 1], -p[0] * lam[:, None] * np.exp(Y[:, 0])], axis=1).reshape(2 * nb, -1)

    def fun_jac(x, y, p):
        m = y.shape[1]
        Y = y.reshape(nb, 2, -1)
        J = np.zeros((2 * nb, 2 * nb, m))
        q = np.arange(nb)
        J[2 * q, 2 * q + 1] = 1.0
        J[2 * q + 1, 2 * q] = -p[0] * lam[:, None] * np.exp(Y[:, 0])
        dp = np.zeros((2 * nb, 1, m))
        dp[2 * q + 1, 0] = -lam[:, None] * np.exp(Y[:, 0])
        return J, dp

    def bc(ya, yb, p):
        return np.concatenate([ya[0::2], yb[0::2], [p[0] - 1.0]])
    x = np.linspace(0.0, 1.0, 11)
    y = np.zeros((2 * nb, x.size))

    def run(blocks):
        return solve_bvp(fun, bc, x, y, p=[0.5], fun_jac=fun_jac if jac else None, tol=1e-8, ode_blocks=blocks)
    return dict(name=f"{nb} Bratu copies (n={2 * nb}), " + ("fun_jac" if jac else "no fun_jac"), block=2, run=run,
                n=2 * nb)


def _timed(case, blocks, repeat):
    best, res = np.inf, None
    for _ in range(repeat):
        t0 = _cpu()
        res = case["run"](blocks)
        best = min(best, _cpu() - t0)
    return best, res


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--only", choices=["chains", "copies"])
    args = ap.parse_args(argv)
    cases = []
    if args.only in (None, "copies"):
        cases += [_copies_case(nb, jac) for nb in (4, 16, 64) for jac in (True, False)]
    if args.only in (None, "chains"):
        setup = damped_setup()
        cases += [_chain_case(setup, f) for f in ("chain_K2_phi0_restart.json", "chain_K4_phi0_restart.json")]
    rows = []
    for case in cases:
        t_dense, r_dense = _timed(case, None, args.repeat)
        t_block, r_block = _timed(case, case["block"], args.repeat)
        dp = float(np.max(np.abs(np.asarray(r_block.p) - np.asarray(r_dense.p)))) if np.size(r_block.p) else 0.0
        row = dict(problem=case["name"], n=case["n"], ode_blocks=case["block"], dense_cpu_s=t_dense,
                   blocks_cpu_s=t_block, ratio_dense_over_blocks=t_dense / t_block,
                   status_dense=int(r_dense.status), status_blocks=int(r_block.status),
                   niter_dense=int(r_dense.niter), niter_blocks=int(r_block.niter), nodes=int(r_block.x.size),
                   max_abs_p_difference=dp, load=os.getloadavg()[0])
        rows.append(row)
        print(f"{row['problem']}: dense {t_dense:.3f} s, blocks {t_block:.3f} s, ratio {row['ratio_dense_over_blocks']:.2f}, "
              f"status {row['status_dense']}/{row['status_blocks']}, niter {row['niter_dense']}/{row['niter_blocks']}, "
              f"|dp| {dp:.1e}", flush=True)
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text(json.dumps(dict(benchmark="bench_blocks", repeat=args.repeat, clock="process CPU time",
                                   environment=dict(cpus=os.cpu_count(), platform=platform.platform(),
                                                    python=sys.version.split()[0]),
                                   rows=rows), indent=1))
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
