"""Test and benchmark problems with exact or well-known solutions.

Each function returns a :class:`Problem`: the right-hand side, boundary
conditions and their analytic Jacobians in scipy's conventions, an initial
guess and the exact answer where there is one.  Used by ``tests/engine`` and
``runs/bench_engine.py``.
"""
from __future__ import annotations

import functools
from dataclasses import dataclass, field

import numpy as np

__all__ = ["Problem", "linear_sin", "sturm_liouville", "bratu", "nonlinear_bc", "van_der_pol",
           "kepler", "kepler_ellipse", "VDP_PERIOD_MU1"]

#: Van der Pol limit-cycle period at mu = 1
VDP_PERIOD_MU1 = 6.6632868593231301896996820305


@dataclass
class Problem:
    name: str
    fun: object
    bc: object
    x: np.ndarray
    y: np.ndarray
    p: np.ndarray | None = None
    fun_jac: object = None
    bc_jac: object = None
    exact: object = None  # callable x -> (n, len(x)), exact solution
    p_exact: np.ndarray | None = None
    extra: dict = field(default_factory=dict)

    def args(self, jac=True):
        """Keyword arguments for ``solve_bvp`` (with or without the analytic Jacobians)."""
        kw = dict(fun=self.fun, bc=self.bc, x=self.x, y=self.y, p=self.p)
        if jac:
            kw.update(fun_jac=self.fun_jac, bc_jac=self.bc_jac)
        return kw


def _harmonic(x, y):
    return np.vstack([y[1], -y[0]])


def _harmonic_jac(x, y):
    J = np.zeros((2, 2, x.size))
    J[0, 1] = 1.0
    J[1, 0] = -1.0
    return J


def linear_sin(m=5):
    """``y'' = -y`` on ``[0, pi/2]``, ``y(0) = 0``, ``y(pi/2) = 1``: ``y = sin x``."""
    def bc(ya, yb):
        return np.array([ya[0], yb[0] - 1.0])

    def bc_jac(ya, yb):
        return np.array([[1.0, 0.0], [0.0, 0.0]]), np.array([[0.0, 0.0], [1.0, 0.0]])

    x = np.linspace(0, np.pi / 2, m)
    return Problem("linear_sin", _harmonic, bc, x, np.zeros((2, m)), None, _harmonic_jac, bc_jac,
                   exact=lambda t: np.vstack([np.sin(t), np.cos(t)]))


def sturm_liouville(m=6, guess=9.0):
    """``y'' + lam y = 0``, ``y(0) = y(1) = 0``, ``y'(0) = pi``: ``lam = pi^2``, ``y = sin(pi x)``."""
    def fun(x, y, p):
        return np.vstack([y[1], -p[0] * y[0]])

    def fun_jac(x, y, p):
        J = np.zeros((2, 2, x.size))
        J[0, 1] = 1.0
        J[1, 0] = -p[0]
        Jp = np.zeros((2, 1, x.size))
        Jp[1, 0] = -y[0]
        return J, Jp

    def bc(ya, yb, p):
        return np.array([ya[0], yb[0], ya[1] - np.pi])

    def bc_jac(ya, yb, p):
        return (np.array([[1.0, 0], [0, 0], [0, 1.0]]), np.array([[0, 0], [1.0, 0], [0, 0]]),
                np.zeros((3, 1)))

    x = np.linspace(0, 1, m)
    y = np.vstack([np.sin(np.pi * x) * 1.2, np.pi * np.cos(np.pi * x)])
    return Problem("sturm_liouville", fun, bc, x, y, np.array([guess]), fun_jac, bc_jac,
                   exact=lambda t: np.vstack([np.sin(np.pi * t), np.pi * np.cos(np.pi * t)]),
                   p_exact=np.array([np.pi ** 2]))


def bratu(lam=1.0, m=5):
    """Bratu ``y'' + lam e^y = 0``, ``y(0) = y(1) = 0`` (lower branch).

    Exact ``y = -2 ln(cosh((x - 1/2) th / 2) / cosh(th / 4))`` with ``th = sqrt(2 lam) cosh(th / 4)``.
    """
    from scipy.optimize import brentq

    th = brentq(lambda t: t - np.sqrt(2 * lam) * np.cosh(t / 4), 1e-9, 4.0)

    def fun(x, y):
        return np.vstack([y[1], -lam * np.exp(y[0])])

    def fun_jac(x, y):
        J = np.zeros((2, 2, x.size))
        J[0, 1] = 1.0
        J[1, 0] = -lam * np.exp(y[0])
        return J

    def bc(ya, yb):
        return np.array([ya[0], yb[0]])

    def bc_jac(ya, yb):
        return np.array([[1.0, 0], [0, 0]]), np.array([[0, 0], [1.0, 0]])

    def exact(t):
        u = (t - 0.5) * th / 2
        y = -2 * np.log(np.cosh(u) / np.cosh(th / 4))
        return np.vstack([y, -th * np.tanh(u)])

    x = np.linspace(0, 1, m)
    return Problem(f"bratu_{lam:g}", fun, bc, x, np.zeros((2, m)), None, fun_jac, bc_jac, exact=exact)


