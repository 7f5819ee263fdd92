"""Multi-start optax searches over the hump layout.

Adam is used because the two design variables pull with very different gradient scales
(the objective moves far more per unit duty than per metre of width) and, in the sigmoid
coordinates that keep the design inside its bounds, gradients shrink near the bounds;
Adam's per-coordinate normalisation copes with both without hand-tuned scalings. The
learning rate decays (cosine) to a tenth so the iterates settle. All starts run together
under `vmap`, one compiled step for all of them.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import optax

from jaxhump import check_int, check_real
from jaxhump import progress as tqdm

from .seed_objective import Objective
from .seed_problem import DesignProblem

__all__ = ["SearchResult", "search", "start_points"]


@dataclasses.dataclass
class SearchResult:
    """The history of a multi-start search and its best layout.

    Attributes:
        problem: the design problem.
        history: arrays with a leading axis over evaluations (one per step, plus the final
            point) and a second over starts: `x` (steps+1, starts, n_vars), `objective`,
            `comfort`, `above`, `noise_ratio`, `accepted` (False where a non-finite value or
            gradient made the step be rejected) (steps+1, starts), `grad_x` (..., n_vars).
        best_x: the best design evaluated (finite objective), shape (n_vars,).
        best_objective: its objective.
        best_start, best_step: where it was found.
        interrupted: True when the search was stopped early (the history holds what ran).
    """

    problem: DesignProblem
    history: dict
    best_x: np.ndarray
    best_objective: float
    best_start: int
    best_step: int
    interrupted: bool = False

    @property
    def best_layout(self) -> dict:
        return self.problem.layout(self.best_x)

    @property
    def initial_x(self) -> np.ndarray:
        return np.asarray(self.history["x"][0, 0])


def start_points(problem: DesignProblem, starts: int, seed: int = 0) -> np.ndarray:
    """Start designs, shape (starts, n_vars): the problem's initial layout first, then a
    Latin hypercube over the box pulled 10 % in from the bounds."""
    check_int("starts", starts, 1)
    lo, hi = problem.box
    first = problem.vector(problem.initial)[None, :]
    if starts == 1:
        return first
    rng = np.random.default_rng(seed)
    n, d = starts - 1, len(lo)
    cells = np.stack([rng.permutation(n) for _ in range(d)], axis=1)
    unit = (cells + rng.uniform(size=(n, d))) / n
    rest = lo + (hi - lo) * (0.1 + 0.8 * unit)
    return np.concatenate([first, rest])


def _step_fn(obj: Objective, opt: optax.GradientTransformation):
    def step(u, state):
        J, g, aux = obj.value_and_grad(u)
        updates, new_state = opt.update(g, state, u)
        u_new = optax.apply_updates(u, updates)
        good = (aux["ok"] & jnp.isfinite(J) & jnp.all(jnp.isfinite(g))
                & jnp.all(jnp.isfinite(u_new)))
        # A non-finite value or gradient never reaches the design: the step is rejected.
        u_new = jnp.where(good, u_new, u)
        new_state = jax.tree.map(lambda a, b: jnp.where(good, a, b), new_state, state)
        rec = {"x": aux["x"], "objective": J, "comfort": aux["comfort"], "above": aux["above"],
                   "noise_ratio": aux["noise_ratio"], "grad_x": aux["grad_x"], "accepted": good}
        return u_new, new_state, rec

    return jax.jit(jax.vmap(step))


def search(problem: DesignProblem, *, starts: int = 4, steps: int = 60,
           learning_rate: float = 0.15, seed: int = 0, objective: Objective | None = None,
           progress: bool = True) -> SearchResult:
    """Minimise the design objective from several starts at once with Adam.

    Args:
        problem: the design problem.
        starts: number of starts (the first is `problem.initial`).
        steps: Adam steps per start.
        learning_rate: initial step size in the sigmoid coordinates (a unit there moves a
            variable across about a quarter of its range near the middle).
        seed: seed of the start points.
        objective: a prebuilt `Objective` of `problem` (reuses its compiled functions).
        progress: show a progress bar.

    Returns:
        `SearchResult`; on KeyboardInterrupt, what finished so far with `interrupted=True`.

    Example:
        >>> from jaxhump import design
        >>> p = design.DesignProblem(n_speeds=2, n_above=1, n_phases=1)
        >>> res = design.search(p, starts=2, steps=2, progress=False)
        >>> res.history["x"].shape
        (3, 2, 2)
    """
    check_int("steps", steps, 0)
    check_real("learning_rate", learning_rate, lo=0.0, lo_open=True)
    obj = objective if objective is not None else Objective(problem)
    x0 = start_points(problem, starts, seed)
    u = jnp.asarray(np.stack([np.asarray(obj.to_u(x)) for x in x0]))
    schedule = optax.cosine_decay_schedule(learning_rate, max(steps, 1), alpha=0.1)
    opt = optax.adam(schedule)
    state = jax.vmap(opt.init)(u)
    step = _step_fn(obj, opt)
    records, interrupted, best = [], False, np.inf
    bar = tqdm(total=steps + 1, desc="layout search", disable=None if progress else True,
                unit="step")
    try:
        for k in range(steps + 1):
            u_next, state_next, rec = step(u, state)
            rec = jax.tree.map(np.asarray, rec)
            records.append(rec)
            if k < steps:
                u, state = u_next, state_next
            bar.update(1)
            if rec["accepted"].any():
                best = min(best, float(np.min(rec["objective"][rec["accepted"]])))
                bar.set_postfix(best=f"{best:.4f}")
    except KeyboardInterrupt:
        interrupted = True
    finally:
        bar.close()
    if not records:
        raise KeyboardInterrupt("the search was interrupted before its first step")
    history = {k: np.stack([r[k] for r in records]) for k in records[0]}
    J = np.where(history["accepted"], history["objective"], np.inf)
    if not np.isfinite(J).any():
        raise FloatingPointError(
            "every evaluation of the objective was non-finite or failed; no design returned "
            f"(try a smaller dt, now {problem.dt:g} s)"
        )
    k, s = np.unravel_index(np.argmin(J), J.shape)
    return SearchResult(problem=problem, history=history, best_x=history["x"][k, s].copy(),
                        best_objective=float(J[k, s]), best_start=int(s), best_step=int(k),
                        interrupted=interrupted)
