"""Speed scans: one compiled, vmapped integration over many speeds (seed Figs. 3-4).

Protocol. Every speed starts from `x0` at `t = 0`. Its Poincare (stroboscopic) times are the
multiples of its own hump period locked to the road, `t_k = t_on + k T` with `T = s / v`, and
the scan keeps those in `[t_transient, t_end]`: the first is the smallest `t_k >= t_transient`
(and `>= 0`), and point `j` is at `t_first + j T`. Faster speeds have more hump periods in the
window; arrays must have one length, so `point` is as long as the largest count and the speeds
with fewer points are padded with NaN; `n_valid (speed)` says how many are real. `n_points`
caps the count (the first `n_points` times of the window).

Numerics. The integration is cut into segments of at most one hump period, each one
`jaxhump.solve` call inside a `lax.scan`: the step-size controller is then told only
the few trapezoid corners inside the segment (diffrax checks every listed corner at every
step, so a 20 s run with all its corners listed costs thousands of comparisons per step),
memory does not grow with the run's length, and the body acceleration is sampled
`samples_per_period` times per period on the way (for its RMS) without keeping a trajectory.
Speeds are integrated `chunk_size` at a time with one compiled function (the last chunk is
padded), so a scan of 10^5 speeds needs memory for its Poincare points only:
`n_speed * n_point * 8 * 8` bytes.

Fixed steps. With `SolverOptions(loop="scan", dt=...)` the speeds are integrated instead in
fixed Runge-Kutta steps laid on every corner of both wheels
(`jaxhump.numerics.scan_fixed`), with the same protocol and outputs.

Compilation. The compiled program depends on the numbers of transient segments and recorded
periods only through their buckets (`_bucket`: the next power of two), so scans of nearby
lengths share one program: the periods past a scan's own counts are skipped by a `lax.cond`
on a predicate common to the chunk, and the segments and save times are those of the exact
counts (the answers do not depend on the bucket; the padded Poincare points are cut off on
the host). The transient segments save as often as a recorded period (all at their end), so
diffrax's solve is traced once for both. The program holds no host callback, so JAX's
persistent compilation cache (`jaxhump.core.cache`) stores it and a new process loads it instead
of compiling: diffrax checks `SaveAt(ts=...)` with `equinox.error_if`, which becomes a host
callback whenever the save times are traced, and the scan's save times hold those checks by
construction (increasing, the last one the segment's end), so they are left out of this one
program while it is traced (`jaxhump.numerics.solve.save_time_checks_left_out`). A solver
failure is still reported: it comes from diffrax's result code (`throw=False`), not from
those checks.
"""

from __future__ import annotations

import dataclasses
import json
import warnings
from pathlib import Path
from typing import Literal

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ..comfort.metrics import SPEED_ATTRS, metric_attrs, settings_attrs
from ..core.validation import (
    KMH_TO_MS,
    check_int,
    check_real,
    check_record_size,
    check_speeds,
    on_host,
)
from ..model.interface import AbstractVehicleModel
from ..model.vector_field import ModelArgs, vector_field
from ..numerics.batch import map_chunked, report_failures
from ..numerics.scan_fixed import (
    FixedProtocol,
    device_mesh,
    phase_grid,
    scan_chunk_fixed,
    start_periods,
)
from ..numerics.simulate import check_model, initial_state, solver_options
from ..numerics.solve import (
    KinkTimes,
    SolverOptions,
    next_power_of_two,
    save_time_checks_left_out,
    solve,
)
from ..numerics.traces import stored_jit
from ..road.abstract import AbstractRoad
from ..road.seed import SeedRoadFields
from ..road.spec import road_from_dict
from ..road.street import Street

__all__ = ["load_scan", "save_scan", "scan_params", "scan_speeds"]

#: Speeds of a chunk by default (`scan_speeds`), per local device on the fixed-step path.
_CHUNK = 64


