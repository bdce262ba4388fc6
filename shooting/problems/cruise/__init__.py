"""The exact minimum-fuel cruise TPBVPs (periodic P1-P4, damped P5) and their solution by multiple shooting.

Derivation: docs/cruise_tpbvp.md.  Modules, in the order a solve uses them:

=============  ===============================================================================
cases          the case table (:data:`CASES`), default phases, the paper's references
ocp            the optimal-control problem and its necessary conditions (:class:`CruiseOCP`)
seed           seeds from the parameterized trajectories: profile flown, costates fitted
conditions     boundary conditions (periodic, damped) and the checks of a solution
shoot          the engine call and the node grids handed between solves
relaxed        arc-structure discovery by the relaxed (entropy-regularized) throttle
glide          the damped problem's zero-fuel glide
continuation   continuation in the mean Mach number and in r_f; the second-order check in r_f
routes         one function per route (seed, relaxed, from another case, glide), :data:`ROUTES`
assess         a converged extremal integrated independently, checked, its status
compare        comparison with the parameterized optimum; re-solve under the 1976 standard
result         :class:`CruiseResult` and its status vocabulary :class:`CruiseStatus`
solve          :func:`solve_case`, :func:`solve_free_range`, :func:`polish`
=============  ===============================================================================
"""
from .cases import CASES, DEFAULT_PHASE, SEED_KEYS, CruiseCase
from .compare import compare_with_parameterized
from .conditions import PHASES, damped_bc, integrate_solution, necessary_conditions, periodic_bc
from .continuation import continuation_free_range, r_f_second_order, range_transversality
from .ocp import CruiseOCP, Scales
from .relaxed import ARC_NAMES, RelaxedCruise, discover_arcs, probe_structure
from .result import MESSAGES, CruiseResult, CruiseStatus
from .routes import ROUTES, SolveOptions
from .seed import SeedTrajectory, prepare_seed
from .solve import polish, solve_case, solve_free_range

__all__ = ["CASES", "ROUTES", "PHASES", "DEFAULT_PHASE", "SEED_KEYS", "ARC_NAMES", "MESSAGES", "CruiseCase",
           "CruiseOCP", "Scales", "CruiseResult", "CruiseStatus", "SolveOptions", "SeedTrajectory", "RelaxedCruise",
           "solve_case", "solve_free_range", "polish", "prepare_seed", "periodic_bc", "damped_bc",
           "integrate_solution", "necessary_conditions", "discover_arcs", "probe_structure",
           "continuation_free_range", "range_transversality", "r_f_second_order", "compare_with_parameterized"]
