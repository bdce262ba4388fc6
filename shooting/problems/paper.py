"""Published reference values of the paper (Tables 4-5 and the steady-state text).

These numbers are **references only**: computed results are compared against them with
stated tolerances, and they are never returned or printed as if computed.  Units SI
(m, kg/m, W/cm^2, degrees where named ``_deg``).
"""
from __future__ import annotations

__all__ = ["TABLE5", "TABLE4_CHUANG_MORIMOTO", "STEADY_TEXT", "CHUANG_MORIMOTO_OPTIMAL_SAVINGS_PCT"]

#: Table 5 ("Summary of parameterization results"); P1-P5 columns.  ``h_m``/``mach`` are the
#: steady-state cruise point; ``J_ss_kg_m`` its fuel per range; ``savings_pct`` = 1 - J_p/J_ss.
TABLE5 = {
    "P1": dict(h_a_m=8274.0, h_b_m=-753.0, h_c_m=45284.0, r_f_m=1194041.0, M0=14.82,
               r_u_m=604993.0, r_d_m=851032.0, J_p_kg_m=0.001502, h_m=42600.0, mach=14.419,
               J_ss_kg_m=0.001556, savings_pct=3.5),
    "P2": dict(h_a_m=9470.0, h_b_m=-962.0, h_c_m=45550.0, r_f_m=1194041.0, M0=14.83,
               r_u_m=604951.0, r_d_m=851039.0, J_p_kg_m=0.001564, h_m=43193.0, mach=14.8,
               J_ss_kg_m=0.001666, savings_pct=6.12),
    "P3": dict(h_a_m=8737.0, h_b_m=-625.0, h_c_m=44935.0, r_f_m=1194041.0, M0=14.81,
               r_u_m=604975.0, r_d_m=851038.0, J_p_kg_m=0.001545, h_m=43193.0, mach=14.8,
               J_ss_kg_m=0.001648, savings_pct=6.25),
    "P4": dict(h_a_m=8537.0, h_b_m=-725.0, h_c_m=45935.0, r_f_m=1271072.0, M0=15.15,
               r_u_m=601774.0, r_d_m=851035.0, J_p_kg_m=0.001543, h_m=43193.0, mach=14.8,
               J_ss_kg_m=0.001648, savings_pct=6.37),
    "P5": dict(eta=1.809, h_a_m=11256.0, h_b_m=751.0, h_c_m=45429.0, r_f_m=1263807.0, M0=15.521,
               r_u_m=604916.0, r_d_m=850999.0, J_p_kg_m=0.0009102, h_m=43193.0, mach=14.8,
               J_ss_kg_m=0.001648, savings_pct=44.77),
}

#: Table 4, Chuang and Morimoto's column (the paper's P1 column is TABLE5["P1"], where Table 4
#: prints M0 = 14.815).
TABLE4_CHUANG_MORIMOTO = dict(h_a_m=9551.0, h_b_m=-810.0, h_c_m=45942.0, r_f_m=1194041.0,
                              M0=14.694, r_u_m=603606.0, r_d_m=835062.0, J_p_kg_m=0.001501,
                              h_m=42376.0, mach=14.37, J_ss_kg_m=0.001555, savings_pct=3.5)

#: Steady-state cruise as stated in the text of each parameterization.  P3's values are at the
#: beginning and the end of the flight; P4 and P5 are "similar to P3".
STEADY_TEXT = {
    "P1": dict(alpha_deg=5.36, lift_to_drag=4.18, heating_W_cm2=320.0),
    "P2": dict(alpha_deg=5.84, lift_to_drag=4.16, heating_W_cm2=301.0),
    "P3": dict(alpha_deg=5.84, lift_to_drag=4.16, heating_W_cm2=301.0,
               alpha_end_deg=5.73, lift_to_drag_end=4.17, heating_end_W_cm2=301.0),
}
STEADY_TEXT["P4"] = STEADY_TEXT["P3"]
STEADY_TEXT["P5"] = STEADY_TEXT["P3"]

#: Chuang and Morimoto's optimal (not parameterized) periodic solutions, savings over steady
#: cruise: unconstrained; heating <= 400 W/cm^2; heating <= 1158 W/cm^2 and load factor <= 7 g.
CHUANG_MORIMOTO_OPTIMAL_SAVINGS_PCT = {"unconstrained": 8.12, "heating_400": 2.45,
                                       "heating_1158_n7": 8.09}
