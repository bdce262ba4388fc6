"""The chains stage's table and figure from synthetic rows (the solves run in the main job)."""
import numpy as np

from shooting.study.chains import _pattern, _profile, chains_figure, format_chains


def _row(K, fuel):
    R = K * 1.2638e6
    cycles = [dict(r_start_m=k * R / K, r_end_m=(k + 1) * R / K, fuel_kg=fuel / K, specific_energy_start_J_kg=12.8e6,
                   specific_energy_end_J_kg=12.8e6, ke_pe_start=22.0, ke_pe_end=22.0) for k in range(K)]
    r = np.linspace(0, R, 50)
    return dict(periods=K, range_m=R, status=0, success=True, fuel_kg=fuel, J_ss_kg_m=1.4e-3, cycles=cycles,
                throttle_arcs=[1.0, 0.0] * K, period_of_arc=[k for k in range(K) for _ in range(2)],
                savings_pct=dict(steady=3.0, glide_then_steady=7.0, unconstrained=-3.0,
                                 glide_then_steady_with_glide=None),
                baselines=dict(glide_then_steady=dict(status="ok", fuel_kg=1.1 * fuel, with_glide=None),
                               unconstrained=dict(status="ok", fuel_kg=0.97 * fuel)),
                cycle_ratio_residuals=[1e-12] * K, stage_time_s=10.0,
                profile=dict(r_m=r.tolist(), fuel_kg=(fuel * r / R).tolist(), h_m=[4e4] * 50, mach=[15.0] * 50))


def test_table_has_one_row_per_chain_and_the_copies_column(tmp_path):
    rows = [_row(1, 1748.0), _row(2, 3456.4)]
    md = format_chains(rows)
    body = [ln for ln in md.splitlines() if ln.startswith("| 1 |") or ln.startswith("| 2 |")]
    assert len(body) == 2
    assert "3496.0" in body[1]  # K copies of the one-period fuel
    assert "BC \\| BC" in body[1]
    assert chains_figure(rows, str(tmp_path / "c.png")) and (tmp_path / "c.png").stat().st_size > 1000


def test_pattern_and_profile():
    assert _pattern([1.0, 0.0, 0.0], [0, 0, 1]) == "BC \\| C"
    assert _pattern(None, None) == "—"
    h = dict(r_m=np.array([0.0, 1.0, 1.0, 3.0]), fuel_kg_m=np.array([2.0, 2.0, 0.0, 0.0]), arc=np.array([0, 0, 1, 1]),
             h_m=np.zeros(4), mach=np.zeros(4))
    pr = _profile(dict(histories=h))
    assert pr["fuel_kg"] == [0.0, 2.0, 2.0, 2.0]  # trapezoids inside arcs only
    assert _profile(dict()) is None
