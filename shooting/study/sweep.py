"""Design-space sweeps of a periodic cruise case on Dask distributed (``shooting sweep``).

Each grid point (range-mean Mach number ``mean_mach``, fixed range ``range_km``) is an exact
solve reached by continuation from a converged neighbour
(:func:`~shooting.problems.cruise.solve.solve_at_level`): the point nearest the case's own level
from the case's own solution, every other point from a grid neighbour (4-neighbourhood) as soon
as one has converged.  A failed point is retried from another converged neighbour; a point that
no neighbour reaches is reported with its status, never dropped.  The tasks run on a Dask
cluster (:func:`~.cluster.open_client`: a LocalCluster by default, or an existing scheduler);
the client only decides which point starts from which result.

Output under ``out``: ``points/<key>.json`` (one row each, with the restart state), one MCAP
and ``.rrd`` per point (``points/<key>.mcap``, ``.rrd``), ``sweep.csv`` (the table; CSV alone to
keep the dependencies small: pandas and pyarrow would add ~150 MB for one table), ``sweep.json``
and the figures (``savings_heatmap.png``, ``along_<param>.png``).  A rerun with the same ``out``
skips the points already converged (their solutions re-converged from the stored restart state
only where a neighbour still needs them).
"""
from __future__ import annotations

import csv
import itertools
import json
import os
import sys
import time

import numpy as np

from ..errors import InputError, check_range
from ..models.config import DEFAULT
from ..problems.cruise import CASES, SolveOptions, polish, solve_case
from ..problems.cruise.cases import MEAN_MACH_RANGE, RANGE_M_RANGE
from ..problems.cruise.kernel import warm_up
from ..problems.cruise.solve import solve_at_level
from .cluster import open_client
from .output import dumps

__all__ = ["PARAMS", "parse_param", "grid_points", "run_sweep", "ROW_KEYS"]

#: sweep parameters: name on the command line -> (key, allowed range, unit)
PARAMS = {"mean-mach": ("mean_mach", MEAN_MACH_RANGE, ""),
          "range-km": ("range_km", (RANGE_M_RANGE[0] / 1e3, RANGE_M_RANGE[1] / 1e3), "km")}
#: the columns of ``sweep.csv`` (and of each point of ``--json``)
ROW_KEYS = ("key", "mean_mach", "range_km", "status", "success", "J_kg_m", "steady_J_kg_m", "savings_pct",
            "burn_fraction", "iterations", "solve_time_s", "started_from", "attempts", "message")


#: the most points one ``--param`` axis may have (each one an exact solve of seconds to minutes)
MAX_AXIS_POINTS = 1000


def parse_param(text: str) -> tuple:
    """``"mean-mach=14.6:15.6:6"`` (start:stop:count), ``"a,b,c"`` or one value -> (key, values)."""
    name, sep, spec = text.partition("=")
    if not sep or name not in PARAMS:
        raise InputError("--param", f"{text!r}", "NAME=start:stop:count | a,b,c | value with NAME in "
                         + ", ".join(PARAMS))
    key, (lo, hi), unit = PARAMS[name]
    try:
        if ":" in spec:
            a, b, n = spec.split(":")
            if int(n) < 1:
                raise ValueError
            values = np.linspace(float(a), float(b), min(int(n), MAX_AXIS_POINTS + 1))
        else:
            values = np.array([float(v) for v in spec.split(",")])
    except ValueError:
        raise InputError(f"--param {name}", f"{spec!r} is not start:stop:count, a list or a number",
                         "e.g. 14.6:15.6:6 or 14.6,15.0") from None
    if values.size > MAX_AXIS_POINTS:
        raise InputError(f"--param {name}", f"more than {MAX_AXIS_POINTS} points on one axis",
                         f"a count in [1, {MAX_AXIS_POINTS}] (each point is an exact solve)")
    check_range(f"--param {name}", values, lo, hi, unit, lo_open=key == "range_km")
    return key, [float(v) for v in values]


def grid_points(axes: dict) -> list:
    """All points of the grid ``{key: values}``: dicts with an ``index`` tuple and the values."""
    keys = list(axes)
    return [dict(index=idx, **{k: axes[k][i] for k, i in zip(keys, idx)})
            for idx in itertools.product(*(range(len(axes[k])) for k in keys))]


def _neighbours(idx, shape):
    for d in range(len(idx)):
        for s in (-1, 1):
            j = list(idx)
            j[d] += s
            if 0 <= j[d] < shape[d]:
                yield tuple(j)


def point_key(pt) -> str:
    return f"M{pt['mean_mach']:.4f}_R{pt['range_km']:.1f}km"


def burn_fraction(res) -> float | None:
    """Fraction of the range flown with the engine on (from the arcs and switching points)."""
    if "ocp" not in res or "p" not in res:
        return None
    o = res["ocp"]
    edges = np.concatenate([[0.0], o.switches(np.asarray(res["p"], float)), [1.0]])
    return float(sum((b - a) for a, b, s in zip(edges[:-1], edges[1:], o.throttle) if s == 1.0))


