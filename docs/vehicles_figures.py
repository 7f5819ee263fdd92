"""Regenerate the table and figures of docs/vehicles.md.

Run from the repository root: `python docs/vehicles_figures.py [table|figures|all]`.
`table` rewrites the modal table between the markers in docs/vehicles.md (the tests re-run
`table_markdown()` and compare it with the file); `figures` writes docs/figures/vehicles_*.png
and prints the numbers quoted in docs/vehicles.md.
"""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

import numpy as np

import jaxhump
from jaxhump.model import vehicles

ROOT = Path(__file__).resolve().parent
DOC = ROOT / "vehicles.md"
FIG = ROOT / "figures"
START, END = "<!-- vehicles-table:start -->", "<!-- vehicles-table:end -->"


def _cell(x: float, fmt: str) -> str:
    return "-" if not np.isfinite(x) else format(x, fmt)


def table_markdown() -> str:
    """The modal table of every preset, as markdown."""
    head = ("| preset | bounce Hz (zeta) | pitch Hz (zeta) | front hop Hz (zeta) | "
            "rear hop Hz (zeta) | tyre defl. f / r mm | susp. defl. f / r mm | "
            "bump travel f / r mm |")
    lines = [head, "|" + "---|" * 8]
    for row in vehicles.modal_table():
        modes = " | ".join(
            f"{row[f'{m}_hz']:.2f} ({row[f'{m}_zeta']:.2f})" for m in vehicles.MODE_NAMES)
        lines.append(
            f"| {row['name']} | {modes} | {row['tyre_f_mm']:.1f} / {row['tyre_r_mm']:.1f} | "
            f"{row['susp_f_mm']:.0f} / {row['susp_r_mm']:.0f} | "
            f"{_cell(row['bump_f_mm'], '.0f')} / {_cell(row['bump_r_mm'], '.0f')} |")
    return "\n".join(lines) + "\n"


def write_table() -> None:
    text = DOC.read_text()
    i, j = text.index(START) + len(START), text.index(END)
    DOC.write_text(text[:i] + "\n" + table_markdown() + text[j:])
    print(table_markdown())


def figures() -> None:
    import matplotlib.pyplot as plt

    FIG.mkdir(exist_ok=True)
    # 1. Modes of every preset against the ranges of real cars.
    rows = vehicles.modal_table()
    names = [r["name"] for r in rows]
    rng = vehicles.REALISTIC_RANGES
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.6))
    x = np.arange(len(rows))
    for ax, key, label, band in (
        (axes[0], "bounce_hz", "body bounce, Hz", rng["bounce_hz"]),
        (axes[1], "bounce_zeta", "bounce damping ratio", rng["bounce_damping_ratio"]),
        (axes[2], "front_hop_hz", "front wheel hop, Hz", rng["wheel_hop_hz"]),
    ):
        ax.axhspan(*band, color="tab:green", alpha=0.2, label="real cars")
        ax.bar(x, [r[key] for r in rows], color="tab:blue")
        ax.set_xticks(x, names, rotation=40, ha="right")
        ax.set_ylabel(label)
    axes[0].legend(loc="upper left")
    fig.tight_layout()
    fig.savefig(FIG / "vehicles_modes.png", dpi=120)
    plt.close(fig)

    # 2. A small car over one steep 100 mm trapezoid hump (ramps 0.5 m long, 1:5) at
    #    30 km/h: the seed's force laws (bilateral tyres, no stops) against unilateral
    #    tyres and travel stops.
    road = jaxhump.Street.seed(h=0.1, s1=2.0, s2=20.0, A=0.0, t_on=0.2, n_humps=1)
    on = vehicles.preset("small_car")
    off = dataclasses.replace(on, unilateral_tyres=False, travel_stops=False)
    t_end, speed = 1.6, 30.0
    fig, axes = plt.subplots(3, 1, figsize=(8, 7.5), sharex=True)
    for veh, label in ((off, "bilateral tyres, no stops"), (on, "unilateral tyres + stops")):
        res = jaxhump.simulate(veh, road, speed, t_end, dt_save=2e-4)
        args = jaxhump.ModelArgs(vehicle=veh, road=road, speed=speed / 3.6)
        import jax

        fr = jax.vmap(jaxhump.forces, in_axes=(0, 0, None))(res.ts, res.ys, args)
        tyre = -np.asarray(fr.tyre("f"))
        susp = -np.asarray(fr.D["f2"]) * 1000.0
        t = np.asarray(res.ts)
        axes[0].plot(t, tyre / 1000.0, label=label)
        axes[1].plot(t, susp, label=label)
        axes[2].plot(t, np.asarray(res.body_acc) / 9.81, label=label)
        air = vehicles.airborne_time(res, veh, road)
        print(f"{label}: front tyre force min {tyre.min():.0f} N, max {tyre.max():.0f} N; "
              f"front suspension compression {susp.min():.1f}..{susp.max():.1f} mm; "
              f"peak |body acc| {np.abs(np.asarray(res.body_acc)).max():.2f} m/s^2; "
              f"compression past the bump-stop position "
              f"{max(susp.max() - float(on.bump_stop_f) * 1000, 0):.1f} mm; "
              f"front wheel in the air {air.front * 1000:.1f} ms in {air.flights_front} "
              f"flight(s), rear {air.rear * 1000:.1f} ms")
    ds = on.static_deflections()
    axes[1].axhline(float(on.bump_stop_f) * 1000, color="k", ls="--", lw=0.8,
                    label="bump / rebound stop")
    axes[1].axhline(float(on.rebound_stop_f) * 1000, color="k", ls="--", lw=0.8)
    axes[1].axhline(float(ds.f2) * 1000, color="grey", ls=":", lw=0.8, label="ride height")
    axes[0].set_ylabel("front tyre force, kN\n(pushing up)")
    axes[1].set_ylabel("front suspension\ncompression, mm")
    axes[2].set_ylabel("body acceleration, g")
    axes[2].set_xlabel("time, s")
    axes[0].set_title(f"small_car over a 100 mm x 2 m trapezoid hump at {speed:g} km/h")
    for ax in axes:
        ax.legend(fontsize=8, loc="upper right")
    fig.tight_layout()
    fig.savefig(FIG / "vehicles_hump_hit.png", dpi=120)
    plt.close(fig)


def main(argv) -> int:
    what = argv[0] if argv else "all"
    if what in ("table", "all"):
        write_table()
    if what in ("figures", "all"):
        figures()
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
