"""The seed-layout design's part of the one pipeline (`jaxhump.design.pipeline`): its run
options, verification, `design.json` entries and figures, and `design`, which runs it."""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np

import jaxhump
from jaxhump import check_int, check_real

from .multistart import SearchResult
from .pipeline import SCHEMA_VERSION, Design, run_design
from .seed_objective import Objective
from .seed_problem import DESIGN_FILES, REPORT_KEYS, DesignProblem
from .seed_verify import Verification, largest_lyapunov, verify

__all__ = ["DesignReport", "design", "objective_map", "DESIGN_FILES", "SCHEMA_VERSION"]

#: Most speeds of one verification scan (a smaller `step_kmh` would take hours).
MAX_VERIFY_SPEEDS = 20000

#: A seed-layout design's result: the pipeline's `Design` (its former name).
DesignReport = Design


def objective_map(obj: Objective, x_fixed, n_width: int = 9, n_duty: int = 7):
    """The objective on a coarse (width, duty) grid, other variables at `x_fixed`.

    Returns:
        `(widths (n_width,), duties (n_duty,), J (n_width, n_duty))`.
    """
    p = obj.problem
    W = np.linspace(*p.width_bounds, n_width)
    D = np.linspace(*p.duty_bounds, n_duty)
    X = np.tile(np.asarray(x_fixed, dtype=float), (n_width * n_duty, 1))
    X[:, 0] = np.repeat(W, n_duty)
    X[:, 1] = np.tile(D, n_width)
    J, _ = jax.jit(jax.vmap(obj.value))(jnp.asarray(X))
    return W, D, np.asarray(J).reshape(n_width, n_duty)


def _layout_json(problem, x) -> dict:
    lay = problem.layout(x)
    out = {REPORT_KEYS[k]: v for k, v in lay.items()}
    out["s1_m"] = lay["width"] * lay["duty"]
    out["s2_m"] = lay["width"] * (1.0 - lay["duty"])
    out.setdefault("height_m", problem.road.seed_layout()["h"])
    return out


def _merit(problem, grad, ver: Verification, lyap) -> dict:
    speeds = np.concatenate([problem.legal_speeds, problem.above_speeds])
    if lyap is None:
        lyap = np.full(len(speeds), np.nan)
    chaotic = [float(v) for v, lam in zip(speeds, lyap) if lam > 0.0]
    return {
        "objective": grad["objective"],
        "comfort_legal": grad["comfort"],
        "discomfort_above_limit": grad["above"],
        "gradient": [float(g) for g in grad["grad"]],
        "gradient_noise_ratio": grad["noise_ratio"],
        "gradient_reliable": bool(grad["noise_ratio"] < 0.5 and not chaotic),
        "objective_speeds_kmh": [float(v) for v in speeds],
        "largest_lyapunov_per_speed": [float(lam) for lam in lyap],
        "chaotic_speeds_kmh": chaotic,
        "per_speed_gradient_spread": [[float(v) for v in row] for row in grad["grad_spread"]],
        "verification": ver.to_json() | {"verdict": ver.summary(problem)},
    }


def _units(layout: dict) -> dict:
    return {k: ("" if k == "duty" else "m") for k in layout}


def _problem_json(problem: DesignProblem) -> dict:
    out = {}
    for f in dataclasses.fields(problem):
        value = getattr(problem, f.name)
        if f.name == "vehicles":
            value = [{g.name: float(getattr(v, g.name)) for g in dataclasses.fields(v)}
                     for v in value]
        elif f.name == "road":
            value = value.seed_layout()
        elif isinstance(value, tuple):
            value = list(value)
        out[f.name] = value
    return out


def _fleet_json(problem: DesignProblem) -> list:
    """The seed design's one requirement, as the street's fleet lists them: the fleet's
    mean metric at most the band threshold over the legal speeds."""
    return [{"vehicle": f"fleet mean ({len(problem.vehicles)} vehicle(s))", "role": "comfort",
             "metric": problem.metric, "unit": jaxhump.METRICS[problem.metric].units,
             "threshold": float(problem.band_threshold),
             "speeds_kmh": [float(problem.v_min), float(problem.v_limit)]}]


