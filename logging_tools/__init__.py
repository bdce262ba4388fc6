"""Telemetry sinks (MCAP, rerun) and offline replay for shooting solves.

Solvers emit the events of the sink protocol documented in :mod:`shooting.engine.sinks`
(re-exported by :mod:`logging_tools.base`); entry points open files with :func:`open_sinks`
and add ``--mcap/--rrd`` options with :func:`add_log_arguments`; :func:`load` reads either
file back.  A file that cannot be written or read raises :class:`LogFileError`
(:mod:`logging_tools.errors`).  The sink classes import ``mcap``/``rerun`` only when used.
"""
from ._signals import Terminated
from .base import NullSink, Sink, Tee, as_sink
from .errors import LogFileError, SchemaError, TelemetryError
from .session import DEFAULT_LOG_DIR, LogTee, add_log_arguments, default_log_paths, open_sinks

__all__ = [
    "Sink", "NullSink", "Tee", "as_sink",
    "open_sinks", "add_log_arguments", "default_log_paths", "DEFAULT_LOG_DIR", "LogTee", "Terminated",
    "McapSink", "RerunSink", "load", "load_mcap", "load_rrd",
    "TelemetryError", "LogFileError", "SchemaError",
]


def __getattr__(name):  # lazy: importing logging_tools does not import mcap or rerun
    if name == "McapSink":
        from .mcap_sink import McapSink

        return McapSink
    if name == "RerunSink":
        from .rerun_sink import RerunSink

        return RerunSink
    if name in ("load", "load_mcap", "load_rrd"):
        from . import replay

        return getattr(replay, name)
    raise AttributeError(f"module 'logging_tools' has no attribute {name!r}")
