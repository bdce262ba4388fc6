"""The paper's five cases (Table 3) as model configurations and flags.

P1: constant speed of sound and mass, r_f fixed.  P2: a(h), constant mass.  P3: mass varies.
P4: r_f free.  P5: exponentially damped profile (Eq. 42), K.E./P.E.(r_f) = K.E./P.E.(0).
"""
from __future__ import annotations

from dataclasses import dataclass

from ..errors import InputError
from ..models.config import DEFAULT, ModelConfig

__all__ = ["CaseSpec", "CASES", "case_spec", "case_config"]


@dataclass(frozen=True)
class CaseSpec:
    """Conditions of one parameterization (Table 3)."""

    name: str
    constant_speed_of_sound: bool
    mass_varying: bool
    free_range: bool
    damped: bool
    description: str


CASES = {
    "P1": CaseSpec("P1", True, False, False, False,
                   "speed of sound constant, mass constant, final range fixed; x(0) = x(r_f)"),
    "P2": CaseSpec("P2", False, False, False, False, "mass constant, final range fixed; x(0) = x(r_f)"),
    "P3": CaseSpec("P3", False, True, False, False, "final range fixed; x(0) = x(r_f)"),
    "P4": CaseSpec("P4", False, True, True, False, "final range free; x(0) = x(r_f)"),
    "P5": CaseSpec("P5", False, True, True, True,
                   "exponentially damped (Eq. 42); K.E./P.E.(r_f) = K.E./P.E.(0); x(0) != x(r_f)"),
}


def case_spec(name: str) -> CaseSpec:
    """The :class:`CaseSpec` of ``"P1"`` ... ``"P5"`` (InputError otherwise)."""
    try:
        return CASES[name.upper()]
    except (KeyError, AttributeError):
        raise InputError("case", f"unknown case {name!r}", "P1 | P2 | P3 | P4 | P5") from None


def case_config(name: str, base: ModelConfig = DEFAULT) -> ModelConfig:
    """``base`` with the speed-of-sound option the case needs (constant for P1, local otherwise)."""
    spec = case_spec(name)
    return base.replace(speed_of_sound="constant" if spec.constant_speed_of_sound else "local")
