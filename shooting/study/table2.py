"""Table 2, the spring-mass-damper example (paper, Figs. 2–3): computing, formatting, writing.

The paper's Table 2 beside our evaluation of the same parameter sets, the sets repaired to
satisfy their boundary condition exactly, and our SLSQP optima (:mod:`shooting.problems.smd`),
with the difference to the paper's cost and the acceptance tolerance;
:func:`write_outputs` writes ``table2.json``, ``table2.csv``, ``fig2.png`` and ``fig3.png``.
"""
from __future__ import annotations

import csv
import json
import os
from dataclasses import replace

import numpy as np

from ..problems import smd
from ..problems.smd.paper import TABLE2, TABLE2_COLUMN_LABELS, TABLE2_COST_RTOL, TABLE2_SOURCE
from .progress import progress_factory, with_sink

__all__ = ["table2_results", "write_outputs", "format_results", "published_params", "DEFAULT_OUT"]

DEFAULT_OUT = os.path.join("runs", "out", "table2")
PAPER_VARIANTS = ("x_periodic", "energy_ratio")
SENSITIVITY_ZETAS = (0.05, 0.08, 0.10, 0.12, 0.15)
#: Table 2 prints τ to 1e-3 rad, so each published τ carries ±5e-4 of rounding.
TAU_ROUNDING = 5e-4

MEANINGS = {
    "x_periodic": "x(2π) = x(0); ẋ(0) = 0 as in Table 2; ẋ(2π) free (the paper's heading, read literally)",
    "energy_ratio": "K.E./P.E.(2π) = K.E./P.E.(0), Eq. (22), imposed as ẋ(2π)x(0) = ẋ(0)x(2π); ẋ(0) = 0",
}


def published_params(variant: str) -> smd.SMDParams:
    """The paper's Table 2 set of ``variant`` as :class:`~shooting.problems.smd.SMDParams`."""
    r = TABLE2[variant]
    return smd.SMDParams(x0=r["x0"], v0=r["v0"], F=r["F"], tau_on=r["tau_on"], tau_off=r["tau_off"])


def _vs_paper(ev: dict, paper_cost: float, rounding_rel: float) -> dict:
    diff = ev["cost"] / paper_cost - 1.0
    return {**ev, "cost_diff_rel_vs_paper": diff, "cost_within_tol": bool(abs(diff) <= TABLE2_COST_RTOL),
            "cost_tol_rel": TABLE2_COST_RTOL, "paper_rounding_rel": rounding_rel}


def _opt_entry(res: smd.SMDResult, paper_cost, rounding_rel) -> dict:
    ev = smd.evaluate(res.params, res.zeta, res.variant)
    return {**_vs_paper(ev, paper_cost, rounding_rel), "success": bool(res.success),
            "status": int(res.status), "message": res.message, "nit": int(res.nit),
            "nfev": int(res.nfev), "kkt_residual": float(res.kkt_residual), "free": list(res.free), "active_bounds": list(res.active_bounds),
            "notes": list(res.notes)}


def _variant_results(variant, zeta, sinks, progress):
    """Paper, published, repaired and optimum entries of one variant (``progress``: label -> sink)."""
    paper = TABLE2[variant]
    pub = published_params(variant)
    rounding_rel = 2 * TAU_ROUNDING / (pub.tau_off - pub.tau_on)
    out = {"label": TABLE2_COLUMN_LABELS[variant], "meaning": MEANINGS[variant],
           "paper": {"source": TABLE2_SOURCE, **dict(paper)},
           "published": _vs_paper(smd.evaluate(pub, zeta, variant), paper["cost"], rounding_rel)}
    rep = smd.repair(variant, pub, zeta)
    start = rep["params"] if rep["ok"] else pub
    out["repaired"] = ({**_vs_paper(smd.evaluate(start, zeta, variant), paper["cost"], rounding_rel),
                        "changed": rep["changed"]} if rep["ok"] else {"ok": False, "message": rep["message"]})
    res = smd.optimize(variant, start, zeta, sinks=_with(sinks, progress, f"{variant} optimum"))
    out["optimum"] = _opt_entry(res, paper["cost"], rounding_rel)
    if variant == "x_periodic":   # the stricter reading: ẋ periodic too
        res = smd.optimize("state_periodic", start, zeta,
                           sinks=_with(sinks, progress, "state_periodic optimum"))
        out["optimum_state_periodic"] = _opt_entry(res, paper["cost"], rounding_rel)
    return out


