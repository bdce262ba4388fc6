"""Classical boundary-value problems written from their textbook statements.

Twenty-five problems that are neither in ``engine_problems.py`` nor in scipy's own
tests: eigenvalue problems, boundary and interior layers, a stiff periodic model,
scipy's singular term ``S``, a free period, a complex solution, very coarse and very
fine guess meshes and the call conventions scipy accepts (lists, ints).  Each builder
returns a :class:`ClassicProblem` in the conventions of ``scipy.integrate.solve_bvp``
(``x`` (m,), ``y`` (n, m), ``p`` (k,)); :data:`PROBLEMS` maps a name to its builder
and :func:`make` builds one.

The reference of a problem (:func:`reference`) is its closed form where it has one,
the special reference of :data:`REFERENCES` where scipy cannot produce one directly,
and otherwise scipy at ``tol=1e-10`` (then 1e-9, 1e-8; ``max_nodes=100000``) started
from its own solution at the defaults.  :func:`relative_error` measures a result against it.

Used by ``test_classic_problems.py`` and ``runs/bench_classic.py``.
"""
from __future__ import annotations

import functools
import warnings
from dataclasses import dataclass, replace

import numpy as np
from scipy.special import airy, ellipk, erf

__all__ = ["ClassicProblem", "Reference", "PROBLEMS", "REFERENCES", "make", "reference",
           "relative_error", "full_rhs", "N_EVAL"]

#: points of the uniform grid on which errors are measured
N_EVAL = 401


@dataclass
class ClassicProblem:
    """One boundary-value problem with its guess, as a user would hand it to ``solve_bvp``.

    Attributes
    ----------
    name : str
        Key in :data:`PROBLEMS`.
    fun, bc : callable
        Right-hand side ``fun(x, y[, p]) -> (n, m)`` and boundary residual
        ``bc(ya, yb[, p]) -> (n + k,)`` (lists or int arrays where the problem tests that).
    x : (m,) array
        Guess mesh.
    y : (n, m) array
        Guess states.
    p : (k,) sequence or None
        Guess of the unknown parameters.
    S : (n, n) array or None
        scipy's singular term: the ODE is ``y' = S y / (x - a) + fun(x, y)``.
    fun_jac, bc_jac : callable or None
        Analytic Jacobians in scipy's conventions.
    exact : callable or None
        Closed-form solution ``x (q,) -> (n, q)``.
    p_exact : (k,) ndarray or None
        Exact parameters.
    source : str
        Where the problem comes from.
    note : str
        The point of the problem (guess, mesh, what it tests).
    """

    name: str
    fun: object
    bc: object
    x: np.ndarray
    y: np.ndarray
    p: object = None
    S: np.ndarray | None = None
    fun_jac: object = None
    bc_jac: object = None
    exact: object = None
    p_exact: np.ndarray | None = None
    source: str = ""
    note: str = ""

    @property
    def has_jacobians(self):
        return self.fun_jac is not None

    def kwargs(self, tol=None, jac=False):
        """Keyword arguments of ``solve_bvp`` (both solvers).

        Parameters
        ----------
        tol : float or None
            ``tol`` (None: the solver's default, 1e-3).
        jac : bool
            Pass the analytic Jacobians where the problem has them.

        Returns
        -------
        dict
            ``fun``, ``bc``, ``x``, ``y`` and those of ``p``, ``S``, ``tol``,
            ``fun_jac``, ``bc_jac`` that apply.
        """
        kw = dict(fun=self.fun, bc=self.bc, x=self.x, y=self.y)
        if self.p is not None:
            kw["p"] = self.p
        if self.S is not None:
            kw["S"] = self.S
        if tol is not None:
            kw["tol"] = tol
        if jac and self.fun_jac is not None:
            kw.update(fun_jac=self.fun_jac, bc_jac=self.bc_jac)
        return kw


def _zeros_jac(n, m, dtype=float):
    """An empty ``fun_jac`` block, (n, n, m)."""
    return np.zeros((n, n, m), dtype=dtype)


def _exp_rhs(x, y):
    """``(y, y')' = (y', -e^y)``: the Bratu (Gelfand) right-hand side, planar or with ``S``."""
    return np.vstack([y[1], -np.exp(y[0])])


def _exp_rhs_jac(x, y):
    """``fun_jac`` of :func:`_exp_rhs`, (2, 2, m)."""
    J = _zeros_jac(2, x.size)
    J[0, 1] = 1.0
    J[1, 0] = -np.exp(y[0])
    return J


def _dirichlet_first_state_jac(ya, yb, *p):
    """``bc_jac`` of ``[ya[0] - a, yb[0] - b]`` for two states: two (2, 2) blocks."""
    return np.array([[1.0, 0.0], [0.0, 0.0]]), np.array([[0.0, 0.0], [1.0, 0.0]])


