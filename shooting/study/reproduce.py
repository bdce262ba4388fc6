"""The paper's reproduction, end to end, with logs and a report (``shooting reproduce``).

Stages (each also available as its own command):

1. ``steady``  the steady-state reference of every case (``shooting steady``);
2. ``table2``  the spring-mass-damper analogy (``shooting table2``);
3. ``table5``  the parameterized optima P1-P5 (``shooting table5``);
4. ``exact``   the exact periodic and damped TPBVP solutions (``shooting solve``).

Everything is written under ``out_dir`` (default ``runs/out``): one sub-folder per stage with
its JSON, CSV and figures, ``logs/`` with one MCAP and one rerun recording per logged solve, and
``report.md`` putting the paper's numbers (as references), the parameterized optima and the
exact solutions side by side.  A stage that fails is reported as failed in the report and in
the exit code; the others still run.
"""
from __future__ import annotations

import functools
import json
import os
import sys
import time
import traceback
from contextlib import nullcontext

from .. import __version__
from ..models.config import DEFAULT, ModelConfig
from . import steady, table2, table5
from .cluster import shared_cluster
from .output import dumps

__all__ = ["reproduce", "STAGES", "TPBVP_STAGES", "stage_config"]


def _log_context(out_dir, name):
    """Sinks writing ``logs/<name>.mcap`` and ``logs/<name>.rrd`` (NullSink if telemetry is absent)."""
    try:
        from logging_tools import open_sinks
    except ImportError:  # telemetry not built: no logs
        return nullcontext(None)
    logs = os.path.join(out_dir, "logs")
    os.makedirs(logs, exist_ok=True)
    return open_sinks(mcap=os.path.join(logs, f"{name}.mcap"), rrd=os.path.join(logs, f"{name}.rrd"),
                      name=name)


# --------------------------------------------------------------------------------------------
def stage_steady(out_dir, cfg: ModelConfig, progress):
    """The steady-state reference of every case: (Markdown, results)."""
    res = steady.steady_results(cfg)
    return steady.format_markdown(res), res


def stage_table2(out_dir, cfg, progress):
    """Table 2 (the spring-mass-damper example) with its log, files under ``table2/``."""
    with _log_context(out_dir, "table2") as sink:
        res = table2.table2_results(sinks=sink, progress=progress)
    table2.write_outputs(res, os.path.join(out_dir, "table2"))
    md = "```\n" + table2.format_results(res) + "\n```\n\nFiles: `table2/` (JSON, CSV, Figs. 2–3)."
    return md, res


def stage_table5(out_dir, cfg, progress):
    """Table 5 (the parameterized optima) with its log, files under ``table5/``."""
    with _log_context(out_dir, "table5") as sink:
        res = table5.table5_results(cfg=cfg, sinks=sink, progress=progress)
    table5.write_outputs(res, os.path.join(out_dir, "table5"))
    md = "```\n" + table5.format_results(res) + "\n```\n\nFiles: `table5/` (JSON, CSV, Figs. 4–12)."
    return md, res


#: the exact cases of the ``exact`` stage (None: all of them)
EXACT_CASES = None
#: worker processes of the ``exact`` stage (None: one per core; 1: serially in this process)
EXACT_JOBS = None


def stage_exact(out_dir, cfg, progress):
    """The exact periodic and damped TPBVP solutions (:mod:`shooting.study.exact`) with their logs."""
    from . import exact as sv  # the slowest stage: imported when it runs

    logs = lambda name: _log_context(out_dir, name)  # noqa: E731
    # one task graph on one worker process per core (EXACT_JOBS): the independent solves in parallel
    timeline = []
    res, extras = sv.run_exact(cfg=cfg, out_dir=out_dir, log_context=logs, progress=progress, cases=EXACT_CASES,
                               jobs=EXACT_JOBS, timeline=timeline)
    md = sv.format_report(res) + "\n\n" + sv.format_extras(extras, res) + "\n" + sv.format_timeline(timeline)
    summary = {name: r.summary() for name, r in res.items()}
    for kind, d in extras.items():
        for name, r in d.items():
            summary[f"{name} ({kind})"] = r.summary()
    summary["task timeline"] = timeline
    return md, summary


