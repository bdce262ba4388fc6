"""The compiled kernel of the cruise necessary conditions against the numpy implementation, side by side.

    python runs/bench_kernel.py [--calls 30] [--repeat 1] [--no-solves] [--out runs/out]

In one process, process CPU time (``time.process_time``):

* per call, numpy (``CruiseOCP._rhs_numpy``, ``jacobian._rhs_and_jacobian_numpy``) against the kernel
  (:func:`shooting.problems.cruise.kernel.rhs`, :func:`~shooting.problems.cruise.kernel.rhs_and_jacobian`),
  f (alpha* included) and f with its Jacobian, on 4, 40 and 120 points around the stored P2 state
  (constant mass) and the stored P4 state (varying mass, free r_f), smooth atmosphere and the 1976
  standard; the two ways alternate in blocks of ``--calls`` calls;
* whole solves with ``kernel.ENABLED`` False and True: the periodic-P1 case solve (its seed included),
  periodic-P2 continued from that P1 solution, and P1's re-solve under the 1976 standard
  (``finish_case(..., both_atmospheres=True)``), each with its J both ways and their relative
  difference, and the CPU time inside the engine's solves (``shoot.solve_bvp``) besides the whole call;
* the kernels' first-call compile time and their load from numba's on-disk cache, each in a fresh
  process (a temporary ``NUMBA_CACHE_DIR``), and the import time of the kernel module (numba's own).

Writes ``bench_kernel.json`` and prints Markdown tables.  Times only, no assertion.
"""
from __future__ import annotations

import argparse
import copy
import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

Y_P2 = [3.9014357258795425, 4.721285969729168, 0.17145275975802532, -0.09223215255725842, -4.488368662362461,
        -0.2539560348181612, 0.0, 0.0]
Y_P4 = [3.8850401813256203, 4.844023772176126, 0.05987406337054696, 8.993, -0.10677279810482669,
        -4.540179173978741, -0.2820416042360127, 0.17841711222215365, 0.0, 0.0]

_CHILD = """
import json, time
t0 = time.perf_counter()
from shooting.problems.cruise import kernel
t1 = time.perf_counter()
per = kernel.warm_up()
t2 = time.perf_counter()
print(json.dumps(dict(import_s=t1 - t0, warm_up_s=t2 - t1, per_kernel_s=per)))
"""


def _problems():
    from shooting.models.config import DEFAULT
    from shooting.problems.cases import case_config
    from shooting.problems.cruise.ocp import CruiseOCP

    out = []
    for atm in ("smooth", "us1976"):
        p2 = CruiseOCP(cfg=case_config("P2", DEFAULT).replace(atmosphere=atm), mean_mach=14.928486597849313,
                       throttle=(1.0, 0.0))
        p4 = CruiseOCP(cfg=case_config("P4", DEFAULT).replace(atmosphere=atm), mass_varying=True, free_range=True,
                       mean_mach=15.25, r_f_m=1_173_226.0, throttle=(1.0, 0.0))
        out.append((f"P2 layout, {atm}", p2, Y_P2, np.array([0.5107, 0.26732])))
        out.append((f"P4 layout, {atm}", p4, Y_P4, np.array([0.43477, 0.24132, 1.15329])))
    return out


def _columns(y0, m):
    """``m`` states (n, m) spread around ``y0`` (a few per cent in h, V, the costates; gamma +-30 %)."""
    y0 = np.asarray(y0, float)
    nx = (y0.size - 2) // 2
    w = np.linspace(-1.0, 1.0, m)
    Y = np.repeat(y0[:, None], m, axis=1)
    Y[0] *= 1.0 + 0.02 * w
    Y[1] *= 1.0 - 0.03 * w
    Y[2] += 0.3 * np.abs(y0[2]) * w
    Y[nx:2 * nx] *= 1.0 + 0.02 * w
    return Y


def _cpu_per_call(fn, calls):
    c0 = time.process_time()
    for _ in range(calls):
        fn()
    return (time.process_time() - c0) / calls