# ---------------------------------------------------------------------- eigenvalue problems
def mathieu(q=5.0):
    """Mathieu's equation, the eigenvalue as the unknown parameter.

    ``y'' + (lam - 2 q cos 2x) y = 0`` on ``[0, pi]``, ``y'(0) = y'(pi) = 0``,
    ``y(0) = 1``; states ``(y, y')``, ``p = [lam]``.  From the guess
    ``cos 4x``, ``lam = 15`` the fourth eigenfunction, ``lam = 17.097`` at ``q = 5``.

    Source: MATLAB bvp4c example ``mat4bvp`` (Shampine, Kierzenka and Reichelt,
    *Solving boundary value problems for ODEs in MATLAB with bvp4c*).
    """
    def fun(x, y, p):
        return np.vstack([y[1], -(p[0] - 2 * q * np.cos(2 * x)) * y[0]])

    def fun_jac(x, y, p):
        J = _zeros_jac(2, x.size)
        J[0, 1] = 1.0
        J[1, 0] = -(p[0] - 2 * q * np.cos(2 * x))
        Jp = np.zeros((2, 1, x.size))
        Jp[1, 0] = -y[0]
        return J, Jp

    def bc(ya, yb, p):
        return np.array([ya[1], yb[1], ya[0] - 1.0])

    def bc_jac(ya, yb, p):
        return (np.array([[0.0, 1.0], [0.0, 0.0], [1.0, 0.0]]),
                np.array([[0.0, 0.0], [0.0, 1.0], [0.0, 0.0]]), np.zeros((3, 1)))

    x = np.linspace(0, np.pi, 10)
    y = np.vstack([np.cos(4 * x), -4 * np.sin(4 * x)])
    return ClassicProblem("mathieu", fun, bc, x, y, p=[15.0], fun_jac=fun_jac, bc_jac=bc_jac,
                          source="MATLAB bvp4c example mat4bvp",
                          note=f"q = {q:g}, MATLAB's guess cos 4x, lam = 15 (answer 17.097)")


def sl_normalized():
    """A Sturm-Liouville problem with a non-constant coefficient and a normalization.

    ``-((1 + x)^2 y')' = lam y``, ``y(0) = y(1) = 0``, ``int_0^1 y^2 dx = 1``; states
    ``(y, (1 + x)^2 y', int_0^x y^2)``, ``p = [lam]``.  With ``t = ln(1 + x)`` the first
    eigenpair is ``lam = (pi / ln 2)^2 + 1/4``,
    ``y = sqrt(2 / ln 2) (1 + x)^(-1/2) sin(pi t / ln 2)``.

    Source: the classical Euler-type example of Sturm-Liouville theory (e.g. Birkhoff
    and Rota, *Ordinary Differential Equations*), normalized as in bvp4c's eigenvalue
    examples.
    """
    k = np.pi / np.log(2)
    c = np.sqrt(2 / np.log(2))

    def fun(x, y, p):
        return np.vstack([y[1] / (1 + x) ** 2, -p[0] * y[0], y[0] ** 2])

    def fun_jac(x, y, p):
        J = _zeros_jac(3, x.size)
        J[0, 1] = 1 / (1 + x) ** 2
        J[1, 0] = -p[0]
        J[2, 0] = 2 * y[0]
        Jp = np.zeros((3, 1, x.size))
        Jp[1, 0] = -y[0]
        return J, Jp

    def bc(ya, yb, p):
        return np.array([ya[0], yb[0], ya[2], yb[2] - 1.0])

    def bc_jac(ya, yb, p):
        da, db = np.zeros((4, 3)), np.zeros((4, 3))
        da[0, 0] = db[1, 0] = da[2, 2] = db[3, 2] = 1.0
        return da, db, np.zeros((4, 1))

    def exact(x):
        t = np.log(1 + x)
        y = c * (1 + x) ** -0.5 * np.sin(k * t)
        dy = c * (1 + x) ** -1.5 * (k * np.cos(k * t) - 0.5 * np.sin(k * t))
        return np.vstack([y, (1 + x) ** 2 * dy, c ** 2 * (t / 2 - np.sin(2 * k * t) / (4 * k))])

    x = np.linspace(0, 1, 8)
    y = np.vstack([1.4 * np.sin(np.pi * x), 1.4 * np.pi * np.cos(np.pi * x) * (1 + x) ** 2, x])
    return ClassicProblem("sl_normalized", fun, bc, x, y, p=[20.0], fun_jac=fun_jac, bc_jac=bc_jac,
                          exact=exact, p_exact=np.array([k ** 2 + 0.25]),
                          source="Sturm-Liouville theory, Euler-type coefficient (closed form)",
                          note="non-constant coefficient, normalization as a third state, lam guess 20")


# ---------------------------------------------------------------------- boundary-layer flows
def falkner_skan(beta=0.0, length=10.0, m=11, guess="zeros"):
    """The Falkner-Skan similarity equation (Blasius at ``beta = 0``).

    ``f''' + a f f'' + beta (1 - f'^2) = 0`` on ``[0, L]``, ``f(0) = f'(0) = 0``,
    ``f'(L) = 1``, with ``a = 1/2`` for Blasius (``beta = 0``) and ``a = 1`` otherwise;
    states ``(f, f', f'')``.  Wall shear ``f''(0) = 0.33206`` (Blasius), ``0.92768``
    (``beta = 1/2``).

    Parameters
    ----------
    beta : float
        Pressure-gradient parameter.
    length : float
        Truncated end of the semi-infinite interval.
    m : int
        Guess nodes.
    guess : {"zeros", "fsbvp"}
        All states zero, or MATLAB fsbvp's ``f = f' = 0``, ``f'' = 1``.

    Source: Blasius (1908); Falkner and Skan (1931); MATLAB bvp4c example ``fsbvp``.
    """
    a = 0.5 if beta == 0 else 1.0

    def fun(x, y):
        return np.vstack([y[1], y[2], -a * y[0] * y[2] - beta * (1 - y[1] ** 2)])

    def fun_jac(x, y):
        J = _zeros_jac(3, x.size)
        J[0, 1] = J[1, 2] = 1.0
        J[2, 0] = -a * y[2]
        J[2, 1] = 2 * beta * y[1]
        J[2, 2] = -a * y[0]
        return J

    def bc(ya, yb):
        return np.array([ya[0], ya[1], yb[1] - 1.0])

    def bc_jac(ya, yb):
        da, db = np.zeros((3, 3)), np.zeros((3, 3))
        da[0, 0] = da[1, 1] = db[2, 1] = 1.0
        return da, db

    x = np.linspace(0, length, m)
    y = np.zeros((3, m))
    if guess == "fsbvp":
        y[2] = 1.0
    return ClassicProblem("falkner_skan", fun, bc, x, y, fun_jac=fun_jac, bc_jac=bc_jac,
                          source="Blasius 1908, Falkner-Skan 1931; MATLAB bvp4c example fsbvp",
                          note=f"beta = {beta:g} on [0, {length:g}], {guess} guess on {m} nodes")