#: drawdowns of the ``damped`` stage (phi: e(0) - e(r_f) as a fraction of the glide's loss)
DAMPED_PHIS = (0.0, 0.5, 1.0)


def stage_damped(out_dir, cfg, progress):
    """The damped energy-drawdown family by continuation in phi (:mod:`shooting.study.damped`), logged,
    with both baselines of every value (glide-then-steady, the unconstrained optimum)."""
    from . import damped as dm

    log = (lambda s: print(s, file=progress, flush=True)) if progress else None
    with _log_context(out_dir, "damped") as sink:
        fam = dm.solve_family(DAMPED_PHIS, cfg=cfg, log=log, sinks=sink, baselines=True)
    rows = ["| phi | status | arcs | fuel kg | J kg/m | energy-corrected J kg/m | mean M | steady J kg/m | saving % | "
            "energy-corrected saving % | glide-then-steady kg (limit / with a glide) | saving % | "
            "unconstrained kg (status) | saving % |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    f = lambda v, fmt: "—" if v is None else format(v, fmt)  # noqa: E731
    for r in fam:
        sv = r.get("savings_pct") or {}
        b = r.get("baselines") or {}
        g, u = b.get("glide_then_steady", {}), b.get("unconstrained", {})
        rows.append(f"| {r['drawdown']:.2f} | {int(r['status'])} | {r.get('throttle_arcs', 'glide')} | "
                    f"{f(r.get('fuel_kg'), '.1f')} | {f(r.get('J_kg_m'), '.7f')} | "
                    f"{f(r.get('energy_corrected_J_kg_m'), '.7f')} | "
                    f"{f(r.get('mean_mach'), '.3f')} | {f(r.get('J_ss_kg_m'), '.7f')} | {f(sv.get('steady'), '.2f')} | "
                    f"{f(r.get('energy_corrected_savings_pct'), '.2f')} | {f(g.get('fuel_kg'), '.1f')} / "
                    f"{f((g.get('with_glide') or {}).get('fuel_kg'), '.1f')} | "
                    f"{f(sv.get('glide_then_steady'), '.2f')} / {f(sv.get('glide_then_steady_with_glide'), '.2f')} | {f(u.get('fuel_kg'), '.1f')} ({u.get('status', '—')}) | "
                    f"{f(sv.get('unconstrained'), '.2f')} |")
    md = "\n".join(rows) + (
        "\n\nSavings are 100 (1 - fuel / baseline fuel): negative against the unconstrained optimum means the "
        "K.E./P.E. condition costs that much fuel. Glide-then-steady: its shortest-glide limit (steady cruise "
        "at the final energy over the whole range, the issue's definition taken to its end) / an engine-off glide "
        "to that steady point, then steady cruise for the rest (cheaper: the glide covers range for free; "
        "docs/damped.md). Method and audit: `docs/damped.md`. "
        "Multi-period chains (K > 1): the `chains` stage below.")
    return md, [r.summary() for r in fam]


def stage_chains(out_dir, cfg, progress):
    """K = 1 .. 4 damped periods at zero total drawdown with both baselines
    (:mod:`shooting.study.chains`), one task per K, logged as ``chain-K<K>``; table and figure."""
    from . import chains as chn

    logs = functools.partial(_log_context, out_dir)
    rows = chn.run_chains(cfg, log_context=logs, progress=bool(progress))
    os.makedirs(os.path.join(out_dir, "chains"), exist_ok=True)
    fig = chn.chains_figure(rows, os.path.join(out_dir, "chains", "chains.png"))
    with open(os.path.join(out_dir, "chains", "chains.json"), "w") as f:
        f.write(dumps(rows, indent=1))
    md = chn.format_chains(rows)
    if fig:
        md += "\n\n![chains](chains/chains.png)\n\nFiles: `chains/` (JSON, figure). Method: `docs/damped.md`."
    return md, [{k: v for k, v in r.items() if k != "profile"} for r in rows]


#: the small sweep of the ``sweep`` stage: periodic-P1 around its own level (mean Mach +-0.1, r_f +-10 %)
SWEEP_CASE, SWEEP_DELTAS = "periodic-P1", dict(mean_mach=(-0.1, 0.0, 0.1), range_factor=(0.9, 1.0, 1.1))


def stage_sweep(out_dir, cfg, progress):
    """A 3 x 3 sweep (:mod:`shooting.study.sweep`) on a LocalCluster, files under ``sweep/``."""
    from ..problems.cruise import solve_case
    from .sweep import run_sweep

    own = solve_case(SWEEP_CASE, cfg, both_atmospheres=False)
    axes = dict(mean_mach=[round(own.mean_mach + d, 4) for d in SWEEP_DELTAS["mean_mach"]],
                range_km=[round(own.r_f_m * f / 1e3, 1) for f in SWEEP_DELTAS["range_factor"]])
    res = run_sweep(SWEEP_CASE, axes, cfg, out_dir=os.path.join(out_dir, "sweep"), progress=progress, start=own)
    rows = ["| mean Mach | r_f km | status | J kg/m | steady J kg/m | saving % | burn fraction |",
            "|---|---|---|---|---|---|---|"]
    f = lambda v, s: "-" if v is None else s.format(v)  # noqa: E731
    for p in res["points"]:
        rows.append(f"| {p['mean_mach']:.4f} | {p['range_km']:.1f} | {p['status']} | {f(p['J_kg_m'], '{:.7f}')} | "
                    f"{f(p['steady_J_kg_m'], '{:.7f}')} | {f(p['savings_pct'], '{:.2f}')} | "
                    f"{f(p['burn_fraction'], '{:.3f}')} |")
    md = (f"{SWEEP_CASE} over mean Mach and r_f (`shooting sweep`), {len(res['points'])} exact solves on "
          f"{res['scheduler']}, each continued from a converged neighbour.\n\n" + "\n".join(rows)
          + "\n\n![saving against steady cruise](sweep/savings_heatmap.png)\n\nFiles: `sweep/` (CSV, JSON, "
          "one MCAP and .rrd per point, figures).")
    return md, res


#: the stages that solve exact TPBVPs: their state is V, so the printed form of the Mach equation
#: (``mach_equation="printed"``) has no equation to apply to; they run in the consistent form
TPBVP_STAGES = ("exact", "damped", "chains", "sweep")
#: the stages whose solves run on a Dask cluster (one LocalCluster shared when several run)
CLUSTER_STAGES = ("exact", "chains", "sweep")

#: stage -> why the form of the Mach equation (Eq. 25) does not enter it (only table5 uses it)
NO_MACH_EQUATION = {**{s: "the exact TPBVP integrates V, where M = V/a(h) holds by construction" for s in TPBVP_STAGES},
                    "steady": "steady flight holds M constant, so the form of dM/dr does not enter"}


def stage_config(name: str, cfg: ModelConfig) -> tuple[ModelConfig, str | None]:
    """The model configuration stage ``name`` runs in, and the one-line note (or None) that says
    how it differs from ``cfg``: the stages the form of the Mach equation does not enter
    (:data:`NO_MACH_EQUATION`: the TPBVP stages and steady) run with ``mach_equation="consistent"``
    whatever ``cfg`` asks, and say so."""
    if name in NO_MACH_EQUATION and cfg.mach_equation != "consistent":
        note = (f"Note: `--mach-equation {cfg.mach_equation}` has no effect on this stage: {NO_MACH_EQUATION[name]}; "
                "it ran in the consistent form.")
        return cfg.replace(mach_equation="consistent"), note
    return cfg, None


STAGES = {"steady": stage_steady, "table2": stage_table2, "table5": stage_table5, "exact": stage_exact,
          "damped": stage_damped, "chains": stage_chains, "sweep": stage_sweep}

AUDIT = """\
## Audit of the paper's claims

* **Steady state.** This model has no interior optimum in Mach (J_ss falls with Mach through
  centrifugal relief; docs/model.md, "No interior steady optimum in Mach"). The paper's steady
  points are reproduced as points (α, L/D, heating, optimal altitude at the paper's Mach), not
  as optima over Mach.
* **Table 5 sets** are nearly periodic in this model but not its optima (docs/model.md, "Table 5
  sets are not optima"); optimizations run on an explicit, printed flight envelope.
* **P5's 45 % saving** is mostly energy drawn down: the damped trajectory ends lower and slower
  than it starts. The energy-corrected fuel per range (docs/model.md, "P5 is degenerate") is the
  fair comparison; the table above gives both. A pure glide satisfies the energy-ratio
  constraint, so "minimum fuel" for P5 as stated is degenerate.
"""


def reproduce(out_dir: str = os.path.join("runs", "out"), stages=None, cfg: ModelConfig = DEFAULT,
              progress=sys.stderr) -> dict:
    """Run the stages, write ``report.md`` and ``reproduce.json``; return the summary dict.

    ``summary["ok"]`` is False when any stage failed (its traceback is in the summary).
    """
    os.makedirs(out_dir, exist_ok=True)
    stages = list(STAGES) if stages is None else list(stages)
    summary = {"version": __version__, "model": cfg.as_dict(), "stages": {}, "ok": True}
    sections = []
    # the stages that run on a Dask LocalCluster share one (its start and the workers' imports once)
    shared = shared_cluster() if sum(st in CLUSTER_STAGES for st in stages) > 1 else nullcontext()
    with shared:
        for name in stages:
            t0 = time.perf_counter()
            if progress:
                print(f"[reproduce] {name} ...", file=progress, flush=True)
            stage_cfg, note = stage_config(name, cfg)
            if note and progress:
                print(f"[reproduce] {name}: {note}", file=progress, flush=True)
            try:
                md, res = STAGES[name](out_dir, stage_cfg, progress)
                status = "ok"
            except Exception as exc:  # a failed stage is reported, the others still run
                md, res, status = (f"**This stage failed**: `{type(exc).__name__}: {exc}`", None, "failed")
                summary["ok"] = False
                summary["stages"][name] = {"status": status, "error": traceback.format_exc()}
            dt = time.perf_counter() - t0
            if status == "ok":
                summary["stages"][name] = {"status": status, "seconds": dt}
                try:
                    text = dumps(res, indent=1)
                except (TypeError, ValueError) as exc:  # the report still gets written
                    text = json.dumps({"error": f"results not JSON-serializable: {exc}"})
                    summary["ok"] = False
                    summary["stages"][name].update(status="failed", error=str(exc))
                with open(os.path.join(out_dir, f"{name}.json"), "w") as f:
                    f.write(text)
            if progress:
                print(f"[reproduce] {name}: {status} ({dt:.1f} s)", file=progress, flush=True)
            if note:
                summary["stages"][name]["note"] = note
            sections.append(f"## {name} ({status}, {dt:.1f} s)\n\n" + (f"{note}\n\n" if note else "") + f"{md}\n")
    report = ["# Reproduction of *Suboptimal Damped Periodic Cruise Trajectories for Hypersonic Flight*",
              "", f"shooting {__version__}. Model configuration:", "", "```", str(cfg), "```", "",
              "Paper numbers appear only as references, with the difference and the tolerance.", ""]
    report += sections + [AUDIT]
    with open(os.path.join(out_dir, "report.md"), "w") as f:
        f.write("\n".join(report))
    with open(os.path.join(out_dir, "reproduce.json"), "w") as f:
        json.dump({k: v for k, v in summary.items()}, f, indent=1, default=str)
    return summary
