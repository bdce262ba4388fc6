"""rerun telemetry sink: a headless ``.rrd`` recording (``rerun-sdk==0.41.*``), no viewer.

Entity paths (``P`` is the run's label, the case name, as a path part, e.g. ``periodic-P1/``,
``P1_optimum_M0_fixed/`` (:func:`labels.entity_prefix`); a prefix used before gets ``_k``):

==================================  =============  ==========================================
entity                              timeline       content
==================================  =============  ==========================================
``package``                         static         ``TextDocument`` and ``AnyValues(json=...)``:
                                                   the provenance record (every key)
``P/convergence``                   iteration      ``Scalars`` batch: log10 of the residual norm
                                                   (or objective), of each block norm, of the
                                                   step norm; ``AnyValues(json=...)``: the exact
                                                   iterate record (read back by the replay)
``P/iterate``                       iteration      ``Scalars``: further real-valued keys
                                                   (objective, constraint violation, ...)
``P/counts``                        iteration      ``Scalars``: integer keys (n_nodes, ...)
``P/convergence_bars``              static         ``BarChart`` of log10 residual norm per
                                                   iteration (readable on any timeline)
``P/trajectory/<name>/final``       range_mm       the final trajectory, one entity per quantity:
                                                   the ``physical`` block when the problem sends
                                                   one (altitude_km, mach, ...), else the states
``P/trajectory/<name>/seed``        range_mm       the same quantity at iteration 0 (the seed)
``P/trajectory/<name>/iter_<k>``    range_mm       iterate ``k`` (``iterate_trajectories=True``)
``P/states/<name>/final``           range_mm       scaled states and costates when a ``physical``
                                                   block is sent (they keep their own paths)
``P/log``                           iteration      ``TextLog`` of ``sink.log`` calls
``P/metadata``                      static         ``TextDocument``: problem, options, model
``P/solver/config``, ``P/solver/final``  static  ``AnyValues(json=...)``: the exact records
==================================  =============  ==========================================

The range timeline ``range_mm`` is an integer sequence of **millimetres** (sub-metre
resolution: samples a few centimetres apart at a throttle switch stay apart): from the
``physical`` block's abscissa (``info["physical_x"]``, else its first key: ``range_km``; a
``t_s`` abscissa gives a duration timeline ``t``), else a trajectory's ``range_m``, else ``x`` when
``x_name`` ends in ``_m``; an ``x_name`` ending in ``_s`` gives a duration timeline, any other
the sample index (a sequence named ``x_name``).  The blueprint (:mod:`logging_tools.blueprint`)
is sent when the file is closed, once every series is known (a killed writer leaves none).
"""
from __future__ import annotations

import json
import math
import re
import time
import uuid

import numpy as np
import rerun as rr

from . import encoding
from ._filesink import FileSink, split_record
from .blueprint import ITERATE_KEYS, layout_blueprint
from .labels import LABELS, PALETTE, PHYSICAL_KEY, RANGE_KEY, entity_prefix, residual_label
from .provenance import git_revision, package_version, provenance, revision_text, utc_now

__all__ = ["RerunSink", "x_timeline", "LABELS", "RANGE_TIMELINE"]

#: the range timeline of every trajectory logged against range (integer millimetres)
RANGE_TIMELINE = "range_mm"

_LEVELS = {"debug": "DEBUG", "info": "INFO", "warning": "WARN", "warn": "WARN", "error": "ERROR",
           "critical": "CRITICAL", "fatal": "CRITICAL"}
_SEED_COLOR = (150, 150, 150)


def x_timeline(x_name: str) -> tuple[str, str]:
    """``(timeline name, kind)`` for the independent variable ``x_name``.

    ``kind`` is ``"millimetres"`` (an integer sequence of millimetres, for names ending in
    ``_m``: ``range_m`` gives the ``range_mm`` timeline; ``_km`` likewise), ``"seconds"``
    (a duration timeline, names ending in ``_s``) or ``"index"`` (the sample index, a
    sequence timeline named ``x_name``).
    """
    for suffix, kind in (("_km", "km"), ("_m", "millimetres")):
        if x_name.endswith(suffix):
            return f"{x_name[:-len(suffix)] or 'range'}_mm", kind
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