def nonlinear_bc(m=5):
    """``y'' = -y`` on [0, 1] with nonlinear BCs ``y(0)^2 = 1/4`` and ``y(1) y'(1) = c``.

    Exact (the branch near the guess) ``y = sin x + cos(x) / 2``.
    """
    def ex(t):
        return np.vstack([np.sin(t) + 0.5 * np.cos(t), np.cos(t) - 0.5 * np.sin(t)])

    c = float(np.prod(ex(np.array([1.0]))))

    def bc(ya, yb):
        return np.array([ya[0] ** 2 - 0.25, yb[0] * yb[1] - c])

    def bc_jac(ya, yb):
        return (np.array([[2 * ya[0], 0.0], [0.0, 0.0]]), np.array([[0.0, 0.0], [yb[1], yb[0]]]))

    x = np.linspace(0, 1, m)
    y = np.vstack([0.6 + 0.5 * x, 0.8 - x])
    return Problem("nonlinear_bc", _harmonic, bc, x, y, None, _harmonic_jac, bc_jac, exact=ex)


@functools.lru_cache(maxsize=8)
def _vdp_cycle(mu):
    """Dense solution of the Van der Pol flow on its mu-limit cycle and two successive times
    ``t0 < t1`` of ``y1 = 0`` on the x-maximum (cached: continuation builds many problems)."""
    from scipy.integrate import solve_ivp
    from scipy.optimize import brentq

    def f(t, y):
        return [y[1], mu * (1 - y[0] ** 2) * y[1] - y[0]]
    s = solve_ivp(f, [0, 60], [2.0, 0.0], method="DOP853", rtol=1e-12, atol=1e-12, dense_output=True)
    tt = np.linspace(40, 60, 4001)
    v = s.sol(tt)[1]
    i = np.flatnonzero((v[:-1] > 0) & (v[1:] <= 0))
    t0 = brentq(lambda t: s.sol(t)[1], tt[i[0]], tt[i[0] + 1], xtol=1e-14)
    t1 = brentq(lambda t: s.sol(t)[1], tt[i[1]], tt[i[1] + 1], xtol=1e-14)
    return s.sol, t0, t1


def _vdp_cycle_guess(mu, x):
    """States (2, m) of the mu-limit cycle at normalized times ``x`` (m,) in [0, 1] from ``y1 = 0``
    on the x-maximum, and the period."""
    sol, t0, t1 = _vdp_cycle(float(mu))
    return sol(t0 + np.asarray(x) * (t1 - t0)), t1 - t0


def van_der_pol(mu=1.0, m=20, guess_mu=1.0, period_guess=6.6):
    """Van der Pol limit cycle, time-scaled to [0, 1] with the period ``p[0]`` unknown.

    ``y0' = T y1``, ``y1' = T (mu (1 - y0^2) y1 - y0)``; BCs periodicity and the phase
    condition ``y1(0) = 0`` (start on an extremum of ``y0``, transversal to the flow).
    The guess is the ``guess_mu`` cycle sampled at ``m`` equidistant nodes.
    """
    def fun(x, y, p):
        T = p[0]
        return T * np.vstack([y[1], mu * (1 - y[0] ** 2) * y[1] - y[0]])

    def fun_jac(x, y, p):
        T = p[0]
        J = np.zeros((2, 2, x.size))
        J[0, 1] = T
        J[1, 0] = T * (-2 * mu * y[0] * y[1] - 1)
        J[1, 1] = T * mu * (1 - y[0] ** 2)
        Jp = np.vstack([y[1], mu * (1 - y[0] ** 2) * y[1] - y[0]])[:, None, :]
        return J, Jp

    def bc(ya, yb, p):
        return np.array([ya[0] - yb[0], ya[1] - yb[1], ya[1]])

    def bc_jac(ya, yb, p):
        return (np.array([[1.0, 0], [0, 1.0], [0, 1.0]]), np.array([[-1.0, 0], [0, -1.0], [0, 0]]),
                np.zeros((3, 1)))

    x = np.linspace(0, 1, m)
    y, _ = _vdp_cycle_guess(guess_mu, x)
    p_exact = np.array([VDP_PERIOD_MU1]) if mu == 1.0 else None
    return Problem(f"van_der_pol_{mu:g}", fun, bc, x, y, np.array([period_guess]), fun_jac, bc_jac,
                   p_exact=p_exact, extra={"mu": mu})


