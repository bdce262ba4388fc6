"""Solve the exact damped, K.E./P.E.-matched cruise TPBVP (damped-P5) with logs and figures.

Usage: python runs/solve_damped.py [--out DIR]
Writes <DIR>/exact/damped-P5.{json,png} and <DIR>/logs/solve-damped-P5.{mcap,rrd}; prints J beside
the energy change and the energy-corrected fuel (docs/model.md, "P5 is degenerate").
"""
import argparse
import os
import sys

from logging_tools import open_sinks

from shooting.problems.cruise import solve_case
from shooting.study.exact import format_result, write_outputs


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=os.path.join("runs", "out"))
    args = ap.parse_args(argv)
    logs = os.path.join(args.out, "logs")
    os.makedirs(logs, exist_ok=True)
    with open_sinks(mcap=os.path.join(logs, "solve-damped-P5.mcap"), rrd=os.path.join(logs, "solve-damped-P5.rrd"),
                    name="solve-damped-P5") as sink:
        res = solve_case("damped-P5", sinks=sink, log=lambda s: print(s, file=sys.stderr, flush=True))
    write_outputs(res, os.path.join(args.out, "exact"))
    print(format_result(res))
    return 0 if res["success"] else 1


if __name__ == "__main__":
    sys.exit(main())
