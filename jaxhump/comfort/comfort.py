"""Ride comfort through a hump zone: a passage, seat acceleration, metrics against speed, bands.

A *passage* is the seed's Figs. 8-9 set-up made finite: the vehicle rests at its static
equilibrium on a flat road, the front wheel enters the zone at `t_on` (2 s in the seed),
the vehicle crosses `n_humps` humps and leaves onto a flat road, and the record goes on for
a settling time `t_settle`. Comfort metrics are taken over a window of that record:

- "passage": from the first wheel entering the zone to the last wheel leaving it;
- "passage+settle": the passage and the settling time after it;
- "record": the whole record, the flat approach included.

The seed's "vibration amplitude" (VA) and "vibration strength" (VS) are not defined in the
paper; jaxhump defines them (see `vibration_amplitude`, `vibration_strength`) as running
measures of the body's heave displacement and acceleration.
"""

from __future__ import annotations

import functools
import math
from typing import Literal

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from ..core.validation import (
    KMH_TO_MS,
    SPEED_MAX_KMH,
    check_int,
    check_real,
    check_record_size,
    check_speeds,
)
from ..model.vehicle import Vehicle
from ..numerics.batch import map_chunked, report_failures
from ..numerics.simulate import SimulationResult, check_model, simulate, solver_options
from ..numerics.solve import SolverOptions, solve
from ..road.abstract import AbstractRoad
from .metrics import METRICS as _ALL_METRICS
from .metrics import (
    SPEED_ATTRS,
    Record,
    check_metric,
    metric_attrs,
    seat_acc,
    settings_attrs,
    vibration_amplitude,
    vibration_strength,
)

__all__ = [
    "METRICS",
    "WINDOWS",
    "Band",
    "Passage",
    "comfort_vs_speed",
    "passage",
    "relative_threshold",
    "seat_acceleration",
    "vibration_amplitude",
    "vibration_bands",
    "vibration_strength",
]

#: The metrics `comfort_vs_speed` computes, from the registry (`jaxhump.comfort.metrics`):
#: name -> `Metric` (units, long_name, function).
METRICS = {name: _ALL_METRICS[name] for name in (
    "rms_body_acc", "rms_seat_acc", "wk_rms", "we_rms_pitch", "vdv", "mtvv", "crest_factor",
    "peak_body_acc", "max_vibration_amplitude", "max_vibration_strength",
)}

WINDOWS = ("passage", "passage+settle", "record")


def seat_acceleration(result: SimulationResult, x_seat=0.0) -> Float[Array, " n"]:
    """Vertical acceleration of a body point `x_seat` metres ahead of the centre of mass.

    The model's body point at distance `x` ahead of the CoM sits at `x_b - x sin(theta)`
    (the front suspension mount is `x_b - l_f sin(theta)`, see `_vector_field.py`), so its
    acceleration is `xddot_b - x (cos(theta) thetaddot - sin(theta) thetadot^2)`: heave plus
    pitch. Positive `theta` lowers the front.

    Args:
        result: a `SimulationResult` (`body_acc`, `pitch_acc` and `ys` are used).
        x_seat: distance of the seat ahead of the CoM, m (negative: behind it; `l_f` is the
            front axle, `-l_r` the rear one).

    Returns:
        Acceleration, m/s^2, shape (n,).

    Example:
        >>> import jaxhump
        >>> res = jaxhump.simulate(jaxhump.Vehicle(), jaxhump.Street.seed(), 54.0, 1.0)
        >>> jaxhump.seat_acceleration(res, 0.3).shape
        (1001,)
    """
    check_real("x_seat", x_seat, unit="m")
    if not result.has_pitch and float(x_seat) != 0.0:
        raise ValueError(f"x_seat = {float(x_seat):g} m is outside the accepted range [0, 0] m: "
                         f"the result's vehicle model has no pitch (its seat_range)")
    return seat_acc(result.body_acc, result.pitch_acc, result.ys, x_seat)


