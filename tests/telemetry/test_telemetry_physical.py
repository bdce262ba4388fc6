"""The cruise sink adapter: physical quantities added to records, never in the way of a solve."""
from __future__ import annotations

import numpy as np

from shooting.engine.sinks import NullSink
from shooting.models.config import DEFAULT
from shooting.models.dynamics import flight_point
from shooting.problems.cruise.ocp import CruiseOCP
from shooting.problems.cruise.shoot import telemetry_for
from shooting.problems.cruise.telemetry import (PHYSICAL_NAMES, PhysicalSink, arc_index, cruise_physical,
                                                glide_physical)


class _Keep:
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


def test_arc_index_puts_a_repeated_switching_point_on_both_sides():
    tau = np.array([0.0, 0.2, 0.4, 0.4, 0.6, 0.8, 0.8, 1.0])
    assert arc_index(tau, [0.4, 0.8]).tolist() == [0, 0, 0, 1, 1, 1, 2, 2]


def test_cruise_physical_units_and_throttle_per_arc():
    ocp = CruiseOCP(mass_varying=True, throttle=(0.0, 1.0, 0.0), mean_mach=14.8)
    tau = np.linspace(0.0, 1.0, 9)
    Y = np.zeros((ocp.n, tau.size))
    Y[0], Y[1], Y[3] = 4.5, 4.6, 8.9  # h 45 km, V 4600 m/s, m 89 t
    Y[4:8] = np.array([-0.08, -4.4, -0.25, 0.5])[:, None]
    Y[ocp.iJ] = 1.5 * tau
    p = np.array([0.3, 0.7, 0.0])
    out = cruise_physical(ocp, tau, Y, p)
    assert tuple(out) == PHYSICAL_NAMES and all(v.shape == tau.shape for v in out.values())
    assert np.allclose(out["altitude_km"], 45.0) and np.allclose(out["mass_kg"], 89_000.0)
    assert out["range_km"][-1] == ocp.r_f_m * 1e-3
    assert out["throttle"].tolist() == [0, 0, 0, 1, 1, 1, 0, 0, 0]
    fp = flight_point(45e3, 4600.0, 0.0, 89e3, out["alpha_deg"][0], 0.0, DEFAULT, check=False)
    assert np.isclose(out["mach"][0], fp.mach)
    assert np.isclose(out["fuel_burnt_kg"][-1], 1.5 * ocp.scales.J_kg_m * ocp.r_f_m)


def test_adapter_adds_the_block_and_survives_a_failing_conversion():
    keep = _Keep()

    def convert(tau, Y, p):
        if p is not None and p[0] < 0:
            raise FloatingPointError("far-off iterate")
        return {"range_km": np.asarray(tau) * 1e3, "altitude_km": np.asarray(Y)[0]}

    sink = PhysicalSink(keep, convert)
    sink.start({"solver": "s"})
    states = {"x": np.linspace(0, 1, 3), "y": np.ones((2, 3))}
    sink.iterate({"iteration": 0, "nodes": states, "p": np.array([1.0])})
    sink.iterate({"iteration": 1, "nodes": states, "p": np.array([-1.0])})
    sink.iterate({"iteration": 2, "residual_norm": 1.0})  # no states: passed through
    sink.finish({"status": 0, "trajectory": states, "p": np.array([1.0])})
    kinds = [e[0] for e in keep.events]
    assert kinds == ["start", "iterate", "iterate", "iterate", "finish"]
    assert keep.events[0][1]["physical_x"] == "range_km"
    assert "physical" in keep.events[1][1] and "physical" not in keep.events[2][1]
    assert "physical" not in keep.events[3][1] and keep.events[4][1]["physical"]["range_km"][-1] == 1e3


def test_no_sinks_no_adapter():
    ocp = CruiseOCP()
    assert telemetry_for(ocp, "x").sinks is None
    assert isinstance(telemetry_for(ocp, "x", NullSink()).sinks, NullSink)
    assert isinstance(telemetry_for(ocp, "x", _Keep()).sinks, PhysicalSink)


