"""Parameterized optimization (P1-P5): repair, optima from cached seeds, telemetry, table5."""
import io
import json
from contextlib import redirect_stdout
from types import SimpleNamespace

import numpy as np
import pytest

from shooting.cli import main
from shooting.errors import InputError
from shooting.problems import parameterized as pz
from shooting.problems.paper import TABLE5

CASES = ["P1", "P2", "P3", "P4", "P5"]
SEEDS = pz.load_seeds()


@pytest.mark.parametrize("case", CASES)
@pytest.mark.parametrize("mode", pz.MODES)
def test_cached_optimum_satisfies_constraints_and_kkt(case, mode):
    p = SEEDS[case][mode]
    chk = pz.check_optimum(case, p, fixed=("M0",) if mode == "fixed_M0" else ())
    assert abs(chk["constraint"]) <= 1e-8
    assert chk["mach_min"] >= 6.0 and chk["alpha_margin_deg"] >= 0.0
    assert chk["inside_envelope"]
    assert chk["residual"] <= 1e-6, chk
    assert chk["sign_ok"], chk["multipliers"]
    if chk["kink"]:  # on the kink of a(h): a minimum on both sides
        assert chk["kink_test"]["ok"]


@pytest.mark.parametrize("case", CASES)
def test_optimum_never_worse_than_repaired_published(case):
    rep = pz.repair(case, pz.published_params(case))
    assert rep["ok"] and abs(rep["constraint"]) < 1e-9
    J_rep = pz.evaluate_batch(rep["params"], case).J_kg_m[0]
    J_opt = pz.evaluate_batch(SEEDS[case]["envelope"], case).J_kg_m[0]
    assert J_opt <= J_rep


def test_repair_changes_only_its_variable():
    pub = pz.published_params("P1")
    rep = pz.repair("P1", pub)
    changed = [k for k in pub if rep["params"][k] != pub[k]]
    assert changed == ["r_d_m"] == [rep["variable"]]
    ev = pz.evaluate_batch(rep["params"], "P1")
    assert abs(ev.mach_defect[0]) < 1e-9
    # exactly periodic: the energy-corrected J equals J
    assert ev.energy_corrected_J_kg_m[0] == pytest.approx(ev.J_kg_m[0], rel=1e-8)


def test_repair_reports_failure():
    rep = pz.repair("P1", pz.published_params("P1"), variable="h_b_m", bracket=(-753.0, -700.0))
    assert not rep["ok"] and "no sign change" in rep["message"]


def _recorder():
    """A sink that keeps (event, payload) pairs."""
    events = []
    return SimpleNamespace(events=events, **{k: (lambda *a, k=k: events.append((k, a[-1])))
                                            for k in ("start", "iterate", "log", "finish")})


def test_optimize_reproduces_seed_and_emits_telemetry():
    rec = _recorder()
    rep = pz.repair("P1", pz.published_params("P1"))
    res = pz.optimize("P1", rep["params"], fixed=("M0",), sinks=rec)
    assert res.success and res.status == 0
    assert res.J_kg_m == pytest.approx(pz.evaluate_batch(SEEDS["P1"]["fixed_M0"], "P1").J_kg_m[0], rel=1e-8)
    assert res.params["M0"] == 14.82 and "M0" in res.fixed
    assert "h_a_m >= 0" in res.active_bounds and res.kkt_residual < 1e-6
    kinds = [e[0] for e in rec.events]
    assert kinds[0] == "start" and kinds[-1] == "finish" and kinds.count("iterate") >= res.nit
    info = rec.events[0][1]
    assert info["state_names"] == pz.STATE_NAMES and info["x_name"] == "range_m"
    it = rec.events[1][1]
    assert {"iteration", "residual_norm", "objective", "constraint_violation"} <= set(it)
    fin = rec.events[-1][1]
    assert fin["success"] and fin["trajectory"]["y"].shape[0] == len(pz.STATE_NAMES)
    assert fin["trajectory"]["x"].shape == fin["trajectory"]["y"][0].shape


def test_p5_optimum_is_a_zero_fuel_glide():
    res = pz.optimize("P5", pz.repair("P5", pz.published_params("P5"))["params"])
    assert res.success and res.J_kg_m == 0.0
    assert any("zero-fuel glide" in n for n in res.notes)
    assert res.evaluation["energy_corrected_J_kg_m"] > 0  # the energy it draws down is not free