def _placed_road(road: AbstractRoad, t_on, n_humps, zone_length):
    """The road of a passage (`AbstractRoad.for_passage`), `t_on` checked first."""
    if t_on is not None:
        check_real("t_on", t_on, lo=0.0, unit="s")
    return road.for_passage(t_on, n_humps, zone_length)


def record_times(road, vehicle, speed_ms, t_settle, dt_save, what):
    """Save times from 0 through the last wheel's exit at `speed_ms` plus `t_settle`."""
    _, t_out = road.crossing_times(speed_ms, vehicle.wheelbase)
    if not np.isfinite(float(t_out)):
        raise ValueError(f"{what} needs a road that ends: the last wheel never leaves it")
    t_end = float(t_out) + float(t_settle)
    check_record_size(what, t_end / float(dt_save) + 1, vehicle.n_states + 2,
                      "raise dt_save, shorten the road or drive faster")
    steps = math.ceil(t_end / dt_save)
    return jnp.arange(steps + 1, dtype=float) * dt_save


class Passage(eqx.Module):
    """A run through a finite hump zone and the windows the comfort metrics use.

    Attributes:
        result: the `SimulationResult` of the whole record (from t = 0).
        t_enter: time the first wheel enters the zone, s.
        t_exit: time the last wheel leaves it, s.
        t_end: end of the record, `t_exit + t_settle`, s.
        dt: sample spacing of the record, s.
    """

    result: SimulationResult
    t_enter: Float[Array, ""]
    t_exit: Float[Array, ""]
    t_end: float = eqx.field(static=True)
    dt: float = eqx.field(static=True)

    def window(self, which: str = "passage") -> Float[Array, " n"]:
        """Mask (1 inside, 0 outside) of the record's samples in a window, shape (n,).

        Args:
            which: "passage", "passage+settle" or "record".
        """
        return window_mask(self.result.ts, self.t_enter, self.t_exit, which)


def window_mask(ts, t_enter, t_exit, which):
    if which not in WINDOWS:
        raise ValueError(f"window = {which!r} is not one of {list(WINDOWS)}")
    t_enter = jnp.asarray(t_enter)[..., None]
    t_exit = jnp.asarray(t_exit)[..., None]
    if which == "passage":
        inside = (ts >= t_enter) & (ts <= t_exit)
    elif which == "passage+settle":
        inside = ts >= t_enter
    else:
        inside = jnp.ones_like(ts * t_enter, dtype=bool)
    return inside.astype(float)


def passage(
    vehicle: Vehicle,
    road: AbstractRoad,
    speed_kmh,
    *,
    n_humps: int | None = None,
    zone_length: float | None = None,
    t_on: float | None = None,
    t_settle: float = 5.0,
    dt_save: float = 1e-3,
    options: SolverOptions | None = None,
    **simulate_kwargs,
) -> Passage:
    """Drive from rest through a finite hump zone and on over a flat road.

    Args:
        vehicle: the half-vehicle.
        road: the road: a periodic street such as `Street.seed` (its `t_on` and zone are
            replaced by the arguments) or any `jaxhump.AbstractRoad` that ends, driven as
            it is.
        speed_kmh: forward speed, km/h, > 0.
        n_humps: humps in the zone (each a hump and its gap); or
        zone_length: zone length, m, rounded up to whole hump periods. Neither: the road's
            own `n_humps`.
        t_on: time the front wheel enters the zone, s (default 2 s, as the seed, for a
            periodic street; for another road, its own).
        t_settle: record kept after the last wheel leaves the zone, s.
        dt_save: sample spacing, s (the metrics' `dt`).
        options: `jaxhump.SolverOptions`, as in `jaxhump.simulate`.
        **simulate_kwargs: passed to `jaxhump.simulate` (rtol, atol, dt, solver, smoothing...).

    Returns:
        A `Passage`: the result from rest at t = 0 to `t_exit + t_settle`, and its windows.

    Example:
        >>> import jaxhump
        >>> p = jaxhump.passage(jaxhump.Vehicle(), jaxhump.Street.seed(), 54.0, n_humps=10)
        >>> a = p.result.body_acc
        >>> float(jaxhump.rms(a, where=p.window("passage"))) > 0
        True
    """
    check_real("speed_kmh", speed_kmh, lo=0.0, lo_open=True, hi=SPEED_MAX_KMH, unit="km/h")
    check_real("t_settle", t_settle, lo=0.0, unit="s")
    check_real("dt_save", dt_save, lo=0.0, lo_open=True, unit="s")
    check_model(vehicle, road)
    road = _placed_road(road, t_on, n_humps, zone_length)
    v = float(speed_kmh) * KMH_TO_MS
    t_in, t_out = road.crossing_times(v, vehicle.wheelbase)
    ts = record_times(road, vehicle, v, t_settle, dt_save, "a passage")
    res = simulate(vehicle, road, speed_kmh, float(ts[-1]), ts=ts, options=options,
                   **simulate_kwargs)
    return Passage(result=res, t_enter=jnp.maximum(t_in, 0.0), t_exit=t_out,
                   t_end=float(ts[-1]), dt=float(dt_save))