def _row(pt, res, started_from, attempts) -> dict:
    return dict(key=point_key(pt), mean_mach=pt["mean_mach"], range_km=pt["range_km"], status=int(res["status"]),
                success=bool(res["success"]), J_kg_m=res.get("J_kg_m"), steady_J_kg_m=res.get("J_ss_kg_m"),
                savings_pct=res.get("savings_pct"), burn_fraction=burn_fraction(res),
                iterations=res.get("iterations"), solve_time_s=res.get("solve_time_s"), started_from=started_from,
                attempts=attempts, message=res.get("message", ""))


# ---- tasks (shipped to the workers) ---------------------------------------------------------
def task_start(case, cfg, method):
    """The case's own solution (no re-solve under the 1976 standard)."""
    return solve_case(case, cfg, both_atmospheres=False, method=method)


def task_restart(case, cfg, restart, method):
    """A stored point re-converged from its restart state (a resumed sweep)."""
    res = polish(case, restart, cfg, method=method)
    return res if res.success else None


def task_point(pt, prev, cfg, out_dir, method, started_from, attempts):
    """One grid point continued from ``prev``; writes ``points/<key>.json`` and its logs.
    Returns ``(row, result)``."""
    from logging_tools import open_sinks

    key = point_key(pt)
    base = os.path.join(out_dir, "points", key)
    with open_sinks(mcap=base + ".mcap", rrd=base + ".rrd", name=f"sweep-{key}") as sink:
        res = solve_at_level(prev, mean_mach=pt["mean_mach"], range_m=1e3 * pt["range_km"], base=cfg,
                             opts=SolveOptions(method=method), sinks=sink)
    row = _row(pt, res, started_from, attempts)
    summ = res.summary()
    with open(base + ".json", "w") as fh:
        fh.write(dumps(dict(row=row, restart=summ.get("restart")), indent=1))
    return row, res


# ---- the client ------------------------------------------------------------------------------
def _load_done(out_dir, pts):
    done = {}
    for pt in pts:
        f = os.path.join(out_dir, "points", point_key(pt) + ".json")
        if os.path.exists(f):
            with open(f) as fh:
                d = json.load(fh)
            if d["row"]["success"]:
                done[pt["index"]] = d
    return done


def _nearest(pts, level):
    M, R = level
    return min(pts, key=lambda p: ((p["mean_mach"] - M) / 0.1) ** 2 + ((p["range_km"] - R) / 50.0) ** 2)


def run_sweep(case: str, axes: dict, cfg=DEFAULT, out_dir=os.path.join("runs", "out", "sweep"), scheduler=None,
              workers=None, method="newton", progress=sys.stderr, start=None) -> dict:
    """Sweep ``case`` over ``axes`` (``{"mean_mach": [...], "range_km": [...]}``; a missing axis
    holds the case's own value).  ``start``: the case's own solution, if already solved.

    Returns a dict with ``points`` (rows of :data:`ROW_KEYS`, grid order), ``scheduler``,
    ``workers``, ``case``, ``axes``, ``elapsed_s``, ``skipped`` (points already converged).
    """
    if case not in CASES or CASES[case].kind != "periodic":
        raise InputError("--case", f"{case!r}", "periodic-P1 .. periodic-P4")
    os.makedirs(os.path.join(out_dir, "points"), exist_ok=True)
    t0 = time.perf_counter()
    warm_up()  # the workers then load the compiled kernel from numba's on-disk cache
    with open_client(scheduler, workers) as client:
        if start is None:
            start = client.submit(task_start, case, cfg, method, key=f"start-{case}").result()
        if not start.success:
            raise InputError("--case", f"{case} itself did not converge ({start.message})", "a converged case")
        level = (start["mean_mach"], start["r_f_m"] / 1e3)
        axes = {"mean_mach": axes.get("mean_mach") or [level[0]], "range_km": axes.get("range_km") or [level[1]]}
        pts = grid_points(axes)
        shape = tuple(len(axes[k]) for k in ("mean_mach", "range_km"))
        by_idx = {p["index"]: p for p in pts}
        stored = _load_done(out_dir, pts)
        rows = {i: d["row"] for i, d in stored.items()}
        results, tried, running = {}, {i: set() for i in by_idx}, {}
        first = _nearest(pts, level)["index"]

        def launch(i, parent, prev):
            tried[i].add(parent)
            fut = client.submit(task_point, by_idx[i], prev, cfg, out_dir, method,
                                "case" if parent == "case" else point_key(by_idx[parent]), len(tried[i]),
                                key=f"point-{point_key(by_idx[i])}-{len(tried[i])}")
            running[fut.key] = (fut, i)

        def expand(i):  # the neighbours of a converged point that still need a start
            for j in _neighbours(i, shape):
                if j not in rows or not rows[j]["success"]:
                    if not any(ii == j for _, ii in running.values()) and i not in tried[j]:
                        launch(j, i, results[i])

        restarts = {}
        for i, d in stored.items():  # resumed: re-converge only where a neighbour needs it
            if any(j not in stored for j in _neighbours(i, shape)) and d.get("restart"):
                restarts[i] = client.submit(task_restart, case, cfg, d["restart"], method)
        if first not in stored:
            launch(first, "case", start)
        for i, f in restarts.items():
            r = f.result()
            if r is not None:
                results[i] = r
                expand(i)
        while running:
            seq = client.as_completed([f for f, _ in running.values()])
            fut = next(iter(seq))
            _, i = running.pop(fut.key)
            row, res = fut.result()
            if i not in rows or not rows[i]["success"]:
                rows[i] = row
            if row["success"]:
                results[i] = res
                expand(i)
            else:  # retried from another converged neighbour, if any
                for j in _neighbours(i, shape):
                    if j in results and j not in tried[i] and not any(ii == i for _, ii in running.values()):
                        launch(i, j, results[j])
                        break
            _progress(progress, rows, running, len(pts), t0)
        scheduler_text, n_workers = client.scheduler, client.workers
    for i, p in by_idx.items():  # never reached: reported, not dropped
        if i not in rows:
            rows[i] = dict(key=point_key(p), mean_mach=p["mean_mach"], range_km=p["range_km"], status=2,
                           success=False, J_kg_m=None, steady_J_kg_m=None, savings_pct=None, burn_fraction=None,
                           iterations=None, solve_time_s=None, started_from=None, attempts=0,
                           message="not reached: no converged neighbour to continue from. Try: a finer grid "
                                   "or a grid that contains the case's own level.")
    out = dict(case=case, axes=axes, scheduler=scheduler_text, workers=n_workers, skipped=len(stored),
               elapsed_s=time.perf_counter() - t0, points=[rows[p["index"]] for p in pts])
    write_outputs(out, out_dir)
    return out