# ---------------------------------------------------------------------- nonlinear, layers
def troesch(lam):
    """Troesch's problem ``y'' = lam sinh(lam y)``, ``y(0) = 0``, ``y(1) = 1``.

    States ``(y, y')``; a boundary layer at ``x = 1`` of width ``~1/lam``, and
    ``y'(0) ~ 8 e^-lam`` (single shooting from ``x = 0`` overflows for large ``lam``).
    Straight-line guess on 11 nodes.

    Source: Troesch (1976); a standard test of shooting codes (Roberts and Shipman,
    *Two-Point Boundary Value Problems: Shooting Methods*).
    """
    def fun(x, y):
        return np.vstack([y[1], lam * np.sinh(lam * y[0])])

    def fun_jac(x, y):
        J = _zeros_jac(2, x.size)
        J[0, 1] = 1.0
        J[1, 0] = lam ** 2 * np.cosh(lam * y[0])
        return J

    def bc(ya, yb):
        return np.array([ya[0], yb[0] - 1.0])

    x = np.linspace(0, 1, 11)
    y = np.vstack([x, np.ones_like(x)])
    return ClassicProblem(f"troesch_{lam:g}", fun, bc, x, y, fun_jac=fun_jac,
                          bc_jac=_dirichlet_first_state_jac, source="Troesch 1976",
                          note=f"lam = {lam:g}, straight-line guess, 11 nodes")


def carrier(eps=0.05):
    """Carrier's problem ``eps y'' + 2 (1 - x^2) y + y^2 = 1`` on ``[-1, 1]``, ``y(+-1) = 0``.

    States ``(y, y')``; boundary layers at both ends.  The guess is the outer solution
    ``-(1 - x^2) + sqrt((1 - x^2)^2 + 1)`` zeroed at the ends by ``1 - x^8``, on 21 nodes.

    Source: Carrier and Pearson, *Ordinary Differential Equations* (1968); Bender and
    Orszag, *Advanced Mathematical Methods for Scientists and Engineers*, ch. 9.
    """
    def fun(x, y):
        return np.vstack([y[1], (1 - y[0] ** 2 - 2 * (1 - x ** 2) * y[0]) / eps])

    def fun_jac(x, y):
        J = _zeros_jac(2, x.size)
        J[0, 1] = 1.0
        J[1, 0] = (-2 * y[0] - 2 * (1 - x ** 2)) / eps
        return J

    def bc(ya, yb):
        return np.array([ya[0], yb[0]])

    x = np.linspace(-1, 1, 21)
    outer = (-(1 - x ** 2) + np.sqrt((1 - x ** 2) ** 2 + 1)) * (1 - x ** 8)
    y = np.vstack([outer, np.gradient(outer, x)])
    return ClassicProblem(f"carrier_{eps:g}", fun, bc, x, y, fun_jac=fun_jac,
                          bc_jac=_dirichlet_first_state_jac, source="Carrier and Pearson 1968",
                          note=f"eps = {eps:g}, outer-solution guess zeroed at the ends, 21 nodes")


def interior_shock(eps):
    """The Lagerstrom-Cole problem ``eps y'' + y y' - y = 0`` on ``[0, 1]``, ``y(0) = -1``, ``y(1) = 1``.

    States ``(y, y')``; the solution follows ``y = x - 2`` and ``y = x`` from the two
    ends and jumps between them in an interior shock of width ``~eps`` at ``x = 1/2``.
    Straight-line guess ``2x - 1`` on 11 nodes.

    Source: Kevorkian and Cole, *Perturbation Methods in Applied Mathematics* (1981).
    """
    def fun(x, y):
        return np.vstack([y[1], (y[0] - y[0] * y[1]) / eps])

    def fun_jac(x, y):
        J = _zeros_jac(2, x.size)
        J[0, 1] = 1.0
        J[1, 0] = (1 - y[1]) / eps
        J[1, 1] = -y[0] / eps
        return J

    def bc(ya, yb):
        return np.array([ya[0] + 1.0, yb[0] - 1.0])

    x = np.linspace(0, 1, 11)
    y = np.vstack([2 * x - 1, 2 * np.ones_like(x)])
    return ClassicProblem(f"shock_yy_{eps:g}", fun, bc, x, y, fun_jac=fun_jac,
                          bc_jac=_dirichlet_first_state_jac, source="Kevorkian and Cole 1981",
                          note=f"eps = {eps:g}, interior shock at 1/2, straight-line guess, 11 nodes")


