"""Every jaxhump number and figure of docs/validation.md.

    python docs/validation_figures.py            # scans, writes data + figures, prints tables
    python docs/validation_figures.py --reuse    # numbers, tables, figures from the stored scan
    python docs/validation_figures.py --quick    # a smoke run (3 speeds, nothing written)

One hump at a time on a flat road, crossed at constant speed from the static equilibrium,
with the exact model (adaptive Dopri8), the tandem-cam tyre enveloping (`TandemCam()`) and,
for the library's cars (`small_car`, `mid_size_car`, `van`), their unilateral tyres and
travel stops as the presets have them. The seed's Table 1 vehicle (`Vehicle()`) runs over
the same enveloped humps with its own force laws (bilateral tyres, no stops). Per speed:
peak vertical acceleration at the driver's seat (a body point 0.3 m ahead of the centre of
mass, unweighted) and at the centre of mass, the time each wheel is off the road, and how
far the suspension goes into its bump and rebound stops.

Writes `docs/data/validation_scan.npz` (the arrays), `docs/data/validation_numbers.json`
(every number the page quotes, read by `tests/test_validation_page.py`) and
`docs/figures/validation_*.png`.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

import jaxhump
from jaxhump import RoundTop, Sinusoidal, Street, TandemCam, Vehicle
from jaxhump.model import vehicles

HERE = Path(__file__).parent
DATA = HERE / "data"
FIGURES = HERE / "figures"
G = 9.80665
SEAT = 0.3  # m ahead of the centre of mass
HUMP_AT = 1.0  # m: where the hump starts; the front wheel is at 0 at t = 0
AFTER = 1.5  # s of record after the rear wheel leaves the hump
N_SAMPLES = 6001  # samples per record (spacing <= 1 ms)
SPEEDS = np.arange(10.0, 70.01, 5.0)
SPAN = 12.0  # s: one step limit for every scan (a new limit would compile a new program)
QUICK_SPEEDS = np.array([15.0, 30.0, 45.0])
RTOL, ATOL = 1e-7, 1e-9

# The humps of the sources (docs/validation.md says which source each one stands for).
HUMPS = {
    "brrc_sine_120x4800": Sinusoidal(h=0.12, ramp=2.4),
    "uk_roundtop_75x3700": RoundTop(h=0.075, length=3.7),
    "uk_roundtop_100x3700": RoundTop(h=0.10, length=3.7),
    "trl_short_50x900": RoundTop(h=0.05, length=0.9),
    "us_14ft_3in": RoundTop(h=0.0762, length=4.2672),
    "us_22ft_3in": Sinusoidal(h=0.0762, ramp=1.8288, plateau=3.048),
}
VEHICLE_NAMES = ("seed", "small_car", "mid_size_car", "van")
HISTORY_HUMPS = ("uk_roundtop_75x3700", "brrc_sine_120x4800")  # seed against the car
HISTORY_SPEED = 30.0  # km/h
SEED_HUMPS = ("brrc_sine_120x4800", "uk_roundtop_75x3700", "trl_short_50x900")
OUTPUTS = ("peak_seat", "peak_body", "air_front", "air_rear", "bump_pen", "rebound_pen", "ok")


def vehicle(name: str) -> Vehicle:
    return Vehicle() if name == "seed" else vehicles.preset(name)


def street(hump, enveloping=True) -> Street:
    return Street(humps=(hump,), positions=jnp.array([HUMP_AT]),
                  enveloping=TandemCam() if enveloping else None)


def record_end(veh: Vehicle, road: Street, v_min_kmh: float) -> float:
    """Seconds until the slowest speed's rear wheel has left the hump, plus AFTER."""
    _, t_out = road.crossing_times(v_min_kmh / 3.6, float(veh.wheelbase))
    return float(t_out) + AFTER


