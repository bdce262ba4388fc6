"""The steady-state references of the cases beside the paper: computing and formatting.

The computation is :func:`shooting.problems.steady_reference.steady_reference` (P1-P2: trim,
Eq. 40; P3-P5: mass-varying cruise over the case's r_f); this module gives the whole set of
cases, the plain-text report of ``shooting steady`` and the Markdown table of the
``steady`` stage of ``shooting reproduce``.
"""
from __future__ import annotations

from ..models.config import DEFAULT, ModelConfig
from ..problems.cases import CASES
from ..problems.steady_reference import steady_reference
from .output import format_table

__all__ = ["steady_results", "format_reference", "format_markdown", "ISP_NOTE"]

#: Why J_ss has no pass/fail tolerance.
ISP_NOTE = ("J_ss has no pass/fail tolerance: I_sp (not in the paper) was backed out of it "
            "(docs/model.md, \"Specific impulse\").")


def steady_results(cfg: ModelConfig = DEFAULT, cases=tuple(CASES)) -> dict:
    """``{case: steady_reference(case, cfg)}`` for every case."""
    return {c: steady_reference(c, cfg) for c in cases}


def _tolerance(row, relative_fmt, absolute_fmt, none):
    """The tolerance of a comparison row in words (percent when relative)."""
    if row["tolerance"] is None:
        return none
    if row["tolerance_kind"] == "relative":
        return relative_fmt.format(100 * row["tolerance"])
    return absolute_fmt.format(row["tolerance"])


def _fmt_text(v, q):
    """A value of quantity ``q`` for the plain-text report."""
    if q.startswith("J_"):
        return f"{v:.7f}"
    if q.endswith("_m"):
        return f"{v:,.1f}"
    return f"{v:.4f}"


def format_reference(ref: dict) -> str:
    """The plain-text report of one case's steady reference (``shooting steady``)."""
    head = (f"Steady-state reference of {ref['case']}: h = {ref['h_m']:,.0f} m, M = {ref['mach']:g}"
            + (f", mass-varying over r_f = {ref['range_m']:,.0f} m" if ref["range_m"] else ", constant mass"))
    rows = []
    for r in ref["comparison"]:
        tol = _tolerance(r, "{:g} %", "{:g}", "-")
        ok = {True: "yes", False: "NO", None: "-"}[r["within"]]
        rows.append((r["quantity"], _fmt_text(r["ours"], r["quantity"]), _fmt_text(r["paper"], r["quantity"]),
                     f"{100 * r['relative_difference']:+.2f} %", tol, ok))
    table = format_table(rows, ["quantity", "ours", "paper (reference)", "difference", "tolerance", "within"])
    status = f"status: {'feasible' if ref['feasible'] else 'INFEASIBLE'} ({ref['message']})"
    return "\n".join([head, table, status, ISP_NOTE])


def _fmt_md(v, spec):
    try:
        return format(v, spec)
    except (TypeError, ValueError):
        return "n/a" if v is None else str(v)


def format_markdown(res: dict) -> str:
    """The Markdown table of every case's comparison (the ``steady`` stage of ``reproduce``)."""
    lines = ["| case | quantity | ours | paper (reference) | difference | tolerance | within |",
             "|---|---|---|---|---|---|---|"]
    for c, r in res.items():
        for row in r["comparison"]:
            tol = _tolerance(row, "{:g} %", "{:g}", "–")
            spec = ".7f" if row["quantity"].startswith("J_") else ".4g" if "altitude" not in row["quantity"] else ",.0f"
            within = {True: "yes", False: "**no**", None: "–"}[row["within"]]
            lines.append(f"| {c} | {row['quantity']} | {_fmt_md(row['ours'], spec)} | {_fmt_md(row['paper'], spec)} | "
                         f"{100 * row['relative_difference']:+.2f} % | {tol} | {within} |")
    return ("The paper's steady-state point of each case, evaluated in this model (P1–P2: trim, "
            "Eq. 40; P3–P5: mass-varying cruise over the case's r_f). J_ss has no pass/fail "
            "tolerance: I_sp, which the paper does not give, was backed out of it (docs/model.md, "
            "\"Specific impulse\").\n\n" + "\n".join(lines))
