"""The metric registry: one name, unit, description and function per ride quantity.

Comfort scans (`comfort_vs_speed`), sweeps and the design objective read their metrics
from `METRICS`, so a quantity has one name everywhere (`rms_body_acc`, `wk_rms`, ...) and
its unit and description travel into the datasets as CF `units` and `long_name`
attributes. Speed, the coordinate of every scan, is `speed` in km/h (`SPEED_ATTRS`).

A metric's function takes a `Record` (the signals of one run and the window the metric is
taken over) and returns a value (traceable; batched records give batched values). The
record computes what several metrics share (the seat acceleration, its Wk-weighted form)
once per trace.
"""

from __future__ import annotations

import dataclasses
import functools
import json
from collections.abc import Callable
from typing import NamedTuple

import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from .. import __version__
from ..core.validation import check_real
from ..road.spec import road_to_dict
from .iso2631 import crest_factor, iso2631_weighting, mtvv, rms, running_rms, vdv

__all__ = [
    "METRICS",
    "SPEED_ATTRS",
    "Metric",
    "Record",
    "metric_attrs",
    "vibration_amplitude",
    "vibration_strength",
]

#: CF attributes of the speed coordinate of every scan and sweep.
SPEED_ATTRS = {"units": "km/h", "long_name": "forward speed"}

#: VA window: the longest free period of the body (heave, about 0.63 Hz, 1.6 s) fits in it.
VA_WINDOW_S = 2.0
#: VS integration time: the ISO 2631-1 running r.m.s. time constant.
VS_TAU_S = 1.0


def seat_acc(body_acc, pitch_acc, ys, x_seat):
    """Vertical acceleration `x_seat` m ahead of the centre of mass (heave plus pitch)."""
    theta, thetadot = ys[..., 2], ys[..., 3]
    return body_acc - x_seat * (jnp.cos(theta) * pitch_acc - jnp.sin(theta) * thetadot**2)


def vibration_amplitude(x_b, dt: float, window: float = VA_WINDOW_S) -> Float[Array, "... n"]:
    """The seed's "vibration amplitude" VA, as jaxhump defines it.

    `VA(t) = (max - min) / 2` of the body heave `x_b` over the last `window` seconds: the
    amplitude of the body's oscillation, read as it develops. The 2 s default holds a whole
    period of the slowest body mode (heave, about 0.63 Hz), so a steady oscillation reads
    its amplitude; before the record the body is at rest (x_b = 0).

    Args:
        x_b: body heave, m, shape (..., n), sampled every `dt` s.
        dt: sample spacing, s.
        window: sliding window length, s.

    Returns:
        VA, m, shape (..., n).

    Example:
        >>> import jax.numpy as jnp, jaxhump
        >>> t = jnp.arange(0.0, 5.0, 1e-3)
        >>> round(float(jaxhump.vibration_amplitude(0.01 * jnp.sin(2 * jnp.pi * t), 1e-3)[-1]), 4)
        0.01
    """
    check_real("dt", dt, lo=0.0, lo_open=True, unit="s")
    check_real("window", window, lo=0.0, lo_open=True, unit="s")
    x = jnp.asarray(x_b, dtype=float)
    m = max(round(window / dt), 1)
    pads = [(0, 0)] * (x.ndim - 1) + [(m - 1, 0)]
    # Padding with zeros (not -inf) is the body at rest before the record.
    xp = jnp.pad(x, pads)
    return 0.5 * (_sliding(jnp.maximum, xp, m) - _sliding(jnp.minimum, xp, m))


def _sliding(op, xp, m):
    """`op` (max or min) over windows of `m` samples of `xp` (padded with m - 1 in front).

    By doubling: windows of 1, 2, 4, ... samples, then two overlapping windows of the largest
    power of two make one of `m`; exact, log2(m) passes instead of m (a 2 s window at 1 ms
    is 2000 samples).
    """
    w, k = xp, 1
    while 2 * k <= m:
        w = op(w[..., k:], w[..., :-k])
        k *= 2
    # w[j] covers xp[j .. j + k - 1]; the window ending at xp[m - 1 + i] starts at xp[i].
    n = xp.shape[-1] - m + 1
    return op(w[..., :n], w[..., m - k: m - k + n])


