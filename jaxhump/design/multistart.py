"""The one design search: multi-start Adam on an augmented Lagrangian, for every problem.

Why Adam. The design variables pull with very different gradient scales (the objective moves
far more per unit duty or height than per metre of length) and, in the sigmoid coordinates
that keep a design inside its bounds (`to_box`), gradients shrink near the bounds; Adam's
per-coordinate normalisation copes with both without hand-tuned scalings. The step decays
(cosine, to a tenth) so that the iterates settle while the multipliers converge.

Why an augmented Lagrangian. The requirements are inequality constraints `c_j(x) <= 0` on
quantities that only the simulation knows (the peak acceleration of each vehicle), so there
is no projection onto the feasible set. A plain penalty `rho max(0, c)^2` meets them only as
`rho -> infinity`, where the problem becomes ill-conditioned and the penalty swamps the
trade-off. The augmented Lagrangian (Powell-Hestenes-Rockafellar form for inequalities)

    L(x; lambda, rho) = f(x) + sum_j [max(0, lambda_j + rho c_j(x))^2 - lambda_j^2] / (2 rho)

reaches a constrained optimum at a finite `rho`: after each round of `inner` Adam steps the
multipliers move, `lambda_j <- max(0, lambda_j + rho c_j)`, and `rho` grows (by `growth`,
up to `rho_max`) only while the worst violation fails to halve. The multipliers are the
price of each requirement at the optimum, reported with the result; a requirement that
cannot be met keeps a violation and a growing multiplier rather than being traded away
silently. A problem without constraints (the seed layout's) is the case `L = f`.

Starts. Every start runs the same steps together under `vmap`, one compiled step for all of
them: the problem's initial design first, then a Latin hypercube over the box
(`start_points`). With `screen = N`, N designs of a Latin hypercube over the whole box are
first evaluated without gradients (one vmapped call), and the starts are the initial design
and the best of them (`rank`: feasible first, then least objective; infeasible ones by
least worst violation): a global search whose local searches begin in the basins the
screen found. The best design over all starts and steps is the feasible one (worst
constraint <= `tol`) of least objective, else the one of least worst violation.

Evidence. A search that ends infeasible says how hard it looked: `SearchResult.evidence`
counts the starts, the screened designs and how densely they cover the box, the starts that
reached a feasible design, and the best value each constraint reached anywhere; `front`
gives the designs no other beats on two constraints at once (the trade-off between two
requirements that conflict).

The objective of a problem (`Objective` for `DesignProblem`, `StreetObjective` for
`StreetProblem`) gives the search `lo`, `hi` (the box), `n_constraints`,
`penalised(u, penalty) -> (value, gradient, record)`: the objective plus `penalty(c)` at the
unconstrained point `u` with its gradient, and a record holding at least `x`, `objective`,
`constraints` and `ok`; and, for screening, `screened(x) -> (f, c, ok)` at a design `x`.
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
from jaxhump.core.interrupt import wait_for

from .seed_objective import Objective
from .seed_problem import DesignProblem, from_box
from .street import StreetProblem
from .street_objective import StreetObjective

__all__ = ["SearchResult", "search", "start_points", "screen_designs", "rank", "street_search",
           "StreetSearch"]

# Per problem type: its objective, the search's defaults, and the progress bar's label.
_KINDS = {
    DesignProblem: (Objective, {"starts": 4, "learning_rate": 0.15}, "layout search"),
    StreetProblem: (StreetObjective, {"starts": 1, "learning_rate": 0.1},
                    "street design search"),
}


def _worst(c):
    """The worst (largest) constraint of each design, `c` (..., n_cons) -> (...); `-inf`
    without constraints, so that every design of such a problem is feasible."""
    return np.max(c, axis=-1, initial=-np.inf)


def _kind(problem, objective):
    for cls, kind in _KINDS.items():
        if isinstance(problem, cls):
            return kind
    if objective is not None:  # any problem with `box`, `vector`, `initial`, `dt`
        return None, {"starts": 1, "learning_rate": 0.1}, "design search"
    raise TypeError(f"problem must be a jaxhump.design.DesignProblem or StreetProblem (or "
                    f"come with its objective), got {type(problem).__name__}")


@dataclasses.dataclass
class SearchResult:
    """The history of a multi-start search and its best design.

    Attributes:
        problem: the design problem.
        history: arrays with a leading axis over evaluations (one per step, plus the final
            point) and a second over starts: `x` (steps+1, starts, n_vars), `objective`,
            `lagrangian`, `rho`, `accepted` (False where a non-finite value or gradient
            rejected the step) (steps+1, starts), `constraints` and `multipliers`
            (steps+1, starts, n_cons), and what the problem's objective records besides
            (the street's `terms`; the seed layout's `comfort`, `above`, `noise_ratio`,
            `grad_x`).
        best_x: the best design (see the module's docstring), shape (n_vars,).
        best_objective: its objective.
        best_start, best_step: where it was found.
        converged: the best start's last round ended feasible (worst violation <= `tol`)
            with the objective changing by less than `tol` over that round.
        wall_s: seconds the search took (compilation included).
        interrupted: stopped by Ctrl-C (the history holds what ran).
        tol: the feasibility tolerance the search used.
        screen: the screened designs, or None: `x` (N, n_vars), `objective` (N,),
            `constraints` (N, n_cons), `ok` (N,).
    """

    problem: object
    history: dict
    best_x: np.ndarray
    best_objective: float
    best_start: int
    best_step: int
    converged: bool
    wall_s: float
    interrupted: bool = False
    tol: float = 1e-3
    screen: dict | None = None

    @property
    def path(self) -> dict:
        """The history of the best start alone: each array without the starts axis."""
        return {key: value[:, self.best_start] for key, value in self.history.items()}

    @property
    def best_layout(self) -> dict:
        return self.problem.layout(self.best_x)

    @property
    def initial_x(self) -> np.ndarray:
        """The problem's initial design (the first start's first point)."""
        return np.asarray(self.history["x"][0, 0])

    def _evaluated_constraints(self) -> np.ndarray:
        """The constraints of every design the search evaluated and accepted, (m, n_cons),
        the screened designs first."""
        cs = [self.history["constraints"][self.history["accepted"]]]
        if self.screen is not None:
            cs.insert(0, self.screen["constraints"][self.screen["ok"]])
        return np.concatenate(cs)

    @property
    def evidence(self) -> dict:
        """How hard the search looked, for a verdict that says so.

        `starts`, `steps`; `screened` (designs evaluated over the whole box before the
        starts, 0 without a screen) and `per_variable` (their count to the power
        1 / n_vars: the points per variable of a grid of the same size); `feasible_starts`
        (starts that reached a design with every constraint <= `tol`); `best_constraints`
        (per constraint, the least value reached by any design evaluated, screened or
        searched: <= `tol` where that requirement alone can be met in the search's model).
        """
        acc = self.history["accepted"]
        worst = np.where(acc, _worst(self.history["constraints"]), np.inf)
        c = self._evaluated_constraints()
        n_screen = 0 if self.screen is None else int(self.screen["x"].shape[0])
        n_vars = self.history["x"].shape[-1]
        return {"starts": int(acc.shape[1]), "steps": int(acc.shape[0] - 1),
                "screened": n_screen,
                "per_variable": float(n_screen ** (1.0 / n_vars)) if n_screen else 0.0,
                "feasible_starts": int(np.sum(np.any(worst <= self.tol, axis=0))),
                "best_constraints": [float(v) for v in np.min(c, axis=0)]
                if c.shape[1] else []}

    def front(self, i: int, j: int) -> np.ndarray:
        """The designs evaluated that no other beats on constraints `i` and `j` at once.

        Returns:
            `(k, 2)` values of `(c_i, c_j)`, sorted by `c_i`: where two requirements
            conflict, how far meeting one leaves the other.
        """
        pts = self._evaluated_constraints()[:, [i, j]]
        order = np.lexsort((pts[:, 1], pts[:, 0]))
        front, best_j = [], np.inf
        for p in pts[order]:
            if p[1] < best_j:
                front.append(p)
                best_j = p[1]
        return np.asarray(front).reshape(-1, 2)


def start_points(problem, starts: int, seed: int = 0) -> np.ndarray:
    """Start designs, shape (starts, n_vars): the problem's initial design first, then a
    Latin hypercube over the box pulled 10 % in from the bounds (`seed` draws it)."""
    check_int("starts", starts, 1)
    lo, hi = (np.asarray(b, dtype=float) for b in problem.box)
    first = np.asarray(problem.vector(problem.initial), dtype=float)[None, :]
    if starts == 1:
        return first
    unit = _latin_hypercube(np.random.default_rng(seed), starts - 1, len(lo))
    rest = lo + (hi - lo) * (0.1 + 0.8 * unit)
    return np.concatenate([first, rest])


def _latin_hypercube(rng, n: int, d: int) -> np.ndarray:
    """`n` points in `[0, 1)^d`, one in each `n`-th of every coordinate, shape (n, d)."""
    cells = np.stack([rng.permutation(n) for _ in range(d)], axis=1)
    return (cells + rng.uniform(size=(n, d))) / n


def rank(f, c, ok, tol: float) -> np.ndarray:
    """Indices of designs, best first: feasible ones (worst constraint <= `tol`) by least
    objective, then infeasible ones by least worst violation, failed ones last."""
    f, c, ok = np.asarray(f), np.asarray(c), np.asarray(ok, dtype=bool)
    worst = _worst(c) if c.ndim == 2 else np.full(f.shape, -np.inf)
    feasible = ok & (worst <= tol)
    key_group = np.where(feasible, 0, np.where(ok, 1, 2))
    key_value = np.where(feasible, f, np.where(ok, worst, np.inf))
    return np.lexsort((key_value, key_group))


def screen_designs(problem, objective, n: int, seed: int = 0, *, batch: int = 16,
                   progress: bool = True) -> dict:
    """Evaluate `n` designs of a Latin hypercube over the whole box, without gradients.

    The designs are evaluated `batch` at a time (one vmapped, compiled call per batch; the
    last is padded), which bounds the memory of the simulations behind them.

    Returns:
        `{"x": (n, n_vars), "objective": (n,), "constraints": (n, n_cons), "ok": (n,)}`;
        `ok` is False where a design's evaluation failed or was not finite.
    """
    check_int("screen", n, 1)
    check_int("batch", batch, 1)
    lo, hi = (np.asarray(b, dtype=float) for b in problem.box)
    rng = np.random.default_rng(seed + 1)  # not the starts' stream
    x = lo + (hi - lo) * _latin_hypercube(rng, n, len(lo))
    width = min(batch, n)
    evaluate = jax.jit(jax.vmap(objective.screened))
    parts = []
    for i in tqdm(range(0, n, width), desc="screen the box", unit="batch",
                  disable=None if progress else True):
        xb = x[i:i + width]
        pad = np.concatenate([xb, np.repeat(xb[-1:], width - xb.shape[0], axis=0)])
        parts.append([np.asarray(a)[: xb.shape[0]] for a in evaluate(jnp.asarray(pad))])
    f, c, ok = (np.concatenate(column) for column in zip(*parts))
    ok = ok.astype(bool) & np.isfinite(f) & np.all(np.isfinite(c), axis=-1)
    return {"x": x, "objective": f, "constraints": c, "ok": ok}


def penalty(c, lam, rho):
    """The augmented Lagrangian's term for constraints `c <= 0` (n_cons,) at multipliers
    `lam` (n_cons,) and penalty `rho`; 0 without constraints."""
    return jnp.sum(jnp.maximum(0.0, lam + rho * c) ** 2 - lam**2) / (2.0 * rho)


def step_function(objective, opt: optax.GradientTransformation, starts: int | None = None):
    """The compiled step of every start at once: `(u, state, lam, rho) -> (u, state, rec)`
    with a leading axis over starts. A non-finite value or gradient never reaches the
    design: that start's step is rejected (`rec["accepted"]` False).

    With `starts=1` the one start is stepped without `vmap`: the program of an unbatched
    search, whose fused arithmetic a batch of one would round differently in the last bits.
    """

    def step(u, state, lam, rho):
        L, g, rec = objective.penalised(u, lambda c: penalty(c, lam, rho))
        updates, new_state = opt.update(g, state, u)
        u_new = optax.apply_updates(u, updates)
        good = (rec["ok"] & jnp.isfinite(L) & jnp.all(jnp.isfinite(g))
                & jnp.all(jnp.isfinite(u_new)))
        u_new = jnp.where(good, u_new, u)
        new_state = jax.tree.map(lambda a, b: jnp.where(good, a, b), new_state, state)
        rec = {key: value for key, value in rec.items() if key != "ok"}
        return u_new, new_state, dict(rec, lagrangian=L, accepted=good)

    if starts != 1:
        return jax.jit(jax.vmap(step))
    single = jax.jit(step)

    def one(*args):
        out = single(*jax.tree.map(lambda a: a[0], args))
        return jax.tree.map(lambda a: a[None], out)

    return one


def check_search_options(*, starts: int = 1, steps: int = 60, inner: int = 10,
                         learning_rate: float = 0.1, rho: float = 10.0, growth: float = 5.0,
                         rho_max: float = 1e4, tol: float = 1e-3, seed: int = 0,
                         screen: int = 0) -> None:
    """Refuse `search`'s settings by name when out of range, before any work (defaults as
    `search`'s for a `StreetProblem`)."""
    check_int("starts", starts, 1)
    check_int("steps", steps, 0)
    check_int("inner", inner, 1)
    check_real("learning_rate", learning_rate, lo=0.0, lo_open=True)
    check_real("rho", rho, lo=0.0, lo_open=True)
    check_real("growth", growth, lo=1.0)
    check_real("rho_max", rho_max, lo=float(rho))
    check_real("tol", tol, lo=0.0, lo_open=True)
    check_int("seed", seed, 0)
    check_int("screen", screen, 0)
    if screen and starts < 2:
        raise ValueError(f"screen = {screen} needs starts >= 2 (the first start is the initial "
                         f"design, the others the best screened ones), got starts = {starts}; "
                         f"give screen = 0 for a local search from the initial design")


def _step_done(step, *args):
    """One step, finished: its record as numpy arrays (Ctrl-C is heard while it runs)."""
    u, state, rec = jax.block_until_ready(step(*args))
    return u, state, jax.tree.map(np.asarray, rec)


def search(problem, *, starts: int | None = None, steps: int = 60, inner: int = 10,
           learning_rate: float | None = None, rho: float = 10.0, growth: float = 5.0,
           rho_max: float = 1e4, tol: float = 1e-3, seed: int = 0, screen: int = 0,
           objective=None, progress: bool = True) -> SearchResult:
    """Minimise a design problem's objective subject to its requirements, from many starts.

    Args:
        problem: a `DesignProblem` (the seed layout; no constraints) or a `StreetProblem`;
            any other problem (with `box`, `vector`, `initial` and `dt`) with its
            `objective`.
        starts: number of starts, the first being `problem.initial`; default 4 for a
            `DesignProblem`, 1 for a `StreetProblem`.
        steps: Adam steps per start.
        inner: Adam steps per multiplier update (constrained problems).
        learning_rate: Adam's initial step in the sigmoid coordinates of the bounds (a unit
            there moves a variable across about a quarter of its range near the middle);
            default 0.15 for a `DesignProblem`, 0.1 for a `StreetProblem`.
        rho: initial penalty parameter (constraints are normalised: 0.1 is a 10 % miss).
        growth: factor on `rho` when a round does not halve the worst violation.
        rho_max: the largest `rho`.
        tol: feasibility tolerance on the normalised constraints, and the objective change
            under which a feasible round counts as converged.
        seed: seed of the start points and of the screen (deterministic under it).
        screen: designs of a Latin hypercube over the whole box evaluated first, without
            gradients; the starts are then the initial design and the best `starts - 1`
            of them (see the module's docstring). 0 (default): no screen, the starts are
            `start_points`.
        objective: a prebuilt objective of `problem` (reuses its compiled functions), or
            one of the protocol in the module's docstring.
        progress: show a progress bar (on a terminal).

    Returns:
        `SearchResult`; on KeyboardInterrupt, what finished so far with `interrupted=True`.

    Raises:
        FloatingPointError: every evaluation failed or was non-finite.

    Example:
        >>> from jaxhump import design
        >>> p = design.DesignProblem(n_speeds=2, n_above=1, n_phases=1)
        >>> res = design.search(p, starts=2, steps=2, progress=False)
        >>> res.history["x"].shape
        (3, 2, 2)
    """
    make_objective, defaults, label = _kind(problem, objective)
    starts = defaults["starts"] if starts is None else starts
    learning_rate = defaults["learning_rate"] if learning_rate is None else learning_rate
    check_search_options(starts=starts, steps=steps, inner=inner, learning_rate=learning_rate,
                         rho=rho, growth=growth, rho_max=rho_max, tol=tol, seed=seed,
                         screen=screen)
    t0 = time.perf_counter()
    obj = objective if objective is not None else make_objective(problem)
    lo, hi = (np.asarray(b) for b in (obj.lo, obj.hi))
    screened = None
    if screen:
        screened = screen_designs(problem, obj, screen, seed, progress=progress)
        best = rank(screened["objective"], screened["constraints"], screened["ok"], tol)
        x0 = np.concatenate([start_points(problem, 1),
                             screened["x"][best[: starts - 1]]])
        if x0.shape[0] < starts:  # fewer screened designs than starts: fill from the box
            x0 = np.concatenate([x0, start_points(problem, starts - x0.shape[0] + 1,
                                                  seed)[1:]])
    else:
        x0 = start_points(problem, starts, seed)
    u = jnp.asarray(np.stack([from_box(x, lo, hi) for x in x0]))
    opt = optax.adam(optax.cosine_decay_schedule(learning_rate, max(steps, 1), alpha=0.1))
    state = jax.vmap(opt.init)(u)
    step = step_function(obj, opt, starts)
    n_cons = int(obj.n_constraints)
    lam = jnp.zeros((starts, n_cons))
    rho_now = np.full(starts, float(rho))
    worst_prev = np.full(starts, np.inf)
    round_start_f = None
    converged = np.zeros(starts, dtype=bool)
    records, interrupted = [], False
    best_f = np.inf
    bar = tqdm(total=steps + 1, desc=label, unit="step", disable=None if progress else True)
    try:
        for k in range(steps + 1):
            u_next, state_next, rec = wait_for(_step_done, step, u, state, lam,
                                               jnp.asarray(rho_now))
            rec["multipliers"] = np.asarray(lam)
            rec["rho"] = rho_now.copy()
            records.append(rec)
            bar.update(1)
            worst = _worst(rec["constraints"])
            if rec["accepted"].any():
                best_f = min(best_f, float(np.min(rec["objective"][rec["accepted"]])))
            postfix = {"f": f"{best_f:.4f}"}
            if n_cons:
                postfix["worst"] = f"{float(np.min(worst)):+.3f}"
            bar.set_postfix(**postfix)
            if k == steps:
                break
            if round_start_f is None:
                round_start_f = rec["objective"].copy()
            u, state = u_next, state_next
            if (k + 1) % inner == 0:
                lam = jnp.maximum(0.0, lam + jnp.asarray(rho_now)[:, None]
                                  * jnp.asarray(rec["constraints"]))
                grow = worst > np.maximum(0.5 * worst_prev, tol)
                rho_now = np.where(grow, np.minimum(rho_now * growth, float(rho_max)), rho_now)
                worst_prev = worst
                converged = (worst <= tol) & (np.abs(rec["objective"] - round_start_f) <= tol)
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
            "every evaluation of the objective failed or was non-finite; no design returned "
            f"(try a smaller dt, now {problem.dt:g} s)")
    n_cons = history["constraints"].shape[-1]
    flat = int(rank(history["objective"].reshape(-1),
                    history["constraints"].reshape(acc.size, n_cons), acc.reshape(-1), tol)[0])
    k, s = np.unravel_index(flat, acc.shape)
    ends_feasible = acc[-1, s] and _worst(history["constraints"][-1, s]) <= tol
    return SearchResult(problem=problem, history=history, best_x=history["x"][k, s].copy(),
                        best_objective=float(history["objective"][k, s]), best_start=int(s),
                        best_step=int(k), converged=bool(converged[s] and ends_feasible),
                        wall_s=time.perf_counter() - t0, interrupted=interrupted,
                        tol=float(tol), screen=screened)


def street_search(problem: StreetProblem, **kwargs) -> SearchResult:
    """`search` of a `StreetProblem` (the name the street's search had before there was one
    search for every problem). Takes `search`'s arguments. Its result's `history` has an
    axis over starts now, `(steps+1, starts, ...)`; `SearchResult.path` is the best start's
    history with the shapes the street's search gave."""
    if not isinstance(problem, StreetProblem):
        raise TypeError(f"problem must be a jaxhump.design.StreetProblem, got "
                        f"{type(problem).__name__}")
    return search(problem, **kwargs)


#: The street search's result is the one `SearchResult` (its former name; see `street_search`
#: for the starts axis of its history).
StreetSearch = SearchResult
