"""Telemetry overhead: the same solves with sinks off and on, side by side in one run.

Representative solve: the exact cruise TPBVP ``periodic-P1``
(``shooting.problems.cruise.solve_case``, smooth atmosphere only, seed
cached), through ``shooting.engine.solve_bvp``.  A fast stand-in is timed too:
``solve_bvp`` on states (h, V, gamma, m) of the flight model against range with
constant alpha and throttle as parameters (300 km, 30 nodes; a few ms per
evaluation, so the logging cost per evaluation weighs far more than in the
cruise TPBVP), in single-solve sessions and 5 solves per session (as the table
commands log); ``--quick`` runs the stand-in only.

Configurations, interleaved and repeated:

* ``off``             no sinks (``NullSink``)
* ``mcap``            ``open_sinks(mcap=...)``
* ``rrd``             ``open_sinks(rrd=...)``
* ``both``            ``open_sinks(mcap=..., rrd=...)``: the default of the entry points
* ``both+iterates``   ``both`` with ``rrd_iterates=True`` and ``trajectory=True`` in the engine
                      (stand-in only)

Per session (open the files, the solves, close) it records the wall time, the
process CPU time (all threads, so rerun's background writer is counted), and
the time spent inside the sink calls on the solver's thread (with, for the cruise
case, the conversion of every record to physical quantities by
``shooting.problems.cruise.telemetry.PhysicalSink``) plus opening and closing the files (timed directly, hence free of the solve's run-to-run noise,
which on a shared machine exceeds the logging cost of a long solve).  The
overhead ratio reported against the 10 % goal is that direct time over the
median ``off`` solve time; the wall and CPU ratios are given beside it.

Also the encoding micro-benchmark behind the MCAP array format: base64 of the
little-endian bytes against plain JSON lists (encode + decode of an (n, K) array).

Writes ``runs/out/bench_logging.json``.
"""
from __future__ import annotations

import argparse
import collections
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
from shooting.engine import Telemetry, solve_bvp  # noqa: E402
from shooting.models import DEFAULT, eom_range_V, trim  # noqa: E402

NAMES = ["h_m", "V_m_s", "gamma_rad", "m_kg"]


class TimedSink:
    """Forward the events to ``sink`` and add up the seconds spent in each kind of call."""

    def __init__(self, sink):
        self.sink = sink
        self.seconds = collections.Counter()
        self.calls = collections.Counter()

    def _call(self, name, *args):
        t0 = time.perf_counter()
        getattr(self.sink, name)(*args)
        self.seconds[name] += time.perf_counter() - t0
        self.calls[name] += 1

    def start(self, info):
        self._call("start", info)

    def iterate(self, record):
        self._call("iterate", record)

    def log(self, level, text):
        self._call("log", level, text)

    def finish(self, final):
        self._call("finish", final)


def standin_problem(h0=30e3, mach=8.0, R=300e3, m=30, perturb=0.05):
    """``solve(sink, trajectory) -> nfev`` for the flight-model stand-in (see module docstring)."""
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

    def solve(sink, trajectory=False):
        telemetry = Telemetry(sinks=sink, trajectory=trajectory, state_names=NAMES, x_name="range_m",
                              name="cruise_standin")
        res = solve_bvp(fun, bc, x, y, p, telemetry=telemetry, max_iter=50, tol=1e-10, newton_tol="tol",
                        rtol=1e-10, atol=1e-12, steps_per_segment=1.0)
        return int(res.nfev), int(res.status)

    return solve


#: seconds spent converting records to physical quantities (the cruise sink adapter), per session
CONVERT = collections.Counter()


def _time_physical_conversion():
    """Count the cruise adapter's conversion (it runs before the timed sinks) as logging time."""
    from shooting.problems.cruise.telemetry import PhysicalSink

    if getattr(PhysicalSink, "_bench_timed", False):
        return
    inner = PhysicalSink._with_physical

    def timed(self, record):
        t0 = time.perf_counter()
        try:
            return inner(self, record)
        finally:
            CONVERT["s"] += time.perf_counter() - t0
            CONVERT["calls"] += 1

    PhysicalSink._with_physical = timed
    PhysicalSink._bench_timed = True


def cruise_problem(case="periodic-P1"):
    """``solve(sink, trajectory) -> nfev`` for an exact cruise case (seed prepared once)."""
    from shooting.problems.cruise import solve_case

    _time_physical_conversion()

    cache: dict = {}

    def solve(sink, trajectory=False):
        r = solve_case(case, sinks=sink, both_atmospheres=False, seed_cache=cache)
        return int(r.nfev), int(r.engine.status)

    solve(None)  # the seed, outside the measurements
    return solve


