"""`jaxhump scan`: a speed scan with its bifurcation diagrams, classes of motion and data."""

from __future__ import annotations

from .params import add_param_arguments, add_road_arguments, params_from_args, road_from_args
from .simulate import add_solver_arguments, solver_kwargs


def register(sub) -> None:
    p = sub.add_parser(
        "scan", help="scan a speed range: Poincare points, bifurcation diagrams, motion classes",
        description="Scan speeds from --v-min to --v-max every --step km/h: integrate each "
        "speed from x0 at t = 0 to --t-end, keep the states at multiples of the hump period after "
        "--t-transient, classify the motion, write scan.nc and PNG figures to --out and "
        "print the speed regions of each class.",
    )
    p.add_argument("--v-min", type=float, default=45.0, help="lowest speed, km/h (default 45)")
    p.add_argument("--v-max", type=float, default=70.0, help="highest speed, km/h (default 70)")
    p.add_argument("--step", type=float, default=0.2, help="speed step, km/h (default 0.2)")
    p.add_argument("--t-end", type=float, default=20.0, help="simulated time, s (default 20)")
    p.add_argument("--t-transient", type=float, default=0.0,
                   help="time discarded before the first Poincare point, s (default 0)")
    p.add_argument("--x0", choices=["equilibrium", "seed"], default="equilibrium",
                   help="initial condition (default: static equilibrium; seed: eq. 14)")
    add_solver_arguments(p, max_steps_help="solver step limit per hump period, of the scan "
                         "and of the Lyapunov runs (default: from the period)")
    p.add_argument("--on-failure", choices=["raise", "nan"], default="raise",
                   help="a speed whose solve fails: stop with an error (default) or keep "
                   "it as NaN and go on")
    p.add_argument("--chunk-size", type=int, default=16,
                   help="speeds integrated together (default 16)")
    p.add_argument("--lyapunov", action="store_true",
                   help="also compute the largest Lyapunov exponent at each speed, run on "
                   "from its last Poincare point (slower); the motion classes then use it")
    p.add_argument("--lyapunov-periods", type=int, default=200,
                   help="length of each Lyapunov run, hump periods, >= 20 (default 200; "
                   "used with --lyapunov)")
    p.add_argument("--panels", type=float, nargs="*", default=[], metavar="KMH",
                   help="also draw the phase portrait / Poincare map / spectrum at these speeds")
    p.add_argument("--no-progress", action="store_true", help="no progress bar (as --quiet)")
    p.add_argument("--fixed-steps", action="store_true",
                   help="with --dt: fixed steps laid on every corner of both wheels (the fast "
                   "path, no error control: check by halving --dt)")
    p.add_argument("--locate-switches", action="store_true",
                   help="with --fixed-steps: find the suspension dampers' switches inside "
                   "the steps and split those steps there (far more accurate below 1 ms)")
    p.add_argument("--out", default="out", help="output folder (default out/)")
    add_param_arguments(p)
    add_road_arguments(p)
    p.set_defaults(func=run)


def speed_range(v_min: float, v_max: float, step: float):
    """Speeds v_min, v_min + step, ... up to v_max (included within 1e-9 of a step), km/h."""
    import numpy as np

    from ..core.validation import SPEED_MAX_KMH, check_real

    check_real("--v-min", v_min, lo=0.0, lo_open=True, unit="km/h")
    check_real("--v-max", v_max, lo=float(v_min), hi=SPEED_MAX_KMH, unit="km/h")
    check_real("--step", step, lo=0.0, lo_open=True, unit="km/h")
    return np.round(speed_grid(v_min, v_max, step, "--step"), 10)


#: Most speeds of one scan from the command line (a tiny step would exhaust the memory).
MAX_SPEEDS = 100_000


def speed_grid(lo: float, hi: float, step: float, step_name: str):
    """Speeds lo, lo + step, ... up to hi (within 1e-9 of a step), km/h, at most MAX_SPEEDS.

    Raises:
        ValueError: naming `step_name`, when the grid would hold more than MAX_SPEEDS.
    """
    import numpy as np

    n = int(np.floor((hi - lo) / step + 1e-9)) + 1
    if n > MAX_SPEEDS:
        raise ValueError(f"{step_name} = {step:g} km/h makes {n} speeds from {lo:g} to {hi:g} "
                         f"km/h; the accepted range is {step_name} >= "
                         f"{(hi - lo) / (MAX_SPEEDS - 1):.3g} km/h ({MAX_SPEEDS} speeds)")
    return lo + step * np.arange(n)


