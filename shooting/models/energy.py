"""Specific mechanical energy and the K.E./P.E. ratio of the damped case (docs/model.md, "K.E./P.E.").

One definition for every client (parameterized optima, cruise TPBVP, damped chains, telemetry):
the potential is that of the gravity law of the equations of motion, so that with no thrust and
no drag the specific energy is conserved exactly:

* ``gravity="inverse-square"`` (default): ``pe = g0 R0 h / (R0 + h)`` (zero at sea level);
* ``gravity="constant"``: ``pe = g0 h``.

Arguments are always ``(h_m, V_m_s, cfg)``: altitude (m), speed (m/s), the model configuration.
Every function takes scalars or numpy arrays (and complex values, for complex-step derivatives).
"""
from __future__ import annotations

from .config import DEFAULT, ModelConfig

__all__ = ["kinetic_energy_J_kg", "potential_energy_J_kg", "specific_energy_J_kg", "ke_pe_ratio"]


def kinetic_energy_J_kg(V_m_s):
    """Specific kinetic energy ``V^2 / 2`` (J/kg)."""
    return 0.5 * V_m_s * V_m_s


def potential_energy_J_kg(h_m, cfg: ModelConfig = DEFAULT):
    """Specific potential energy above sea level (J/kg) of the configured gravity law."""
    if cfg.gravity == "constant":
        return cfg.g0_m_s2 * h_m
    return cfg.g0_m_s2 * cfg.R0_m * h_m / (cfg.R0_m + h_m)


def specific_energy_J_kg(h_m, V_m_s, cfg: ModelConfig = DEFAULT):
    """Specific mechanical energy ``e = V^2/2 + pe(h)`` (J/kg)."""
    return kinetic_energy_J_kg(V_m_s) + potential_energy_J_kg(h_m, cfg)


def ke_pe_ratio(h_m, V_m_s, cfg: ModelConfig = DEFAULT):
    """K.E./P.E. ``= (V^2/2) / pe(h)`` (dimensionless; the mass cancels), the damped case's
    end condition (paper, Sec. on damped trajectories)."""
    return kinetic_energy_J_kg(V_m_s) / potential_energy_J_kg(h_m, cfg)