class _Protocol(eqx.Module):
    """Static shape of a scan: the same for every chunk, so it compiles once.

    The counts are buckets (`_bucket`); a scan's own counts are arguments of the program.
    """

    n_transient: int  # bucket of the transient segments per speed (each <= one hump period)
    n_record: int  # bucket of the recorded hump periods per speed (Poincare points - 1)
    samples_per_period: int
    options: SolverOptions


def _bucket(n: int) -> int:
    """The static size that `n` periods are padded to: 0, else the next power of two.

    Compiling a `lax.scan` costs the same whatever its length, and the padded periods are
    skipped at run time, so coarse buckets cost nothing but a few rows of padded output.
    """
    return next_power_of_two(n)


def _one_speed(vehicle, road, speed_ms, y0, m_first, n_valid, n_transient, n_record,
               proto: _Protocol):
    """Integrate one speed; returns Poincare points, sums of squares, status and steps.

    `n_transient` and `n_record` are the scan's own counts (traced, common to the chunk);
    `proto` holds their buckets, and the periods past the counts are skipped.
    """
    period = road.hump_period(speed_ms)
    origin = road.phase_origin
    t_first = origin + m_first * period
    ok0 = jnp.asarray(True)
    steps0 = jnp.asarray(0, dtype=jnp.int64)

    def advance(y, ok, t0, ts):
        res = solve(vehicle, road, speed_ms, y, t0, ts[-1], ts, proto.options)
        # After a failure, carry on from the last good state (finite, cheap to step) and
        # remember the failure; the speed is reported, never returned as if it were fine.
        ys = jnp.where(res.ok, res.ys, y[None, :])
        return ys, res.body_acc, ok & res.ok, res.num_steps

    y, ok, steps = y0, ok0, steps0
    if proto.n_transient > 0:
        # A reciprocal multiply, which is what XLA makes of a division by a constant:
        # the segment ends do not depend on whether the count is traced or static.
        seg = t_first * (1.0 / n_transient)

        def transient(carry, j):
            def run(carry):
                y, ok, steps = carry
                t1 = jnp.where(j == n_transient - 1, t_first, (j + 1) * seg)
                # Saved as often as a recorded period (all at t1): the same shapes, so
                # diffrax's solve is traced once for both loops (half the tracing and a
                # smaller program); save times do not move the steps.
                ts = jnp.full(proto.samples_per_period, t1)
                ys, _, ok, num = advance(y, ok, j * seg, ts)
                return ys[-1], ok, steps + num

            # The predicate is the same for every speed of the chunk, so under `vmap` this
            # stays a conditional and a padded segment costs nothing.
            return jax.lax.cond(j < n_transient, run, lambda carry: carry, carry), None

        (y, ok, steps), _ = jax.lax.scan(
            transient, (y, ok, steps), jnp.arange(proto.n_transient, dtype=float)
        )
    y_first = y
    n_sub = proto.samples_per_period
    frac = jnp.arange(1, n_sub + 1, dtype=float) / n_sub

    def record(carry, k):
        def run(carry):
            y, ok, steps, sumsq, sumsq_y = carry
            t0 = origin + (m_first + k) * period
            ts = (t0 + frac * period).at[-1].set(origin + (m_first + k + 1.0) * period)
            ys, acc, ok, num = advance(y, ok, t0, ts)
            valid = k + 1.0 < n_valid
            sumsq = sumsq + jnp.where(valid, jnp.sum(acc**2), 0.0)
            sumsq_y = sumsq_y + jnp.where(valid, jnp.sum(ys**2, axis=0), 0.0)
            return (ys[-1], ok, steps + num, sumsq, sumsq_y), ys[-1]

        return jax.lax.cond(k < n_record, run, lambda carry: (carry, carry[0]), carry)

    init = (y, ok, steps, jnp.asarray(0.0), jnp.zeros_like(y))
    (y, ok, steps, sumsq, sumsq_y), points = jax.lax.scan(
        record, init, jnp.arange(proto.n_record, dtype=float)
    )
    points = jnp.concatenate([y_first[None, :], points], axis=0)
    return points, sumsq, sumsq_y, ok, steps


