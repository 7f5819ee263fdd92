"""Constrained search of a street design: an augmented Lagrangian around optax Adam.

Why an augmented Lagrangian. The requirements are inequality constraints on quantities
that only the simulation knows (peak acceleration of each vehicle), so there is no
projection onto the feasible set; the bounds, which are simple, are kept exactly by the
sigmoid reparameterisation of the older design search. A plain penalty `rho max(0, c)^2`
meets the constraints only as `rho -> infinity`, where the problem becomes ill-conditioned
and the penalty swamps the trade-off. The augmented Lagrangian (Powell-Hestenes-
Rockafellar form for inequalities)

    L(x; lambda, rho) = f(x) + sum_j [max(0, lambda_j + rho c_j(x))^2 - lambda_j^2] / (2 rho)

reaches a constrained optimum at a finite `rho`: after each round of `inner` Adam steps the
multipliers move, `lambda_j <- max(0, lambda_j + rho c_j)`, and `rho` grows (by `growth`,
up to `rho_max`) only while the worst violation fails to halve. The multipliers are the
price of each requirement at the optimum (how much the objective would gain per unit of
relaxation), reported with the result, and a requirement that cannot be met keeps a
violation and a growing multiplier rather than being traded away silently: the result says
which constraints are still violated, and the verification decides.
"""

from __future__ import annotations

import dataclasses
import time

import jax
import jax.numpy as jnp
import numpy as np
import optax

from jaxhump import check_int, check_real
from jaxhump import progress as tqdm

from .seed_problem import from_box, to_box
from .street import StreetProblem
from .street_objective import StreetObjective

__all__ = ["StreetSearch", "street_search"]


@dataclasses.dataclass
class StreetSearch:
    """The history of an augmented-Lagrangian search and its best design.

    Attributes:
        problem: the street problem.
        history: per step (steps + 1 rows): `x` (n_vars,), `objective`, `lagrangian`,
            `constraints` (n_cons,), `multipliers` (n_cons,), `rho`, `terms` (n_terms,),
            `accepted` (False where a non-finite value or gradient rejected the step).
        best_x: the best design: the feasible one (all constraints <= tol) of least
            objective, else the one of least worst violation, shape (n_vars,).
        best_step: its step.
        converged: the last round ended feasible (worst violation <= tol) with the
            objective changing by less than `tol` over that round.
        wall_s: seconds the search took (compilation included).
        interrupted: stopped by Ctrl-C (the history holds what ran).
    """

    problem: StreetProblem
    history: dict
    best_x: np.ndarray
    best_step: int
    converged: bool
    wall_s: float
    interrupted: bool = False

    @property
    def initial_x(self) -> np.ndarray:
        return np.asarray(self.history["x"][0])


