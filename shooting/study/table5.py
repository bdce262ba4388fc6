"""Table 5, the parameterized cases P1-P5 (paper, Figs. 4-12): computing, formatting, writing.

For each case: the paper's column (reference), the published set evaluated in our model,
the same set repaired to satisfy its constraint exactly, our optimum from it (all design
variables free, within the printed flight envelope), the optimum with M0 held at the
paper's value, and the steady references; with periodicity defects, energy-corrected
fuel per range and savings.  :func:`write_outputs` writes ``table5.json``, ``table5.csv``
and the figures.  The rows: :func:`shooting.problems.parameterized.case_rows`.
"""
from __future__ import annotations

import csv
import os
import time

from ..errors import InputError
from ..models.config import DEFAULT
from ..problems import parameterized as pz
from ..problems.cases import CASES
from ..problems.parameterized.figures import write_figures
from .output import dumps, format_table
from .progress import progress_factory

__all__ = ["table5_results", "format_results", "write_outputs", "DEFAULT_OUT", "ROWS", "ROW_LABELS"]

DEFAULT_OUT = os.path.join("runs", "out", "table5")
ROWS = ("published", "repaired", "optimum", "optimum_fixed_M0")
ROW_LABELS = {"published": "published (ours)", "repaired": "repaired (ours)", "optimum": "optimum (ours)",
              "optimum_fixed_M0": "optimum M0 fixed", "steady": "steady (ours)"}


def table5_results(cfg=None, *, cases=tuple(CASES), envelope=None, sinks=None, progress=None,
                   maxiter: int = 100) -> dict:
    """All of Table 5 computed in our model.

    Parameters
    ----------
    cfg : ModelConfig, optional
        Base model (default :data:`shooting.models.config.DEFAULT`).
    cases : sequence of str
        Subset of ``P1`` ... ``P5``.
    envelope : dict, optional
        Overrides of :data:`shooting.problems.parameterized.DEFAULT_ENVELOPE`.
    sinks : telemetry sink(s) for every optimization (:mod:`shooting.engine.sinks`).
    progress : file-like or None
        Stream for a progress display (e.g. ``sys.stderr``).
    maxiter : int
        SLSQP iterations per optimization (the KKT polish follows).

    Returns
    -------
    dict (JSON-able after :func:`shooting.study.output.dumps`): one entry per case
    (``P1`` ...) with ``paper``, ``steady``, ``published``, ``repaired``, ``optimum``,
    ``optimum_fixed_M0`` (see :func:`~shooting.problems.parameterized.case_rows`), and
    ``envelope``, ``model``, ``notes``, ``wall_time_s``.
    """
    t0 = time.perf_counter()
    cases = [str(c).upper() for c in cases]
    for c in cases:
        if c not in CASES:
            raise InputError("cases", f"unknown case {c!r}", ", ".join(CASES))
    env = pz.envelope_for("P1", {}, envelope)
    prog = progress_factory(progress, "table5", " kg/m")
    out = {}
    for c in cases:
        out[c] = pz.case_rows(c, cfg, envelope=envelope, sinks=sinks, progress=prog, maxiter=maxiter)
    out["envelope"] = {k: list(v) for k, v in env.items()}
    out["envelope_text"] = pz.format_envelope(env)
    out["model"] = (DEFAULT if cfg is None else cfg).as_dict()
    out["notes"] = _notes(out, cases)
    out["wall_time_s"] = time.perf_counter() - t0
    return out


