"""Verification of a design by an independent dense forward scan of the exact model.

The search optimises a smoothed, fixed-step surrogate on a few speeds. The verdict comes
from a different computation: the exact model (sharp trapezoid corners, switching
dampers), adaptive Dopri8 at tight tolerance with the corner times given to the step
controller, on a dense grid of speeds over a range wider than the legal one. The metric
and its window are the same as the objective's, averaged over the same start phases.
"""

from __future__ import annotations

import dataclasses

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

import jaxhump
from jaxhump import KMH_TO_MS, check_int, check_real, check_speeds
from jaxhump.numerics.solve import without_save_time_checks

from .seed_problem import DesignProblem, stack_vehicles

__all__ = ["Verification", "largest_lyapunov", "scan_metric", "verify"]


@dataclasses.dataclass
class Verification:
    """The dense scan of one layout and its bands of bad vibration.

    Attributes:
        speeds_kmh: scanned speeds, km/h, shape (n,).
        metric: the comfort metric at each speed (fleet- and phase-averaged), m/s^2, (n,).
        bands: speed bands `(lo, hi)` in km/h where the metric exceeds the threshold.
        legal_bands: the parts of `bands` inside `[v_min, v_limit]`.
        legal_free: True when no band reaches into the legal range.
        worst_legal: the largest metric inside the legal range, m/s^2.
        above_limit: mean metric over `(v_limit, v_limit + above_span]`, m/s^2.
        worst_above: largest metric over that band above the limit, m/s^2.
    """

    speeds_kmh: np.ndarray
    metric: np.ndarray
    bands: list
    legal_bands: list
    legal_free: bool
    worst_legal: float
    above_limit: float
    worst_above: float

    def summary(self, problem: DesignProblem) -> str:
        if self.legal_free:
            verdict = (f"the legal range {problem.v_min:g}-{problem.v_limit:g} km/h is free of "
                       f"bad vibration (metric <= {problem.band_threshold:g} m/s^2)")
        else:
            shown = ", ".join(f"{lo:.1f}-{hi:.1f}" for lo, hi in self.legal_bands)
            verdict = (f"the legal range {problem.v_min:g}-{problem.v_limit:g} km/h is NOT "
                       f"free of bad vibration: band(s) {shown} km/h")
        return verdict

    def to_json(self) -> dict:
        return {
            "speeds_kmh": [float(v) for v in self.speeds_kmh],
            "metric": [float(m) for m in self.metric],
            "bands_kmh": [[float(lo), float(hi)] for lo, hi in self.bands],
            "legal_bands_kmh": [[float(lo), float(hi)] for lo, hi in self.legal_bands],
            "legal_range_free": bool(self.legal_free),
            "worst_legal": float(self.worst_legal),
            "above_limit_mean": float(self.above_limit),
            "worst_above": float(self.worst_above),
        }


_SCANS: dict = {}


def _scan_fn(problem: DesignProblem):
    # One compiled scan per problem, reused for every layout scanned.
    if problem in _SCANS:
        return _SCANS[problem]
    t_a, t_b = problem.window
    dt = float(problem.dt)
    n_skip = round(t_a / dt)
    n_save = int(np.floor((t_b - t_a) / dt + 1e-9)) + 1
    # Saved from rest at t = 0, as the objective keeps them: the Wk filter has memory, so
    # the window's weighted r.m.s. needs the record before it (a filter started at rest at
    # t_start would read another metric than the one the search optimised).
    ts = jnp.asarray(dt * np.arange(n_skip + n_save))
    window = jnp.arange(n_skip + n_save) >= n_skip
    metric = jaxhump.METRICS[problem.metric]

    def one(x, vehicle, speed_ms, phase, options):
        t_on = problem.t_on + phase * x[0] / speed_ms
        road = problem.road_for(x, t_on, exact=True)
        res = jaxhump.solve(vehicle, road, speed_ms, problem.rest_state, 0.0, ts[-1], ts, options)
        m = metric.fn(jaxhump.Record(res.ys, res.body_acc, res.pitch_acc, window, dt))
        return m, res.ok & jnp.isfinite(m)

    def batch(x, fleet, speeds_ms, phases, options):
        f = jax.vmap(one, in_axes=(None, None, None, 0, None))
        f = jax.vmap(f, in_axes=(None, 0, None, None, None))
        f = jax.vmap(f, in_axes=(None, None, 0, None, None))
        return f(x, fleet, speeds_ms, phases, options)  # (speed, vehicle, phase)

    _SCANS[problem] = fn = without_save_time_checks(eqx.filter_jit(batch))
    return fn