def turning_point(eps=1e-4):
    """A turning-point problem ``eps y'' + x y' = 0`` on ``[-1, 1]``, ``y(-1) = -1``, ``y(1) = 1``.

    States ``(y, y')``; ``y = erf(x / s) / erf(1 / s)`` with ``s = sqrt(2 eps)``, an
    interior layer at 0.  The flow grows like ``exp(1 / (2 eps))`` across each half: a
    shooting method needs hundreds of segments.  Straight-line guess on 11 nodes.

    Source: Ascher, Mattheij and Russell, *Numerical Solution of Boundary Value
    Problems for ODEs* (1995), the turning-point examples of ch. 10.
    """
    s = np.sqrt(2 * eps)

    def fun(x, y):
        return np.vstack([y[1], -x * y[1] / eps])

    def fun_jac(x, y):
        J = _zeros_jac(2, x.size)
        J[0, 1] = 1.0
        J[1, 1] = -x / eps
        return J

    def bc(ya, yb):
        return np.array([ya[0] + 1.0, yb[0] - 1.0])

    def exact(x):
        return np.vstack([erf(x / s) / erf(1 / s), 2 / (np.sqrt(np.pi) * s) * np.exp(-(x / s) ** 2) / erf(1 / s)])

    x = np.linspace(-1, 1, 11)
    y = np.vstack([x, np.ones_like(x)])
    return ClassicProblem(f"turning_{eps:g}", fun, bc, x, y, fun_jac=fun_jac,
                          bc_jac=_dirichlet_first_state_jac, exact=exact,
                          source="Ascher, Mattheij and Russell 1995",
                          note=f"eps = {eps:g}, interior layer at 0, exact erf, 11 nodes")


def bratu_upper():
    """Bratu's problem ``y'' + e^y = 0``, ``y(0) = y(1) = 0``, on its upper branch.

    States ``(y, y')``; ``y = -2 ln(cosh((x - 1/2) th / 2) / cosh(th / 4))`` with the
    larger root ``th = 10.9387`` of ``th = sqrt(2) cosh(th / 4)``.  Guess ``4 sin(pi x)``
    on 11 nodes (the lower branch has ``max y = 0.14``).

    Source: Bratu (1914); Ascher, Mattheij and Russell 1995, the Bratu example.
    """
    from scipy.optimize import brentq

    theta = brentq(lambda t: t - np.sqrt(2) * np.cosh(t / 4), 5.0, 15.0)

    fun, fun_jac = _exp_rhs, _exp_rhs_jac

    def bc(ya, yb):
        return np.array([ya[0], yb[0]])

    def exact(x):
        u = (x - 0.5) * theta / 2
        return np.vstack([-2 * np.log(np.cosh(u) / np.cosh(theta / 4)), -theta * np.tanh(u)])

    x = np.linspace(0, 1, 11)
    y = np.vstack([4 * np.sin(np.pi * x), 4 * np.pi * np.cos(np.pi * x)])
    return ClassicProblem("bratu_upper", fun, bc, x, y, fun_jac=fun_jac, bc_jac=_dirichlet_first_state_jac,
                          exact=exact, source="Bratu 1914 (closed form)",
                          note="lam = 1, upper branch from the guess 4 sin(pi x), 11 nodes")


def coarse3():
    """``y'' = 3/2 y^2``, ``y(0) = 4``, ``y(1) = 1`` from 3 guess nodes.

    States ``(y, y')``; two solutions, ``y = 4 / (1 + x)^2`` (``y'(0) = -8``, the one
    next to the straight-line guess) and one with ``y'(0) = -35.9``.

    Source: Stoer and Bulirsch, *Introduction to Numerical Analysis*, the multiple-
    shooting example of ch. 7.
    """
    def fun(x, y):
        return np.vstack([y[1], 1.5 * y[0] ** 2])

    def fun_jac(x, y):
        J = _zeros_jac(2, x.size)
        J[0, 1] = 1.0
        J[1, 0] = 3 * y[0]
        return J

    def bc(ya, yb):
        return np.array([ya[0] - 4.0, yb[0] - 1.0])

    def exact(x):
        return np.vstack([4 / (1 + x) ** 2, -8 / (1 + x) ** 3])

    x = np.linspace(0, 1, 3)
    y = np.vstack([4 - 3 * x, -3 * np.ones(3)])
    return ClassicProblem("coarse_3_nodes", fun, bc, x, y, fun_jac=fun_jac, bc_jac=_dirichlet_first_state_jac,
                          exact=exact, source="Stoer and Bulirsch, ch. 7",
                          note="a very coarse guess mesh (3 nodes), straight-line guess, exact 4/(1+x)^2")


def airy500():
    """Airy's equation ``y'' = x y`` on ``[-10, 2]``, ``y(-10) = Ai(-10)``, ``y(2) = Ai(2)``.

    States ``(y, y')``; ``y = Ai(x)``, seven oscillations on the left.  A very fine
    guess mesh: 500 nodes, zero guess.

    Source: Abramowitz and Stegun 10.4 (the exact Airy function).
    """
    ai_left, ai_right = airy(-10.0)[0], airy(2.0)[0]

    def fun(x, y):
        return np.vstack([y[1], x * y[0]])

    def fun_jac(x, y):
        J = _zeros_jac(2, x.size)
        J[0, 1] = 1.0
        J[1, 0] = x
        return J

    def bc(ya, yb):
        return np.array([ya[0] - ai_left, yb[0] - ai_right])

    def exact(x):
        ai, aip, _, _ = airy(x)
        return np.vstack([ai, aip])

    x = np.linspace(-10, 2, 500)
    return ClassicProblem("airy_500_nodes", fun, bc, x, np.zeros((2, 500)), fun_jac=fun_jac,
                          bc_jac=_dirichlet_first_state_jac, exact=exact,
                          source="Airy function (Abramowitz and Stegun 10.4)",
                          note="very fine guess mesh (500 nodes), zero guess, oscillatory")


