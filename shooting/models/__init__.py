"""The vehicle and flight model of the paper (Eqs. 24-40) with the choices of docs/model.md.

Modules: ``atmosphere`` (U.S. Standard Atmosphere 1976), ``smooth_atmosphere`` (its C-infinity
fit for the exact TPBVP), ``config`` (:class:`ModelConfig`), ``vehicle`` (aerodynamic, scramjet,
heating and fuel-flow fits), ``dynamics`` (equations of motion in range, inverse dynamics of a
prescribed altitude profile), ``energy`` (specific energy and K.E./P.E. under the configured
gravity law), ``steady`` (trim and steady-state cruise optima).
"""
from . import atmosphere
from .config import DEFAULT, ModelConfig, VehicleConstants
from .dynamics import eom_range_M, eom_range_V, flight_point, inverse_dynamics
from .steady import optimal_altitude, optimize_envelope, steady_cruise_mass_varying, trim

__all__ = ["atmosphere", "ModelConfig", "VehicleConstants", "DEFAULT", "eom_range_M", "eom_range_V",
           "flight_point", "inverse_dynamics", "trim", "optimal_altitude", "optimize_envelope",
           "steady_cruise_mass_varying"]