@stored_jit
def _scan_chunk(vehicle, road, speeds_ms, y0s, m_first, n_valid, n_transient, n_record,
                proto: _Protocol):
    with save_time_checks_left_out():
        return jax.vmap(_one_speed, in_axes=(None, None, 0, 0, 0, 0, None, None, None))(
            vehicle, road, speeds_ms, y0s, m_first, n_valid, n_transient, n_record, proto
        )


def _vehicle_models() -> dict:
    out, todo = {}, [AbstractVehicleModel]
    while todo:
        for sub in todo.pop().__subclasses__():
            out[sub.__name__] = sub
            todo.append(sub)
    return out


def scan_params(ds) -> tuple[AbstractVehicleModel, AbstractRoad]:
    """The vehicle and road a scan dataset was computed with (from its attributes).

    The vehicle model by its class name (`vehicle_model`) and fields, the road from its
    description (`road_spec`); a scan stored before roads were described so is rebuilt from
    the seed road's fields (`road_h`, `road_s1`, ...).

    Raises:
        ValueError: a vehicle model jaxhump does not have, or a road it cannot rebuild.

    Example:
        >>> ds = jaxhump.scan_speeds(jaxhump.QuarterCar(), jaxhump.Street.seed(), [40.0],
        ...                          t_end=0.3, dt=2e-3)
        >>> vehicle, road = jaxhump.scan_params(ds)
        >>> type(vehicle).__name__, road.seed_layout()["s1"]
        ('QuarterCar', 0.5)
    """
    from ..model import quarter_car  # noqa: F401  (every model of jaxhump, known by name)

    model = ds.attrs.get("vehicle_model", "Vehicle")
    cls = _vehicle_models().get(model)
    if cls is None:
        raise ValueError(f"scan_params: this scan was of a {model}, not a vehicle model of "
                         f"jaxhump")
    veh = {f.name: ds.attrs[f"vehicle_{f.name}"] for f in dataclasses.fields(cls)}
    if "road_spec" in ds.attrs:
        return cls(**veh), road_from_dict(json.loads(ds.attrs["road_spec"]))
    road_type = ds.attrs.get("road_type", "HumpRoad")
    if road_type != "HumpRoad":
        raise ValueError(f"scan_params: this scan of a {road_type} does not describe its "
                         f"road (no road_spec attribute)")
    rd = {}
    for f in dataclasses.fields(SeedRoadFields):
        value = ds.attrs[f"road_{f.name}"]
        if f.name == "n_humps" and isinstance(value, str):
            value = None
        if f.name == "corner_width":
            value = float(value)
        rd[f.name] = value
    return cls(**veh), Street.seed(**rd)


def _resolve_x0(vehicle, x0, n_speed):
    n = vehicle.n_states
    if isinstance(x0, str):
        return np.broadcast_to(np.asarray(initial_state(vehicle, x0)), (n_speed, n)), x0
    arr = np.asarray(x0, dtype=float)
    if arr.shape == (n,):
        initial_state(vehicle, arr)
        return np.broadcast_to(arr, (n_speed, n)), "array"
    if arr.shape == (n_speed, n):
        check_real("x0", arr)
        return arr, "array"
    raise ValueError(
        f"x0 must be 'equilibrium', 'seed', an array of shape ({n},) or one state per speed "
        f"(shape ({n_speed}, {n})); got shape {arr.shape}"
    )