def per_call(calls: int, sizes=(4, 40, 120)):
    from shooting.problems.cruise import kernel
    from shooting.problems.cruise.jacobian import _rhs_and_jacobian_numpy

    rows = []
    for label, ocp, y0, p in _problems():
        for m in sizes:
            if label.startswith("P4") and m != 40:
                continue
            Y = _columns(y0, m)
            s = (np.arange(m) % 2).astype(float)
            ways = dict(f_numpy=lambda: ocp._rhs_numpy(Y, s, p), f_kernel=lambda: kernel.rhs(ocp, Y, s, p),
                        jac_numpy=lambda: _rhs_and_jacobian_numpy(ocp, Y, s, p),
                        jac_kernel=lambda: kernel.rhs_and_jacobian(ocp, Y, s, p))
            for fn in ways.values():
                fn()
            best = {k: np.inf for k in ways}
            for _ in range(3):  # alternating blocks, the best block of each
                for k, fn in ways.items():
                    best[k] = min(best[k], _cpu_per_call(fn, calls))
            row = dict(problem=label, points=m, **{f"{k}_ms": 1e3 * v for k, v in best.items()})
            row["f_speedup"] = best["f_numpy"] / best["f_kernel"]
            row["jac_speedup"] = best["jac_numpy"] / best["jac_kernel"]
            rows.append(row)
            print(f"{label}, m = {m}: f {row['f_numpy_ms']:.3f} / {row['f_kernel_ms']:.3f} ms "
                  f"({row['f_speedup']:.1f}x), f + Jacobian {row['jac_numpy_ms']:.3f} / {row['jac_kernel_ms']:.3f} ms "
                  f"({row['jac_speedup']:.1f}x)", flush=True)
    return rows


class _EngineClock:
    """CPU time inside the engine's solves of the cruise problems (``solve_bvp`` wrapped where the
    cruise modules call it: :mod:`~shooting.problems.cruise.shoot`, ``layers``, ``relaxed``, ``glide``;
    a solve inside another counts once)."""

    def __init__(self):
        import importlib

        self.cpu_s, self.solves, self.depth = 0.0, 0, 0
        for name in ("shoot", "layers", "relaxed", "glide"):
            mod = importlib.import_module(f"shooting.problems.cruise.{name}")
            mod.solve_bvp = self._wrap(mod.solve_bvp)

    def _wrap(self, inner):
        def solve_bvp(*a, **kw):
            self.depth += 1
            c0 = time.process_time()
            try:
                return inner(*a, **kw)
            finally:
                self.depth -= 1
                if self.depth == 0:
                    self.cpu_s += time.process_time() - c0
                    self.solves += 1
        return solve_bvp

    def take(self):
        out = (self.cpu_s, self.solves)
        self.cpu_s, self.solves = 0.0, 0
        return out


def _timed(clock, fn):
    clock.take()
    c0 = time.process_time()
    r = fn()
    cpu = time.process_time() - c0
    eng, n = clock.take()
    return r, dict(cpu_s=cpu, engine_cpu_s=eng, engine_solves=n)


def solves(repeat: int):
    from shooting.models.config import DEFAULT
    from shooting.problems.cruise import kernel
    from shooting.problems.cruise.solve import SolveOptions, finish_case, solve_case

    clock = _EngineClock()
    runs = {False: [], True: []}
    for k in range(repeat):
        for on in ((False, True) if k % 2 == 0 else (True, False)):
            kernel.ENABLED = on
            out = {}
            r1, out["periodic-P1"] = _timed(clock, lambda: solve_case("periodic-P1", both_atmospheres=False,
                                                                      floquet=False, seed_cache={}))
            out["periodic-P1"]["J_kg_m"] = r1.get("J_kg_m")
            r2, out["periodic-P2 from P1"] = _timed(clock, lambda: solve_case(
                "periodic-P2", both_atmospheres=False, floquet=False, seed_cache={},
                solution_cache={"periodic-P1": r1}))
            out["periodic-P2 from P1"]["J_kg_m"] = r2.get("J_kg_m")
            r3 = copy.copy(r1)
            _, out["P1 re-solved under US 1976"] = _timed(clock, lambda: finish_case(
                r3, DEFAULT, SolveOptions(), both_atmospheres=True, compare=False, floquet=False))
            out["P1 re-solved under US 1976"]["J_kg_m"] = r3.get("J_us1976_kg_m")
            runs[on].append(out)
            print(f"kernel {'on' if on else 'off'}: " + "; ".join(
                f"{name} {v['cpu_s']:.2f} s (engine {v['engine_cpu_s']:.2f} s), J {v['J_kg_m']}"
                for name, v in out.items()), flush=True)
    kernel.ENABLED = True
    rows = []
    for name in runs[True][0]:
        a = min((r[name] for r in runs[False]), key=lambda d: d["cpu_s"])
        b = min((r[name] for r in runs[True]), key=lambda d: d["cpu_s"])
        Ja, Jb = a["J_kg_m"], b["J_kg_m"]
        rows.append(dict(solve=name, numpy=a, kernel=b, speedup=a["cpu_s"] / b["cpu_s"],
                         engine_speedup=a["engine_cpu_s"] / max(b["engine_cpu_s"], 1e-12),
                         J_rel_diff=(abs(Ja - Jb) / abs(Ja)) if Ja and Jb else None))
    return rows


