"""Regenerate the figures and tables of docs/comfort.md (Figs. 8-9, Table 2, presets).

Run from the repository root: `python docs/comfort_figures.py [figs89|table2|presets|all]
[--reuse]` (--reuse re-reads the scans saved in docs/data instead of running them again).
Writes docs/figures/comfort_*.png and docs/data/comfort_*.csv and prints the tables.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

import jaxhump
from jaxhump import presets

ROOT = Path(__file__).resolve().parent
FIG = ROOT / "figures"
DATA = ROOT / "data"
ISO_THRESHOLD = 0.315  # m/s^2, ISO 2631-1 Annex C: below it "not uncomfortable"
VEHICLE = jaxhump.Vehicle()

# The seed's Table 2 (km/h): (s, delta) -> band.
PAPER_TABLE2 = {
    (0.8, 0.50): (38.7, 49.8), (1.0, 0.50): (50.6, 62.0), (1.2, 0.50): (60.3, 73.2),
    (1.0, 0.45): (56.0, 66.7), (1.0, 0.55): (46.4, 55.3),
}


def _bands_text(bands):
    return "none" if not bands else "; ".join(
        ("<=" if b.open_low else "") + f"{b.low:.1f}-{b.high:.1f}" + ("+" if b.open_high else "")
        for b in bands)


def figs89():
    road = presets.seed_humps(1.0, 0.5, t_on=2.0)  # endless zone, as in the seed's figures
    results = [jaxhump.simulate(VEHICLE, road, v, 20.0) for v in (47.6, 54.0, 64.0)]
    fig_va, fig_vs = jaxhump.plot_vibration_histories(results, t_on=2.0,
                                                      title="seed humps, s = 1 m, delta = 50%")
    fig_va.savefig(FIG / "comfort_fig8_va.png", dpi=120)
    fig_vs.savefig(FIG / "comfort_fig9_vs.png", dpi=120)
    print("Figs. 8-9 (VA in mm, VS in m/s^2), means over 2-20 s and maxima:")
    for res in results:
        ts = np.asarray(res.ts)
        va = np.asarray(jaxhump.vibration_amplitude(res.ys[:, 0], 1e-3))
        vs = np.asarray(jaxhump.vibration_strength(res.body_acc, 1e-3))
        late = ts >= 2.0
        print(f"  {float(res.speed_kmh):5.1f} km/h: VA mean {1e3 * va[late].mean():.2f} "
              f"max {1e3 * va.max():.2f} mm (at {ts[va.argmax()]:.1f} s); VS mean "
              f"{vs[late].mean():.4f} max {vs.max():.4f} m/s^2 (at {ts[vs.argmax()]:.1f} s); "
              f"VS over 15-20 s {vs[ts >= 15.0].mean():.4f}")
    fig = jaxhump.plot_weightings()
    fig.savefig(FIG / "comfort_weightings.png", dpi=120)


REUSE = "--reuse" in sys.argv  # re-read docs/data/*.csv instead of scanning again


def _scan(road, speeds, tag, **kw):
    path = DATA / f"comfort_{tag}.csv"
    if REUSE and path.exists():
        import pandas as pd

        ds = pd.read_csv(path).set_index("speed").to_xarray()
        ds.attrs.update(s1_m=road.seed_layout()["s1"], s2_m=road.seed_layout()["s2"])
        return ds
    t0 = time.time()
    ds = jaxhump.comfort_vs_speed(VEHICLE, road, speeds, metric="wk_rms",
                                  window="passage", progress=False, **kw)
    ds.to_dataframe().to_csv(DATA / f"comfort_{tag}.csv")
    print(f"  [{tag}: {speeds.size} speeds in {time.time() - t0:.0f} s]", flush=True)
    return ds


WHEEL_HOP_KMH_PER_M = 4.85 * 3.6  # hump frequency v / s at the wheel-hop mode (4.85 Hz)


def _peak(s, y, period):
    near = (s >= 0.8 * WHEEL_HOP_KMH_PER_M * period) & (s <= 1.3 * WHEEL_HOP_KMH_PER_M * period)
    if not near.any():
        return float("nan"), float("nan")
    i = int(np.argmax(np.where(near, y, -np.inf)))
    return s[i], y[i]


def _table_rows(rows, threshold):
    from matplotlib.figure import Figure

    fig = Figure(figsize=(9, 5))
    ax = fig.subplots()
    out = []
    for label, ds, ref in rows:
        s = np.asarray(ds["speed"])
        y = np.asarray(ds["wk_rms"])
        bands = jaxhump.vibration_bands(s, y, threshold)
        rel = jaxhump.vibration_bands(s, y, jaxhump.relative_threshold(y, 2.0))
        vpk, ypk = _peak(s, y, ds.attrs["s1_m"] + ds.attrs["s2_m"])
        ax.plot(s, y, lw=1.1, label=label)
        out.append((label, ref, bands, rel, vpk, ypk,
                    float(np.max(np.asarray(ds["we_rms_pitch"]))), s[int(np.argmax(y))],
                    float(np.max(y))))
    ax.axhline(threshold, color="k", ls="--", lw=0.8, label=f"ISO {threshold} m/s^2")
    ax.set_yscale("log")
    ax.set_xlabel("speed [km/h]")
    ax.set_ylabel("Wk-weighted r.m.s. body acc. over the passage [m/s^2]")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig, out


def table2():
    speeds = np.arange(10.0, 90.01, 0.5)
    rows = []
    for (s, delta), paper in PAPER_TABLE2.items():
        road = presets.seed_humps(s, delta)
        ds = _scan(road, speeds, f"table2_s{s:g}_d{int(delta * 100)}", zone_length=50.0)
        rows.append((f"s = {s:g} m, delta = {delta * 100:.0f}%", ds, paper))
    fig, out = _table_rows(rows, ISO_THRESHOLD)
    for lo, hi in {v for v in PAPER_TABLE2.values()}:
        fig.axes[0].axvspan(lo, hi, ymin=0, ymax=0.03, color="tab:gray", alpha=0.5)
    fig.axes[0].set_title("Table 2 layouts, 50 m zone (grey ticks: the paper's bands)")
    fig.tight_layout()
    fig.savefig(FIG / "comfort_table2.png", dpi=120)
    print("Table 2: layout | paper | band a_w > 0.315 | band a_w > 2 x median | wheel-hop "
          "peak (speed, a_w, v_peak/s) | max We pitch")
    for (label, ref, bands, rel, vpk, ypk, pitch, _, _), ((s, _), _) in zip(
            out, PAPER_TABLE2.items()):
        print(f"| {label} | {ref[0]}-{ref[1]} | {_bands_text(bands)} | {_bands_text(rel)} | "
              f"{vpk:.1f} km/h, {ypk:.3f} m/s^2, {vpk / s:.1f} km/h/m | {pitch:.3f} rad/s^2 |")


def presets_table():
    rows = []
    speeds = np.arange(20.0, 100.01, 1.0)
    for pitch in (1.5, 2.0, 3.0):
        road = presets.rumble_bars(pitch, n_bars=20)
        ds = _scan(road, speeds, f"rumble_p{pitch:g}")
        rows.append((f"rumble bars 0.3 m x 20 mm, pitch {pitch:g} m, 20 bars", ds, None))
    speeds = np.arange(15.0, 60.01, 1.0)
    for spacing in (60.0,):
        road = presets.round_top_humps(spacing, n_humps=3)
        ds = _scan(road, speeds, f"roundtop_{spacing:g}")
        rows.append((f"round-top 3.7 m x 75 mm, {spacing:g} m apart, 3 humps", ds, None))
    fig, out = _table_rows(rows, ISO_THRESHOLD)
    fig.axes[0].set_title("Realistic layouts (passage through the group)")
    fig.tight_layout()
    fig.savefig(FIG / "comfort_presets.png", dpi=120)
    print("Presets: layout | band a_w > 0.315 | band a_w > 2 x median | max a_w (speed, ISO "
          "label) | max We pitch")
    for label, _, bands, rel, _, _, pitch, vmax, ymax in out:
        print(f"| {label} | {_bands_text(bands)} | {_bands_text(rel)} | {ymax:.3f} m/s^2 at "
              f"{vmax:.0f} km/h ({jaxhump.comfort_label(ymax)}) | {pitch:.3f} rad/s^2 |")


if __name__ == "__main__":
    FIG.mkdir(parents=True, exist_ok=True)
    DATA.mkdir(parents=True, exist_ok=True)
    names = [a for a in sys.argv[1:] if not a.startswith("--")]
    what = names[0] if names else "all"
    if what in ("figs89", "all"):
        figs89()
    if what in ("table2", "all"):
        table2()
    if what in ("presets", "all"):
        presets_table()