def _check_scan_input(vehicle, road, speeds_kmh, t_end, t_transient, n_points,
                      samples_per_period, chunk_size, on_failure):
    """The checked speeds (km/h), and NumPy copies of the vehicle and road for the set-up
    (`on_host`: the same bits, no small eager programs on a new process's first call)."""
    check_model(vehicle, road)
    if not road.is_periodic:
        raise TypeError(
            f"scan_speeds needs a periodic road (Poincare points at multiples of its hump "
            f"period); this {type(road).__name__} does not repeat (Street.periodic and "
            f"Street.seed build streets that do)"
        )
    speeds = check_speeds("speeds_kmh", speeds_kmh)
    check_real("t_end", t_end, lo=0.0, lo_open=True, unit="s")
    check_real("t_transient", t_transient, lo=0.0, hi=float(t_end), hi_open=True, unit="s")
    check_int("samples_per_period", samples_per_period, 1)
    if chunk_size is not None:
        check_int("chunk_size", chunk_size, 1)
    if n_points is not None:
        check_int("n_points", n_points, 2)
    if on_failure not in ("raise", "nan"):
        raise ValueError(f"on_failure = {on_failure!r} is not one of 'raise', 'nan'")
    # One road is one hump period and origin (a street's layout arrays have dimensions).
    road_leaves = road.scalar_leaves()
    host_road = on_host(road)
    if any(np.ndim(leaf) for leaf in jax.tree.leaves(vehicle) + road_leaves) \
            or np.ndim(host_road.hump_period(1.0)) or np.ndim(host_road.phase_origin):
        raise ValueError("scan_speeds takes one vehicle and one road (scalar fields)")
    return speeds, on_host(vehicle), host_road


def _strobe_protocol(road, v_ms, t_transient, t_end, n_points):
    """Per speed: first Poincare index, its time, the period and the number of points."""
    period = np.asarray(road.hump_period(v_ms), dtype=float)
    origin = float(road.phase_origin)
    # t_transient >= 0 (checked), so the first point is also at or after t = 0.
    m_first = np.ceil((float(t_transient) - origin) / period - 1e-9)
    t_first = origin + m_first * period
    counts = np.floor((float(t_end) - t_first) / period + 1e-9).astype(int) + 1
    if n_points is not None:
        counts = np.minimum(counts, int(n_points))
    return m_first, t_first, period, counts


