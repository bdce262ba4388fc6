"""The paper's figures of the parameterized cases (Figs. 4-12), from the rows of :func:`.tables.case_rows`.

Figs. 4-9: altitude, Mach, angle of attack, load factor, heating rate and L/D against range
for P1-P4; Figs. 10-11: the P5 trajectory; Fig. 12: drag against altitude for all cases.
Solid lines: the published sets evaluated in our model (the paper's trajectories); dashed:
our optima (all design variables free, within the envelope).  Trajectories are recomputed
on the reference RK4 grid (1 km steps for plotting).
"""
from __future__ import annotations

import os

from .evaluation import trajectory

__all__ = ["write_figures", "FIGURES"]

#: file name -> (quantity attribute, y label, caption) of the range plots of P1-P4
FIGURES = {
    "fig4_altitude.png": ("h_m", "altitude, km", "Fig. 4: altitude vs range, P1-P4"),
    "fig5_mach.png": ("mach", "Mach number", "Fig. 5: Mach number vs range, P1-P4"),
    "fig6_alpha.png": ("alpha_deg", "angle of attack, deg", "Fig. 6: angle of attack vs range, P1-P4"),
    "fig7_load_factor.png": ("load_factor", "load factor, g", "Fig. 7: load factor vs range, P1-P4"),
    "fig8_heating.png": ("heating_W_cm2", "heating rate, W/cm^2", "Fig. 8: heating rate vs range, P1-P4"),
    "fig9_lift_to_drag.png": ("lift_to_drag", "L/D", "Fig. 9: L/D vs range, P1-P4"),
}
_LABELS = {attr: ylab for attr, ylab, _ in FIGURES.values()}
_COLORS = {"P1": "C0", "P2": "C1", "P3": "C2", "P4": "C3", "P5": "C4"}
_STEP_M = 1000.0


def _y(tr, attr):
    v = getattr(tr, attr)
    return v / 1000.0 if attr == "h_m" else v


def _trajectories(results, cfg, rows=("published", "optimum")):
    out = {}
    for case in ("P1", "P2", "P3", "P4", "P5"):
        if case not in results:
            continue
        for row in rows:
            p = results[case].get(row, {}).get("params")
            if p is not None and results[case][row].get("J_kg_m") is not None:
                out[case, row] = trajectory(p, case, cfg, method="rk4", step_m=_STEP_M)
    return out


def write_figures(results: dict, out_dir: str, cfg=None) -> list[str]:
    """Write Figs. 4-12 as PNG into ``out_dir``; return the paths.

    ``results`` maps case names to :func:`.tables.case_rows` dicts.
    """
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    os.makedirs(out_dir, exist_ok=True)
    trs = _trajectories(results, cfg)
    paths = []
    style = {"published": dict(ls="-", lw=1.6), "optimum": dict(ls="--", lw=1.0)}
    label = {"published": "published set", "optimum": "our optimum"}
    for fname, (attr, ylab, cap) in FIGURES.items():
        fig, ax = plt.subplots(figsize=(7.5, 4.5))
        for (case, row), tr in trs.items():
            if case == "P5":
                continue
            ax.plot(tr.r_m / 1000.0, _y(tr, attr), color=_COLORS[case], label=f"{case} {label[row]}", **style[row])
        ax.set_xlabel("range, km")
        ax.set_ylabel(ylab)
        ax.set_title(cap + " (ours)")
        ax.legend(fontsize=7, ncol=2)
        ax.grid(alpha=0.3)
        fig.tight_layout()
        paths.append(os.path.join(out_dir, fname))
        fig.savefig(paths[-1], dpi=110)
        plt.close(fig)
    p5 = {row: tr for (case, row), tr in trs.items() if case == "P5"}
    if p5:
        for fname, attrs, cap in (
                ("fig10_p5_altitude_mach.png", ("h_m", "mach"), "Fig. 10: P5 trajectory, altitude and Mach"),
                ("fig11_p5_alpha_load_heating.png", ("alpha_deg", "load_factor", "heating_W_cm2", "lift_to_drag"),
                 "Fig. 11: P5 trajectory, alpha, load factor, heating, L/D")):
            fig, axs = plt.subplots(len(attrs), 1, sharex=True, figsize=(7.5, 2.0 + 1.6 * len(attrs)))
            for ax, attr in zip(axs, attrs):
                for row, tr in p5.items():
                    ax.plot(tr.r_m / 1000.0, _y(tr, attr), color=_COLORS["P5"] if row == "published" else "k",
                            label=f"P5 {label[row]}", **style[row])
                ax.set_ylabel(_LABELS[attr], fontsize=8)
                ax.grid(alpha=0.3)
            axs[0].legend(fontsize=7)
            axs[-1].set_xlabel("range, km")
            axs[0].set_title(cap + " (ours)")
            fig.tight_layout()
            paths.append(os.path.join(out_dir, fname))
            fig.savefig(paths[-1], dpi=110)
            plt.close(fig)
    fig, ax = plt.subplots(figsize=(7.5, 4.5))
    for (case, row), tr in trs.items():
        if row == "published":
            ax.plot(tr.drag_N / 1000.0, tr.h_m / 1000.0, color=_COLORS[case], label=f"{case} published set", lw=1.2)
    ax.set_xlabel("drag, kN")
    ax.set_ylabel("altitude, km")
    ax.set_title("Fig. 12: drag force vs altitude (ours)")
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    paths.append(os.path.join(out_dir, "fig12_drag_altitude.png"))
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)
    return paths
