"""`jaxhump optimize`: design a hump layout for comfort inside the legal speeds.

Registered with the `jaxhump` command line through the `jaxhump.commands` entry point;
building its parser imports no JAX.
"""

from __future__ import annotations

from jaxhump.core.schema import load


def register(sub) -> None:
    p = sub.add_parser(
        "optimize", help="design humps: a street of standard humps for a fleet, or the "
        "seed's width/duty layout",
        description="Two problems. (1) A street (with --spec FILE or --profile KIND): a "
        "standard hump's height, length, ramps, plateau and spacing, designed by gradient "
        "(augmented Lagrangian around optax Adam) for a fleet (--vehicle-preset several "
        "times, or [[fleet]] in the spec) with comfort, deterrent and pass requirements, "
        "then both designs verified by dense exact scans; writes OUT/design.json, "
        "history.npz, metric_vs_speed.png, profile.png, search_history.png and report.html. "
        "(2) Otherwise the seed's periodic trapezoid: hump period width s and duty ratio "
        "delta (optionally height h), optax Adam with several starts, then a dense exact "
        "scan; writes OUT/design.json, history.npz, metric_vs_speed.png and search_path.png. "
        "Every option is checked before the search; the files are written together once all "
        "are made (a folder never mixes two runs).",
        conflict_handler="resolve",
    )
    p.add_argument("--spec", metavar="FILE",
                   help="street design: TOML with [street] (profile, target_kmh, n_humps, "
                   "[street.initial], [street.bounds], design, ...), [[fleet]] (vehicle, role, "
                   "metric, threshold, speeds_kmh, ...) and [search] (starts, screen, seed, "
                   "steps, inner, learning_rate, step_kmh); command-line options win")
    p.add_argument("--profile", choices=["round-top", "sinusoidal", "flat-top", "trapezoid"],
                   help="street design with this standard profile (default fleet: small car, "
                   "mid-size car, van)")
    p.add_argument("--target-kmh", type=float,
                   help="street design: the street's target speed, km/h (default 30)")
    p.add_argument("--inner", type=int,
                   help="street design: Adam steps per multiplier update (default 8)")
    p.add_argument("--config", metavar="FILE",
                   help="TOML file with a [design] table (DesignProblem fields and starts, "
                   "screen, steps, learning_rate, seed, step_kmh, lyapunov); command-line "
                   "options win")
    p.add_argument("--v-min", type=float, help="lowest legal speed, km/h (default 30)")
    p.add_argument("--v-limit", type=float, help="speed limit, km/h (default 50)")
    p.add_argument("--width-bounds", type=float, nargs=2, metavar=("LO", "HI"),
                   help="bounds of the hump period width s, m (default 1.5 4)")
    p.add_argument("--duty-bounds", type=float, nargs=2, metavar=("LO", "HI"),
                   help="bounds of the duty ratio delta, in (0, 1) (default 0.08 0.5)")
    p.add_argument("--height-bounds", type=float, nargs=2, metavar=("LO", "HI"),
                   help="make the hump height a design variable within these bounds, m")
    p.add_argument("--initial", type=float, nargs="+", metavar="VALUE",
                   help="initial layout: width duty [height] (default: middle of the box)")
    p.add_argument("--metric", choices=["rms_body_acc", "wk_rms"],
                   help="comfort metric: RMS body acceleration (default) or ISO 2631 Wk")
    p.add_argument("--aggregate", choices=["softmax", "mean"],
                   help="aggregate over legal speeds (default softmax)")
    p.add_argument("--above-weight", type=float,
                   help="weight of the discomfort just above the limit (default 0.5)")
    p.add_argument("--threshold", type=float, dest="band_threshold",
                   help="metric level of bad vibration, m/s^2 (default 0.315)")
    p.add_argument("--n-speeds", type=int, help="legal speeds in the objective (default 8)")
    p.add_argument("--n-phases", type=int, help="start phases per speed (default 2)")
    p.add_argument("--starts", type=int, help="search starts, run together (default 8 for a "
                   "street, 4 for the seed layout)")
    p.add_argument("--screen", type=int, help="designs of a Latin hypercube over the whole box "
                   "evaluated first; the starts begin at the initial design and the best of "
                   "them (default 48 for a street, 0 for the seed layout)")
    p.add_argument("--steps", type=int, help="Adam steps per start (default 60; 40 for a street "
                   "design)")
    p.add_argument("--learning-rate", type=float, help="Adam step size (default 0.1 for a "
                   "street, 0.15 for the seed layout)")
    p.add_argument("--seed", type=int, help="seed of the screen and the extra start points "
                   "(default 0)")
    p.add_argument("--dt", type=float,
                   help="fixed RK4 step of the objective's solve, s (default 0.001)")
    p.add_argument("--step-kmh", type=float, help="speed spacing of the verification scan "
                   "(default 1 km/h for a street, 0.5 km/h for the seed layout)")
    p.add_argument("--no-lyapunov", dest="lyapunov", action="store_const", const=False,
                   help="skip the Lyapunov exponents of the reliability report")
    p.add_argument("--out", default="out", help="output folder (default out/)")
    from jaxhump.cli import add_param_arguments

    add_param_arguments(p)
    p.add_argument(
        "--vehicle-preset", metavar="NAME", action="append", default=None,
        help="a vehicle of the library (`jaxhump vehicles`); several times for a fleet. Street "
        "design: cars get comfort and deterrent requirements, van and truck a pass "
        "requirement (see docs/design.md). Width/duty design: the fleet is averaged, each preset "
        "with the --params and --vehicle overrides")
    p.set_defaults(func=run)


