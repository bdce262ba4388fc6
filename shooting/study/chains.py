"""The ``chains`` stage of ``shooting reproduce``: K = 1 .. 4 damped periods at zero total drawdown.

Every K is one task (:func:`task_chain`: :func:`~.damped.solve_chain` with both baselines, logged
as ``chain-K<K>``) on the cluster of :mod:`.cluster` (one worker per core by default): the K are
independent.  Zero total drawdown (the chain ends at the initial specific energy), so that fuel
is comparable without an energy correction: the chain, K copies of one period, steady cruise at
the chain's mean Mach, glide-then-steady and the unconstrained optimum over the same range K r_f.
:func:`format_chains` is the report's table, :func:`chains_figure` its figure (cumulative fuel
against range; specific energy and K.E./P.E. at every cycle boundary).
"""
from __future__ import annotations

import os
import sys
import time
from contextlib import nullcontext

import numpy as np

__all__ = ["CHAIN_PERIODS", "task_chain", "run_chains", "format_chains", "chains_figure"]

#: the chain lengths of the stage
CHAIN_PERIODS = (1, 2, 3, 4)
#: samples of the cumulative-fuel profile kept per result (for the figure)
_PROFILE_SAMPLES = 400


def _profile(res) -> dict | None:
    """Range (m), cumulative fuel (kg), altitude (m), Mach of a converged result, decimated."""
    h = res.get("histories")
    if not h or "fuel_kg_m" not in h:
        return None
    r, q, arc = np.asarray(h["r_m"], float), np.asarray(h["fuel_kg_m"], float), np.asarray(h["arc"])
    dr = np.diff(r)
    step = np.where(arc[1:] == arc[:-1], 0.5 * (q[1:] + q[:-1]) * dr, 0.0)  # no area across an arc end
    cum = np.concatenate([[0.0], np.cumsum(step)])
    idx = np.unique(np.linspace(0, r.size - 1, min(r.size, _PROFILE_SAMPLES)).astype(int))
    return dict(r_m=r[idx].tolist(), fuel_kg=cum[idx].tolist(), h_m=np.asarray(h["h_m"])[idx].tolist(),
                mach=np.asarray(h["mach"])[idx].tolist())


def task_chain(K: int, cfg, log_context=None, progress: bool = False) -> dict:
    """One chain of ``K`` periods at zero total drawdown with both baselines: its summary and
    ``profile`` (:func:`_profile`)."""
    from .damped import solve_chain

    log = (lambda s: print(f"[chains K={K}] {s}", file=sys.stderr, flush=True)) if progress else None
    t0 = time.perf_counter()
    with (log_context(f"chain-K{K}") if log_context else nullcontext(None)) as sink:
        res = solve_chain(K, 0.0, cfg=cfg, sinks=sink, log=log, baselines=True)
    out = res.summary()
    rs = out.pop("restart", None)
    if rs is not None:
        out["period_of_arc"] = rs["period_of_arc"]
    out["profile"] = _profile(res)
    out["stage_time_s"] = time.perf_counter() - t0
    return out


def run_chains(cfg, log_context=None, progress: bool = False, periods=CHAIN_PERIODS, workers=None,
               scheduler=None) -> list:
    """The chains of ``periods`` (one task each on :func:`~.cluster.open_client`), in order of K."""
    from ..problems.cruise.kernel import warm_up
    from .cluster import default_workers, open_client

    workers = min(len(periods), default_workers()) if workers is None else workers
    warm_up()  # the workers then load the compiled kernel from numba's on-disk cache
    with open_client(scheduler, workers) as client:
        futs = [client.submit(task_chain, K, cfg, log_context, progress, key=f"chain-K{K}")
                for K in sorted(periods, reverse=True)]  # the longest first: it bounds the stage
        out = [f.result() for f in futs]
    return sorted(out, key=lambda r: r.get("periods") or 0)


def _f(v, fmt):
    return "—" if v is None else format(v, fmt)


def _pattern(throttles, period_of_arc) -> str:
    """The arcs of every period, B (burn) and C (coast), periods separated by "|"."""
    if not throttles or not period_of_arc:
        return "—"
    out = {}
    for t, k in zip(throttles, period_of_arc):
        out.setdefault(int(k), []).append("B" if float(t) > 0.5 else "C")
    return " \\| ".join("".join(v) for _, v in sorted(out.items()))