def _notes(res, cases):
    """The notes of the whole table: what the columns mean, then each case's notes."""
    notes = [
        "Paper values (column 'paper') are references from Table 5; all other columns are computed.",
        "savings_pct: 1 - J/J_ss against the paper's steady point evaluated in our model; "
        "'vs mean-Mach steady': against steady cruise at the row's range-mean Mach and its optimal altitude.",
        "Energy-corrected J adds the fuel worth the specific-energy change e(0) - e(r_f) "
        "(m(r_f) de / (g0 Isp V_mean)); it equals J for an exactly periodic trajectory.",
        "The optimizations run inside an explicit flight envelope (docs/model.md, \"Table 5 sets are not "
        "optima\": J falls with the energy level, so an unbounded search runs away); optima on a bound say so.",
    ]
    for c in cases:
        r = res[c]
        for key in ("optimum", "optimum_fixed_M0"):
            o = r[key]
            if o.get("J_kg_m") == 0.0:
                notes.append(f"{c} {ROW_LABELS[key]}: zero-fuel glide (docs/model.md, \"P5 is degenerate\"); "
                             f"energy-corrected J = {o['energy_corrected_J_kg_m']:.4e} kg/m")
        notes += [f"{c}: {n}" for n in r["notes"]]
    return notes


# --------------------------------------------------------------------------- text output

_PARAMS = (("eta", "eta", "{:.3f}"), ("h_a_m", "h_a, m", "{:.0f}"), ("h_b_m", "h_b, m", "{:.0f}"),
           ("h_c_m", "h_c, m", "{:.0f}"), ("r_f_m", "r_f, m", "{:.0f}"), ("M0", "M0", "{:.3f}"),
           ("r_u_m", "r_u, m", "{:.0f}"), ("r_d_m", "r_d, m", "{:.0f}"))


def _f(v, fmt):
    return "-" if v is None else fmt.format(v)


def _case_table(c, r):
    """The side-by-side table of one case."""
    cols = ["paper"] + [k for k in ROWS if r[k].get("J_kg_m") is not None or k == "repaired"]
    head = ["quantity", "paper (ref)"] + [ROW_LABELS[k] for k in cols[1:]] + ["published - paper"]
    rows = []
    for key, lab, fmt in _PARAMS:
        if key == "eta" and c != "P5":
            continue
        pv = r["paper"]["params"][key]
        vals = [_f(r[k]["params"].get(key), fmt) for k in cols[1:]]
        diff = r["published"]["params"][key] - pv
        rows.append([lab, fmt.format(pv)] + vals + [fmt.format(diff) if diff else "0"])
    J = lambda k: r[k].get("J_kg_m")
    rows.append(["J_p, kg/m", f"{r['paper']['J_p_kg_m']:.4e}"] + [_f(J(k), "{:.4e}") for k in cols[1:]]
                + [f"{r['published']['J_vs_paper_rel']:+.2%}"])
    defect_lab = "|KE/PE ratio defect|" if c == "P5" else "|M(r_f) - M0|"
    rows.append([defect_lab, ""] + [_f(r[k].get("periodicity_defect"), "{:.2e}") for k in cols[1:]] + [""])
    rows.append(["energy-corr. J, kg/m", ""] + [_f(r[k].get("energy_corrected_J_kg_m"), "{:.4e}") for k in cols[1:]] + [""])
    st = r["steady"]
    rows.append(["J_ss, kg/m", f"{r['paper']['J_ss_kg_m']:.4e}"] + [f"{st['J_kg_m']:.4e}"] * (len(cols) - 1)
                + [f"{st['J_kg_m'] / r['paper']['J_ss_kg_m'] - 1:+.2%}"])
    sv = lambda k, f: r[k].get(f)
    rows.append(["% savings (J_ss)", f"{r['paper']['savings_pct']:.2f}"] + [_f(sv(k, "savings_pct"), "{:.2f}") for k in cols[1:]]
                + [_f(None if sv("published", "savings_pct") is None else sv("published", "savings_pct") - r["paper"]["savings_pct"], "{:+.2f}")])
    rows.append(["% savings, energy-corr.", ""] + [_f(sv(k, "energy_corrected_savings_pct"), "{:.2f}") for k in cols[1:]] + [""])
    rows.append(["mean Mach", ""] + [_f(sv(k, "mach_mean"), "{:.3f}") for k in cols[1:]] + [""])
    rows.append(["% savings vs mean-Mach steady", ""] + [_f(sv(k, "savings_vs_mean_mach_pct"), "{:.2f}") for k in cols[1:]] + [""])
    rows.append(["max heating, W/cm^2", ""] + [_f(sv(k, "heating_max_W_cm2"), "{:.0f}") for k in cols[1:]] + [""])
    rows.append(["max load factor, g", ""] + [_f(sv(k, "load_factor_max"), "{:.2f}") for k in cols[1:]] + [""])
    return format_table(rows, head)