@eqx.filter_jit
def _scan(veh, road, speeds_ms, ts, options):
    ds = veh.static_deflections()
    dt = ts[1] - ts[0]

    def one(v):
        res = jaxhump.solve(veh, road, v, jnp.zeros(8), ts[0], ts[-1], ts, options)
        y = res.ys
        theta, thetad = y[:, 2], y[:, 3]
        seat = res.body_acc - SEAT * (jnp.cos(theta) * res.pitch_acc - jnp.sin(theta) * thetad**2)
        x_fd, _, x_rd, _ = jax.vmap(lambda t: road.wheel_inputs(t, v, veh.wheelbase))(ts)
        lift_f = (y[:, 4] - ds.f1 - x_fd) > 0.0
        lift_r = (y[:, 6] - ds.r1 - x_rd) > 0.0
        comp_f = ds.f2 - (y[:, 0] - y[:, 4] - veh.l_f * jnp.sin(theta))
        comp_r = ds.r2 - (y[:, 0] - y[:, 6] + veh.l_r * jnp.sin(theta))
        if veh.travel_stops:
            bump = jnp.maximum(jnp.max(comp_f - veh.bump_stop_f), jnp.max(comp_r - veh.bump_stop_r))
            rebound = jnp.maximum(jnp.max(veh.rebound_stop_f - comp_f),
                                  jnp.max(veh.rebound_stop_r - comp_r))
        else:
            bump = rebound = jnp.asarray(jnp.nan)
        return (jnp.max(jnp.abs(seat)), jnp.max(jnp.abs(res.body_acc)),
                jnp.sum(lift_f) * dt, jnp.sum(lift_r) * dt, bump, rebound, res.ok, seat)

    return jax.vmap(one)(speeds_ms)


def scan(veh: Vehicle, road: Street, speeds_kmh, slowest_kmh=None) -> dict:
    """The per-speed outputs (OUTPUTS) of one vehicle over one hump; the record (and so the
    sampling) is long enough for `slowest_kmh`, by default the slowest of `speeds_kmh`."""
    speeds_kmh = np.asarray(speeds_kmh, dtype=float)
    slowest = float(speeds_kmh.min()) if slowest_kmh is None else float(slowest_kmh)
    t_end = record_end(veh, road, slowest)
    ts = jnp.linspace(0.0, t_end, N_SAMPLES)
    options = jaxhump.SolverOptions(rtol=RTOL, atol=ATOL).resolved(span=SPAN, max_humps=1)
    out = _scan(veh, road, jnp.asarray(speeds_kmh / 3.6), ts, options)
    res = {k: np.asarray(o) for k, o in zip(OUTPUTS + ("seat",), out)}
    res["ts"] = np.asarray(ts)
    if not res["ok"].all():
        bad = speeds_kmh[~res["ok"].astype(bool)]
        raise jaxhump.SolverError(f"the solver failed at {bad.tolist()} km/h")
    return res


def compute(speeds) -> dict:
    data = {"speed_kmh": np.asarray(speeds)}
    for hname, hump in HUMPS.items():
        road = street(hump)
        for vname in VEHICLE_NAMES:
            if vname == "seed" and hname not in SEED_HUMPS:
                continue
            t0 = time.perf_counter()
            res = scan(vehicle(vname), road, speeds)
            for k in OUTPUTS[:-1]:
                data[f"{hname}/{vname}/{k}"] = res[k]
            if hname in HISTORY_HUMPS and HISTORY_SPEED in speeds:
                i = int(np.nonzero(np.asarray(speeds) == HISTORY_SPEED)[0][0])
                data[f"{hname}/{vname}/history_t"] = res["ts"]
                data[f"{hname}/{vname}/history_seat"] = res["seat"][i]
            print(f"  {hname} {vname}: {time.perf_counter() - t0:.1f} s", flush=True)
    # The tyre model's share: the mid-size car with point contact on two humps.
    for hname in ("brrc_sine_120x4800", "uk_roundtop_75x3700", "trl_short_50x900"):
        res = scan(vehicle("mid_size_car"), street(HUMPS[hname], enveloping=False), speeds)
        data[f"{hname}/mid_size_car_point/peak_seat"] = res["peak_seat"]
    return data


def speed_at(speeds, values, level):
    """First speed (km/h) at which `values` reach `level`, interpolated; None if never,
    `"<=V"` if already at the first grid speed V."""
    above = np.nonzero(values >= level)[0]
    if above.size == 0:
        return None
    i = above[0]
    if i == 0:
        return f"<={speeds[0]:g}"
    s0, s1, a0, a1 = speeds[i - 1], speeds[i], values[i - 1], values[i]
    return float(s0 + (level - a0) * (s1 - s0) / (a1 - a0))


def at(speeds, values, v):
    return float(np.interp(v, speeds, values))