# ---------------------------------------------------------------------- stiff, periodic
def measles():
    """A seasonally forced SIR (measles) model, periodic over one year.

    ``S' = mu - beta(t) S I``, ``E' = beta(t) S I - E / lam``, ``I' = E / lam - I / eta``
    with ``beta(t) = beta0 (1 + cos 2 pi t)``, ``y(0) = y(1)``; ``mu = 0.02``,
    ``lam = 0.0279``, ``eta = 0.01``, ``beta0 = 1575`` (t in years).  Stiff; the guess is
    the constant ``(0.0635, 5.6e-4, 2e-4)`` on 11 nodes.

    Source: Ascher, Mattheij and Russell 1995 (the measles example); MATLAB bvp4c
    tutorial.
    """
    mu, lam, eta, beta0 = 0.02, 0.0279, 0.01, 1575.0

    def beta(t):
        return beta0 * (1 + np.cos(2 * np.pi * t))

    def fun(t, y):
        b = beta(t)
        return np.vstack([mu - b * y[0] * y[2], b * y[0] * y[2] - y[1] / lam, y[1] / lam - y[2] / eta])

    def fun_jac(t, y):
        b = beta(t)
        J = _zeros_jac(3, t.size)
        J[0, 0], J[0, 2] = -b * y[2], -b * y[0]
        J[1, 0], J[1, 1], J[1, 2] = b * y[2], -1 / lam, b * y[0]
        J[2, 1], J[2, 2] = 1 / lam, -1 / eta
        return J

    def bc(ya, yb):
        return ya - yb

    def bc_jac(ya, yb):
        return np.eye(3), -np.eye(3)

    t = np.linspace(0, 1, 11)
    y = np.tile(np.array([[0.0635], [5.6e-4], [2.0e-4]]), (1, t.size))
    return ClassicProblem("measles", fun, bc, t, y, fun_jac=fun_jac, bc_jac=bc_jac,
                          source="Ascher, Mattheij and Russell 1995; MATLAB bvp4c tutorial",
                          note="stiff SIR with seasonal forcing, periodic BC, constant guess, 11 nodes")


# ---------------------------------------------------------------------- singular term S
def lane_emden_1(length=2.0):
    """The Lane-Emden equation of index 1 with scipy's singular term ``S``.

    ``y'' + (2 / x) y' + y = 0`` on ``[0, L]``, ``y'(0) = 0``, ``y(L) = sin(L) / L``:
    ``y = sin(x) / x``.  As ``y' = S y / x + f`` with ``S = [[0, 0], [0, -2]]``, states
    ``(y, y')``; the bc holds ``y'(0) = 0``, which ``S y(0) = 0`` also requires.
    Straight-line guess on 8 nodes.

    Source: Lane (1870), Emden (1907); Shampine, *Singular boundary value problems for
    ODEs* (the ``S`` option of bvp4c and scipy).
    """
    S = np.array([[0.0, 0.0], [0.0, -2.0]])

    def fun(x, y):
        return np.vstack([y[1], -y[0]])

    def fun_jac(x, y):
        J = _zeros_jac(2, x.size)
        J[0, 1] = 1.0
        J[1, 0] = -1.0
        return J

    def bc(ya, yb):
        return np.array([ya[1], yb[0] - np.sin(length) / length])

    def bc_jac(ya, yb):
        return np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([[0.0, 0.0], [1.0, 0.0]])

    def exact(x):
        safe = np.where(x == 0, 1.0, x)
        dy = np.where(x == 0, 0.0, (x * np.cos(x) - np.sin(x)) / safe ** 2)
        return np.vstack([np.sinc(x / np.pi), dy])

    x = np.linspace(0, length, 8)
    y = np.vstack([1 - 0.3 * x, -0.3 * np.ones_like(x)])
    return ClassicProblem("lane_emden1_S", fun, bc, x, y, S=S, fun_jac=fun_jac, bc_jac=bc_jac, exact=exact,
                          source="Lane-Emden index 1; Shampine, singular BVPs (bvp4c's S)",
                          note=f"S term, [0, {length:g}], exact sin(x)/x, straight-line guess, 8 nodes")


def gelfand_cylinder(branch="lower"):
    """The Gelfand-Bratu problem in a cylinder with scipy's singular term ``S``.

    ``y'' + y' / x + e^y = 0`` on ``[0, 1]``, ``y'(0) = 0``, ``y(1) = 0``:
    ``y = 2 ln((1 + B) / (1 + B x^2))`` with ``B = 3 -+ 2 sqrt 2`` (lower / upper
    branch).  ``S = [[0, 0], [0, -1]]``, states ``(y, y')``; guess
    ``amp (1 - x^2)`` on 6 nodes.

    Source: Gelfand (1963), the cylindrical case's closed form (Liouville); the
    ``S`` option of bvp4c and scipy.
    """
    B = 3 - 2 * np.sqrt(2) if branch == "lower" else 3 + 2 * np.sqrt(2)
    S = np.array([[0.0, 0.0], [0.0, -1.0]])

    fun, fun_jac = _exp_rhs, _exp_rhs_jac

    def bc(ya, yb):
        return np.array([ya[1], yb[0]])

    def bc_jac(ya, yb):
        return np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([[0.0, 0.0], [1.0, 0.0]])

    def exact(x):
        return np.vstack([2 * np.log((1 + B) / (1 + B * x ** 2)), -4 * B * x / (1 + B * x ** 2)])

    x = np.linspace(0, 1, 6)
    amp = 0.3 if branch == "lower" else 3.5
    y = np.vstack([amp * (1 - x ** 2), -2 * amp * x])
    return ClassicProblem("gelfand_cyl_S", fun, bc, x, y, S=S, fun_jac=fun_jac, bc_jac=bc_jac, exact=exact,
                          source="Gelfand 1963 (cylinder, closed form); bvp4c's S",
                          note=f"S term, {branch} branch, guess {amp:g} (1 - x^2), 6 nodes")


