"""The exact stage: every cruise case solved, the extras (relaxed routes, free r_f), the report.

:func:`run_exact` solves each exact case and the extras as one graph of tasks on a Dask cluster
(:mod:`.cluster`; one process per core by default): the chain of default routes P1 -> P2 -> P3 ->
P4 is sequential, everything else depends only on the solution it starts from and runs beside
it: the damped glide, the arc structure discovered from each seed, and per converged case its
finish (the Floquet multipliers, the re-solve under the 1976 standard, the comparison with the
parameterized optimum) and its free-r_f variant.  On Dask the tasks carry priorities
(:data:`PRIORITY`): a worker that has several ready takes a chain task first, then a finish,
then a relaxed or free-r_f one.  :func:`solve_all` and :func:`solve_extras` are its two halves;
:func:`format_report` and :func:`format_extras` are the Markdown of the ``exact`` stage of
``shooting reproduce``; :func:`format_result` is the table ``shooting solve`` prints for one case.
"""
from __future__ import annotations

import os
import sys
from contextlib import nullcontext

from ..models.config import DEFAULT
from ..problems.cruise import ARC_NAMES, CASES, ROUTES, CruiseStatus, SolveOptions, solve_case, solve_free_range
from ..problems.cruise.kernel import warm_up
from ..problems.cruise.solve import finish_case
from ..problems.paper import CHUANG_MORIMOTO_OPTIMAL_SAVINGS_PCT
from .cluster import open_client
from .output import dumps, format_table

__all__ = ["run_exact", "PRIORITY", "solve_all", "solve_extras", "format_report", "format_extras", "format_result",
           "format_timeline", "task_timeline", "write_outputs"]


def _fmt(v, f="{:.7f}"):
    return "-" if v is None else f.format(v)


