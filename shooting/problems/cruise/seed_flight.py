"""The seed's flight: a parameterized profile flown through the inverse dynamics (:class:`SeedTrajectory`).

A seed of the exact TPBVP is a parameterized altitude profile (Eq. 41 or the damped Eq. 42) flown
through the inverse dynamics (:func:`shooting.models.dynamics.inverse_dynamics`), with the
bang-on-bang-off throttle on [r_u, r_d]: V (and m) integrated along the profile, then sampled on a
grid (:func:`fly_profile`); periodic sets are repaired to exact periodicity by the end of the burn
r_d (:func:`repair_periodic`).  The integration (:data:`FLY_METHOD`) is by default Picard sweeps on
Chebyshev-Gauss-Lobatto pieces (split at r_u, r_d, the 1976 standard's layer crossings and where
alpha reaches a bound), a whole batch of parameter sets at once, as the parameterized module's fast
evaluation (:mod:`shooting.problems.parameterized.chebyshev`) but with the right-hand side of
:func:`inverse_dynamics` itself; ``"ivp"`` keeps the reference, DOP853 at rtol 1e-11 per arc.
Both give the same samples to ~1e-10 (the reference's own error; the repaired r_d to ~3e-4 m).
The costates of a seed: :mod:`.seed`.
"""
from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
from numpy.polynomial import chebyshev as _cheb
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from ...models.config import ModelConfig
from ...models.dynamics import ALPHA_MAX_DEG, ALPHA_MIN_DEG, air, inverse_dynamics, rates_on_profile
from ..averages import range_mean
from ..parameterized.chebyshev import _chebyshev, _cumulative, kink_levels
from ..parameterized.params import INDEX as PARAM_INDEX
from ..parameterized.params import NAMES as PARAM_NAMES
from ..parameterized.params import profile_of
from ..parameterized.sweeps import sweeps
from ..profiles import harmonic_profile, layer_crossings

__all__ = ["SeedTrajectory", "SeedRepairError", "rotate_to_burn", "fly_profile", "repair_periodic", "FLY_METHOD"]

#: How :func:`fly_profile` integrates V (and m) along the profile: ``"chebyshev"`` (Picard sweeps
#: on Chebyshev-Gauss-Lobatto pieces, all members of a batch at once; the default) or ``"ivp"``
#: (``solve_ivp`` DOP853 at rtol 1e-11, one scalar right-hand side call at a time; the reference).
#: :func:`repair_periodic` follows it (a batched scan of r_d, or brentq over ``"ivp"`` flights).
FLY_METHOD = "chebyshev"
#: Chebyshev nodes per piece and uniform pieces over [0, r_f] (besides the splits at r_u, r_d).
FLY_NODES = 16
FLY_PIECES = 12
#: Picard sweeps: at most this many, until the largest update is below FLY_TOL (relative to V0, m0).
FLY_MAX_SWEEPS = 80
FLY_TOL = 1e-13
#: Kinks where the angle of attack reaches a bound: flags per scan round, tolerance (m), the
#: window (m) around a kink of the previous pass, at most this many repeated flights, until the
#: kinks move less than KINK_MOVE_M (m).
KINK_SCAN = 33
KINK_TOL_M = 1e-6
KINK_WINDOW_M = 100.0
KINK_PASSES = 3
KINK_MOVE_M = 1e-3
#: r_d values of the first batched scan of the repair (the bracket's ends included).
REPAIR_SCAN = 9
_ARC_THROTTLE = (0.0, 1.0, 0.0)

class SeedRepairError(RuntimeError):
    """The case's parameter set cannot be made periodic in the model asked for.

    Not an input error: the model settings are valid, but the published (near-periodic) set is
    too far from periodic in that model for the repair by r_d (:func:`repair_periodic`).  A
    solve turns it into a failed result (status ``SEED_NOT_PERIODIC``) instead of raising.

    Attributes
    ----------
    lo_m, hi_m : float
        The bracket of r_d searched (m).
    defect_lo, defect_hi : float
        V(r_f)/V(0) - 1 at r_d = ``lo_m`` and ``hi_m`` (same sign: no root between).
    """

    def __init__(self, lo_m: float, hi_m: float, defect_lo: float, defect_hi: float):
        self.lo_m, self.hi_m = float(lo_m), float(hi_m)
        self.defect_lo, self.defect_hi = float(defect_lo), float(defect_hi)
        super().__init__(f"no end of burn r_d in [{self.lo_m:.0f}, {self.hi_m:.0f}] m gives V(r_f) = V(0) "
                         f"(V(r_f)/V(0) - 1 is {self.defect_lo:+.3g} and {self.defect_hi:+.3g} at the two ends)")


