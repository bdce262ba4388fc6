"""Seeds of the exact TPBVP, the flown profile by DOP853 against Chebyshev Picard sweeps, side by side.

    python runs/bench_seed.py [--rounds 2] [--no-solves] [--out runs/out]

In one process, CPU time (``time.process_time``), the two ways of ``seed_flight.FLY_METHOD`` alternating
in order over ``--rounds`` rounds (the memo of ``prepare_seed`` off, so every call flies):

* per case (periodic-P1 ... P4, damped-P5; the case's model with the smooth atmosphere, as
  ``routes.case_setup`` builds it): ``prepare_seed`` "ivp" (``solve_ivp`` DOP853, brentq over
  flights) against "chebyshev" (batched spectral flights, a batched r_d scan), the number of
  flights (``fly_profile`` calls, or batched flights), and the differences of the two seeds:
  repaired r_d (m), J and mean Mach number (relative), V, Mach number and fuel flow samples
  (largest relative), alpha and gamma samples (largest absolute, deg), the unrepaired defect;
* a memo hit of ``prepare_seed`` (``seed.SEED_MEMO_SIZE`` > 0, the second call of the same seed);
* whole case solves both ways: ``solve_case("periodic-P1", both_atmospheres=False, floquet=False)``
  and periodic-P2 continued from that P1 solution (``solution_cache``), with their J and the
  seed's share (``seed_time_s``, wall clock).

Writes ``bench_seed.json`` and prints Markdown tables.  Times only, no assertion.
"""
from __future__ import annotations

import argparse
import json
import os
import time

import numpy as np

CASE_NAMES = ("periodic-P1", "periodic-P2", "periodic-P3", "periodic-P4", "damped-P5")
METHODS = ("ivp", "chebyshev")


def _case_model(name):
    """The case and its smooth-atmosphere model, as ``case_setup`` builds them."""
    from shooting.models.config import DEFAULT
    from shooting.problems.cases import case_config
    from shooting.problems.cruise.cases import CASES

    case = CASES[name]
    return case, case_config(case.seed_case, DEFAULT).replace(atmosphere="smooth")


class _FlightCounter:
    """Counts ``fly_profile`` calls (with the "ivp" method also the brentq flights) and batched flights."""

    def __init__(self, seed):
        self.seed, self.n_ivp, self.n_batch = seed, 0, 0
        self._ivp, self._batch = seed._fly_ivp, seed._fly_batch
        seed._fly_ivp = self._count("n_ivp", self._ivp)
        seed._fly_batch = self._count("n_batch", self._batch)

    def _count(self, attr, fn):
        def wrapped(*a, **k):
            setattr(self, attr, getattr(self, attr) + 1)
            return fn(*a, **k)
        return wrapped

    def reset(self):
        self.n_ivp = self.n_batch = 0

    def restore(self):
        self.seed._fly_ivp, self.seed._fly_batch = self._ivp, self._batch


def _differences(a, b) -> dict:
    """Differences of two ``prepare_seed`` results ``(params, seed, defect0)``, b against a."""
    (pa, sa, da), (pb, sb, db) = a, b
    rel = lambda x, y: float(np.max(np.abs(y - x) / np.abs(x)))  # noqa: E731
    return dict(r_d_m=float(pb["r_d_m"] - pa["r_d_m"]), J_rel=float(sb.J_kg_m / sa.J_kg_m - 1.0),
                mean_mach_rel=float(sb.mean_mach / sa.mean_mach - 1.0), V_rel_max=rel(sa.V, sb.V),
                mach_rel_max=rel(sa.mach, sb.mach), fuel_rel_max=rel(sa.fuel_kg_m[sa.s > 0], sb.fuel_kg_m[sb.s > 0]),
                mass_rel_max=rel(sa.m, sb.m), alpha_deg_max=float(np.max(np.abs(sb.alpha_deg - sa.alpha_deg))),
                gamma_deg_max=float(np.degrees(np.max(np.abs(sb.gamma - sa.gamma)))),
                defect0_diff=float(db - da), same_shapes=all(getattr(sa, k).shape == getattr(sb, k).shape
                                                           for k in ("r", "V", "alpha_deg", "fuel_kg_m")),
                converged=[bool(sa.converged), bool(sb.converged)])