#: Samples kept before the first wheel reaches the road's excitation in a speed's own
#: passage record, s. The vehicle rests there (zero state, zero acceleration), exactly as in a
#: record that starts at t = 0; one lead sample would do, the margin costs nothing.
PASSAGE_LEAD_S = 0.25
#: Samples kept after the last wheel leaves, s: the "passage" window ends there, and the
#: frequency-domain ISO weighting (not exactly causal: the response is cut at the Nyquist
#: frequency) then sees the same neighbouring samples as in a longer record.
PASSAGE_TAIL_S = 0.25


def passage_samples(road: AbstractRoad, vehicle: Vehicle, speeds_ms, dt_save: float):
    """Where each speed's own passage record starts and how long all of them are.

    The record of speed `i` holds the samples `(first[i] + k) dt_save`, `k = 0 .. n - 1`,
    of the full record from t = 0 (the same times, to the last bit): from `PASSAGE_LEAD_S`
    before the first wheel enters to at least `PASSAGE_TAIL_S` after the last wheel leaves.
    `n` is the slowest speed's need, so that every chunk of a scan has one shape.

    Args:
        road: a road that ends (finite `crossing_times`).
        vehicle: the half-vehicle (its wheelbase).
        speeds_ms: speeds, m/s, shape (m,).
        dt_save: sample spacing, s.

    Returns:
        `(first, n)`: first sample index per speed (int array, shape (m,)), samples per
        record (int).

    Example:
        >>> import jaxhump
        >>> from jaxhump.comfort.comfort import passage_samples
        >>> road = jaxhump.Street.seed(t_on=2.0, n_humps=3)
        >>> first, n = passage_samples(road, jaxhump.Vehicle(), [10.0, 20.0], 1e-3)
        >>> first.tolist(), n                       # from 1.75 s; the slower passage's length
        ([1750, 1750], 1051)
    """
    v = np.asarray(speeds_ms, dtype=float)
    t_in, t_out = (np.asarray(t, dtype=float) for t in road.crossing_times(v, vehicle.wheelbase))
    t_in, t_out = np.broadcast_to(t_in, v.shape), np.broadcast_to(t_out, v.shape)
    if not np.all(np.isfinite(t_out)):
        raise ValueError("comfort_vs_speed needs a road that ends: the last wheel never leaves it")
    first = np.maximum(np.floor((t_in - PASSAGE_LEAD_S) / dt_save), 0.0).astype(np.int64)
    last = np.ceil((t_out + PASSAGE_TAIL_S) / dt_save).astype(np.int64)
    return first, int(np.max(last - first)) + 1


@eqx.filter_jit
def _passage_chunk(vehicle, road, speeds_ms, first, n, options, x_seat, dt, names):
    # Each lane integrates its own passage only; its samples are those of the full record.
    def one(v, m0):
        ts = (m0 + jnp.arange(n, dtype=float)) * dt
        res = solve(vehicle, road, v, vehicle.rest_state(), ts[0], ts[-1], ts, options)
        t_in, t_out = road.crossing_times(v, vehicle.wheelbase)
        mask = window_mask(ts, jnp.maximum(t_in, 0.0), t_out, "passage")
        record = Record(res.ys, res.body_acc, res.pitch_acc, mask, dt, x_seat)
        return {k: METRICS[k].fn(record) for k in names}, res.ok

    return jax.vmap(one)(speeds_ms, first)