@dataclass
class SeedTrajectory:
    """A parameterized trajectory sampled on a grid (SI; alpha in degrees).

    ``r`` (K,) is the range grid (it contains r_u and r_d twice: once as the end of an arc,
    once as the start of the next); ``arc`` (K,) the arc index of each sample.
    """

    params: dict
    r: np.ndarray
    arc: np.ndarray
    h: np.ndarray
    V: np.ndarray
    gamma: np.ndarray
    m: np.ndarray
    alpha_deg: np.ndarray
    s: np.ndarray
    mach: np.ndarray
    fuel_kg_m: np.ndarray
    J_kg_m: float
    mean_mach: float
    r_f: float
    converged: bool
    switches: np.ndarray  #: switching points (m), one per arc boundary


def rotate_to_burn(seed: SeedTrajectory, mass0_kg: float) -> SeedTrajectory:
    """The same periodic seed with r = 0 moved to the start of the burn (arcs: burn, coast).

    h, V, gamma, alpha are shifted; the mass is re-accumulated from ``mass0_kg`` with the
    shifted fuel flow (for a varying-mass seed it is then only approximately consistent).
    """
    r_u, r_d = seed.switches
    r_f = seed.r_f
    parts = [(seed.arc == 1, -r_u, 0), (seed.arc == 2, -r_u, 1), (seed.arc == 0, r_f - r_u, 1)]
    sel = [np.flatnonzero(c) for c, _, _ in parts]
    sel[2] = sel[2][1:]  # old r = 0 is the same point as old r = r_f
    idx = np.concatenate(sel)
    r = np.concatenate([seed.r[i] + sh for i, (_, sh, _) in zip(sel, parts)])
    arc = np.concatenate([np.full(i.size, a) for i, (_, _, a) in zip(sel, parts)])
    fuel = seed.fuel_kg_m[idx]
    m = mass0_kg - np.concatenate([[0.0], np.cumsum(0.5 * (fuel[1:] + fuel[:-1]) * np.diff(r))])
    return SeedTrajectory(dict(seed.params), r, arc, seed.h[idx], seed.V[idx], seed.gamma[idx], m,
                          seed.alpha_deg[idx], seed.s[idx], seed.mach[idx], fuel, seed.J_kg_m, seed.mean_mach,
                          r_f, seed.converged, np.array([r_d - r_u]))


def fly_profile(params: dict, cfg: ModelConfig, mass_varying: bool, mass0_kg: float,
                per_arc: int = 400) -> SeedTrajectory:
    """Fly a Table-5-style parameter set through the inverse dynamics.

    V (and m) are integrated along the profile by :data:`FLY_METHOD`: ``"chebyshev"``
    (:func:`_fly_chebyshev`, spectral Picard sweeps, interpolated at the samples) or ``"ivp"``
    (DOP853 per arc, rtol 1e-11).  The samples, and everything computed at them (alpha, gamma,
    Mach number, fuel flow, J, mean Mach number), are the same either way.

    Parameters
    ----------
    params : dict
        ``h_a_m, h_b_m, h_c_m, r_f_m, M0, r_u_m, r_d_m`` and optionally ``eta``; M0 is the
        Mach number at r = 0 (V0 = M0 a(h(0))).
    cfg : ModelConfig
    mass_varying : bool
    mass0_kg : float
    per_arc : int
        Samples per arc (uniform in range).

    Returns
    -------
    SeedTrajectory
        3 ``per_arc`` samples (K = 3 per_arc), arcs (coast, burn, coast).
    """
    if FLY_METHOD == "ivp":
        return _fly_ivp(params, cfg, mass_varying, mass0_kg, per_arc)
    if FLY_METHOD == "chebyshev":
        return _fly_chebyshev(params, cfg, mass_varying, mass0_kg, per_arc)
    raise ValueError(f"seed_flight.FLY_METHOD is {FLY_METHOD!r}; expected 'chebyshev' or 'ivp'")


