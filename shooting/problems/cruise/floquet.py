"""Floquet multipliers of a converged periodic cruise: is the optimal cycle open-loop stable?

Two monodromy matrices over one period (:func:`shooting.engine.periodic.monodromy`, tau from 0
to 1; multipliers do not depend on the time scaling):

* ``state``: the physical states x~ = (h, V, gamma[, m]) alone, flown with the optimal control
  law alpha*(x, lam(tau)) with the costates lam(tau) of the converged solution held as a function
  of tau and the throttle schedule of the converged arcs (switching points fixed).  This is the
  vehicle flying the optimal cycle's guidance law without re-optimizing: a multiplier outside the
  unit circle is a perturbation that grows from one cycle to the next (open-loop unstable), one
  inside decays.  The system is periodically forced (lam(tau), the schedule), so no multiplier is
  exactly 1; the phugoid (energy exchange) pair is the one to watch.
* ``canonical``: the full canonical system (x~, lam~) with the same throttle schedule.  It is
  Hamiltonian, so its multipliers come in pairs mu, 1/mu (symplectic): they say only whether the
  extremal is hyperbolic, not whether the flight is stable; given for completeness.

Why the state one answers the question: stability is what happens to the flown trajectory when it
is disturbed; the costates are not flown, they define the law.
"""
from __future__ import annotations

import numpy as np

from ...engine.periodic import floquet_multipliers, monodromy
from .ocp import CruiseOCP, arc_nodes

__all__ = ["cruise_floquet", "FLOQUET_RTOL"]

#: integrator tolerance of the monodromy (central-difference variational equations)
FLOQUET_RTOL = 1e-9


def _arc_of(ocp: CruiseOCP, p, t):
    """Arc index (m,) of each tau ``t`` (m,) (a node at a switching point starts the next arc)."""
    return np.searchsorted(ocp.switches(p), np.asarray(t, float), side="right")


def _state_fun(ocp: CruiseOCP, sol, p):
    """dx~/dtau (nx, m) at x~ (nx, m): alpha* from the law with lam(tau) of the solution ``sol``."""
    nx = ocp.nx

    def fun(t, x):
        t = np.atleast_1d(t)
        Y = np.asarray(sol(t), float).copy()
        Y[:nx] = x
        s = ocp.arc_throttle(_arc_of(ocp, p, t))
        return ocp.rhs(Y, s, p)[:nx]

    return fun


def _canonical_fun(ocp: CruiseOCP, sol, p):
    """d(x~, lam~)/dtau (2 nx, m), the accumulators taken from the solution (they do not feed back)."""
    n2 = 2 * ocp.nx

    def fun(t, z):
        t = np.atleast_1d(t)
        Y = np.asarray(sol(t), float).copy()
        Y[:n2] = z
        return ocp.rhs(Y, ocp.arc_throttle(_arc_of(ocp, p, t)), p)[:n2]

    return fun


def _summary(mu) -> dict:
    mu = np.asarray(mu, complex)
    return dict(multipliers=[[float(z.real), float(z.imag)] for z in mu], moduli=[float(abs(z)) for z in mu],
                max_modulus=float(np.max(np.abs(mu))))


def cruise_floquet(ocp: CruiseOCP, res, per_arc: int = 12, rtol: float = FLOQUET_RTOL) -> dict:
    """Floquet multipliers of the converged periodic solution ``res`` (engine result) of ``ocp``.

    Returns a JSON-able dict: ``state`` and ``canonical`` (``multipliers`` as [re, im] pairs,
    largest modulus first, ``moduli``, ``max_modulus``), ``open_loop_stable`` (every state
    multiplier inside the unit circle, to 1e-6), ``which`` and ``meaning`` (text), or
    ``success`` False with a ``message``.
    """
    p = np.asarray(res.p, float)
    x = arc_nodes(ocp.switches(p), per_arc)
    x = np.unique(np.concatenate([x, ocp.switches(p)]))
    Y = np.asarray(res.sol(x), float)
    nx = ocp.nx
    try:
        Ms = monodromy(_state_fun(ocp, res.sol, p), x, Y[:nx], rtol=rtol)
        Mc = monodromy(_canonical_fun(ocp, res.sol, p), x, Y[:2 * nx], rtol=rtol)
    except RuntimeError as exc:
        return dict(success=False, message=f"monodromy not computed: {exc}. Try: a looser rtol or more nodes.")
    st, ca = _summary(floquet_multipliers(Ms)), _summary(floquet_multipliers(Mc))
    stable = bool(st["max_modulus"] < 1.0 - 1e-6)
    names = ", ".join(["h", "V", "gamma", "m"][:nx])
    meaning = (f"state multipliers ({names}; alpha*(x, lam(tau)) with lam(tau) and the throttle schedule of the "
               f"solution held): largest modulus {st['max_modulus']:.4g}: "
               + ("every perturbation decays from cycle to cycle (open-loop stable)" if stable else
                  "a perturbation grows from cycle to cycle (open-loop UNSTABLE: the cycle needs feedback)")
               + "; canonical system (x, lam): pairs mu, 1/mu (symplectic), largest modulus "
               f"{ca['max_modulus']:.4g}")
    return dict(success=True, which="state (physical states, costates held along the solution)", state=st,
                canonical=ca, open_loop_stable=stable, meaning=meaning, rtol=rtol)