def _sensitivity(zetas):
    rows = []
    for z in zetas:
        row = {"zeta": float(z)}
        for variant in PAPER_VARIANTS:
            pub = published_params(variant)
            ev = smd.evaluate(pub, z, variant)
            row[variant] = {"published_cost": ev["cost"], "published_defect": ev["defect"],
                            "published_v_f": ev["v_f"]}
        res = smd.optimize("x_periodic", published_params("x_periodic"), z)
        row["x_periodic"].update(optimum_cost=res.cost, optimum_success=bool(res.success),
                                 optimum_tau_on=res.params.tau_on, optimum_tau_off=res.params.tau_off)
        rows.append(row)
    return rows


def _x0_scaling(zeta, factors=(0.5, 1.0, 2.0)):
    """x_periodic optimum (x0 held) at scaled amplitudes: J grows about linearly with x0."""
    pub = published_params("x_periodic")
    out = []
    for f in factors:
        res = smd.optimize("x_periodic", replace(pub, x0=pub.x0 * f), zeta)
        out.append({"x0": pub.x0 * f, "cost": res.cost, "success": bool(res.success)})
    return out


def table2_results(zeta: float = 0.10, *, sinks=None, progress=None,
                   sensitivity_zetas=SENSITIVITY_ZETAS) -> dict:
    """All of Table 2: paper references, our evaluation, repairs, optima, ζ study.

    Parameters
    ----------
    zeta : float
        Damping ratio, ``0 <= ζ < 1`` (default 0.10, docs/model.md, "Spring-mass-damper
        damping ratio").
    sinks : telemetry sinks for the main optimizations (:mod:`shooting.engine.sinks`).
    progress : file-like or None
        Where to show a one-line progress display (e.g. ``sys.stderr``).
    sensitivity_zetas : sequence of float
        ζ values of the sensitivity table (``()`` to skip).

    Returns
    -------
    dict (JSON-able): ``zeta``, ``model``, ``variants`` (``x_periodic``,
    ``energy_ratio``, each with ``paper`` (reference), ``published``,
    ``repaired``, ``optimum``), ``zeta_fit_x_periodic``, ``zeta_sensitivity``,
    ``x0_scaling``, ``notes``.  Paper numbers appear only under ``paper``.
    """
    zeta = smd.check_zeta(zeta)
    for z in sensitivity_zetas:
        smd.check_zeta(z)
    a, k = smd.damping_coefficients(zeta)
    prog = progress_factory(progress, "table2")
    variants = {v: _variant_results(v, zeta, sinks, prog) for v in PAPER_VARIANTS}
    er = variants["energy_ratio"]
    notes = [
        "Costs are dominated by the impulse: J ≈ F·Δτ/(4π) to a few tenths of a percent (|ẋ| ≪ 2).",
        "Published τ are rounded to 1e-3 rad; that alone makes the published costs uncertain by "
        + ", ".join(f"{variants[v]['published']['paper_rounding_rel']:.1%} ({v})" for v in PAPER_VARIANTS) + ".",
        "The published energy_ratio set violates Eq. (22): K.E./P.E.(0) = 0 (ẋ(0) = 0) but "
        f"K.E./P.E.(2π) = {er['published']['energy_ratio_f']:.3g} at ζ = {zeta:g}.",
        "The x_periodic optimum (x0 held at the paper's value) centres the pulse near "
        "τ = 2π − atan(√(1−ζ²)/ζ), where a kick adds most to x(2π) and nothing to ẋ(2π), so it is "
        "also state-periodic to within ~1e-9.",
    ]
    notes += [n for v in PAPER_VARIANTS for n in variants[v]["optimum"]["notes"]]
    return {
        "zeta": zeta,
        "model": {"equation": "x'' + 2a x' + (1+a^2) x = F_nd on [tau_on, tau_off]",
                  "a": a, "omega_n_over_omega_d": float(np.sqrt(k)),
                  "energy_ratio": "(1 - zeta^2) v^2 / x^2", "cost": "Eq. (16)",
                  "integration": "exact (closed form per arc); cost by composite Gauss-Legendre"},
        "variants": variants,
        "zeta_fit_x_periodic": smd.fit_zeta(published_params("x_periodic")),
        "zeta_sensitivity": _sensitivity(sensitivity_zetas),
        "x0_scaling": _x0_scaling(zeta),
        "notes": notes,
    }


def _with(sinks, progress, label):
    """``sinks`` plus the progress sink of ``label`` (``progress``: label -> sink, or None)."""
    return with_sink(sinks, None if progress is None else progress(label))