def _profile_fn(pr: dict):
    """``r -> (h, dh/dr, d2h/dr2)`` of the set ``pr`` (Eq. 41, or Eq. 42 with ``eta``)."""
    return lambda r: harmonic_profile(r, pr["h_a_m"], pr["h_b_m"], pr["h_c_m"], pr["r_f_m"], pr.get("eta", 0.0))


def _arc_edges(pr: dict) -> list:
    """Arc boundaries [0, r_u, r_d, r_f] (m)."""
    return [0.0, pr["r_u_m"], pr["r_d_m"], pr["r_f_m"]]


def _initial_speed(pr: dict, cfg: ModelConfig) -> float:
    """V0 = M0 a(h(0)) (m/s)."""
    h0 = _profile_fn(pr)(0.0)[0]
    return pr["M0"] * float(air(h0, cfg)[1])


def _fly_ivp(params: dict, cfg: ModelConfig, mass_varying: bool, mass0_kg: float, per_arc: int) -> SeedTrajectory:
    """:func:`fly_profile` by DOP853 (rtol 1e-11, atol 1e-9), one ``solve_ivp`` per arc (the reference)."""
    pr = dict(params)
    prof = _profile_fn(pr)
    edges = _arc_edges(pr)
    state = np.array([_initial_speed(pr, cfg), mass0_kg])
    arcs, ok_all = [], True
    for j, s in enumerate(_ARC_THROTTLE):

        def rhs(r, y, s=s):
            h, dh, d2h = prof(r)
            m = y[1] if mass_varying else mass0_kg
            fp = inverse_dynamics(h, dh, d2h, y[0], m, s, cfg)[-1]
            dV, dm = rates_on_profile(fp, cfg)
            return [float(dV), float(dm) if mass_varying else 0.0]

        rr = np.linspace(edges[j], edges[j + 1], per_arc)
        sol = solve_ivp(rhs, (edges[j], edges[j + 1]), state, method="DOP853", rtol=1e-11, atol=1e-9,
                        t_eval=rr)
        ok_all &= bool(sol.success)
        state = sol.y[:, -1]
        arcs.append((rr, sol.y[0], sol.y[1] if mass_varying else np.full(rr.size, mass0_kg)))
    return _sampled_seed(pr, cfg, arcs, ok_all)


def _sampled_seed(pr: dict, cfg: ModelConfig, arcs, ok_all: bool) -> SeedTrajectory:
    """The :class:`SeedTrajectory` of the samples ``arcs``: per arc ``(r (k,), V (k,), m (k,))``.

    alpha, gamma, Mach number and fuel flow follow from the inverse dynamics at the samples;
    ``converged`` is ``ok_all`` and every sample's angle-of-attack solve converged.
    """
    prof = _profile_fn(pr)
    rows = []
    for j, ((rr, V, m), s) in enumerate(zip(arcs, _ARC_THROTTLE)):
        h, dh, d2h = prof(rr)
        al, gam, _, ok, fp = inverse_dynamics(h, dh, d2h, V, m, s, cfg)
        ok_all &= bool(np.all(ok))
        fuel = -rates_on_profile(fp, cfg)[1]
        rows.append((rr, np.full(rr.size, j), h, V, gam, m, al, np.full(rr.size, s), fp.mach, fuel))
    cat = [np.concatenate(c) for c in zip(*rows)]
    r, arc, h, V, gam, m, al, s, M, fuel = cat
    J = range_mean(r, fuel, arc)
    return SeedTrajectory(pr, r, arc, h, V, gam, m, al, s, M, fuel, J, range_mean(r, M, arc), pr["r_f_m"], ok_all,
                          np.array([pr["r_u_m"], pr["r_d_m"]]))


