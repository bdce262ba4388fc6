"""MCAP telemetry sink: JSON-schema channels, zstd chunks, flushed every iterate.

File layout (``mcap>=1.6``, profile ``""``, message encoding ``json``)::

    Header
    Metadata "package"        version, git revision, platform (logging_tools.provenance)
    Metadata "solver"/"problem"/"model"/"options"   one set per run, key "run"
    Chunk (zstd)              Schema + Channel records, /solver/config
    Chunk (zstd) ...          one per iterate: /solver/iterate, /solver/trajectory, /log,
                              /plot/convergence, /plot/trajectory
    Metadata "result"         per run: status, success, message, niter
    Chunk (zstd)              /solver/final, /plot/final
    DataEnd, summary, Footer  written by close()

Topics and schemas: :mod:`logging_tools.schemas`; the ``/plot/*`` channels carry plain JSON
numbers for Foxglove's Plot panel (:mod:`logging_tools.plain`).  Arrays are base64 of their
little-endian bytes (:mod:`logging_tools.encoding`), exact to the bit.

Each iterate ends with ``Writer.flush()``, which closes the chunk in progress
and writes it to the file, so a killed process loses at most the iterate in
flight; :func:`logging_tools.replay.load_mcap` reads such a file up to its last
complete chunk.  The file is finished (summary and footer) by :meth:`close`,
called by ``finish`` (``close_on_finish=True``), by :func:`logging_tools.open_sinks`
on every path, or at interpreter exit.
"""
from __future__ import annotations

from typing import Any, Mapping

from mcap.writer import CompressionType, Writer

import json

from . import encoding, plain
from ._filesink import FileSink, split_record
from .labels import PHYSICAL_KEY
from .provenance import git_revision, package_version, provenance, revision_text, utc_now
from .schemas import LOG_LEVELS, TOPICS, schema_bytes

__all__ = ["McapSink"]

_COMPRESSION = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "none": CompressionType.NONE}


def _meta_strings(run: int, d: Mapping[str, Any] | None) -> dict[str, str]:
    """Flatten a dict to the ``str -> str`` map of an MCAP Metadata record."""
    out = {"run": str(run)}
    for k, v in (d or {}).items():
        out[str(k)] = v if isinstance(v, str) else encoding.dumps(v)
    return out


class McapSink(FileSink):
    """Write one or more solves to an MCAP file.

    Parameters
    ----------
    path : str or path-like
        Output file (overwritten).
    name : str
        Name of the writing process (``foxglove.Log.name``, rerun application id).
    close_on_finish : bool
        Finish the file when the solver calls ``finish`` (one solve per file).
        False keeps it open for further solves until :meth:`close`.
    iterate_trajectories : bool
        Write ``/solver/trajectory`` (node and dense states) for every iterate
        that carries them; False writes states only in ``/solver/final``.
    compression : {"zstd", "lz4", "none"}
        Chunk compression.
    """

    format = "mcap"

    def __init__(self, path, *, name: str = "solve", close_on_finish: bool = True,
                 iterate_trajectories: bool = True, compression: str = "zstd"):
        if compression not in _COMPRESSION:
            raise ValueError(f"compression must be one of {sorted(_COMPRESSION)}, got {compression!r}")
        super().__init__(path, name=name, close_on_finish=close_on_finish)
        self.iterate_trajectories = bool(iterate_trajectories)
        self._file = open(self.path, "wb")
        self._writer = Writer(self._file, compression=_COMPRESSION[compression], enable_data_crcs=True)
        package = provenance()
        self._writer.start(library=f"shooting {package['version']}, mcap-python {package.get('mcap', '?')}")
        self._writer.add_metadata("package", package)
        self._channels: dict[str, int] = {}
        self._seq: dict[str, int] = {}
        for topic, schema_name in TOPICS.items():
            sid = self._writer.register_schema(schema_name, "jsonschema", schema_bytes(schema_name))
            self._channels[topic] = self._writer.register_channel(topic, "json", sid)
            self._seq[topic] = 0

    def _write(self, topic: str, payload: Mapping[str, Any], t: int | None = None) -> None:
        t = self._now_ns() if t is None else t
        self._writer.add_message(self._channels[topic], log_time=t, publish_time=t,
                                 data=encoding.dumps(payload).encode(), sequence=self._seq[topic])
        self._seq[topic] += 1

    # -- FileSink hooks -------------------------------------------------------------------
    def _start(self, info):
        run = self.run
        rev, dirty = git_revision()
        self._writer.add_metadata("solver", _meta_strings(run, {
            "solver": info["solver"], "label": self.label, "state_names": info["state_names"],
            "x_name": info["x_name"]}))
        for key in ("problem", "model", "options"):
            self._writer.add_metadata(key, _meta_strings(run, info.get(key)))
        self._write("/solver/config", {
            **{k: v for k, v in info.items() if k not in ("run",)},
            "run": run, "label": self.label, "package": "shooting", "version": package_version(),
            "git_revision": rev, "git_dirty": dirty, "revision": revision_text(), "started_utc": utc_now(),
        })
        self._writer.flush()

    def _plot_states(self, topic, states, iteration=None):
        traj = states.get("trajectory") or states.get("nodes")
        payload = plain.trajectory_payload(self.run, self.label, traj, states.get(PHYSICAL_KEY),
                                           list(self.info["state_names"]), str(self.info["x_name"]), iteration)
        if payload is not None:
            self._write_plain(topic, payload)

    def _write_plain(self, topic, payload):
        t = self._now_ns()
        self._writer.add_message(self._channels[topic], log_time=t, publish_time=t, sequence=self._seq[topic],
                                 data=json.dumps(payload, separators=(",", ":"), allow_nan=False).encode())
        self._seq[topic] += 1

    def _iterate(self, record):
        scalars, states = split_record(record)
        self._write("/solver/iterate", {**scalars, "run": self.run})
        self._write_plain("/plot/convergence", plain.convergence_payload(self.run, self.label, record))
        if states and self.iterate_trajectories:
            self._write("/solver/trajectory", {**states, "run": self.run,
                                               "iteration": record["iteration"]})
            self._plot_states("/plot/trajectory", states, record["iteration"])
        self._writer.flush()

    def _log(self, level, text):
        t = self._now_ns()
        payload = {"timestamp": {"sec": t // 1_000_000_000, "nsec": t % 1_000_000_000},
                   "level": LOG_LEVELS.get(level.lower(), 0), "message": text,
                   "name": f"{self.name}/run{max(self.run, 0)}", "file": "", "line": 0}
        self._write("/log", payload, t)
        if payload["level"] >= LOG_LEVELS["warning"]:
            self._writer.flush()

    def _finish(self, final):
        scalars, states = split_record(final)
        self._writer.add_metadata("result", _meta_strings(self.run, {
            k: scalars[k] for k in ("status", "success", "message", "niter")}))
        self._write("/solver/final", {**scalars, **states, "run": self.run})
        self._plot_states("/plot/final", {k: v for k, v in states.items() if k != "nodes"} or states)
        self._writer.flush()

    def _close(self):
        try:
            self._writer.finish()
        finally:
            self._file.close()
