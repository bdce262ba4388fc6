"""Benchmark: the main job's chain tasks with and without continuation correctors, side by side.

    python runs/bench_chain_stage.py [--periods 1 2] [--out runs/out]

Each K is solved as the ``chains`` stage does (:func:`shooting.study.chains.task_chain`: the chain
at zero total drawdown with both baselines), once with
``chain_coupling.STEP_CORRECTOR = False`` (every continuation step with the engine's full
globalization and fallback, the former way) and once with True (the default: the steps after a
path's first solve as continuation correctors without the fallback), in alternating order, in this
one process (no logs).  Per K and variant: wall and CPU seconds, the chain's status and fuel, both
baselines' fuel and status, the number of engine solves of the coupling and of the unconstrained
baseline, and the relative differences of every fuel to the first variant's.  Writes
``bench_chain_stage.json`` and prints a Markdown table.  Times only, no assertion.
"""
from __future__ import annotations

import argparse
import json
import os
import time

from shooting.models.config import DEFAULT
from shooting.problems.cruise import chain_coupling as cc
from shooting.study.chains import task_chain

VARIANTS = {"full globalization": False, "correctors": True}


def _fuels(out: dict) -> dict:
    b = out.get("baselines") or {}
    return dict(chain=out.get("fuel_kg"), glide_then_steady=(b.get("glide_then_steady") or {}).get("fuel_kg"),
                unconstrained=(b.get("unconstrained") or {}).get("fuel_kg"),
                unconstrained_status=(b.get("unconstrained") or {}).get("status"))


def run(K: int, variant: str) -> dict:
    cc.STEP_CORRECTOR = VARIANTS[variant]
    t0, c0 = time.perf_counter(), time.process_time()
    out = task_chain(K, DEFAULT)
    row = dict(K=K, variant=variant, seconds=time.perf_counter() - t0, cpu_s=time.process_time() - c0,
               status=out.get("status"), **_fuels(out))
    cp = out.get("coupling") or {}
    un = ((out.get("baselines") or {}).get("unconstrained") or {})
    row.update(coupling_solves=cp.get("solves"), unconstrained_solves=un.get("engine_solves"),
               unconstrained_reached=un.get("reached"))
    return row


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--periods", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--out", default=os.path.join("runs", "out"))
    a = ap.parse_args(argv)
    default = cc.STEP_CORRECTOR
    rows = []
    try:
        for i, K in enumerate(a.periods):
            names = list(VARIANTS) if i % 2 == 0 else list(VARIANTS)[::-1]
            for v in names:
                rows.append(run(K, v))
                print(rows[-1], flush=True)
    finally:
        cc.STEP_CORRECTOR = default
    print("| K | variant | wall s | CPU s | speed-up (CPU) | status | chain kg | glide-then-steady kg | "
          "unconstrained kg (status) | coupling solves | unconstrained solves (relax reached) | fuel rel. diff |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for K in a.periods:
        rs = {r["variant"]: r for r in rows if r["K"] == K}
        ref = rs["full globalization"]
        for v, r in rs.items():
            diffs = [abs(r[k] / ref[k] - 1.0) for k in ("chain", "glide_then_steady", "unconstrained")
                     if r.get(k) and ref.get(k)]
            r["fuel_rel_diff_max"] = max(diffs) if diffs else None
            print(f"| {K} | {v} | {r['seconds']:.1f} | {r['cpu_s']:.1f} | {ref['cpu_s'] / r['cpu_s']:.2f} | "
                  f"{r['status']} | {r['chain']} | {r['glide_then_steady']} | {r['unconstrained']} "
                  f"({r['unconstrained_status']}) | {r['coupling_solves']} | "
                  f"{r['unconstrained_solves']} ({r['unconstrained_reached']}) | {r['fuel_rel_diff_max']} |")
    os.makedirs(a.out, exist_ok=True)
    with open(os.path.join(a.out, "bench_chain_stage.json"), "w") as fh:
        json.dump(dict(rows=rows, load=os.getloadavg()), fh, indent=1, default=str)


if __name__ == "__main__":
    main()
