"""One trajectory of a vehicle model: `simulate`, the checked front of `jaxhump.solve`."""

from __future__ import annotations

from typing import Literal

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from ..core.interrupt import wait_for
from ..core.validation import KMH_TO_MS, SPEED_MAX_KMH, check_real, check_record_size, is_traced
from ..model.interface import AbstractVehicleModel
from ..road.abstract import AbstractRoad
from .solve import (
    TRACED_MAX_HUMPS,
    SimulationResult,
    SolverError,
    SolverOptions,
    default_max_steps,
    describe_failure,
    humps_bound,
    save_time_checks_left_out,
    solve,
)

__all__ = ["simulate", "SimulationResult", "SolverError", "initial_state", "check_model",
           "default_max_steps"]


def initial_state(vehicle: AbstractVehicleModel, x0) -> Float[Array, " n"]:
    """Resolve an initial condition: "equilibrium" (zero state), "seed" (eq. 14) or an array.

    Example:
        >>> import jaxhump
        >>> jaxhump.initial_state(jaxhump.Vehicle(), "equilibrium").shape
        (8,)
    """
    n = vehicle.n_states
    if isinstance(x0, str):
        if x0 == "equilibrium":
            return vehicle.rest_state()
        if x0 == "seed":
            return vehicle.seed_initial_state()
        raise ValueError(
            f"x0 = {x0!r} is not one of 'equilibrium', 'seed' or an array of shape ({n},)"
        )
    arr = jnp.asarray(x0, dtype=float)
    if arr.shape != (n,):
        raise ValueError(f"x0 must have shape ({n},), got shape {arr.shape}")
    check_real("x0", arr)
    return arr


def check_model(vehicle, road) -> None:
    """Refuse a vehicle that is not a vehicle model or a road that is not a road."""
    if not isinstance(vehicle, AbstractVehicleModel):
        raise TypeError(f"vehicle must be a vehicle model (jaxhump.Vehicle, jaxhump.QuarterCar, "
                        f"a jaxhump.AbstractVehicleModel), got {type(vehicle).__name__}")
    if not isinstance(road, AbstractRoad):
        raise TypeError(
            f"road must be a jaxhump.AbstractRoad (e.g. jaxhump.Street.seed()), got "
            f"{type(road).__name__}"
        )


def solver_options(options, *, solver=None, rtol=None, atol=None, dt=None, max_steps=None,
                   smoothing=None, adjoint=None, max_humps=None,
                   scan_loop: bool = False) -> SolverOptions:
    """`options` with the entry points' solver keywords applied (those not None).

    `simulate` and `comfort_vs_speed` save at given times, so the scan loop (which saves
    every step) is refused for them here, before anything is traced; `scan_speeds` has a
    fixed-step path of its own for it (`scan_loop=True`).
    """
    options = SolverOptions.from_keywords(
        options, solver=solver, rtol=rtol, atol=atol, dt=dt, max_steps=max_steps,
        smoothing=smoothing, adjoint=adjoint, max_humps=max_humps,
    )
    if options.loop != "diffrax" and not scan_loop:
        raise ValueError(
            f"loop = {options.loop!r} is accepted by jaxhump.solve with ts=None (the design "
            f"objectives) and by scan_speeds; simulate and comfort_vs_speed save at given "
            f"times: use loop = 'diffrax'"
        )
    return options


def raise_if_failed(result: SimulationResult, vehicle: AbstractVehicleModel, speed_kmh,
                    max_steps: int, traced: bool):
    """Raise `SolverError` (or, under a transform, an `eqx.error_if`) for a failed solve."""
    if traced:
        ys = eqx.error_if(
            result.ys, result.result != diffrax.RESULTS.successful,
            "jaxhump.simulate: the solver failed (step limit reached or step size collapsed)",
        )
        ys = eqx.error_if(ys, ~result.ok, "jaxhump.simulate: the state became non-finite or "
                                          "left any physical bound (diverged)")
        return eqx.tree_at(lambda r: r.ys, result, ys)
    if result.result != diffrax.RESULTS.successful:
        raise SolverError(describe_failure(result.result, float(speed_kmh), max_steps))
    if not bool(result.ok):
        raise SolverError(
            f"the state {_left_bound(result, vehicle)} at {float(speed_kmh):g} km/h (the "
            f"model diverged; try a smaller dt or adaptive steps)"
        )
    return result


