"""Solve the exact periodic cruise TPBVPs (periodic-P1 ... periodic-P4) with logs and figures.

Usage: python runs/solve_periodic.py [CASE ...] [--out DIR]
Writes <DIR>/exact/<case>.json, <case>.png and <DIR>/logs/solve-<case>.{mcap,rrd}
(default DIR = runs/out) and prints the summary table of each case.
"""
import argparse
import os
import sys

from logging_tools import open_sinks

from shooting.problems.cruise import CASES, solve_case
from shooting.study.exact import format_report, format_result, write_outputs

PERIODIC = [c for c in CASES if c.startswith("periodic")]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("cases", nargs="*", default=PERIODIC, metavar="CASE")
    ap.add_argument("--out", default=os.path.join("runs", "out"))
    args = ap.parse_args(argv)
    seeds, sols, results = {}, {}, {}
    for name in args.cases or PERIODIC:
        logs = os.path.join(args.out, "logs")
        os.makedirs(logs, exist_ok=True)
        with open_sinks(mcap=os.path.join(logs, f"solve-{name}.mcap"), rrd=os.path.join(logs, f"solve-{name}.rrd"),
                        name=f"solve-{name}") as sink:
            res = solve_case(name, sinks=sink, seed_cache=seeds, solution_cache=sols, compare=True,
                             log=lambda s: print(s, file=sys.stderr, flush=True))
        write_outputs(res, os.path.join(args.out, "exact"))
        print(format_result(res), "\n", flush=True)
        results[name] = res
    print(format_report(results))
    return 0 if all(r["success"] for r in results.values()) else 1


if __name__ == "__main__":
    sys.exit(main())