def _requirement(problem: DesignProblem, before: Verification, after: Verification) -> dict:
    def worst_at(ver):
        legal = (ver.speeds_kmh >= problem.v_min) & (ver.speeds_kmh <= problem.v_limit)
        if not legal.any():
            return float("nan")
        return float(ver.speeds_kmh[legal][int(np.argmax(ver.metric[legal]))])

    return {**_fleet_json(problem)[0], "initial": before.worst_legal,
            "optimised": after.worst_legal, "at_kmh": worst_at(after),
            "at_kmh_initial": worst_at(before), "met": bool(after.legal_free),
            "met_initial": bool(before.legal_free)}


def check_run(problem: DesignProblem, *, step_kmh, map_size, lyapunov,
              learning_rate=None) -> dict:
    """Refuse bad verification and figure settings by name, before any computation."""
    check_real("step_kmh", step_kmh, lo=0.0, lo_open=True, unit="km/h")
    top = max(problem.v_limit + 2.0 * problem.above_span, 1.5 * problem.v_limit)
    n_speeds = (top - 0.5 * problem.v_min) / float(step_kmh)
    if n_speeds > MAX_VERIFY_SPEEDS:
        raise ValueError(
            f"step_kmh = {step_kmh:g} km/h would make each verification scan "
            f"{n_speeds:.3g} speeds ({0.5 * problem.v_min:g}-{top:g} km/h); the accepted range "
            f"is step_kmh >= {(top - 0.5 * problem.v_min) / MAX_VERIFY_SPEEDS:.3g} km/h")
    try:
        n_width, n_duty = map_size
    except (TypeError, ValueError):
        raise ValueError(f"map_size must be a pair (n_width, n_duty), got {map_size!r}") from None
    check_int("map_size n_width", n_width, 2)
    check_int("map_size n_duty", n_duty, 2)
    return {"step_kmh": float(step_kmh), "map_size": (int(n_width), int(n_duty)),
            "lyapunov": bool(lyapunov), "learning_rate": learning_rate}


def verify_pair(problem: DesignProblem, x0, x1, run: dict, progress: bool):
    before = verify(problem, x0, step_kmh=run["step_kmh"], progress=progress,
                    desc="verify initial layout")
    after = verify(problem, x1, step_kmh=run["step_kmh"], progress=progress,
                   desc="verify optimised layout")
    return before, after


def summarise(problem: DesignProblem, result: SearchResult, obj: Objective, before, after,
              run: dict) -> dict:
    """The seed design's `design.json` entries: the pipeline's schema (its one requirement:
    the fleet's mean metric at most `band_threshold` over the legal speeds, met when no band
    of bad vibration reaches into them) and `units`, each design's figures of merit
    (`objective`, `comfort_legal`, `discomfort_above_limit`, the gradient and its
    reliability: noise ratio over phases, largest Lyapunov exponent at each objective
    speed, NaN with `lyapunov` off; its `verification` bands) and
    `legal_range_free_after`."""
    x0, x1 = result.initial_x, result.best_x
    speeds = np.concatenate([problem.legal_speeds, problem.above_speeds])

    def lyap(x):
        return largest_lyapunov(problem, x, speeds) if run["lyapunov"] else None

    lay0, lay1 = _layout_json(problem, x0), _layout_json(problem, x1)
    problem_json = _problem_json(problem)
    problem_json.update(
        street={"kind": "seed trapezoids"},
        target_kmh=float(problem.v_limit), fleet=_fleet_json(problem))
    return {
        "units": {"*_m": "m", "*_kmh": "km/h", "objective, comfort_legal, discomfort_above_limit,"
                  " worst_legal, above_limit_mean": "m/s^2 (metric's unit)",
                  "largest_lyapunov_per_speed": "1/s"},
        "initial": dict(layout=lay0, units=_units(lay0),
                        **_merit(problem, obj.gradient(x0), before, lyap(x0))),
        "optimised": dict(layout=lay1, units=_units(lay1),
                          **_merit(problem, obj.gradient(x1), after, lyap(x1))),
        "requirements": [_requirement(problem, before, after)],
        "search": {"starts": int(result.history["x"].shape[1]),
                   "steps": int(result.history["x"].shape[0] - 1),
                   "wall_s": float(result.wall_s), "converged": bool(result.converged),
                   "learning_rate": run["learning_rate"], "best_start": result.best_start,
                   "best_step": result.best_step, "interrupted": result.interrupted,
                   "rejected_steps": int((~result.history["accepted"]).sum())},
        "legal_range_free_after": bool(after.legal_free),
        "verdict": {"all_met": bool(after.legal_free),
                    "all_met_initial": bool(before.legal_free),
                    "summary": after.summary(problem)},
        "verification": {
            "speeds_kmh": [float(v) for v in after.speeds_kmh],
            "model": f"exact (no smoothing), adaptive Dopri8 rtol 1e-8, the seed's periodic "
                     f"road from rest over {problem.window[0]:g}-{problem.window[1]:g} s, "
                     f"{problem.n_phases} phase(s), mean over {len(problem.vehicles)} "
                     f"vehicle(s)",
            "metrics": {"fleet mean": {problem.metric: {
                "initial": [float(v) for v in before.metric],
                "optimised": [float(v) for v in after.metric]}}}},
        "problem": problem_json,
    }


