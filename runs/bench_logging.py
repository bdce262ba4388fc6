"""Telemetry overhead: the same solves with sinks off and on, side by side in one run.

Solve: ``shooting.engine.solve_bvp`` on a cruise stand-in with the real flight
model (``shooting.models.eom_range_V``: states h, V, gamma, m against range,
constant alpha and throttle as the unknown parameters, start at a trim point
and return to its altitude and speed after 300 km; ``m`` shooting nodes), until
the cruise TPBVP of the paper is available.  Configurations, interleaved and
repeated (median wall time):

* ``off``             no sinks (``NullSink``)
* ``mcap``            ``open_sinks(mcap=...)``
* ``rrd``             ``open_sinks(rrd=...)``
* ``both``            ``open_sinks(mcap=..., rrd=...)``: the default of the entry points
* ``both+iterates``   ``both`` with ``rrd_iterates=True`` and ``solve_bvp(..., trajectory=True)``

Wall time and process CPU time (all threads, so rerun's background writer is
counted) are both reported; CPU time is the steadier one on a shared machine.

Each configuration is timed as ``single`` sessions (open the files, one solve,
close) and as a ``batch`` session (``--batch`` solves into the same files, as the
table commands do).  The fixed cost of a file (open, blueprint, close) and the
cost per evaluation are reported separately, to extrapolate to other solves.

Also the encoding micro-benchmark behind the MCAP array format: base64 of the
little-endian bytes against plain JSON lists (encode + decode of an (n, K) array).

Writes ``runs/out/bench_logging.json``; ``--quick`` for a short run.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from logging_tools import encoding, open_sinks  # noqa: E402
from shooting.engine import solve_bvp  # noqa: E402
from shooting.models import DEFAULT, eom_range_V, trim  # noqa: E402

CONFIGS = ["off", "mcap", "rrd", "both", "both+iterates"]
NAMES = ["h_m", "V_m_s", "gamma_rad", "m_kg"]


def cruise_problem(h0=30e3, mach=8.0, R=300e3, m=30, perturb=0.05):
    """``(args, kwargs)`` of solve_bvp for the cruise stand-in (see module docstring)."""
    tr = trim(h0, mach)
    V0, m0 = float(tr.V_m_s), DEFAULT.vehicle.mass0_kg

    def fun(x, y, p):
        return np.vstack(eom_range_V(y[0], y[1], y[2], y[3], p[0], p[1], DEFAULT, check=False))

    def bc(ya, yb, p):
        return np.array([(ya[0] - h0) / 1e3, (ya[1] - V0) / 1e2, ya[2] * 1e2, (ya[3] - m0) / 1e3,
                         (yb[0] - h0) / 1e3, (yb[1] - V0) / 1e2])

    x = np.linspace(0.0, R, m)
    y = np.vstack([np.full(m, h0), np.full(m, V0), np.zeros(m), np.full(m, m0)])
    p = np.array([float(tr.alpha_deg), float(tr.throttle)]) * (1.0 + perturb)
    return (fun, bc, x, y, p), {"state_names": NAMES, "x_name": "range_m", "name": "cruise_standin",
                                "max_iter": 50}


def session(cfg: str, problem, n_solves: int, out_dir: Path):
    """Open the files of ``cfg``, run ``n_solves`` solves, close; return (seconds, nfev, bytes)."""
    args, kw = problem
    mcap = out_dir / f"{cfg}.mcap" if cfg != "off" and cfg != "rrd" else None
    rrd = out_dir / f"{cfg}.rrd" if cfg not in ("off", "mcap") else None
    iterates = cfg == "both+iterates"
    nfev, status = 0, set()
    c0, t0 = time.process_time(), time.perf_counter()
    with open_sinks(mcap=mcap, rrd=rrd, name="bench", rrd_iterates=iterates) as sink:
        for _ in range(n_solves):
            res = solve_bvp(*args, sinks=sink, trajectory=iterates, **kw)
            nfev += int(res.nfev)
            status.add(int(res.status))
    dt, cpu = time.perf_counter() - t0, time.process_time() - c0
    size = sum(p.stat().st_size for p in (mcap, rrd) if p is not None)
    return dt, cpu, nfev, size, sorted(status)


def bench_solves(problem, repeats: int, batch: int):
    rows = {}
    with tempfile.TemporaryDirectory() as tmp:
        session("both+iterates", problem, 1, Path(tmp))  # warm-up: imports, rerun runtime, caches
        for kind, n_solves in (("single", 1), ("batch", batch)):
            times = {c: [] for c in CONFIGS}
            cpus = {c: [] for c in CONFIGS}
            info = {}
            for _ in range(repeats):
                for c in CONFIGS:
                    dt, cpu, nfev, size, status = session(c, problem, n_solves, Path(tmp))
                    times[c].append(dt)
                    cpus[c].append(cpu)
                    info[c] = {"nfev": nfev, "status": status, "file_bytes": size}
            off = statistics.median(times["off"])
            off_cpu = statistics.median(cpus["off"])
            rows[kind] = {"solves_per_session": n_solves, "configs": {}}
            for c in CONFIGS:
                med, med_cpu = statistics.median(times[c]), statistics.median(cpus[c])
                rows[kind]["configs"][c] = {
                    "median_s": med, "times_s": times[c], "median_cpu_s": med_cpu, **info[c],
                    "overhead_ratio": med / off - 1.0,
                    "cpu_overhead_ratio": med_cpu / off_cpu - 1.0,
                    "overhead_ms_per_evaluation": 1e3 * (med - off) / max(info[c]["nfev"], 1)}
    # fixed cost per file and cost per evaluation, from the two session kinds
    fixed = {}
    for c in CONFIGS[1:]:
        s, b = rows["single"]["configs"][c], rows["batch"]["configs"][c]
        so, bo = rows["single"]["configs"]["off"], rows["batch"]["configs"]["off"]
        extra_single, extra_batch = s["median_s"] - so["median_s"], b["median_s"] - bo["median_s"]
        per_eval = (extra_batch - extra_single) / max(b["nfev"] - s["nfev"], 1)
        fixed[c] = {"per_evaluation_ms": 1e3 * per_eval,
                    "per_file_ms": 1e3 * (extra_single - per_eval * s["nfev"])}
    return rows, fixed


def bench_encoding(n: int, K: int, repeats: int):
    rng = np.random.default_rng(1)
    arr = rng.standard_normal((n, K))

    def best(fn):
        out = np.inf
        for _ in range(repeats):
            t0 = time.perf_counter()
            fn()
            out = min(out, time.perf_counter() - t0)
        return out

    b64 = best(lambda: encoding.loads(encoding.dumps({"y": arr})))
    lists = best(lambda: np.array(json.loads(json.dumps({"y": arr.tolist()}))["y"]))
    back = encoding.loads(encoding.dumps({"y": arr}))["y"]
    return {"shape": [n, K], "base64_s": b64, "json_list_s": lists, "list_over_base64": lists / b64,
            "base64_bytes": len(encoding.dumps({"y": arr})), "json_list_bytes": len(json.dumps(arr.tolist())),
            "base64_exact": bool(back.tobytes() == arr.tobytes())}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="fewer repeats and solves")
    p.add_argument("--out", default=str(ROOT / "runs" / "out" / "bench_logging.json"))
    args = p.parse_args(argv)
    repeats, batch = (2, 3) if args.quick else (7, 10)
    problem = cruise_problem()
    t0 = time.perf_counter()
    solve_bvp(*problem[0], **problem[1])
    rows, fixed = bench_solves(problem, repeats, batch)
    both = rows["single"]["configs"]["both"]["overhead_ratio"]
    result = {
        "benchmark": "bench_logging",
        "machine": {"python": platform.python_version(), "cpus": os.cpu_count(), "platform": platform.platform()},
        "problem": {"description": "cruise stand-in: shooting.models.eom_range_V, n=4, k=2, m=30, R=300 km",
                    "first_solve_s": time.perf_counter() - t0},
        "sessions": rows,
        "fixed_and_per_evaluation_cost": fixed,
        "encoding": bench_encoding(10, 2001, 20),
        "goal": "overhead_ratio <= 0.10 at default settings ('both')",
        "goal_met_single": bool(both <= 0.10),
        "goal_met_batch": bool(rows["batch"]["configs"]["both"]["overhead_ratio"] <= 0.10),
    }
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(result, indent=2))
    for kind, r in rows.items():
        print(f"{kind} sessions ({r['solves_per_session']} solve(s) each, median of {repeats}):")
        for c, v in r["configs"].items():
            print(f"  {c:14s} {v['median_s'] * 1e3:8.1f} ms  overhead {100 * v['overhead_ratio']:+6.1f} % wall, "
                  f"{100 * v['cpu_overhead_ratio']:+6.1f} % CPU  ({v['nfev']} evaluations, "
                  f"{v['file_bytes'] / 1e3:.0f} kB)")
    print("cost of the files:")
    for c, v in fixed.items():
        print(f"  {c:14s} {v['per_file_ms']:6.1f} ms per file + {v['per_evaluation_ms']:5.2f} ms per evaluation")
    e = result["encoding"]
    print(f"encoding {e['shape']}: base64 {e['base64_s'] * 1e3:.2f} ms, JSON lists {e['json_list_s'] * 1e3:.2f} ms "
          f"({e['list_over_base64']:.1f}x slower, {e['json_list_bytes'] / e['base64_bytes']:.1f}x larger)")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
