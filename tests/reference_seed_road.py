"""The seed's road as its own class, the form it had before it was a `Street`: the
reference that `Street.seed` must reproduce bit for bit (tests/test_seed_street.py).

The consecutive speed-control hump excitation (seed eqs. 1-5, any duty ratio).

The road is described in space: a wheel at road position `p` (metres from the start
of the hump zone) sees the height `z(p) = trap(p) + A sin(2 pi sigma p / s)` inside the
zone and a flat road (`z = 0`) outside it. With `p = v (t - t_on)` this is exactly the
seed's time signal, eqs. 1-4, with `T = s / v`, `T1 = delta T`, `ta = T1 / 4` and
`tb = T1 - T1 / 4`: each hump rises over `s1 / 4`, stays at `h` over `s1 / 2` and falls over
`s1 / 4`, followed by a gap `s2`.

The zone is `n_humps` periods long (each period a hump and its gap), or endless.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Literal

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from jaxhump.core.trig import computed_once, sincos
from jaxhump.core.validation import check_int, check_real, is_traced, to_real, to_static_real
from jaxhump.road.abstract import AbstractRoad, hump_count_bound

__all__ = ["ReferenceHumpRoad"]

# The one converter of every real field (see `_validation.to_real`).
_f = to_real


def _n_humps(x):
    return None if x is None else to_real(x)


# Accepted range of each real field of `HumpRoad`: (lower bound, bound excluded, unit).
_ROAD_RANGES = {
    "h": (0.0, False, "m"),
    "s1": (0.0, True, "m"),
    "s2": (0.0, True, "m"),
    "A": (0.0, False, "m"),
    "sigma": (0.0, True, ""),
    "t_on": (None, False, "s"),
}

#: Zone entry time of a hump road's passage when none is given, s (the seed's 2 s).
T_ON_DEFAULT = 2.0

# Said when a field is an array: one constructor call is one road.
_BATCH_HINT = "; a batch of roads is stacked from single ones, see help(jaxhump.HumpRoad)"


def _ramp(x, w: float):
    """max(x, 0), or with w > 0 its convolution with a parabolic bump of width w (area 1).

    The smoothed ramp is 0 for x <= -w/2, x for x >= w/2 and the quartic
    `w (tau**3 - tau**4 / 2)`, `tau = x / w + 1/2`, between: C2 in x, so the road
    height is C2 and its slope C1. Returns (ramp, d ramp / dx).
    """
    if w == 0.0:
        return jnp.maximum(x, 0.0), jnp.where(x > 0.0, 1.0, 0.0)
    tau = jnp.clip(x / w + 0.5, 0.0, 1.0)
    inner = w * (tau**3 - 0.5 * tau**4)
    value = jnp.where(x >= 0.5 * w, x, inner)
    slope = 3.0 * tau**2 - 2.0 * tau**3
    return value, slope


def _step(x, w: float):
    """Heaviside step (1 for x >= 0), or a C2 smootherstep over width w. Returns (H, dH/dx).

    C2 (not merely C1) because the step multiplies the roughness sine, which is not zero
    at the zone's edges: a C1 step would leave the road height only C1 and its slope
    kinked, where the rounded trapezoid is C2.
    """
    if w == 0.0:
        return jnp.where(x >= 0.0, 1.0, 0.0), jnp.zeros_like(x)
    tau = jnp.clip(x / w + 0.5, 0.0, 1.0)
    return tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2), 30.0 * (tau * (1.0 - tau)) ** 2 / w


class ReferenceHumpRoad(AbstractRoad):
    """A series of trapezoidal speed-control humps with a roughness sine (seed eqs. 1-5).

    Attributes:
        h: hump height, m.
        s1: hump width (length along the road), m.
        s2: gap between two humps, m.
        A: amplitude of the roughness sine, m.
        sigma: ratio of the sine's frequency to the hump frequency, `f2 = sigma f1`
            (integer values keep the forcing periodic with the hump period).
        t_on: time at which the front wheel enters the zone, s.
        n_humps: number of humps in the zone; None for an endless zone.
        corner_width: width over which the trapezoid's corners (and the start and end of
            the zone) are rounded, m. 0 (default) is the seed's exact trapezoid; a small
            positive width makes the excitation C2 in time and smooth in `s1`, `s2`, which
            gradients with respect to the layout need.
        rear_wheel: "lag" (default, physical): the rear wheel meets each hump
            `(l_f + l_r) / v` after the front one. "seed": the seed's eq. 5 as printed,
            `x_rd(t) = x_fd(t + dt)`, in which the rear wheel leads.

    Validation: the constructor describes one road, every real field one number (`h`, `A`
    >= 0; `s1`, `s2`, `sigma` > 0; `t_on` finite; `n_humps` a whole number >= 1 or None;
    `0 <= corner_width <= min(s1/4, s2)`). Anything else (a string, None, a bool, a complex
    number, NaN, an infinity, an array with dimensions) is refused with a `ValueError` naming
    the field. Batches of roads are stacked from single ones, as for `Vehicle`.

    Example:
        >>> import jaxhump
        >>> road = jaxhump.HumpRoad.from_width_duty(1.0, 0.45, h=0.02)
        >>> round(float(road.s1), 3), round(float(road.s2), 3)
        (0.45, 0.55)
    """

    h: Float[Array, ""] = eqx.field(default=0.02, converter=_f)
    s1: Float[Array, ""] = eqx.field(default=0.5, converter=_f)
    s2: Float[Array, ""] = eqx.field(default=0.5, converter=_f)
    A: Float[Array, ""] = eqx.field(default=0.0015, converter=_f)
    sigma: Float[Array, ""] = eqx.field(default=10.0, converter=_f)
    t_on: Float[Array, ""] = eqx.field(default=0.0, converter=_f)
    n_humps: Float[Array, ""] | None = eqx.field(default=None, converter=_n_humps)
    corner_width: float = eqx.field(default=0.0, static=True, converter=to_static_real)
    rear_wheel: Literal["lag", "seed"] = eqx.field(default="lag", static=True)

    def __check_init__(self):
        for name, (lo, lo_open, unit) in _ROAD_RANGES.items():
            check_real(f"HumpRoad.{name}", getattr(self, name), lo=lo, lo_open=lo_open,
                       unit=unit, scalar=True, array_hint=_BATCH_HINT)
        if self.n_humps is not None:
            check_real("HumpRoad.n_humps", self.n_humps, lo=1.0, scalar=True,
                       integer_valued=True, note=", or None for an endless zone",
                       array_hint=_BATCH_HINT)
        if is_traced(self.corner_width):
            raise ValueError("HumpRoad.corner_width is a static option: give a Python float, "
                             "not a traced value")
        check_real("HumpRoad.corner_width", self.corner_width, lo=0.0, unit="m", scalar=True)
        if self.corner_width > 0.0 and not is_traced(self.s1, self.s2):
            limit = min(float(self.s1) / 4.0, float(self.s2))
            if self.corner_width > limit:
                raise ValueError(
                    f"HumpRoad.corner_width = {self.corner_width:g} m is outside the accepted "
                    f"range [0, min(s1/4, s2)] = [0, {limit:g}] m"
                )
        if not isinstance(self.rear_wheel, str) or self.rear_wheel not in ("lag", "seed"):
            raise ValueError(
                f"HumpRoad.rear_wheel = {self.rear_wheel!r} is not one of 'lag', 'seed'"
            )

    @classmethod
    def from_width_duty(cls, width, duty, **kwargs) -> "ReferenceHumpRoad":
        """A road from the period width `s = s1 + s2` (m) and duty ratio `delta = s1 / s`.

        Args:
            width: hump period `s`, m, > 0.
            duty: duty ratio `delta`, in (0, 1).
            **kwargs: the other `HumpRoad` fields.
        """
        check_real("width", width, lo=0.0, lo_open=True, unit="m", scalar=True)
        check_real("duty", duty, lo=0.0, hi=1.0, lo_open=True, hi_open=True, scalar=True)
        width = jnp.asarray(width, dtype=float)
        duty = jnp.asarray(duty, dtype=float)
        return cls(s1=duty * width, s2=(1.0 - duty) * width, **kwargs)

    @property
    def width(self) -> Float[Array, "..."]:
        """Hump period length `s = s1 + s2`, m."""
        return self.s1 + self.s2

    @property
    def duty(self) -> Float[Array, "..."]:
        """Duty ratio `delta = s1 / s` (dimensionless)."""
        return self.s1 / self.width

    def hump_period(self, speed):
        """Time between two humps `T = s / v`, s. `speed` in m/s."""
        return self.width / speed

    def zone_length(self):
        """Length of the hump zone `n_humps * s`, m (inf when endless)."""
        if self.n_humps is None:
            return jnp.inf
        return self.n_humps * self.width

    def height(self, p):
        """Road height and slope at road position `p` (m from the zone's start).

        Args:
            p: position, m, any shape.

        Returns:
            `(z, dz/dp)`: height in m and slope (dimensionless), shapes of `p`.
        """
        w = self.corner_width
        s = self.width
        # Periods are cut in the middle of the gaps, so that every corner of a hump,
        # and its rounding, lies inside one window.
        k = jnp.floor((p + 0.5 * self.s2) / s)
        u = p - k * s
        a = 0.25 * self.s1
        r0, d0 = _ramp(u, w)
        r1, d1 = _ramp(u - a, w)
        r2, d2 = _ramp(u - (self.s1 - a), w)
        r3, d3 = _ramp(u - self.s1, w)
        in_zone = k >= 0.0
        if self.n_humps is not None:
            in_zone = in_zone & (k < self.n_humps)
        trap = jnp.where(in_zone, self.h / a * (r0 - r1 - r2 + r3), 0.0)
        dtrap = jnp.where(in_zone, self.h / a * (d0 - d1 - d2 + d3), 0.0)

        phase = 2.0 * jnp.pi * self.sigma / s
        env, denv = _step(p, w)
        if self.n_humps is not None:
            e_end, de_end = _step(p - self.zone_length(), w)
            env, denv = env * (1.0 - e_end), denv * (1.0 - e_end) - env * de_end
        sin_p, cos_p = computed_once(sincos(phase * p))  # vectorised, stored once
        sine = self.A * sin_p
        dsine = self.A * phase * cos_p
        return trap + env * sine, dtrap + env * dsine + denv * sine

    def wheel_positions(self, t, speed, wheelbase):
        """Road positions of the front and rear wheels at time `t` (s), m.

        Args:
            t: time, s.
            speed: forward speed, m/s.
            wheelbase: `l_f + l_r`, m.
        """
        p_front = speed * (t - self.t_on)
        shift = wheelbase if self.rear_wheel == "lag" else -wheelbase
        return p_front, p_front - shift

    def wheel_inputs(self, t, speed, wheelbase):
        """Road displacement under each wheel and its exact time derivative.

        Args:
            t: time, s.
            speed: forward speed, m/s.
            wheelbase: `l_f + l_r`, m.

        Returns:
            `(x_fd, xdot_fd, x_rd, xdot_rd)` in m and m/s (eq. 5).
        """
        p_f, p_r = self.wheel_positions(t, speed, wheelbase)
        z_f, dz_f = self.height(p_f)
        z_r, dz_r = self.height(p_r)
        return z_f, speed * dz_f, z_r, speed * dz_r

    @property
    def has_kinks(self) -> bool:
        """True for the exact trapezoid (`corner_width == 0`); rounded corners have none."""
        return self.corner_width == 0.0

    def humps_bound(self, speed, wheelbase, t0, t1) -> int:
        """Humps one wheel list must hold over `[t0, t1]` (s), a power of two.

        Args:
            speed: the largest speed, m/s (concrete; arrays give their maximum).
            wheelbase: the largest wheelbase, m.
            t0, t1: the span, s.
        """
        return hump_count_bound(
            float(np.max(np.asarray(speed))), float(t0), float(t1),
            float(np.min(np.asarray(self.width))), float(np.max(np.asarray(wheelbase))),
        )

    @property
    def is_periodic(self) -> bool:
        """True: the input repeats every hump period (inside the zone)."""
        return True

    def steady_periods(self, wheelbase: float) -> tuple[float, float] | None:
        """Periods with both wheels inside the zone, a period clear of its edges and their
        rounding; None when `sigma` is not a whole number (the roughness sine does not
        repeat with the humps) or no period is that far inside."""
        if not float(self.sigma).is_integer():
            return None
        margin = math.ceil((abs(float(wheelbase)) + self.corner_width) / float(self.width)) + 1
        k_hi = math.inf if self.n_humps is None else float(self.n_humps) - margin - 1.0
        return (float(margin), k_hi) if k_hi >= margin else None

    @property
    def phase_origin(self):
        """`t_on`, s: the front wheel meets the start of the first hump."""
        return self.t_on

    def zone_humps(self, n_humps=None, zone_length=None) -> float:
        """The humps of a passage's zone: `n_humps`, or enough whole periods (hump plus gap)
        to cover `zone_length` (m), or the road's own `n_humps`.

        Raises:
            ValueError: both given, or neither for an endless road.
        """
        if n_humps is not None and zone_length is not None:
            raise ValueError("give n_humps or zone_length, not both")
        if n_humps is not None:
            check_int("n_humps", n_humps, 1)
            return float(n_humps)
        if zone_length is not None:
            check_real("zone_length", zone_length, lo=0.0, lo_open=True, unit="m")
            s = float(np.max(np.asarray(self.width)))
            # A zone holds whole periods (hump plus gap): round up, at least one hump.
            return float(max(1, math.ceil(float(zone_length) / s - 1e-9)))
        if self.n_humps is None:
            raise ValueError(
                "the road's zone is endless (n_humps = None): give n_humps or zone_length "
                "for a passage"
            )
        return float(self.n_humps)

    def for_passage(self, t_on=None, n_humps=None, zone_length=None) -> ReferenceHumpRoad:
        """The zone made finite (`zone_humps`) and entered at `t_on` (default
        `T_ON_DEFAULT`, the seed's 2 s)."""
        n = self.zone_humps(n_humps, zone_length)
        t_on = T_ON_DEFAULT if t_on is None else t_on
        return dataclasses.replace(self, t_on=t_on, n_humps=n)

    def scalar_leaves(self) -> list:
        """Every leaf: each field of one seed road is one number."""
        return jax.tree.leaves(self)

    def passage_attrs(self) -> dict:
        """`n_humps` and the layout: `s1_m`, `s2_m`, `h_m`, `A_m`, `sigma`."""
        return {"n_humps": int(self.n_humps), "s1_m": float(self.s1), "s2_m": float(self.s2),
                "h_m": float(self.h), "A_m": float(self.A), "sigma": float(self.sigma)}

    def crossing_times(self, speed, wheelbase):
        """First wheel into the zone and last wheel out of it, s (`t_exit` inf if endless)."""
        shift = wheelbase if self.rear_wheel == "lag" else -wheelbase
        t_in = self.t_on + jnp.minimum(0.0, shift) / speed
        t_out = self.t_on + (self.zone_length() + jnp.maximum(0.0, shift)) / speed
        return t_in, t_out

    def kink_times(self, speed, wheelbase, t0, t1, max_humps: int):
        """Times in [t0, t1] where the exact excitation's slope jumps, for step control.

        These are the four corners of each hump under each wheel and the zone's edges.
        At most `max_humps` humps per wheel are listed (a static bound for the array's
        size); unused entries are `+inf`. Missing corners only cost extra rejected
        steps, never accuracy.

        Returns:
            Sorted times, s, shape `(2 * (4 * max_humps + 2),)`.
        """
        s = self.width
        a = 0.25 * self.s1
        k0 = jnp.maximum(jnp.floor((speed * (t0 - self.t_on) - wheelbase) / s) - 1.0, 0.0)
        k = k0 + jnp.arange(max_humps, dtype=float)
        n = jnp.inf if self.n_humps is None else self.n_humps
        corners = jnp.stack([k * s, k * s + a, k * s + self.s1 - a, k * s + self.s1], -1)
        corners = jnp.where((k < n)[:, None], corners, jnp.inf).reshape(-1)
        edges = jnp.stack([jnp.zeros(()), jnp.asarray(self.zone_length(), dtype=float)])
        positions = jnp.concatenate([corners, edges])
        shift = wheelbase if self.rear_wheel == "lag" else -wheelbase
        times = jnp.concatenate(
            [self.t_on + positions / speed, self.t_on + (positions + shift) / speed]
        )
        times = jnp.where((times >= t0) & (times <= t1), times, jnp.inf)
        return jnp.sort(times)
