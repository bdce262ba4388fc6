"""Spring-mass-damper analogy (paper Eqs. 1–22, Table 2) and `shooting table2`."""
import json
import subprocess
import sys

import numpy as np
import pytest
from scipy.integrate import quad, solve_ivp

from shooting.errors import InputError
from shooting.problems import smd
from shooting.problems.smd.paper import TABLE2, TABLE2_COST_RTOL

ZETA = 0.10


def published(variant):
    r = TABLE2[variant]
    return smd.SMDParams(r["x0"], r["v0"], r["F"], r["tau_on"], r["tau_off"])


def reference_solution(p, zeta):
    """Independent numerical integration of Eq. (2) in τ (three arcs, tight tolerances)."""
    a = zeta / np.sqrt(1 - zeta**2)
    y, sols = [p.x0, p.v0], []
    for t0, t1, F in ((0, p.tau_on, 0.0), (p.tau_on, p.tau_off, p.F), (p.tau_off, 2 * np.pi, 0.0)):
        s = solve_ivp(lambda t, u, F=F: [u[1], F - 2 * a * u[1] - (1 + a * a) * u[0]], (t0, t1), y,
                      method="DOP853", rtol=1e-13, atol=1e-16, dense_output=True)
        y = s.y[:, -1]
        sols.append(s)
    return sols


# ----------------------------------------------------------------------------- model


@pytest.mark.parametrize("variant", ["x_periodic", "energy_ratio"])
@pytest.mark.parametrize("zeta", [0.05, 0.10, 0.15])
def test_table2_costs_within_2pct_of_paper(variant, zeta):
    ev = smd.evaluate(published(variant), zeta)
    assert abs(ev["cost"] / TABLE2[variant]["cost"] - 1) <= TABLE2_COST_RTOL


def test_cost_is_nearly_the_impulse_over_4pi():
    for v in ("x_periodic", "energy_ratio"):
        ev = smd.evaluate(published(v), ZETA)
        assert abs(ev["cost"] / ev["cost_impulse_approx"] - 1) < 5e-3


@pytest.mark.parametrize("zeta", [0.0, 0.1, 0.4])
def test_exact_integration_matches_solve_ivp(zeta):
    p = smd.SMDParams(2.0e-3, 1.0e-3, 6.626e-3, 1.3, 2.9)
    sols = reference_solution(p, zeta)
    xf, vf = smd.propagate(p.x0, p.v0, p.F, p.tau_on, p.tau_off, zeta)
    assert np.allclose([xf, vf], sols[-1].y[:, -1], rtol=0, atol=1e-13)
    tr = smd.trajectory(p, zeta, n=200)
    # dense states, arc by arc (the grid repeats τ_on and τ_off, once on each side)
    k1 = np.flatnonzero(tr["tau"] == p.tau_on)[0]
    k2 = np.flatnonzero(tr["tau"] == p.tau_off)[-1]
    for sl, s in ((slice(0, k1 + 1), sols[0]), (slice(k1 + 1, k2), sols[1]), (slice(k2, None), sols[2])):
        assert np.allclose(s.sol(tr["tau"][sl]), [tr["x"][sl], tr["v"][sl]], rtol=0, atol=1e-12)
    J_ref = quad(lambda t: p.F / (sols[1].sol(t)[1] + 2), p.tau_on, p.tau_off, epsabs=1e-16, epsrel=1e-13)[0]
    assert smd.cost(p.x0, p.v0, p.F, p.tau_on, p.tau_off, zeta) == pytest.approx(J_ref / (2 * np.pi), rel=1e-11)


def test_batched_cost_equals_one_by_one():
    rng = np.random.default_rng(0)
    x0 = rng.uniform(1e-3, 5e-3, 7)
    ton = rng.uniform(0, 3, 7)
    toff = ton + rng.uniform(0, 3, 7)
    J = smd.cost(x0, 0.0, 6.626e-3, ton, toff, ZETA)
    one = [smd.cost(x0[i], 0.0, 6.626e-3, ton[i], toff[i], ZETA) for i in range(7)]
    assert J.shape == (7,) and np.array_equal(J, np.array(one))


