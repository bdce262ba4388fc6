"""shooting: a multiple-shooting TPBVP solver with telemetry, and the hypersonic
periodic-cruise study it was built to reproduce.

Subpackages, in import order (each imports only those below it)
---------------------------------------------------------------
shooting.commands  the CLI ``shooting ...``: argument parsing and printing
shooting.study     the pipelines: the paper's tables, the exact stage, ``reproduce``
shooting.problems  the problems: cruise TPBVP, parameterized optima P1-P5, spring-mass-damper
shooting.engine    the generic multiple-shooting engine, ``solve_bvp``
shooting.models    vehicle and flight model (atmosphere, aerodynamics, scramjet, dynamics, trim)
logging_tools      telemetry sinks (MCAP, rerun) and replay, implementing the sink protocol of
                   ``shooting.engine.sinks`` (a sibling top-level package)
"""
from __future__ import annotations

__version__ = "0.1.0"

__all__ = ["__version__", "solve_bvp", "ModelConfig"]


def __getattr__(name):  # lazy, so that importing the package stays cheap
    if name == "solve_bvp":
        from .engine import solve_bvp

        return solve_bvp
    if name == "ModelConfig":
        from .models.config import ModelConfig

        return ModelConfig
    raise AttributeError(f"module 'shooting' has no attribute {name!r}")