@eqx.filter_jit
def _comfort_chunk(vehicle, road, speeds_ms, ts, options, window, x_seat, dt, names):
    def one(v):
        res = solve(vehicle, road, v, vehicle.rest_state(), ts[0], ts[-1], ts, options)
        t_in, t_out = road.crossing_times(v, vehicle.wheelbase)
        mask = window_mask(ts, jnp.maximum(t_in, 0.0), t_out, window)
        record = Record(res.ys, res.body_acc, res.pitch_acc, mask, dt, x_seat)
        return {k: METRICS[k].fn(record) for k in names}, res.ok

    return jax.vmap(one)(speeds_ms)


def comfort_vs_speed(
    vehicle: Vehicle,
    road: AbstractRoad,
    speeds_kmh,
    *,
    metric: str = "wk_rms",
    window: Literal["passage", "passage+settle", "record"] = "passage",
    seat: float = 0.0,
    n_humps: int | None = None,
    zone_length: float | None = None,
    t_on: float | None = None,
    t_settle: float = 3.0,
    dt_save: float = 1e-3,
    options: SolverOptions | None = None,
    rtol: float | None = None,
    atol: float | None = None,
    dt: float | None = None,
    smoothing: float | None = None,
    max_steps: int | None = None,
    chunk: int = 16,
    record: Literal["own", "shared"] = "own",
    progress: bool = True,
):
    """Comfort metrics of a passage through a hump zone, at each speed of a scan.

    Every speed drives the same zone from rest, entering at `t_on`; the scan is one
    compiled, vmapped solve per chunk of speeds. Each metric is taken over `window` of each
    speed's own record, sampled every `dt_save` seconds from t = 0.

    What is integrated. For the "passage" window (`record="own"`, the default) each speed
    is integrated over its own passage only, from `PASSAGE_LEAD_S` (0.25 s) before the first
    wheel enters to at least `PASSAGE_TAIL_S` (0.25 s) after the last one leaves, at the
    samples of the full record (see `passage_samples`): before the entry the vehicle rests
    (zero state and acceleration, exactly), and every metric over the passage depends only
    on the samples around it, so the values are those of the full record to rounding and
    the ISO weighting's cut at the Nyquist frequency; an adaptive solve started later takes
    other steps, so they differ by the solver's tolerance (at rtol 1e-8, 1.5e-7 relative at
    most over a 200-speed street scan, `benchmarks/bench_street_comfort.py`;
    `tests/test_comfort.py` checks them against the shared record and a `passage`). The flat
    approach and the settling time are not integrated. The windows "passage+settle" and
    "record" (or `record="shared"`) integrate every speed over one shared record from
    t = 0 to the slowest speed's exit plus `t_settle`, which they are defined on.

    Args:
        vehicle: the half-vehicle.
        road: the road (a periodic street's `t_on` and zone replaced as in `passage`; any
            other `jaxhump.AbstractRoad` that ends, driven as it is).
        speeds_kmh: speeds, km/h, shape (m,), > 0, increasing.
        metric: the primary metric (one of `METRICS`), used by plots and bands; all are
            computed.
        window: "passage" (default), "passage+settle" or "record".
        seat: seat position ahead of the centre of mass, m (see `seat_acceleration`).
        n_humps, zone_length: the zone, as in `passage`.
        t_on: zone entry time, s (default 2 s for a periodic street).
        t_settle: record kept after the slowest speed leaves the zone, s.
        dt_save: sample spacing, s.
        options: `jaxhump.SolverOptions` (adaptive Dopri8 by default, fixed-step RK4 when
            `dt` is given), as in `jaxhump.simulate`.
        rtol, atol, dt, smoothing, max_steps: shorthand for those fields of `options`.
        chunk: speeds per compiled batch (the last batch is padded to this size).
        record: "own" (default): for the "passage" window, each speed integrated over its
            own passage only; "shared": every speed over the shared record from t = 0 (the
            reference; the other windows always use it).
        progress: show a tqdm progress bar over the chunks (on a terminal).

    Returns:
        An `xarray.Dataset` over dimension `speed` (km/h) with one variable per metric
        (CF `units` and `long_name` from the metric registry) and attrs `metric`,
        `window`, `seat_m`, `n_humps`, the road's `s1_m`, `s2_m`, `h_m`, `A_m`, `sigma`,
        and `t_on_s`, `t_end_s` (end of the shared record), `dt_save_s`, `record`.
        If interrupted (Ctrl-C), the speeds finished so far are returned, with attr
        `complete = 0`.

    Raises:
        ValueError: bad input, before anything is compiled.
        SolverError: the solver failed at some speeds (they are named).

    Example:
        >>> import jaxhump
        >>> ds = jaxhump.comfort_vs_speed(jaxhump.Vehicle(), jaxhump.Street.seed(),
        ...                               [40.0, 50.0], n_humps=5, progress=False)
        >>> ds["wk_rms"].shape
        (2,)
    """
    import xarray as xr

    speeds = check_speeds("speeds_kmh", speeds_kmh)
    check_metric(metric, METRICS)
    if window not in WINDOWS:
        raise ValueError(f"window = {window!r} is not one of {list(WINDOWS)}")
    check_real("seat", seat, unit="m")
    check_real("t_settle", t_settle, lo=0.0, unit="s")
    check_real("dt_save", dt_save, lo=0.0, lo_open=True, unit="s")
    options = solver_options(options, rtol=rtol, atol=atol, dt=dt, smoothing=smoothing,
                             max_steps=max_steps)
    check_int("chunk", chunk, 1)
    if record not in ("own", "shared"):
        raise ValueError(f"record = {record!r} is not one of 'own', 'shared'")
    check_model(vehicle, road)
    vehicle.check_seat(seat)
    road = _placed_road(road, t_on, n_humps, zone_length)

    v_ms = speeds * KMH_TO_MS
    ts = record_times(road, vehicle, float(v_ms.min()), t_settle, dt_save, "comfort_vs_speed")
    t_end = float(ts[-1])
    names = tuple(METRICS)
    own = window == "passage" and record == "own"
    if own:
        first, n = passage_samples(road, vehicle, v_ms, float(dt_save))
        span = n * float(dt_save)
        fn = functools.partial(_passage_chunk, vehicle, road, n=n, x_seat=float(seat),
                               dt=float(dt_save), names=names)
        inputs = [v_ms, first]
    else:
        span = t_end
        fn = functools.partial(_comfort_chunk, vehicle, road, ts=ts, window=window,
                               x_seat=float(seat), dt=float(dt_save), names=names)
        inputs = [v_ms]
    options = options.resolved(
        span=span, max_humps=road.humps_bound(float(v_ms.max()), vehicle.wheelbase, 0.0, span),
        vehicle=vehicle,
    )
    out = map_chunked(
        functools.partial(fn, options=options), inputs, chunk_size=chunk, progress=progress,
        desc="comfort vs speed", unit="speed", name="comfort_vs_speed",
    )
    values, ok = out.outputs if out.n_done else ({k: np.zeros(0) for k in names}, [])
    done = out.n_done
    report_failures(speeds[:done], ok,
                    what="the solver failed (step limit, step collapse or non-finite state)",
                    hint="raise max_steps or change rtol/dt")
    data_vars = {k: ("speed", values[k], metric_attrs(k)) for k in names}
    return xr.Dataset(
        data_vars,
        coords={"speed": ("speed", speeds[:done], SPEED_ATTRS)},
        attrs={
            "metric": metric, "window": window, "seat_m": float(seat),
            **road.passage_attrs(), **settings_attrs(vehicle, road), **options.attrs(),
            "t_on_s": float(getattr(road, "t_on", np.nan)),
            "t_end_s": t_end, "dt_save_s": float(dt_save), "complete": int(out.complete),
            "record": "own passage" if own else "shared from t = 0",
        },
    )