def seeds(rounds: int) -> list:
    """``prepare_seed`` both ways per case (alternating order), with the differences."""
    from shooting.problems.cruise import seed as S
    from shooting.problems.cruise import seed_flight as F

    S.SEED_MEMO_SIZE = 0
    counter = _FlightCounter(F)
    rows = []
    try:
        for name in CASE_NAMES:
            case, cfg = _case_model(name)
            times, flights, out = {m: [] for m in METHODS}, {}, {}
            for k in range(rounds):
                for method in (METHODS if k % 2 == 0 else METHODS[::-1]):
                    F.FLY_METHOD = method
                    counter.reset()
                    t0 = time.process_time()
                    out[method] = S.prepare_seed(case, cfg, None, cfg.vehicle.mass0_kg)
                    times[method].append(time.process_time() - t0)
                    flights[method] = counter.n_ivp if method == "ivp" else counter.n_batch
            a, b = min(times["ivp"]), min(times["chebyshev"])
            row = dict(case=name, ivp_s=a, chebyshev_s=b, speedup=a / b, ivp_times_s=times["ivp"],
                       chebyshev_times_s=times["chebyshev"], ivp_flights=flights["ivp"],
                       chebyshev_batched_flights=flights["chebyshev"],
                       diff=_differences(out["ivp"], out["chebyshev"]))
            rows.append(row)
            d = row["diff"]
            print(f"{name}: prepare_seed ivp {a:.3f} s ({flights['ivp']} flights) / chebyshev {b:.4f} s "
                  f"({flights['chebyshev']} batched flights) = {a / b:.1f}x; r_d {d['r_d_m']:+.1e} m, "
                  f"J {d['J_rel']:+.1e}, V {d['V_rel_max']:.1e}, alpha {d['alpha_deg_max']:.1e} deg", flush=True)
    finally:
        counter.restore()
        F.FLY_METHOD = "chebyshev"
    return rows


def memo_hit() -> dict:
    """A second ``prepare_seed`` of periodic-P2 with the memo on."""
    from shooting.problems.cruise import seed as S

    size = S.SEED_MEMO_SIZE
    S.SEED_MEMO_SIZE = 16
    S.clear_seed_memo()
    case, cfg = _case_model("periodic-P2")
    try:
        t0 = time.process_time()
        S.prepare_seed(case, cfg)
        t1 = time.process_time()
        S.prepare_seed(case, cfg)
        t2 = time.process_time()
    finally:
        S.SEED_MEMO_SIZE = size
        S.clear_seed_memo()
    print(f"memo: first call {t1 - t0:.4f} s, hit {1e3 * (t2 - t1):.2f} ms", flush=True)
    return dict(first_s=t1 - t0, hit_s=t2 - t1)


