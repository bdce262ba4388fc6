"""The generic multiple-shooting engine.

``solve_bvp(fun, bc, x, y, p=None, ...)`` has the calling conventions of
:func:`scipy.integrate.solve_bvp`; the nodes ``x`` are the shooting nodes.
All segments and their sensitivities are integrated together by a lockstep
DOP853 in normalized time; the Newton system uses the variational equations.

Public API
----------
solve_bvp       multiple-shooting TPBVP solver (multi-arc problems via ``switches``)
BVPResult       its result (an ``OptimizeResult``)
MESSAGES        status -> (name, message) table
"""
from ._result import MESSAGES, STATUS_NAMES, BVPResult
from .solver import ROOT_METHODS, solve_bvp

__all__ = ["solve_bvp", "BVPResult", "MESSAGES", "STATUS_NAMES", "ROOT_METHODS"]