def test_parameterized_optimum_seed_has_dense_arrays():
    s = pz.parameterized_optimum("P3", "fixed_M0")
    assert s["source"] == "cache"
    tr = s["trajectory"]
    for a in ("r_m", "h_m", "V_m_s", "gamma_rad", "mass_kg", "alpha_deg", "throttle"):
        assert getattr(tr, a).shape == tr.r_m.shape
    assert tr.mass_kg[-1] < tr.mass_kg[0]  # P3: mass varies
    assert abs(s["summary"]["mach_defect"]) < 1e-8


def test_envelope_validation():
    with pytest.raises(InputError):
        pz.envelope_for("P1", {}, {"M0": (16.0, 6.0)})
    with pytest.raises(InputError):
        pz.envelope_for("P1", {}, {"r_u_m": (0.0, 1.0)})
    with pytest.raises(InputError):
        pz.optimize("P1", fixed=("bogus",))


def test_table5_json_keys_and_paper_reference():
    buf = io.StringIO()
    with redirect_stdout(buf):
        rc = main(["table5", "--cases", "P5", "--json", "--no-out", "--quiet"])
    assert rc == 0
    res = json.loads(buf.getvalue())
    r = res["P5"]
    for key in ("published", "repaired", "optimum", "steady"):
        for k in ("params", "J_kg_m", "periodicity_defect", "energy_corrected_J_kg_m", "savings_pct"):
            assert k in r[key], (key, k)
    for k in ("success", "kkt_residual", "active_bounds"):
        assert k in r["optimum"]
    assert set(r["published"]["params"]) == set(pz.NAMES)
    assert r["paper"]["J_p_kg_m"] == TABLE5["P5"]["J_p_kg_m"]  # reference, labelled as such
    assert r["optimum"]["J_kg_m"] == 0.0
    assert any("glide" in n for n in res["notes"])
    assert "M0" in res["envelope"]


def test_table5_bad_bound_exits_2(capsys):
    assert main(["table5", "--bound", "M0=six", "--no-out", "--quiet"]) == 2
    assert "--bound" in capsys.readouterr().err


@pytest.mark.parametrize("bound", [{"h_c_m": (-1e9, 1e9)}, {"M0": (3.0, 15.0)}, {"r_f_m": (-1.0, 1e6)},
                                   {"h_a_m": (0.0, 1e6)}])
def test_envelope_outside_model_range_is_input_error(bound):
    """Bounds outside the model's validity (0-86 km, Mach >= 6, r_f > 0) are rejected up front."""
    with pytest.raises(InputError, match="outside the model's range"):
        pz.envelope_for("P1", {}, bound)


def test_kkt_of_non_finite_gradients_reports_failure(monkeypatch):
    """A point where the model gives NaN gradients yields an infinite KKT residual, no exception."""
    from shooting.problems.parameterized.problem import Problem
    p = SEEDS["P1"]["envelope"]
    env = pz.envelope_for("P1", p)
    pb = Problem("P1", p, pz.FREE["P1"], env, None, {}, 1e-5)
    x = np.clip(pb.x_of(pz.as_params(p)[0]), 0.0, 1.0)
    good = pz.kkt(pb, x)
    assert np.isfinite(good["residual"])
    monkeypatch.setattr(pb, "gradients", lambda x, D=None: np.full((4, x.size), np.nan))
    bad = pz.kkt(pb, x)
    assert bad["residual"] == np.inf and not bad["sign_ok"]


@pytest.mark.parametrize("args,field", [
    (["--bound", "h_c_m=-1e9:1e9"], "--bound h_c_m"),
    (["--bound", "M0=16:6"], "--bound M0"),
    (["--bound", "foo=1:2"], "--bound"),
    (["--bound", "M0=6"], "--bound"),
    (["--cases", ","], "--cases"),
    (["--cases", "P1,P9"], "--cases"),
    (["--maxiter", "0"], "--maxiter"),
])
def test_table5_bad_input_one_line_with_range(args, field, capsys):
    assert main(["table5", *args, "--no-out", "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and field in err and "(allowed:" in err, err
