"""The generic multiple-shooting engine.

``solve_bvp(fun, bc, x, y, p=None, ...)`` has the calling conventions of
:func:`scipy.integrate.solve_bvp`; the nodes ``x`` are the shooting nodes.
All segments and their sensitivities are integrated together by a lockstep
DOP853 in normalized time; the Newton system uses the variational equations.
See ``docs/engine.md``.

Public API
----------
solve_bvp        multiple-shooting TPBVP solver (multi-arc problems via ``switches``)
BVPResult        its result (an ``OptimizeResult``)
solve_periodic   periodic orbits of autonomous systems (period unknown, phase condition)
time_scaled      free interval length: scale ``[t0, t0 + T]`` to ``[0, 1]``, ``T`` a parameter
phase_condition  the phase conditions of ``solve_periodic``
monodromy        the monodromy matrix of a periodic orbit; floquet_multipliers its eigenvalues
continuation     natural-parameter continuation with step halving (also for smoothing parameters)
Status           the status vocabulary of a result (an ``IntEnum``: scipy's 0-3, then ours)
MESSAGES         status -> (name, message) table; STATUS_NAMES status -> name
ROOT_METHODS     the ``scipy.optimize.root`` methods ``solve_bvp`` accepts besides ``"newton"``
Telemetry        the sinks and metadata of a solve (sink protocol: ``shooting.engine.sinks``)
"""
from ._result import MESSAGES, STATUS_NAMES, BVPResult, Status
from .continuation import ContinuationResult, continuation
from .periodic import floquet_multipliers, monodromy, phase_condition, solve_periodic, time_scaled
from .sinks import NullSink, Sink, Tee, Telemetry, as_sink
from .solver import ROOT_METHODS, solve_bvp

__all__ = ["solve_bvp", "BVPResult", "Status", "MESSAGES", "STATUS_NAMES", "ROOT_METHODS", "solve_periodic",
           "time_scaled", "phase_condition", "monodromy", "floquet_multipliers", "continuation", "ContinuationResult",
           "Telemetry", "Sink", "NullSink", "Tee", "as_sink"]