def kepler_ellipse(e, tau):
    """States of the Kepler ellipse (GM = a = 1) at mean anomaly ``2 pi tau`` from perihelion, (4, m)."""
    from scipy.optimize import newton

    M = 2 * np.pi * np.asarray(tau, float)
    E = newton(lambda E: E - e * np.sin(E) - M, M, fprime=lambda E: 1 - e * np.cos(E))
    r = 1 - e * np.cos(E)
    b = np.sqrt(1 - e * e)
    return np.vstack([np.cos(E) - e, b * np.sin(E), -np.sin(E) / r, b * np.cos(E) / r])


def kepler(e=0.5, m=12, period_guess=6.0, guess="circle"):
    """Kepler ellipse (GM = 1, semi-major axis 1, eccentricity e), period exactly 2 pi.

    Time-scaled to [0, 1], ``p[0] = T``.  BCs: start at perihelion
    ``(1 - e, 0)`` with ``vx = 0``, energy ``-1/2``, and return to ``y = 0``
    after one revolution.  The guess is a circle of radius ``1 - e/2``
    (``guess="circle"``) or the ellipse of eccentricity ``0.9 e`` (``"ellipse"``).
    """
    def fun(x, y, p):
        T = p[0]
        r3 = (y[0] ** 2 + y[1] ** 2) ** 1.5
        return T * np.vstack([y[2], y[3], -y[0] / r3, -y[1] / r3])

    def fun_jac(x, y, p):
        T = p[0]
        r2 = y[0] ** 2 + y[1] ** 2
        r3, r5 = r2 ** 1.5, r2 ** 2.5
        J = np.zeros((4, 4, x.size))
        J[0, 2] = T
        J[1, 3] = T
        J[2, 0] = T * (-1 / r3 + 3 * y[0] ** 2 / r5)
        J[2, 1] = T * 3 * y[0] * y[1] / r5
        J[3, 0] = J[2, 1]
        J[3, 1] = T * (-1 / r3 + 3 * y[1] ** 2 / r5)
        Jp = np.vstack([y[2], y[3], -y[0] / r3, -y[1] / r3])[:, None, :]
        return J, Jp

    def bc(ya, yb, p):
        energy = 0.5 * (ya[2] ** 2 + ya[3] ** 2) - 1 / np.hypot(ya[0], ya[1])
        return np.array([ya[0] - (1 - e), ya[1], ya[2], energy + 0.5, yb[1]])

    x = np.linspace(0, 1, m)
    if guess == "ellipse":
        y = kepler_ellipse(0.9 * e, x)
    else:
        r = 1 - e / 2
        th = 2 * np.pi * x
        w = r ** -1.5
        y = np.vstack([r * np.cos(th), r * np.sin(th), -r * w * np.sin(th), r * w * np.cos(th)])
    return Problem(f"kepler_{e:g}", fun, bc, x, y, np.array([period_guess]), fun_jac, None,
                   p_exact=np.array([2 * np.pi]), extra={"e": e})


def interior_shock(eps):
    """:func:`classic_problems.interior_shock` (``eps y'' + y y' - y = 0``, ``y(0) = -1``, ``y(1) = 1``,
    the straight-line guess on 11 nodes) as ``(fun, fun_jac, bc, bc_jac, x (11,), y (2, 11))``."""
    from classic_problems import interior_shock as shock

    P = shock(eps)
    return P.fun, P.fun_jac, P.bc, P.bc_jac, P.x, P.y


def turning_point(eps):
    """:func:`classic_problems.turning_point` (``eps y'' + x y' = 0`` on [-1, 1], ``y(-1) = -1``,
    ``y(1) = 1``, the straight-line guess on 11 nodes) as ``(fun, bc, x (11,), y (2, 11), exact)``
    with ``exact(x)`` the first state ``erf(x / sqrt(2 eps)) / erf(1 / sqrt(2 eps))``, (q,)."""
    from classic_problems import turning_point as turning

    P = turning(eps)
    return P.fun, P.bc, P.x, P.y, (lambda x: P.exact(x)[0])


def measles():
    """:func:`classic_problems.measles` (seasonally forced SIR, ``y(0) = y(1)``, the constant guess)
    as ``(fun, bc, x (11,), y (3, 11))``."""
    from classic_problems import measles as sir

    P = sir()
    return P.fun, P.bc, P.x, P.y