def session(cfg, solve, n_solves, out_dir: Path) -> dict:
    mcap = out_dir / f"{cfg}.mcap" if cfg in ("mcap", "both", "both+iterates") else None
    rrd = out_dir / f"{cfg}.rrd" if cfg in ("rrd", "both", "both+iterates") else None
    iterates = cfg == "both+iterates"
    nfev, status = 0, set()
    CONVERT.clear()
    c0, t0 = time.process_time(), time.perf_counter()
    cm = open_sinks(mcap=mcap, rrd=rrd, name="bench", rrd_iterates=iterates)
    sink = cm.__enter__()
    t_open = time.perf_counter() - t0
    timed = TimedSink(sink)
    try:
        for _ in range(n_solves):
            n, st = solve(timed if cfg != "off" else None, iterates)
            nfev += n
            status.add(st)
    finally:
        t1 = time.perf_counter()
        cm.__exit__(None, None, None)
        t_close = time.perf_counter() - t1
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    in_sink = sum(timed.seconds.values()) + CONVERT["s"]
    return {"wall_s": wall, "cpu_s": cpu, "nfev": nfev, "status": sorted(status),
            "sink_calls_s": in_sink, "physical_conversion_s": CONVERT["s"],
            "open_close_s": t_open + t_close, "logging_s": in_sink + t_open + t_close,
            "per_call_ms": {k: 1e3 * timed.seconds[k] / timed.calls[k] for k in timed.calls},
            "file_bytes": sum(p.stat().st_size for p in (mcap, rrd) if p is not None)}


def bench(solve, configs, repeats, n_solves):
    runs = {c: [] for c in configs}
    with tempfile.TemporaryDirectory() as tmp:
        session(configs[-1], solve, 1, Path(tmp))  # warm-up: imports, rerun runtime, caches
        for _ in range(repeats):
            for c in configs:
                runs[c].append(session(c, solve, n_solves, Path(tmp)))
    med = {c: {k: statistics.median(r[k] for r in runs[c])
               for k in ("wall_s", "cpu_s", "logging_s", "sink_calls_s", "physical_conversion_s", "open_close_s")}
           for c in configs}
    off_wall, off_cpu = med["off"]["wall_s"], med["off"]["cpu_s"]
    out = {"solves_per_session": n_solves, "repeats": repeats, "configs": {}}
    for c in configs:
        last = runs[c][-1]
        out["configs"][c] = {
            **{f"median_{k}": v for k, v in med[c].items()},
            "nfev": last["nfev"], "status": last["status"], "file_bytes": last["file_bytes"],
            "per_call_ms": last["per_call_ms"],
            "overhead_ratio": med[c]["logging_s"] / off_wall,
            "wall_overhead_ratio": med[c]["wall_s"] / off_wall - 1.0,
            "cpu_overhead_ratio": med[c]["cpu_s"] / off_cpu - 1.0,
            "wall_s": [r["wall_s"] for r in runs[c]],
        }
    return out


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


def _print(title, r):
    print(f"{title} ({r['solves_per_session']} solve(s) per session, median of {r['repeats']}):")
    for c, v in r["configs"].items():
        print(f"  {c:14s} {v['median_wall_s'] * 1e3:9.1f} ms wall  logging {v['median_logging_s'] * 1e3:7.2f} ms "
              f"= {100 * v['overhead_ratio']:5.2f} %  (wall {100 * v['wall_overhead_ratio']:+6.1f} %, "
              f"CPU {100 * v['cpu_overhead_ratio']:+6.1f} %; {v['nfev']} evaluations, "
              f"{v['file_bytes'] / 1e3:.0f} kB)")


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="the fast stand-in only")
    p.add_argument("--cruise-only", action="store_true", help="the cruise TPBVP periodic-P1 only")
    p.add_argument("--repeats", type=int, default=None)
    p.add_argument("--out", default=str(ROOT / "runs" / "out" / "bench_logging.json"))
    args = p.parse_args(argv)
    fast = ["off", "mcap", "rrd", "both", "both+iterates"]
    result = {
        "benchmark": "bench_logging",
        "machine": {"python": platform.python_version(), "cpus": os.cpu_count(), "platform": platform.platform(),
                    "load_average_1min_at_start": os.getloadavg()[0]},
        "goal": "overhead_ratio <= 0.10 at default settings (config 'both')",
    }
    rep = args.repeats or 3
    if not args.cruise_only:
        standin = standin_problem()
        result["standin_single"] = bench(standin, fast, rep, 1)
        result["standin_batch"] = bench(standin, fast, rep, 5)
        _print("stand-in, single sessions", result["standin_single"])
        _print("stand-in, 5 solves per session", result["standin_batch"])
    if not args.quick:
        cruise = cruise_problem()
        result["cruise_P1"] = bench(cruise, ["off", "mcap", "rrd", "both"], args.repeats or 3, 1)
        _print("cruise TPBVP periodic-P1", result["cruise_P1"])
        result["goal_met"] = bool(result["cruise_P1"]["configs"]["both"]["overhead_ratio"] <= 0.10)
    result["encoding"] = e = bench_encoding(10, 2001, 20)
    print(f"encoding {e['shape']}: base64 {e['base64_s'] * 1e3:.2f} ms, JSON lists {e['json_list_s'] * 1e3:.2f} ms "
          f"({e['list_over_base64']:.1f}x slower, {e['json_list_bytes'] / e['base64_bytes']:.1f}x larger)")
    result["machine"]["load_average_1min_at_end"] = os.getloadavg()[0]
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(result, indent=2))
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