def street_search(problem: StreetProblem, *, steps: int = 60, inner: int = 10,
                  learning_rate: float = 0.1, rho: float = 10.0, growth: float = 5.0,
                  rho_max: float = 1e4, tol: float = 1e-3,
                  objective: StreetObjective | None = None,
                  progress: bool = True) -> StreetSearch:
    """Minimise the street objective subject to the fleet's requirements.

    Args:
        problem: the street problem.
        steps: Adam steps in all.
        inner: Adam steps per multiplier update.
        learning_rate: Adam's step in the sigmoid coordinates of the bounds.
        rho: initial penalty parameter (constraints are normalised: 0.1 is a 10 % miss).
        growth: factor on `rho` when a round does not halve the worst violation.
        rho_max: the largest `rho`.
        tol: feasibility tolerance on the normalised constraints, and the objective change
            under which a feasible round counts as converged.
        objective: a prebuilt `StreetObjective` of `problem` (reuses its compiled functions).
        progress: show a progress bar (on a terminal).

    Returns:
        `StreetSearch`.

    Example:
        >>> from jaxhump import design
        >>> p = design.StreetProblem("round-top", 30.0, design=("spacing",))
        >>> res = design.street_search(p, steps=2, inner=1, progress=False)  # doctest: +SKIP
        >>> res.history["x"].shape                                              # doctest: +SKIP
        (3, 1)
    """
    check_int("steps", steps, 0)
    check_int("inner", inner, 1)
    check_real("learning_rate", learning_rate, lo=0.0, lo_open=True)
    check_real("rho", rho, lo=0.0, lo_open=True)
    check_real("growth", growth, lo=1.0)
    check_real("rho_max", rho_max, lo=float(rho))
    check_real("tol", tol, lo=0.0, lo_open=True)
    t0 = time.perf_counter()
    obj = objective if objective is not None else StreetObjective(problem)
    lo, hi = (np.asarray(b) for b in problem.box)
    lo_j, hi_j = jnp.asarray(lo), jnp.asarray(hi)
    u = from_box(problem.vector(problem.initial), lo, hi)
    # The step decays (cosine, to a tenth) so that the iterates settle while the
    # multipliers converge.
    opt = optax.adam(optax.cosine_decay_schedule(learning_rate, max(steps, 1), alpha=0.1))
    state = opt.init(u)

    def step(u, state, lam, rho):
        def lagr(u):
            x = to_box(u, lo_j, hi_j)
            f, c, t, ok, _ = obj.value(x)
            pen = jnp.sum(jnp.maximum(0.0, lam + rho * c) ** 2 - lam**2) / (2.0 * rho)
            return f + pen, (x, f, c, t, ok)

        (L, (x, f, c, t, ok)), g = obj.scalar_value_and_grad(lagr, u)
        updates, new_state = opt.update(g, state, u)
        u_new = optax.apply_updates(u, updates)
        good = ok & jnp.isfinite(L) & jnp.all(jnp.isfinite(g)) & jnp.all(jnp.isfinite(u_new))
        u_new = jnp.where(good, u_new, u)
        new_state = jax.tree.map(lambda a, b: jnp.where(good, a, b), new_state, state)
        return u_new, new_state, {"x": x, "objective": f, "lagrangian": L, "constraints": c,
                                  "terms": t, "accepted": good}

    step = jax.jit(step)
    n_cons = len(problem.fleet) + 1
    lam = jnp.zeros(n_cons)
    rho_now = float(rho)
    records, interrupted = [], False
    worst_prev = np.inf
    round_start_f = None
    converged = False
    bar = tqdm(total=steps + 1, desc="street design search", unit="step",
               disable=None if progress else True)
    try:
        for k in range(steps + 1):
            u_next, state_next, rec = step(u, state, lam, jnp.asarray(rho_now))
            rec = jax.tree.map(np.asarray, rec)
            rec["multipliers"] = np.asarray(lam)
            rec["rho"] = np.asarray(rho_now)
            records.append(rec)
            bar.update(1)
            worst = float(np.max(rec["constraints"]))
            bar.set_postfix(f=f"{float(rec['objective']):.4f}", worst=f"{worst:+.3f}")
            if k == steps:
                break
            if round_start_f is None:
                round_start_f = float(rec["objective"])
            u, state = u_next, state_next
            if (k + 1) % inner == 0:
                c = rec["constraints"]
                lam = jnp.maximum(0.0, lam + rho_now * jnp.asarray(c))
                if worst > max(0.5 * worst_prev, tol):
                    rho_now = min(rho_now * growth, float(rho_max))
                worst_prev = worst
                converged = (worst <= tol
                             and abs(float(rec["objective"]) - round_start_f) <= tol)
                round_start_f = None
    except KeyboardInterrupt:
        interrupted = True
    finally:
        bar.close()
    if not records:
        raise KeyboardInterrupt("the search was interrupted before its first step")
    history = {key: np.stack([r[key] for r in records]) for key in records[0]}
    acc = history["accepted"]
    if not acc.any():
        raise FloatingPointError(
            "every evaluation of the street objective failed or was non-finite; no design "
            f"returned (try a smaller dt, now {problem.dt:g} s)")
    worst = np.where(acc, history["constraints"].max(axis=1), np.inf)
    feasible = acc & (worst <= tol)
    if feasible.any():
        k = int(np.argmin(np.where(feasible, history["objective"], np.inf)))
    else:
        k = int(np.argmin(worst))
    return StreetSearch(problem=problem, history=history, best_x=history["x"][k].copy(),
                        best_step=k, converged=bool(converged and feasible[-1]),
                        wall_s=time.perf_counter() - t0, interrupted=interrupted)

