"""The default rerun blueprint of a recording (``rerun-sdk==0.41.*``): one tab per run.

rerun 0.41 plots every time-series view against the *active* timeline of the time panel
(views cannot pick their own yet, an open rerun feature request, #6828 on its tracker), so the blueprint

* opens on the range timeline (``TimePanel(timeline="range_mm")``) whenever a run logged a
  trajectory: the trajectory and controls views show at once;
* gives each view a visible time range on *its* timeline covering the whole timeline
  (``VisibleTimeRange(timeline, start=infinite, end=infinite)``), so that each shows all its
  data as soon as its timeline is active;
* names every view with its timeline ("… vs iteration (timeline: iteration)"), and adds to the
  convergence tab a static bar chart of log10 residual norm per iteration, which shows on any
  timeline.

Per run (the tab named by the run's label, the case): "Trajectory" (physical quantities
against range; seed in grey, final in colour), "Controls" (alpha, throttle, switching
function), "Convergence" (log10 norms; real-valued extras; counts such as ``n_nodes`` on their
own plot; the log), "Scaled states" (scaled states and costates, when a physical block was
sent) and "Metadata".  rerun 0.41 has no logarithmic axis: norms are plotted as log10 values
and named so.
"""
from __future__ import annotations

import rerun as rr
import rerun.blueprint as rrb

from .labels import CONTROL_NAMES, label

__all__ = ["layout_blueprint", "run_tab", "ITERATE_KEYS", "save_blueprint"]

#: keys of an iterate record that are not further plotted values
ITERATE_KEYS = frozenset(("iteration", "residual_norm", "residual_norms", "step_norm", "wall_time_s", "run"))


def _whole(timeline: str):
    inf = rrb.TimeRangeBoundary.infinite()
    return rrb.VisibleTimeRange(timeline, start=inf, end=inf)


def _series_view(contents, name: str, timeline: str, legend: bool = True):
    return rrb.TimeSeriesView(contents=contents, name=f"{name} vs {timeline}", time_ranges=[_whole(timeline)],
                              plot_legend=rrb.PlotLegend(rrb.Corner2D.RightBottom, visible=legend))


def run_tab(run: dict):
    """The tab of one run (``run``: the sink's per-run bookkeeping: prefix, label, groups, series)."""
    p = "/" + run["prefix"]
    tl = run.get("timeline") or "range_mm"
    groups = run.get("groups") or {}
    traj = [n for n in groups.get("trajectory", []) if n not in CONTROL_NAMES]
    ctrl = [n for n in groups.get("trajectory", []) if n in CONTROL_NAMES]

    def views(group, names):
        return [_series_view(f"{p}/{group}/{rr.escape_entity_path_part(n)}/**", label(n), tl) for n in names]

    series = run.get("series") or {}
    conv = [_series_view(f"{p}/convergence", f"log10 {series.get('residual', 'residual norm')} and blocks",
                         "iteration"),
            rrb.BarChartView(contents=f"{p}/convergence_bars", name="log10 residual norm by iteration (any timeline)",
                             plot_legend=rrb.PlotLegend(visible=False))]
    side = [rrb.TextLogView(contents=f"{p}/log", name="log")]
    if series.get("reals"):
        side.insert(0, _series_view(f"{p}/iterate", "values", "iteration"))
    if series.get("counts"):
        side.insert(0, _series_view(f"{p}/counts", "counts", "iteration"))
    tabs = []
    if traj:
        tabs.append(rrb.Grid(*views("trajectory", traj), name=f"Trajectory (timeline: {tl})"))
    if ctrl:
        tabs.append(rrb.Grid(*views("trajectory", ctrl), name=f"Controls (timeline: {tl})"))
    tabs.append(rrb.Horizontal(rrb.Vertical(*conv, row_shares=[3, 2]), rrb.Vertical(*side),
                               column_shares=[3, 2], name="Convergence (timeline: iteration)"))
    if groups.get("states"):
        tabs.append(rrb.Grid(*views("states", groups["states"]), name=f"Scaled states (timeline: {tl})"))
    tabs.append(rrb.TextDocumentView(origin=f"{p}/metadata", name="Metadata"))
    return rrb.Tabs(*tabs, name=run.get("tab") or run["label"])


def layout_blueprint(runs: list[dict]):
    """The blueprint of a recording: a tab per run, opening on the range timeline if any run
    logged a trajectory (else on ``iteration``)."""
    timelines = [r.get("timeline") for r in runs if r.get("groups")]
    active = next((t for t in timelines if t), "iteration")
    return rrb.Blueprint(rrb.Tabs(*[run_tab(r) for r in runs]), rrb.TimePanel(timeline=active),
                         collapse_panels=False)


def save_blueprint(runs: list[dict], application_id: str, path) -> None:
    """Write the blueprint of ``runs`` to an ``.rbl`` file (rerun opens it beside the recording)."""
    layout_blueprint(runs).save(application_id, str(path))