def run(args) -> int:
    from .outputs import OutputSet, interrupted

    panels = list(dict.fromkeys(args.panels))
    names = ["scan.nc", "bifurcation_x_b.png", "bifurcation_theta.png"]
    names += [f"panel_{v:g}kmh.png" for v in panels]
    # The folder first: it needs no JAX, and a run that fails later leaves it as it was.
    with OutputSet(args.out, names, kind="scan") as outs:
        from ..core.validation import SPEED_MAX_KMH, check_int, check_real

        speeds = speed_range(args.v_min, args.v_max, args.step)
        check_real("--t-end", args.t_end, lo=0.0, lo_open=True, unit="s")
        check_real("--t-transient", args.t_transient, lo=0.0, hi=args.t_end, hi_open=True,
                   unit="s")
        check_int("--chunk-size", args.chunk_size, 1)
        check_int("--lyapunov-periods", args.lyapunov_periods, 20)
        solver = solver_kwargs(args)
        if args.fixed_steps:
            if args.dt is None:
                raise ValueError("--fixed-steps needs --dt (the largest step, s, e.g. 0.002)")
            from ..numerics.solve import SolverOptions

            solver["options"] = SolverOptions(loop="scan", dt=args.dt,
                                              locate_switches=args.locate_switches)
        elif args.locate_switches:
            raise ValueError("--locate-switches needs --fixed-steps and --dt")
        vehicle, road = params_from_args(args)
        road = road_from_args(args, road, periodic=True)
        for v in panels:
            check_real("--panels", v, lo=0.0, lo_open=True, hi=SPEED_MAX_KMH, unit="km/h")

        from ..analysis.classify import motion_regions
        from ..analysis.scan import save_scan, scan_speeds
        from ..core.interrupt import deferred
        from ..plots.dynamics import plot_bifurcation, plot_motion_panel

        ds = scan_speeds(
            vehicle, road, speeds, t_end=args.t_end, t_transient=args.t_transient, x0=args.x0,
            chunk_size=args.chunk_size, lyapunov=args.lyapunov, on_failure=args.on_failure,
            lyapunov_options={"n_periods": args.lyapunov_periods} | (
                {} if args.max_steps is None else {"max_steps": args.max_steps}),
            progress=not (args.no_progress or args.quiet), **solver,
        )
        complete = bool(ds.attrs["complete"])
        figures = {}
        try:  # the panels simulate: more work, which Ctrl-C stops too
            for v in panels if complete else []:
                figures[f"panel_{v:g}kmh.png"], _ = plot_motion_panel(
                    vehicle, road, v, t_end=args.t_end, t_transient=args.t_transient,
                    x0=args.x0, rtol=args.rtol, atol=args.atol, dt=args.dt)
        except KeyboardInterrupt:
            complete = False
        with deferred():  # what finished is written whole (under partial names if not all)
            if not complete:
                outs.mark_partial()
            save_scan(ds, outs.path("scan.nc"))
            for state in ("x_b", "theta"):
                figures[f"bifurcation_{state}.png"] = plot_bifurcation(ds, state)
            for name, fig in figures.items():
                fig.savefig(outs.path(name), dpi=110)
    if not complete:
        done = f"{ds.speed.size} of {speeds.size} speeds" + (
            "" if ds.speed.size < speeds.size else f" and {len(figures) - 2} of {len(panels)} "
            f"panels")
        return interrupted("scan", done, outs.files)
    print(f"scanned {speeds.size} speeds {speeds[0]:g}-{speeds[-1]:g} km/h, t_end {args.t_end:g} s,"
          f" transient {args.t_transient:g} s, x0 {args.x0}")
    if "motion" in ds:
        print("regions of motion:")
        for label, lo, hi in motion_regions(ds.speed.values, ds.motion.values):
            print(f"  {lo:7.2f} - {hi:7.2f} km/h  {label}")
    if not args.quiet:
        print("wrote " + ", ".join(str(p) for p in outs.files))
    return 0
