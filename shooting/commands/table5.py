"""`shooting table5`: the parameterized cases P1-P5 (paper, Table 5; Figs. 4-12).

For each case: the paper's column (reference), the published set evaluated in our model,
the same set repaired to satisfy its constraint exactly, our optimum from it (all design
variables free, within the printed flight envelope), the optimum with M0 held at the
paper's value, and the steady references; with periodicity defects, energy-corrected
fuel per range and savings.  ``--out DIR`` writes ``table5.json``, ``table5.csv`` and the
figures.  Computations: :mod:`shooting.problems.parameterized`.
"""
from __future__ import annotations

import csv
import json
import os
import sys
import time

import logging_tools

from ..errors import InputError
from ..problems import parameterized as pz
from ..problems.cases import CASES
from ._common import add_model_arguments, dumps, format_table, model_from_args, number

__all__ = ["register", "run", "table5_results", "format_results", "write_outputs"]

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
    sinks : telemetry sink(s) for every optimization (``logging_tools``).
    progress : file-like or None
        Stream for a progress display (e.g. ``sys.stderr``).
    maxiter : int
        SLSQP iterations per optimization (the KKT polish follows).

    Returns
    -------
    dict (JSON-able after :func:`shooting.commands._common.dumps`): one entry per case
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
    prog = None if progress is None else (lambda label: _Progress(progress, label))
    out = {}
    for c in cases:
        out[c] = pz.case_rows(c, cfg, envelope=envelope, sinks=sinks, progress=prog, maxiter=maxiter)
    from ..models.config import DEFAULT
    out["envelope"] = {k: list(v) for k, v in env.items()}
    out["envelope_text"] = pz.format_envelope(env)
    out["model"] = (DEFAULT if cfg is None else cfg).as_dict()
    out["notes"] = _notes(out, cases)
    out["wall_time_s"] = time.perf_counter() - t0
    return out


def _notes(res, cases):
    notes = [
        "Paper values (column 'paper') are references from Table 5; all other columns are computed.",
        "savings_pct: 1 - J/J_ss against the paper's steady point evaluated in our model; "
        "'vs mean-Mach steady': against steady cruise at the row's range-mean Mach and its optimal altitude.",
        "Energy-corrected J adds the fuel worth the specific-energy change e(0) - e(r_f) "
        "(m(r_f) de / (g0 Isp V_mean)); it equals J for an exactly periodic trajectory.",
        "The optimizations run inside an explicit flight envelope (MODEL.md item 2: J falls with the "
        "energy level, so an unbounded search runs away); optima on a bound say so.",
    ]
    for c in cases:
        r = res[c]
        for key in ("optimum", "optimum_fixed_M0"):
            o = r[key]
            if o.get("J_kg_m") == 0.0:
                notes.append(f"{c} {ROW_LABELS[key]}: zero-fuel glide (MODEL.md item 3); energy-corrected "
                             f"J = {o['energy_corrected_J_kg_m']:.4e} kg/m")
        notes += [f"{c}: {n}" for n in r["notes"]]
    return notes


# --------------------------------------------------------------------------- progress

class _Progress:
    """A sink showing one optimization's progress on a stream (one line per optimization;
    on a terminal the line updates with every iterate)."""

    def __init__(self, stream, label):
        self.stream, self.label, self.tty = stream, f"table5 {label}", stream.isatty()

    def start(self, info):
        if self.tty:
            self._put(f"{self.label}: {len(info['problem']['free'])} variables ...", end="")

    def iterate(self, record):
        if self.tty:
            self._put(f"{self.label}: iter {record['iteration']:3d}  J = {record['objective']:.6e} kg/m  "
                      f"|defect| = {record['constraint_violation']:.1e}", end="")

    def log(self, level, text):
        pass

    def finish(self, final):
        self._put(f"{self.label}: {'ok' if final['success'] else 'NOT CONVERGED'}, {final['niter']} iterations, "
                  f"J = {final.get('objective', float('nan')):.6e} kg/m")

    def _put(self, text, end="\n"):
        self.stream.write(("\r\x1b[K" if self.tty else "") + text + end)
        self.stream.flush()