def _progress(stream, rows, running, total, t0):
    if stream is None:
        return
    ok = sum(r["success"] for r in rows.values())
    bad = len(rows) - ok
    dt = time.perf_counter() - t0
    eta = dt / max(len(rows), 1) * (total - len(rows))
    print(f"[sweep] {len(rows)}/{total} done ({ok} converged, {bad} failed), {len(running)} running, "
          f"{dt:.0f} s elapsed, ~{eta:.0f} s to go", file=stream, flush=True)


def write_outputs(out: dict, out_dir: str) -> None:
    """``sweep.csv``, ``sweep.json`` and the figures under ``out_dir``."""
    with open(os.path.join(out_dir, "sweep.csv"), "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=ROW_KEYS)
        w.writeheader()
        for r in out["points"]:
            w.writerow({k: r.get(k) for k in ROW_KEYS})
    with open(os.path.join(out_dir, "sweep.json"), "w") as fh:
        fh.write(dumps(out, indent=1))
    plot_sweep(out, out_dir)


def _grid(out, key):
    M, R = out["axes"]["mean_mach"], out["axes"]["range_km"]
    Z = np.full((len(M), len(R)), np.nan)
    for r in out["points"]:
        if r["success"] and r.get(key) is not None:
            Z[M.index(r["mean_mach"]), R.index(r["range_km"])] = r[key]
    return np.array(M), np.array(R), Z


def plot_sweep(out: dict, out_dir: str) -> None:
    """The saving against steady cruise as a heat map; J and the burn fraction along each axis."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    M, R, S = _grid(out, "savings_pct")
    fig, ax = plt.subplots(figsize=(6, 4.5))
    im = ax.pcolormesh(R, M, S, shading="nearest", cmap="viridis")
    fig.colorbar(im, ax=ax, label="saving vs steady cruise at the same mean Mach, %")
    ax.set_xlabel("range r_f, km")
    ax.set_ylabel("range-mean Mach number")
    ax.set_title(f"{out['case']}: exact periodic optimum (blank: not converged)")
    fig.tight_layout()
    fig.savefig(os.path.join(out_dir, "savings_heatmap.png"), dpi=90)
    plt.close(fig)
    _, _, J = _grid(out, "J_kg_m")
    _, _, B = _grid(out, "burn_fraction")
    for name, x, axis in (("mean_mach", M, 0), ("range_km", R, 1)):
        fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 4))
        other = R if axis == 0 else M
        for k, v in enumerate(other):
            sl = (slice(None), k) if axis == 0 else (k, slice(None))
            lab = f"{'r_f' if axis == 0 else 'M'} = {v:g}"
            a1.plot(x, J[sl], "o-", label=lab)
            a2.plot(x, B[sl], "o-", label=lab)
        a1.set_ylabel("J, kg/m")
        a2.set_ylabel("burn fraction of the range")
        for a in (a1, a2):
            a.set_xlabel(name.replace("_", " "))
            a.grid(alpha=0.3)
        a1.legend(fontsize=7)
        fig.tight_layout()
        fig.savefig(os.path.join(out_dir, f"along_{name}.png"), dpi=90)
        plt.close(fig)