# --------------------------------------------------------------------------- output


_ROWS = (("x0", "X_nd,initial", "{:.4e}"), ("v0", "Xdot_nd,initial", "{:.2f}"), ("F", "F_nd", "{:.4e}"),
         ("tau_on", "tau_on, rad", "{:.4f}"), ("tau_off", "tau_off, rad", "{:.4f}"))
_COLUMNS = (("published", "published set (ours)"), ("repaired", "repaired (ours)"),
            ("optimum", "optimum (ours)"))


def _fmt(v, f="{:.4e}"):
    return "-" if v is None else f.format(v)


def format_results(res: dict) -> str:
    """Readable side-by-side tables of :func:`table2_results`."""
    out = [f"Table 2: spring-mass-damper example (nondimensional), zeta = {res['zeta']:g}",
           f"paper values are references from {TABLE2_SOURCE}; all other columns computed here", ""]
    for v, r in res["variants"].items():
        cols = [(k, h) for k, h in _COLUMNS if "cost" in r[k]]
        head = ["quantity", "paper (ref)"] + [h + ("" if r[k].get("success", True) else " FAILED") for k, h in cols]
        rows = [[lab, _fmt(r["paper"][key], f)] + [_fmt(r[k]["params"][key], f) for k, _ in cols]
                for key, lab, f in _ROWS]
        rows.append(["cost J, Eq. 16", _fmt(r["paper"]["cost"])] + [_fmt(r[k]["cost"]) for k, _ in cols])
        rows.append([f"diff vs paper (tol {TABLE2_COST_RTOL:.0%})", ""] +
                    [f"{r[k]['cost_diff_rel_vs_paper']:+.2%}" + ("" if r[k]["cost_within_tol"] else " !")
                     for k, _ in cols])
        rows.append(["F*dtau/(4 pi)", ""] + [_fmt(r[k]["cost_impulse_approx"]) for k, _ in cols])
        rows.append(["constraint defect", ""] + [_fmt(r[k]["defect"], "{:.2e}") for k, _ in cols])
        rows.append(["x(2pi) - x(0)", ""] + [_fmt(r[k]["x_defect"], "{:+.3e}") for k, _ in cols])
        rows.append(["xdot(2pi)", ""] + [_fmt(r[k]["v_f"], "{:+.3e}") for k, _ in cols])
        rows.append(["KE/PE(2pi) - KE/PE(0)", ""] + [_fmt(r[k]["energy_ratio_defect"], "{:+.3e}") for k, _ in cols])
        out += [f"{r['label']}  [{v}: {r['meaning']}]", _table(rows, head)]
        o = r["optimum"]
        out.append(f"optimum: {o['message']} ({o['nit']} iterations, KKT residual {o['kkt_residual']:.1e}); "
                   f"free {', '.join(o['free'])}"
                   + (f"; active: {', '.join(o['active_bounds'])}" if o["active_bounds"] else ""))
        rep = r["repaired"]
        out.append(f"repaired: {rep['changed']} adjusted" if "changed" in rep else f"repaired: none ({rep['message']})")
        if "optimum_state_periodic" in r:
            s = r["optimum_state_periodic"]
            out.append(f"with xdot(2pi) = xdot(0) too{'' if s['success'] else ' (FAILED)'}: J = {s['cost']:.4e} ({s['cost_diff_rel_vs_paper']:+.2%} vs "
                       f"paper), defect {s['defect']:.1e}, {s['message']}")
        out.append("")
    zf = res["zeta_fit_x_periodic"]
    out.append("zeta that closes x(2pi) = x(0) for the published x_periodic set: "
               + ("none in [0.01, 0.5]" if zf is None else f"{zf:.4f}"))
    if res["zeta_sensitivity"]:
        head = ["zeta", "J pub x_per", "|x defect| pub", "J opt x_per", "J pub E-ratio", "|KE/PE defect| pub"]
        rows = [[f"{s['zeta']:.2f}", _fmt(s["x_periodic"]["published_cost"]),
                 _fmt(s["x_periodic"]["published_defect"], "{:.2e}"), _fmt(s["x_periodic"]["optimum_cost"]),
                 _fmt(s["energy_ratio"]["published_cost"]), _fmt(s["energy_ratio"]["published_defect"], "{:.2e}")]
                for s in res["zeta_sensitivity"]]
        out += ["", "zeta sensitivity", _table(rows, head)]
    out += ["", "x_periodic optimum against amplitude (x0 held): "
            + ", ".join(f"x0 = {s['x0']:.3e}: J = {s['cost']:.3e}" for s in res["x0_scaling"]), "", "notes:"]
    out += [f"- {n}" for n in res["notes"]]
    return "\n".join(out)