def scan_speeds(
    vehicle: AbstractVehicleModel,
    road: AbstractRoad,
    speeds_kmh,
    *,
    t_end: float,
    t_transient: float = 0.0,
    x0="equilibrium",
    n_points: int | None = None,
    samples_per_period: int = 32,
    chunk_size: int | None = None,
    options: SolverOptions | None = None,
    solver: diffrax.AbstractSolver | None = None,
    rtol: float | None = None,
    atol: float | None = None,
    dt: float | None = None,
    max_steps: int | None = None,
    smoothing: float | None = None,
    on_failure: Literal["raise", "nan"] = "raise",
    classify: bool = True,
    lyapunov: bool = False,
    lyapunov_options: dict | None = None,
    progress: bool = True,
):
    """Poincare points and RMS body acceleration of the half-vehicle over many speeds.

    See the module docstring for the protocol (Poincare times `t_on + k T` in
    `[t_transient, t_end]`, NaN padding past `n_valid`).

    Args:
        vehicle: the half-vehicle.
        road: a periodic road (`road.is_periodic`, e.g. `jaxhump.HumpRoad`); others are
            refused. Streets of standard humps need the periodic form, `Street.periodic`.
        speeds_kmh: forward speeds, km/h, shape (n_speed,), > 0, strictly increasing.
        t_end: end of the simulated time, s.
        t_transient: time discarded as transient before the first Poincare point, s,
            in [0, t_end).
        x0: initial state at t = 0: "equilibrium", "seed" (eq. 14), an array (8,) or one
            state per speed (n_speed, 8).
        n_points: at most this many Poincare points per speed (default: all in the window).
        samples_per_period: body-acceleration samples per hump period for the RMS (uniform
            over whole periods, so harmonics below half this count are exact).
        chunk_size: speeds integrated together by one vmapped call. None (default): 64,
            and on the fixed-step path 64 per local device (`device_mesh`; on the seed
            protocol with two CPU devices, 0.88-0.94x the time of 64 split in two).
        options: `jaxhump.SolverOptions` (default Dopri8, rtol 1e-8, atol 1e-10, told the
            trapezoid's corners). Its `max_steps` is the limit per segment (one hump
            period), by default from the segment's length; its default adjoint here is
            `diffrax.ForwardMode` (no gradients through a scan; a plain loop is faster).
            `SolverOptions(loop="scan", dt=...)` integrates in fixed steps laid on every
            corner of both wheels instead (RK4 unless `solver` names another explicit
            Runge-Kutta method; `dt` the largest step, s, at the slowest speed; see
            `jaxhump.numerics.scan_fixed`): several times faster for the same error on the seed's
            road, but with no error control (check by halving `dt`).
        solver, rtol, atol, dt, max_steps, smoothing: shorthand for those fields of
            `options` (a keyword that is not None replaces the field).
        on_failure: "raise" (default): `SolverError` naming the failed speeds; "nan": mark
            them NaN, set `failed`, and warn.
        classify: add `motion` and `period` from `jaxhump.classify_scan`.
        lyapunov: add the Lyapunov exponent(s) `lyapunov (speed, exponent)` and their
            standard errors `lyapunov_stderr` from `jaxhump.lyapunov_spectrum`, run on from
            each speed's last Poincare point with the scan's `smoothing` (the
            classification then uses them).
        lyapunov_options: `n_periods` (length of the Lyapunov run in hump periods, default
            200, renormalised once a period) and keyword arguments of
            `jaxhump.lyapunov_spectrum` (`k`, `rtol`, ...); checked before the scan runs.
        progress: show a progress bar over chunks (on a terminal).

    Returns:
        `xarray.Dataset` with coordinates `speed` (km/h), `point`, `state`; variables
        `poincare (speed, point, state)`, `t_first (speed)` (s), `hump_period (speed)` (s),
        `n_valid (speed)`, `rms_body_acc (speed)` (m/s^2, over the recorded periods),
        `rms_state (speed, state)` (RMS of each state over the recorded periods),
        `num_steps (speed)`, `failed (speed)`, `x0 (speed, state)`, with `classify`
        `motion (speed)` and `period (speed)` (on the last `min(n_valid)` points of each
        speed; "failed" where the solver failed), with `lyapunov` `lyapunov` and
        `lyapunov_stderr (speed, exponent)`; every variable and coordinate has CF
        `units` and `long_name` attributes; the dataset's attributes give the vehicle, the
        road and the protocol.

    Raises:
        ValueError: bad input, before anything is compiled.
        TypeError: a road that does not repeat.
        SolverError: an integration failed (with `on_failure="raise"`).

    Example:
        >>> import numpy as np, jaxhump
        >>> ds = jaxhump.scan_speeds(jaxhump.Vehicle(), jaxhump.Street.seed(), [50.0, 60.0],
        ...                          t_end=0.5, progress=False)
        >>> ds.poincare.sel(state="x_b").shape
        (2, 9)
    """
    import xarray as xr

    speeds, host_vehicle, host_road = _check_scan_input(
        vehicle, road, speeds_kmh, t_end, t_transient, n_points, samples_per_period,
        chunk_size, on_failure)
    options = solver_options(options, solver=solver, rtol=rtol, atol=atol, dt=dt,
                             max_steps=max_steps, smoothing=smoothing, scan_loop=True)
    if lyapunov:
        _check_lyapunov_options(lyapunov_options or {})
    # The set-up reads the host copies; the chunks take the vehicle and road as given.
    # The protocol, per speed, in whole hump periods locked to the road.
    v_ms = speeds * KMH_TO_MS
    m_first, t_first, period, counts = _strobe_protocol(host_road, v_ms, t_transient, t_end,
                                                        n_points)
    # Every speed keeps as many Poincare points as the longest record (padded).
    check_record_size("scan_speeds", float(np.max(counts)) * speeds.size,
                      host_vehicle.n_states,
                      "shorten t_end, raise t_transient, give n_points or fewer speeds")
    x0s, x0_kind = _resolve_x0(host_vehicle, x0, speeds.size)
    if np.any(counts < 2):
        bad = speeds[counts < 2]
        raise ValueError(
            f"the window [t_transient, t_end] = [{float(t_transient):g}, {float(t_end):g}] s "
            f"holds fewer than 2 hump periods at {bad[:5].tolist()} km/h; lengthen t_end"
        )
    n_record = int(np.max(counts)) - 1
    seg = float(np.max(period))
    wheelbase = float(host_vehicle.wheelbase)
    options = options.resolved(
        span=seg, adjoint=diffrax.ForwardMode(), vehicle=vehicle,
        max_humps=host_road.humps_bound(float(np.max(v_ms)), wheelbase, 0.0,
                                        seg + wheelbase / float(np.min(v_ms))),
    )
    extra_attrs = {}
    if options.loop == "scan":
        phases, is_sample = phase_grid(host_road, wheelbase, seg, float(options.dt),
                                       int(samples_per_period))
        k_start = start_periods(host_road, period, m_first)
        n_periods = int(np.max(m_first + counts - 1 - k_start))
        steady = host_road.steady_periods(wheelbase)
        fixed = FixedProtocol(n_periods=_bucket(n_periods), n_record=_bucket(n_record),
                              options=options, steady=steady is not None)
        extra_attrs["steps_per_period"] = int(phases.size - 1)
        steady = np.asarray(steady if steady is not None else (0.0, -1.0), dtype=float)

        mesh = device_mesh()
        multiple = 1 if mesh is None else mesh.size

        def chunk(*a):
            points, *rest = scan_chunk_fixed(vehicle, road, *a, phases, is_sample, steady,
                                             fixed, mesh)
            return (np.asarray(points)[:, :n_record + 1], *rest)

        columns = [v_ms, x0s, m_first, counts.astype(float), k_start]
        what = "the state became non-finite or left any physical bound (fixed steps)"
        hint = "use a smaller dt, adaptive steps (dt=None) or pass on_failure='nan'"
    else:
        n_transient = int(np.max(np.ceil(t_first / period - 1e-9))) \
            if np.any(t_first > 0) else 0
        proto = _Protocol(n_transient=_bucket(n_transient), n_record=_bucket(n_record),
                          samples_per_period=int(samples_per_period), options=options)
        # The counts are traced arguments (one value for the whole scan): nearby t_end and
        # t_transient share the program compiled for their buckets.
        n_tr, n_rec = jnp.asarray(float(n_transient)), jnp.asarray(float(n_record))

        def chunk(*a):
            points, *rest = _scan_chunk(vehicle, road, *a, n_tr, n_rec, proto)
            return (np.asarray(points)[:, :n_record + 1], *rest)  # the bucket's padding off

        columns = [v_ms, x0s, m_first, counts.astype(float)]
        multiple = 1
        what = (f"the solver failed (step limit {options.max_steps} per hump period reached, "
                f"step size collapsed or state non-finite)")
        hint = "raise max_steps, loosen rtol/atol or pass on_failure='nan'"

    if chunk_size is None:
        chunk_size = _CHUNK * multiple  # 64 per device on the fixed-step path
    out = map_chunked(chunk, columns, chunk_size=chunk_size, progress=progress, desc="scan",
                      unit="speed", name="scan_speeds", multiple=multiple)
    points, sumsq, sumsq_y, ok, steps = out.outputs
    n_done = out.n_done
    speeds, counts, x0s = speeds[:n_done], counts[:n_done], x0s[:n_done]
    t_first, period = t_first[:n_done], period[:n_done]

    failed = report_failures(speeds, ok, on_failure=on_failure, what=what, hint=hint)
    points[failed] = np.nan
    # Padding past each speed's window is NaN by design (see n_valid).
    points[np.arange(n_record + 1)[None, :] >= counts[:, None]] = np.nan
    n_samples = (counts - 1) * samples_per_period
    rms = np.sqrt(sumsq / n_samples)
    rms[failed] = np.nan
    rms_state = np.sqrt(sumsq_y / n_samples[:, None])
    rms_state[failed] = np.nan

    ds = xr.Dataset(
        {
            "poincare": (("speed", "point", "state"), points, {
                "long_name": "state at multiples of the hump period",
                "units": "SI (m, m/s, rad, rad/s)"}),
            "t_first": ("speed", t_first, {"long_name": "time of the first Poincare point",
                                           "units": "s"}),
            "hump_period": ("speed", period, {"long_name": "hump period T = s / v",
                                              "units": "s"}),
            "n_valid": ("speed", counts.astype(np.int64),
                        {"long_name": "number of Poincare points in the window", "units": "1"}),
            "rms_body_acc": ("speed", rms, metric_attrs("rms_body_acc",
                                                         "over the recorded periods")),
            "rms_state": (("speed", "state"), rms_state, {
                "long_name": "RMS of each state over the recorded periods (about the "
                             "static equilibrium)", "units": "SI (m, m/s, rad, rad/s)"}),
            "num_steps": ("speed", steps, {"long_name": "accepted solver steps", "units": "1"}),
            "failed": ("speed", failed.astype(np.int8),
                       {"long_name": "solver failed (1)", "units": "1"}),
            "x0": (("speed", "state"), np.array(x0s), {"long_name": "initial state at t = 0",
                                                       "units": "SI (m, m/s, rad, rad/s)"}),
        },
        coords={
            "speed": ("speed", speeds, SPEED_ATTRS),
            "point": ("point", np.arange(n_record + 1),
                      {"long_name": "index of the Poincare point", "units": "1"}),
            "state": ("state", np.array(vehicle.state_names, dtype=object),
                      {"long_name": "state variable (the vehicle model's state_names)",
                       "units": "1"}),
        },
        attrs={
            **settings_attrs(vehicle, road),
            "t_end": float(t_end), "t_transient": float(t_transient), "x0": x0_kind,
            **options.attrs(),
            **extra_attrs,
            "samples_per_period": int(samples_per_period),
            "protocol": "Poincare points at t_on + k*T in [t_transient, t_end], from x0 at t=0",
            "complete": int(out.complete),
        },
    )
    if lyapunov and out.complete:  # an interrupted scan stops here
        ds = _add_lyapunov(ds, vehicle, road, lyapunov_options or {}, progress)
    if classify:
        ds = _add_classification(ds)
    return ds