def _config(path) -> dict:
    """The `[design]` table of a design file, checked by `jaxhump.design.schema`."""
    from jaxhump.cli import read_toml

    from .schema import DESIGN_FILE

    data = read_toml(path, "design file")
    return load(DESIGN_FILE, data, f"design file {str(path)!r}")["design"]


#: Options of the width/duty design that a street design refuses (dest, flag).
_SEED_ONLY = (("config", "--config"), ("v_min", "--v-min"), ("v_limit", "--v-limit"),
              ("width_bounds", "--width-bounds"), ("duty_bounds", "--duty-bounds"),
              ("height_bounds", "--height-bounds"), ("initial", "--initial"),
              ("metric", "--metric"), ("aggregate", "--aggregate"),
              ("above_weight", "--above-weight"), ("band_threshold", "--threshold"),
              ("n_speeds", "--n-speeds"), ("n_phases", "--n-phases"), ("dt", "--dt"),
              ("lyapunov", "--no-lyapunov"),
              ("params", "--params"), ("vehicle", "--vehicle"), ("road", "--road"))


def is_street(args) -> bool:
    """Whether the command line asks for the street design (a spec file or a profile)."""
    return bool(getattr(args, "spec", None) or getattr(args, "profile", None))


def street_problem_from_args(args):
    """The `StreetProblem` and search settings of parsed command-line arguments."""
    from jaxhump.cli import read_toml

    seed_only = [flag for dest, flag in _SEED_ONLY
                 if getattr(args, dest, None) not in (None, [])]
    if seed_only:
        raise ValueError(f"{', '.join(seed_only)} belong to the width/duty design of the seed "
                         f"layout, not to a street design (--spec or --profile): drop them, "
                         f"or drop --spec/--profile")
    from .schema import STREET_SEARCH_TABLE, STREET_SPEC

    spec = {"street": {}, "search": {}}
    if args.spec:
        spec = load(STREET_SPEC, read_toml(args.spec, "street spec"),
                    f"street spec {str(args.spec)!r}")
    street, search = dict(spec["street"]), dict(spec["search"])
    for key, value in (("profile", args.profile), ("target_kmh", args.target_kmh)):
        if value is not None:
            street[key] = value
    for key in STREET_SEARCH_TABLE.names:
        value = getattr(args, key, None)
        if value is not None:
            search[key] = value
    from .street import Requirement, StreetProblem, fleet_for

    if args.vehicle_preset:
        reqs = fleet_for(args.vehicle_preset, street.get("target_kmh", 30.0))
    elif "fleet" in spec:
        reqs = [Requirement(**entry) for entry in spec["fleet"]]
    else:
        reqs = None
    envelope = street.pop("enveloping_m", 0.2)
    import jaxhump

    street["enveloping"] = None if not envelope else jaxhump.MovingAverage(envelope)
    return StreetProblem(fleet=reqs, **street), search


