"""`shooting solve`: the exact periodic and damped cruise TPBVPs by multiple shooting.

``shooting solve --case periodic-P1|periodic-P2|periodic-P3|periodic-P4|damped-P5 [--mcap FILE]
[--rrd FILE] [--json]`` solves one case by multiple shooting from its parameterized seed (or by
continuation from the previous case, see :data:`shooting.problems.cruise.ROUTES`) and prints its
J beside the seed, the steady cruise at the same mean Mach and the paper.  Argument parsing and
printing only: the solve is :func:`shooting.problems.cruise.solve_case`, the table and files
:mod:`shooting.study.exact`.
"""
from __future__ import annotations

import sys

from logging_tools import add_log_arguments, open_sinks

from ..problems.cruise import CASES, ROUTES, solve_case
from ..study.exact import format_result, write_outputs
from ._common import add_model_arguments, dumps, model_from_args

__all__ = ["register", "run", "JSON_KEYS"]

#: keys every ``shooting solve --json`` object has
JSON_KEYS = ("status", "success", "periodicity_defect", "J_kg_m", "seed_J_kg_m", "energy_corrected_J_kg_m",
             "savings_pct", "iterations")


def register(sub):
    p = sub.add_parser("solve", help="solve an exact periodic or damped cruise TPBVP by multiple shooting",
                       description=__doc__.splitlines()[0])
    p.add_argument("--case", required=True, choices=list(CASES), help="which exact problem")
    p.add_argument("--route", choices=["default", "seed", "relaxed"] + list(CASES), default="default",
                   help="how the case is reached: 'seed' (bang-bang from its own parameterized seed), "
                        "'relaxed' (arc structure discovered from the seed by the relaxed-throttle continuation, "
                        "then polished), a case name (continuation from that case's solution); default: "
                        + ", ".join(f"{k} {v}" for k, v in ROUTES.items()))
    p.add_argument("--free-range", action="store_true",
                   help="periodic-P1..P3: r_f free (transversality H = J + nu M_bar), reached by continuation in "
                        "r_f from the fixed-r_f solution; periodic-P4 has r_f free already")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--no-us1976", action="store_true",
                   help="skip the re-solve under the tabulated 1976 standard atmosphere")
    p.add_argument("--out", metavar="DIR", help="also write <case>.json and <case>.png (histories) here")
    p.add_argument("--compare", action="store_true",
                   help="periodic cases: also solve at the parameterized optimum's energy level and compare")
    add_log_arguments(p)
    add_model_arguments(p)
    p.set_defaults(func=run)


def run(args) -> int:
    cfg = model_from_args(args)
    with open_sinks(mcap=args.mcap, rrd=args.rrd, name=f"solve-{args.case}") as sink:
        progress = None if args.json else (lambda s: print(s, file=sys.stderr, flush=True))
        res = solve_case(args.case, cfg, sinks=sink, both_atmospheres=not args.no_us1976, log=progress,
                         compare=args.compare, route=None if args.route == "default" else args.route,
                         free_range=True if args.free_range else None)
    if args.out:
        write_outputs(res, args.out)
    if args.json:
        print(dumps(res.summary(), indent=2))
    else:
        print(format_result(res))
    return 0 if res["success"] else 1