# ------------------------------------------------------------------------------------------
# the flown profile by Chebyshev-Gauss-Lobatto Picard sweeps (batched)
# ------------------------------------------------------------------------------------------
@dataclass
class _Flight:
    """The flown profile of a batch of B parameter sets on Chebyshev pieces (SI).

    ``edges`` (B, n_pc + 1) the piece boundaries (sorted; empty pieces allowed), ``r``, ``V``,
    ``m``, ``alpha_deg`` (B, n_pc, n) the nodes and the solution at them, ``throttle``
    (B, n_pc) each piece's, ``converged`` (B,) the sweeps converged with a positive, finite
    speed.
    """

    edges: np.ndarray
    r: np.ndarray
    throttle: np.ndarray
    V: np.ndarray
    m: np.ndarray
    alpha_deg: np.ndarray
    converged: np.ndarray
    kinks: list | None = None  #: ``(b, r, s)`` of the angle-of-attack bound kinks split at

    @property
    def V_end(self) -> np.ndarray:
        """V(r_f) (B,)."""
        return self.V[:, -1, -1]


def _param_rows(sets) -> np.ndarray:
    """Parameter sets (dicts) as rows (B, 8) in the order of :data:`.parameterized.params.NAMES`."""
    return np.array([[float(d.get(n, 0.0)) for n in PARAM_NAMES] for d in sets])


def _piece_edges(P: np.ndarray, cfg: ModelConfig, extra=None) -> np.ndarray:
    """Sorted piece boundaries (B, n_pc + 1): uniform, r_u, r_d, the layer crossings of the
    1976 standard (where its temperature has kinks) and ``extra`` (B, k)."""
    rf = P[:, PARAM_INDEX["r_f_m"]]
    parts = [rf[:, None] * np.linspace(0.0, 1.0, FLY_PIECES + 1), P[:, [PARAM_INDEX["r_u_m"], PARAM_INDEX["r_d_m"]]]]
    if cfg.atmosphere != "smooth":
        parts.append(layer_crossings(profile_of(P), rf, kink_levels(cfg))[0])
    if extra is not None:
        parts.append(extra)
    return np.sort(np.concatenate(parts, axis=1), axis=1)


def _fly_batch(P: np.ndarray, cfg: ModelConfig, mass_varying: bool, mass0_kg: float, extra=None) -> _Flight:
    """Fly the B sets ``P`` (B, 8) at once: V (and m) by Picard sweeps on Chebyshev-Gauss-Lobatto
    pieces (:data:`FLY_NODES` nodes each), the right-hand side :func:`inverse_dynamics` and
    :func:`rates_on_profile` at every node of every member; members frozen when their update is
    below :data:`FLY_TOL` (a batch gives the numbers of one-by-one flights)."""
    edges = _piece_edges(P, cfg, extra)
    t, S = _chebyshev(FLY_NODES)
    left, right = edges[:, :-1], edges[:, 1:]
    half = 0.5 * (right - left)
    r = left[..., None] + (t + 1.0) * half[..., None]
    mid = 0.5 * (left + right)
    ru, rd = P[:, [PARAM_INDEX["r_u_m"]]], P[:, [PARAM_INDEX["r_d_m"]]]
    s = np.broadcast_to((((mid >= ru) & (mid <= rd) & (right > left)).astype(float))[..., None], r.shape)
    h, dh, d2h = profile_of(P)(r)
    V0 = P[:, PARAM_INDEX["M0"]] * air(h[:, 0, 0], cfg)[1]
    V = np.broadcast_to(V0[:, None, None], r.shape).copy()
    m = np.full(r.shape, float(mass0_kg))
    alpha = inverse_dynamics(h, dh, d2h, V, m, s, cfg)[0]  # checks the altitudes

    def step(y, al, idx):
        Vi, mi = y
        al_new, _, _, ok, fp = inverse_dynamics(h[idx], dh[idx], d2h[idx], Vi, mi, s[idx], cfg, alpha0_deg=al,
                                                check=False)
        dV, dm = rates_on_profile(fp, cfg)
        V_new = V0[idx, None, None] + _cumulative(dV, half[idx], S)
        m_new = mass0_kg + _cumulative(dm, half[idx], S) if mass_varying else mi
        bad = ~np.all(Vi.reshape(idx.size, -1) > 0, axis=1)
        no_trim = ~np.all(ok.reshape(idx.size, -1), axis=1)
        return (V_new, m_new), al_new, bad, no_trim

    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):  # a failed member is flagged
        (V, m), alpha, conv, bad, _, _ = sweeps(step, (V, m), alpha, FLY_MAX_SWEEPS, FLY_TOL,
                                                (float(np.max(np.abs(V0))), float(mass0_kg)))
    return _Flight(edges, r, s[..., 0], V, m, alpha, conv & ~bad)


