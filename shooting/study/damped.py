"""The damped-cruise pipelines: the energy-drawdown family and multi-period K.E./P.E.-matched chains."""
from __future__ import annotations

from ..errors import InputError

__all__ = ["solve_damped_from_args"]


def solve_damped_from_args(args, cfg, sinks=None, log=None):
    """``shooting solve --case damped-P5 --drawdown PHI --periods K [--range-km R]``."""
    raise InputError("--drawdown/--periods", "the damped family is not available in this build", "omit the flags")