def solves(rounds: int) -> list:
    """periodic-P1 and periodic-P2 from P1, whole case solves both ways (alternating order)."""
    from shooting.problems.cruise import kernel
    from shooting.problems.cruise import seed as S
    from shooting.problems.cruise import seed_flight as F
    from shooting.problems.cruise.solve import solve_case

    kernel.warm_up()
    S.SEED_MEMO_SIZE = 0
    runs = {m: [] for m in METHODS}
    try:
        for k in range(rounds):
            for method in (METHODS if k % 2 == 0 else METHODS[::-1]):
                F.FLY_METHOD = method
                out = {}
                t0 = time.process_time()
                r1 = solve_case("periodic-P1", both_atmospheres=False, floquet=False, seed_cache={})
                t1 = time.process_time()
                r2 = solve_case("periodic-P2", both_atmospheres=False, floquet=False, seed_cache={},
                                solution_cache={"periodic-P1": r1})
                t2 = time.process_time()
                for name, r, dt in (("periodic-P1", r1, t1 - t0), ("periodic-P2 from P1", r2, t2 - t1)):
                    out[name] = dict(cpu_s=dt, seed_wall_s=float(r["seed_time_s"]), success=bool(r.success),
                                     J_kg_m=r.get("J_kg_m"), iterations=int(r["iterations"]))
                runs[method].append(out)
                print(f"{method}: " + "; ".join(f"{n} {v['cpu_s']:.2f} s (seed {v['seed_wall_s']:.2f} s wall), "
                                                f"J {v['J_kg_m']}" for n, v in out.items()), flush=True)
    finally:
        F.FLY_METHOD = "chebyshev"
    rows = []
    for name in runs["ivp"][0]:
        a = min((r[name] for r in runs["ivp"]), key=lambda d: d["cpu_s"])
        b = min((r[name] for r in runs["chebyshev"]), key=lambda d: d["cpu_s"])
        Ja, Jb = a["J_kg_m"], b["J_kg_m"]
        rows.append(dict(solve=name, ivp=a, chebyshev=b, speedup=a["cpu_s"] / b["cpu_s"],
                         J_rel_diff=(abs(Jb - Ja) / abs(Ja)) if Ja and Jb else None))
    return rows


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--rounds", type=int, default=2, help="rounds, the two ways alternating in order")
    ap.add_argument("--no-solves", action="store_true", help="the seeds only")
    ap.add_argument("--out", default=os.path.join("runs", "out"))
    args = ap.parse_args(argv)

    result = dict(benchmark="bench_seed", clock="time.process_time", rounds=args.rounds,
                  load_average_start=os.getloadavg())
    result["seeds"] = seeds(args.rounds)
    result["memo"] = memo_hit()
    result["solves"] = [] if args.no_solves else solves(args.rounds)
    result["load_average_end"] = os.getloadavg()
    os.makedirs(args.out, exist_ok=True)
    path = os.path.join(args.out, "bench_seed.json")
    with open(path, "w") as fh:
        json.dump(result, fh, indent=1)

    print("\n| case | prepare_seed ivp s (flights) | chebyshev s (batched flights) | speed-up | r_d diff m "
          "| J rel | mean Mach rel | V rel max | Mach rel max | alpha max deg | gamma max deg |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for w in result["seeds"]:
        d = w["diff"]
        print(f"| {w['case']} | {w['ivp_s']:.3f} ({w['ivp_flights']}) | {w['chebyshev_s']:.4f} "
              f"({w['chebyshev_batched_flights']}) | {w['speedup']:.1f} | {d['r_d_m']:+.1e} | {d['J_rel']:+.1e} | "
              f"{d['mean_mach_rel']:+.1e} | {d['V_rel_max']:.1e} | {d['mach_rel_max']:.1e} | "
              f"{d['alpha_deg_max']:.1e} | {d['gamma_deg_max']:.1e} |")
    m = result["memo"]
    print(f"\nmemo of prepare_seed (periodic-P2): first call {m['first_s']:.4f} s, hit {1e3 * m['hit_s']:.2f} ms")
    if result["solves"]:
        print("\n| solve | CPU s ivp | CPU s chebyshev | speed-up | seed s ivp / chebyshev (wall) | J ivp "
              "| J chebyshev | relative difference |")
        print("|---|---|---|---|---|---|---|---|")
        for w in result["solves"]:
            a, b = w["ivp"], w["chebyshev"]
            dd = "n/a" if w["J_rel_diff"] is None else f"{w['J_rel_diff']:.1e}"
            print(f"| {w['solve']} | {a['cpu_s']:.2f} | {b['cpu_s']:.2f} | {w['speedup']:.2f} | "
                  f"{a['seed_wall_s']:.2f} / {b['seed_wall_s']:.2f} | {a['J_kg_m']} | {b['J_kg_m']} | {dd} |")
    print(f"\nload average {result['load_average_start']} -> {result['load_average_end']}; wrote {path}")


if __name__ == "__main__":
    main()
