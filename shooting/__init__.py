"""shooting: a multiple-shooting TPBVP solver with telemetry, and the hypersonic
periodic-cruise study it was built to reproduce.

Subpackages
-----------
shooting.models    vehicle and flight model (atmosphere, aerodynamics, scramjet, dynamics, trim)
shooting.problems  clients of the model: parameterized optima P1-P5, spring-mass-damper, cruise TPBVP
shooting.engine    the generic multiple-shooting engine, ``solve_bvp``
logging_tools      telemetry sinks (MCAP, rerun) and replay (a sibling top-level package)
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