@functools.lru_cache(maxsize=4)
def _coefficient_map(n: int) -> np.ndarray:
    """(n, n) map from values at the n Chebyshev-Gauss-Lobatto nodes to Chebyshev coefficients."""
    t, _ = _chebyshev(n)
    return np.linalg.inv(_cheb.chebvander(t, n - 1))


def _interpolate(fl: _Flight, b: int, r) -> tuple:
    """V and m (K,) of member ``b`` at ranges ``r`` (K,), by the Chebyshev interpolant of the
    (non-empty) piece that holds each range."""
    r = np.asarray(r, float)
    e = fl.edges[b]
    full = np.flatnonzero(e[1:] > e[:-1])
    p = full[np.clip(np.searchsorted(e[full], r, side="right") - 1, 0, full.size - 1)]
    t = np.clip(2.0 * (r - e[p]) / (e[p + 1] - e[p]) - 1.0, -1.0, 1.0)
    T = _cheb.chebvander(t, FLY_NODES - 1)  # (K, n)
    C = _coefficient_map(FLY_NODES)
    return tuple(np.einsum("kn,kn->k", T, x[b][p] @ C.T) for x in (fl.V, fl.m))


def _at_bound(alpha_deg) -> np.ndarray:
    """Where the angle-of-attack solve stopped at a bound of [ALPHA_MIN_DEG, ALPHA_MAX_DEG] (bool)."""
    return (alpha_deg <= ALPHA_MIN_DEG) | (alpha_deg >= ALPHA_MAX_DEG)


def _bound_flags(fl: _Flight, P: np.ndarray, b: int, r, s, cfg: ModelConfig, mass_varying: bool,
                 mass0_kg: float) -> np.ndarray:
    """:func:`_at_bound` of member ``b``'s angle of attack at ranges ``r`` (k,) with throttle ``s``
    (k,), from the interpolated V and m (the inverse dynamics as in the sweeps)."""
    V, m = _interpolate(fl, b, r)
    h, dh, d2h = (x[0] for x in profile_of(P[b:b + 1])(np.asarray(r, float)[None]))
    m = m if mass_varying else np.full(V.shape, float(mass0_kg))
    return _at_bound(inverse_dynamics(h, dh, d2h, V, m, s, cfg, check=False)[0])


def _bound_brackets(fl: _Flight) -> list:
    """``(b, lo, hi, s)`` of every pair of neighbouring nodes of a piece where the angle of attack
    reaches or leaves a bound (the right-hand side has a kink between them)."""
    at = _at_bound(fl.alpha_deg)
    b, p, i = np.nonzero(at[..., 1:] != at[..., :-1])
    s = fl.throttle
    return [(bb, fl.r[bb, pp, ii], fl.r[bb, pp, ii + 1], s[bb, pp]) for bb, pp, ii in zip(b, p, i)]


def _refine_kink(fl: _Flight, P, b, lo, hi, s, cfg, mass_varying, mass0_kg) -> float | None:
    """The range in [lo, hi] where member ``b``'s angle of attack reaches or leaves its bound,
    by rounds of :data:`KINK_SCAN` flags (to :data:`KINK_TOL_M`); None if the flags agree at the ends."""
    flags = _bound_flags(fl, P, b, np.array([lo, hi]), np.full(2, s), cfg, mass_varying, mass0_kg)
    if flags[0] == flags[1]:
        return None
    while hi - lo > KINK_TOL_M:
        r = np.linspace(lo, hi, KINK_SCAN)
        f = _bound_flags(fl, P, b, r, np.full(r.size, s), cfg, mass_varying, mass0_kg)
        j = int(np.argmax(f != f[0]))
        lo, hi = r[j - 1], r[j]
    return 0.5 * (lo + hi)