class Band(tuple):
    """A speed band `(low, high)` in km/h; `open_low`/`open_high` mark a band that runs
    past the end of the scanned grid (its true edge is beyond it)."""

    def __new__(cls, low: float, high: float, open_low: bool = False, open_high: bool = False):
        self = super().__new__(cls, (float(low), float(high)))
        self.open_low = bool(open_low)
        self.open_high = bool(open_high)
        return self

    @property
    def low(self) -> float:
        return self[0]

    @property
    def high(self) -> float:
        return self[1]

    def __repr__(self) -> str:
        lo = f"<={self[0]:.2f}" if self.open_low else f"{self[0]:.2f}"
        hi = f">={self[1]:.2f}" if self.open_high else f"{self[1]:.2f}"
        return f"Band({lo}, {hi})"

    def describe(self) -> str:
        """Text like `50.6 < v, v < 62.0 km/h`; an open end reads `v <= 10.0 (grid start)`
        or `v >= 90.0 (grid end)` (the band goes on past the scanned grid)."""
        lo = f"v <= {self[0]:.1f} (grid start)" if self.open_low else f"{self[0]:.1f} < v"
        hi = f"v >= {self[1]:.1f} (grid end)" if self.open_high else f"v < {self[1]:.1f}"
        return f"{lo}, {hi} km/h"


