"""rerun telemetry sink: a headless ``.rrd`` recording (``rerun-sdk==0.41.*``), no viewer.

Entity paths (``P`` is empty for the first solve in the file, ``run_<k>/`` for
solve ``k >= 1``):

==================================  =============  ==========================================
entity                              timeline       content
==================================  =============  ==========================================
``P/convergence``                   iteration      ``rr.Scalars`` batch: log10 of the residual
                                                   norm, of each block norm, of the step norm;
                                                   ``AnyValues(json=...)``: the exact iterate
                                                   record (read back by ``logging_tools.replay``)
``P/iterate``                       iteration      ``rr.Scalars`` batch: residual and step norm,
                                                   further numeric keys (objective, ...)
``P/trajectory/<name>/iter_<k>``    range          dense state ``name`` of iterate ``k``
                                                   (``iterate_trajectories=True`` only)
``P/trajectory/<name>/final``       range          the final trajectory (``rr.Scalars``)
``P/log``                           iteration      ``rr.TextLog`` of ``sink.log`` calls
``P/metadata``                      static         ``rr.TextDocument``: problem, options, model
``P/solver/config``, ``P/solver/final``  static  ``rr.AnyValues(json=...)``: the exact
                                                   start and finish records
==================================  =============  ==========================================

``name`` is a state name from ``info["state_names"]`` (``h_m``, ``gamma_rad``, ...)
or a further named ``(K,)`` array of the trajectory (``Mach``, ``alpha_deg``,
``throttle``).  The ``range`` timeline is an integer sequence in metres: of
the trajectory's ``range_m`` array when it has one (for problems whose ``x`` is
scaled), else of ``x`` when ``x_name`` ends in ``_m``; an ``x_name`` ending in
``_s`` gives a duration timeline, any other the sample index.  The series of the two batched plots (named by a static
``rr.SeriesLines``) are fixed at the first iterate of a run: blocks or keys
that appear later are kept in the JSON record only.  A default blueprint
(convergence, trajectory grid, log, metadata; the runs of a file overlaid in
the same views) is sent when the file is closed, once every series is known (a
killed writer leaves none: the viewer then lays the recording out by itself).
"""
from __future__ import annotations

import json
import math
import time
import uuid

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from . import encoding
from ._filesink import FileSink, split_record
from .labels import LABELS, RANGE_KEY
from .provenance import git_revision, package_version, provenance, utc_now

__all__ = ["RerunSink", "x_timeline", "LABELS"]

_LEVELS = {"debug": "DEBUG", "info": "INFO", "warning": "WARN", "warn": "WARN", "error": "ERROR",
           "critical": "CRITICAL", "fatal": "CRITICAL"}


def x_timeline(x_name: str) -> tuple[str, str]:
    """``(timeline name, kind)`` for the independent variable ``x_name``.

    ``kind`` is ``"metres"`` (integer sequence of rounded metres, for names
    ending in ``_m``: ``range_m`` gives the ``range`` timeline), ``"seconds"``
    (a duration timeline, names ending in ``_s``) or ``"index"`` (the sample
    index, a sequence timeline named ``x_name``).
    """
    if x_name.endswith("_m"):
        return x_name[:-2] or "range", "metres"
    if x_name.endswith("_s"):
        return x_name[:-2] or "time", "seconds"
    return x_name or "x", "index"


def _float(v) -> float:
    try:
        return float(v)
    except (TypeError, ValueError):
        return math.nan


def _log10(v) -> float:
    v = _float(v)
    return math.log10(v) if v > 0 and math.isfinite(v) else math.nan


