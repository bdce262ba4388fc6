"""PNG plots of a replayed recording for people (matplotlib, Agg).

* ``<stem>_convergence.png``: the residual norm (or, for an optimizer, the objective, named
  so) against iteration on a log axis, one line and one legend entry per run; for a single run
  its block norms and step norm too; counts (``n_nodes``) on their own panel.
* ``<stem>_trajectory.png``: the final trajectory in physical quantities with units (the
  ``physical`` block when the problem sent one: altitude in km, Mach, ... against range in km;
  else the states against x), the seed (iteration 0) dashed.
* ``<stem>_controls.png``: alpha, throttle and the switching function, when logged.

Runs drawn on the same axes differ in colour, line style and width, so that curves that
coincide (a smooth and a tabulated atmosphere) stay visible.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .labels import CONTROL_NAMES, PHYSICAL_KEY, RANGE_KEY, label, residual_label
from .replay import Recording, stacked_keys

__all__ = ["plot_convergence", "plot_trajectory", "plot_controls", "plot_recording"]

_STYLES = ["-", "--", "-.", ":"]


def _figure(w, h):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(w, h), layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _positive(v):
    v = np.asarray(v, dtype=float)
    return np.where(v > 0, v, np.nan)


def _style(k: int, n: int) -> dict:
    """Colour, line style and width of run ``k`` of ``n`` (later runs thinner, on top)."""
    return {"color": f"C{k % 10}", "ls": _STYLES[(k // 10 + (k if n <= 4 else 0)) % len(_STYLES)],
            "lw": 2.4 - 1.2 * k / max(n - 1, 1) if n > 1 else 1.6}


def _legend(ax, n_entries: int) -> None:
    if n_entries > 8:
        ax.legend(fontsize="x-small", loc="upper left", bbox_to_anchor=(1.01, 1.0), ncol=1 + n_entries // 25)
    elif n_entries:
        ax.legend(fontsize="small")


def _what(rec: Recording) -> str:
    """What the runs' ``residual_norm`` is (residual 2-norm, or an optimizer's objective)."""
    if not rec.runs:
        return residual_label(None, False)
    run = rec.runs[-1]
    return residual_label(run.config.get("options"), any("objective" in r for r in run.records))


def plot_convergence(rec: Recording, path) -> Path:
    """Residual norm (or objective) against iteration, log scale, every run; counts apart."""
    counts = [c for c in ("n_nodes",) if any(c in r for run in rec.runs for r in run.records)]
    fig = _figure(8.0 if len(rec.runs) > 8 else 7.0, 5.5 if counts else 4.5)
    if counts:
        ax, axc = fig.subplots(2, 1, sharex=True, gridspec_kw={"height_ratios": [3, 1]})
    else:
        ax, axc = fig.add_subplot(), None
    multi = len(rec.runs) > 1
    what = _what(rec)
    for k, run in enumerate(rec.runs):
        it = run.iterations
        st = _style(k, len(rec.runs))
        ax.semilogy(it["iteration"], _positive(it["residual_norm"]), marker="o", ms=3, color=st["color"],
                    ls=st["ls"], lw=st["lw"], label=run.label if multi else what)
        if not multi:
            for j, (block, v) in enumerate(it["residual_norms"].items()):
                if block in ("objective_J_kg_m",):
                    continue
                ax.semilogy(it["iteration"], _positive(v), ".--", lw=1, color=f"C{j + 1}", label=label(block))
            if np.isfinite(it["step_norm"]).any():
                ax.semilogy(it["iteration"], _positive(it["step_norm"]), "x:", lw=1, color="0.4",
                            label=label("step_norm"))
        if axc is not None:
            for c in counts:
                if c in it:
                    axc.step(it["iteration"], it[c], where="post", color=st["color"], ls=st["ls"], lw=1.2)
    from matplotlib.ticker import MaxNLocator

    (axc or ax).xaxis.set_major_locator(MaxNLocator(integer=True))
    (axc or ax).set_xlabel("iteration (residual evaluation)" if "objective" not in what else "iteration")
    ax.set_ylabel(what if not multi else f"{what} (log scale)")
    ax.grid(True, which="both", alpha=0.3)
    if axc is not None:
        axc.set_ylabel(label(counts[0]), fontsize="small")
        axc.grid(True, alpha=0.3)
    if rec.runs:
        _legend(ax, len(rec.runs) if multi else len(ax.get_lines()))
    ax.set_title(f"{rec.path.name}: convergence" + ("" if rec.complete else " (truncated file)"))
    out = Path(path)
    fig.savefig(out, dpi=110)
    return out


def _xy(states: dict, names: list[str], x_name: str):
    """``(x, x label, [(name, values)])`` of a states dict: the physical block's ``range_km``, a
    trajectory's ``range_m`` in km, else its abscissa; named ``(K,)`` arrays in order."""
    kx = stacked_keys(names)[0]
    if "range_km" in states or kx not in states:  # a physical block: its first key is the abscissa
        key = "range_km" if "range_km" in states else next(iter(states))
        x, xl, skip = np.asarray(states[key], float), label(key), {key}
    else:
        kx, ky = stacked_keys(names)
        x = np.asarray(states[kx], float)
        skip = {kx, ky, RANGE_KEY}
        xl = label(x_name)
        if RANGE_KEY in states:
            x, xl = np.asarray(states[RANGE_KEY], float) * 1e-3, label("range_km")
        elif x_name.endswith("_m") and x.size and np.nanmax(np.abs(x)) > 1e4:
            x, xl = x * 1e-3, label(x_name[:-2] + "_km") if x_name == "range_m" else f"{x_name[:-2]} [km]"
    out = [(k, np.asarray(v, float)) for k, v in states.items()
           if k not in skip and np.shape(v) == x.shape and np.asarray(v).dtype.kind in "fiu"]
    order = {n: i for i, n in enumerate(names)}
    out.sort(key=lambda kv: order.get(kv[0], len(order)))
    return x, xl, out


