"""`shooting steady --case P1|...|P5 [--json]`: the steady-state reference beside the paper."""
from __future__ import annotations

from ..problems.steady_reference import steady_reference
from ._common import add_model_arguments, format_table, model_from_args, print_json


def register(sub):
    p = sub.add_parser("steady", help="steady-state cruise reference of a case, beside the paper",
                       description="The paper's steady-state point of a case evaluated in this model "
                                   "(P1-P2: trim, Eq. 40; P3-P5: mass-varying cruise over r_f), beside "
                                   "the paper's alpha, L/D, heating and J_ss, with tolerances.")
    p.add_argument("--case", required=True, type=str.upper, choices=["P1", "P2", "P3", "P4", "P5"])
    p.add_argument("--json", action="store_true", help="print one JSON object")
    add_model_arguments(p)
    p.set_defaults(func=run)


def _fmt(v, q):
    if q.startswith("J_"):
        return f"{v:.7f}"
    if q.endswith("_m"):
        return f"{v:,.1f}"
    return f"{v:.4f}"


def run(args) -> int:
    ref = steady_reference(args.case, model_from_args(args))
    if args.json:
        print_json(ref)
        return 0
    print(f"Steady-state reference of {ref['case']}: h = {ref['h_m']:,.0f} m, M = {ref['mach']:g}"
          + (f", mass-varying over r_f = {ref['range_m']:,.0f} m" if ref["range_m"] else ", constant mass"))
    rows = []
    for r in ref["comparison"]:
        tol = "-" if r["tolerance"] is None else (
            f"{100 * r['tolerance']:g} %" if r["tolerance_kind"] == "relative" else f"{r['tolerance']:g}")
        ok = {True: "yes", False: "NO", None: "-"}[r["within"]]
        rows.append((r["quantity"], _fmt(r["ours"], r["quantity"]), _fmt(r["paper"], r["quantity"]),
                     f"{100 * r['relative_difference']:+.2f} %", tol, ok))
    print(format_table(rows, ["quantity", "ours", "paper (reference)", "difference", "tolerance", "within"]))
    print(f"status: {'feasible' if ref['feasible'] else 'INFEASIBLE'} ({ref['message']})")
    print("J_ss has no pass/fail tolerance: I_sp (not in the paper) was backed out of it (MODEL.md).")
    return 0