@pytest.mark.parametrize("zeta", [0.02, 0.1, 0.3, 0.7])
def test_free_response_energy_ratio_equal_at_0_and_2pi(zeta):
    """Eq. (14): unforced, K.E./P.E. is the same at τ = 0 and 2π (state scales by e^{-2πa})."""
    rng = np.random.default_rng(1)
    A, phi = rng.uniform(1e-3, 1e-2, 5), rng.uniform(-1.5, 1.5, 5)
    a = zeta / np.sqrt(1 - zeta**2)
    x0, v0 = A * np.cos(phi), A * (np.sin(phi) - a * np.cos(phi))   # x = A e^{-aτ} cos(τ - φ), Eq. (6)
    xf, vf = smd.propagate(x0, v0, 0.0, 0.0, 0.0, zeta)
    assert np.allclose([xf, vf], np.exp(-2 * np.pi * a) * np.array([x0, v0]), rtol=1e-12, atol=0)
    er0, erf = smd.energy_ratio(x0, v0, zeta), smd.energy_ratio(xf, vf, zeta)
    assert np.allclose(er0, erf, rtol=1e-10)
    # the correct nondimensional form of Eq. (14): (1 - ζ²)(sin φ - a cos φ)² / cos² φ
    assert np.allclose(er0, (1 - zeta**2) * (np.sin(phi) - a * np.cos(phi)) ** 2 / np.cos(phi) ** 2, rtol=1e-12)
    # forced motion does not keep it (the published energy_ratio set breaks Eq. 22)
    assert abs(smd.evaluate(published("energy_ratio"), zeta)["energy_ratio_defect"]) > 1e-3


def test_energy_ratio_is_physical_ke_over_pe():
    """(1-ζ²)v²/x² equals m ẋ²/(k x²) in dimensional variables (Eqs. 11, 17–18)."""
    zeta, wn, g = 0.2, 3.0, 9.80665
    wd = wn * np.sqrt(1 - zeta**2)
    x_nd, v_nd = 2e-3, 5e-4
    x, xdot = x_nd * g / wd**2, v_nd * g / wd          # x = x_nd g/ω_d², ẋ = ω_d d/dτ (x)
    assert smd.energy_ratio(x_nd, v_nd, zeta) == pytest.approx(xdot**2 / (wn**2 * x**2), rel=1e-14)


# ----------------------------------------------------------------------------- optimization


@pytest.mark.parametrize("variant", ["x_periodic", "state_periodic", "energy_ratio"])
def test_optima_satisfy_constraints(variant):
    start = published("energy_ratio" if variant == "energy_ratio" else "x_periodic")
    res = smd.optimize(variant, start, ZETA)
    assert res.success, res.message
    d = res.defects
    assert abs(d["x_defect"]) <= 1e-8 or variant == "energy_ratio"
    if variant == "state_periodic":
        assert abs(d["v_defect"]) <= 1e-8
    if variant == "energy_ratio":
        assert abs(d["energy_ratio_defect"]) <= 1e-8
    assert res.defect <= 1e-8 and res.kkt_residual <= 1e-8
    assert 0 <= res.params.tau_on <= res.params.tau_off <= 2 * np.pi