def test_glide_block_has_no_fuel_and_no_switching_function():
    tau = np.linspace(0.0, 1.0, 4)
    Y = np.vstack([np.full(4, 4.0), np.full(4, 4.5), np.zeros(4), np.full(4, 8.993)])
    out = glide_physical(DEFAULT, 1e6, [1e4, 1e3, 0.05, 1e4], lambda t, q: q[0] + q[1] * t, tau, Y, [5.0, 1.0])
    assert np.allclose(out["alpha_deg"], 5.0 + tau) and np.all(out["throttle"] == 0)
    assert np.all(out["fuel_burnt_kg"] == 0) and np.all(np.isnan(out["switching_function"]))
    assert np.isclose(out["ke_pe"][0], 0.5 * 4500.0**2 / (DEFAULT.g0_m_s2 * DEFAULT.R0_m * 4e4 / (DEFAULT.R0_m + 4e4)))


def test_chain_block_lays_the_arcs_end_to_end():
    from shooting.problems.cruise.chain import NY, ChainProblem
    from shooting.problems.cruise.telemetry import chain_physical

    ocp = CruiseOCP(mass_varying=True, throttle=(0.0,), r_f_m=1e6)
    prob = ChainProblem(ocp=ocp, throttles=(0.0, 1.0), period_of_arc=(0, 0), x0=(45e3, 4600.0, 0.0, 89e3),
                        e_final_J_kg=1.3e7, gamma_final_rad=None, period_lengths_m=None, total_range_m=1e6)
    sigma = np.linspace(0.0, 1.0, 5)
    arc = np.zeros((NY, sigma.size))
    arc[0], arc[1], arc[3] = 4.5, 4.6, 8.9
    arc[4:8] = np.array([-0.08, -4.4, -0.25, 0.5])[:, None]
    Y = np.vstack([arc, arc * np.array([1, 1, 1, 0.99] + [1] * (NY - 4))[:, None]])
    out = chain_physical(prob, sigma, Y, np.array([0.4, 0.6]))
    assert out["range_km"].tolist() == [0, 100, 200, 300, 400, 400, 550, 700, 850, 1000]
    assert out["throttle"].tolist() == [0] * 5 + [1] * 5
    assert np.isclose(out["fuel_burnt_kg"][-1], 89e3 * 0.01)


def test_a_time_abscissa_in_the_physical_block(tmp_path):
    """A periodic orbit solved in scaled time s = t / T can send physical time ``t_s``: the
    rerun timeline is then a duration ``t``, the plain channel's abscissa ``t_s``."""
    from logging_tools import load, open_sinks
    from logging_tools.plots import plot_recording

    s = np.linspace(0.0, 1.0, 21)
    T = 6.66

    def convert(x, Y, p):
        return {"t_s": np.asarray(x) * p[-1], "y": np.asarray(Y)[0], "dy": np.asarray(Y)[1]}

    mcap, rrd = tmp_path / "vdp.mcap", tmp_path / "vdp.rrd"
    with open_sinks(mcap=mcap, rrd=rrd) as files:
        sink = PhysicalSink(files, convert, x_name="t_s")
        sink.start({"solver": "s", "problem": {"name": "vdp"}, "state_names": ["y~", "dy~"], "x_name": "s"})
        traj = {"x": s, "y": np.vstack([np.sin(2 * np.pi * s), np.cos(2 * np.pi * s)])}
        sink.iterate({"iteration": 0, "residual_norm": 1.0, "nodes": traj, "p": np.array([T])})
        sink.finish({"status": 0, "success": True, "message": "ok", "niter": 1, "trajectory": traj,
                     "p": np.array([T])})
    for path in (mcap, rrd):
        phys = load(path).final["physical"]
        assert phys["t_s"][-1] == T and np.array_equal(phys["y"], traj["y"][0])
    pngs = plot_recording(load(mcap), tmp_path)
    assert len(pngs) == 2