# --------------------------------------------------------------------------- text output

_PARAMS = (("eta", "eta", "{:.3f}"), ("h_a_m", "h_a, m", "{:.0f}"), ("h_b_m", "h_b, m", "{:.0f}"),
           ("h_c_m", "h_c, m", "{:.0f}"), ("r_f_m", "r_f, m", "{:.0f}"), ("M0", "M0", "{:.3f}"),
           ("r_u_m", "r_u, m", "{:.0f}"), ("r_d_m", "r_d, m", "{:.0f}"))


def _f(v, fmt):
    return "-" if v is None else fmt.format(v)


def _case_table(c, r):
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
           "flight envelope of the optimizations (defaults, MODEL.md item 2):", res["envelope_text"], ""]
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
        from ..problems.figures import write_figures
        paths += write_figures({c: res[c] for c in CASES if c in res}, out_dir, cfg)
    return paths


# --------------------------------------------------------------------------- CLI

def _parse_envelope(items):
    env = {}
    for it in items or []:
        try:
            name, rng = it.split("=")
            lo, hi = (float(v) for v in rng.split(":"))
        except ValueError:
            raise InputError("--bound", f"cannot read {it!r}", "NAME=LO:HI, e.g. M0=6:15.5") from None
        env[name.strip()] = (lo, hi)
    try:
        pz.envelope_for("P1", {}, env)
    except InputError as exc:  # name the flag the user typed
        raise InputError(f"--bound {exc.field.removeprefix('envelope').strip()}".strip(), exc.problem,
                         exc.allowed) from None
    return env


def _parse_cases(text):
    cases = [c.strip().upper() for c in text.split(",") if c.strip()]
    if not cases:
        raise InputError("--cases", f"no case in {text!r}", "a comma-separated subset of " + ",".join(CASES))
    for c in cases:
        if c not in CASES:
            raise InputError("--cases", f"unknown case {c!r}", "a comma-separated subset of " + ",".join(CASES))
    return cases


def register(sub):
    p = sub.add_parser("table5", help="parameterized cases P1-P5: paper's Table 5 beside ours, Figs. 4-12",
                       description=__doc__.splitlines()[0])
    p.add_argument("--out", metavar="DIR", default=DEFAULT_OUT,
                   help=f"output directory for JSON, CSV and figures (default {DEFAULT_OUT})")
    p.add_argument("--no-out", action="store_true", help="write no files")
    p.add_argument("--no-figures", action="store_true", help="write JSON and CSV only")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.add_argument("--cases", default=",".join(CASES), help="comma-separated subset (default all)")
    p.add_argument("--bound", action="append", metavar="NAME=LO:HI",
                   help="override an envelope bound (repeatable), e.g. --bound M0=6:15.5; defaults: "
                        + "; ".join(f"{k} [{lo:g}, {hi:g}]" for k, (lo, hi) in pz.DEFAULT_ENVELOPE.items()))
    p.add_argument("--maxiter", type=number("an integer >= 1", int), default=100, help="SLSQP iterations per optimization, at most (default 100)")
    p.add_argument("--quiet", action="store_true", help="no progress display on stderr")
    add_model_arguments(p)
    logging_tools.add_log_arguments(p)
    p.set_defaults(func=run)


def run(args) -> int:
    cfg = model_from_args(args)
    if args.maxiter < 1:
        raise InputError("--maxiter", f"{args.maxiter} is out of range", "an integer >= 1")
    env = _parse_envelope(args.bound)
    cases = _parse_cases(args.cases)
    progress = None if args.quiet else sys.stderr
    with logging_tools.open_sinks(mcap=args.mcap, rrd=args.rrd, name="table5") as sink:
        res = table5_results(cfg, cases=cases, envelope=env, sinks=sink, progress=progress, maxiter=args.maxiter)
    if not args.no_out:
        res["files"] = write_outputs(res, args.out, figures=not args.no_figures, cfg=cfg)
    if args.json:
        print(dumps(res))
    else:
        print(format_results(res))
        if not args.no_out:
            print("\nwrote " + ", ".join(res["files"]))
    return 0