def _table(rows, head):
    w = [max(len(str(r[i])) for r in [head, *rows]) for i in range(len(head))]
    fmt = lambda r: "  ".join(str(c).ljust(w[i]) if i == 0 else str(c).rjust(w[i]) for i, c in enumerate(r))
    return "\n".join([fmt(head), "  ".join("-" * x for x in w), *map(fmt, rows)])


def _csv_rows(res):
    yield ["variant", "row", "x0", "v0", "F", "tau_on", "tau_off", "cost", "cost_diff_rel_vs_paper",
           "defect", "x_defect", "v_f", "energy_ratio_defect"]
    for v, r in res["variants"].items():
        p = r["paper"]
        yield [v, "paper (reference)", p["x0"], p["v0"], p["F"], p["tau_on"], p["tau_off"], p["cost"],
               "", "", "", "", ""]
        for k in ("published", "repaired", "optimum", "optimum_state_periodic"):
            e = r.get(k)
            if e and "cost" in e:
                q = e["params"]
                yield [v, k, q["x0"], q["v0"], q["F"], q["tau_on"], q["tau_off"], e["cost"],
                       e["cost_diff_rel_vs_paper"], e["defect"], e["x_defect"], e["v_f"],
                       e["energy_ratio_defect"]]


def _figure_sets(res):
    """(label, SMDParams, style) of the trajectories in Figs. 2–3."""
    sets = []
    for v, style in (("x_periodic", "C0"), ("energy_ratio", "C3")):
        r = res["variants"][v]
        sets.append((f"{v}: published set", smd.SMDParams(**r["published"]["params"]), (style, "-")))
        key = "optimum" if v == "x_periodic" else "repaired"
        if "cost" in r[key]:
            sets.append((f"{v}: {key}", smd.SMDParams(**r[key]["params"]), (style, "--")))
    return sets


def write_figures(res: dict, out_dir: str) -> list[str]:
    """Figs. 2 (x and F against τ) and 3 (viscous force against x) as PNG."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    zeta = res["zeta"]
    trs = [(lab, smd.trajectory(p, zeta, n=800), st) for lab, p, st in _figure_sets(res)]
    fig, (ax1, ax2) = plt.subplots(2, 1, sharex=True, figsize=(7, 6))
    for lab, tr, (c, ls) in trs:
        ax1.plot(tr["tau"], tr["x"], color=c, ls=ls, label=lab)
        ax2.plot(tr["tau"], tr["F"], color=c, ls=ls, label=lab)
    ax1.set_ylabel("x_nd")
    ax2.set_ylabel("F_nd")
    ax2.set_xlabel("tau, rad")
    ax1.legend(fontsize=8)
    fig.suptitle(f"Fig. 2 (ours): spring-mass-damper optimization, zeta = {zeta:g}")
    fig.tight_layout()
    paths = [os.path.join(out_dir, "fig2.png"), os.path.join(out_dir, "fig3.png")]
    fig.savefig(paths[0], dpi=120)
    plt.close(fig)
    fig, ax = plt.subplots(figsize=(7, 5))
    for lab, tr, (c, ls) in trs:
        ax.plot(tr["x"], tr["viscous"], color=c, ls=ls, label=lab)
    ax.set_xlabel("x_nd")
    ax.set_ylabel("viscous force on the mass, -c xdot/(m g)")
    ax.legend(fontsize=8)
    ax.set_title(f"Fig. 3 (ours): viscous force against displacement, zeta = {zeta:g}")
    fig.tight_layout()
    fig.savefig(paths[1], dpi=120)
    plt.close(fig)
    return paths


def write_outputs(res: dict, out_dir: str) -> list[str]:
    """Write ``table2.json``, ``table2.csv``, ``fig2.png`` and ``fig3.png``; return the paths."""
    os.makedirs(out_dir, exist_ok=True)
    jpath, cpath = os.path.join(out_dir, "table2.json"), os.path.join(out_dir, "table2.csv")
    with open(jpath, "w") as f:
        json.dump(res, f, indent=2, allow_nan=False)
    with open(cpath, "w", newline="") as f:
        csv.writer(f).writerows(_csv_rows(res))
    return [jpath, cpath, *write_figures(res, out_dir)]
