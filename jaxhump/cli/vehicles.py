"""`jaxhump vehicles`: the vehicle library with its linearised modes, one line per preset."""

from __future__ import annotations


def register(sub) -> None:
    p = sub.add_parser(
        "vehicles", help="list the vehicle presets with their modes",
        description="List every vehicle preset (jaxhump.vehicles) with its linearised modes "
        "about the static equilibrium (natural frequency in Hz and damping ratio of body "
        "bounce, pitch and front/rear wheel hop; asymmetric dampers linearised with their "
        "mean coefficient) and its static tyre and suspension deflections in mm. A damping "
        "ratio above 1 is an overdamped mode. Names go to --vehicle-preset.",
    )
    p.add_argument("names", nargs="*", metavar="NAME",
                   help="presets to list (default: all)")
    p.set_defaults(func=run)


def format_row(row: dict) -> str:
    """One preset's line of the listing."""
    modes = "  ".join(
        f"{label} {row[f'{key}_hz']:5.2f} Hz z {row[f'{key}_zeta']:4.2f}"
        for key, label in (("bounce", "bounce"), ("pitch", "pitch"),
                           ("front_hop", "hop f"), ("rear_hop", "hop r"))
    )
    return (f"{row['name']:<13} {modes}  tyre {row['tyre_f_mm']:5.1f}/{row['tyre_r_mm']:5.1f} mm"
            f"  susp {row['susp_f_mm']:5.0f}/{row['susp_r_mm']:5.0f} mm")


def run(args) -> int:
    from ..model.vehicles import PRESETS, modal_table, preset

    for name in args.names:
        preset(name)  # refuses an unknown name with the list of names
    rows = modal_table(args.names or None)
    for row in rows:
        print(f"{format_row(row)}  {PRESETS[row['name']]}")
    return 0
