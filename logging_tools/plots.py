"""PNG plots of a replayed recording: convergence history and final trajectory (matplotlib, Agg)."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .replay import Recording
from .labels import LABELS, RANGE_KEY

__all__ = ["plot_convergence", "plot_trajectory", "plot_recording"]


def _figure(w, h):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(w, h), layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _positive(v):
    v = np.asarray(v, dtype=float)
    return np.where(v > 0, v, np.nan)


def plot_convergence(rec: Recording, path) -> Path:
    """Residual norm (and block norms, step norm) against iteration, log scale, every run."""
    fig = _figure(7.0, 4.5)
    ax = fig.add_subplot()
    multi = len(rec.runs) > 1
    for run in rec.runs:
        it = run.iterations
        tag = f"{run.label}: " if multi else ""
        line, = ax.semilogy(it["iteration"], _positive(it["residual_norm"]), "o-", ms=3,
                            label=f"{tag}residual norm")
        if not multi:
            for block, v in it["residual_norms"].items():
                ax.semilogy(it["iteration"], _positive(v), ".--", lw=1, label=block)
            if np.isfinite(it["step_norm"]).any():
                ax.semilogy(it["iteration"], _positive(it["step_norm"]), "x:", lw=1, label="step norm")
    from matplotlib.ticker import MaxNLocator

    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_xlabel("iteration (residual evaluation)")
    ax.set_ylabel("2-norm")
    ax.grid(True, which="both", alpha=0.3)
    if rec.runs:
        ax.legend(fontsize="small")
    ax.set_title(f"{rec.path.name}: convergence" + ("" if rec.complete else " (truncated file)"))
    out = Path(path)
    fig.savefig(out, dpi=110)
    return out


def _series(states: dict, names: list[str]):
    """``x`` (the ``range_m`` array if the trajectory has one) and the named ``(K,)`` arrays."""
    x = np.asarray(states["x"], dtype=float)
    out = []
    for k, v in states.items():
        v = np.asarray(v)
        if k not in ("x", "y", RANGE_KEY) and v.shape == x.shape and v.dtype.kind in "fiu":
            out.append((k, v))
    order = {n: i for i, n in enumerate(names)}
    out.sort(key=lambda kv: order.get(kv[0], len(order)))
    if RANGE_KEY in states:
        x = np.asarray(states[RANGE_KEY], dtype=float)
    return x, out


def plot_trajectory(rec: Recording, path) -> Path | None:
    """One panel per state (and further named array) of the final trajectory, against x.

    Runs without a final trajectory are skipped; returns None if there is none.
    """
    finals = [(r, r.final["trajectory"]) for r in rec.runs
              if r.final is not None and isinstance(r.final.get("trajectory"), dict)]
    if not finals:
        return None
    names: list[str] = []
    for r, states in finals:
        names += [k for k, _ in _series(states, r.state_names)[1] if k not in names]
    ncol = 2 if len(names) > 1 else 1
    nrow = math.ceil(len(names) / ncol)
    fig = _figure(5.0 * ncol, 2.4 * nrow + 0.6)
    axes = fig.subplots(nrow, ncol, squeeze=False, sharex=True).ravel()
    for r, states in finals:
        x, series = _series(states, r.state_names)
        xname = RANGE_KEY if RANGE_KEY in states else str(r.config.get("x_name") or "x")
        scale, unit = (1e-3, "km") if xname.endswith("_m") and np.nanmax(np.abs(x)) > 1e4 else (1.0, "")
        for name, v in series:
            ax = axes[names.index(name)]
            ax.plot(x * scale, v, lw=1.2, label=r.label if len(finals) > 1 else None)
            ax.set_ylabel(LABELS.get(name, name), fontsize="small")
            ax.set_xlabel(f"{xname[:-2] if unit else xname}" + (f" [{unit}]" if unit else ""),
                          fontsize="small")
    for ax in axes[len(names):]:
        ax.set_visible(False)
    for ax in axes[:len(names)]:
        ax.grid(True, alpha=0.3)
    if len(finals) > 1:
        axes[0].legend(fontsize="x-small")
    last = finals[-1][0].final
    fig.suptitle(f"{rec.path.name}: final trajectory (status {last.get('status')}, "
                 f"{'success' if last.get('success') else 'not converged'})", fontsize="medium")
    out = Path(path)
    fig.savefig(out, dpi=110)
    return out


def plot_recording(rec: Recording, directory) -> list[Path]:
    """Write ``<stem>_convergence.png`` and ``<stem>_trajectory.png`` into ``directory``."""
    d = Path(directory)
    d.mkdir(parents=True, exist_ok=True)
    stem = rec.path.stem
    out = [plot_convergence(rec, d / f"{stem}_convergence.png")]
    traj = plot_trajectory(rec, d / f"{stem}_trajectory.png")
    if traj is not None:
        out.append(traj)
    return out