def format_results(res: dict) -> str:
    """Readable side-by-side tables of :func:`table5_results`."""
    out = ["Table 5: parameterized periodic cruise, P1-P5 (paper column: reference values; others computed)",
           "flight envelope of the optimizations (defaults, docs/model.md, \"Table 5 sets are not optima\"):", res["envelope_text"], ""]
    for c in CASES:
        if c not in res:
            continue
        r = res[c]
        out += [f"{c}: {r['description']}", _case_table(c, r)]
        rep = r["repaired"]
        if "variable" in rep:
            out.append(f"repaired: {rep['repair_message']}")
        for k in ("optimum", "optimum_fixed_M0"):
            o = r[k]
            out.append(f"{ROW_LABELS[k]}: {o['message']} ({o['nit']} SLSQP iterations, KKT residual "
                       f"{o['kkt_residual']:.1e}, |defect| {o['constraint_violation']:.1e}, {o['wall_time_s']:.1f} s)"
                       + (f"; active: {', '.join(o['active_bounds'])}" if o["active_bounds"] else ""))
            out += [f"  - {n}" for n in o["notes"] if not n.startswith("KKT polish")]
        out.append("")
    out.append("notes:")
    out += [f"- {n}" for n in res["notes"]]
    out.append(f"\ntotal {res['wall_time_s']:.1f} s")
    return "\n".join(out)


# --------------------------------------------------------------------------- files

def _csv_rows(res):
    """The rows of ``table5.csv`` (a header, then paper, computed rows and steady of each case)."""
    head = ["case", "row"] + list(pz.NAMES) + ["J_kg_m", "periodicity_defect", "energy_corrected_J_kg_m",
                                               "savings_pct", "savings_vs_mean_mach_pct", "mach_mean"]
    yield head
    for c in CASES:
        if c not in res:
            continue
        r = res[c]
        p = r["paper"]
        yield [c, "paper (reference)"] + [p["params"][n] for n in pz.NAMES] + [p["J_p_kg_m"], "", "", p["savings_pct"], "", ""]
        for k in ROWS:
            e = r[k]
            if e.get("J_kg_m") is None:
                continue
            yield [c, k] + [e["params"][n] for n in pz.NAMES] + [
                e["J_kg_m"], e["periodicity_defect"], e["energy_corrected_J_kg_m"], e["savings_pct"],
                e.get("savings_vs_mean_mach_pct"), e.get("mach_mean")]
        st = r["steady"]
        yield [c, "steady"] + [""] * len(pz.NAMES) + [st["J_kg_m"], 0.0, st["J_kg_m"], 0.0, "", st["params"]["mach"]]


def write_outputs(res: dict, out_dir: str, figures: bool = True, cfg=None) -> list[str]:
    """Write ``table5.json``, ``table5.csv`` and (optionally) Figs. 4-12; return the paths."""
    os.makedirs(out_dir, exist_ok=True)
    jpath, cpath = os.path.join(out_dir, "table5.json"), os.path.join(out_dir, "table5.csv")
    with open(jpath, "w") as f:
        f.write(dumps(res, indent=1))
    with open(cpath, "w", newline="") as f:
        csv.writer(f).writerows(_csv_rows(res))
    paths = [jpath, cpath]
    if figures:
        paths += write_figures({c: res[c] for c in CASES if c in res}, out_dir, cfg)
    return paths