# ---------------------------------------------------------------------- multipoint, free period
def threebvp(kappa=3.0):
    """MATLAB's three-point problem, as four states on two unit intervals.

    ``v' = (C - 1) / n``, ``C' = (v C - min(x, 1)) / eta`` on ``[0, lam]`` with
    ``v(0) = 0``, ``C(lam) = 1`` and ``v``, ``C`` continuous at ``x = 1``; ``n = 0.05``,
    ``lam = 2``, ``eta = lam^2 / (n kappa^2)``.  The second interval ``[1, lam]`` is
    mapped onto ``[0, 1]``: states ``(v1, C1, v2, C2)``.  Guess ``v = 0``, ``C = 1`` on
    5 nodes.  No Jacobians.

    Source: MATLAB bvp4c example ``threebvp`` (a physiological flow model of Lentini
    and Pereyra).
    """
    n_, lam = 5e-2, 2.0
    eta = lam ** 2 / (n_ * kappa ** 2)

    def fun(x, y):
        v1, c1, v2, c2 = y
        return np.vstack([(c1 - 1) / n_, (v1 * c1 - x) / eta,
                          (lam - 1) * (c2 - 1) / n_, (lam - 1) * (v2 * c2 - 1) / eta])

    def bc(ya, yb):
        return np.array([ya[0], yb[3] - 1.0, yb[0] - ya[2], yb[1] - ya[3]])

    x = np.linspace(0, 1, 5)
    y = np.vstack([np.zeros(5), np.ones(5), np.zeros(5), np.ones(5)])
    return ClassicProblem(f"threebvp_k{kappa:g}", fun, bc, x, y, source="MATLAB bvp4c example threebvp",
                          note=f"kappa = {kappa:g}, two intervals stacked, guess v = 0, C = 1, 5 nodes")


def pendulum_quarter(omega0_rad_s=1.5):
    """The quarter period of a pendulum as an unknown interval length.

    ``theta'' = -sin theta`` (unit ``g / l``) from ``theta = 0``,
    ``theta' = omega0`` until ``theta' = 0``, time-scaled to ``tau`` in ``[0, 1]``:
    ``y = (theta, theta')``, ``y' = T (theta', -sin theta)``, ``p = [T]``.  Exact
    ``T = K(m)`` with ``m = (omega0 / 2)^2`` (complete elliptic integral).  Guess
    ``T = 1``, straight lines on 6 nodes.

    Source: the exact pendulum (e.g. Whittaker, *Analytical Dynamics*, ch. 4).
    """
    def fun(tau, y, p):
        return p[0] * np.vstack([y[1], -np.sin(y[0])])

    def fun_jac(tau, y, p):
        J = _zeros_jac(2, tau.size)
        J[0, 1] = p[0]
        J[1, 0] = -p[0] * np.cos(y[0])
        return J, np.vstack([y[1], -np.sin(y[0])])[:, None, :]

    def bc(ya, yb, p):
        return np.array([ya[0], ya[1] - omega0_rad_s, yb[1]])

    def bc_jac(ya, yb, p):
        return (np.array([[1.0, 0.0], [0.0, 1.0], [0.0, 0.0]]),
                np.array([[0.0, 0.0], [0.0, 0.0], [0.0, 1.0]]), np.zeros((3, 1)))

    tau = np.linspace(0, 1, 6)
    y = np.vstack([omega0_rad_s * tau, omega0_rad_s * (1 - tau)])
    period = float(ellipk((omega0_rad_s / 2) ** 2))
    return ClassicProblem("pendulum_free_T", fun, bc, tau, y, p=[1.0], fun_jac=fun_jac, bc_jac=bc_jac,
                          p_exact=np.array([period]), source="the exact pendulum, T = K(m)",
                          note=f"free interval length, omega0 = {omega0_rad_s:g}, exact T = {period:.6f}")


# ---------------------------------------------------------------------- linear, higher order, complex
def beam_foundation(beta_per_m=10.0, load_over_ei_per_m3=1.0e3):
    """A clamped beam on a Winkler foundation: ``EI w'''' + k w = q`` on ``[0, 1]`` m.

    ``w = w' = 0`` at both ends, ``k / EI = 4 beta^4``; states ``(w, w', w'', w''')``
    (m, 1, 1/m, 1/m^2).  ``beta = 10 / m`` makes the solution a flat ``q / k`` with
    boundary layers of ``~0.1`` m at the clamps.  Zero guess on 6 nodes.

    Source: Hetenyi, *Beams on Elastic Foundation* (1946).
    """
    k_over_ei_per_m4 = 4 * beta_per_m ** 4

    def fun(x_m, y):
        return np.vstack([y[1], y[2], y[3], load_over_ei_per_m3 - k_over_ei_per_m4 * y[0]])

    def fun_jac(x_m, y):
        J = _zeros_jac(4, x_m.size)
        J[0, 1] = J[1, 2] = J[2, 3] = 1.0
        J[3, 0] = -k_over_ei_per_m4
        return J

    def bc(ya, yb):
        return np.array([ya[0], ya[1], yb[0], yb[1]])

    def bc_jac(ya, yb):
        da, db = np.zeros((4, 4)), np.zeros((4, 4))
        da[0, 0] = da[1, 1] = db[2, 0] = db[3, 1] = 1.0
        return da, db

    x_m = np.linspace(0, 1, 6)
    return ClassicProblem("beam_foundation", fun, bc, x_m, np.zeros((4, 6)), fun_jac=fun_jac, bc_jac=bc_jac,
                          source="Hetenyi 1946", note=f"4th order, beta = {beta_per_m:g}/m, zero guess, 6 nodes")