def _fly(P: np.ndarray, cfg: ModelConfig, mass_varying: bool, mass0_kg: float) -> _Flight:
    """:func:`_fly_batch`, with the pieces also split where the angle of attack reaches or leaves
    its bound (the clipped inverse dynamics has a kink there: the damped P5 crest needs less
    than ALPHA_MIN_DEG): the kinks are located on the flight without them, then the flight is
    repeated with them as piece boundaries, at most :data:`KINK_PASSES` times, until they move
    less than :data:`KINK_MOVE_M`."""
    fl = _fly_batch(P, cfg, mass_varying, mass0_kg)
    brackets = _bound_brackets(fl)
    for _ in range(KINK_PASSES):
        found = [(b, _refine_kink(fl, P, b, lo, hi, s, cfg, mass_varying, mass0_kg), s) for b, lo, hi, s in brackets]
        found = [(b, k, s) for b, k, s in found if k is not None]
        if not found:
            return fl
        if fl.kinks is not None and _kinks_moved(fl.kinks, found) < KINK_MOVE_M:
            return fl
        fl = _fly_batch(P, cfg, mass_varying, mass0_kg, _kink_rows(found, P))
        fl.kinks = found
        brackets = [(b, k - KINK_WINDOW_M, k + KINK_WINDOW_M, s) for b, k, s in found]
    return fl


def _kink_rows(found: list, P: np.ndarray) -> np.ndarray:
    """Kink ranges as extra piece boundaries (B, k), padded with r_f."""
    B = P.shape[0]
    k = max(1, max(np.bincount([b for b, _, _ in found], minlength=B)))
    rows = np.tile(P[:, [PARAM_INDEX["r_f_m"]]], (1, k))
    col = np.zeros(B, int)
    for b, r, _ in found:
        rows[b, col[b]] = r
        col[b] += 1
    return rows


def _kinks_moved(old: list, new: list) -> float:
    """Largest move (m) of the kinks between two passes (inf if their number changed)."""
    if len(old) != len(new) or [b for b, _, _ in old] != [b for b, _, _ in new]:
        return np.inf
    return max(abs(a[1] - c[1]) for a, c in zip(old, new))


def _fly_chebyshev(params: dict, cfg: ModelConfig, mass_varying: bool, mass0_kg: float,
                   per_arc: int) -> SeedTrajectory:
    """:func:`fly_profile` by :func:`_fly` (one member), interpolated at the samples."""
    pr = dict(params)
    if not _ordered(pr):  # an arc of negative length: as the reference flies it
        return _fly_ivp(pr, cfg, mass_varying, mass0_kg, per_arc)
    fl = _fly(_param_rows([pr]), cfg, mass_varying, mass0_kg)
    edges = _arc_edges(pr)
    arcs = []
    for j in range(3):
        rr = np.linspace(edges[j], edges[j + 1], per_arc)
        V, m = _interpolate(fl, 0, rr)
        arcs.append((rr, V, m if mass_varying else np.full(rr.size, mass0_kg)))
    return _sampled_seed(pr, cfg, arcs, bool(fl.converged[0]))