def test_x_periodic_optimum_and_its_properties():
    pub = published("x_periodic")
    res = smd.optimize("x_periodic", pub, ZETA)
    a = ZETA / np.sqrt(1 - ZETA**2)
    centre = 0.5 * (res.params.tau_on + res.params.tau_off)
    assert centre == pytest.approx(2 * np.pi - np.arctan(1 / a), abs=5e-3)   # impulse optimum
    assert abs(res.defects["v_defect"]) < 1e-5 < abs(smd.evaluate(pub, ZETA)["v_defect"])  # ~state-periodic
    assert abs(res.cost / TABLE2["x_periodic"]["cost"] - 1) <= TABLE2_COST_RTOL
    assert res.active_bounds == [] and res.params.x0 == pub.x0
    # never worse than a feasible published point: at the ζ that closes the published set exactly
    zf = smd.fit_zeta(pub)
    assert 0.095 < zf < 0.105
    assert abs(smd.evaluate(pub, zf, "x_periodic")["defect"]) < 1e-12
    assert smd.optimize("x_periodic", pub, zf).cost <= smd.evaluate(pub, zf)["cost"]
    # and no worse than the published set repaired to exact periodicity
    rep = smd.repair("x_periodic", pub, ZETA)
    assert rep["ok"] and smd.evaluate(rep["params"], ZETA, "x_periodic")["defect"] < 1e-14
    assert res.cost <= smd.evaluate(rep["params"], ZETA)["cost"]


def test_x0_free_runs_to_its_bound_and_says_so():
    res = smd.optimize("x_periodic", published("x_periodic"), ZETA, free=("x0", "tau_on", "tau_off"))
    assert res.success and res.params.x0 == pytest.approx(smd.X0_BOUNDS[0])
    assert any("x0 at lower bound" in s for s in res.active_bounds) and res.notes


def test_energy_ratio_optimum_is_degenerate_and_says_so():
    pub = published("energy_ratio")
    rep = smd.repair("energy_ratio", pub, ZETA)
    assert rep["ok"] and smd.evaluate(rep["params"], ZETA, "energy_ratio")["defect"] < 1e-14
    assert rep["params"].tau_off - rep["params"].tau_on == pytest.approx(pub.tau_off - pub.tau_on)
    assert abs(smd.evaluate(rep["params"], ZETA)["cost"] / TABLE2["energy_ratio"]["cost"] - 1) <= TABLE2_COST_RTOL
    res = smd.optimize("energy_ratio", pub, ZETA)
    assert res.success and res.cost < 1e-12
    assert "tau_off - tau_on >= 0 (no force)" in res.active_bounds
    assert any("degenerate" in n for n in res.notes)


class Recorder:
    def __init__(self):
        self.events = []

    def start(self, info):
        self.events.append(("start", info))

    def iterate(self, record):
        self.events.append(("iterate", record))

    def log(self, level, text):
        self.events.append(("log", text))

    def finish(self, final):
        self.events.append(("finish", final))


def test_optimizer_emits_telemetry():
    rec, rec2 = Recorder(), Recorder()
    res = smd.optimize("x_periodic", published("x_periodic"), ZETA, sinks=[rec, rec2])
    kinds = [k for k, _ in rec.events]
    assert kinds[0] == "start" and kinds[-1] == "finish" and kinds.count("iterate") >= 2
    assert rec.events == rec2.events
    info = rec.events[0][1]
    assert info["solver"] == "smd.optimize" and info["state_names"] == ["x_nd", "v_nd"]
    its = [r for k, r in rec.events if k == "iterate"]
    assert [r["iteration"] for r in its] == list(range(len(its)))
    for key in ("objective", "constraint_violation", "residual_norm", "wall_time_s"):
        assert all(np.isfinite(r[key]) for r in its)
    assert its[-1]["constraint_violation"] < 1e-8
    fin = rec.events[-1][1]
    assert fin["success"] == res.success and fin["objective"] == res.cost
    assert fin["trajectory"]["y"].shape[0] == 2


def test_failed_solve_reports_status_not_raise():
    bad = smd.SMDParams(5.0, 0.0, 6.626e-3, 1.0, 1.5)       # |ẋ| > 2 on the on-arc: cost pole
    assert smd.evaluate(bad, ZETA)["cost"] == np.inf
    rec = Recorder()
    res = smd.optimize("x_periodic", bad, ZETA, sinks=rec)
    assert not res.success and res.status == 1 and "x0" in res.message
    assert rec.events[-1][0] == "finish" and rec.events[-1][1]["success"] is False
    res = smd.optimize("x_periodic", published("x_periodic"), ZETA, maxiter=1)
    assert not res.success and res.status == 9 and "maxiter" in res.message
    # heavy damping: F_nd/(1+a²) < x0, one pulse cannot restore x(0); reported, not raised
    assert not smd.repair("x_periodic", published("x_periodic"), 0.9)["ok"]
    res = smd.optimize("x_periodic", published("x_periodic"), 0.9)
    assert not res.success and res.defect > 1e-8 and res.message


