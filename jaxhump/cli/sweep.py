"""`jaxhump sweep`: a speed x layout grid on Dask, stored in zarr, with maps.

Over the seed's hump road (the default) the axes are `--speed`, `--width`, `--duty`,
`--height` (and `--A`, `--sigma`); over a street of standard humps (`--profile NAME`) they are
`--speed`, the profile's fields by their names (`--hump h=0.05,0.075 length=3.7`) and
`--spacing`, with `--humps N` equally spaced humps from `--first-at`.
"""

from __future__ import annotations

import sys
import warnings
from pathlib import Path

from .params import add_param_arguments, params_from_args

_AXIS_HELP = "a number, a list 'a,b,c', a range 'START:STOP:STEP' or 'START:STOP:num=N'"


def register(sub) -> None:
    p = sub.add_parser(
        "sweep", help="map a metric over speed x width x duty x height (Dask, zarr store)",
        description="Run or resume a sweep over a grid of speeds and hump layouts. Each chunk "
        "of grid points is one compiled call on a Dask worker; results are written to a zarr "
        "store as they arrive, and a run started again skips the stored chunks.",
    )
    p.add_argument("--config", metavar="FILE",
                   help="TOML file with [grid], [sweep], [vehicle], [road] tables "
                   "(options given here win)")
    p.add_argument("--speed", metavar="SPEC", help=f"speeds, km/h: {_AXIS_HELP}")
    p.add_argument("--width", metavar="SPEC", help="hump period lengths s = s1 + s2, m "
                   "(default: the road's)")
    p.add_argument("--duty", metavar="SPEC", help="duty ratios delta = s1/s (default: the road's)")
    p.add_argument("--height", metavar="SPEC", help="hump heights h, m (default: the road's)")
    p.add_argument("--A", dest="A", metavar="SPEC", help="roughness amplitudes, m (optional axis)")
    p.add_argument("--sigma", metavar="SPEC", help="roughness frequency ratios (optional axis)")
    p.add_argument("--profile", metavar="NAME", default=None,
                   help="sweep a street of standard humps instead of the seed's hump road: "
                   "round_top, sinusoidal, flat_top, trapezoid or rumble_bars")
    p.add_argument("--hump", nargs="+", default=[], metavar="NAME=SPEC",
                   help="with --profile: the profile's fields as axes, by the profile's names "
                   "(round_top: h length; sinusoidal, flat_top: h ramp plateau; trapezoid: h "
                   "s1; rumble_bars: h width pitch bevel), each SPEC as for --speed (one value "
                   "fixes the field); fields not given keep the profile's defaults")
    p.add_argument("--spacing", metavar="SPEC", default=None,
                   help="with --profile: hump spacing start to start, m (an axis; one value "
                   "fixes it; needed for more than one hump)")
    p.add_argument("--humps", type=int, default=None,
                   help="with --profile: number of equally spaced humps (default 1)")
    p.add_argument("--first-at", type=float, default=None,
                   help="with --profile: start of the first hump, m from where the car "
                   "starts at rest (default 20)")
    p.add_argument("--enveloping", choices=["none", "moving_average", "tandem_cam"],
                   default=None, help="with --profile: tyre enveloping (default none: point "
                   "contact)")
    p.add_argument("--contact-length", type=float, default=None,
                   help="with --enveloping moving_average: its length, m (default 0.2)")
    p.add_argument("--t-settle", type=float, default=None,
                   help="with --profile: record kept after the last wheel leaves the last "
                   "hump, s (3)")
    p.add_argument("--window", choices=["passage", "passage+settle", "record"], default=None,
                   help="with --profile: window of the metrics (default passage)")
    p.add_argument("--seat", type=float, default=None,
                   help="seat position ahead of the centre of mass for the seat metrics, m (0)")
    p.add_argument("--out", default="sweep.zarr", help="zarr store folder (default sweep.zarr)")
    p.add_argument("--overwrite", action="store_true",
                   help="discard whatever the store holds instead of resuming")
    p.add_argument("--workers", type=int, default=None,
                   help="local worker processes (default 2; 0: this process, no Dask)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="address of a running Dask scheduler, e.g. tcp://host:8786")
    p.add_argument("--chunk-size", type=int, default=None, help="points per chunk (default 64)")
    p.add_argument("--max-chunks", type=int, default=None,
                   help="stop after this many new chunks (resume later)")
    p.add_argument("--metrics", nargs="+", default=None, metavar="NAME",
                   help="stored metrics, names of the metric registry: rms_body_acc (m/s^2), "
                   "p2p_disp (m), wk_rms (ISO 2631-1 Wk-weighted at the seat, m/s^2), "
                   "rms_seat_acc, we_rms_pitch, vdv, mtvv, crest_factor, peak_body_acc, "
                   "max_vibration_amplitude, max_vibration_strength (default rms_body_acc "
                   "p2p_disp)")
    p.add_argument("--t-end", type=float, default=None, help="simulated time per point, s (20)")
    p.add_argument("--t-transient", type=float, default=None,
                   help="start of the metrics' window, s (10)")
    p.add_argument("--dt-save", type=float, default=None, help="save spacing, s (0.001)")
    p.add_argument("--dt", type=float, default=None,
                   help="fixed RK4 step, s (default: adaptive Dopri8)")
    p.add_argument("--rtol", type=float, default=None, help="relative tolerance (1e-8)")
    p.add_argument("--atol", type=float, default=None, help="absolute tolerance (1e-10)")
    p.add_argument("--max-steps", type=int, default=None, help="solver step limit per point")
    p.add_argument("--x0", choices=["equilibrium", "seed"], default=None,
                   help="initial condition (default: static equilibrium)")
    p.add_argument("--metric", default=None,
                   help="metric of the maps, one of the stored --metrics (default: the first)")
    p.add_argument("--v-min", type=float, default=None,
                   help="lowest legal speed for the maps, km/h")
    p.add_argument("--v-limit", type=float, default=None, help="speed limit for the maps, km/h")
    p.add_argument("--threshold", type=float, default=None,
                   help="metric value marking the bad bands "
                   "(default 0.315 m/s^2 for accelerations)")
    p.add_argument("--plot", metavar="FILE", default=None,
                   help="PNG of the maps (default: beside the store, <out>_<metric>.png)")
    p.add_argument("--no-plot", action="store_true", help="write no maps")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_param_arguments(p)
    p.set_defaults(func=run)


_SETTING_ARGS = ("t_end", "t_transient", "dt_save", "dt", "rtol", "atol", "max_steps", "x0",
                 "metrics", "seat", "t_settle", "window")

_HUMP_ROAD_AXES = ("width", "duty", "height", "A", "sigma")

#: Keys of a TOML `[road]` table of a street, beside the profile's fields.
_STREET_KEYS = ("profile", "n_humps", "spacing", "first_at", "enveloping", "contact_length")


def _pairs(pairs, option: str) -> dict:
    out = {}
    for pair in pairs:
        key, sep, value = pair.partition("=")
        if not sep or not key.strip():
            raise ValueError(f"{option} expects NAME=SPEC, got {pair!r}")
        out[key.strip()] = value
    return out


def _street(args, road: dict, axes: dict):
    """The street swept (`--profile` or `[road] profile`), or None for the hump road.

    `road` is the config's `[road]` table (the street's fixed values), `axes` the grid's
    axes given so far (their first values stand in for the swept fields, so that the street
    built here is one the grid holds).
    """
    import dataclasses

    from ..road.street import Street
    from ..sweep.grid import PROFILES, STREET_AXES, parse_axis, profile_name

    road = dict(road)
    name = args.profile if args.profile is not None else road.get("profile")
    if name is None:
        return None
    key = profile_name(name)
    cls = PROFILES[key]
    for option in _HUMP_ROAD_AXES:
        if getattr(args, option) is not None:
            raise ValueError(
                f"--{option} is an axis of the seed's hump road; a street of {key} humps "
                f"sweeps --hump NAME=SPEC with NAME one of "
                f"{[f.name for f in dataclasses.fields(cls) if not f.metadata.get('static')]} "
                f"and --spacing"
            )
    if args.road:
        raise ValueError(f"--road sets fields of the seed's hump road; a street of {key} "
                         f"humps takes its fields as --hump NAME=SPEC")
    fields = [f.name for f in dataclasses.fields(cls)]
    fixed = {k: v for k, v in road.items() if k not in _STREET_KEYS}
    unknown = sorted(set(fixed) - set(fields))
    if unknown:
        raise ValueError(f"unknown key(s) {unknown} in [road] for a street of {key} humps; "
                         f"accepted: {list(_STREET_KEYS) + fields}")
    for k, spec in axes.items():
        if k in fields and k in STREET_AXES:
            fixed[k] = float(parse_axis(k, spec, STREET_AXES)[0])
    hump = cls(**fixed)
    n_humps = args.humps if args.humps is not None else road.get("n_humps", 1)
    if "spacing" in axes:
        spacing = float(parse_axis("spacing", axes["spacing"], STREET_AXES)[0])
    else:
        spacing = road.get("spacing")
    if spacing is None:
        if n_humps != 1:
            raise ValueError(f"--spacing: a street of {n_humps} humps needs their spacing, m "
                             f"(--spacing SPEC or spacing in [road])")
        spacing = float(hump.length)
    first_at = args.first_at if args.first_at is not None else road.get("first_at", 20.0)
    envelope = args.enveloping if args.enveloping is not None else road.get("enveloping",
                                                                              "none")
    contact = (args.contact_length if args.contact_length is not None
               else road.get("contact_length"))
    if envelope not in ("none", "moving_average", "tandem_cam"):
        raise ValueError(f"enveloping = {envelope!r} is not one of 'none', 'moving_average', "
                         f"'tandem_cam'")
    if contact is not None and envelope != "moving_average":
        raise ValueError("--contact-length is the length of the moving_average enveloping; "
                         "give --enveloping moving_average")
    from ..road.enveloping import MovingAverage, TandemCam

    env = {"none": None, "tandem_cam": TandemCam(),
           "moving_average": MovingAverage() if contact is None else MovingAverage(
               length=contact)}[envelope]
    return Street.equally_spaced(hump, n_humps, spacing, first_at=first_at, enveloping=env)


def _fail(message: str) -> int:
    print(f"jaxhump sweep: error: {message}", file=sys.stderr)
    return 1


def _map_output(png: Path):
    """The map's `OutputSet`, checked before any work: a PNG path whose folder can be
    written, and no file there that jaxhump did not write."""
    from .outputs import OutputSet

    if png.suffix.lower() != ".png":
        raise ValueError(f"--plot {str(png)!r}: the map is a PNG file; name a path ending "
                         f"in .png")
    if png.is_dir():
        raise ValueError(f"--plot {str(png)!r} is a folder, not a PNG file path")
    for folder in png.parents:
        if folder.exists():
            if not folder.is_dir():
                raise ValueError(f"--plot {str(png)!r} lies under {str(folder)!r}, a file")
            break
    return OutputSet(png.parent, [png.name], kind=f"sweep map {png.name}",
                     option="--plot").check()


def run(args) -> int:
    """Exit codes: 0 done, 2 bad input (raised as ValueError, printed by `jaxhump.cli`), 1 a
    failure: the store is being written by another run, the scheduler cannot be reached."""
    from ..sweep.engine import (
        SweepEngineError,
        SweepGrid,
        SweepSettings,
        SweepStoreBusyError,
        load_sweep_config,
        run_sweep,
    )
    from ..sweep.store import check_output

    cfg = load_sweep_config(args.config) if args.config else {
        "grid": {}, "sweep": {}, "vehicle": {}, "road": {}}
    grid_spec = dict(cfg["grid"])
    street_axes = _pairs(args.hump, "--hump")
    if args.spacing is not None:
        street_axes["spacing"] = args.spacing
    street = _street(args, cfg["road"], grid_spec | street_axes)
    if street is None and (street_axes or args.humps is not None or args.first_at is not None
                           or args.enveloping is not None or args.contact_length is not None):
        raise ValueError("--hump, --spacing, --humps, --first-at, --enveloping and "
                         "--contact-length shape a street: give --profile NAME")
    # The config file's tables (typed by its schema) come before the command line's
    # --vehicle/--road pairs, so that the command line wins.
    vehicle, road = params_from_args(
        args, tables={"vehicle": cfg["vehicle"], "road": cfg["road"] if street is None else {}})

    for name in ("speed", "width", "duty", "height", "A", "sigma"):
        if getattr(args, name) is not None:
            grid_spec[name] = getattr(args, name)
    if street is not None:
        grid_spec |= street_axes
        road = street
    grid = SweepGrid.from_dict(grid_spec, road=road)

    sweep = dict(cfg["sweep"])
    chunk_size = sweep.pop("chunk_size", 64)
    if args.chunk_size is not None:
        chunk_size = args.chunk_size
    for name in _SETTING_ARGS:
        if getattr(args, name) is not None:
            sweep[name] = getattr(args, name)
    if "metrics" in sweep:
        sweep["metrics"] = tuple(sweep["metrics"])
    settings = SweepSettings(**sweep)
    metric = args.metric or settings.metrics[0]
    if metric not in settings.metrics:
        raise ValueError(f"--metric {metric!r} is not among the stored metrics "
                         f"{list(settings.metrics)}")
    workers = 2 if args.workers is None else args.workers
    if not args.no_plot:
        from ..plots.sweep import check_map_args

        check_map_args(args.v_min, args.v_limit, args.threshold)

    out = Path(args.out)
    # Refused here already (run_sweep checks again), so that a bad --out prints one line.
    check_output(out, args.overwrite)
    named = out if out.name else out.resolve()
    png = Path(args.plot) if args.plot else named.with_name(f"{named.stem}_{metric}.png")
    map_out = None if args.no_plot else _map_output(png)

    where = "" if street is None else (
        f" over a street of {len(street.humps)} {grid.layout.profile} hump(s)")
    print(f"sweep: {grid}{where}, chunk size {chunk_size}, store {args.out}")
    try:
        try:
            with warnings.catch_warnings():
                # The summary below reports failed points and repaired chunks in its own words.
                warnings.filterwarnings("ignore", message=r".*(sweep point|checksum check)",
                                        category=RuntimeWarning)
                summary = run_sweep(
                    grid, args.out, vehicle=vehicle, road=None if street is not None else road,
                    settings=settings,
                    chunk_size=chunk_size, workers=workers, scheduler=args.scheduler,
                    overwrite=args.overwrite, progress=not args.no_progress,
                    max_chunks=args.max_chunks,
                )
        except (SweepStoreBusyError, SweepEngineError) as err:
            return _fail(str(err))
        except KeyboardInterrupt:
            print(f"interrupted: the chunks finished so far are stored in {args.out}; run the same "
                  f"command again to resume")
            return 130
        if summary.repaired:
            from ..sweep.store import describe_bad

            print(f"{len(summary.repaired)} stored chunk(s) failed their checksum check and were "
                  f"recomputed: {describe_bad(summary.repaired)}")
        print(f"{len(summary.computed)} chunk(s) computed, {summary.skipped} already stored, "
              f"{summary.n_chunks} in all (chunk shape {summary.block_shape}); "
              f"{'complete' if summary.complete else 'incomplete: run again to resume'}")
        if summary.n_failed:
            print(f"{summary.n_failed} point(s) failed (solver_ok = False, metrics NaN), e.g. "
                  f"{summary.failed_points[:3]}")
        if map_out is not None:
            from ..plots.sweep import plot_sweep_maps

            with map_out:  # written whole, or not at all
                if not summary.complete:  # a map of part of the grid
                    map_out.mark_partial()
                plot_sweep_maps(out, metric, v_min=args.v_min, v_limit=args.v_limit,
                                threshold=args.threshold, out=map_out.path(png.name))
            print(f"wrote {map_out.files[0]}")
        return 0
    finally:
        if map_out is not None and not map_out.files:
            map_out.discard()  # the run failed or stopped: no map, no staging folder left
