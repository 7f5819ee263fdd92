"""`jaxhump simulate`: one run at one speed, with a figure and the data."""

from __future__ import annotations

from .params import add_param_arguments, add_road_arguments, params_from_args, road_from_args


def add_solver_arguments(p, *, rtol: float = 1e-8,
                         max_steps_help: str = "solver step limit (default: from the "
                         "simulated time)") -> None:
    """`--rtol`, `--atol`, `--dt` and `--max-steps`, the options the solver's hints name."""
    p.add_argument("--rtol", type=float, default=rtol,
                   help=f"relative tolerance of the adaptive solver (default {rtol:g})")
    p.add_argument("--atol", type=float, default=1e-10,
                   help="absolute tolerance of the adaptive solver (default 1e-10)")
    p.add_argument("--dt", type=float, default=None,
                   help="fixed RK4 step, s (default: adaptive Dopri8)")
    p.add_argument("--max-steps", type=int, default=None, help=max_steps_help)


def solver_kwargs(args) -> dict:
    """The solver keywords of `add_solver_arguments`, checked by name."""
    from ..core.validation import ATOL_MAX, DT_MAX, RTOL_MAX, check_int, check_real

    check_real("--rtol", args.rtol, lo=0.0, lo_open=True, hi=RTOL_MAX)
    check_real("--atol", args.atol, lo=0.0, lo_open=True, hi=ATOL_MAX)
    if args.dt is not None:
        check_real("--dt", args.dt, lo=0.0, lo_open=True, hi=DT_MAX, unit="s")
    if args.max_steps is not None:
        check_int("--max-steps", args.max_steps, 1)
    return {"rtol": args.rtol, "atol": args.atol, "dt": args.dt, "max_steps": args.max_steps}


def register(sub) -> None:
    p = sub.add_parser(
        "simulate", help="simulate one speed and plot the response",
        description="Integrate the half-vehicle at one --speed from x0 at t = 0 to --t-end, "
        "write response_<speed>kmh.png (heave, pitch, wheels, body acceleration) and "
        "response_<speed>kmh.npz (ts [s], ys [SI, jaxhump.STATE_NAMES], body_acc [m/s^2], "
        "speed_kmh) to --out, and print the RMS body acceleration.",
    )
    p.add_argument("--speed", type=float, default=54.0, help="speed, km/h (default 54)")
    p.add_argument("--t-end", type=float, default=10.0, help="simulated time, s (default 10)")
    p.add_argument("--dt-save", type=float, default=1e-3,
                   help="spacing of the saved samples, s (default 0.001)")
    p.add_argument("--x0", choices=["equilibrium", "seed"], default="equilibrium",
                   help="initial condition (default: static equilibrium; seed: eq. 14)")
    add_solver_arguments(p)
    p.add_argument("--out", default="out", help="output folder (default out/)")
    add_param_arguments(p)
    add_road_arguments(p)
    p.set_defaults(func=run)


def run(args) -> int:
    from .outputs import OutputSet

    stem = f"response_{args.speed:g}kmh"
    # The folder first: it needs no JAX, and a run that fails later leaves it as it was.
    with OutputSet(args.out, [f"{stem}.npz", f"{stem}.png"],
                   kind=f"simulate {args.speed:g} km/h") as outs:
        from ..core.validation import SPEED_MAX_KMH, check_real

        check_real("--speed", args.speed, lo=0.0, lo_open=True, hi=SPEED_MAX_KMH,
                   unit="km/h")
        check_real("--t-end", args.t_end, lo=0.0, lo_open=True, unit="s")
        check_real("--dt-save", args.dt_save, lo=0.0, lo_open=True, hi=args.t_end, unit="s")
        solver = solver_kwargs(args)
        vehicle, road = params_from_args(args)
        road = road_from_args(args, road)

        import numpy as np

        from ..core.interrupt import deferred
        from ..numerics.simulate import simulate
        from ..plots.response import plot_response

        res = simulate(vehicle, road, args.speed, args.t_end, x0=args.x0, dt_save=args.dt_save,
                       **solver)
        with deferred():  # finished: written whole
            np.savez(outs.path(f"{stem}.npz"), ts=np.asarray(res.ts), ys=np.asarray(res.ys),
                     body_acc=np.asarray(res.body_acc), speed_kmh=args.speed,
                     units=np.array(["ts: s", "ys: m, m/s, rad, rad/s (STATE_NAMES order)",
                                     "body_acc: m/s^2", "speed_kmh: km/h"]))
            plot_response(res).savefig(outs.path(f"{stem}.png"), dpi=120)
    rms = float(np.sqrt(np.mean(np.asarray(res.body_acc) ** 2)))
    print(f"{args.speed:g} km/h, {args.t_end:g} s: RMS body acceleration {rms:.4f} m/s^2, "
          f"{int(res.num_steps)} steps")
    if not args.quiet:
        print(f"wrote {', '.join(str(f) for f in outs.files)}")
    return 0
