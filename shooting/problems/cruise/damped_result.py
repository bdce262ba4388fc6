"""The result of a damped solve (one period with a prescribed drawdown, or a K-period chain).

:class:`DampedStatus` names the outcomes; :data:`DAMPED_MESSAGES` says what happened and what to
try; :class:`DampedResult` is an ``OptimizeResult`` whose :meth:`~DampedResult.summary` gives the
keys of ``shooting solve --case damped-P5 --drawdown PHI --periods K --json``.
"""
from __future__ import annotations

from enum import IntEnum

import numpy as np
from scipy.optimize import OptimizeResult

__all__ = ["DampedStatus", "DAMPED_MESSAGES", "DampedResult", "DAMPED_SUMMARY_KEYS"]


class DampedStatus(IntEnum):
    """Outcome of a damped solve (``DampedResult.status``)."""

    OPTIMAL = 0  #: converged, every necessary condition checked holds
    WRONG_ARC_STRUCTURE = 1  #: converged, but the switching function has the wrong sign on an arc
    NOT_CONVERGED = 2  #: the multiple-shooting solve (or the continuation toward it) failed
    CHECK_FAILED = 3  #: converged, but a boundary-condition residual or necessary condition failed
    GLIDE = 4  #: an engine-off glide meets the end conditions: J = 0 is the global minimum
    NEGATIVE_ARC = 5  #: converged, but an arc has a negative length: not a flyable trajectory


DAMPED_MESSAGES = {
    DampedStatus.OPTIMAL:
        "Converged to an extremal that satisfies the necessary conditions checked (dH/dalpha = 0, switching-"
        "function signs, H constant on every period) and every boundary and cycle-boundary condition to 1e-9.",
    DampedStatus.WRONG_ARC_STRUCTURE:
        "Converged to an extremal of the WRONG arc structure: the switching function has the wrong sign on "
        "part of an arc ({detail}), so this is not an optimum; its J is that of a feasible point, an upper "
        "bound of the minimum. Try: another arc structure per period (throttle arcs), or a drawdown nearer "
        "a converged neighbour.",
    DampedStatus.NOT_CONVERGED:
        "The multiple-shooting solve did not converge ({detail}). Try: smaller drawdown steps, fewer "
        "periods, or a restart state from a neighbouring drawdown.",
    DampedStatus.CHECK_FAILED:
        "Converged, but a check failed ({detail}). Try: a tighter engine tolerance or more nodes.",
    DampedStatus.GLIDE:
        "An engine-off glide meets the end conditions, so the minimum fuel is zero (fuel >= 0); the glide "
        "spends the drawn energy instead: compare the energy-corrected J.",
    DampedStatus.NEGATIVE_ARC:
        "Converged to a root of the necessary conditions with a NEGATIVE arc length ({detail}): the range runs "
        "backwards on that arc, so this is not a trajectory at all and its J bounds nothing. Try: fewer arcs "
        "(the negative one merged into its neighbours, as the restructuring does), or a guess nearer a "
        "converged neighbour.",
}

#: the keys of :meth:`DampedResult.summary`, in order
DAMPED_SUMMARY_KEYS = ("case", "status", "success", "message", "drawdown", "periods", "gamma_end", "period_lengths",
                       "range_m", "J_kg_m", "fuel_kg", "energy_corrected_J_kg_m", "J_ss_kg_m", "steady",
                       "savings_pct", "energy_corrected_savings_pct", "mean_mach", "energy", "cycles",
                       "baselines", "checks", "bc_residual_max", "cycle_ratio_residuals", "lengths_m", "mu",
                       "throttle_arcs", "iterations", "solve_time_s", "route", "family", "coupling", "histories_max",
                       "model", "paper")


class DampedResult(OptimizeResult):
    """Result of a damped solve (an ``OptimizeResult``; SI units, J in kg of fuel per metre).

    Attributes
    ----------
    status : DampedStatus
    success : bool
        ``status`` is OPTIMAL or GLIDE.
    drawdown : float or None
        phi: e(0) - e(r_end) as a fraction of what the engine-off glide of the P5 period loses.
    periods : int
    J_kg_m, fuel_kg, energy_corrected_J_kg_m : float
        Fuel per range, fuel, and the fuel per range corrected by the worth of the energy drawn.
    cycles : list of dict
        One per period: ``r_start_m, r_end_m, fuel_kg, specific_energy_start_J_kg,
        specific_energy_end_J_kg, ke_pe_start, ke_pe_end`` (and ``burn_m``).
    baselines : dict
        ``glide_then_steady`` and ``unconstrained``, each with ``fuel_kg`` and ``status``.
    savings_pct : dict
        1 - fuel / fuel_baseline (%) against each baseline and against steady cruise at the same
        range-mean Mach (``steady``), and ``glide_then_steady_with_glide`` (against the
        variant with a real glide first, None without one).
    coupling : dict
        K > 1: the continuation from K copies of one period (``success``, ``message``,
        ``solves``, ``dropped``: the arcs merged away on the way, one (u, before, after) each).
    histories : dict
        Arrays along the solution (not in the summary).
    """

    def summary(self) -> dict:
        """The JSON-able summary (:data:`DAMPED_SUMMARY_KEYS`)."""
        out = {k: self[k] for k in DAMPED_SUMMARY_KEYS if k in self}
        if "status" in out:
            out["status"] = int(out["status"])
        if "restart" in self:
            out["restart"] = {k: np.asarray(v).tolist() for k, v in self["restart"].items()}
        return out