def _settled_points(ds) -> np.ndarray:
    """The last `min(n_valid)` Poincare points of every speed, realigned (no padding)."""
    p = ds.poincare.values
    counts = ds.n_valid.values
    m = int(np.min(counts))
    out = np.empty((p.shape[0], m, p.shape[2]))
    for i, c in enumerate(counts):
        out[i] = p[i, c - m:c]
    return out


def _add_classification(ds):
    from .classify import classify_scan

    settled = _settled_points(ds)
    if settled.shape[1] < 8:
        warnings.warn(
            f"only {settled.shape[1]} Poincare points at some speed (8 needed): the motion is "
            f"not classified; lengthen t_end - t_transient", stacklevel=3,
        )
        return ds
    lyap = ds.lyapunov.values if "lyapunov" in ds else None
    err = ds.lyapunov_stderr.values if "lyapunov" in ds else None
    ok = ds.failed.values == 0
    labels = np.full(ds.speed.size, "failed", dtype=object)
    periods = np.zeros(ds.speed.size, dtype=np.int64)
    if np.any(ok):
        # Tolerances relative to the size of each state over the whole orbit (from the
        # samples between the Poincare times), not over the Poincare points alone: a
        # velocity can be near zero at the strobe phase while the orbit swings widely.
        scale = np.sqrt(np.mean(ds.rms_state.values[ok] ** 2, axis=0))
        lab, per = classify_scan(settled[ok], None if lyap is None else lyap[ok],
                                 lyapunov_error=None if err is None else err[ok], scale=scale)
        labels[ok], periods[ok] = lab, per
    ds["motion"] = ("speed", labels.astype(str).astype(object),
                    {"long_name": "class of motion (jaxhump.classify_scan, on the last "
                                  "min(n_valid) Poincare points)", "units": "1"})
    ds["period"] = ("speed", periods,
                    {"long_name": "period in hump periods (periodic motion; else 0)",
                     "units": "1"})
    return ds