def vibration_bands(speeds_kmh, values, threshold) -> list[Band]:
    """Contiguous speed bands where `values > threshold`, with interpolated edges.

    An edge between two grid speeds is placed where the straight line between their
    values crosses the threshold. A band that reaches the first or last grid speed is
    reported open there (`Band.open_low` / `open_high`), its edge being that grid speed.

    Args:
        speeds_kmh: grid speeds, km/h, shape (m,), strictly increasing, m >= 2.
        values: the metric at those speeds, shape (m,).
        threshold: the level that counts as bad vibration (the metric's unit).

    Returns:
        List of `Band`s (tuples `(low, high)`, km/h), in increasing speed.

    Example:
        >>> import jaxhump
        >>> jaxhump.vibration_bands([1, 2, 3, 4], [0, 2, 2, 0], 1.0)
        [Band(1.50, 3.50)]
    """
    s = check_speeds("speeds_kmh", speeds_kmh, min_size=2)
    y = np.asarray(values, dtype=float).reshape(-1)
    if y.shape != s.shape:
        raise ValueError(f"values has shape {y.shape}, speeds_kmh has shape {s.shape}")
    check_real("values", y)
    check_real("threshold", threshold)
    thr = float(threshold)
    above = y > thr

    def crossing(i):  # between grid points i and i + 1, whose values straddle thr
        return s[i] + (thr - y[i]) / (y[i + 1] - y[i]) * (s[i + 1] - s[i])

    bands = []
    i = 0
    while i < s.size:
        if not above[i]:
            i += 1
            continue
        j = i
        while j + 1 < s.size and above[j + 1]:
            j += 1
        lo = s[0] if i == 0 else crossing(i - 1)
        hi = s[-1] if j == s.size - 1 else crossing(j)
        bands.append(Band(lo, hi, open_low=i == 0, open_high=j == s.size - 1))
        i = j + 1
    return bands


def relative_threshold(values, factor: float = 1.5) -> float:
    """A threshold `factor` times the median of a scan's values.

    Args:
        values: the metric over a speed scan, shape (m,).
        factor: multiple of the median, > 0.

    Returns:
        The threshold, in the metric's unit.

    Example:
        >>> import jaxhump
        >>> jaxhump.relative_threshold([1.0, 2.0, 3.0], 1.5)
        3.0
    """
    y = np.asarray(values, dtype=float).reshape(-1)
    if y.size == 0:
        raise ValueError("values is empty")
    check_real("values", y)
    check_real("factor", factor, lo=0.0, lo_open=True)
    return float(factor * np.median(y))
