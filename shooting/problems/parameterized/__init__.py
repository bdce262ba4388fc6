"""Parameterized (suboptimal) periodic cruise, P1-P5 (the paper's Tables 3-5).

The flow, one way (each module imports only those above it):

==============  ============================================================================
params          the parameter sets (h_a, h_b, h_c, r_f, M0, r_u, r_d, eta), Table 5's columns
rhs             inverse dynamics and the two states along a prescribed profile (Eqs. 24-27)
sweeps          fixed-point sweeps over a batch and the discrete solution they give
chebyshev       the fast discretization (Chebyshev-Gauss-Lobatto collocation, Picard)
rk4             the reference discretization (the paper's RK4 at 150 m, solved by sweeps)
evaluation      :func:`evaluate_batch`, :func:`trajectory`, :class:`EvalStatus`
envelope        the flight envelope of the optimizations
problem         the optimization in scaled variables, batched finite differences
optimality      the KKT residual, the kink test, :func:`check_optimum`
polish          Newton on the KKT system of the active set
repairs         :func:`repair`: close the constraint of a published set by one variable
optimizer       :func:`optimize` (SLSQP in chunks + polish), :class:`ParamOptStatus`
tables          :func:`case_rows`: the rows of Table 5 with savings against steady references
seeds           :func:`parameterized_optimum` (cached optima, seeds of the exact TPBVP)
figures         the paper's Figs. 4-12
==============  ============================================================================
"""
from .chebyshev import FAST_OPTIONS
from .envelope import DEFAULT_ENVELOPE, ENVELOPE_LIMITS, envelope_for, format_envelope
from .evaluation import MESSAGES as EVAL_MESSAGES
from .evaluation import BatchEvaluation, EvalStatus, Trajectory, evaluate_batch, trajectory
from .optimality import check_optimum, kink_test, kkt
from .optimizer import MESSAGES as OPT_MESSAGES
from .optimizer import ParamOptResult, ParamOptStatus, optimize
from .params import FREE, NAMES, STATE_NAMES, as_params, params_dict, published_params
from .repairs import REPAIR_VARIABLE, repair
from .rk4 import DEFAULT_STEP_M, rk4_sequential
from .seeds import MODES, SEEDS_PATH, load_seeds, parameterized_optimum, write_seeds
from ..profiles import harmonic_profile, layer_crossings
from .tables import case_rows, row_summary, steady_at_mach

__all__ = ["NAMES", "FREE", "STATE_NAMES", "FAST_OPTIONS", "DEFAULT_STEP_M", "DEFAULT_ENVELOPE",
           "ENVELOPE_LIMITS", "REPAIR_VARIABLE", "MODES", "SEEDS_PATH",
           "BatchEvaluation", "Trajectory", "ParamOptResult", "EvalStatus", "EVAL_MESSAGES",
           "ParamOptStatus", "OPT_MESSAGES", "as_params", "params_dict", "published_params",
           "evaluate_batch", "trajectory", "rk4_sequential", "repair", "optimize", "kkt", "kink_test",
           "check_optimum", "envelope_for", "format_envelope", "steady_at_mach", "row_summary",
           "case_rows", "parameterized_optimum", "load_seeds", "write_seeds", "harmonic_profile",
           "layer_crossings"]