def vibration_strength(body_acc, dt: float, tau: float = VS_TAU_S) -> Float[Array, "... n"]:
    """The seed's "vibration strength" VS, as jaxhump defines it.

    `VS(t)` is the running r.m.s. of the body vertical acceleration over the last `tau`
    seconds (ISO 2631-1 eq. 2 with linear integration, unweighted, tau = 1 s): the energy
    of the vibration, read as it develops.

    Args:
        body_acc: body vertical acceleration, m/s^2, shape (..., n), sampled every `dt` s.
        dt: sample spacing, s.
        tau: integration time, s.

    Returns:
        VS, m/s^2, shape (..., n).

    Example:
        >>> import jax.numpy as jnp, jaxhump
        >>> float(jaxhump.vibration_strength(jnp.ones(3000), 1e-3)[-1])
        1.0
    """
    return running_rms(body_acc, dt, tau)


class Record:
    """The signals of one run that metrics read, and the window they are taken over.

    Args:
        ys: states, shape (..., n, 8).
        body_acc: body vertical acceleration, m/s^2, (..., n).
        pitch_acc: body pitch acceleration, rad/s^2, (..., n).
        window: weights of the samples in the metric's window (1 inside, 0 outside), (n,)
            or (..., n).
        dt: sample spacing, s (a Python float).
        x_seat: seat position ahead of the centre of mass, m.

    Example:
        >>> import jax.numpy as jnp, jaxhump
        >>> from jaxhump.comfort.metrics import METRICS, Record
        >>> rec = Record(jnp.zeros((4, 8)), jnp.array([1.0, -1.0, 1.0, -1.0]), jnp.zeros(4),
        ...              jnp.ones(4), 1e-3)
        >>> float(METRICS["rms_body_acc"].fn(rec))
        1.0
    """

    def __init__(self, ys, body_acc, pitch_acc, window, dt: float, x_seat=0.0):
        self.ys, self.body_acc, self.pitch_acc = ys, body_acc, pitch_acc
        self.window, self.dt, self.x_seat = window, float(dt), x_seat

    @functools.cached_property
    def inside(self):
        return self.window > 0.0

    @functools.cached_property
    def seat(self):
        return seat_acc(self.body_acc, self.pitch_acc, self.ys, self.x_seat)

    @functools.cached_property
    def seat_wk(self):
        return iso2631_weighting(self.seat, self.dt, "Wk")

    def largest(self, signal):
        """The largest value of a non-negative signal inside the window."""
        return jnp.max(jnp.where(self.inside, signal, 0.0), axis=-1)


class Metric(NamedTuple):
    """One ride quantity: its CF unit, description, function of a `Record` and name."""

    units: str
    long_name: str
    fn: Callable[[Record], Array]
    name: str


def _registry(*metrics: tuple) -> dict[str, Metric]:
    # Written (name, units, long_name, fn), in the order a reader looks them up.
    return {name: Metric(units, long_name, fn, name) for name, units, long_name, fn in metrics}


