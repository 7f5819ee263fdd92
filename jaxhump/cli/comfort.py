"""`jaxhump comfort`: a comfort metric against speed through a hump zone, and its bad bands."""

from __future__ import annotations

import json

from .params import add_param_arguments, add_road_arguments, params_from_args, road_from_args
from .simulate import add_solver_arguments, solver_kwargs

_LAYOUT_FIELDS = ("h", "s1", "s2", "A", "sigma", "n_humps")

# The names of `_comfort.METRICS`, `_comfort.WINDOWS` and `_presets.PRESETS`, written out so
# that building the parser imports no JAX (a test checks that they agree).
METRIC_NAMES = ("rms_body_acc", "rms_seat_acc", "wk_rms", "we_rms_pitch", "vdv",
                "mtvv", "crest_factor", "peak_body_acc", "max_vibration_amplitude",
                "max_vibration_strength")
WINDOW_NAMES = ("passage", "passage+settle", "record")
LAYOUT_NAMES = ("seed", "round-top", "flat-top", "rumble-bars")


def register(sub) -> None:
    p = sub.add_parser(
        "comfort",
        help="ride comfort (ISO 2631) against speed through a hump zone; prints the bad bands",
        description="Drive through a finite hump zone from rest at each speed of a scan, "
        "compute ride-comfort metrics over a window, and report the speed bands where the "
        "chosen metric exceeds a threshold. Writes comfort_vs_speed.csv and .nc (all "
        "metrics), comfort_vs_speed.png and bands.json to --out.",
    )
    grid = p.add_mutually_exclusive_group()
    grid.add_argument("--speeds", nargs=3, type=float, default=None,
                      metavar=("FROM", "TO", "STEP"),
                      help="speed grid, km/h (default 10 90 1; TO included)")
    grid.add_argument("--speed", default=None, metavar="SPEC",
                      help="speed grid, km/h, as START:STOP:STEP, START:STOP:num=N or a "
                      "list 40,50,60 (instead of --speeds)")
    p.add_argument("--layout", choices=sorted(LAYOUT_NAMES), default="seed",
                   help="periodic hump layout preset (default: the seed's humps, s = 1 m, "
                   "delta = 50%%); --road KEY=VALUE overrides its fields. A street of "
                   "standard humps: --profile")
    zone = p.add_mutually_exclusive_group()
    zone.add_argument("--n-humps", type=int, default=None, help="humps in the zone")
    zone.add_argument("--zone-length", type=float, default=None,
                      help="zone length, m (rounded up to whole hump periods; default 50 m for "
                      "the seed layout, the preset's own count otherwise)")
    p.add_argument("--t-on", type=float, default=2.0, help="zone entry time, s (default 2)")
    p.add_argument("--t-settle", type=float, default=3.0,
                   help="record kept after the zone, s (default 3)")
    p.add_argument("--seat", type=float, default=0.0,
                   help="seat position ahead of the centre of mass, m (default 0)")
    p.add_argument("--metric", choices=list(METRIC_NAMES), default="wk_rms",
                   help="metric for the bands (default: Wk-weighted r.m.s.)")
    p.add_argument("--window", choices=list(WINDOW_NAMES), default="passage",
                   help="window of the metric (default: passage)")
    thr = p.add_mutually_exclusive_group()
    thr.add_argument("--threshold", type=float, default=None,
                     help="absolute threshold in the metric's unit, >= 0 (e.g. 0.315 m/s^2, ISO)")
    thr.add_argument("--relative", type=float, default=None,
                     help="threshold as a multiple of the scan's median (default 1.5)")
    p.add_argument("--dt-save", type=float, default=1e-3, help="sample spacing, s")
    add_solver_arguments(p)
    p.add_argument("--no-progress", action="store_true", help="no progress bar (as --quiet)")
    p.add_argument("--out", default="out", help="output folder (default out/)")
    add_param_arguments(p)
    add_road_arguments(p)
    p.set_defaults(func=run)


def _speed_grid(lo, hi, step):
    from ..core.validation import SPEED_MAX_KMH, check_real
    from .scan import speed_grid

    check_real("--speeds FROM", lo, lo=0.0, lo_open=True, unit="km/h")
    check_real("--speeds TO", hi, lo=lo, lo_open=True, hi=SPEED_MAX_KMH, unit="km/h")
    check_real("--speeds STEP", step, lo=0.0, lo_open=True, hi=hi - lo, unit="km/h")
    return speed_grid(lo, hi, step, "--speeds STEP")


def street_name(street) -> str:
    """A street in words, e.g. `3 x RoundTop h=0.075 length=3.7 at 20-140 m, MovingAverage`."""
    import dataclasses

    import numpy as np

    hump = street.humps[0]
    fields = [f"{f.name}={float(np.asarray(getattr(hump, f.name))):g}"
              for f in dataclasses.fields(hump) if np.asarray(getattr(hump, f.name)).size == 1]
    pos = [float(p) for p in street.positions]
    text = f"{len(pos)} x {type(hump).__name__} {' '.join(fields)} at {pos[0]:g}-{pos[-1]:g} m"
    if street.enveloping is not None:
        text += f", {type(street.enveloping).__name__}"
    if street.speed_profile is not None:
        text += ", slowing for each hump"
    return text


def _write_csv(ds, path) -> None:
    """The dataset as CSV, each column headed `name [unit]`."""
    frame = ds.to_dataframe()
    frame.index.name = f"{frame.index.name} [{ds[frame.index.name].attrs.get('units', '1')}]"
    frame.columns = [f"{c} [{ds[c].attrs.get('units', '1')}]" for c in frame.columns]
    frame.to_csv(path)


