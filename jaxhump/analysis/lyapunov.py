"""Lyapunov exponents of any ODE `dy/dt = f(t, y, args)` by Benettin's method.

The state `y` and `k` tangent vectors `Q` (columns) are integrated together,
`dQ/dt = J(t, y) Q` with the Jacobian-vector products of `jax.linearize`, over short
renormalisation intervals of length `tau`. After each interval `Q` is re-orthonormalised
by a QR factorisation and `log |R_ii|` is the growth of the i-th volume element over the
interval; averaged over the time after the transient, `sum log |R_ii| / t` gives the i-th
exponent (Benettin, Galgani, Giorgilli & Strelcyn 1980; Shimada & Nagashima 1979).

Kinks of the vector field are fine: the tangent dynamics needs `J` only almost
everywhere, and where the field is continuous across a switching surface (the seed's
dampers switch between `c_u` and `c_d` at zero rate, where both forces are zero) the
saltation matrix is the identity.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from ..core.validation import check_int, check_real, is_traced
from ..numerics.solve import SolverError, SolverOptions

__all__ = ["LyapunovResult", "lyapunov_exponents", "lyapunov_spectrum"]


class LyapunovResult(eqx.Module):
    """Lyapunov exponents and how they converged.

    Attributes:
        exponents: the first `k` exponents, 1/s, largest first, shape (k,).
        times: end time of each averaging interval (after the transient), s, (n,).
        running: running estimate of the exponents at `times`, 1/s, (n, k), each row
            sorted largest first; its last row is `exponents`. A converged estimate has
            a flat tail.
        stderr: standard error of each exponent from batch means (the averaging time cut
            into `n_batches` equal blocks), 1/s, (k,). It measures the fluctuation of
            the finite-time estimate, not any solver error. It is pessimistic for a
            complex pair of equal exponents, whose split between the two directions
            oscillates while their sum converges.
        change: the estimate's change over the second half of the averaging time,
            `running[-1] - running[n // 2]`, 1/s, (k,): a second measure of convergence.
        spread: the running estimate's range (max - min) over the second half of the
            averaging time, 1/s, (k,): a third, which bounds the error of an estimate that
            oscillates as it converges (a tangent vector turning in a lightly damped mode
            of anisotropic units), where `stderr` overstates it.
        num_steps: accepted solver steps, in total.
    """

    exponents: Float[Array, " k"]
    times: Float[Array, " n"]
    running: Float[Array, "n k"]
    stderr: Float[Array, " k"]
    change: Float[Array, " k"]
    spread: Float[Array, " k"]
    num_steps: Array


class _Config(eqx.Module):
    """Static settings of one Lyapunov computation."""

    k: int
    n_transient: int  # how many of the intervals are transient
    options: SolverOptions  # resolved: solver, tolerances or step, step limit per interval
    jump_times: Callable | None  # (ta, tb, args) -> times told to the step controller
    n_batches: int


def _edges(t0: float, t_transient: float, t_end: float, tau: float) -> np.ndarray:
    # The transient and the averaging time are each cut into equal intervals no longer
    # than tau, so that both end exactly where the caller asked.
    parts = [np.array([t0])]
    for a, b in ((t0, t0 + t_transient), (t0 + t_transient, t_end)):
        if b > a:
            n = max(1, math.ceil((b - a) / tau - 1e-9))
            parts.append(np.linspace(a, b, n + 1)[1:])
    return np.concatenate(parts)


def _tangent_field(vector_field):
    def field(t, state, args):
        y, q = state
        fy, jvp = jax.linearize(lambda yy: vector_field(t, yy, args), y)
        dq = jax.vmap(jvp, in_axes=1, out_axes=1)(q)
        return fy, dq

    return field


def _controller(cfg: _Config, args, ta, tb):
    opts = cfg.options
    if opts.dt is not None:
        return diffrax.ConstantStepSize(), opts.dt
    pid = diffrax.PIDController(rtol=opts.rtol, atol=opts.atol)
    if cfg.jump_times is not None and opts.jump_times == "road":
        return diffrax.ClipStepSizeController(pid, jump_ts=cfg.jump_times(ta, tb, args)), None
    return pid, None


def _benettin(vector_field, y0, args, edges, cfg: _Config):
    """The traceable core: returns (log|R_ii| per interval (m, k), ok, t_fail, steps).

    `edges` (m + 1,) are the interval boundaries, s; only their number is static, so
    runs over other times of the same count share one compilation.
    """
    n = y0.shape[0]
    term = diffrax.ODETerm(_tangent_field(vector_field))
    q0 = jnp.eye(n, cfg.k, dtype=y0.dtype)

    def interval(carry, ab):
        y, q, ok, t_fail, steps = carry
        ta, tb = ab
        controller, dt0 = _controller(cfg, args, ta, tb)
        sol = diffrax.diffeqsolve(
            term, cfg.options.solver, ta, tb, dt0, (y, q), args,
            saveat=diffrax.SaveAt(t1=True), stepsize_controller=controller,
            max_steps=cfg.options.max_steps, throw=False,
        )
        y1, q1 = sol.ys[0][-1], sol.ys[1][-1]
        qn, r = jnp.linalg.qr(q1)
        d = jnp.diagonal(r)
        sign = jnp.where(d < 0.0, -1.0, 1.0)
        qn = qn * sign
        log_growth = jnp.log(jnp.abs(d))
        good = (sol.result == diffrax.RESULTS.successful) & jnp.all(jnp.isfinite(y1))
        good = good & jnp.all(jnp.isfinite(log_growth))
        # After a failure the last good state is carried on, so that later intervals
        # do not spin on NaNs up to max_steps; the failure itself is reported.
        y_next = jnp.where(good, y1, y)
        q_next = jnp.where(good, qn, q)
        t_fail = jnp.where(ok & ~good, ta, t_fail)
        carry = (y_next, q_next, ok & good, t_fail, steps + sol.stats["num_accepted_steps"])
        return carry, log_growth

    init = (y0, q0, jnp.array(True), jnp.array(jnp.inf, dtype=y0.dtype), jnp.array(0))
    (_, _, ok, t_fail, steps), logs = jax.lax.scan(interval, init, (edges[:-1], edges[1:]))
    return logs, ok, t_fail, steps


@eqx.filter_jit
def _lyapunov_core(vector_field, y0, args, edges, cfg: _Config):
    logs, ok, t_fail, steps = _benettin(vector_field, y0, args, edges, cfg)
    m = cfg.n_transient
    logs = logs[m:]
    times = edges[m + 1:]
    elapsed = times - edges[m]
    running = jnp.cumsum(logs, axis=0) / elapsed[:, None]
    # Over a finite time the QR order can lag the true one (a complex pair's two equal
    # exponents split either way): report them largest first, as the definition orders them.
    order = jnp.argsort(-running[-1])
    running = -jnp.sort(-running, axis=1)
    exponents = running[-1]
    logs = logs[:, order]
    # Batch means: the averaging intervals cut into n_batches blocks of equal length
    # (the first few intervals are dropped when they do not divide evenly).
    nb = cfg.n_batches
    per = logs.shape[0] // nb
    blocks = logs[logs.shape[0] - nb * per:].reshape(nb, per, -1)
    dts = jnp.diff(edges[m:])[logs.shape[0] - nb * per:].reshape(nb, per)
    means = blocks.sum(axis=1) / dts.sum(axis=1)[:, None]
    stderr = jnp.std(means, axis=0, ddof=1) / jnp.sqrt(nb)
    tail = running[running.shape[0] // 2:]
    change = exponents - tail[0]
    spread = jnp.max(tail, axis=0) - jnp.min(tail, axis=0)
    return LyapunovResult(exponents, times, running, stderr, change, spread, steps), ok, t_fail


def lyapunov_spectrum(
    vector_field: Callable,
    y0,
    args=None,
    *,
    t_end: float,
    t_transient: float = 0.0,
    k: int = 1,
    renorm_interval: float | None = None,
    t0: float = 0.0,
    options: SolverOptions | None = None,
    jump_times: Callable | None = None,
    solver: diffrax.AbstractSolver | None = None,
    rtol: float | None = None,
    atol: float | None = None,
    dt: float | None = None,
    max_steps: int | None = None,
    n_batches: int = 10,
) -> LyapunovResult:
    """The first `k` Lyapunov exponents with their running estimate and standard error.

    The method and every argument but `n_batches` are described in `lyapunov_exponents`.

    Args:
        n_batches: number of blocks the averaging time is cut into for the standard
            error (batch means), >= 2; the averaging time must hold at least that many
            renormalisation intervals.

    Returns:
        `LyapunovResult` (exponents in 1/s, running estimate, batch-means standard error).

    Example:
        >>> import jax.numpy as jnp, jaxhump
        >>> f = lambda t, y, a: jnp.array([y[1], -y[0] - 0.2 * y[1]])
        >>> res = jaxhump.lyapunov_spectrum(f, jnp.array([1.0, 0.0]), None, t_end=200.0, k=2)
        >>> [round(float(x), 2) for x in res.exponents]
        [-0.1, -0.1]
    """
    if not callable(vector_field):
        raise TypeError(
            f"vector_field must be callable f(t, y, args), got {type(vector_field).__name__}"
        )
    for name, value in (("t_end", t_end), ("t0", t0), ("t_transient", t_transient)):
        if is_traced(value):
            raise ValueError(f"{name} must be a concrete number (it sets the number of intervals)")
    check_real("t0", t0, unit="s")
    check_real("t_end", t_end, lo=float(t0), lo_open=True, unit="s")
    span = float(t_end) - float(t0)
    check_real("t_transient", t_transient, lo=0.0, hi=span, hi_open=True, unit="s")
    averaging = span - float(t_transient)
    if renorm_interval is None:
        renorm_interval = span / 1000.0
    check_real("renorm_interval", renorm_interval, lo=0.0, hi=averaging, lo_open=True, unit="s")
    options = SolverOptions.from_keywords(options, solver=solver, rtol=rtol, atol=atol, dt=dt,
                                          max_steps=max_steps)
    if options.dt is not None:
        check_real("dt", options.dt, lo=0.0, hi=float(renorm_interval), lo_open=True, unit="s")
    if jump_times is not None and not callable(jump_times):
        raise TypeError(
            f"jump_times must be callable (t0, t1, args) -> times, e.g. jaxhump.KinkTimes, "
            f"got {type(jump_times).__name__}"
        )
    check_int("n_batches", n_batches, 2)
    y0 = jnp.asarray(y0)
    if not jnp.issubdtype(y0.dtype, jnp.floating):
        y0 = y0.astype(float)
    if y0.ndim != 1 or y0.shape[0] < 1:
        raise ValueError(f"y0 must be a 1-D state vector, got shape {y0.shape}")
    check_real("y0", y0)
    n = y0.shape[0]
    check_int("k", k, 1, n, " (the state size)")
    try:
        out = jax.eval_shape(vector_field, jnp.asarray(float(t0)), y0, args)
    except Exception as exc:  # a bad field or args: say so before any compilation
        raise ValueError(f"vector_field(t0, y0, args) could not be evaluated: {exc}") from exc
    if getattr(out, "shape", None) != y0.shape:
        raise ValueError(
            f"vector_field(t0, y0, args) must return the shape of y0 {y0.shape}, "
            f"got {getattr(out, 'shape', type(out).__name__)}"
        )

    edges = _edges(float(t0), float(t_transient), float(t_end), float(renorm_interval))
    n_transient = int(np.searchsorted(edges, float(t0) + float(t_transient) - 1e-12 * span))
    n_avg = len(edges) - 1 - n_transient
    if n_avg < n_batches:
        raise ValueError(
            f"the averaging time t_end - t0 - t_transient = {averaging:g} s holds {n_avg} "
            f"renormalisation intervals, fewer than n_batches = {n_batches}; shorten "
            f"renorm_interval or lower n_batches"
        )
    tau = float(np.max(np.diff(edges)))
    cfg = _Config(
        k=int(k), n_transient=n_transient,
        options=options.resolved(span=tau, max_humps=0), jump_times=jump_times,
        n_batches=int(n_batches),
    )
    res, ok, t_fail = _lyapunov_core(vector_field, y0, args, jnp.asarray(edges, dtype=float), cfg)
    if is_traced(y0, args, res.exponents):
        res = eqx.error_if(
            res, ~ok, "jaxhump.lyapunov_exponents: the solver failed or the state became non-finite"
        )
    elif not bool(ok):
        raise SolverError(
            f"the tangent integration failed on the interval starting at t = {float(t_fail):g} s "
            f"(step limit max_steps = {cfg.options.max_steps} per interval reached, step size "
            f"collapsed, or the state became non-finite); raise max_steps, shorten "
            f"renorm_interval or loosen rtol/atol"
        )
    return res


def lyapunov_exponents(vector_field: Callable, y0, args=None, **keywords) -> Float[Array, " k"]:
    """The first `k` Lyapunov exponents of `dy/dt = vector_field(t, y, args)` (Benettin).

    The state and `k` orthonormal tangent vectors are integrated together with diffrax
    over intervals of about `renorm_interval`; after each, the tangent vectors are
    re-orthonormalised (QR) and `log |R_ii|` is added up once `t_transient` has passed.
    Everything runs in one `lax.scan`, so it works under `jit` and `vmap` (over `y0`
    and the array leaves of `args`). For the running estimate and an error bar use
    `lyapunov_spectrum`.

    For a periodically forced system, the exponents are those of the state alone (time
    is not a state variable), so a stable periodic response has all exponents negative,
    a quasi-periodic one born of the dynamics a zero largest exponent, a chaotic one a
    positive largest exponent. An autonomous system (Lorenz) always has one zero
    exponent, along the flow.

    The keywords are those of `lyapunov_spectrum` (whose signature lists them with their
    defaults), less `n_batches`.

    Args:
        vector_field: `f(t, y, args) -> dy/dt`, diffrax's signature, traceable by JAX.
            For the half-vehicle, `jaxhump.vector_field` with `jaxhump.ModelArgs`.
        y0: initial state, shape (n,).
        args: the third argument of `vector_field` (any pytree).
        t_end: end time, s (concrete).
        t_transient: time discarded before averaging, s, in [0, t_end - t0). The tangent
            vectors are integrated and renormalised through it, so they start the
            average aligned with the leading directions.
        k: number of exponents, 1 <= k <= n.
        renorm_interval: length of a renormalisation interval, s; default
            `(t_end - t0) / 1000`. The transient and the averaging time are each cut
            into equal intervals no longer than this. Keep `(lambda_1 - lambda_k) * tau`
            below about 20 so the QR keeps the weak directions.
        t0: start time, s.
        options: `jaxhump.SolverOptions`: solver (default `Dopri8`, adaptive, or
            `jaxhump.RK4` with `dt`), tolerances (rtol 1e-8, atol 1e-10; the tangent
            vectors, of unit size at the start of each interval, are error-controlled
            too), fixed step `dt` (at most `renorm_interval`), `max_steps` per
            renormalisation interval (default about 20000 per simulated second).
            Its `smoothing` and `adjoint` do not apply (the vector field and its `args`
            are the caller's).
        jump_times: `(t0, t1, args) -> times`, s: where the field's slope jumps in an
            interval, told to the adaptive step controller (`+inf` entries are ignored);
            for the half-vehicle, `jaxhump.KinkTimes.for_model(args, renorm_interval)`
            (what `simulate` does); None (default) tells it nothing.
        solver, rtol, atol, dt, max_steps: shorthand for those fields of `options`.

    Returns:
        The exponents, 1/s, largest first, shape (k,).

    Raises:
        ValueError: bad input, before anything is compiled.
        SolverError: the integration failed (never a silent NaN).

    Example:
        >>> import jax.numpy as jnp, jaxhump
        >>> def lorenz(t, y, args):
        ...     return jnp.array([10 * (y[1] - y[0]), y[0] * (28 - y[2]) - y[1],
        ...                       y[0] * y[1] - 8 / 3 * y[2]])
        >>> lam = jaxhump.lyapunov_exponents(lorenz, jnp.ones(3), None, t_end=500.0,
        ...                                  t_transient=20.0, renorm_interval=0.5)
        >>> bool(abs(lam[0] - 0.906) < 0.05)
        True
    """
    if "n_batches" in keywords:
        raise TypeError("lyapunov_exponents takes no n_batches (see lyapunov_spectrum)")
    return lyapunov_spectrum(vector_field, y0, args, **keywords).exponents
