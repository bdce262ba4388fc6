"""`shooting steady --case P1|...|P5 [--json]`: the steady-state reference beside the paper."""
from __future__ import annotations

from ..problems.steady_reference import steady_reference
from ..study.steady import format_reference
from ._common import add_model_arguments, model_from_args, print_json


def register(sub):
    p = sub.add_parser("steady", help="steady-state cruise reference of a case, beside the paper",
                       description="The paper's steady-state point of a case evaluated in this model "
                                   "(P1-P2: trim, Eq. 40; P3-P5: mass-varying cruise over r_f), beside "
                                   "the paper's alpha, L/D, heating and J_ss, with tolerances.")
    p.add_argument("--case", required=True, type=str.upper, choices=["P1", "P2", "P3", "P4", "P5"])
    p.add_argument("--json", action="store_true", help="print one JSON object")
    add_model_arguments(p)
    p.set_defaults(func=run)


def run(args) -> int:
    ref = steady_reference(args.case, model_from_args(args))
    if args.json:
        print_json(ref)
    else:
        print(format_reference(ref))
    return 0