def numbers(data) -> dict:
    """Every number the page quotes, rounded as quoted."""
    sp = data["speed_kmh"]
    cars = VEHICLE_NAMES[1:]
    out: dict = {"settings": {"seat_m": SEAT, "rtol": RTOL, "atol": ATOL,
                              "speeds_kmh": [float(sp[0]), float(sp[-1]), float(sp[1] - sp[0])],
                              "enveloping": "TandemCam()"}}

    def g(h, v, s, key="peak_seat"):
        return round(at(sp, data[f"{h}/{v}/{key}"], s) / G, 3)

    # BRRC: sinusoid 12 cm x 4.8 m, V85 = 30 km/h, about 0.5 g there.
    out["brrc_30kmh_g"] = {v: g("brrc_sine_120x4800", v, 30.0) for v in VEHICLE_NAMES}
    out["brrc_30kmh_g"]["cars_mean"] = round(float(np.mean(
        [at(sp, data[f"brrc_sine_120x4800/{v}/peak_seat"], 30.0) for v in cars])) / G, 3)
    # Speed at which each car reaches 0.5 g, per hump.
    out["speed_at_0.5g_kmh"] = {
        h: {v: _round(speed_at(sp, data[f"{h}/{v}/peak_seat"] / G, 0.5), 1) for v in cars}
        for h in HUMPS
    }
    # Growth with speed: peak seat g at 15, 30, 45 km/h per hump, mid-size car and seed.
    out["peak_g_vs_speed"] = {
        h: {v: [g(h, v, s) for s in (15.0, 30.0, 45.0)] for v in ("mid_size_car", "seed")
            if f"{h}/{v}/peak_seat" in data}
        for h in HUMPS
    }
    # Tyre model: point contact against tandem cams, mid-size car, 30 km/h.
    out["tyre_model_30kmh_g"] = {
        h: {"cams": g(h, "mid_size_car", 30.0),
            "point": round(at(sp, data[f"{h}/mid_size_car_point/peak_seat"], 30.0) / G, 3)}
        for h in ("brrc_sine_120x4800", "uk_roundtop_75x3700", "trl_short_50x900")
    }
    # Seed against the mid-size car on the UK round-top and the BRRC sinusoid.
    seed_vs = {}
    for h in ("uk_roundtop_75x3700", "brrc_sine_120x4800"):
        rows = []
        for s in (15.0, 20.0, 30.0, 40.0, 50.0):
            row = {"speed_kmh": s}
            for v in ("seed", "mid_size_car"):
                row[v] = {
                    "seat_g": g(h, v, s),
                    "body_g": g(h, v, s, "peak_body"),
                    "air_front_ms": round(1e3 * at(sp, data[f"{h}/{v}/air_front"], s), 1),
                    "air_rear_ms": round(1e3 * at(sp, data[f"{h}/{v}/air_rear"], s), 1),
                }
            rows.append(row)
        seed_vs[h] = rows
    out["seed_vs_car"] = seed_vs
    # Stops: largest penetration into the bump / rebound stops over the scan, mm, per car.
    out["stops_max_mm"] = {
        h: {v: [round(1e3 * float(np.max(data[f"{h}/{v}/bump_pen"])), 1),
                round(1e3 * float(np.max(data[f"{h}/{v}/rebound_pen"])), 1)] for v in cars}
        for h in HUMPS
    }
    # First speed at which a car's wheel leaves the road, per hump.
    out["first_liftoff_kmh"] = {
        h: {v: _first(sp, np.maximum(data[f"{h}/{v}/air_front"], data[f"{h}/{v}/air_rear"]) > 0)
            for v in cars}
        for h in HUMPS
    }
    # Modes against TRL SR12's measured 1.75 Hz body heave and 10-15 Hz wheel hop.
    modes = {}
    for v in VEHICLE_NAMES:
        m = vehicles.linear_modes(vehicle(v))
        modes[v] = {"bounce_hz": round(m["bounce"].frequency_hz, 2),
                    "front_hop_hz": round(m["front_hop"].frequency_hz, 2),
                    "rear_hop_hz": round(m["rear_hop"].frequency_hz, 2)}
    out["modes"] = modes
    return out


def _round(x, nd):
    return round(x, nd) if isinstance(x, float) else x


def _fmt(x, nd=2):
    if x is None:
        return "-"
    return x if isinstance(x, str) else f"{x:.{nd}f}"