def _left_bound(result: SimulationResult, vehicle: AbstractVehicleModel) -> str:
    """Which state entry left its physical bound first, in words."""
    ys = np.asarray(result.ys)
    bounds = np.asarray(vehicle.state_bounds)
    beyond = ~(np.abs(ys) <= bounds)  # NaN is beyond too
    if not beyond.any():
        return "gave a non-finite acceleration"
    i, j = np.argwhere(beyond)[0]
    value = "non-finite" if not np.isfinite(ys[i, j]) else f"{ys[i, j]:.3g}"
    return (f"left its physical bound: {vehicle.state_names[j]} = {value} at "
            f"t = {float(np.asarray(result.ts)[i]):.4g} s (|{vehicle.state_names[j]}| <= "
            f"{bounds[j]:g} in SI units)")


_simulate_core = eqx.filter_jit(solve)


def _save_length(n: int) -> int:
    """`n` rounded up to eight lengths per octave (at most 1/8 more): 2001 -> 2048."""
    if n <= 16:
        return n
    unit = 1 << (n.bit_length() - 4)
    return -(-n // unit) * unit


def simulate(
    vehicle: AbstractVehicleModel,
    road: AbstractRoad,
    speed_kmh,
    t_end: float,
    *,
    ts=None,
    x0: Literal["equilibrium", "seed"] | Array = "equilibrium",
    t0: float = 0.0,
    dt_save: float = 1e-3,
    options: SolverOptions | None = None,
    solver: diffrax.AbstractSolver | None = None,
    rtol: float | None = None,
    atol: float | None = None,
    dt: float | None = None,
    max_steps: int | None = None,
    smoothing: float | None = None,
    adjoint: diffrax.AbstractAdjoint | None = None,
    max_humps: int | None = None,
) -> SimulationResult:
    """Simulate a vehicle model driving over a road at constant speed.

    Args:
        vehicle: the vehicle model (`jaxhump.Vehicle`, `jaxhump.QuarterCar`, ...).
        road: the road, any `jaxhump.AbstractRoad` (e.g. `jaxhump.Street.seed()`).
        speed_kmh: forward speed, km/h, > 0.
        t_end: end time, s.
        ts: save times, s, shape (n,), increasing, within [t0, t_end]; default every
            `dt_save` seconds from `t0` to `t_end`.
        x0: initial state: "equilibrium" (static equilibrium, default), "seed" (eq. 14)
            or an array of shape (8,).
        t0: start time, s.
        dt_save: spacing of the default save times, s.
        options: `jaxhump.SolverOptions` (default: adaptive Dopri8, rtol 1e-8, atol 1e-10,
            exact model, the road's kink times told to the step-size controller).
        solver, rtol, atol, dt, max_steps, smoothing, adjoint, max_humps: shorthand for the
            fields of `options` of the same names (a keyword that is not None replaces
            the field). `max_humps` defaults from the speed and duration, or to 512 when
            the speed or the layout is traced.

    Returns:
        `SimulationResult`.

    Raises:
        ValueError: bad input (named field, value and accepted range).
        SolverError: the integration failed; no NaN is ever returned silently.

    Example:
        >>> import jaxhump
        >>> res = jaxhump.simulate(jaxhump.Vehicle(), jaxhump.Street.seed(), 54.0, 2.0)
        >>> res.ys.shape
        (2001, 8)
    """
    check_real("speed_kmh", speed_kmh, lo=0.0, lo_open=True, hi=SPEED_MAX_KMH, unit="km/h")
    if not is_traced(speed_kmh) and np.ndim(speed_kmh) != 0:
        raise ValueError(
            f"speed_kmh must be one speed (a scalar), got shape {np.shape(speed_kmh)}; "
            f"use jax.vmap over simulate for several speeds"
        )
    # t_end is named against t0 (the user's number is t_end; t0 mostly keeps its default).
    check_real("t0", t0, unit="s")
    check_real("t_end", t_end, lo=float(t0) if not is_traced(t0) else None, lo_open=True,
               unit="s", note=" (after t0)")
    check_real("dt_save", dt_save, lo=0.0, lo_open=True, unit="s")
    check_model(vehicle, road)
    if ts is None and not is_traced(t_end, t0):
        check_record_size("simulate", (float(t_end) - float(t0)) / float(dt_save) + 1,
                          vehicle.n_states + 2, "raise dt_save or shorten t_end")
    options = solver_options(options, solver=solver, rtol=rtol, atol=atol, dt=dt,
                             max_steps=max_steps, smoothing=smoothing, adjoint=adjoint,
                             max_humps=max_humps)
    y0 = initial_state(vehicle, x0)
    if ts is None:
        n = int(round((float(t_end) - float(t0)) / dt_save)) + 1
        ts = jnp.linspace(t0, t_end, max(n, 2))
    else:
        ts = jnp.asarray(ts, dtype=float)
        if ts.ndim != 1 or ts.shape[0] < 1:
            raise ValueError(f"ts must be a 1-D array of save times, got shape {ts.shape}")
        if not is_traced(ts):
            tsn = np.asarray(ts)
            hi = None if is_traced(t_end) else float(t_end)
            check_real("ts", tsn, lo=float(t0), hi=hi, unit="s")
            if np.any(np.diff(tsn) < 0):
                raise ValueError("ts must be non-decreasing")
    speed_ms = jnp.asarray(speed_kmh, dtype=float) * KMH_TO_MS
    traced = is_traced(vehicle, road, speed_kmh, ts, t0, y0)
    if is_traced(ts, t0):
        bound = TRACED_MAX_HUMPS
    else:
        bound = humps_bound(road, vehicle, speed_ms, float(t0), float(np.asarray(ts)[-1]))
    span = float(t_end) - float(t0) if not is_traced(t_end, t0) else 20.0
    options = options.resolved(span=span, max_humps=bound)
    if traced:
        res = _simulate_core(vehicle, road, speed_ms, y0, jnp.asarray(t0, dtype=float),
                             ts[-1], ts, options)
    else:
        # The save times' count is a shape of the compiled solve: padded to one of a few
        # lengths (with copies of the last time, saved from the final state), runs of
        # other durations and speeds reuse one compilation, and the padding is cut off.
        n_save = ts.shape[0]
        padded = jnp.concatenate([ts, jnp.full(_save_length(n_save) - n_save, ts[-1])])
        args = (vehicle, road, speed_ms, y0, jnp.asarray(t0, dtype=float), ts[-1], padded,
                options)
        # Ctrl-C at the command line is heard while the solve runs. The save times were
        # checked above, so diffrax's checks of them are left out of the program (they
        # would keep it out of the persistent compilation cache).
        with save_time_checks_left_out():
            res = wait_for(lambda: jax.block_until_ready(_simulate_core(*args)))
        res = eqx.tree_at(lambda r: (r.ts, r.ys, r.body_acc, r.pitch_acc), res,
                          (res.ts[:n_save], res.ys[:n_save], res.body_acc[:n_save],
                           res.pitch_acc[:n_save]))
    res = eqx.tree_at(lambda r: r.speed_kmh, res, jnp.asarray(speed_kmh, dtype=float))
    return raise_if_failed(res, vehicle, speed_kmh, options.max_steps, traced)