def scan_metric(problem: DesignProblem, x, speeds_kmh, *, options=None, rtol=None, atol=None,
                chunk=16, progress=True, desc="verification scan"):
    """The exact model's metric at each speed for design vector `x`.

    Args:
        problem: the design problem (vehicles, road template, metric, window, phases).
        x: design vector, shape (n_vars,), inside the bounds.
        speeds_kmh: speeds, km/h, shape (n,), > 0, strictly increasing.
        options: `jaxhump.SolverOptions` of the solve (default adaptive Dopri8, rtol 1e-8,
            atol 1e-10, exact model; see `DesignProblem.verification_options`).
        rtol, atol: shorthand for those fields of `options`.
        chunk: speeds per compiled batch (the batch is padded to this size).
        progress: show a progress bar (on a terminal).
        desc: the bar's text.

    Returns:
        Metric per speed, m/s^2, shape (n,) (fleet- and phase-averaged).

    Raises:
        jaxhump.SolverError: naming the speeds where the solve failed.
        KeyboardInterrupt: when interrupted (a partial verification is no verdict).

    Example:
        >>> from jaxhump import design
        >>> p = design.DesignProblem(n_phases=1)
        >>> design.scan_metric(p, [2.5, 0.3], [40.0], progress=False).shape
        (1,)
    """
    speeds_kmh = check_speeds("speeds_kmh", speeds_kmh)
    check_int("chunk", chunk, 1)
    options = jaxhump.SolverOptions.from_keywords(options, rtol=rtol, atol=atol)
    options = problem.verification_options(float(speeds_kmh.max()), options)
    x = jnp.asarray(problem.vector(problem.layout(x)))
    fleet = stack_vehicles(problem.vehicles)
    phases = jnp.arange(problem.n_phases, dtype=float) / problem.n_phases
    fn = _scan_fn(problem)
    out = jaxhump.map_chunked(
        lambda v: fn(x, fleet, jnp.asarray(v), phases, options), [speeds_kmh * KMH_TO_MS],
        chunk_size=chunk, progress=progress, desc=desc, unit="speed", name=desc,
    )
    if not out.complete:
        raise KeyboardInterrupt(f"{desc} interrupted after {out.n_done} of {out.n_total} speeds")
    m, ok = out.outputs
    jaxhump.report_failures(speeds_kmh, np.all(ok, axis=(1, 2)),
                            what="the verification solve failed",
                            hint="raise max_steps or loosen rtol/atol in options")
    return m.mean(axis=(1, 2))


def _clip_bands(bands, lo, hi):
    out = []
    for b_lo, b_hi in bands:
        c_lo, c_hi = max(b_lo, lo), min(b_hi, hi)
        if c_lo <= c_hi:
            out.append((c_lo, c_hi))
    return out