def stokes_complex(omega=10.0):
    """An oscillating Stokes layer between two plates, complex-valued.

    ``y'' = i omega y`` on ``[0, 1]``, ``y(0) = 1``, ``y(1) = 0``:
    ``y = sinh(kap (1 - x)) / sinh(kap)``, ``kap = sqrt(i omega)``.  States ``(y, y')``,
    complex zero guess on 6 nodes.

    Source: Stokes' second problem (e.g. Batchelor, *An Introduction to Fluid
    Dynamics*, 4.3), between plates.
    """
    kap = np.sqrt(1j * omega)

    def fun(x, y):
        return np.vstack([y[1], 1j * omega * y[0]])

    def fun_jac(x, y):
        J = _zeros_jac(2, x.size, complex)
        J[0, 1] = 1.0
        J[1, 0] = 1j * omega
        return J

    def bc(ya, yb):
        return np.array([ya[0] - 1.0, yb[0]])

    def bc_jac(ya, yb):
        da, db = _dirichlet_first_state_jac(ya, yb)
        return da.astype(complex), db.astype(complex)

    def exact(x):
        return np.vstack([np.sinh(kap * (1 - x)) / np.sinh(kap), -kap * np.cosh(kap * (1 - x)) / np.sinh(kap)])

    x = np.linspace(0, 1, 6)
    return ClassicProblem("stokes_complex", fun, bc, x, np.zeros((2, 6), dtype=complex), fun_jac=fun_jac,
                          bc_jac=bc_jac, exact=exact, source="Stokes' second problem (closed form)",
                          note=f"complex solution, omega = {omega:g}, complex zero guess, 6 nodes")


# ---------------------------------------------------------------------- call conventions
def duffing_list():
    """A forced, damped Duffing oscillator whose ``fun`` and ``bc`` return lists.

    ``y'' + 0.1 y' + y + y^3 = cos x``, ``y(0) = y(pi) = 0``; states ``(y, y')``.  Zero
    guess on 7 nodes (near resonance: the first Newton step is poor).  No Jacobians.

    Source: Duffing (1918); the list returns test scipy's call conventions.
    """
    def fun(x, y):
        return [y[1], np.cos(x) - 0.1 * y[1] - y[0] - y[0] ** 3]

    def bc(ya, yb):
        return [ya[0], yb[0]]

    x = np.linspace(0, np.pi, 7)
    return ClassicProblem("duffing_list", fun, bc, x, np.zeros((2, 7)), source="Duffing 1918",
                          note="fun returns a list of arrays, bc a list, zero guess, 7 nodes")


def int_rhs():
    """``y' = 1`` with ``y(0) = p``, ``y(3) = 5``, all in ints.

    ``fun`` returns an int array, ``bc`` a list, the nodes and the guess are ints:
    ``p = 2``, ``y = 2 + x``.  No Jacobians.

    Source: scipy's call conventions (dtype promotion).
    """
    def fun(x, y, p):
        return np.ones((1, x.size), dtype=int)

    def bc(ya, yb, p):
        return [ya[0] - p[0], yb[0] - 5]

    def exact(x):
        return np.vstack([2 + x])

    return ClassicProblem("int_rhs", fun, bc, np.arange(4), np.zeros((1, 4), dtype=int), p=[0.0],
                          exact=exact, p_exact=np.array([2.0]), source="scipy's call conventions",
                          note="int nodes and guess, fun returns an int array, bc a list")


#: name -> builder of the problem (no arguments)
PROBLEMS = {
    "mathieu_q5": functools.partial(mathieu, 5.0),
    "blasius_zero_guess": functools.partial(falkner_skan, 0.0, 10.0, 11, "zeros"),
    "falkner_skan_b05": functools.partial(falkner_skan, 0.5, 6.0, 5, "fsbvp"),
    "troesch_1": functools.partial(troesch, 1.0),
    "troesch_5": functools.partial(troesch, 5.0),
    "troesch_10": functools.partial(troesch, 10.0),
    "carrier_0.05": functools.partial(carrier, 0.05),
    "shock_yy_1e-2": functools.partial(interior_shock, 1e-2),
    "shock_yy_3e-3": functools.partial(interior_shock, 3e-3),
    "shock_yy_1e-3": functools.partial(interior_shock, 1e-3),
    "measles": measles,
    "lane_emden1_S": lane_emden_1,
    "gelfand_cyl_S": gelfand_cylinder,
    "threebvp_k3": functools.partial(threebvp, 3.0),
    "pendulum_free_T": pendulum_quarter,
    "turning_1e-4": functools.partial(turning_point, 1e-4),
    "turning_5e-5": functools.partial(turning_point, 5e-5),
    "beam_foundation": beam_foundation,
    "sl_normalized": sl_normalized,
    "bratu_upper": bratu_upper,
    "stokes_complex": stokes_complex,
    "coarse_3_nodes": coarse3,
    "airy_500_nodes": airy500,
    "duffing_list": duffing_list,
    "int_rhs": int_rhs,
}


def make(name):
    """The problem ``name`` of :data:`PROBLEMS`, its ``name`` field set to the key."""
    return replace(PROBLEMS[name](), name=name)