class RerunSink(FileSink):
    """Write one or more solves to a rerun recording file (``.rrd``).

    Parameters
    ----------
    path : str or path-like
        Output ``.rrd`` file (overwritten).
    name : str
        rerun application id.
    close_on_finish : bool
        Finish the recording when the solver calls ``finish``.
    iterate_trajectories : bool
        Also log the states of every iterate (``trajectory/<name>/iter_<k>``);
        off by default: one ``send_columns`` per state and iterate is the
        costliest part of the recording (``runs/bench_logging.py``).  The MCAP
        file keeps every iterate's states either way.
    flush_interval_s : float
        Ask the recording to flush (non-blocking) at an iterate or finish when
        this many seconds have passed since the last flush; 0 flushes at every
        event.  A flush costs about 0.5 ms, as much as the rest of an iterate,
        hence the interval; rerun's own batcher writes in the background
        meanwhile.  ``close`` flushes and waits until everything is written.
    """

    format = "rrd"

    def __init__(self, path, *, name: str = "solve", close_on_finish: bool = True,
                 iterate_trajectories: bool = False, flush_interval_s: float = 1.0):
        super().__init__(path, name=name, close_on_finish=close_on_finish)
        self.iterate_trajectories = bool(iterate_trajectories)
        self.flush_interval_s = max(float(flush_interval_s), 0.0)
        self._flushed = time.monotonic()
        self._rec = rr.RecordingStream(self.name, recording_id=uuid.uuid4(), send_properties=True)
        self._rec.save(str(self.path))
        self._rec.send_recording_name(self.name)
        self._runs: list[dict] = []  # per run: prefix, label, series names (for the blueprint)
        self._rec.log("package", rr.TextDocument(_markdown("package", provenance()),
                                                 media_type=rr.MediaType.MARKDOWN), static=True)

    # -- helpers -------------------------------------------------------------------------
    @property
    def _p(self) -> str:
        return "" if self.run <= 0 else f"run_{self.run:03d}/"

    def _index(self, states: dict) -> rr.TimeColumn:
        """The range index of a trajectory: ``states["range_m"]`` if given, else ``x``."""
        if RANGE_KEY in states:
            tl, kind, x = "range", "metres", states[RANGE_KEY]
        else:
            (tl, kind), x = x_timeline(self.info["x_name"]), states["x"]
        self._runs[-1]["timeline"] = tl
        x = np.asarray(x, dtype=float).ravel()
        if kind == "metres":
            return rr.TimeColumn(tl, sequence=np.rint(x).astype(np.int64))
        if kind == "seconds":
            return rr.TimeColumn(tl, duration=x)
        return rr.TimeColumn(tl, sequence=np.arange(x.size, dtype=np.int64))

    def _series(self, states: dict) -> list[tuple[str, np.ndarray]]:
        """``(name, values)`` for each state and further named ``(K,)`` array of a trajectory."""
        x = np.asarray(states["x"], dtype=float).ravel()
        y = np.atleast_2d(np.asarray(states["y"], dtype=float))
        names = list(self.info["state_names"]) or [f"y{i}" for i in range(y.shape[0])]
        names += [f"y{i}" for i in range(len(names), y.shape[0])]
        out = [(names[i], y[i]) for i in range(y.shape[0])]
        for k, v in states.items():
            v = np.asarray(v)
            if k not in ("x", "y", RANGE_KEY) and v.shape == x.shape and v.dtype.kind in "fiu":
                out.append((k, v.astype(float)))
        return out

    def _log_states(self, states: dict, leaf: str) -> None:
        run = self._runs[-1]
        index = self._index(states)
        for name, v in self._series(states):
            if name not in run["names"]:
                run["names"].append(name)
            ent = f"{self._p}trajectory/{rr.escape_entity_path_part(name)}/{leaf}"
            self._rec.send_columns(ent, indexes=[index], columns=rr.Scalars.columns(scalars=v))

    def _send_blueprint(self) -> None:
        self._rec.send_blueprint(_layout_blueprint(self._runs))

    # -- FileSink hooks -------------------------------------------------------------------
    def _start(self, info):
        rev, dirty = git_revision()
        config = {**info, "run": self.run, "label": self.label, "package": "shooting",
                  "version": package_version(), "git_revision": rev, "git_dirty": dirty,
                  "started_utc": utc_now()}
        p = self._p
        self._rec.log(f"{p}solver/config", rr.AnyValues(json=encoding.dumps(config)), static=True)
        shown = {k: info.get(k) for k in ("solver", "problem", "options", "model", "state_names", "x_name")}
        self._rec.log(f"{p}metadata", rr.TextDocument(_markdown(self.label, encoding.to_jsonable(shown)),
                                                      media_type=rr.MediaType.MARKDOWN), static=True)
        self._runs.append({"prefix": p, "label": self.label, "names": list(info["state_names"]),
                           "x_name": info["x_name"]})

    def _layout(self, record, scalars) -> dict:
        """Fix the series of the two batched plots at the first iterate of a run (names logged once)."""
        run = self._runs[-1]
        if run.get("series") is None:
            blocks = [str(b) for b in (record.get("residual_norms") or {})]
            extras = [k for k, v in scalars.items() if k not in _ITERATE_KEYS
                      and isinstance(v, (int, float, np.number)) and not isinstance(v, bool)]
            run["series"] = {"blocks": blocks, "extras": extras}
            p = self._p
            tag = f"[{self.run}] " if self.run else ""
            self._rec.log(f"{p}convergence", rr.SeriesLines(
                names=[f"{tag}log10 {n}" for n in ("residual_norm", *blocks, "step_norm")]), static=True)
            self._rec.log(f"{p}iterate", rr.SeriesLines(
                names=[f"{tag}{n}" for n in ("residual_norm", "step_norm", *extras)]), static=True)
        return run["series"]

    def _iterate(self, record):
        scalars, states = split_record(record)
        rec, p = self._rec, self._p
        lay = self._layout(record, scalars)
        norms = record.get("residual_norms") or {}
        rec.set_time("iteration", sequence=int(record["iteration"]))
        rec.log(f"{p}convergence", rr.Scalars(  # with the exact record, in one call
            [_log10(v) for v in (record["residual_norm"], *[norms.get(b) for b in lay["blocks"]],
                                 record.get("step_norm"))]),
                rr.AnyValues(json=encoding.dumps({**scalars, "run": self.run})))
        rec.log(f"{p}iterate", rr.Scalars(
            [_float(v) for v in (record["residual_norm"], record.get("step_norm"),
                                 *[scalars.get(k) for k in lay["extras"]])]))
        traj = states.get("trajectory") or states.get("nodes")
        if traj is not None and self.iterate_trajectories:
            self._log_states(traj, f"iter_{int(record['iteration']):04d}")
        if time.monotonic() - self._flushed >= self.flush_interval_s:
            self._flush()

    def _log(self, level, text):
        self._rec.log(f"{self._p}log", rr.TextLog(text, level=_LEVELS.get(level.lower(), level.upper())))

    def _finish(self, final):
        scalars, states = split_record(final)
        p = self._p
        self._rec.log(f"{p}solver/final",
                      rr.AnyValues(json=encoding.dumps({**scalars, **states, "run": self.run})), static=True)
        if "trajectory" in states:
            self._log_states(states["trajectory"], "final")
        if time.monotonic() - self._flushed >= self.flush_interval_s:
            self._flush()

    def _flush(self) -> None:
        self._rec.flush(timeout_sec=0.0)
        self._flushed = time.monotonic()

    def _close(self):
        try:
            if self._runs:  # one blueprint per file, once every series is known
                self._send_blueprint()
            self._rec.flush()
        finally:
            self._rec.disconnect()