def tables(nums) -> dict[str, str]:
    """The page's tables of jaxhump numbers, as Markdown (the page holds them verbatim)."""
    t = {}
    b = nums["brrc_30kmh_g"]
    t["brrc"] = "\n".join([
        "| vehicle | peak seat acceleration at 30 km/h, g |",
        "|---|---|",
        *[f"| {v} | {b[v]:.3f} |" for v in VEHICLE_NAMES],
        f"| mean of the three cars | {b['cars_mean']:.3f} |",
    ])
    s05 = nums["speed_at_0.5g_kmh"]
    lift = nums["first_liftoff_kmh"]
    labels = {
        "brrc_sine_120x4800": "sinusoidal 120 mm x 4.8 m",
        "uk_roundtop_75x3700": "round-top 75 mm x 3.7 m",
        "uk_roundtop_100x3700": "round-top 100 mm x 3.7 m",
        "trl_short_50x900": "round-top 50 mm x 0.9 m",
        "us_14ft_3in": "round-top 76 mm x 4.27 m (14 ft)",
        "us_22ft_3in": "sinusoidal ramps, 76 mm x 6.71 m (22 ft, 3.05 m plateau)",
    }
    cars = VEHICLE_NAMES[1:]
    rows = ["| hump | speed at 0.5 g: small / mid-size / van, km/h "
            "| first wheel lift-off: small / mid-size / van, km/h |", "|---|---|---|"]
    for h, lab in labels.items():
        sp = " / ".join(_fmt(s05[h][v], 1) for v in cars)
        lo = " / ".join(_fmt(lift[h][v], 0) for v in cars)
        rows.append(f"| {lab} | {sp} | {lo} |")
    t["speed_at_0.5g"] = "\n".join(rows)
    rows = ["| hump | mid-size car at 15 / 30 / 45 km/h, g | seed at 15 / 30 / 45 km/h, g |",
            "|---|---|---|"]
    for h, lab in labels.items():
        pg = nums["peak_g_vs_speed"][h]
        car = " / ".join(f"{x:.3f}" for x in pg["mid_size_car"])
        seed = " / ".join(f"{x:.3f}" for x in pg["seed"]) if "seed" in pg else "-"
        rows.append(f"| {lab} | {car} | {seed} |")
    t["growth"] = "\n".join(rows)
    rows = ["| hump | tandem cams, g | point contact, g |", "|---|---|---|"]
    for h, d in nums["tyre_model_30kmh_g"].items():
        rows.append(f"| {labels[h]} | {d['cams']:.3f} | {d['point']:.3f} |")
    t["tyre"] = "\n".join(rows)
    for h in ("uk_roundtop_75x3700", "brrc_sine_120x4800"):
        rows = ["| speed km/h | seed: seat g | seed: body g | seed: wheel off road f / r, ms "
                "| mid-size: seat g | mid-size: body g | mid-size: wheel off road f / r, ms |",
                "|---|---|---|---|---|---|---|"]
        for r in nums["seed_vs_car"][h]:
            a, c = r["seed"], r["mid_size_car"]
            rows.append(
                f"| {r['speed_kmh']:.0f} | {a['seat_g']:.3f} | {a['body_g']:.3f} "
                f"| {a['air_front_ms']:.1f} / {a['air_rear_ms']:.1f} | {c['seat_g']:.3f} "
                f"| {c['body_g']:.3f} | {c['air_front_ms']:.1f} / {c['air_rear_ms']:.1f} |")
        t[f"seed_vs_car/{h}"] = "\n".join(rows)
    rows = ["| hump | closest approach to the bump stop / rebound stop, mm (small / mid-size / "
            "van; > 0: into the stop) |", "|---|---|"]
    for h, lab in labels.items():
        st = nums["stops_max_mm"][h]
        rows.append(f"| {lab} | " + "; ".join(f"{st[v][0]:.1f} / {st[v][1]:.1f}" for v in cars)
                    + " |")
    t["stops"] = "\n".join(rows)
    m = nums["modes"]
    t["modes"] = "\n".join([
        "| vehicle | bounce, Hz | front / rear wheel hop, Hz |", "|---|---|---|",
        *[f"| {v} | {m[v]['bounce_hz']:.2f} | {m[v]['front_hop_hz']:.2f} / "
          f"{m[v]['rear_hop_hz']:.2f} |" for v in VEHICLE_NAMES],
    ])
    return t


def _first(speeds, flags):
    idx = np.nonzero(flags)[0]
    return None if idx.size == 0 else float(speeds[idx[0]])


