"""Errors of the telemetry package: a file that cannot be written or read, a malformed record.

``logging_tools`` depends on nothing of ``shooting`` but the sink protocol
(:mod:`shooting.engine.sinks`) and the version string, so it has its own errors.  Both are
``ValueError`` subclasses with a one-line message; the ``shooting`` CLI prints a
:class:`LogFileError` as ``shooting <command>: error: <message>`` and exits with code 2,
like an input error of the solver.
"""
from __future__ import annotations

__all__ = ["TelemetryError", "LogFileError", "SchemaError"]


class TelemetryError(ValueError):
    """Base class of the errors raised by ``logging_tools``."""


class LogFileError(TelemetryError):
    """A telemetry file that cannot be created, read or recognized.

    The message is one line of the form ``"<field>: <problem> (allowed: <what is allowed>)"``,
    where ``field`` is the file path (reading) or the option that named it (``--mcap``,
    ``--rrd``: writing).

    Parameters
    ----------
    field : str
        The path of the file, or the option that named it.
    problem : str
        What is wrong, e.g. ``"not an MCAP file (bad magic)"``.
    allowed : str, optional
        What would be accepted, e.g. ``"an existing .mcap or .rrd file"``.
    """

    def __init__(self, field: str, problem: str, allowed: str | None = None):
        self.field = str(field)
        self.problem = problem
        self.allowed = allowed
        msg = f"{self.field}: {problem}"
        if allowed:
            msg += f" (allowed: {allowed})"
        super().__init__(msg)


class SchemaError(TelemetryError):
    """A JSON value does not match its schema; the message gives the JSON path."""