_ITERATE_KEYS = frozenset(("iteration", "residual_norm", "residual_norms", "step_norm", "wall_time_s"))


def _markdown(title: str, data) -> str:
    return f"# {title}\n\n```json\n{json.dumps(data, indent=2, default=str)}\n```\n"


def _layout_blueprint(runs: list[dict]):
    """The default blueprint: one set of views whatever the number of runs.

    Convergence (log10 norms, raw values, log), a grid with one view per state
    or named array (every run's final trajectory, and its iterates if logged),
    and the metadata of the last run.  Runs after the first are overlaid, their
    entities being ``/run_<k>/...``.
    """
    prefixes = ["/" + r["prefix"] for r in runs]
    tl = runs[0].get("timeline") or x_timeline(runs[0]["x_name"])[0]
    names: list[str] = []
    for r in runs:
        names += [n for n in r["names"] if n not in names]

    def each(leaf):
        return [f"{p}{leaf}" for p in prefixes]

    views = [rrb.TimeSeriesView(contents=[f"{p}trajectory/{rr.escape_entity_path_part(n)}/**"
                                          for p, r in zip(prefixes, runs) if n in r["names"]],
                                name=f"{LABELS.get(n, n)} vs {tl}") for n in names]
    convergence = rrb.Vertical(
        rrb.TimeSeriesView(contents=each("convergence"), name="log10 residual norms vs iteration"),
        rrb.Horizontal(rrb.TimeSeriesView(contents=each("iterate"), name="values vs iteration"),
                       rrb.TextLogView(contents=each("log"), name="log")),
        row_shares=[3, 2], name="Convergence (timeline: iteration)")
    tabs = [convergence]
    if views:
        tabs.append(rrb.Grid(*views, name=f"Trajectory (timeline: {tl})"))
    tabs.append(rrb.TextDocumentView(origin=f"{prefixes[-1]}metadata", name=f"Metadata ({runs[-1]['label']})"))
    return rrb.Blueprint(rrb.Tabs(*tabs), rrb.TimePanel(timeline="iteration"), collapse_panels=False)