def draw(problem: DesignProblem, result: SearchResult, obj: Objective, before, after,
         run: dict, summary: dict, path) -> dict:
    """The seed design's figures: the metric against speed and the search path over a map
    of the objective."""
    from .plots import plot_metric_vs_speed, plot_search_path

    x0, x1 = result.initial_x, result.best_x
    W, D, J = objective_map(obj, x1, *run["map_size"])
    figures = {}
    for fig, name in ((plot_metric_vs_speed(problem, before, after, x0, x1), "metric_vs_speed"),
                      (plot_search_path(problem, result, W, D, J), "search_path")):
        figures[name] = path(f"{name}.png")
        fig.savefig(figures[name], dpi=120)
    return figures


def design(problem: DesignProblem, out_dir, *, starts: int = 4, steps: int = 60,
           learning_rate: float = 0.15, seed: int = 0, screen: int = 0, step_kmh: float = 0.5,
           map_size: tuple[int, int] = (9, 7), lyapunov: bool = True,
           progress: bool = True, out_option: str = "out_dir") -> Design:
    """Search, verify, plot and report one seed-layout problem into `out_dir` (`run_design`).

    Writes `design.json` (the pipeline's schema with the seed's entries, see `summarise`:
    initial and optimised layout with keys `width_m`, `duty`, ..., their figures of merit,
    gradient reliability, the verification bands and a plain verdict on the legal range),
    `history.npz` (every step of every start), `metric_vs_speed.png`, `search_path.png` and
    `report.html`. `lyapunov=False` skips the Lyapunov exponents (reported as NaN).

    Every setting and the folder are checked before the search (`ValueError` naming the
    setting, or the folder and what is in the way); the files appear together once all
    exist (`jaxhump.OutputSet`).

    Args:
        problem: the design problem.
        out_dir: the output folder (created with its parents).
        starts, steps, learning_rate, seed, screen: the search (see
            `jaxhump.design.search`; `screen` designs over the box choose the extra starts).
        step_kmh: speed spacing of the verification scans, km/h.
        map_size: `(n_width, n_duty)` of the objective map behind the search path.
        lyapunov: compute the Lyapunov exponents of the reliability report.
        progress: show progress bars (on a terminal).
        out_option: how errors name the output folder (the command line's `--out`).

    Example:
        >>> import tempfile
        >>> from jaxhump import design
        >>> p = design.DesignProblem(n_speeds=2, n_above=1, n_phases=1)
        >>> out = tempfile.mkdtemp()  # a new folder: design() refuses to replace others' files
        >>> rep = design.design(p, out, starts=1, steps=1, map_size=(2, 2), step_kmh=10)
        >>> sorted(rep.summary["optimised"]["layout"])[:2]
        ['duty', 'height_m']
    """
    if not isinstance(problem, DesignProblem):
        raise TypeError(f"problem must be a jaxhump.design.DesignProblem, got "
                        f"{type(problem).__name__}")
    return run_design(
        problem, out_dir,
        search_options={"starts": starts, "steps": steps, "learning_rate": learning_rate,
                        "seed": seed, "screen": screen},
        run_options={"step_kmh": step_kmh, "map_size": map_size, "lyapunov": lyapunov,
                     "learning_rate": learning_rate},
        progress=progress, out_option=out_option)
