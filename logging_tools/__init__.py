"""Telemetry sinks (MCAP, rerun) and offline replay for shooting solves."""
from .base import NullSink, Sink, Tee, as_sink

__all__ = ["Sink", "NullSink", "Tee", "as_sink"]
