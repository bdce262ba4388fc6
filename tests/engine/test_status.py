"""The status vocabulary of the engine, the scipy status adapter and the telemetry options."""
import importlib

import numpy as np
import pytest

from shooting.engine import MESSAGES, ROOT_METHODS, STATUS_NAMES, Status, Telemetry, solve_bvp, solve_periodic
from shooting.engine._root import SCIPY_STATUS, status_of
from shooting.errors import InputError

import engine_problems as ex
from engine_support import RecordingSink
from engine_support import legacy  # noqa: E402

solve_bvp = legacy(solve_bvp)  # these tests check the method at tight tolerances (LEGACY)
solve_periodic = legacy(solve_periodic)  # these tests check the method at tight tolerances (LEGACY)


def test_status_values_are_those_of_the_results_and_sinks():
    assert {s.name: int(s) for s in Status} == {
        "INTERNAL_ERROR": -2, "INTERRUPTED": -1, "CONVERGED": 0, "MAX_NODES": 1, "SINGULAR": 2,
        "BC_NOT_SATISFIED": 3, "MAX_ITER": 4, "NO_PROGRESS": 5, "INTEGRATION_FAILED": 6, "NONFINITE": 7,
        "EXCEPTION": 8, "CORRECTOR_STOPPED": 9}
    assert set(MESSAGES) == set(Status) and set(STATUS_NAMES) == set(Status)
    assert STATUS_NAMES[Status.MAX_ITER] == STATUS_NAMES[4] == "max_iter"


def test_result_status_is_a_plain_int(sink):
    res = solve_bvp(**ex.kepler(0.5).args(True), max_iter=2, sinks=sink, fallback=False)
    assert res.status == Status.MAX_ITER and type(res.status) is int
    assert res.status_name == "max_iter"
    assert type(sink.of("finish")[0]["status"]) is int


def test_internal_error_finishes_the_sink_and_propagates():
    class Failing(RecordingSink):
        def iterate(self, record):
            raise RuntimeError("sink broke")

    sink = Failing()
    with pytest.raises(RuntimeError, match="sink broke"):
        solve_bvp(**ex.bratu(1.0).args(True), sinks=sink)
    final = sink.of("finish")[0]
    assert final["status"] == Status.INTERNAL_ERROR == -2 and not final["success"]
    assert "sink broke" in final["message"]


@pytest.mark.parametrize("method, code, status", [
    ("hybr", 2, Status.MAX_ITER), ("hybr", 4, Status.NO_PROGRESS), ("hybr", 5, Status.NO_PROGRESS),
    ("hybr", 1, Status.NO_PROGRESS), ("lm", 5, Status.MAX_ITER), ("lm", 2, Status.NO_PROGRESS),
    ("krylov", 2, Status.MAX_ITER), ("broyden1", 1, Status.NO_PROGRESS), ("df-sane", None, Status.NO_PROGRESS),
])
def test_scipy_status_codes_map_to_ours(method, code, status):
    res = {} if code is None else {"status": code}
    assert status_of(method, res) == status
    assert set(SCIPY_STATUS) == set(ROOT_METHODS)


@pytest.mark.parametrize("method, option", [("hybr", "maxfev"), ("lm", "maxiter")])
def test_exhausted_root_budget_is_max_iter(method, option):
    res = solve_bvp(**ex.van_der_pol(1.0).args(True), method=method, root_options={option: 3})
    assert res.status == Status.MAX_ITER and not res.success


def test_deprecated_telemetry_keywords_equal_the_telemetry_object():
    pr = ex.bratu(1.0)
    old, new = RecordingSink(), RecordingSink()
    solve_bvp(**pr.args(True), sinks=old, state_names=["u", "du"], x_name="x_m", name="bratu",
              problem_info={"case": 1}, model={"m": 2})
    solve_bvp(**pr.args(True), telemetry=Telemetry(sinks=new, state_names=["u", "du"], x_name="x_m",
                                                   name="bratu", problem={"case": 1}, model={"m": 2}))
    a, b = old.of("start")[0], new.of("start")[0]
    for key in ("problem", "state_names", "x_name", "model", "options"):
        assert a[key] == b[key]
    assert a["problem"]["case"] == 1 and a["problem"]["name"] == "bratu"


def test_sinks_keyword_replaces_the_telemetry_sinks():
    unused, used = RecordingSink(), RecordingSink()
    solve_bvp(**ex.bratu(1.0).args(True), telemetry=Telemetry(sinks=unused, name="b"), sinks=used)
    assert not unused.events and used.of("start")[0]["problem"]["name"] == "b"


def test_telemetry_must_be_a_telemetry_object():
    with pytest.raises(InputError) as info:
        solve_bvp(**ex.bratu(1.0).args(True), telemetry={"sinks": None})
    assert info.value.field == "telemetry"


def test_periodic_marks_the_telemetry_problem(sink):
    g = ex.van_der_pol(1.0)

    def fun(t, y):
        return np.vstack([y[1], (1 - y[0] ** 2) * y[1] - y[0]])

    res = solve_periodic(fun, 6.5 * g.x, g.y, telemetry=Telemetry(sinks=sink, problem={"case": "vdp"}))
    assert res.success
    problem = sink.of("start")[0]["problem"]
    assert problem["periodic"] is True and problem["case"] == "vdp"
    assert problem["period_guess"] == pytest.approx(6.5 * (g.x[-1] - g.x[0]))


def test_engine_holds_no_test_problems():
    with pytest.raises(ModuleNotFoundError):
        importlib.import_module("shooting.engine.examples")