def _esc(name: str) -> str:
    return rr.escape_entity_path_part(str(name))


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
        Also log the states of every iterate (``trajectory/<name>/iter_<k>``); off by
        default (one ``send_columns`` per quantity and iterate; ``runs/bench_logging.py``).
        The seed (iteration 0) is always logged; the MCAP file keeps every iterate's states.
    flush_interval_s : float
        Ask the recording to flush (non-blocking) at an iterate or finish when this many
        seconds have passed since the last flush; 0 flushes at every event.  ``close``
        flushes and waits until everything is written.
    """

    format = "rrd"

    def __init__(self, path, *, name: str = "solve", close_on_finish: bool = True,
                 iterate_trajectories: bool = False, flush_interval_s: float = 1.0):
        super().__init__(path, name=name, close_on_finish=close_on_finish)
        self.iterate_trajectories = bool(iterate_trajectories)
        self.flush_interval_s = max(float(flush_interval_s), 0.0)
        self._flushed = time.monotonic()
        # rerun's application ID is an entry name (letters, digits, '-', '_'); the run's own name
        # (dots, spaces) is kept as the recording name
        app_id = re.sub(r"[^A-Za-z0-9_-]+", "-", self.name) or "solve"
        self._rec = rr.RecordingStream(app_id, recording_id=uuid.uuid4(), send_properties=True)
        self._rec.save(str(self.path))
        self._rec.send_recording_name(self.name)
        self._runs: list[dict] = []  # per run: prefix, label, names, series (for the blueprint)
        package = provenance()
        self._rec.log("package", rr.TextDocument(_markdown("package", package), media_type=rr.MediaType.MARKDOWN),
                      rr.AnyValues(json=encoding.dumps(package)), static=True)

    # -- helpers -------------------------------------------------------------------------
    @property
    def _p(self) -> str:
        return self._runs[-1]["prefix"] if self._runs else ""

    def _prefix(self, label: str) -> str:
        used = {r["prefix"] for r in self._runs}
        key, k = entity_prefix(label), 1
        while key in used:
            k += 1
            key = f"{entity_prefix(label)}_{k}"
        return key

    def _index(self, states: dict, physical: dict | None) -> rr.TimeColumn:
        """The range index of a trajectory (see the module docstring)."""
        if physical is not None and physical:
            key = str(self.info.get("physical_x") or next(iter(physical)))
            key = key if key in physical else next(iter(physical))
            (tl, kind), x = x_timeline(key), physical[key]
        elif RANGE_KEY in states:
            tl, kind, x = RANGE_TIMELINE, "millimetres", states[RANGE_KEY]
        else:
            (tl, kind), x = x_timeline(self.info["x_name"]), states["x"]
        self._runs[-1]["timeline"] = tl
        x = np.asarray(x, dtype=float).ravel()
        if kind == "km":
            return rr.TimeColumn(tl, sequence=np.rint(x * 1e6).astype(np.int64))
        if kind == "millimetres":
            return rr.TimeColumn(tl, sequence=np.rint(x * 1e3).astype(np.int64))
        if kind == "seconds":
            return rr.TimeColumn(tl, duration=x)
        return rr.TimeColumn(tl, sequence=np.arange(x.size, dtype=np.int64))

    def _states_index(self, states: dict, index: rr.TimeColumn) -> rr.TimeColumn:
        """The index of the states group: the physical one if the states lie on the same points,
        else their own (e.g. a chain's stacked arcs, (n arcs, m) states against n m physical
        points), without changing the run's timeline."""
        if np.size(states["x"]) == len(index.times):
            return index
        run = self._runs[-1]
        keep = run.get("timeline")
        own = self._index({k: v for k, v in states.items() if k != RANGE_KEY or np.size(v) == np.size(states["x"])},
                          None)
        run["timeline"] = keep
        return own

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

    def _send(self, group: str, series, index, leaf: str) -> None:
        run = self._runs[-1]
        names = run["groups"].setdefault(group, [])
        for name, v in series:
            if name not in names:
                names.append(name)
            ent = f"{self._p}/{group}/{_esc(name)}/{leaf}"
            if ent not in run["styled"]:
                seed = leaf == "seed"
                color = _SEED_COLOR if seed else PALETTE[names.index(name) % len(PALETTE)]
                self._rec.log(ent, rr.SeriesLines(names=[_leaf_label(leaf)], colors=[color],
                                                  widths=[1.0 if seed else 2.0]), static=True)
                run["styled"].add(ent)
            self._rec.send_columns(ent, indexes=[index], columns=rr.Scalars.columns(scalars=v))

    def _log_states(self, states: dict | None, physical: dict | None, leaf: str) -> None:
        if states is None and physical is None:
            return
        base = states if states is not None else {"x": next(iter(physical.values())), "y": np.empty((0, 0))}
        index = self._index(base, physical)
        if physical is not None:
            key = str(self.info.get("physical_x") or next(iter(physical)))
            self._send("trajectory", [(k, np.asarray(v, float)) for k, v in physical.items()
                                      if k != key], index, leaf)
            if states is not None and leaf == "final":
                self._send("states", self._series(states), self._states_index(states, index), leaf)
        else:
            self._send("trajectory", self._series(states), index, leaf)

    # -- FileSink hooks -------------------------------------------------------------------
    def _start(self, info):
        rev, dirty = git_revision()
        key = self._prefix(self.label)
        tab = self.label if key == entity_prefix(self.label) else f"{self.label} ({key.rsplit('_', 1)[1]})"
        self._runs.append({"prefix": key, "tab": tab, "label": self.label, "groups": {},
                           "x_name": info["x_name"], "styled": set(), "history": [], "run": self.run})
        config = {**info, "run": self.run, "label": self.label, "package": "shooting",
                  "version": package_version(), "git_revision": rev, "git_dirty": dirty, "revision": revision_text(),
                  "started_utc": utc_now()}
        p = self._p
        self._rec.log(f"{p}/solver/config", rr.AnyValues(json=encoding.dumps(config)), static=True)
        shown = {k: info.get(k) for k in ("solver", "problem", "options", "model", "state_names", "x_name")}
        self._rec.log(f"{p}/metadata", rr.TextDocument(_markdown(self.label, encoding.to_jsonable(shown)),
                                                       media_type=rr.MediaType.MARKDOWN), static=True)

    def _layout(self, record, scalars) -> dict:
        """Fix the series of the batched plots at the first iterate of a run (names logged once)."""
        run = self._runs[-1]
        if run.get("series") is None:
            blocks = [str(b) for b in (record.get("residual_norms") or {})]
            numeric = [k for k, v in scalars.items() if k not in ITERATE_KEYS
                       and isinstance(v, (int, float, np.number)) and not isinstance(v, (bool, np.bool_))]
            counts = [k for k in numeric if isinstance(scalars[k], (int, np.integer))]
            reals = [k for k in numeric if k not in counts]
            first = residual_label(self.info.get("options"), "objective" in scalars)
            run["series"] = {"blocks": blocks, "reals": reals, "counts": counts, "residual": first}
            p = self._p
            conv = [first, *[LABELS.get(b, b) for b in blocks], LABELS["step_norm"]]
            self._rec.log(f"{p}/convergence", rr.SeriesLines(
                names=[f"log10 {n}" for n in conv], colors=PALETTE[:len(conv)]), static=True)
            if reals:
                self._rec.log(f"{p}/iterate", rr.SeriesLines(
                    names=[LABELS.get(k, k) for k in reals], colors=PALETTE[:len(reals)]), static=True)
            if counts:
                self._rec.log(f"{p}/counts", rr.SeriesLines(
                    names=[LABELS.get(k, k) for k in counts], colors=PALETTE[:len(counts)]), static=True)
        return run["series"]

    def _iterate(self, record):
        scalars, states = split_record(record)
        rec, p, run = self._rec, self._p, self._runs[-1]
        lay = self._layout(record, scalars)
        norms = record.get("residual_norms") or {}
        rec.set_time("iteration", sequence=int(record["iteration"]))
        rec.log(f"{p}/convergence", rr.Scalars(  # with the exact record, in one call
            [_log10(v) for v in (record["residual_norm"], *[norms.get(b) for b in lay["blocks"]],
                                 record.get("step_norm"))]),
                rr.AnyValues(json=encoding.dumps({**scalars, "run": self.run})))
        if lay["reals"]:
            rec.log(f"{p}/iterate", rr.Scalars([_float(scalars.get(k)) for k in lay["reals"]]))
        if lay["counts"]:
            rec.log(f"{p}/counts", rr.Scalars([_float(scalars.get(k)) for k in lay["counts"]]))
        run["history"].append(_log10(record["residual_norm"]))
        traj = states.get("trajectory") or states.get("nodes")
        phys = states.get(PHYSICAL_KEY)
        if self.n_iterates == 0:
            self._log_states(traj, phys, "seed")
        if self.iterate_trajectories:
            self._log_states(traj, phys, f"iter_{int(record['iteration']):04d}")
        if time.monotonic() - self._flushed >= self.flush_interval_s:
            self._flush()

    def _log(self, level, text):
        if not self._runs:
            self._runs.append({"prefix": "solve", "label": "solve", "groups": {},
                               "x_name": "x", "styled": set(), "history": [], "run": 0})
        self._rec.log(f"{self._p}/log", rr.TextLog(text, level=_LEVELS.get(level.lower(), level.upper())))

    def _finish(self, final):
        scalars, states = split_record(final)
        p, run = self._p, self._runs[-1]
        self._rec.log(f"{p}/solver/final",
                      rr.AnyValues(json=encoding.dumps({**scalars, **states, "run": self.run})), static=True)
        if "trajectory" in states or PHYSICAL_KEY in states:
            self._log_states(states.get("trajectory"), states.get(PHYSICAL_KEY), "final")
        if run["history"]:
            vals = np.nan_to_num(np.asarray(run["history"], float), nan=0.0)
            self._rec.log(f"{p}/convergence_bars", rr.BarChart(vals, color=PALETTE[0]), static=True)
        if time.monotonic() - self._flushed >= self.flush_interval_s:
            self._flush()

    def _flush(self) -> None:
        self._rec.flush(timeout_sec=0.0)
        self._flushed = time.monotonic()

    def _close(self):
        try:
            if self._runs:  # one blueprint per file, once every series is known
                self._rec.send_blueprint(layout_blueprint(self._runs))
            self._rec.flush()
        finally:
            self._rec.disconnect()


def _leaf_label(leaf: str) -> str:
    if leaf == "final":
        return "final"
    if leaf == "seed":
        return "seed (iteration 0)"
    return leaf.replace("iter_", "iteration ")


def _markdown(title: str, data) -> str:
    return f"# {title}\n\n```json\n{json.dumps(data, indent=2, default=str)}\n```\n"