def problem_from_args(args):
    """The `DesignProblem` and search settings of parsed command-line arguments."""
    from jaxhump.cli import params_from_args

    from .schema import SEARCH_KEYS
    from .seed_problem import DesignProblem

    kw = _config(args.config) if args.config else {}
    for name in ("v_min", "v_limit", "width_bounds", "duty_bounds", "height_bounds", "metric",
                 "aggregate", "above_weight", "band_threshold", "n_speeds", "n_phases",
                 "starts", "screen", "steps", "learning_rate", "seed", "step_kmh", "lyapunov",
                 "dt"):
        value = getattr(args, name, None)
        if value is not None:
            kw[name] = value
    search_kw = {k: kw.pop(k) for k in SEARCH_KEYS if k in kw}
    for key in ("width_bounds", "duty_bounds", "height_bounds", "window"):
        if key in kw and kw[key] is not None:
            kw[key] = tuple(kw[key])
    presets = args.vehicle_preset or [None]
    vehicles = []
    for name in presets:
        one = argparse_copy(args, vehicle_preset=name)
        vehicle, road = params_from_args(one, road_defaults={"h": 0.03, "A": 0.0})
        vehicles.append(vehicle)
    kw["vehicles"], kw["road"] = tuple(vehicles), road
    if args.initial is not None:
        names = ["width", "duty"] + (["height"] if kw.get("height_bounds") else [])
        if len(args.initial) != len(names):
            raise ValueError(f"--initial takes {len(names)} values ({' '.join(names)}), "
                             f"got {len(args.initial)}")
        kw["initial"] = dict(zip(names, args.initial))
    return DesignProblem(**kw), search_kw


def argparse_copy(args, **changes):
    """A copy of parsed arguments with some of them changed."""
    import argparse

    return argparse.Namespace(**{**vars(args), **changes})


def _interrupted(rep) -> int:
    from jaxhump.cli.outputs import interrupted

    steps = int(rep.result.history["accepted"].shape[0])
    return interrupted("optimize", f"{steps} search steps, before the verification",
                       rep.files)


def run_street(args) -> int:
    problem, search_kw = street_problem_from_args(args)
    from .street_design import design_street

    rep = design_street(problem, args.out, **search_kw, out_option="--out")
    if not rep.complete:
        return _interrupted(rep)
    s = rep.summary
    for name in ("initial", "optimised"):
        lay = ", ".join(f"{k} = {v:.4g}{(' ' + u) if (u := s[name]['units'][k]) else ''}"
                        for k, v in s[name]["layout"].items())
        print(f"{name:9s}: {problem.profile}, {lay}")
    for r in s["requirements"]:
        sign = ">=" if r["role"] == "deterrent" else "<="
        was = "met" if r["met_initial"] else "NOT met"
        now = "met" if r["met"] else "NOT met"
        print(f"  {r['vehicle']:13s} {r['role']:9s} {r['metric']} {sign} {r['threshold']:.3g} "
              f"{r['unit']}: initial {r['initial']:.3g} ({was}), optimised "
              f"{r['optimised']:.3g} at {r['at_kmh']:g} km/h ({now})")
    for c in s["street_constraints"]:
        print(f"  {c['name']}: {c['initial']:.1f} -> {c['optimised']:.1f} km/h "
              f"(limit {c['limit']:.1f}; {'met' if c['met'] else 'NOT met'})")
    print(f"verdict: {s['verdict']['summary']}")
    if not args.quiet:
        print(f"wrote {', '.join(str(f) for f in rep.files)}")
    return 0


def run(args) -> int:
    if is_street(args):
        return run_street(args)
    problem, search_kw = problem_from_args(args)
    from .seed_design import design

    try:  # design() checks every setting and the folder before the search
        rep = design(problem, args.out, **search_kw, out_option="--out")
    except FloatingPointError as err:
        raise FloatingPointError(f"{err}; or check that the --vehicle and --road values are "
                                 f"physical") from None
    if not rep.complete:
        return _interrupted(rep)
    s = rep.summary
    for name in ("initial", "optimised"):
        lay, ver = s[name]["layout"], s[name]["verification"]
        print(f"{name:9s}: s = {lay['width_m']:.3f} m, delta = {lay['duty']:.3f}, "
              f"h = {lay['height_m']:.3f} m; worst legal {ver['worst_legal']:.3f} m/s^2, "
              f"mean just above the limit {ver['above_limit_mean']:.3f} m/s^2, "
              f"bands {ver['bands_kmh']} km/h")
    print(f"verdict: {s['verdict']['summary']}")
    if not args.quiet:
        print(f"wrote {', '.join(str(f) for f in rep.files)}")
    return 0