# ------------------------------------------------------------------------------------------
# costates by least squares
# ------------------------------------------------------------------------------------------
def repair_periodic(params: dict, cfg: ModelConfig, mass_varying: bool, mass0_kg: float,
                    per_arc: int = 300):
    """Adjust r_d (end of the burn) until V(r_f) = V(0) along the profile (brentq, xtol 1e-6 m).

    With :data:`FLY_METHOD` ``"chebyshev"`` the set as given and :data:`REPAIR_SCAN` values of
    r_d across the bracket are flown as one batch (:func:`_fly`), and brentq then works in the
    scan's sub-interval where V(r_f)/V(0) - 1 changes sign (the lowest such); with ``"ivp"``
    every value is a :func:`fly_profile` of its own and brentq works on the whole bracket.

    Returns
    -------
    params : dict   the repaired set
    seed : SeedTrajectory
    defect_before : float   |M(r_f) - M(0)| of the unrepaired set

    Raises
    ------
    SeedRepairError
        No r_d in [r_d - 60 km, r_d + 120 km] closes the cycle (the set is too far from
        periodic in the model ``cfg``).
    """
    rd = params["r_d_m"]
    lo, hi = rd - 60e3, min(rd + 120e3, params["r_f_m"] - 1e3)
    if FLY_METHOD == "ivp":
        base = fly_profile(params, cfg, mass_varying, mass0_kg, per_arc)
        defect0 = abs(base.mach[-1] - base.mach[0])
        g = lambda r_d: _end_defect_ivp(dict(params, r_d_m=r_d), cfg, mass_varying, mass0_kg)  # noqa: E731
        glo, ghi = g(lo), g(hi)
        a, b = lo, hi
    else:
        scan = np.linspace(lo, hi, REPAIR_SCAN)
        d, defect = _end_defects(params, np.concatenate([[rd], scan]), cfg, mass_varying, mass0_kg)
        defect0, gs = abs(defect[0]), d[1:]
        glo, ghi = gs[0], gs[-1]
        a, b = lo, hi
        change = np.flatnonzero(gs[:-1] * gs[1:] <= 0)
        if change.size:
            a, b = scan[change[0]], scan[change[0] + 1]
        known = dict(zip(scan.tolist(), gs.tolist()))  # brentq starts at two scan points

        def g(r_d):
            if r_d in known:
                return known.pop(r_d)
            return _end_defects(params, [r_d], cfg, mass_varying, mass0_kg)[0][0]
    if not glo * ghi < 0:
        raise SeedRepairError(lo, hi, glo, ghi)
    rd_new = brentq(g, a, b, xtol=1e-6, rtol=1e-13)
    fixed = dict(params, r_d_m=rd_new)
    return fixed, fly_profile(fixed, cfg, mass_varying, mass0_kg, per_arc), defect0


def _end_defect_ivp(params: dict, cfg: ModelConfig, mass_varying: bool, mass0_kg: float) -> float:
    """V(r_f)/V(0) - 1 of one set by :func:`_fly_ivp` (2 samples per arc)."""
    s = _fly_ivp(params, cfg, mass_varying, mass0_kg, 2)
    return (s.V[-1] - s.V[0]) / s.V[0]


def _end_defects(params: dict, r_d_m, cfg: ModelConfig, mass_varying: bool, mass0_kg: float):
    """V(r_f)/V(0) - 1 and M(r_f) - M(0) (B,) of the set ``params`` with the ends of burn
    ``r_d_m`` (B,), flown as one batch (:func:`_fly`).  A value below r_u (an arc of negative
    length, which DOP853 flies backwards) is flown by :func:`_fly_ivp`, as the reference does."""
    r_d_m = np.asarray(r_d_m, float)
    sets = [dict(params, r_d_m=float(x)) for x in r_d_m]
    good = np.array([_ordered(s) for s in sets])
    V0, Vf = np.empty(r_d_m.size), np.empty(r_d_m.size)
    if good.any():
        fl = _fly(_param_rows([s for s, ok in zip(sets, good) if ok]), cfg, mass_varying, mass0_kg)
        V0[good], Vf[good] = fl.V[:, 0, 0], fl.V_end
    for i in np.flatnonzero(~good):
        s = _fly_ivp(sets[i], cfg, mass_varying, mass0_kg, 2)
        V0[i], Vf[i] = s.V[0], s.V[-1]
    prof = _profile_fn(params)
    a0, af = (float(air(prof(r)[0], cfg)[1]) for r in (0.0, params["r_f_m"]))
    return (Vf - V0) / V0, Vf / af - V0 / a0


def _ordered(pr: dict) -> bool:
    """0 <= r_u <= r_d <= r_f (the arcs the batched flight can fly)."""
    return 0.0 <= pr["r_u_m"] <= pr["r_d_m"] <= pr["r_f_m"]