def format_chains(rows) -> str:
    """The Markdown table of the stage (one row per K) and its notes."""
    one = next((r for r in rows if r.get("periods") == 1 and r.get("success")), None)
    head = ("| K | range km | status | arcs per period | chain fuel kg | K copies of one period kg | steady at mean M kg "
            "| glide-then-steady kg (limit / with glide) | unconstrained kg (status) | saving vs steady % | "
            "vs glide-then-steady % (limit / with glide) | vs unconstrained % | time s |")
    lines = [head, "|" + "---|" * 13]
    for r in rows:
        K = r.get("periods")
        b = r.get("baselines") or {}
        g, u = b.get("glide_then_steady") or {}, b.get("unconstrained") or {}
        sv = r.get("savings_pct") or {}
        per = _pattern(r.get("throttle_arcs"), r.get("period_of_arc"))
        steady = None if r.get("J_ss_kg_m") is None else r["J_ss_kg_m"] * r["range_m"]
        copies = None if one is None else K * one["fuel_kg"]
        lines.append(
            f"| {K} | {_f(r.get('range_m', 0) / 1e3, '.1f')} | {int(r['status'])} | {per} | {_f(r.get('fuel_kg'), '.1f')} | "
            f"{_f(copies, '.1f')} | {_f(steady, '.1f')} | {_f(g.get('fuel_kg'), '.1f')} / "
            f"{_f((g.get('with_glide') or {}).get('fuel_kg'), '.1f')} | {_f(u.get('fuel_kg'), '.1f')} ({u.get('status', '—')}) | "
            f"{_f(sv.get('steady'), '.2f')} | {_f(sv.get('glide_then_steady'), '.2f')} / "
            f"{_f(sv.get('glide_then_steady_with_glide'), '.2f')} | {_f(sv.get('unconstrained'), '.2f')} | "
            f"{_f(r.get('stage_time_s'), '.0f')} |")
    lines.append("")
    lines.append("Zero total drawdown: every chain ends at the initial specific energy, each period at the initial "
                 "K.E./P.E. ratio. Savings are 100 (1 - chain fuel / baseline fuel); negative against the "
                 "unconstrained optimum is what the K.E./P.E. conditions cost. Cycle boundaries:")
    lines.append("")
    for r in rows:
        if r.get("cycles"):
            cb = ", ".join(f"{c['r_end_m'] / 1e3:.0f} km: e {c['specific_energy_end_J_kg'] / 1e6:.4f} MJ/kg, "
                           f"fuel {c['fuel_kg']:.1f} kg" for c in r["cycles"])
            lines.append(f"* K = {r['periods']}: {cb}; ratio residuals max "
                         f"{_f(max((abs(v) for v in r.get('cycle_ratio_residuals') or [0.0])), '.1e')}")
    return "\n".join(lines)


def chains_figure(rows, path: str) -> str | None:
    """Cumulative fuel against range (each chain, the glide-then-steady limit, the unconstrained
    optimum's total) and the specific energy at every cycle boundary; writes ``path`` (PNG)."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:  # pragma: no cover - matplotlib is a dependency
        return None
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(12, 4.5))
    for r in rows:
        pr = r.get("profile")
        if not pr:
            continue
        K = r["periods"]
        line, = a1.plot(np.asarray(pr["r_m"]) / 1e3, pr["fuel_kg"], label=f"chain K={K}")
        b = r.get("baselines") or {}
        g, u = b.get("glide_then_steady") or {}, b.get("unconstrained") or {}
        R = r["range_m"] / 1e3
        if g.get("fuel_kg") is not None:
            a1.plot([0, R], [0, g["fuel_kg"]], ls=":", color=line.get_color())
        if u.get("fuel_kg") is not None:
            a1.plot([R], [u["fuel_kg"]], marker="v", color=line.get_color())
        cyc = r.get("cycles") or []
        a2.plot([0.0] + [c["r_end_m"] / 1e3 for c in cyc],
                [cyc[0]["specific_energy_start_J_kg"] / 1e6] + [c["specific_energy_end_J_kg"] / 1e6 for c in cyc],
                marker="o", color=line.get_color(), label=f"K={K}")
    a1.set_xlabel("range (km)")
    a1.set_ylabel("cumulative fuel (kg)")
    a1.set_title("chains (solid), glide-then-steady limit (dotted), unconstrained (v)")
    a1.legend(fontsize=8)
    a2.set_xlabel("range (km)")
    a2.set_ylabel("specific energy at the cycle boundaries (MJ/kg)")
    a2.set_title("K.E./P.E. equal to its initial value at every boundary")
    a2.legend(fontsize=8)
    fig.tight_layout()
    os.makedirs(os.path.dirname(path) or ".", exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