def verify(problem: DesignProblem, x, *, speeds_kmh=None, step_kmh: float = 0.5,
           options: jaxhump.SolverOptions | None = None, rtol: float | None = None,
           atol: float | None = None, progress: bool = True,
           desc: str = "verification scan") -> Verification:
    """Dense exact scan of layout `x` and its bands of bad vibration.

    Args:
        problem: the design problem.
        x: design vector (n_vars,).
        speeds_kmh: speeds to scan, km/h; default from `v_min / 2` to
            `v_limit + 2 above_span` (at least 1.5 v_limit) every `step_kmh`.
        step_kmh: spacing of the default speeds, km/h.
        options, rtol, atol: the solve's numerics, as in `scan_metric`.
        progress: show a progress bar (on a terminal).
        desc: the bar's text.

    Returns:
        `Verification`.

    Example:
        >>> from jaxhump import design
        >>> p = design.DesignProblem(n_phases=1)
        >>> ver = design.verify(p, [2.5, 0.3], speeds_kmh=[40.0, 45.0], progress=False)
        >>> ver.metric.shape
        (2,)
    """
    if speeds_kmh is None:
        check_real("step_kmh", step_kmh, lo=0.0, lo_open=True, unit="km/h")
        top = max(problem.v_limit + 2 * problem.above_span, 1.5 * problem.v_limit)
        speeds_kmh = np.arange(0.5 * problem.v_min, top + 1e-9, step_kmh)
    speeds_kmh = np.asarray(speeds_kmh, dtype=float)
    metric = scan_metric(problem, x, speeds_kmh, options=options, rtol=rtol, atol=atol,
                         progress=progress, desc=desc)
    bands = [(float(lo), float(hi)) for lo, hi in
             jaxhump.vibration_bands(speeds_kmh, metric, problem.band_threshold)]
    legal_bands = _clip_bands(bands, problem.v_min, problem.v_limit)
    legal = (speeds_kmh >= problem.v_min) & (speeds_kmh <= problem.v_limit)
    above = (speeds_kmh > problem.v_limit) & (speeds_kmh <= problem.v_limit + problem.above_span)
    return Verification(
        speeds_kmh=speeds_kmh, metric=metric, bands=bands, legal_bands=legal_bands,
        legal_free=not legal_bands,
        worst_legal=float(metric[legal].max()) if legal.any() else float("nan"),
        above_limit=float(metric[above].mean()) if above.any() else float("nan"),
        worst_above=float(metric[above].max()) if above.any() else float("nan"),
    )


def largest_lyapunov(problem: DesignProblem, x, speeds_kmh, *, t_end: float = 8.0,
                     t_transient: float = 2.0,
                     options: jaxhump.SolverOptions | None = None) -> np.ndarray:
    """Largest Lyapunov exponent of the objective's model at each speed, 1/s.

    A positive exponent means chaotic motion: a long-time average of it has no useful
    gradient, and even the finite-window objective's gradient there grows with the window.
    The exponent is computed on the model the objective differentiates (smoothed, fixed
    RK4 steps), for the first vehicle of the fleet, from rest, over `t_end` seconds with
    the first `t_transient` discarded (longer than the objective's window: the exponent
    needs time to settle).

    Args:
        problem: the design problem.
        x: design vector (n_vars,).
        speeds_kmh: speeds, km/h, shape (n,).
        t_end: end of each run, s.
        t_transient: time discarded before averaging, s.
        options: the tangent integration's numerics; default the objective's
            (`problem.objective_options()`: fixed RK4 steps of `problem.dt`).

    Returns:
        Exponents, 1/s, shape (n,).

    Example:
        >>> from jaxhump import design
        >>> p = design.DesignProblem(n_phases=1)
        >>> design.largest_lyapunov(p, [2.5, 0.3], [40.0], t_end=1.5, t_transient=0.5).shape
        (1,)
    """
    speeds_kmh = np.asarray(speeds_kmh, dtype=float)
    check_real("speeds_kmh", speeds_kmh, lo=0.0, lo_open=True, unit="km/h")
    x = jnp.asarray(problem.vector(problem.layout(x)))
    road = problem.road_for(x)
    options = problem.objective_options() if options is None else options
    out = []
    for v in speeds_kmh:
        args = jaxhump.ModelArgs(vehicle=problem.vehicles[0], road=road,
                                 speed=jnp.asarray(v * KMH_TO_MS),
                                 smoothing=float(problem.smoothing))
        lam = jaxhump.lyapunov_exponents(
            jaxhump.vector_field, problem.rest_state, args, t_end=t_end, t_transient=t_transient,
            k=1, renorm_interval=0.1, options=options,
        )
        out.append(float(lam[0]))
    return np.array(out)