# Set by the scan for each speed, so not accepted in `lyapunov_options`.
_LYAPUNOV_FIXED = ("vector_field", "y0", "args", "t0", "t_end", "renorm_interval",
                   "jump_times")


def _check_lyapunov_options(options: dict) -> None:
    """Refuse bad `lyapunov_options` before the scan is integrated, not after."""
    import inspect

    from .lyapunov import lyapunov_spectrum

    accepted = ["n_periods"] + [
        name for name in inspect.signature(lyapunov_spectrum).parameters
        if name not in _LYAPUNOV_FIXED
    ]
    unknown = sorted(set(options) - set(accepted))
    if unknown:
        raise ValueError(f"unknown key(s) {unknown} in lyapunov_options; accepted: {accepted}")
    check_int("lyapunov_options n_periods", options.get("n_periods", 200), 20)


def _add_lyapunov(ds, vehicle, road, options, progress):
    """Exponents from each speed's last Poincare point on, over whole hump periods."""
    from ..core.progress import tqdm

    opts = dict(options)
    n_periods = int(opts.pop("n_periods", 200))
    smoothing = float(ds.attrs["smoothing"])
    n, k = ds.speed.size, int(opts.get("k", 1))
    values, errors = np.full((n, k), np.nan), np.full((n, k), np.nan)
    bar, i = tqdm(range(n), desc="lyapunov", unit="speed", disable=not progress), 0
    try:
        for i in bar:
            if not ds.failed.values[i]:
                values[i], errors[i] = _lyapunov_at(ds, i, vehicle, road, opts, n_periods,
                                                    smoothing)
    except KeyboardInterrupt:  # keep the scan and the exponents finished (NaN after)
        warnings.warn(f"scan_speeds interrupted: Lyapunov exponents at {i} of {n} speeds "
                      f"(the rest NaN; attribute complete = 0)", stacklevel=3)
        ds.attrs["complete"] = 0
    finally:
        bar.close()
    ds["lyapunov"] = (("speed", "exponent"), values, {
        "units": "1/s", "long_name": f"Lyapunov exponents over {n_periods} hump periods "
                                      f"after the last Poincare point"})
    ds["lyapunov_stderr"] = (("speed", "exponent"), errors, {
        "units": "1/s", "long_name": "standard error of the Lyapunov exponents (batch means)"})
    return ds


