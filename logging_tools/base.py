"""The telemetry observer protocol, re-exported from the engine.

The protocol (:class:`Sink`, the do-nothing :class:`NullSink`, :class:`Tee` and
:func:`as_sink`) lives in :mod:`shooting.engine.sinks` so that the engine depends on
nothing outside itself; this package implements it (MCAP, rerun).  See that module
for the event payloads.
"""
from shooting.engine.sinks import NullSink, Sink, Tee, as_sink

__all__ = ["Sink", "NullSink", "Tee", "as_sink"]
