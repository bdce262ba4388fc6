"""The seeds of the exact TPBVP by Chebyshev Picard sweeps against the DOP853 reference.

``seed_flight.FLY_METHOD = "chebyshev"`` (the default) must build the seed that ``"ivp"`` builds: the same
repaired r_d, the same sample grid and fields, values to ~1e-9.  The reference's own error
(DOP853 at rtol 1e-11) is ~1e-10 in V and ~3e-4 m in the repaired r_d (its V(r_f) carries
~4e-11 over a slope of 1.4e-7 per metre of r_d), so r_d is compared to 1e-3 m.
"""
from __future__ import annotations

import contextlib

import numpy as np
import pytest

from shooting.models.config import DEFAULT
from shooting.models.dynamics import ALPHA_MIN_DEG
from shooting.problems.cases import case_config
from shooting.problems.cruise import seed as S
from shooting.problems.cruise import seed_flight as F
from shooting.problems.cruise.cases import CASES

FIELDS = ("r", "arc", "h", "V", "gamma", "m", "alpha_deg", "s", "mach", "fuel_kg_m", "switches")
REL = 1e-9  #: V, m, Mach number, fuel flow, J, mean Mach number: relative
ANGLE_REL = 2e-9  #: alpha, gamma: of their largest magnitude along the seed
R_D_TOL_M = 1e-3


@contextlib.contextmanager
def method(name):
    old = F.FLY_METHOD
    F.FLY_METHOD = name
    try:
        yield
    finally:
        F.FLY_METHOD = old


def case_model(name, **options):
    case = CASES[name]
    return case, case_config(case.seed_case, DEFAULT).replace(atmosphere="smooth", **options)


def both(name, **options):
    """``prepare_seed`` of case ``name`` by the reference and by the fast method."""
    case, cfg = case_model(name, **options)
    out = {}
    for m in ("ivp", "chebyshev"):
        with method(m):
            out[m] = S.prepare_seed(case, cfg, None, cfg.vehicle.mass0_kg)
    return out["ivp"], out["chebyshev"]


def assert_same_seed(ref, new):
    (p_ref, s_ref, d_ref), (p_new, s_new, d_new) = ref, new
    assert set(p_ref) == set(p_new)
    assert abs(p_new["r_d_m"] - p_ref["r_d_m"]) < R_D_TOL_M
    for k in p_ref:
        if k != "r_d_m":
            assert p_new[k] == p_ref[k]
    for f in FIELDS:
        a, b = getattr(s_ref, f), getattr(s_new, f)
        assert a.shape == b.shape, f
    np.testing.assert_array_equal(s_new.arc, s_ref.arc)
    np.testing.assert_array_equal(s_new.s, s_ref.s)
    np.testing.assert_allclose(s_new.r, s_ref.r, rtol=REL, atol=R_D_TOL_M)
    np.testing.assert_allclose(s_new.switches, s_ref.switches, rtol=0, atol=R_D_TOL_M)
    for f in ("V", "m", "mach", "h"):
        np.testing.assert_allclose(getattr(s_new, f), getattr(s_ref, f), rtol=REL, atol=0, err_msg=f)
    fuel_scale = np.max(np.abs(s_ref.fuel_kg_m))
    assert np.max(np.abs(s_new.fuel_kg_m - s_ref.fuel_kg_m)) <= REL * fuel_scale
    for f in ("alpha_deg", "gamma"):
        a, b = getattr(s_ref, f), getattr(s_new, f)
        assert np.max(np.abs(b - a)) <= ANGLE_REL * np.max(np.abs(a)), f
    assert s_new.J_kg_m == pytest.approx(s_ref.J_kg_m, rel=REL)
    assert s_new.mean_mach == pytest.approx(s_ref.mean_mach, rel=REL)
    assert s_new.r_f == s_ref.r_f
    assert s_new.converged == s_ref.converged
    assert abs(d_new - d_ref) <= REL * np.max(s_ref.mach)  # |M(r_f) - M(0)|: a difference of Mach numbers


@pytest.mark.parametrize("name", list(CASES))
def test_fast_seed_is_the_reference_seed(name):
    ref, new = both(name)
    assert_same_seed(ref, new)
    seed = new[1]
    assert seed.r.size == 3 * (300 if CASES[name].kind == "periodic" else 400)
    if CASES[name].kind == "periodic":  # repaired: V(r_f) = V(0) to the root's tolerance
        assert abs(seed.V[-1] / seed.V[0] - 1.0) < 1e-12
    else:  # the damped crest needs less than the bound: the kink the fast flight splits at
        assert np.any(seed.alpha_deg == ALPHA_MIN_DEG) and not seed.converged


