"""`shooting trim --h METRES --mach M [--json]`: level-flight trim at (h, M)."""
from __future__ import annotations

from ..errors import check_range
from ..models.steady import trim
from ._common import add_model_arguments, format_table, model_from_args, number, print_json


def register(sub):
    p = sub.add_parser("trim", help="trim level flight at altitude h and Mach M",
                       description="Trim of level flight (gamma = 0, Eqs. 25-26): alpha, throttle, L/D, "
                                   "heating (Eq. 38), load factor (Eq. 37), fuel per range (Eq. 40).")
    p.add_argument("--h", type=number("[0, 86000] m"), required=True, metavar="METRES", help="geometric altitude, 0-86,000 m")
    p.add_argument("--mach", type=number("[6, 40]"), required=True, metavar="M", help="Mach number, >= 6")
    p.add_argument("--mass", type=number("(0, inf] kg"), metavar="KG", help="vehicle mass, kg (default 89,930)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    add_model_arguments(p)
    p.set_defaults(func=run)


def run(args) -> int:
    cfg = model_from_args(args)
    check_range("--h", args.h, 0.0, 86_000.0, "m")
    check_range("--mach", args.mach, cfg.vehicle.mach_min, 40.0)
    if args.mass is not None:
        check_range("--mass", args.mass, 0.0, None, "kg", lo_open=True)
    tr = trim(args.h, args.mach, cfg, args.mass)
    out = dict(h_m=tr.h_m, mach=tr.mach, mass_kg=tr.mass_kg, V_m_s=tr.V_m_s, alpha_deg=tr.alpha_deg,
               throttle=tr.throttle, lift_to_drag=tr.lift_to_drag, heating_W_cm2=tr.heating_W_cm2,
               load_factor=tr.load_factor, fuel_per_range_kg_m=tr.fuel_per_range_kg_m,
               feasible=tr.feasible, message=tr.message, residual=tr.residual, model=cfg.as_dict())
    if args.json:
        print_json(out)
        return 0
    rows = [("altitude", f"{tr.h_m:,.1f}", "m"), ("Mach", f"{tr.mach:.4f}", ""),
            ("speed", f"{tr.V_m_s:,.2f}", "m/s"), ("mass", f"{tr.mass_kg:,.1f}", "kg"),
            ("angle of attack", f"{tr.alpha_deg:.4f}", "deg"), ("throttle", f"{tr.throttle:.5f}", ""),
            ("L/D", f"{tr.lift_to_drag:.4f}", ""), ("heating rate", f"{tr.heating_W_cm2:.2f}", "W/cm^2"),
            ("load factor", f"{tr.load_factor:.4f}", "g0"),
            ("fuel per range", f"{tr.fuel_per_range_kg_m:.7f}", "kg/m")]
    print(format_table(rows, ["quantity", "value", "unit"]))
    print(f"status: {'feasible' if tr.feasible else 'INFEASIBLE'} ({tr.message})")
    print(f"model: I_sp {cfg.isp_s:g} s, gravity {cfg.gravity}, speed of sound {cfg.speed_of_sound}")
    return 0