@pytest.mark.parametrize("call, field", [
    (lambda: smd.SMDParams(1e-3, 0.0, 1e-3, 2.0, 1.0), "tau_off"),
    (lambda: smd.SMDParams(1e-3, 0.0, 1e-3, -0.1, 1.0), "tau_on"),
    (lambda: smd.SMDParams(float("nan")), "x0"),
    (lambda: smd.damping_coefficients(1.0), "zeta"),
    (lambda: smd.optimize("x_periodic", published("x_periodic"), -0.1), "zeta"),
    (lambda: smd.optimize("periodic", published("x_periodic")), "variant"),
    (lambda: smd.optimize("x_periodic", published("x_periodic"), free=("F",)), "free"),
])
def test_bad_input_names_the_field(call, field):
    with pytest.raises(InputError) as e:
        call()
    assert e.value.field == field and "\n" not in str(e.value)


# ----------------------------------------------------------------------------- CLI


def cli(*args):
    p = subprocess.run([sys.executable, "-m", "shooting", "table2", *args], capture_output=True, text=True)
    return p.returncode, p.stdout, p.stderr


def test_cli_table2_json(tmp_path):
    rc, out, err = cli("--json", "--out", str(tmp_path), "--quiet")
    assert rc == 0, err
    d = json.loads(out)
    assert {"zeta", "variants", "zeta_sensitivity", "zeta_fit_x_periodic", "notes", "files"} <= set(d)
    for v in ("x_periodic", "energy_ratio"):
        r = d["variants"][v]
        assert {"paper", "published", "repaired", "optimum"} <= set(r)
        assert r["paper"]["cost"] == TABLE2[v]["cost"]                       # reference, labelled
        assert r["published"]["cost"] != r["paper"]["cost"]                  # computed, not copied
        assert r["published"]["cost_within_tol"] is True
        for k in ("cost", "cost_diff_rel_vs_paper", "defect", "params"):
            assert k in r["published"] and k in r["optimum"]
        assert r["optimum"]["success"] is True and r["optimum"]["defect"] <= 1e-8
    for name in ("table2.json", "table2.csv", "fig2.png", "fig3.png"):
        f = tmp_path / name
        assert f.exists() and f.stat().st_size > 0
    assert (tmp_path / "fig2.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert json.loads((tmp_path / "table2.json").read_text())["zeta"] == 0.1


def test_cli_table2_text_and_zeta():
    rc, out, err = cli("--zeta", "0.12", "--no-out")
    assert rc == 0, err
    assert "paper (ref)" in out and "diff vs paper" in out and "zeta = 0.12" in out
    assert "table2 x_periodic optimum: done" in err                             # progress on stderr


@pytest.mark.parametrize("z", ["1.5", "-1", "x"])
def test_cli_bad_zeta_exit_2(z):
    rc, out, err = cli("--zeta", z, "--no-out")
    assert rc == 2 and out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "--zeta" in lines[0] and "[0, 1)" in lines[0] and "Traceback" not in err


def test_cli_table2_writes_telemetry(tmp_path):
    from logging_tools import load

    m, r = tmp_path / "t2.mcap", tmp_path / "t2.rrd"
    rc, out, err = cli("--json", "--no-out", "--quiet", "--mcap", str(m), "--rrd", str(r))
    assert rc == 0, err
    json.loads(out)                                                          # stdout stays one JSON object
    rec = load(m)
    assert rec.complete and len(rec.runs) == 3                               # x_periodic, state_periodic, energy_ratio
    assert all(run.final["success"] for run in rec.runs)
    assert r.stat().st_size > 0
