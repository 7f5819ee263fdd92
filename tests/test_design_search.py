"""The one design search (`jaxhump.design.search`) on problems whose answer is known.

The objectives here are closed-form JAX functions of the protocol the search reads
(`lo`, `hi`, `n_constraints`, `penalised`), so the tests check the algorithm itself: the
augmented Lagrangian meets a constraint at its optimum, several starts run together, and
the best design is chosen by feasibility first.
"""

import dataclasses

import jax.numpy as jnp
import numpy as np
import pytest

from jaxhump import design
from jaxhump.design.seed_problem import to_box


@dataclasses.dataclass
class _Problem:
    box: tuple = (np.zeros(2), np.ones(2))
    initial: tuple = (0.9, 0.9)
    dt: float = 1e-3

    def vector(self, initial):
        return np.asarray(initial, dtype=float)


class _Quadratic:
    """f = |x - target|^2, constrained to x0 + x1 <= limit (normalised: c = sum / limit - 1)."""

    lo, hi = jnp.zeros(2), jnp.ones(2)

    def __init__(self, target, limit=None):
        self.target, self.limit = jnp.asarray(target), limit
        self.n_constraints = 0 if limit is None else 1

    def penalised(self, u, penalty):
        import jax

        def value(u):
            x = to_box(u, self.lo, self.hi)
            f = jnp.sum((x - self.target) ** 2)
            c = (jnp.zeros((0,)) if self.limit is None
                 else jnp.reshape(jnp.sum(x) / self.limit - 1.0, (1,)))
            return f + penalty(c), (x, f, c)

        (L, (x, f, c)), g = jax.value_and_grad(value, has_aux=True)(u)
        return L, g, {"x": x, "objective": f, "constraints": c, "ok": jnp.isfinite(f)}


def test_the_constrained_optimum_is_met_on_the_constraint():
    # min |x - (0.7, 0.5)|^2 with x0 + x1 <= 0.8: the projection (0.5, 0.3), on the line.
    res = design.search(_Problem(), objective=_Quadratic((0.7, 0.5), 0.8), starts=3,
                        steps=400, inner=20, learning_rate=0.1, progress=False)
    assert res.history["x"].shape == (401, 3, 2)
    assert res.history["constraints"].shape == (401, 3, 1)
    np.testing.assert_allclose(res.best_x, [0.5, 0.3], atol=5e-3)
    assert res.path["constraints"][res.best_step, 0] <= 1e-3
    # The multiplier is the price of the constraint: 2 |x* - target| / sqrt(2) per unit of
    # the sum, times the normalisation 0.8 (c = sum / 0.8 - 1).
    assert res.path["multipliers"][-1, 0] == pytest.approx(2 * 0.2 * 0.8, rel=0.05)


def test_without_constraints_the_search_minimises_the_objective_alone():
    res = design.search(_Problem(), objective=_Quadratic((0.3, 0.6)), starts=2, steps=300,
                        learning_rate=0.1, progress=False)
    np.testing.assert_allclose(res.best_x, [0.3, 0.6], atol=2e-3)
    assert res.history["constraints"].shape == (301, 2, 0)
    assert np.all(res.history["lagrangian"] == res.history["objective"])


def test_the_best_design_is_feasible_first_then_least_objective():
    # Two steps only: the unconstrained start is infeasible (sum 1.8 > 0.8) and stays so,
    # while the Latin-hypercube starts include feasible points; one of them must win even
    # where an infeasible point has a lower objective.
    res = design.search(_Problem(), objective=_Quadratic((0.9, 0.9), 0.8), starts=8,
                        steps=1, progress=False)
    worst = res.history["constraints"].max(axis=2)
    assert (worst <= 1e-3).any()
    assert worst[res.best_step, res.best_start] <= 1e-3
    feasible = worst <= 1e-3
    assert res.best_objective == pytest.approx(res.history["objective"][feasible].min())


def test_start_points_begin_with_the_initial_design_and_fill_the_box():
    x = design.start_points(_Problem(), 9, seed=1)
    np.testing.assert_array_equal(x[0], [0.9, 0.9])
    # A Latin hypercube: the 8 other points fall one in each eighth of the pulled-in range,
    # per coordinate.
    cells = np.floor((x[1:] - 0.1) / 0.8 * 8).astype(int)
    for d in range(2):
        assert sorted(cells[:, d]) == list(range(8))


def test_a_problem_the_search_does_not_know_needs_its_objective():
    with pytest.raises(TypeError, match="come with its objective"):
        design.search(_Problem(), steps=1, progress=False)


def test_the_former_street_search_names_are_the_one_search():
    assert design.StreetSearch is design.SearchResult
    with pytest.raises(TypeError, match="StreetProblem"):
        design.street_search(design.DesignProblem(), steps=1)