# ---------------------------------------------------------------------- references
def _troesch_reference(lam=10.0):
    """Troesch by single shooting on ``y'(0)`` (DOP853, rtol 1e-13): ``x (q,) -> (2, q)``.

    At ``lam = 10`` scipy's collocation from the straight-line guess reports a singular
    Jacobian; the initial slope ``~8 e^-lam`` is bracketed and found by Brent's method.
    """
    from scipy.integrate import solve_ivp
    from scipy.optimize import brentq

    def rhs(t, y):
        return [y[1], lam * np.sinh(lam * y[0])]

    def shoot(slope, dense=False):
        return solve_ivp(rhs, (0.0, 1.0), [0.0, slope], method="DOP853", rtol=1e-13, atol=1e-15,
                         dense_output=dense)

    slope = brentq(lambda s: shoot(s).y[0, -1] - 1.0, 1e-6, 1e-2, xtol=1e-18, rtol=1e-15)
    return shoot(slope, dense=True).sol


def _shock_reference(eps=1e-3):
    """The Lagerstrom-Cole shock at ``eps`` by scipy's continuation from ``eps = 1e-2``
    (a direct solve from the straight-line guess fails at 1e-3): ``x (q,) -> (2, q)``."""
    from scipy.integrate import solve_bvp as scipy_solve_bvp

    pr = interior_shock(1e-2)
    res = scipy_solve_bvp(pr.fun, pr.bc, pr.x, pr.y, tol=1e-6, max_nodes=100000)
    for e in (5e-3, 2e-3, eps):
        pr = interior_shock(e)
        res = scipy_solve_bvp(pr.fun, pr.bc, res.x, res.y, fun_jac=pr.fun_jac, bc_jac=pr.bc_jac,
                              tol=1e-8, max_nodes=200000)
    if res.status != 0:
        raise RuntimeError(f"the shock continuation failed at eps = {e:g}: {res.message}")
    return res.sol


#: problems whose reference is not scipy at tight tol from its own default solution
REFERENCES = {"troesch_10": _troesch_reference, "shock_yy_1e-3": _shock_reference}


@dataclass
class Reference:
    """What a solution is measured against.

    Attributes
    ----------
    y : callable or None
        ``x (q,) -> (n, q)``, None when no reference could be computed.
    p : (k,) ndarray or None
        Reference parameters.
    how : str
        ``"closed form"``, ``"special"`` or ``"scipy tol=..."``.
    """

    y: object
    p: np.ndarray | None
    how: str


def reference(problem, tols=(1e-10, 1e-9, 1e-8)):
    """The reference of ``problem`` (see the module docstring).

    Parameters
    ----------
    problem : ClassicProblem
    tols : sequence of float
        The ``tol`` of scipy's tight solves, tried in turn until one converges (the
        tests take 1e-8 alone: far below their error bounds, and fast).

    Returns
    -------
    Reference
    """
    from scipy.integrate import solve_bvp as scipy_solve_bvp

    if problem.exact is not None:
        return Reference(problem.exact, problem.p_exact, "closed form")
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore", RuntimeWarning)  # scipy's overflows on the way
        if problem.name in REFERENCES:
            return Reference(REFERENCES[problem.name](), problem.p_exact, "special")
        start = scipy_solve_bvp(**problem.kwargs())
        for tol in tols:
            kw = problem.kwargs(tol=tol)
            kw.update(x=start.x, y=start.y, max_nodes=100000)
            if start.p is not None:
                kw["p"] = start.p
            res = scipy_solve_bvp(**kw)
            if res.status == 0:
                p_ref = problem.p_exact if problem.p_exact is not None else res.p
                return Reference(res.sol, p_ref, f"scipy tol={tol:g}")
    return Reference(None, problem.p_exact, "none (scipy at tight tol failed)")


def relative_error(res, problem, ref):
    """Max over :data:`N_EVAL` points and all states of ``|sol - ref| / (1 + |ref|)``, and
    of the same for the parameters.

    Parameters
    ----------
    res : result of either ``solve_bvp``
    problem : ClassicProblem
    ref : Reference

    Returns
    -------
    float
        NaN when there is nothing to compare with.
    """
    errs = []
    if ref.y is not None:
        xx = np.linspace(problem.x[0], problem.x[-1], N_EVAL)
        r = ref.y(xx)
        errs.append(float(np.max(np.abs(res.sol(xx) - r) / (1 + np.abs(r)))))
    if ref.p is not None and res.p is not None:
        errs.append(float(np.max(np.abs(np.asarray(res.p) - ref.p) / (1 + np.abs(ref.p)))))
    return max(errs) if errs else float("nan")


def full_rhs(problem, x, y, p=None):
    """The whole right-hand side, scipy's singular term included: ``fun + S y / (x - a)``.

    At ``x = a`` it is scipy's limit ``pinv(I - S) fun``.

    Parameters
    ----------
    problem : ClassicProblem
    x : (q,) array
    y : (n, q) array
    p : (k,) array or None

    Returns
    -------
    (n, q) ndarray
    """
    f = np.asarray(problem.fun(x, y, p) if problem.p is not None else problem.fun(x, y))
    if problem.S is None:
        return f
    S = np.asarray(problem.S)
    xa = np.asarray(x, float) - problem.x[0]
    at_a = xa == 0
    out = f + (S @ y) / np.where(at_a, 1.0, xa)
    if np.any(at_a):
        out[:, at_a] = np.linalg.pinv(np.eye(S.shape[0]) - S) @ f[:, at_a]
    return out
