"""The design objective and its gradient through the simulation.

Each sample is one vehicle of the fleet, one speed and one start phase: the vehicle starts
at rest, the front wheel enters an endless hump zone at `t_on + phase * T` (`T = s / v`),
and the comfort metric is taken over a finite time window. A finite window keeps the
gradient of the average finite where the motion is sensitive (the body modes are very
lightly damped and the motion can be chaotic); averaging over start phases and speeds
smooths what remains.

The objective's solve is the smoothed model (rounded hump corners, tanh damper switch)
with fixed RK4 steps: its step grid does not move with the design, so the gradient is the
exact derivative of the discrete objective and agrees with finite differences (an
adaptive controller's step choices would make the objective jump under tiny changes of
the layout). The steps run in `solve`'s scan loop (`SolverOptions(loop="scan")`), and the
gradient is JAX's forward mode through it (one tangent per design variable: with two or
three variables this costs less than a reverse pass) or, on request, its reverse mode.
The verification
(`jaxhump.design.verify`) then uses the exact model with adaptive steps.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

import jaxhump

from .failures import check_finite_derivatives, check_solved
from .seed_problem import DesignProblem, from_box, stack_vehicles, to_box

__all__ = ["Objective"]


def _metric_fn(problem: DesignProblem, options: jaxhump.SolverOptions):
    """The comfort metric of one sample: `(x, vehicle, speed_ms, phase) -> (m, ok)`."""
    t_a = problem.window[0]
    dt = float(problem.dt)
    t_end = problem.n_steps * dt
    metric = jaxhump.METRICS[problem.metric]

    def sample(x, vehicle, speed_ms, phase):
        t_on = problem.t_on + phase * x[0] / speed_ms
        road = problem.road_for(x, t_on)
        # Every fixed step is kept (`ts=None`); the metric's window selects those inside it.
        res = jaxhump.solve(vehicle, road, speed_ms, problem.rest_state, 0.0, t_end, None, options)
        filled = jnp.isfinite(res.ts)
        window = filled & (jnp.where(filled, res.ts, 0.0) >= t_a - 0.5 * dt)
        record = jaxhump.Record(res.ys, res.body_acc, res.pitch_acc, window, dt)
        return metric.fn(record), res.ok

    return sample


def _aggregate(problem: DesignProblem):
    """`J(r_legal, r_above)` from the per-speed metrics (fleet- and phase-averaged)."""
    tau = float(problem.softmax_scale)
    w = float(problem.above_weight)

    def agg(r_legal, r_above):
        if problem.aggregate == "softmax":
            comfort = tau * (jax.nn.logsumexp(r_legal / tau) - jnp.log(r_legal.shape[0]))
        else:
            comfort = jnp.mean(r_legal)
        above = jnp.mean(r_above) if r_above.shape[0] else jnp.zeros(())
        return comfort - w * above, (comfort, above)

    return agg


class Objective:
    """The objective of a `DesignProblem`, with per-sample gradients.

    Call `value_and_grad(u)` in the unconstrained space of the search (`x = to_box(u)`),
    or `evaluate(x)` / `gradient(x)` on a design vector. All compiled functions are built
    once per problem and reused.

    Args:
        problem: the design problem.
        options: `jaxhump.SolverOptions` of the objective's solve; default
            `problem.objective_options()` (smoothed model, fixed RK4 steps of `problem.dt`,
            the adjoint of `problem.gradient`). Keep fixed steps: an adaptive controller's
            step choices make the objective jump under tiny changes of the layout.

    Example:
        >>> from jaxhump import design
        >>> obj = design.Objective(design.DesignProblem(n_speeds=2, n_above=1, n_phases=1))
        >>> out = obj.evaluate([2.5, 0.15])
        >>> sorted(out)
        ['above', 'above_metric', 'above_speeds', 'comfort', 'legal_metric', 'legal_speeds',
         'objective']
    """

    def __init__(self, problem: DesignProblem, options: jaxhump.SolverOptions | None = None):
        self.problem = problem
        if options is None:
            options = problem.objective_options()
        elif not isinstance(options, jaxhump.SolverOptions):
            raise TypeError(f"options must be a jaxhump.SolverOptions, got "
                            f"{type(options).__name__}")
        self.fleet = stack_vehicles(problem.vehicles)
        self.options = options.resolved(span=problem.window[1], max_humps=0, vehicle=self.fleet)
        speeds = np.concatenate([problem.legal_speeds, problem.above_speeds])
        self.speeds_ms = jnp.asarray(speeds * jaxhump.KMH_TO_MS)
        self.phases = jnp.arange(problem.n_phases, dtype=float) / problem.n_phases
        lo, hi = problem.box
        self.lo, self.hi = jnp.asarray(lo), jnp.asarray(hi)
        self._metric = _metric_fn(problem, self.options)
        self._agg = _aggregate(problem)
        self._value_jit = jax.jit(self.value)
        self._value_and_grad_x_jit = jax.jit(self.value_and_grad_x)

    # --- per-sample values and gradients -------------------------------------------------
    def samples(self, x, *, with_grad: bool = True):
        """Metric (and its gradient w.r.t. `x`) of every sample.

        Returns:
            `(m, g, ok)`: metrics, shape (n_vehicles, n_speeds, n_phases), m/s^2; their
            gradients (..., n_vars) (None without `with_grad`); solver success flags.
        """
        fn = self._metric
        if with_grad and self.problem.gradient == "forward":
            def fn(x, *rest, _f=fn):
                m, ok = _f(x, *rest)
                return m, (m, ok)

            fn = jax.jacfwd(fn, has_aux=True)
        elif with_grad:
            fn = jax.value_and_grad(fn, has_aux=True)
        # One flat vmap over every (vehicle, speed, phase) sample, not three nested ones
        # (reverse mode through diffrax's checkpointed adjoint under nested vmaps once gave
        # wrong per-sample gradients, about 4 % off for one sample of the test problem).
        n_v = jax.tree_util.tree_leaves(self.fleet)[0].shape[0]
        shape = (n_v, self.speeds_ms.shape[0], self.phases.shape[0])
        i_v, i_s, i_p = (a.ravel() for a in jnp.meshgrid(
            *(jnp.arange(n) for n in shape), indexing="ij"))
        fleet = jax.tree_util.tree_map(lambda a: a[i_v], self.fleet)
        out = jax.vmap(fn, in_axes=(None, 0, 0, 0))(
            x, fleet, self.speeds_ms[i_s], self.phases[i_p])
        out = jax.tree_util.tree_map(lambda a: a.reshape(shape + a.shape[1:]), out)
        if with_grad and self.problem.gradient == "forward":
            g, (m, ok) = out
            return m, g, ok
        if with_grad:
            (m, ok), g = out
            return m, g, ok
        m, ok = out
        return m, None, ok

    def _split(self, per_speed):
        n = self.problem.n_speeds
        return per_speed[:n], per_speed[n:]

    def value(self, x):
        """`(J, aux)` at design vector `x` without gradient (traceable)."""
        m, _, ok = self.samples(x, with_grad=False)
        r = jnp.mean(m, axis=(0, 2))
        J, (comfort, above) = self._agg(*self._split(r))
        return J, {"comfort": comfort, "above": above, "per_speed": r, "ok": jnp.all(ok)}

    def value_and_grad_x(self, x):
        """`(J, dJ/dx, aux)` at design vector `x` (traceable).

        `aux` holds the comfort and above-limit terms, per-speed metrics, the per-speed
        gradients averaged over fleet and phases, their spread, and a gradient noise ratio:
        the standard error of `dJ/dx` implied by the spread over phases and vehicles,
        relative to `|dJ/dx|` (near or above 1 the gradient is mostly noise).
        """
        m, g, ok = self.samples(x)
        r = jnp.mean(m, axis=(0, 2))
        g_speed = jnp.mean(g, axis=(0, 2))
        n_rep = m.shape[0] * m.shape[2]
        g_spread = jnp.std(g, axis=(0, 2)) if n_rep > 1 else jnp.zeros_like(g_speed)
        agg = self._agg
        (J, (comfort, above)), dJ_dr = jax.value_and_grad(
            lambda r: agg(*self._split(r)), has_aux=True
        )(r)
        dJ_dx = dJ_dr @ g_speed
        stderr = jnp.sqrt(jnp.sum((dJ_dr[:, None] * g_spread) ** 2, axis=0) / max(n_rep, 1))
        noise = jnp.linalg.norm(stderr) / (jnp.linalg.norm(dJ_dx) + 1e-30)
        aux = {"comfort": comfort, "above": above, "per_speed": r, "grad_per_speed": g_speed,
                   "grad_spread": g_spread, "noise_ratio": noise, "ok": jnp.all(ok)}
        return J, dJ_dx, aux

    def value_and_grad(self, u):
        """`(J, dJ/du, aux)` in the unconstrained space of the search (traceable)."""
        x, vjp = jax.vjp(lambda u: to_box(u, self.lo, self.hi), u)
        J, dJ_dx, aux = self.value_and_grad_x(x)
        (dJ_du,) = vjp(dJ_dx)
        return J, dJ_du, dict(aux, x=x, grad_x=dJ_dx)

    #: The seed layout has no constraints: `jaxhump.design.search` minimises `J` alone.
    n_constraints = 0

    def screened(self, x):
        """`(J, c, ok)` at design vector `x` without gradient, `c` empty (traceable): what
        `jaxhump.design.search` ranks its screened designs by."""
        J, aux = self.value(x)
        return J, jnp.zeros((0,)), aux["ok"]

    def penalised(self, u, penalty):
        """`(J + penalty(c), its gradient in u, record)` for `jaxhump.design.search`, with
        `c` the (empty) constraints; traceable."""
        J, dJ_du, aux = self.value_and_grad(u)
        c = jnp.zeros((0,))
        rec = {"x": aux["x"], "objective": J, "constraints": c, "comfort": aux["comfort"],
               "above": aux["above"], "noise_ratio": aux["noise_ratio"],
               "grad_x": aux["grad_x"], "ok": aux["ok"]}
        return J + penalty(c), dJ_du, rec

    # --- plain calls on concrete designs -------------------------------------------------
    def _check(self, x):
        x = jnp.asarray(self.problem.vector(self.problem.layout(x)))
        return x

    def evaluate(self, x) -> dict:
        """Objective and its parts at design vector `x` (shape (n_vars,)), as floats/arrays."""
        J, aux = self._value_jit(self._check(x))
        return _report(self, J, aux)

    def gradient(self, x) -> dict:
        """Like `evaluate`, with `grad` (dJ/dx, shape (n_vars,)) and reliability figures.

        Raises:
            jaxhump.SolverError: the solve failed, or the value or its gradient is not finite.
        """
        J, dJ_dx, aux = self._value_and_grad_x_jit(self._check(x))
        out = _report(self, J, aux)
        check_finite_derivatives(self.problem.dt, dJ_dx)
        out["grad"] = np.asarray(dJ_dx)
        out["grad_per_speed"] = np.asarray(aux["grad_per_speed"])
        out["grad_spread"] = np.asarray(aux["grad_spread"])
        out["noise_ratio"] = float(aux["noise_ratio"])
        return out

    def to_u(self, x):
        """Design vector -> unconstrained parameters of the search."""
        return from_box(x, np.asarray(self.lo), np.asarray(self.hi))


def _report(obj: Objective, J, aux) -> dict:
    p = obj.problem
    check_solved(aux["ok"], J, p.dt)
    r = np.asarray(aux["per_speed"])
    return {
        "objective": float(J), "comfort": float(aux["comfort"]), "above": float(aux["above"]),
        "legal_speeds": p.legal_speeds, "legal_metric": r[: p.n_speeds],
        "above_speeds": p.above_speeds, "above_metric": r[p.n_speeds:],
    }