#: Every metric, by name.
METRICS: dict[str, Metric] = _registry(
    ("rms_body_acc", "m/s^2",
           "r.m.s. body (centre of mass) vertical acceleration, unweighted",
           lambda r: rms(r.body_acc, where=r.window)),
    ("rms_seat_acc", "m/s^2", "r.m.s. vertical acceleration at the seat, unweighted",
           lambda r: rms(r.seat, where=r.window)),
    ("wk_rms", "m/s^2",
           "ISO 2631-1 Wk-weighted r.m.s. vertical acceleration at the seat",
           lambda r: rms(r.seat_wk, where=r.window)),
    ("we_rms_pitch", "rad/s^2", "ISO 2631-1 We-weighted r.m.s. pitch acceleration",
           lambda r: rms(iso2631_weighting(r.pitch_acc, r.dt, "We"), where=r.window)),
    ("vdv", "m/s^1.75", "Wk-weighted vibration dose value at the seat",
           lambda r: vdv(r.seat_wk, r.dt, weighting=None, where=r.window)),
    ("mtvv", "m/s^2", "Wk-weighted maximum transient vibration value (1 s) at the seat",
           lambda r: mtvv(r.seat_wk, r.dt, weighting=None, where=r.window)),
    ("crest_factor", "1", "Wk-weighted crest factor at the seat",
           lambda r: crest_factor(r.seat_wk, r.dt, weighting=None, where=r.window)),
    ("peak_body_acc", "m/s^2", "largest |body vertical acceleration|",
           lambda r: r.largest(jnp.abs(r.body_acc))),
    ("max_vibration_amplitude", "m", "largest VA (running half peak-to-peak of x_b)",
           lambda r: r.largest(vibration_amplitude(r.ys[..., 0], r.dt))),
    ("max_vibration_strength", "m/s^2",
           "largest VS (running 1 s r.m.s. of body acceleration)",
           lambda r: r.largest(vibration_strength(r.body_acc, r.dt))),
    ("p2p_disp", "m", "peak-to-peak body heave displacement x_b",
           lambda r: (jnp.max(jnp.where(r.inside, r.ys[..., 0], -jnp.inf), axis=-1)
                      - jnp.min(jnp.where(r.inside, r.ys[..., 0], jnp.inf), axis=-1))),
)


def check_metric(name: str, accepted=None, field: str = "metric") -> Metric:
    """The registered metric `name`, or a `ValueError` listing the accepted names."""
    accepted = list(METRICS) if accepted is None else list(accepted)
    if name not in accepted:
        raise ValueError(f"{field} = {name!r} is not one of {accepted}")
    return METRICS[name]


def metric_attrs(name: str, where: str = "") -> dict:
    """CF attributes (`units`, `long_name`) of metric `name`; `where` is appended to the
    description (e.g. "over the recorded periods")."""
    m = METRICS[name]
    return {"units": m.units, "long_name": f"{m.long_name}, {where}" if where else m.long_name}


def _attr_value(value):
    """A field as a netCDF attribute: a number, an array of numbers or a string."""
    if value is None:
        return "none"
    if isinstance(value, str):
        return value
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):  # a nested module (a street's humps): its repr
        return repr(value)
    return float(arr) if arr.ndim == 0 else arr


def settings_attrs(vehicle, road) -> dict:
    """The settings a result was computed with, as dataset attributes.

    The vehicle model's class (`vehicle_model`) and every field (`vehicle_<name>`), every
    field of the road (`road_<name>`, with `road_type`), and the jaxhump version, so that a
    stored result says what produced it
    (`jaxhump.scan_params` rebuilds the vehicle and road of a scan from them).
    """
    attrs = {"vehicle_model": type(vehicle).__name__}
    attrs.update({f"vehicle_{f.name}": _attr_value(getattr(vehicle, f.name))
                  for f in dataclasses.fields(vehicle)})
    attrs["road_type"] = type(road).__name__
    for f in dataclasses.fields(road):
        value = _attr_value(getattr(road, f.name))
        # As JSON text: netCDF reads a one-element array back as a scalar.
        attrs[f"road_{f.name}"] = json.dumps(value.tolist()) if isinstance(value, np.ndarray) \
            else value
    for name, value in road.layout_parameters().items():
        attrs[f"road_{name}"] = _attr_value(value)
    # The whole road, parts included, as JSON: what `scan_params` rebuilds it from.
    try:
        attrs["road_spec"] = json.dumps(road_to_dict(road), sort_keys=True)
    except (TypeError, ValueError):  # a road of the user's own, with fields JSON cannot hold
        pass
    attrs["jaxhump_version"] = __version__
    return attrs
