"""One progress display for the optimizations of the study's pipelines (a telemetry sink).

On a terminal, one self-overwriting line per optimization (iteration, objective, constraint
violation), ended by the final line; elsewhere (logs, CI) only the final line.
"""
from __future__ import annotations

__all__ = ["ProgressSink", "progress_factory", "with_sink"]


class ProgressSink:
    """Progress of one optimization on a stream (e.g. ``sys.stderr``).

    Parameters
    ----------
    stream : file-like
    label : str
        Shown at the start of every line, e.g. ``"table5 P3 optimum"``.
    unit : str
        Unit of the objective, e.g. ``" kg/m"`` (with its leading space), or ``""``.
    """

    def __init__(self, stream, label: str, unit: str = ""):
        self.stream, self.label, self.unit, self.tty = stream, label, unit, stream.isatty()

    def start(self, info):
        if self.tty:
            self._put(f"{self.label}: {len(info['problem']['free'])} variables ...", end="")

    def iterate(self, record):
        if self.tty:
            self._put(f"{self.label}: iter {record['iteration']:3d}  J = {record['objective']:.6e}{self.unit}  "
                      f"|defect| = {record['constraint_violation']:.1e}", end="")

    def log(self, level, text):
        pass

    def finish(self, final):
        self._put(f"{self.label}: {'done' if final['success'] else 'FAILED'} after {final['niter']} iterations, "
                  f"J = {final.get('objective', float('nan')):.6e}{self.unit}")

    def _put(self, text, end="\n"):
        self.stream.write(("\r\x1b[K" if self.tty else "") + text + end)
        self.stream.flush()


def progress_factory(stream, prefix: str, unit: str = ""):
    """``label -> ProgressSink`` writing to ``stream`` with labels ``"<prefix> <label>"``
    (None when ``stream`` is None: no display)."""
    if stream is None:
        return None
    return lambda label: ProgressSink(stream, f"{prefix} {label}", unit)


def with_sink(sinks, extra):
    """``sinks`` (None, one sink or a sequence) plus the sink ``extra`` (or None), as one sink list."""
    if extra is None:
        return sinks
    if sinks is None:
        return extra
    return [*(sinks if isinstance(sinks, (list, tuple)) else [sinks]), extra]

