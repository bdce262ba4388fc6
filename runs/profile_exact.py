"""Profile of the exact stage of ``shooting reproduce``: cProfile and one row per engine solve.

    python runs/profile_exact.py [--out runs/out/profile] [--cases periodic-P1 ...] [--top 25]

Every ``solve_bvp`` call of the cruise problems (``shoot``, ``relaxed``, ``glide``) is wrapped to
record its name (the telemetry name), wall time, Newton iterations, residual evaluations
(integrations of all segments), Jacobian evaluations (variational integrations) and success.
Writes ``profile.json`` (per-solve rows, totals by kind) and ``cprofile.txt`` (cumulative) and
prints the Markdown table of ``docs/profile.md``.  The exact stage runs serially here
(``jobs=1``), so that the times add up.
"""
from __future__ import annotations

import argparse
import cProfile
import inspect
import io
import json
import os
import pstats
import re
import time

from shooting.problems.cruise import glide, relaxed, shoot

ROWS = []


def _wrap(mod):
    inner = mod.solve_bvp

    def solve_bvp(*a, **kw):
        tel = kw.get("telemetry")
        name = getattr(tel, "name", None) or kw.get("name") or "?"
        t0 = time.perf_counter()
        r = inner(*a, **kw)
        ROWS.append(dict(name=str(name), module=mod.__name__.rsplit(".", 1)[-1], time_s=time.perf_counter() - t0,
                         niter=int(r.niter), nfev=int(r.nfev), njev=int(getattr(r, "njev", 0) or 0),
                         success=bool(r.success), status=int(r.status)))
        return r

    mod.solve_bvp = solve_bvp


def kind_of(name: str) -> str:
    """The group of a solve from its telemetry name."""
    for pat, kind in ((r"us1976, parameterized", "comparison (US 1976 re-solve)"), (r"us1976", "US 1976 re-solve"),
                      (r"r_f continuation to", "comparison (r_f to parameterized)"),
                      (r"r_f continuation|free r_f|second-order", "free r_f"),
                      (r"relaxed", "relaxed discovery"), (r"^continuation$", "mean-Mach continuation"),
                      (r"glide", "glide")):
        if re.search(pat, name):
            return kind
    return "case solve (seed / continued / polished)"


def totals(rows):
    out = {}
    for r in rows:
        k = out.setdefault(kind_of(r["name"]), dict(solves=0, failed=0, time_s=0.0, niter=0, nfev=0, njev=0,
                                                    failed_time_s=0.0))
        k["solves"] += 1
        k["failed"] += not r["success"]
        k["failed_time_s"] += 0.0 if r["success"] else r["time_s"]
        for f in ("time_s", "niter", "nfev", "njev"):
            k[f] += r[f]
    return out


def markdown(tot, wall):
    lines = ["| solves of | count | failed | wall s | share | Newton it. | residual evals | Jacobians | s / solve "
             "| s in failed solves |", "|---|---|---|---|---|---|---|---|---|---|"]
    for k, v in sorted(tot.items(), key=lambda kv: -kv[1]["time_s"]):
        lines.append(f"| {k} | {v['solves']} | {v['failed']} | {v['time_s']:.1f} | {100 * v['time_s'] / wall:.0f} % "
                     f"| {v['niter']} | {v['nfev']} | {v['njev']} | {v['time_s'] / v['solves']:.2f} "
                     f"| {v['failed_time_s']:.1f} |")
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=os.path.join("runs", "out", "profile"))
    ap.add_argument("--cases", nargs="*")
    ap.add_argument("--top", type=int, default=30)
    a = ap.parse_args(argv)
    for m in (shoot, relaxed, glide):
        _wrap(m)
    from shooting.study import exact

    os.makedirs(a.out, exist_ok=True)
    prof = cProfile.Profile()
    t0 = time.perf_counter()
    prof.enable()
    serial = {"jobs": 1} if "jobs" in inspect.signature(exact.solve_all).parameters else {}
    res = exact.solve_all(out_dir=a.out, cases=a.cases, **serial)
    exact.solve_extras(res, out_dir=a.out, **serial)
    prof.disable()
    wall = time.perf_counter() - t0
    s = io.StringIO()
    pstats.Stats(prof, stream=s).sort_stats("cumulative").print_stats(a.top)
    with open(os.path.join(a.out, "cprofile.txt"), "w") as fh:
        fh.write(s.getvalue())
    tot = totals(ROWS)
    with open(os.path.join(a.out, "profile.json"), "w") as fh:
        json.dump(dict(wall_s=wall, rows=ROWS, totals=tot), fh, indent=1)
    print(f"exact stage, serial, under cProfile: {wall:.1f} s, {len(ROWS)} engine solves "
          f"({sum(r['time_s'] for r in ROWS):.1f} s inside them)")
    print(markdown(tot, wall))


if __name__ == "__main__":
    main()
