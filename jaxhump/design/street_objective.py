"""The street problem's smooth objective and constraints, and their gradients.

Every sample is one requirement's vehicle crossing one hump at one of the requirement's
speeds: from rest on the level (the static equilibrium), `approach` metres before the hump,
at constant speed, the record running until `settle` seconds after the rear wheel leaves
the longest hump the bounds allow (the same record for every sample, so that the samples of
all vehicles with the same options are one vmapped solve). The model is the one the
verification uses (enveloping included) with two differences that make it differentiable as a fixed
computation: fixed RK4 steps of `dt` (the step grid does not move with the design, so the
gradient is that of the discrete objective and matches finite differences) and, where the
vehicle has switches, the smoothing `smoothing`. The steps run in `solve`'s scan loop
(`SolverOptions(loop="scan")`), which evaluates the road input once per stage before the
loop, so that tangents pass through the vehicle's equations only.

Derivatives. The crossings depend on the hump's shape, not on the spacing (every sample
crosses one hump; the spacing enters through the speed between humps), so in forward mode
the simulation carries one tangent per shape variable only (`_crossing_metrics`, a
`jax.custom_jvp`), and the terms that read the spacing are differentiated directly. The
tangents come from `jaxhump.solve_with_tangents`, which evaluates the element laws' values
and derivatives once per stage for every tangent (the same derivative as JAX's forward mode
through the loop, to rounding).

Metrics, smooth versions of the verification's exact ones:

- peak seat acceleration: a soft maximum `tau log sum exp(+-a / tau)` over the `n`
  samples of the record, `tau = softness * threshold`. It lies between the peak and the
  peak plus `tau log(2 n)`: for an upper requirement (comfort, pass) it is used as it is,
  an upper bound of the peak; for a deterrent `tau log(2 n)` is taken off, a lower bound.
  Either way the smooth constraint errs on the safe side of the exact one (by at most
  `softness log(2 n)` of the threshold, about 2.5 % for the defaults);
- MTVV: the same soft maximum of the Wk-weighted 1 s running r.m.s.;
- VDV: exact (a fourth-power integral is smooth).

Each requirement gives one constraint `c <= 0` on its metric normalised by its threshold
`r = m / threshold` (soft maxima and minima over its speeds with temperature `softness`):
`comfort`, `pass`: `c = smax(r) - 1`; `deterrent`: `c = 1 - smin(r)`. The street gives one:
`c = v_mid / between_kmh - 1` (the speed between humps). The objective is the trade-off
inside the feasible set:

    f = sum_comfort w smax(r) - sum_deterrent w smin(r) - sum_pass,max w v_pass / target
        + spacing_weight * 100 m / spacing

(ride as gentle as possible for the comfort vehicles, as hard as possible for the
speeders, as fast as possible for the buses that ask, few humps), each term reported.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np

import jaxhump

from .failures import check_finite_derivatives, check_solved
from .seed_problem import fleet_power_forms, to_box
from .street import G, StreetProblem

__all__ = ["StreetObjective"]


def _softmax(r, tau):
    return tau * jax.nn.logsumexp(r / tau)


def _softmin(r, tau):
    return -tau * jax.nn.logsumexp(-r / tau)


class StreetObjective:
    """The objective `f(x)` and constraints `c(x)` of a `StreetProblem`, and their gradients.

    Args:
        problem: the street problem.
        gradient: "forward" (default: one tangent per design variable of the hump's shape,
            the cheap direction for the 1-4 variables here) or "reverse" (JAX's reverse
            mode through the scan of steps; its cost does not grow with the variables).

    Example:
        >>> from jaxhump import design
        >>> p = design.StreetProblem("round-top", 30.0)
        >>> obj = design.StreetObjective(p)
        >>> out = obj.evaluate(p.vector(p.initial))    # doctest: +SKIP
        >>> sorted(out)                                # doctest: +SKIP
        ['constraints', 'objective', 'per_sample', 'terms']
    """

    def __init__(self, problem: StreetProblem, gradient: str = "forward"):
        if not isinstance(problem, StreetProblem):
            raise TypeError(f"problem must be a jaxhump.design.StreetProblem, got "
                            f"{type(problem).__name__}")
        if gradient not in ("forward", "reverse"):
            raise ValueError(f"gradient = {gradient!r} is not one of ('forward', 'reverse')")
        self.problem = p = problem
        self.mode = gradient
        speeds = [r.speeds for r in p.fleet]
        v_min = min(float(s.min()) for s in speeds)
        self.t_end = p.record_time(v_min)
        self.n_steps = int(np.ceil(self.t_end / p.dt))
        self.t_end = self.n_steps * p.dt
        self.options = jaxhump.SolverOptions(
            solver=jaxhump.RK4(), dt=float(p.dt), max_steps=self.n_steps + 2,
            smoothing=float(p.smoothing), max_humps=0, loop="scan",
        ).resolved(span=self.t_end, max_humps=0)
        # Design variables the crossings depend on (all but the spacing), by position.
        self.shape_index = np.array([i for i, n in enumerate(p.names) if n != "spacing"],
                                    dtype=int)
        self._crossing_metrics = jax.custom_jvp(self._metrics_flat)
        self._crossing_metrics.defjvp(self._metrics_jvp)
        # Samples, grouped by the vehicles' structure (their static options): the vehicles
        # of one group are stacked, so that each group is one vmapped solve.
        self.groups = []  # (vehicles (k,), speeds_ms (k,), taus (k,), kinds (k,), lower (k,))
        self.layout = [None] * len(p.fleet)  # per requirement: (group, start, stop)
        by_structure: dict = {}
        for j, req in enumerate(p.fleet):
            structure = jax.tree.structure(p.vehicle(req.vehicle))
            by_structure.setdefault(structure, []).append(j)
        kinds = {"peak_g": 0, "mtvv": 1, "vdv": 2}
        for g, reqs in enumerate(by_structure.values()):
            vehicles, sp, taus, kk, low = [], [], [], [], []
            for j in reqs:
                req = p.fleet[j]
                start = len(sp)
                vehicles.extend([p.vehicle(req.vehicle)] * len(req.speeds))
                sp.extend(req.speeds / 3.6)
                scale = req.threshold_value * (G if req.metric == "peak_g" else 1.0)
                taus.extend([p.softness * scale] * len(req.speeds))
                kk.extend([kinds[req.metric]] * len(req.speeds))
                low.extend([0.0 if req.upper else 1.0] * len(req.speeds))
                self.layout[j] = (g, start, len(sp))
            stacked = jax.tree.map(lambda *a: jnp.stack([jnp.asarray(v) for v in a]), *vehicles)
            self.groups.append((stacked, jnp.asarray(sp), jnp.asarray(taus), jnp.asarray(kk),
                                jnp.asarray(low)))
        self.options = dataclasses.replace(self.options, power_forms=fleet_power_forms(
            [g[0] for g in self.groups], self.options.smoothing))
        lo, hi = p.box
        self.lo, self.hi = jnp.asarray(lo), jnp.asarray(hi)
        self._eval = jax.jit(self.value)
        self._grad = jax.jit(self.value_and_jacobian)

    # --- one crossing ----------------------------------------------------------------------
    def _metric(self, res, ys, body_acc, pitch_acc, tau, kind, lower):
        # The sample's metric from a solve's record (`res` for the save times; `ys`,
        # `body_acc`, `pitch_acc` as arguments, so that tangents can be pushed through).
        p = self.problem
        inside = jnp.isfinite(res.ts)
        rec = jaxhump.Record(ys, body_acc, pitch_acc, inside.astype(float), float(p.dt),
                             float(p.x_seat))
        a = jnp.where(inside, rec.seat, 0.0)
        n = a.shape[-1]
        peak = (_softmax(jnp.concatenate([a, -a]), tau) - lower * tau * np.log(2 * n)) / G
        wk = jnp.where(inside, rec.seat_wk, 0.0)
        run = jaxhump.running_rms(wk, float(p.dt), 1.0)
        mtvv = _softmax(run, tau) - lower * tau * np.log(n)
        vdv = jaxhump.vdv(wk, float(p.dt), weighting=None)
        return jnp.stack([peak, mtvv, vdv])[kind]

    def _sample(self, x, vehicle, speed_ms, tau, kind, lower):
        res = jaxhump.solve(vehicle, self.problem.street(x, 1), speed_ms, vehicle.rest_state(), 0.0,
                            self.t_end, None, self.options)
        m = self._metric(res, res.ys, res.body_acc, res.pitch_acc, tau, kind, lower)
        return m, res.ok & jnp.isfinite(m)

    def _sample_jvp(self, x, vehicle, speed_ms, tau, kind, lower):
        # The sample's metric and its derivative along every shape variable, `(m, ok, dm
        # (k,))`, from the forward sensitivities of the solve.
        idx = self.shape_index

        def street(shape):
            return self.problem.street(x.at[idx].set(shape), 1)

        res, dot = jaxhump.solve_with_tangents(vehicle, street, x[idx],
                                               jnp.eye(idx.size, dtype=float), speed_ms,
                                               vehicle.rest_state(), 0.0, self.t_end,
                                               self.options)

        def metric(ys, body_acc, pitch_acc):
            return self._metric(res, ys, body_acc, pitch_acc, tau, kind, lower)

        m, dm = jax.vmap(
            lambda *t: jax.jvp(metric, (res.ys, res.body_acc, res.pitch_acc), t),
            out_axes=(None, 0))(dot.ys, dot.body_acc, dot.pitch_acc)
        return m, res.ok & jnp.isfinite(m), dm

    def samples(self, x):
        """Metric of every sample, per vehicle group: list of `(m (k,), ok (k,))`."""
        f = jax.vmap(self._sample, in_axes=(None, 0, 0, 0, 0, 0))
        return [f(x, *group) for group in self.groups]

    def _metrics_flat(self, x):
        """Every sample's metric and success, concatenated over the groups: `(m, ok)`."""
        per = self.samples(x)
        return (jnp.concatenate([m for m, _ in per]),
                jnp.concatenate([o for _, o in per]).astype(float))

    def _metrics_jvp(self, primals, tangents):
        # Forward mode over the shape variables only: the spacing's column is exactly zero.
        (x,), (dx,) = primals, tangents
        idx = self.shape_index
        if idx.size == 0:
            m, ok = self._metrics_flat(x)
            return (m, ok), (jnp.zeros_like(m), jnp.zeros_like(ok))
        f = jax.vmap(self._sample_jvp, in_axes=(None, 0, 0, 0, 0, 0), out_axes=(0, 0, 1))
        per = [f(x, *group) for group in self.groups]
        m = jnp.concatenate([m for m, _, _ in per])
        ok = jnp.concatenate([o for _, o, _ in per]).astype(float)
        dm = jnp.concatenate([d for _, _, d in per], axis=1)  # (shape variables, samples)
        return (m, ok), (dx[idx] @ dm, jnp.zeros_like(ok))

    # --- the objective's terms -------------------------------------------------------------
    def terms(self, x, per_group):
        """Objective, constraints and named terms from the samples (traceable)."""
        p = self.problem
        kappa = float(p.softness) * 4.0
        cons, terms, f = [], [], 0.0
        for j, req in enumerate(p.fleet):
            g, a, b = self.layout[j]
            r = per_group[g][a:b] / req.threshold_value
            speeds = req.speeds
            if req.role == "deterrent":
                margin = _softmin(r, kappa)
                c = 1.0 - margin
                term = -req.weight * margin
            else:
                floor = req.speeds_kmh[1]
                held = jnp.asarray(speeds <= floor + 1e-9)
                c = _softmax(jnp.where(held, r, -1e3), kappa) - 1.0
                term = req.weight * _softmax(jnp.where(held, r, -1e3), kappa) \
                    if req.role == "comfort" else 0.0
                if req.maximise:
                    # A smooth count of the speeds it crosses within the threshold.
                    ok = jax.nn.sigmoid((1.0 - r) / kappa)
                    steps = np.diff(np.concatenate([[speeds[0]], speeds]))
                    v_pass = speeds[0] + jnp.sum(jnp.cumprod(ok) * steps)
                    term = -req.weight * v_pass / p.target_kmh
            cons.append(c)
            terms.append(term)
            f = f + term
        full = p._full(x)
        v_mid = p.between_speed_kmh(x)
        cons.append(v_mid / p.between_kmh - 1.0)
        spacing_term = p.spacing_weight * 100.0 / full[-1]
        terms.append(spacing_term)
        f = f + spacing_term
        return f, jnp.stack(cons), jnp.stack([jnp.asarray(t, dtype=float) for t in terms])

    def value(self, x):
        """`(f, c, terms, ok, per-sample metrics)` at design vector `x` (traceable)."""
        if self.mode == "forward":
            m, ok = self._crossing_metrics(x)
        else:
            m, ok = self._metrics_flat(x)
        ok = jnp.all(ok > 0.5)
        bounds = np.cumsum([0] + [g[1].shape[0] for g in self.groups])
        f, c, t = self.terms(x, [m[a:b] for a, b in zip(bounds[:-1], bounds[1:])])
        return f, c, t, ok, m

    def value_and_jacobian(self, x):
        """`(f, c, df/dx, dc/dx, terms, ok)`, forward mode: one tangent per design variable."""
        def fn(x):
            f, c, t, ok, m = self.value(x)
            return (f, c), (f, c, t, ok, m)

        jac = jax.jacfwd if self.mode == "forward" else jax.jacrev
        (df, dc), (f, c, t, ok, m) = jac(fn, has_aux=True)(x)
        return f, c, df, dc, t, ok, m

    def scalar_value_and_grad(self, fn, u):
        """Value, aux and gradient of a scalar `fn(u) -> (value, aux)` built on `value`, in
        this objective's gradient mode (forward: one tangent per coordinate)."""
        if self.mode == "reverse":
            return jax.value_and_grad(fn, has_aux=True)(u)

        def f(u):
            value, aux = fn(u)
            return value, (value, aux)

        g, (value, aux) = jax.jacfwd(f, has_aux=True)(u)
        return (value, aux), g

    @property
    def n_constraints(self) -> int:
        """One constraint per requirement of the fleet, and the between-humps speed."""
        return len(self.constraint_names)

    def screened(self, x):
        """`(f, c, ok)` at design vector `x` without gradient (traceable): what
        `jaxhump.design.search` ranks its screened designs by."""
        f, c, _, ok, _ = self.value(x)
        return f, c, ok

    def penalised(self, u, penalty):
        """`(f + penalty(c), its gradient in u, record)` at the unconstrained point `u` of
        `jaxhump.design.search` (`x = to_box(u)`), in this objective's gradient mode;
        traceable."""
        def lagr(u):
            x = to_box(u, self.lo, self.hi)
            f, c, t, ok, _ = self.value(x)
            return f + penalty(c), (x, f, c, t, ok)

        (L, (x, f, c, t, ok)), g = self.scalar_value_and_grad(lagr, u)
        return L, g, {"x": x, "objective": f, "constraints": c, "terms": t, "ok": ok}

    # --- concrete calls --------------------------------------------------------------------
    def _x(self, x):
        return jnp.asarray(self.problem.vector(self.problem.layout(x)))

    def evaluate(self, x) -> dict:
        """Objective, constraints and terms at design vector `x` (floats and arrays).

        Raises:
            jaxhump.SolverError: a fixed-step solve failed or gave a non-finite metric.
        """
        f, c, t, ok, m = self._eval(self._x(x))
        return self._report(f, c, t, ok, m)

    def gradient(self, x) -> dict:
        """Like `evaluate`, with `grad` (df/dx, (n_vars,)) and `jac` (dc/dx, (n_cons, n_vars)).

        Raises:
            jaxhump.SolverError: the solve failed, or the value or a derivative is not finite.
        """
        f, c, df, dc, t, ok, m = self._grad(self._x(x))
        out = self._report(f, c, t, ok, m)
        check_finite_derivatives(self.problem.dt, df, dc)
        out["grad"] = np.asarray(df)
        out["jac"] = np.asarray(dc)
        return out

    def _report(self, f, c, t, ok, m) -> dict:
        check_solved(ok, f, self.problem.dt)
        return {"objective": float(f), "constraints": np.asarray(c), "terms": np.asarray(t),
                "per_sample": np.asarray(m)}

    @property
    def constraint_names(self) -> list[str]:
        """One name per constraint: `vehicle role` per requirement, then `between humps`."""
        return [f"{r.vehicle} {r.role}" for r in self.problem.fleet] + ["between humps"]
