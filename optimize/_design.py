"""A whole design run: search, verification, figures and `design.json`."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from ._objective import Objective
from ._problem import REPORT_KEYS, DesignProblem
from ._search import SearchResult, search
from ._verify import Verification, largest_lyapunov, verify

__all__ = ["DesignReport", "design", "objective_map"]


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
           learning_rate: float = 0.15, seed: int = 0, step_kmh: float = 0.5,
           map_size: tuple[int, int] = (9, 7), lyapunov: bool = True,
           progress: bool = True) -> DesignReport:
    """Search, verify, plot and report one design problem into `out_dir`.

    Writes `design.json` (initial and optimised layout with keys `width_m`, `duty`, ...,
    their figures of merit, gradient reliability (noise ratio over phases, largest
    Lyapunov exponent at each objective speed), the verification bands and a plain
    verdict on the legal range), `history.npz` (every step of every start),
    `metric_vs_speed.png` and `search_path.png`. `lyapunov=False` skips the Lyapunov
    exponents (reported as NaN).

    Example:
        >>> import optimize
        >>> p = optimize.DesignProblem(n_speeds=2, n_above=1, n_phases=1)
        >>> rep = optimize.design(p, "/tmp/d", starts=1, steps=1, map_size=(2, 2), step_kmh=10)
        >>> sorted(rep.summary["optimised"]["layout"])[:2]
        ['duty', 'height_m']
    """
    import matplotlib.pyplot as plt

    from ._plots import plot_metric_vs_speed, plot_search_path

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    obj = Objective(problem)
    result = search(problem, starts=starts, steps=steps, learning_rate=learning_rate,
                    seed=seed, objective=obj, progress=progress)
    np.savez(out / "history.npz", **result.history, names=np.array(problem.names))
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
    (out / "design.json").write_text(json.dumps(summary, indent=2))
    files = [out / "design.json", out / "history.npz"]
    # The figures are pyplot's: closed once written, so repeated designs do not pile up.
    for fig, name in ((plot_metric_vs_speed(problem, before, after, x0, x1), "metric_vs_speed"),
                      (plot_search_path(problem, result, W, D, J), "search_path")):
        fig.savefig(out / f"{name}.png", dpi=120)
        plt.close(fig)
    files += [out / "metric_vs_speed.png", out / "search_path.png"]
    return DesignReport(problem=problem, result=result, before=before, after=after,
                        summary=summary, files=files)