def _lyapunov_at(ds, i, vehicle, road, opts, n_periods, smoothing):
    """The exponents and their standard errors at the scan's `i`-th speed."""
    from ..core.interrupt import wait_for
    from .lyapunov import lyapunov_spectrum

    last = int(ds.n_valid.values[i]) - 1
    period = float(ds.hump_period.values[i])
    t0 = float(ds.t_first.values[i]) + last * period
    args = ModelArgs(vehicle=vehicle, road=road,
                     speed=jnp.asarray(float(ds.speed.values[i]) * KMH_TO_MS),
                     smoothing=smoothing)
    # One interval per hump period and the same count at every speed: one compilation.
    res = wait_for(lambda: jax.block_until_ready(lyapunov_spectrum(
        vector_field, jnp.asarray(ds.poincare.values[i, last]), args, t0=t0,
        t_end=t0 + n_periods * period, renorm_interval=period,
        jump_times=KinkTimes.for_model(args, period), **opts)))
    return np.asarray(res.exponents), np.asarray(res.stderr)


def save_scan(ds, path) -> Path:
    """Write a scan dataset to netCDF (h5netcdf engine). Returns the path.

    Example:
        >>> jaxhump.save_scan(ds, "scan.nc")  # doctest: +SKIP
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    ds.to_netcdf(path, engine="h5netcdf")
    return path


def load_scan(path):
    """Read a scan dataset written by `save_scan` (fully into memory).

    Raises:
        FileNotFoundError: the file does not exist.

    Example:
        >>> ds = jaxhump.load_scan("scan.nc")  # doctest: +SKIP
    """
    import xarray as xr

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"scan file {str(path)!r} does not exist")
    return xr.load_dataset(path, engine="h5netcdf")