class _Bump(_Quadratic):
    """f = |x - (0.9, 0.9)|^2; feasible only inside a narrow bump around (0.2, 0.2):
    c = 1 - peak exp(-|x - a|^2 / (2 s^2)), flat far from it, so a local search that starts
    away from the bump sees no gradient towards it. With `peak` 2 the feasible disk has
    radius s sqrt(2 ln 2) = 0.15; with `peak` below 1 nothing is feasible."""

    def __init__(self, peak=2.0):
        super().__init__((0.9, 0.9), None)
        self.peak, self.n_constraints = peak, 1

    def _fc(self, x):
        s = 0.15 / np.sqrt(2.0 * np.log(2.0))
        c = 1.0 - self.peak * jnp.exp(-jnp.sum((x - 0.2) ** 2) / (2.0 * s * s))
        return jnp.sum((x - self.target) ** 2), jnp.reshape(c, (1,))

    def screened(self, x):
        f, c = self._fc(x)
        return f, c, jnp.isfinite(f)

    def penalised(self, u, penalty):
        import jax

        def value(u):
            x = to_box(u, self.lo, self.hi)
            f, c = self._fc(x)
            return f + penalty(c), (x, f, c)

        (L, (x, f, c)), g = jax.value_and_grad(value, has_aux=True)(u)
        return L, g, {"x": x, "objective": f, "constraints": c, "ok": jnp.isfinite(f)}


def test_a_local_search_misses_the_far_basin_that_the_global_search_finds():
    local = design.search(_Problem(), objective=_Bump(), starts=1, steps=200, inner=20,
                          progress=False)
    assert local.evidence["feasible_starts"] == 0
    assert local.evidence["best_constraints"][0] > 0.9  # never near the bump
    found = design.search(_Problem(), objective=_Bump(), starts=4, screen=64, steps=200,
                          inner=20, progress=False)
    ev = found.evidence
    assert ev["screened"] == 64 and ev["per_variable"] == pytest.approx(8.0)
    assert ev["feasible_starts"] >= 1
    # The optimum: the point of the feasible disk nearest (0.9, 0.9).
    np.testing.assert_allclose(found.best_x, 0.2 + 0.15 / np.sqrt(2.0), atol=0.02)
    assert found.path["constraints"][found.best_step, 0] <= 1e-3
    # Deterministic under the seed.
    again = design.search(_Problem(), objective=_Bump(), starts=4, screen=64, steps=200,
                          inner=20, progress=False)
    np.testing.assert_array_equal(again.best_x, found.best_x)


def test_an_unreachable_requirement_comes_with_its_evidence():
    res = design.search(_Problem(), objective=_Bump(peak=0.4), starts=4, screen=64,
                        steps=100, inner=20, progress=False)
    ev = res.evidence
    assert ev["feasible_starts"] == 0 and ev["starts"] == 4 and ev["screened"] == 64
    # The least violation reachable is 1 - 0.4 = 0.6, at the bump's centre; the starts
    # from the screen walk up to it.
    assert ev["best_constraints"][0] == pytest.approx(0.6, abs=0.01)


def test_the_front_between_two_conflicting_constraints():
    class _Two(_Quadratic):
        # c1 = 0.5 - x0 (x0 >= 0.5) against c2 = x0 - 0.4 (x0 <= 0.4): c1 + c2 = 0.1.
        def __init__(self):
            super().__init__((0.5, 0.5), None)
            self.n_constraints = 2

        def screened(self, x):
            return jnp.sum(x), jnp.stack([0.5 - x[0], x[0] - 0.4]), jnp.array(True)

        def penalised(self, u, penalty):
            import jax

            def value(u):
                x = to_box(u, self.lo, self.hi)
                f, c, _ = self.screened(x)
                return f + penalty(c), (x, f, c)

            (L, (x, f, c)), g = jax.value_and_grad(value, has_aux=True)(u)
            return L, g, {"x": x, "objective": f, "constraints": c, "ok": jnp.isfinite(f)}

    res = design.search(_Problem(), objective=_Two(), starts=2, screen=32, steps=20,
                        progress=False)
    front = res.front(0, 1)
    assert front.shape[0] > 10
    assert np.all(np.diff(front[:, 0]) > 0) and np.all(np.diff(front[:, 1]) < 0)
    np.testing.assert_allclose(front.sum(axis=1), 0.1, atol=1e-12)
    assert res.evidence["feasible_starts"] == 0


def test_the_seed_layout_gets_the_same_global_search():
    p = design.DesignProblem(n_speeds=2, n_above=1, n_phases=1)
    res = design.search(p, starts=2, screen=3, steps=1, progress=False)
    assert res.screen["x"].shape == (3, 2) and res.screen["ok"].all()
    assert res.history["x"].shape == (2, 2, 2)
    # The second start is the best screened design (no constraints: least objective).
    best = int(np.argmin(res.screen["objective"]))
    np.testing.assert_allclose(res.history["x"][0, 1], res.screen["x"][best], rtol=1e-9)


def test_a_screen_needs_a_start_beside_the_initial_design():
    with pytest.raises(ValueError, match=r"screen = 8 needs starts >= 2 .* got starts = 1"):
        design.search(_Problem(), objective=_Bump(), starts=1, screen=8, progress=False)


def test_an_unmet_verdict_says_how_hard_the_search_looked():
    from jaxhump.design.street_design import _evidence

    res = design.search(_Problem(), objective=_Bump(peak=0.4), starts=4, screen=64,
                        steps=20, inner=5, progress=False)
    out, text = _evidence(res, ["car comfort"])
    assert out["starts"] == 4 and out["screened"] == 64 and out["feasible_starts"] == 0
    assert out["per_variable"] == pytest.approx(8.0)
    assert "the search ran 4 start(s) of 20 steps" in text
    assert "64 designs screened over the whole box (about 8.0 per variable)" in text
    assert "never met anywhere it looked: car comfort (least miss" in text
