"""The main job (`make run`): design the humps of a 30 km/h residential street for a fleet.

A small car, a mid-size car and a van (standing in for a bus: no sourced bus parameter set
exists) cross standard UK round-top humps, 75 mm x 3.7 m, spaced 60 m: the start. The cars
must ride within 0.35 g peak at the seat from 15 to 30 km/h and feel at least 0.5 g at
50 km/h; the van must cross at 20 km/h within ISO 2631-1 "uncomfortable"; the speed between
humps (a driver crossing at 21 km/h, accelerating at 1 m/s^2 and braking at 1.5 m/s^2) must
stay at or below 35 km/h. The search is global: 48 designs screened over the whole box of
bounds, then 8 local searches run together (augmented Lagrangian around optax Adam,
gradients through the simulation) from the initial design and the best screened ones, moving
height, length and spacing; the initial and the chosen design are then verified with the
exact model on a dense speed grid, and the report is written.

Run it as `python -m jaxhump.design.demo --out out`. Writes to `--out`: design.json,
history.npz, metric_vs_speed.png, profile.png, search_history.png and report.html.

`python -m jaxhump.design.demo --seed-layout --out out/seed` runs the seed-layout demo instead:
the seed vehicle over 30 mm trapezoidal humps, period width and duty ratio moved so that
the wheel-hop band leaves the legal 30-50 km/h (design.json, history.npz,
metric_vs_speed.png, search_path.png, and the seed vehicle's response at 54 km/h).
"""

from __future__ import annotations

import argparse
import sys
import time


def seed_layout(out: str, steps: int) -> int:
    """The seed's width/duty design (the previous `make run`)."""
    import jaxhump
    from jaxhump import design
    from jaxhump.cli import main as cli_main

    # First the seed vehicle on the seed's road at 54 km/h: its response, as a figure.
    status = cli_main(["simulate", "--speed", "54", "--t-end", "10", "--out", out])
    if status:
        return status
    problem = design.DesignProblem(
        v_min=30.0, v_limit=50.0, width_bounds=(1.5, 4.0), duty_bounds=(0.08, 0.5),
        initial={"width": 2.5, "duty": 0.25}, road=jaxhump.Street.seed(h=0.03, A=0.0),
        above_weight=1.0, n_speeds=6, n_above=3, n_phases=2,
    )
    t0 = time.perf_counter()
    rep = design.design(problem, out, starts=3, steps=steps, learning_rate=0.2,
                          map_size=(9, 7))
    s = rep.summary
    # The band just above the limit that the objective penalises, (v_limit, v_limit + span].
    above_band = f"{problem.v_limit:g}-{problem.v_limit + problem.above_span:g}"
    for name in ("initial", "optimised"):
        lay, ver = s[name]["layout"], s[name]["verification"]
        bands = ", ".join(f"{lo:.1f}-{hi:.1f}" for lo, hi in ver["bands_kmh"]) or "none"
        print(f"{name:9s}: s = {lay['width_m']:.3f} m, duty = {lay['duty']:.3f}: worst legal "
              f"{ver['worst_legal']:.3f} m/s^2, mean {above_band} km/h "
              f"{ver['above_limit_mean']:.3f} m/s^2, bands {bands} km/h")
    print(f"verdict: {s['verdict']['summary']}")
    print(f"wrote {', '.join(str(f) for f in rep.files)} in {time.perf_counter() - t0:.0f} s")
    return 0


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="out")
    parser.add_argument("--steps", type=int, default=None,
                        help="Adam steps (default 40 for the street, 30 per start for the "
                        "seed layout)")
    parser.add_argument("--seed-layout", action="store_true",
                        help="run the seed's width/duty design instead of the street")
    args = parser.parse_args(argv)
    if args.seed_layout:
        return seed_layout(args.out, 30 if args.steps is None else args.steps)

    from jaxhump.cli import main as cli_main

    steps = 40 if args.steps is None else args.steps
    t0 = time.perf_counter()
    status = cli_main(["optimize", "--profile", "round-top", "--target-kmh", "30",
                       "--vehicle-preset", "small_car", "--vehicle-preset", "mid_size_car",
                       "--vehicle-preset", "van", "--steps", str(steps), "--out", args.out])
    if status == 0:
        print(f"street design and its report in {args.out}/ in "
              f"{time.perf_counter() - t0:.0f} s")
    return status


if __name__ == "__main__":
    sys.exit(main())
