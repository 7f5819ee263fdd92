"""A whole design run: search, verification, figures and `design.json`."""

from __future__ import annotations

import dataclasses
import json

import jax
import jax.numpy as jnp
import numpy as np

import jaxhump
from jaxhump import check_int, check_real

from .multistart import SearchResult, search
from .seed_objective import Objective
from .seed_problem import REPORT_KEYS, DesignProblem
from .seed_verify import Verification, largest_lyapunov, verify

__all__ = ["DesignReport", "design", "objective_map", "DESIGN_FILES", "SCHEMA_VERSION"]

#: The files of a design run, written together into its folder.
DESIGN_FILES = ("design.json", "history.npz", "metric_vs_speed.png", "search_path.png")
#: Version of the layout of `design.json`; raised when a key changes meaning or goes.
SCHEMA_VERSION = 1
#: Most speeds of one verification scan (a smaller `step_kmh` would take hours).
MAX_VERIFY_SPEEDS = 20000


@dataclasses.dataclass
class DesignReport:
    """Everything a design run produced (also written to `out/design.json`)."""

    problem: DesignProblem
    result: SearchResult
    before: Verification
    after: Verification
    summary: dict
    files: list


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
    out.setdefault("height_m", float(problem.road.h))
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


def _problem_json(problem: DesignProblem) -> dict:
    out = {}
    for f in dataclasses.fields(problem):
        value = getattr(problem, f.name)
        if f.name == "vehicles":
            value = [{g.name: float(getattr(v, g.name)) for g in dataclasses.fields(v)}
                     for v in value]
        elif f.name == "road":
            value = {g.name: (None if getattr(value, g.name) is None else
                              getattr(value, g.name) if isinstance(getattr(value, g.name), str)
                              else float(getattr(value, g.name)))
                     for g in dataclasses.fields(value)}
        elif isinstance(value, tuple):
            value = list(value)
        out[f.name] = value
    return out


def design(problem: DesignProblem, out_dir, *, starts: int = 4, steps: int = 60,
           learning_rate: float = 0.15, seed: int = 0, screen: int = 0, step_kmh: float = 0.5,
           map_size: tuple[int, int] = (9, 7), lyapunov: bool = True,
           progress: bool = True, out_option: str = "out_dir") -> DesignReport:
    """Search, verify, plot and report one design problem into `out_dir`.

    Writes `design.json` (initial and optimised layout with keys `width_m`, `duty`, ...,
    their figures of merit, gradient reliability (noise ratio over phases, largest
    Lyapunov exponent at each objective speed), the verification bands and a plain
    verdict on the legal range), `history.npz` (every step of every start),
    `metric_vs_speed.png` and `search_path.png`. `lyapunov=False` skips the Lyapunov
    exponents (reported as NaN).

    Every setting and the folder are checked before the search (`ValueError` naming the
    setting, or the folder and what is in the way). The files are written into a staging
    folder inside `out_dir` and moved into place together once all exist, replacing the
    files of an earlier design there (never files jaxhump did not write): the folder never
    mixes two runs, and a run that fails leaves it as it was.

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
    check_design_options(problem, starts=starts, steps=steps, learning_rate=learning_rate,
                         seed=seed, step_kmh=step_kmh, map_size=map_size)
    check_int("screen", screen, 0)
    outs = jaxhump.OutputSet(out_dir, DESIGN_FILES, kind="optimize",
                             option=out_option)
    with outs:
        report = _design(problem, outs, starts=starts, steps=steps, learning_rate=learning_rate,
                         seed=seed, screen=screen, step_kmh=step_kmh, map_size=map_size,
                         lyapunov=lyapunov, progress=progress)
    report.files = list(outs.files)
    return report


def check_design_options(problem, *, starts, steps, learning_rate, seed, step_kmh,
                         map_size) -> None:
    """Refuse bad search and verification settings by name, before any computation."""
    if not isinstance(problem, DesignProblem):
        raise TypeError(f"problem must be a jaxhump.design.DesignProblem, got "
                        f"{type(problem).__name__}")
    check_int("starts", starts, 1)
    check_int("steps", steps, 0)
    check_real("learning_rate", learning_rate, lo=0.0, lo_open=True)
    check_int("seed", seed, 0)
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


def _design(problem, outs, *, starts, steps, learning_rate, seed, screen, step_kmh, map_size,
            lyapunov, progress) -> DesignReport:
    """The run of `design`, writing through `outs` (a checked `jaxhump.OutputSet`)."""
    from .plots import plot_metric_vs_speed, plot_search_path

    obj = Objective(problem)
    result = search(problem, starts=starts, steps=steps, learning_rate=learning_rate,
                    seed=seed, screen=screen, objective=obj, progress=progress)
    np.savez(outs.path("history.npz"), **result.history, names=np.array(problem.names))
    x0, x1 = result.initial_x, result.best_x
    before = verify(problem, x0, step_kmh=step_kmh, progress=progress,
                    desc="verify initial layout")
    after = verify(problem, x1, step_kmh=step_kmh, progress=progress,
                   desc="verify optimised layout")
    W, D, J = objective_map(obj, x1, *map_size)
    speeds = np.concatenate([problem.legal_speeds, problem.above_speeds])

    def lyap(x):
        return largest_lyapunov(problem, x, speeds) if lyapunov else None

    summary = {
        "schema_version": SCHEMA_VERSION,
        "jaxhump_version": jaxhump.__version__,
        "units": {"*_m": "m", "*_kmh": "km/h", "objective, comfort_legal, discomfort_above_limit,"
                  " worst_legal, above_limit_mean": "m/s^2 (metric's unit)",
                  "largest_lyapunov_per_speed": "1/s"},
        "initial": dict(layout=_layout_json(problem, x0),
                     **_merit(problem, obj.gradient(x0), before, lyap(x0))),
        "optimised": dict(layout=_layout_json(problem, x1),
                       **_merit(problem, obj.gradient(x1), after, lyap(x1))),
        "search": {"starts": int(result.history["x"].shape[1]), "steps": int(steps),
                    "learning_rate": learning_rate, "best_start": result.best_start,
                    "best_step": result.best_step, "interrupted": result.interrupted,
                    "rejected_steps": int((~result.history["accepted"]).sum())},
        "legal_range_free_after": bool(after.legal_free),
        "verdict": after.summary(problem),
        "problem": _problem_json(problem),
    }
    outs.path("design.json").write_text(json.dumps(summary, indent=2))
    for fig, name in ((plot_metric_vs_speed(problem, before, after, x0, x1), "metric_vs_speed"),
                      (plot_search_path(problem, result, W, D, J), "search_path")):
        fig.savefig(outs.path(f"{name}.png"), dpi=120)
    return DesignReport(problem=problem, result=result, before=before, after=after,
                        summary=summary, files=[])
