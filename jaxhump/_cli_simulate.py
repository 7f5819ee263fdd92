"""`jaxhump simulate`: one run at one speed, with a figure and the data."""

from __future__ import annotations

from pathlib import Path

from ._params_io import add_param_arguments, params_from_args


def register(sub) -> None:
    p = sub.add_parser(
        "simulate", help="simulate one speed and plot the response",
        description="Integrate the half-vehicle at one --speed from x0 at t = 0 to --t-end, "
        "write response_<speed>kmh.png (heave, pitch, wheels, body acceleration) and "
        "response_<speed>kmh.npz (ts, ys, body_acc, speed_kmh) to --out, and print the "
        "RMS body acceleration.",
    )
    p.add_argument("--speed", type=float, default=54.0, help="speed, km/h (default 54)")
    p.add_argument("--t-end", type=float, default=10.0, help="simulated time, s (default 10)")
    p.add_argument("--x0", choices=["equilibrium", "seed"], default="equilibrium",
                   help="initial condition (default: static equilibrium; seed: eq. 14)")
    p.add_argument("--out", default="out", help="output folder (default out/)")
    add_param_arguments(p)
    p.set_defaults(func=run)


def run(args) -> int:
    import numpy as np

    from ._plot_response import plot_response
    from ._simulate import simulate
    from ._validation import check_real

    check_real("--speed", args.speed, lo=0.0, lo_open=True, unit="km/h")
    check_real("--t-end", args.t_end, lo=0.0, lo_open=True, unit="s")
    vehicle, road = params_from_args(args)
    res = simulate(vehicle, road, args.speed, args.t_end, x0=args.x0)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    stem = f"response_{args.speed:g}kmh"
    np.savez(out / f"{stem}.npz", ts=np.asarray(res.ts), ys=np.asarray(res.ys),
             body_acc=np.asarray(res.body_acc), speed_kmh=args.speed)
    fig = plot_response(res)
    fig.savefig(out / f"{stem}.png", dpi=120)
    rms = float(np.sqrt(np.mean(np.asarray(res.body_acc) ** 2)))
    print(f"{args.speed:g} km/h, {args.t_end:g} s: RMS body acceleration {rms:.4f} m/s^2, "
          f"{int(res.num_steps)} steps; wrote {out / stem}.png and .npz")
    return 0
