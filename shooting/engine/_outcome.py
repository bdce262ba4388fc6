"""How a solve of the shooting system ends: the :class:`Outcome`, the convergence test
and the status of a failed evaluation (shared by the Newton iteration, the
``scipy.optimize.root`` adapter and the fallback)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._result import Status

__all__ = ["Outcome", "is_converged", "failure_status"]


@dataclass
class Outcome:
    """How a solve ended: its :class:`Status`, a detail for the message, the last iterate.

    ``z`` (N,) unknowns on the shooting system ``sh`` (whose nodes may have been
    refined), ``ev`` their evaluation, ``niter`` the iterations.
    """

    status: Status
    detail: str
    z: np.ndarray
    ev: object
    sh: object
    niter: int


def is_converged(sh, ev, tol, bc_tol):
    """Scaled continuity defects ``|c_i| / (1 + |y_{i+1}|) <= tol`` and ``|g| <= bc_tol``.

    The Newton iteration requires in addition a scaled Newton correction below ``tol``.
    """
    if not ev.ok:
        return False
    Y, _ = sh.unpack(ev.z)
    scaled = np.abs(ev.cont) / (1.0 + np.abs(Y[:, 1:].T))
    c = scaled.max() if scaled.size else 0.0
    b = np.abs(ev.bcres).max() if ev.bcres.size else 0.0
    return c <= tol and b <= bc_tol


def failure_status(ev):
    """:class:`Status` and detail of a failed evaluation."""
    seg = "" if ev.failed_segment is None else f"segment {ev.failed_segment}"
    if ev.failure == "exception":
        return Status.EXCEPTION, str(ev.exception)
    if ev.failure == "nonfinite":
        return Status.NONFINITE, seg or "boundary conditions or Jacobian"
    kind = {"underflow": "step size underflow", "max_steps": "too many steps",
            "growth": "transition matrix growth beyond max_growth**2 in the first pass"}.get(ev.failure, ev.failure)
    return Status.INTEGRATION_FAILED, f"{kind} in {seg}" if seg else kind