@pytest.mark.parametrize("name, options", [("periodic-P3", dict(isp_s=1720.0)),
                                           ("periodic-P2", dict(gravity="constant"))])
def test_fast_seed_with_a_model_option(name, options):
    ref, new = both(name, **options)
    assert_same_seed(ref, new)
    case, cfg = case_model(name)
    base = S.prepare_seed(case, cfg)  # the option does change the seed
    assert abs(new[1].J_kg_m / base[1].J_kg_m - 1.0) > 1e-4


def test_a_set_that_cannot_be_repaired_raises_both_ways():
    case, cfg = case_model("periodic-P4", thrust_prefactor="factor")
    errors = {}
    for m in ("ivp", "chebyshev"):
        with method(m), pytest.raises(S.SeedRepairError) as info:
            S.prepare_seed(case, cfg)
        errors[m] = info.value
    a, b = errors["ivp"], errors["chebyshev"]
    assert (b.lo_m, b.hi_m) == (a.lo_m, a.hi_m)
    assert b.defect_lo == pytest.approx(a.defect_lo, rel=1e-7)
    assert b.defect_hi == pytest.approx(a.defect_hi, rel=1e-7)
    assert a.defect_lo * a.defect_hi > 0 and b.defect_lo * b.defect_hi > 0
    assert str(b) == str(a)


def test_layer_crossings_of_the_1976_standard():
    """Under the tabulated standard (the seed J of the re-solves) the flight is split at the layer
    crossings: converged in the grid (doubled pieces change nothing) and within the reference's
    error (DOP853 loses ~1e-8 at the kinks)."""
    case, smooth = case_model("periodic-P1")
    cfg = smooth.replace(atmosphere="us1976")
    params, _, _ = S.prepare_seed(case, smooth)
    fly = lambda: S.fly_profile(params, cfg, False, cfg.vehicle.mass0_kg)  # noqa: E731
    new = fly()
    old_pieces = F.FLY_PIECES
    F.FLY_PIECES = 2 * old_pieces
    try:
        finer = fly()
    finally:
        F.FLY_PIECES = old_pieces
    np.testing.assert_allclose(finer.V, new.V, rtol=1e-13)
    with method("ivp"):
        ref = fly()
    np.testing.assert_allclose(new.V, ref.V, rtol=3e-8)
    assert new.J_kg_m == pytest.approx(ref.J_kg_m, rel=3e-9)


def test_a_batch_gives_the_one_by_one_flights():
    case, cfg = case_model("periodic-P3")
    params = S.seed_params(case)
    r_d = params["r_d_m"] + np.array([-30e3, 0.0, 45e3])
    g_batch, dM_batch = F._end_defects(params, r_d, cfg, True, cfg.vehicle.mass0_kg)
    for i, x in enumerate(r_d):
        g, dM = F._end_defects(params, [x], cfg, True, cfg.vehicle.mass0_kg)
        assert g[0] == pytest.approx(g_batch[i], rel=1e-12, abs=1e-15)
        assert dM[0] == pytest.approx(dM_batch[i], rel=1e-12, abs=1e-14)
    assert np.all(np.diff(g_batch) > 0)  # a longer burn ends faster


def test_memo_returns_copies(monkeypatch):
    monkeypatch.setattr(S, "SEED_MEMO_SIZE", 2)
    S.clear_seed_memo()
    try:
        case, cfg = case_model("damped-P5")
        first = S.prepare_seed(case, cfg)
        first[1].V[:] = 0.0
        first[0]["M0"] = 0.0
        second = S.prepare_seed(case, cfg)
        assert second[1].V[0] > 0 and second[0]["M0"] > 6
        assert len(S._SEED_MEMO) == 1
        with method("ivp"):  # another method is another key
            S.prepare_seed(case, cfg)
        assert len(S._SEED_MEMO) == 2
    finally:
        S.clear_seed_memo()


def test_unknown_method_is_refused():
    case, cfg = case_model("damped-P5")
    with method("euler"), pytest.raises(ValueError, match="FLY_METHOD"):
        S.fly_profile(S.seed_params(case), cfg, True, cfg.vehicle.mass0_kg)