def _finals(rec: Recording):
    """``[(run, final states, seed states)]``: the physical block if any, else the named trajectory."""
    out = []
    for r in rec.runs:
        fin = r.final or {}
        states = fin.get(PHYSICAL_KEY) if isinstance(fin.get(PHYSICAL_KEY), dict) else fin.get("trajectory")
        if not isinstance(states, dict):
            continue
        seed = r.seed
        if seed is not None and (("range_km" in states) != ("range_km" in seed)):
            seed = None
        out.append((r, states, seed))
    return out


def _panels(rec: Recording, path, controls: bool, title: str) -> Path | None:
    finals = _finals(rec)
    names: list[str] = []
    for r, states, _ in finals:
        names += [k for k, _ in _xy(states, r.state_names, str(r.config.get("x_name") or "x"))[2]
                  if k not in names and ((k in CONTROL_NAMES) == controls)]
    if not names:
        return None
    ncol = 2 if len(names) > 1 else 1
    nrow = math.ceil(len(names) / ncol)
    fig = _figure(5.0 * ncol + (1.8 if len(finals) > 8 else 0.0), 2.3 * nrow + 0.8)
    axes = fig.subplots(nrow, ncol, squeeze=False, sharex=True).ravel()
    for k, (r, states, seed) in enumerate(finals):
        st = _style(k, len(finals))
        x, xl, series = _xy(states, r.state_names, str(r.config.get("x_name") or "x"))
        seed_series = dict(_xy(seed, r.state_names, str(r.config.get("x_name") or "x"))[2]) if seed else {}
        sx = _xy(seed, r.state_names, str(r.config.get("x_name") or "x"))[0] if seed else None
        for name, v in series:
            if name not in names:
                continue
            ax = axes[names.index(name)]
            draw = ax.step if name == "throttle" else ax.plot
            kw = {"where": "post"} if name == "throttle" else {}
            draw(x, v, color=st["color"], ls=st["ls"], lw=st["lw"], **kw)
            if name in seed_series and len(finals) <= 4:
                draw(sx, seed_series[name], color=st["color"], ls=(0, (4, 3)), lw=1.0, alpha=0.7, **kw)
            ax.set_ylabel(label(name), fontsize="small")
            ax.set_xlabel(xl, fontsize="small")
    for ax in axes[len(names):]:
        ax.set_visible(False)
    for i, ax in enumerate(axes[:len(names)]):
        ax.grid(True, alpha=0.3)
        if i + ncol >= len(names):  # the lowest panel of its column: range tick labels shown
            ax.tick_params(labelbottom=True)
    from matplotlib.lines import Line2D

    handles = [Line2D([], [], color=_style(k, len(finals))["color"], ls=_style(k, len(finals))["ls"],
                      lw=_style(k, len(finals))["lw"], label=f"{r.label} (final)" if len(finals) == 1 else r.label)
               for k, (r, _, _) in enumerate(finals)]
    if any(seed is not None for _, _, seed in finals) and len(finals) <= 4:
        handles.append(Line2D([], [], color="0.3", ls=(0, (4, 3)), lw=1.0, label="seed (iteration 0)"))
    if len(handles) > 8:
        fig.legend(handles=handles, fontsize="x-small", loc="outside right upper")
    else:
        axes[0].legend(handles=handles, fontsize="x-small")
    last = finals[-1][0].final
    fig.suptitle(f"{rec.path.name}: {title} (status {last.get('status')}, "
                 f"{'success' if last.get('success') else 'not converged'})", fontsize="medium")
    out = Path(path)
    fig.savefig(out, dpi=110)
    return out


def plot_trajectory(rec: Recording, path) -> Path | None:
    """One panel per physical quantity (or state) of the final trajectory against range (or x),
    the seed dashed; None if no run has a final trajectory."""
    return _panels(rec, path, controls=False, title="final trajectory")


def plot_controls(rec: Recording, path) -> Path | None:
    """alpha, throttle and switching function of the final trajectory (None when not logged)."""
    return _panels(rec, path, controls=True, title="controls")


def plot_recording(rec: Recording, directory) -> list[Path]:
    """Write ``<stem>_convergence.png``, ``<stem>_trajectory.png`` and (when the solve logged
    controls) ``<stem>_controls.png`` into ``directory``."""
    d = Path(directory)
    d.mkdir(parents=True, exist_ok=True)
    stem = rec.path.stem
    out = [plot_convergence(rec, d / f"{stem}_convergence.png")]
    for fn, suffix in ((plot_trajectory, "trajectory"), (plot_controls, "controls")):
        p = fn(rec, d / f"{stem}_{suffix}.png")
        if p is not None:
            out.append(p)
    return out
