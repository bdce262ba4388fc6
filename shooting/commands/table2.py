"""`shooting table2`: the spring-mass-damper example (paper, Table 2, Figs. 2–3).

Prints the paper's Table 2 beside our evaluation of the same parameter sets,
the sets repaired to satisfy their boundary condition exactly, and our SLSQP
optima, with the difference to the paper's cost and the acceptance tolerance.
``--out DIR`` writes ``table2.json``, ``table2.csv``, ``fig2.png`` and ``fig3.png``.
The pipeline: :mod:`shooting.study.table2`.
"""
from __future__ import annotations

import json
import sys

from logging_tools import add_log_arguments, open_sinks

from ..errors import check_range
from ..study.table2 import DEFAULT_OUT, format_results, table2_results, write_outputs
from ._common import number

__all__ = ["register", "run"]


def register(sub):
    p = sub.add_parser("table2", help="spring-mass-damper example: paper's Table 2 beside ours, Figs. 2-3",
                       description=__doc__.splitlines()[0])
    p.add_argument("--zeta", type=number("[0, 1)"), default=0.10, help="damping ratio, 0 <= zeta < 1 (default 0.10)")
    p.add_argument("--out", metavar="DIR", default=DEFAULT_OUT,
                   help=f"output directory for JSON, CSV and Figs. 2-3 (default {DEFAULT_OUT})")
    p.add_argument("--no-out", action="store_true", help="write no files")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.add_argument("--quiet", action="store_true", help="no progress display on stderr")
    add_log_arguments(p)
    p.set_defaults(func=run)


def run(args) -> int:
    zeta = float(check_range("--zeta", args.zeta, 0.0, 1.0, hi_open=True))
    progress = None if args.quiet else sys.stderr
    with open_sinks(mcap=args.mcap, rrd=args.rrd, name="table2") as sink:
        res = table2_results(zeta, sinks=sink, progress=progress)
    if not args.no_out:
        res["files"] = write_outputs(res, args.out)
    if args.json:
        print(json.dumps(res, allow_nan=False))
    else:
        print(format_results(res))
        if not args.no_out:
            print("\nwrote " + ", ".join(res["files"]))
    return 0