def compile_times():
    """Compile and cached load of every kernel, each in a fresh process with its own cache directory."""
    out = {}
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        for key in ("compile", "cached_load"):
            proc = subprocess.run([sys.executable, "-c", _CHILD], env=env, capture_output=True, text=True, check=True)
            out[key] = json.loads(proc.stdout.strip().splitlines()[-1])
            print(f"{key}: import {out[key]['import_s']:.2f} s, warm_up {out[key]['warm_up_s']:.2f} s", flush=True)
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--calls", type=int, default=30, help="calls per timed block")
    ap.add_argument("--repeat", type=int, default=1, help="rounds of the whole solves (alternating order)")
    ap.add_argument("--no-solves", action="store_true", help="per-call and compile times only")
    ap.add_argument("--out", default=os.path.join("runs", "out"))
    args = ap.parse_args(argv)
    from shooting.problems.cruise import kernel

    result = dict(benchmark="bench_kernel", load_average_start=os.getloadavg())
    result["compile"] = compile_times()
    kernel.warm_up()
    result["per_call"] = per_call(args.calls)
    result["solves"] = [] if args.no_solves else solves(args.repeat)
    result["load_average_end"] = os.getloadavg()
    os.makedirs(args.out, exist_ok=True)
    path = os.path.join(args.out, "bench_kernel.json")
    with open(path, "w") as fh:
        json.dump(result, fh, indent=1)

    print("\n| problem | points | f numpy ms | f kernel ms | speed-up | f + Jacobian numpy ms | kernel ms | speed-up |")
    print("|---|---|---|---|---|---|---|---|")
    for w in result["per_call"]:
        print(f"| {w['problem']} | {w['points']} | {w['f_numpy_ms']:.3f} | {w['f_kernel_ms']:.3f} | "
              f"{w['f_speedup']:.1f} | {w['jac_numpy_ms']:.3f} | {w['jac_kernel_ms']:.3f} | {w['jac_speedup']:.1f} |")
    if result["solves"]:
        print("\n| solve | CPU s numpy | CPU s kernel | speed-up | engine s numpy | engine s kernel | engine speed-up "
              "| J numpy | J kernel | relative difference |")
        print("|---|---|---|---|---|---|---|---|---|---|")
        for w in result["solves"]:
            a, b = w["numpy"], w["kernel"]
            d = "n/a" if w["J_rel_diff"] is None else f"{w['J_rel_diff']:.1e}"
            print(f"| {w['solve']} | {a['cpu_s']:.2f} | {b['cpu_s']:.2f} | {w['speedup']:.2f} | {a['engine_cpu_s']:.2f} | "
                  f"{b['engine_cpu_s']:.2f} | {w['engine_speedup']:.2f} | {a['J_kg_m']} | {b['J_kg_m']} | {d} |")
    c = result["compile"]
    print(f"\nfresh process: import of the kernel module {c['compile']['import_s']:.2f} s; first call (compile) "
          f"{c['compile']['warm_up_s']:.2f} s; cached load {c['cached_load']['warm_up_s']:.2f} s "
          f"(import {c['cached_load']['import_s']:.2f} s)")
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