def format_result(res) -> str:
    """A readable summary table of one :class:`~shooting.problems.cruise.CruiseResult`."""
    rows = [["status", f"{res['status']} ({'optimal' if res.get('optimal') else 'not an optimum'})"]]
    pp = res["paper"]
    paper = ["paper: J_p, J_ss kg/m, savings %", f"{pp['J_p_kg_m']}, {pp['J_ss_kg_m']}, {pp['savings_pct']} (reference)"]
    if res.get("status") == CruiseStatus.DEGENERATE_GLIDE:
        rows += [["J (zero-fuel glide), kg/m", _fmt(res["J_kg_m"])],
                 ["energy-corrected J (glide), kg/m", _fmt(res["energy_corrected_J_kg_m"])],
                 ["J seed (P5 set, own end state), kg/m", _fmt(res["seed_J_kg_m"])],
                 ["energy-corrected J of the seed, kg/m", _fmt(res["seed"]["energy"]["energy_corrected_J_kg_m"])],
                 ["J steady (same mean Mach, mass-varying), kg/m", _fmt(res.get("J_ss_kg_m"))],
                 ["energy-corrected savings vs steady: glide / seed, %",
                  f"{_fmt(res.get('energy_corrected_savings_pct'), '{:.2f}')} / "
                  f"{_fmt(res.get('seed_energy_corrected_savings_pct'), '{:.2f}')}"],
                 ["energy change e(r_f)/e(0) - 1", f"{res['energy']['relative_change']:.4f}"],
                 paper,
                 ["terminal defect", f"{res['periodicity_defect']:.2e}"]]
    elif res.get("J_kg_m") is not None and "checks" in res:
        c = res["checks"]
        rows += [["J exact (smooth atmosphere), kg/m", _fmt(res["J_kg_m"])],
                 ["J exact (US 1976), kg/m", _fmt(res.get("J_us1976_kg_m"))],
                 ["J seed (parameterized, repaired), kg/m", _fmt(res["seed_J_kg_m"])],
                 ["J steady at the same mean Mach, kg/m", _fmt(res.get("J_ss_kg_m"))],
                 ["energy-corrected J, kg/m", _fmt(res["energy_corrected_J_kg_m"])],
                 ["savings vs steady / vs seed, %",
                  f"{_fmt(res.get('savings_pct'), '{:.3f}')} / {_fmt(res['savings_vs_seed_pct'], '{:.3f}')}"],
                 paper,
                 ["mean Mach, r_f m", f"{res['mean_mach']:.4f}, {res['r_f_m']:.0f}"],
                 ["switching points, m", ", ".join(f"{s:.0f}" for s in res["switches_m"])],
                 ["periodicity / terminal defect", f"{res['periodicity_defect']:.2e}"],
                 ["max |dH/dalpha|/H_aa deg, H variation",
                  f"{c['dH_dalpha_max_deg']:.1e}, {c['hamiltonian_relative_variation']:.1e}"],
                 ["switching-function sign", "ok" if c["switching_sign_ok"] else
                  f"WRONG on {100 * c['switching_wrong_sign_fraction']:.1f} % of the samples"],
                 ["energy change e(r_f) - e(0), J/kg", f"{-res['energy']['delta_e_J_kg']:.4g}"],
                 ["max heating W/cm^2, max load factor",
                  f"{res['histories_max']['heating_W_cm2']:.0f}, {res['histories_max']['load_factor']:.2f}"]]
    pz = res.get("parameterized")
    if pz:
        rows.append(["parameterized optimum (M0 held, US 1976): J, mean Mach",
                     f"{pz['J_kg_m']:.7f}, {pz['mean_mach']:.4f}"])
        if "J_exact_smooth_kg_m" in pz:
            rows.append(["exact at that energy level (smooth), kg/m", f"{pz['J_exact_smooth_kg_m']:.7f}"])
        if "J_exact_us1976_kg_m" in pz:
            rows.append(["exact at that energy level (US 1976), kg/m",
                         f"{pz['J_exact_us1976_kg_m']:.7f} ({pz['savings_vs_parameterized_pct']:.2f} % less; "
                         f"{'not worse' if pz['not_worse'] else 'WORSE'})"])
        elif not pz.get("success", True):
            rows.append(["comparison", "not completed: " + pz.get("message", "")[:80]])
        if pz.get("smooth"):
            rows.append(["smooth model: parameterized optimum / exact at its mean Mach, kg/m",
                         _smooth_comparison(pz["smooth"])])
    rows += [["iterations, evaluations, solve time s",
              f"{res['iterations']}, {res['nfev']}, {res['solve_time_s']:.1f}"],
             ["route", res.get("route", "seed")]]
    rc = res.get("range_continuation")
    if rc:
        rows.append(["free r_f (continuation in r_f)", rc["message"]])
    disc = res.get("arc_discovery")
    if disc:
        rows.append(["arc discovery (relaxed throttle)", disc["message"]])
    return format_table(rows, [res["case"], "value"]) + "\n" + res["message"]