def run(args) -> int:
    from .outputs import OutputSet, interrupted

    names = ["comfort_vs_speed.csv", "comfort_vs_speed.nc", "comfort_vs_speed.png",
             "bands.json"]
    # The folder first: it needs no JAX, and a run that fails later leaves it as it was.
    with OutputSet(args.out, names, kind="comfort") as outs:
        from ..core.validation import check_int, check_real

        if args.speed is not None:
            from ..core.validation import check_speeds
            from ..sweep.grid import parse_axis

            try:  # the sweep's speed axis: its forms, bounds and messages
                values = parse_axis("speed", args.speed)
            except ValueError as err:
                raise ValueError(f"--{err}") from None
            speeds = check_speeds("--speed", values)
        else:
            speeds = _speed_grid(*(args.speeds or [10.0, 90.0, 1.0]))
        if args.n_humps is not None:
            check_int("--n-humps", args.n_humps, 1)
        if args.zone_length is not None:
            check_real("--zone-length", args.zone_length, lo=0.0, lo_open=True, unit="m")
        check_real("--t-on", args.t_on, lo=0.0, unit="s")
        check_real("--t-settle", args.t_settle, lo=0.0, unit="s")
        check_real("--seat", args.seat, unit="m")
        check_real("--dt-save", args.dt_save, lo=0.0, lo_open=True, unit="s")
        if args.relative is not None:
            check_real("--relative", args.relative, lo=0.0, lo_open=True)
        if args.threshold is not None:
            check_real("--threshold", args.threshold, lo=0.0)
        solver = solver_kwargs(args)
        from ..road.presets import PRESETS

        preset = PRESETS[args.layout]()
        defaults = {k: preset.seed_layout()[k] for k in _LAYOUT_FIELDS}
        vehicle, road = params_from_args(args, road_defaults=defaults)
        street = road_from_args(args, None)
        n_humps, zone_length = args.n_humps, args.zone_length
        if street is not None:
            if args.layout != "seed":
                raise ValueError(f"--layout {args.layout} is a periodic layout; with "
                                 f"--profile the street is set by --hump, --humps, --spacing")
            for flag, value in (("--n-humps", n_humps), ("--zone-length", zone_length)):
                if value is not None:
                    raise ValueError(f"{flag} shapes the periodic zone; with --profile give "
                                     f"--humps and --spacing (or --positions)")
            road = street
        elif n_humps is None and zone_length is None and args.layout == "seed":
            zone_length = 50.0

        import numpy as np

        from ..comfort.comfort import comfort_vs_speed, relative_threshold, vibration_bands
        from ..core.interrupt import deferred
        from ..plots.comfort import plot_comfort_vs_speed

        ds = comfort_vs_speed(
            vehicle, road, speeds, metric=args.metric, window=args.window, seat=args.seat,
            n_humps=n_humps, zone_length=zone_length, t_on=args.t_on, t_settle=args.t_settle,
            dt_save=args.dt_save, progress=not (args.no_progress or args.quiet), **solver,
        )
        with deferred():  # the speeds finished are written whole
            values = np.asarray(ds[args.metric])
            done = np.asarray(ds["speed"])
            complete = bool(ds.attrs["complete"])
            if not complete:
                outs.mark_partial()
            if args.threshold is not None:
                threshold, how = float(args.threshold), "absolute"
            else:
                factor = 1.5 if args.relative is None else float(args.relative)
                threshold = relative_threshold(values, factor)
                how = f"{factor:g} x median"
            bands = vibration_bands(done, values, threshold) if done.size >= 2 else []
            layout = args.layout if street is None else street_name(street)
            n_zone = ds.attrs["n_humps"] if street is None else len(street.humps)
            ds.attrs.update(threshold=threshold, threshold_rule=how, layout=layout)
            _write_csv(ds, outs.path("comfort_vs_speed.csv"))
            ds.to_netcdf(outs.path("comfort_vs_speed.nc"))
            unit = ds[args.metric].attrs["units"]
            title = layout if street is not None else (
                f"{args.layout} layout, s1 = {ds.attrs['s1_m']:g} m, s2 = {ds.attrs['s2_m']:g} m, "
                f"h = {ds.attrs['h_m'] * 1e3:g} mm, {n_zone} humps")
            fig = plot_comfort_vs_speed(ds, args.metric, threshold, title=title)
            fig.savefig(outs.path("comfort_vs_speed.png"), dpi=120)
            summary = {
                "metric": args.metric, "unit": unit, "window": args.window, "seat_m": args.seat,
                "threshold": threshold, "threshold_rule": how, "n_humps": n_zone, "layout": layout,
                "complete": complete, "n_speeds": int(done.size), "n_speeds_asked": len(speeds),
                "bands_kmh": [{"low": b.low, "high": b.high, "open_low": b.open_low,
                               "open_high": b.open_high} for b in bands],
            }
            outs.path("bands.json").write_text(json.dumps(summary, indent=2))
    if not complete:
        return interrupted("comfort", f"{done.size} of {len(speeds)} speeds", outs.files)
    print(f"{args.metric} over the {args.window} ({n_zone} humps), "
          f"{done[0]:g}-{done[-1]:g} km/h: max {values.max():.4g} {unit} at "
          f"{done[int(values.argmax())]:g} km/h, median {np.median(values):.4g} {unit}")
    print(f"threshold {threshold:.4g} {unit} ({how}): "
          + ("no band" if not bands else "; ".join(b.describe() for b in bands)))
    if not args.quiet:
        print("wrote " + ", ".join(str(f) for f in outs.files))
    return 0