def figures(data) -> None:
    from matplotlib.figure import Figure

    sp = data["speed_kmh"]
    colors = {"seed": "k", "small_car": "tab:blue", "mid_size_car": "tab:orange",
              "van": "tab:green"}
    titles = {
        "brrc_sine_120x4800": "sinusoidal 120 mm x 4.8 m (BRRC)",
        "uk_roundtop_75x3700": "round-top 75 mm x 3.7 m (UK)",
        "uk_roundtop_100x3700": "round-top 100 mm x 3.7 m (UK)",
        "trl_short_50x900": "round-top 50 mm x 0.9 m (TRL PR32)",
        "us_14ft_3in": "round-top 3 in x 14 ft (US)",
        "us_22ft_3in": "3 in x 22 ft, 10 ft plateau (US)",
    }
    fig = Figure(figsize=(10, 6.2))
    axes = fig.subplots(2, 3, sharex=True).ravel()
    for ax, h in zip(axes, HUMPS):
        for v in VEHICLE_NAMES:
            if f"{h}/{v}/peak_seat" in data:
                ax.plot(sp, data[f"{h}/{v}/peak_seat"] / G, color=colors[v], lw=1.4, label=v)
        if f"{h}/mid_size_car_point/peak_seat" in data:
            ax.plot(sp, data[f"{h}/mid_size_car_point/peak_seat"] / G, color=colors["mid_size_car"],
                    ls="--", lw=1, label="mid_size_car, point contact")
        ax.axhline(0.5, color="0.5", lw=0.8, ls=":")
        ax.set_title(titles[h], fontsize=9)
        ax.grid(alpha=0.3)
    axes[0].plot([30.0], [0.5], "r*", ms=11, label="BRRC: V85 30 km/h at about 0.5 g")
    for ax in axes[3:]:
        ax.set_xlabel("speed, km/h")
    for ax in axes[::3]:
        ax.set_ylabel("peak seat acceleration, g")
    handles, labels = [], []
    for ax in axes[:3]:
        for hnd, lab in zip(*ax.get_legend_handles_labels()):
            if lab not in labels:
                handles.append(hnd)
                labels.append(lab)
    fig.legend(handles, labels, loc="lower center", ncol=3, fontsize=8, frameon=False)
    fig.subplots_adjust(bottom=0.17, top=0.94, hspace=0.3, wspace=0.25)
    fig.savefig(FIGURES / "validation_peak_vs_speed.png", dpi=80)

    fig = Figure(figsize=(10, 5.6))
    ax = fig.subplots(2, 2)
    for col, h in enumerate(("uk_roundtop_75x3700", "brrc_sine_120x4800")):
        for v in ("seed", "mid_size_car"):
            ax[0, col].plot(sp, data[f"{h}/{v}/peak_seat"] / G, color=colors[v], label=v)
            air = 1e3 * np.maximum(data[f"{h}/{v}/air_front"], data[f"{h}/{v}/air_rear"])
            ax[0, col].set_title(titles[h], fontsize=9)
            if v == "mid_size_car":
                twin = ax[0, col].twinx()
                twin.bar(sp, air, width=1.5, color=colors[v], alpha=0.25)
                twin.set_ylabel("longest wheel flight, ms", fontsize=8)
        ax[0, col].set_xlabel("speed, km/h")
        ax[0, col].set_ylabel("peak seat acceleration, g")
        ax[0, col].legend(fontsize=8, loc="upper left")
        ax[0, col].grid(alpha=0.3)
        for v in ("seed", "mid_size_car"):
            t, a = data[f"{h}/{v}/history_t"], data[f"{h}/{v}/history_seat"]
            keep = t <= 2.5
            ax[1, col].plot(t[keep], a[keep] / G, color=colors[v], label=v)
        ax[1, col].set_xlabel("time, s (front wheel at the hump's start at 0.12 s)")
        ax[1, col].set_ylabel("seat acceleration at 30 km/h, g")
        ax[1, col].grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(FIGURES / "validation_seed_vs_car.png", dpi=80)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--reuse", action="store_true", help="read the stored scan, do not compute")
    p.add_argument("--quick", action="store_true", help="3 speeds, nothing written")
    args = p.parse_args()
    t0 = time.perf_counter()
    npz = DATA / "validation_scan.npz"
    if args.reuse:
        data = dict(np.load(npz))
    else:
        data = compute(QUICK_SPEEDS if args.quick else SPEEDS)
    nums = numbers(data)
    for name, table in tables(nums).items():
        print(f"\n<!-- {name} -->\n{table}")
    if args.quick:
        return
    if not args.reuse:
        np.savez_compressed(npz, **data)
    (DATA / "validation_numbers.json").write_text(json.dumps(nums, indent=1) + "\n")
    figures(data)
    print(f"done in {time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