def _plot(res, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    h = res["histories"]
    r = h["r_m"] / 1e3
    panels = [("h_m", "altitude, km", 1e-3), ("mach", "Mach", 1.0), ("alpha_deg", "alpha, deg", 1.0),
              ("load_factor", "load factor, g", 1.0), ("heating_W_cm2", "heating, W/cm^2", 1.0),
              ("switching_function", "switching function Delta", 1.0)]
    fig, axes = plt.subplots(3, 2, figsize=(10, 9), sharex=True)
    seed = res["seed_trajectory"]
    for ax, (k, lab, f) in zip(axes.ravel(), panels):
        if k not in h:
            ax.set_visible(False)
            continue
        ax.plot(r, h[k] * f, label="exact")
        if k in ("h_m", "mach", "alpha_deg"):
            ax.plot(seed.r / 1e3, {"h_m": seed.h, "mach": seed.mach, "alpha_deg": seed.alpha_deg}[k] * f, "--",
                    label="seed")
        ax.set_ylabel(lab)
        for s in res["switches_m"]:
            ax.axvline(s / 1e3, color="k", lw=0.5)
        ax.grid(alpha=0.3)
    axes[0, 0].legend()
    for ax in axes[-1]:
        ax.set_xlabel("range, km")
    fig.suptitle(f"{res['case']}: J = {res['J_kg_m']:.6f} kg/m (seed {res['seed_J_kg_m']:.6f})")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def write_outputs(res, out_dir):
    """``<case>.json`` (summary) and, for a converged case, ``<case>.png`` under ``out_dir``."""
    os.makedirs(out_dir, exist_ok=True)
    with open(os.path.join(out_dir, f"{res['case']}.json"), "w") as fh:
        fh.write(dumps(res.summary(), indent=2))
    if "histories" in res:
        _plot(res, os.path.join(out_dir, f"{res['case']}.png"))


# ---- the tasks (module functions: they are shipped to the workers) --------------------------
def _logger(progress: bool):
    return (lambda s: print(s, file=sys.stderr, flush=True)) if progress else None


def _sink_of(log_context, name):
    return log_context(name) if log_context else nullcontext(None)


def task_case(name, cfg, prev, log_context, progress, method="newton"):
    """One case along its default route (from ``prev``, the solution of the case it continues
    from, None: solved on the way), logged as ``solve-<name>``; no Floquet multipliers, no
    re-solve, no comparison (those are :func:`task_finish`, off the chain's critical path)."""
    log = _logger(progress)
    if log:
        log(f"[exact] {name} ...")
    sols = {} if prev is None or not prev.get("success") else {prev["case"]: prev}
    with _sink_of(log_context, f"solve-{name}") as sink:
        return solve_case(name, cfg, sinks=sink, solution_cache=sols, both_atmospheres=False, log=log,
                          method=method, floquet=False)


def task_finish(res, cfg, log_context, progress, method="newton"):
    """A converged case finished: its Floquet multipliers, the re-solve under the 1976 standard
    (logged as ``solve-<name>-us1976``) and the comparison with the parameterized optimum."""
    if not res.get("success") or "ocp" not in res:
        return res
    log = _logger(progress)
    if log:
        log(f"[exact] {res['case']} (US 1976 re-solve, comparison) ...")
    with _sink_of(log_context, f"solve-{res['case']}-us1976") as sink:
        return finish_case(res, cfg, SolveOptions(method=method), sinks=sink, both_atmospheres=True, compare=True,
                           floquet=True, log=log)


def task_relaxed(name, cfg, log_context, progress, method="newton"):
    """The arc structure discovered from the case's own seed, polished (``solve-<name>-relaxed``)."""
    log = _logger(progress)
    if log:
        log(f"[exact] {name} (relaxed) ...")
    with _sink_of(log_context, f"solve-{name}-relaxed") as sink:
        return solve_case(name, cfg, route="relaxed", both_atmospheres=False, sinks=sink, log=log, method=method)


def task_free_range(name, cfg, prev, log_context, progress, method="newton"):
    """The free-r_f variant continued from the fixed-r_f solution ``prev`` (``solve-<name>-free-range``)."""
    if not prev.get("success"):
        return prev
    log = _logger(progress)
    if log:
        log(f"[exact] {name} (free-range) ...")
    with _sink_of(log_context, f"solve-{name}-free-range") as sink:
        return solve_free_range(name, cfg, prev=prev, sinks=sink, log=log, method=method)


def _tagged(res, kind):
    """``res`` written under ``<case>-<kind>`` (the case name restored)."""
    return f"{res['case']}-{kind.replace('_', '-')}"


#: Dask priorities of the exact stage's tasks (higher runs first among the tasks ready on a worker):
#: the chain of default routes (the critical path), then the finish of each case, then the extras
PRIORITY = {"case": 30, "finish": 20, "relaxed": 10, "free-range": 10}


def _submit(client, kind, fn, *args, key):
    """``client.submit`` with the priority of ``kind`` (:data:`PRIORITY`)."""
    return client.submit(fn, *args, key=key, priority=PRIORITY[kind])


def run_exact(cfg=None, out_dir=os.path.join("runs", "out"), log_context=None, progress=None, cases=None,
              extras=True, jobs=None, scheduler=None, timeline=None) -> tuple:
    """Every exact case of ``cases`` (default all), finished, and (``extras``) for every periodic
    case the relaxed discovery from its seed and the free-r_f variant, as one task graph
    (:func:`~.cluster.open_client`: ``jobs`` worker processes, default one per core, 1 in this
    process; or the Dask ``scheduler`` at that address).  JSON and figures under ``out_dir/exact``.

    Returns ``(results, extras)``: ``{case: CruiseResult}`` and ``{"relaxed": {...},
    "free_range": {...}}`` (empty without ``extras``).  ``timeline``: a list, filled with when
    each task ran (:func:`task_timeline`).
    """
    cfg = DEFAULT if cfg is None else cfg
    cases = list(cases or CASES)
    prog = progress is not None
    futs, fin, more = {}, {}, {"relaxed": {}, "free_range": {}}
    n_periodic = sum(CASES[c].kind == "periodic" for c in cases)
    if jobs is None and scheduler is None and len(cases) + (2 if extras else 1) * n_periodic < 2:
        jobs = 1  # nothing to run beside the one solve: no cluster
    warm_up()  # the workers then load the compiled kernel from numba's on-disk cache
    with open_client(scheduler, jobs) as client:
        if progress:
            print(f"[exact] tasks on {client.scheduler}", file=progress, flush=True)
        for name in cases:  # the chain first: it is the critical path (and has the highest priority)
            futs[name] = _submit(client, "case", task_case, name, cfg, futs.get(ROUTES[name]), log_context, prog,
                                 key=f"case-{name}")
        for name in cases:
            if extras and CASES[name].kind == "periodic":
                more["relaxed"][name] = _submit(client, "relaxed", task_relaxed, name, cfg, log_context, prog,
                                                key=f"relaxed-{name}")
        for name in cases:
            fin[name] = _submit(client, "finish", task_finish, futs[name], cfg, log_context, prog,
                                key=f"finish-{name}")
            if extras and CASES[name].kind == "periodic" and not CASES[name].free_range:
                more["free_range"][name] = _submit(client, "free-range", task_free_range, name, cfg, futs[name],
                                                   log_context, prog, key=f"free-range-{name}")
        results = {name: fin[name].result() for name in cases}
        found = {kind: {name: f.result() for name, f in d.items()} for kind, d in more.items()}
        if timeline is not None:
            timeline.extend(task_timeline(client.timeline()))
    found["free_range"] = {k: v for k, v in found["free_range"].items() if results[k].get("success")}
    exact_dir = os.path.join(out_dir, "exact")
    for res in results.values():
        write_outputs(res, exact_dir)
    for kind, d in found.items():
        for name, res in d.items():
            res["case"] = _tagged(res, kind)
            write_outputs(res, exact_dir)
            res["case"] = name
    return results, found


def solve_all(cfg=None, out_dir=os.path.join("runs", "out"), log_context=None, progress=None,
              cases=None, jobs=None) -> dict:
    """Solve every exact case (:func:`run_exact` without the extras); write JSON and figures
    under ``out_dir/exact``.  ``log_context(name)`` gives a context manager yielding the sink of
    each case.  Returns ``{case: CruiseResult}``."""
    return run_exact(cfg, out_dir, log_context, progress, cases, extras=False, jobs=jobs)[0]


def solve_extras(results: dict, cfg=None, out_dir=os.path.join("runs", "out"), log_context=None,
                 progress=None, jobs=None) -> dict:
    """Beyond the default routes, for every periodic case of ``results`` (from :func:`solve_all`):
    the arc structure discovered from the case's own seed (``route="relaxed"``) and the free-r_f
    variant of the fixed-r_f cases (continuation in r_f from the converged solution).

    Returns ``{"relaxed": {case: CruiseResult}, "free_range": {case: CruiseResult}}``; JSON and
    figures under ``out_dir/exact`` as ``<case>-relaxed`` and ``<case>-free-range``.
    """
    cfg = DEFAULT if cfg is None else cfg
    prog = progress is not None
    extras = {"relaxed": {}, "free_range": {}}
    warm_up()
    with open_client(None, jobs) as client:
        for name, r in results.items():
            if CASES[name].kind != "periodic":
                continue
            extras["relaxed"][name] = client.submit(task_relaxed, name, cfg, log_context, prog)
            if not CASES[name].free_range and r.get("success"):
                extras["free_range"][name] = client.submit(task_free_range, name, cfg, r, log_context, prog)
        extras = {kind: {name: f.result() for name, f in d.items()} for kind, d in extras.items()}
    for kind, d in extras.items():
        for name, res in d.items():
            res["case"] = _tagged(res, kind)
            write_outputs(res, os.path.join(out_dir, "exact"))
            res["case"] = name
    return extras


def format_extras(extras: dict, results: dict) -> str:
    """Markdown: the arc structures found from the seeds and the free-r_f variants."""
    rows = ["| case | arcs found from its own seed (relaxed throttle) | switching points, km | J relaxed route "
            "| J default route | difference | phase (relaxed / default) | status | discovery |",
            "|---|---|---|---|---|---|---|---|---|"]
    for name, r in extras.get("relaxed", {}).items():
        d = r.get("arc_discovery", {})
        base = results.get(name, {})
        J, Jb = r.get("J_kg_m"), base.get("J_kg_m")
        diff = f"{100 * (J / Jb - 1):+.3f} %" if J is not None and Jb else "-"
        rows.append("| " + " | ".join([
            name, " / ".join(ARC_NAMES[t] for t in d.get("throttle", ())) or "-",
            ", ".join(f"{v / 1e3:.0f}" for v in r.get("switches_m", [])) or "-", _fmt(J), _fmt(Jb), diff,
            f"{r.get('phase')} / {base.get('phase')}", "optimal" if r.get("optimal") else f"status {r['status']}",
            f"{d.get('time_s', float('nan')):.1f} s, eps to {d.get('eps_final', float('nan')):.2g}"
            + (", SINGULAR-ARC CANDIDATE" if d.get("singular_arc") else "")]) + " |")
    text = ("### Arc structure from each seed\n\nEach periodic case solved once more from its own parameterized "
            "seed with the relaxed, entropy-regularized throttle continued toward eps -> 0 "
            "(`shooting solve --route relaxed`), its arcs then polished as the bang-bang problem. The crest is at "
            "r = 0 (phase gamma0); for varying mass that phase is a restriction, so its J may exceed the "
            "default route's.\n\n" + "\n".join(rows) + "\n")
    rows = ["| case | r_f fixed, km | J fixed | r_f free, km | J free | change | status / message |",
            "|---|---|---|---|---|---|---|"]
    for name, r in extras.get("free_range", {}).items():
        base = results[name]
        ok = r.get("success")
        rows.append("| " + " | ".join([
            name, f"{base['r_f_m'] / 1e3:,.1f}", _fmt(base.get("J_kg_m")),
            f"{r['r_f_m'] / 1e3:,.1f}" if ok else "-", _fmt(r.get("J_kg_m")) if ok else "-",
            f"{100 * (r['J_kg_m'] / base['J_kg_m'] - 1):+.3f} %" if ok else "-",
            "optimal" if r.get("optimal") else r["range_continuation"]["message"] if "range_continuation" in r
            else r["message"]]) + " |")
    text += ("\n### Free r_f\n\nThe fixed-r_f cases with r_f free (transversality H = J + nu M_bar), reached by "
             "continuation in r_f from the fixed-r_f solution (`shooting solve --free-range`).\n\n"
             + "\n".join(rows) + "\n")
    return text


def task_timeline(records: list) -> list:
    """The tasks of a graph as ``{"key", "worker", "start_s", "seconds"}`` sorted by start, with
    ``start_s`` counted from the first task's start and ``worker`` numbered 0, 1, ... in order of
    first use (``records``: a client's ``timeline()``, :mod:`.cluster`)."""
    if not records:
        return []
    t0 = min(r["start"] for r in records)
    workers = {}
    out = []
    for r in sorted(records, key=lambda r: r["start"]):
        w = workers.setdefault(r["worker"], len(workers))
        out.append(dict(key=r["key"], worker=w, start_s=r["start"] - t0, seconds=r["stop"] - r["start"]))
    return out


def format_timeline(rows: list) -> str:
    """Markdown: the task timeline of the exact stage (:func:`task_timeline`), with the graph's wall
    time, the tasks' summed time and the average number of busy workers."""
    if not rows:
        return ""
    wall = max(r["start_s"] + r["seconds"] for r in rows)
    busy = sum(r["seconds"] for r in rows)
    n = len({r["worker"] for r in rows})
    lines = ["| task | worker | start, s | seconds |", "|---|---|---|---|"]
    lines += [f"| {r['key']} | {r['worker']} | {r['start_s']:.1f} | {r['seconds']:.1f} |" for r in rows]
    return ("### Task timeline\n\nWhen each task of the stage's graph ran (wall clock, from the first task's "
            f"start): {wall:.0f} s for the graph, {busy:.0f} s of tasks on {n} worker(s), {busy / wall:.2f} "
            "workers busy on average.\n\n" + "\n".join(lines) + "\n")


def _smooth_comparison(d) -> str:
    if not d:
        return "-"
    if not d.get("success"):
        return "not completed"
    return (f"{d['J_parameterized_kg_m']:.7f} / {d['J_exact_kg_m']:.7f} ({d['savings_vs_parameterized_pct']:.2f} %, "
            f"{'not worse' if d['not_worse'] else 'WORSE'})")


def format_report(results: dict) -> str:
    """Markdown section: the paper, the parameterized seeds and the exact solutions side by side."""
    rows = ["| case | paper J_p (ref.) | paper savings % (ref.) | seed J (repaired) | exact J smooth | exact J US1976 "
            "| steady J (same mean Mach) | savings vs steady % | vs seed % | energy-corr. J | defect | status "
            "| param. optimum J, US1976 (its mean Mach) | exact J there: smooth / US1976 "
            "| smooth model: param. optimum J / exact J at its mean Mach (exact saving) |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for name, r in results.items():
        pp = r["paper"]
        rows.append("| " + " | ".join([
            name, f"{pp['J_p_kg_m']}", f"{pp['savings_pct']}", _fmt(r.get("seed_J_kg_m")), _fmt(r.get("J_kg_m")),
            _fmt(r.get("J_us1976_kg_m")), _fmt(r.get("J_ss_kg_m")),
            _fmt(r.get("savings_pct"), "{:.2f}") if r.get("status") != CruiseStatus.DEGENERATE_GLIDE else
            f"{_fmt(r.get('savings_pct'), '{:.0f}')} (glide); energy-corrected "
            f"{_fmt(r.get('energy_corrected_savings_pct'), '{:+.1f}')}",
            _fmt(r.get("savings_vs_seed_pct"), "{:.2f}"), _fmt(r.get("energy_corrected_J_kg_m")),
            _fmt(r.get("periodicity_defect"), "{:.1e}"),
            "degenerate (status 4)" if r.get("status") == CruiseStatus.DEGENERATE_GLIDE
            else "optimal" if r.get("optimal") else f"status {r['status']}",
            (f"{r['parameterized']['J_kg_m']:.7f} ({r['parameterized']['mean_mach']:.3f})"
             if r.get("parameterized") else "-"),
            f"{_fmt((r.get('parameterized') or {}).get('J_exact_smooth_kg_m'))} / "
            f"{_fmt((r.get('parameterized') or {}).get('J_exact_us1976_kg_m'))}",
            _smooth_comparison((r.get("parameterized") or {}).get("smooth"))]) + " |")
    cm = CHUANG_MORIMOTO_OPTIMAL_SAVINGS_PCT["unconstrained"]
    text = "\n".join(rows)
    text += (f"\n\nReference (not a target): Chuang and Morimoto's unconstrained optimal periodic solution "
             f"saved {cm} % against their steady cruise. Savings here are against steady cruise at the "
             "*same range-mean Mach number* (optimal altitude), the seed is the parameterized set "
             "repaired to exact periodicity at the same mean Mach and r_f. The last three columns compare "
             "with the parameterized optimum (M0 held): in the 1976 standard, and entirely in the "
             "smooth atmosphere (parameterized optimum re-optimized there), where the re-solve under the "
             "standard stalls on its kinks. Figures: `exact/<case>.png`.\n")
    for name, r in results.items():
        if not r.get("success"):
            text += f"\n* **{name}**: {r['message']}"
    return text
