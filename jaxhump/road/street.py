"""A street: any sequence of humps at given positions, an optional speed profile and tyre.

`Street` is an `AbstractRoad`: the vector field asks it for the road input under each wheel,
the step-size control for the times the input's slope jumps. Road positions `p` are metres
from the street's origin, where the front wheel is at `t = t_on`; hump `i` starts at
`positions[i]`. The rear wheel follows one wheelbase behind the front one.

Speed along the street. Without a speed profile the vehicle drives at the `speed` that
`simulate` is given, `p_front(t) = speed (t - t_on)`. A `SpeedProfile` makes the speed vary
with the front wheel's position, *relative to that speed*: `v(p) = speed * ratio(p)` with
`ratio(p) = speeds_kmh(p) / reference_kmh`. So `simulate(car, street, 30.0, ...)` with a
profile written for a 30 km/h reference drives exactly that profile, and a speed scan scales
the whole profile (braking to 60 % of the approach speed stays 60 % at every scanned speed):
a scan keeps its meaning, which an absolute profile overriding `speed` would lose (every
scanned speed would drive the same car). The time to reach `p` is
`t(p) = t_on + tau(p) / speed` with `tau(p) = int_0^p dp' / ratio(p')`, in closed form for a
ratio linear between the profile's nodes, and exactly inverted (`SpeedProfile.position`).
The model has no longitudinal dynamics: braking and accelerating change when the wheels
meet the humps, not the body's pitch from load transfer.

Endless streets. With `period_length` set (`Street.periodic`), the pattern of humps repeats
every `period_length` metres from its first hump on, without end: hump `i` also starts at
`positions[i] + k period_length` for every `k >= 0`, and the road before the first hump is
flat, as before the seed's hump zone. The input then repeats with the hump period
`period_length / speed`, which the Poincare (stroboscopic) section of a speed scan needs; a
speed profile would make it non-periodic in time and is refused. Each hump's height is
evaluated once, at the position taken modulo the period, so one period must hold the whole
pattern plus the enveloping model's reach.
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

from ..core.validation import check_int, check_real, is_traced, to_real
from .abstract import AbstractRoad, hump_count_bound
from .enveloping import AbstractEnveloping
from .profiles import AbstractProfile, RumbleBars, Trapezoid
from .roughness import Roughness

__all__ = ["SpeedProfile", "Street"]

#: Zone entry time of a periodic street's passage when none is given, s (the seed's 2 s).
T_ON_DEFAULT = 2.0

#: The most humps a finite street may list: each is evaluated in the vector field, so the
#: cost grows with their number (a long series of one pattern is `Street.periodic` with
#: `n_periods`, evaluated once per step whatever its length).
MAX_STREET_HUMPS = 1000

#: Accepted speeds of a speed profile, km/h.
SPEED_RANGE_KMH = (0.0, 250.0)


def _f(x):
    return jnp.asarray(x, dtype=float)


# The seed road's fields from before it was a street: where each is read now, and how
# it is set (None: it is derived, not set).
_FORMER_FIELDS = {
    "s1": ("street.humps[0].s1", "with_seed_layout"),
    "h": ("street.humps[0].h", "with_seed_layout"),
    "s2": ("street.period_length - street.humps[0].s1", "with_seed_layout"),
    "A": ("street.roughness.A", "with_seed_layout"),
    "sigma": ("street.roughness.sigma", "with_seed_layout"),
    "n_humps": ("street.n_periods", "its zone's count is n_periods (or "
                "street.for_passage(n_humps=...))"),
    "corner_width": ("street.humps[0].corner_width",
                     "build it with Street.seed(corner_width=...)"),
    "width": ("street.period_length", None),
    "duty": ("street.humps[0].s1 / street.period_length", None),
    "zone_length": ("street.n_periods * street.period_length", None),
    "zone_humps": ("street.zone_periods", None),
}


def _too_many(n: int, name: str = "Street.humps") -> str:
    return (f"{name} = {n} humps is outside the accepted range [1, {MAX_STREET_HUMPS}] humps "
            f"of a finite street (a long series of one pattern: Street.periodic with "
            f"n_periods)")


def _humps(x):
    # A list of humps is a sequence of them too; held as a tuple (a static structure).
    return tuple(x) if isinstance(x, list) else x


def _f_positions(x):
    # A value that is not an array of numbers is kept for `__check_init__` to name.
    try:
        return jnp.asarray(x, dtype=float)
    except (TypeError, ValueError):
        return x


def _f_or_none(x):
    # Like the parameter modules' fields: a bad value is kept for `check_real` to name.
    return None if x is None else to_real(x)


def _log_ratio_over_diff(r1, r2):
    """`ln(r2 / r1) / (r2 - r1)`, continuous through `r2 = r1` (where it is `1 / r1`)."""
    d = r2 - r1
    small = jnp.abs(d) < 1e-8 * r1
    safe = jnp.where(small, 1.0, d)
    exact = jnp.log1p(safe / r1) / safe
    series = (1.0 - 0.5 * d / r1 + d * d / (3.0 * r1 * r1)) / r1
    return jnp.where(small, series, exact)


def _expm1_over(b, x):
    """`expm1(b x) / b`, continuous through `b = 0` (where it is `x`)."""
    small = jnp.abs(b * x) < 1e-8
    safe = jnp.where(small, 1.0, b)
    return jnp.where(small, x * (1.0 + 0.5 * b * x), jnp.expm1(safe * x) / safe)


class SpeedProfile(eqx.Module):
    """Speed against the front wheel's road position, relative to a reference speed.

    The speed is linear in position between the nodes and constant beyond the first and
    last ones. Used by `Street`: the vehicle's speed at `p` is
    `speed * speeds_kmh(p) / reference_kmh`, where `speed` is the one `simulate` gets (see
    the module's docstring for why the profile is relative).

    Attributes:
        positions: node positions, m, shape (k,), k >= 2, strictly increasing.
        speeds_kmh: speeds at the nodes, km/h, shape (k,), in (0, 250]: a profile reaching
            zero is refused (the vehicle would never pass that point).
        reference_kmh: the speed the profile is written for, km/h; default `speeds_kmh[0]`,
            the approach speed.

    Example:
        >>> import jaxhump
        >>> prof = jaxhump.SpeedProfile([0.0, 20.0, 30.0, 50.0], [40.0, 20.0, 20.0, 40.0])
        >>> float(prof.ratio(25.0))
        0.5
        >>> round(float(prof.tau(50.0)), 3)          # 2 x 40 ln(2) + 10 / 0.5
        75.452
    """

    positions: Float[Array, " k"] = eqx.field(converter=_f)
    speeds_kmh: Float[Array, " k"] = eqx.field(converter=_f)
    reference_kmh: Float[Array, ""]

    def __init__(self, positions, speeds_kmh, reference_kmh=None):
        self.positions = _f(positions)
        self.speeds_kmh = _f(speeds_kmh)
        self.reference_kmh = self.speeds_kmh[0] if reference_kmh is None else _f(reference_kmh)

    def __check_init__(self):
        if self.positions.ndim != 1 or self.positions.shape[0] < 2:
            raise ValueError(
                f"SpeedProfile.positions must be a 1-D array of at least 2 positions (m), "
                f"got shape {self.positions.shape}"
            )
        if self.speeds_kmh.shape != self.positions.shape:
            raise ValueError(
                f"SpeedProfile.speeds_kmh must have the shape of positions "
                f"{self.positions.shape}, got {self.speeds_kmh.shape}"
            )
        check_real("SpeedProfile.positions", self.positions, unit="m")
        if is_traced(self.positions, self.speeds_kmh, self.reference_kmh):
            return
        p = np.asarray(self.positions)
        steps = np.diff(p)
        if np.any(steps <= 0.0):
            i = int(np.argmax(steps <= 0.0)) + 1
            raise ValueError(
                f"SpeedProfile.positions[{i}] = {p[i]:g} m is outside the accepted range "
                f"({p[i - 1]:g}, inf) m: positions must increase strictly"
            )
        v = np.asarray(self.speeds_kmh)
        lo, hi = SPEED_RANGE_KMH
        for i, (pi, vi) in enumerate(zip(p, v)):
            if not (math.isfinite(vi) and lo < vi <= hi):
                reason = " (a speed profile that reaches zero never passes that point)" \
                    if math.isfinite(vi) and vi <= lo else ""
                raise ValueError(
                    f"SpeedProfile.speeds_kmh[{i}] = {vi:g} km/h at position {pi:g} m is "
                    f"outside the accepted range ({lo:g}, {hi:g}] km/h{reason}"
                )
        check_real("SpeedProfile.reference_kmh", self.reference_kmh, lo=lo, hi=hi,
                   lo_open=True, unit="km/h")

    @classmethod
    def slowing_for(cls, street: "Street", cruise_kmh: float, crossing_kmh: float, *,
                    braking: float, acceleration: float, clear_length: float = 2.5,
                    node_spacing: float = 1.0) -> "SpeedProfile":
        """A driver braking to `crossing_kmh` for every hump and accelerating after it.

        Constant deceleration `braking` down to the crossing speed, reached where the front
        wheel meets the hump; the crossing speed held until the front wheel is
        `clear_length` past the hump's end (the rear wheel has left it for a wheelbase of
        `clear_length`); constant `acceleration` back to the cruising speed, or until the
        braking for the next hump begins. The square root of constant deceleration is
        sampled every `node_spacing` metres (linear between nodes: at 1 m and 1.5 m/s^2 from
        20 km/h, within 2e-3 m/s). Built with NumPy from concrete values (not traceable).

        Args:
            street: the street whose humps the driver slows for.
            cruise_kmh: speed between humps, km/h; the profile's reference.
            crossing_kmh: speed over the humps, km/h, in (0, cruise_kmh].
            braking: deceleration, m/s^2, in (0, 10].
            acceleration: acceleration, m/s^2, in (0, 10].
            clear_length: distance past a hump's end before accelerating, m, >= 0.
            node_spacing: spacing of the nodes, m, in (0, 10].

        Example:
            >>> import jaxhump
            >>> st = jaxhump.Street.equally_spaced(jaxhump.RoundTop(), 2, 80.0, first_at=60.0)
            >>> prof = jaxhump.SpeedProfile.slowing_for(st, 50.0, 20.0, braking=1.5,
            ...                                         acceleration=1.0)   # brakes over 54 m
            >>> round(float(prof.speed_kmh(61.0)), 6), round(float(prof.speed_kmh(0.0)), 6)
            (20.0, 50.0)
        """
        lo, hi = SPEED_RANGE_KMH
        check_real("cruise_kmh", cruise_kmh, lo=lo, hi=hi, lo_open=True, unit="km/h")
        check_real("crossing_kmh", crossing_kmh, lo=lo, hi=float(cruise_kmh), lo_open=True,
                   unit="km/h")
        check_real("braking", braking, lo=0.0, hi=10.0, lo_open=True, unit="m/s^2")
        check_real("acceleration", acceleration, lo=0.0, hi=10.0, lo_open=True, unit="m/s^2")
        check_real("clear_length", clear_length, lo=0.0, unit="m")
        check_real("node_spacing", node_spacing, lo=0.0, hi=10.0, lo_open=True, unit="m")
        v_c, v_x = float(cruise_kmh) / 3.6, float(crossing_kmh) / 3.6
        ext = np.asarray(street.hump_extents())
        starts, ends = ext[:, 0], ext[:, 1] + float(clear_length)
        d_brake = (v_c**2 - v_x**2) / (2.0 * braking)
        d_acc = (v_c**2 - v_x**2) / (2.0 * acceleration)
        grid = np.arange(starts[0] - d_brake - node_spacing, ends[-1] + d_acc + node_spacing,
                         node_spacing)
        nodes = np.unique(np.concatenate([grid, starts, ends]))
        v = np.full_like(nodes, v_c)
        for s0, e0 in zip(starts, ends):
            before = np.sqrt(v_x**2 + 2.0 * braking * np.maximum(s0 - nodes, 0.0))
            after = np.sqrt(v_x**2 + 2.0 * acceleration * np.maximum(nodes - e0, 0.0))
            env = np.where(nodes < s0, before, np.where(nodes > e0, after, v_x))
            v = np.minimum(v, env)
        return cls(nodes, 3.6 * v, reference_kmh=float(cruise_kmh))

    @property
    def ratios(self) -> Float[Array, " k"]:
        """Speed over the reference speed at the nodes (dimensionless), shape (k,)."""
        return self.speeds_kmh / self.reference_kmh

    def _nodes_tau(self):
        # tau at each node, measured from the first node.
        r = self.ratios
        dp = jnp.diff(self.positions)
        seg = dp * _log_ratio_over_diff(r[:-1], r[1:])
        return jnp.concatenate([jnp.zeros((1,)), jnp.cumsum(seg)])

    def _tau_from_first(self, p):
        pn, r = self.positions, self.ratios
        k = pn.shape[0]
        nodes = self._nodes_tau()
        i = jnp.clip(jnp.searchsorted(pn, p, side="right") - 1, 0, k - 2)
        p0, r0, r1, p1 = pn[i], r[i], r[i + 1], pn[i + 1]
        outside = (p < pn[0]) | (p > pn[-1])
        pc = jnp.where(outside, p0, p)
        rp = r0 + (r1 - r0) * (pc - p0) / (p1 - p0)
        inside = nodes[i] + (pc - p0) * _log_ratio_over_diff(r0, rp)
        before = (p - pn[0]) / r[0]
        after = nodes[-1] + (p - pn[-1]) / r[-1]
        return jnp.where(p < pn[0], before, jnp.where(p > pn[-1], after, inside))

    def ratio(self, p):
        """Speed ratio at road position `p` (m), shape of `p`."""
        return jnp.interp(p, self.positions, self.ratios)

    def speed_kmh(self, p, speed_kmh=None):
        """Speed (km/h) at `p` (m) when driven at `speed_kmh` (default: the reference)."""
        ref = self.reference_kmh if speed_kmh is None else speed_kmh
        return ref * self.ratio(p)

    def tau(self, p):
        """`int_0^p dp' / ratio(p')`, m: the time to reach `p` is `t_on + tau(p) / speed`."""
        return self._tau_from_first(p) - self._tau_from_first(jnp.zeros(()))

    def position(self, tau):
        """The inverse of `tau`: road position (m) for `tau` (m), exact, shape of `tau`."""
        pn, r = self.positions, self.ratios
        k = pn.shape[0]
        nodes = self._nodes_tau()
        s = jnp.asarray(tau, dtype=float) + self._tau_from_first(jnp.zeros(()))
        i = jnp.clip(jnp.searchsorted(nodes, s, side="right") - 1, 0, k - 2)
        p0, r0, r1, p1 = pn[i], r[i], r[i + 1], pn[i + 1]
        b = (r1 - r0) / (p1 - p0)
        ds = jnp.where((s < 0.0) | (s > nodes[-1]), 0.0, s - nodes[i])
        inside = p0 + r0 * _expm1_over(b, ds)
        before = pn[0] + r[0] * s
        after = pn[-1] + r[-1] * (s - nodes[-1])
        return jnp.where(s < 0.0, before, jnp.where(s > nodes[-1], after, inside))


class Street(AbstractRoad):
    """A street: humps of any standard profile at given positions (an `AbstractRoad`).

    Attributes:
        humps: the hump profiles, a tuple (any mix of `RoundTop`, `Sinusoidal`, `FlatTop`,
            `Trapezoid`, `RumbleBars`).
        positions: where each hump starts, m from the street's origin, shape `(n,)`,
            increasing; humps may touch but not overlap.
        speed_profile: a `SpeedProfile` (relative to `simulate`'s speed), or None (default)
            for constant speed.
        enveloping: a tyre-enveloping model (`MovingAverage`, `TandemCam`) or None (default)
            for point contact. Its reach must not exceed the spacing of the humps (nor the
            pitch of rumble bars): each hump is enveloped on its own.
        t_on: time at which the front wheel is at the street's origin, s.
        period_length: length after which the pattern of humps repeats, m, or None
            (default) for a finite street. Set, the street repeats from its first hump
            on (see `Street.periodic`); it must hold the pattern plus the enveloping reach.
        n_periods: on a periodic street, how many times the pattern is laid (a whole
            number >= 1, the seed's `n_humps`), or None (default) for an endless zone.
        roughness: a `Roughness` sine over the zone of a periodic street (the seed's), or
            None (default).
        rear_wheel: "lag" (default, physical): the rear wheel meets each hump one wheelbase
            after the front one. "seed": the seed's eq. 5 as printed, in which the rear
            wheel leads by a wheelbase (static).

    A finite street does not repeat, so it has no Poincare section: speed scans
    (`jaxhump.scan_speeds`) need the periodic form, `Street.periodic` or `Street.seed`.
    The seed paper's road is `Street.seed`: one `Trapezoid` repeated every `s1 + s2`
    metres with the roughness sine.

    Example:
        >>> import jaxhump
        >>> street = jaxhump.Street.equally_spaced(jaxhump.RoundTop(), 3, spacing=70.0)
        >>> [float(p) for p in street.positions]
        [20.0, 90.0, 160.0]
        >>> res = jaxhump.simulate(jaxhump.Vehicle(), street, 20.0, 5.0)   # doctest: +SKIP
    """

    humps: tuple = eqx.field(converter=_humps)
    positions: Float[Array, " n"] = eqx.field(converter=_f_positions)
    speed_profile: SpeedProfile | None = None
    enveloping: AbstractEnveloping | None = None
    t_on: Float[Array, ""] = eqx.field(default=0.0, converter=_f)
    period_length: Float[Array, ""] | None = eqx.field(default=None, converter=_f_or_none)
    n_periods: Float[Array, ""] | None = eqx.field(default=None, converter=_f_or_none)
    roughness: Roughness | None = None
    rear_wheel: Literal["lag", "seed"] = eqx.field(default="lag", static=True)

    def __init__(self, humps, positions, speed_profile=None, enveloping=None, t_on=0.0,
                 period_length=None, n_periods=None, roughness=None, rear_wheel="lag",
                 **former):
        if former:  # `dataclasses.replace(road, s1=...)` of code written for the seed's class
            name = sorted(former)[0]
            how = _FORMER_FIELDS.get(name, (None, None))[1]
            if how == "with_seed_layout":
                how = f"set it with street.with_seed_layout({name}=...)"
            raise TypeError(f"Street has no field {name!r}" + (
                f": the seed's road is a Street (Street.seed); {how}" if how else ""))
        self.humps = humps
        self.positions = positions
        self.speed_profile = speed_profile
        self.enveloping = enveloping
        self.t_on = t_on
        self.period_length = period_length
        self.n_periods = n_periods
        self.roughness = roughness
        self.rear_wheel = rear_wheel

    def __check_init__(self):
        if isinstance(self.humps, AbstractProfile):
            raise TypeError("Street.humps must be a tuple of profiles; wrap one hump as (hump,)")
        if not isinstance(self.humps, tuple) or len(self.humps) == 0:
            raise ValueError(
                f"Street.humps must be a non-empty tuple of hump profiles, got {self.humps!r}"
            )
        if len(self.humps) > MAX_STREET_HUMPS:
            raise ValueError(_too_many(len(self.humps)))
        for i, hump in enumerate(self.humps):
            if not isinstance(hump, AbstractProfile):
                raise TypeError(
                    f"Street.humps[{i}] must be a hump profile (RoundTop, Sinusoidal, FlatTop, "
                    f"Trapezoid, RumbleBars), got {type(hump).__name__}"
                )
        if not hasattr(self.positions, "shape"):
            raise ValueError(f"Street.positions = {self.positions!r} is not an array of "
                             f"numbers (accepted: one start per hump, m)")
        if self.positions.shape != (len(self.humps),):
            raise ValueError(
                f"Street.positions must have shape ({len(self.humps)},), one per hump, got "
                f"{self.positions.shape}"
            )
        check_real("Street.positions", self.positions, unit="m")
        check_real("Street.t_on", self.t_on, unit="s")
        if self.speed_profile is not None and not isinstance(self.speed_profile, SpeedProfile):
            raise TypeError(
                f"Street.speed_profile must be a SpeedProfile or None, got "
                f"{type(self.speed_profile).__name__}"
            )
        if self.enveloping is not None and not isinstance(self.enveloping, AbstractEnveloping):
            raise TypeError(
                f"Street.enveloping must be MovingAverage, TandemCam or None, got "
                f"{type(self.enveloping).__name__}"
            )
        if self.period_length is not None:
            if self.speed_profile is not None:
                raise ValueError(
                    "Street.speed_profile must be None on a periodic street "
                    "(Street.period_length set): a speed profile makes the road "
                    "non-periodic in time"
                )
            check_real("Street.period_length", self.period_length, lo=0.0, lo_open=True,
                       unit="m", scalar=True)
        if self.n_periods is not None:
            if self.period_length is None:
                raise ValueError("Street.n_periods counts the repetitions of a periodic street: "
                                 "set period_length too, or leave n_periods None")
            check_real("Street.n_periods", self.n_periods, lo=1.0, scalar=True,
                       integer_valued=True, note=", or None for an endless zone")
        if self.roughness is not None:
            if not isinstance(self.roughness, Roughness):
                raise TypeError(f"Street.roughness must be a Roughness or None, got "
                                f"{type(self.roughness).__name__}")
            if self.period_length is None:
                raise ValueError("Street.roughness (sigma waves per hump period) needs a "
                                 "periodic street: set period_length")
        if not isinstance(self.rear_wheel, str) or self.rear_wheel not in ("lag", "seed"):
            raise ValueError(f"Street.rear_wheel = {self.rear_wheel!r} is not one of "
                             f"'lag', 'seed'")
        if is_traced(self):
            return
        pos = np.asarray(self.positions)
        ends = pos + np.array([float(h.length) for h in self.humps])
        for i in range(1, len(pos)):
            if pos[i] < ends[i - 1]:
                raise ValueError(
                    f"Street humps {i - 1} ({type(self.humps[i - 1]).__name__}, "
                    f"{pos[i - 1]:g}-{ends[i - 1]:g} m) and {i} "
                    f"({type(self.humps[i]).__name__}) overlap: Street.positions[{i}] = "
                    f"{pos[i]:g} m is outside the accepted range [{ends[i - 1]:g}, inf) m"
                )
        if self.enveloping is not None:
            reach = float(self.enveloping.reach)
            name = f"{type(self.enveloping).__name__} reach"
            if len(pos) > 1:
                spacing = float(np.min(np.diff(pos)))
                if reach > spacing:
                    raise ValueError(
                        f"{name} (contact length) = {reach:g} m is outside the accepted "
                        f"range (0, {spacing:g}] m: it must not exceed the hump spacing "
                        f"(smallest start-to-start distance of Street.positions)"
                    )
            for i, hump in enumerate(self.humps):
                if isinstance(hump, RumbleBars) and hump.n_bars > 1:
                    pitch = float(np.min(np.asarray(hump.pitch)))
                    if reach > pitch:
                        raise ValueError(
                            f"{name} (contact length) = {reach:g} m is outside the accepted "
                            f"range (0, {pitch:g}] m: it must not exceed the pitch of the "
                            f"rumble bars of Street.humps[{i}]"
                        )

        if self.period_length is not None:
            reach = 0.0 if self.enveloping is None else float(self.enveloping.reach)
            extent = float(np.max(ends) - pos[0])
            need = extent + reach
            period = float(self.period_length)
            if period < need:
                what = "the hump" if len(pos) == 1 else "the humps, first start to last end"
                raise ValueError(
                    f"Street.period_length = {period:g} m is outside the accepted range "
                    f"[{need:g}, inf) m: one period must hold {what} ({extent:g} m) plus the "
                    f"enveloping reach ({reach:g} m)"
                )

    @classmethod
    def periodic(cls, hump: AbstractProfile, spacing, *, first_at=0.0,
                 enveloping: AbstractEnveloping | None = None, t_on=0.0) -> "Street":
        """An endless street of one hump repeated every `spacing` metres (start to start).

        Humps start at `first_at + k spacing`, `k = 0, 1, 2, ...`; the road before the first
        one is flat. The input repeats with the hump period `spacing / speed`, so this is the
        street that speed scans (`jaxhump.scan_speeds`) take. Its Poincare times
        `t_on + k spacing / speed` are when the front wheel is at road position
        `k spacing`: the start of a hump for the default `first_at = 0` (as the seed road's
        `t_on` is), and the same point of the period at every speed otherwise. Traced
        `spacing` and hump fields are differentiable.

        Args:
            hump: the profile (`RoundTop`, `Sinusoidal`, `FlatTop`, `Trapezoid`,
                `RumbleBars`).
            spacing: start-to-start distance, m, at least the hump's length plus the
                enveloping reach.
            first_at: position of the first hump's start, m.
            enveloping: tyre-enveloping model or None (point contact).
            t_on: time at which the front wheel is at the street's origin, s.

        Raises:
            ValueError: a spacing shorter than the hump plus the enveloping reach.

        Example:
            >>> import jaxhump
            >>> street = jaxhump.Street.periodic(jaxhump.RoundTop(), 10.0)
            >>> street.is_periodic, round(float(street.hump_period(5.0)), 3)
            (True, 2.0)
            >>> round(float(street.height(31.85)[0]), 4)       # top of the fourth hump
            0.075
        """
        if not isinstance(hump, AbstractProfile):
            raise TypeError(
                f"hump must be a hump profile (RoundTop, Sinusoidal, FlatTop, Trapezoid, "
                f"RumbleBars), got {type(hump).__name__}"
            )
        check_real("first_at", first_at, unit="m", scalar=True)
        positions = jnp.reshape(jnp.asarray(first_at, dtype=float), (1,))
        return cls(humps=(hump,), positions=positions, enveloping=enveloping, t_on=t_on,
                   period_length=spacing)

    @classmethod
    def equally_spaced(cls, hump: AbstractProfile, n_humps: int, spacing: float,
                       first_at: float = 20.0, **kwargs) -> "Street":
        """`n_humps` identical humps, `spacing` metres apart (start to start).

        Args:
            hump: the profile.
            n_humps: number of humps, >= 1.
            spacing: start-to-start distance, m, at least the hump's length (UK practice:
                20-150 m; TRL report 377 trials: 70-90 m).
            first_at: position of the first hump's start, m.
            **kwargs: other `Street` fields.

        Example:
            >>> import jaxhump
            >>> street = jaxhump.Street.equally_spaced(jaxhump.FlatTop(), 2, 80.0, first_at=5.0)
            >>> [float(p) for p in street.positions]
            [5.0, 85.0]
        """
        if not isinstance(n_humps, (int, np.integer)) or isinstance(n_humps, bool) \
                or n_humps < 1:
            raise ValueError(f"n_humps = {n_humps!r} is outside the accepted range: an integer "
                             f">= 1")
        if n_humps > MAX_STREET_HUMPS:
            raise ValueError(_too_many(int(n_humps), "n_humps"))
        check_real("spacing", spacing, lo=float(hump.length), unit="m")
        check_real("first_at", first_at, unit="m")
        positions = first_at + spacing * jnp.arange(n_humps, dtype=float)
        return cls(humps=(hump,) * int(n_humps), positions=positions, **kwargs)

    @classmethod
    def seed(cls, h=0.02, s1=0.5, s2=0.5, A=0.0015, sigma=10.0, t_on=0.0, n_humps=None,
             corner_width=0.0, rear_wheel="lag") -> "Street":
        """The seed paper's road (eqs. 1-5): trapezoidal humps with a roughness sine.

        One `Trapezoid` (height `h`, width `s1`) repeated every `s = s1 + s2` metres from
        road position 0, with `A sin(2 pi sigma p / s)` over the zone (`Roughness`), entered
        by the front wheel at `t_on`.

        Args:
            h: hump height, m, in [0, 0.3].
            s1: hump width, m, > 0.
            s2: gap between two humps, m, > 0.
            A: amplitude of the roughness sine, m, >= 0.
            sigma: waves of the sine per hump period, > 0 (a whole number keeps the road
                periodic with the humps).
            t_on: time at which the front wheel enters the zone, s.
            n_humps: humps in the zone (a whole number >= 1), or None for an endless zone.
            corner_width: rounding of the trapezoid's corners and of the zone's edges, m, in
                `[0, min(s1/4, s2)]`: 0 is the seed's exact trapezoid; a small width makes
                the input C2 in time and smooth in `s1`, `s2`, which gradients need.
            rear_wheel: "lag" (physical) or "seed" (eq. 5 as printed: the rear wheel leads).

        Each value is one number (a batch of roads is stacked from single ones); anything
        else is refused with a `ValueError` naming the argument.

        Example:
            >>> import jaxhump
            >>> road = jaxhump.Street.seed(h=0.02, s1=0.45, s2=0.55)
            >>> road.is_periodic, float(road.period_length), float(road.humps[0].s1)
            (True, 1.0, 0.45)
        """
        from .seed import seed_street

        return seed_street("Street.seed ", h=h, s1=s1, s2=s2, A=A, sigma=sigma, t_on=t_on,
                           n_humps=n_humps, corner_width=corner_width, rear_wheel=rear_wheel)

    @classmethod
    def seed_from_width_duty(cls, width, duty, **kwargs) -> "Street":
        """`Street.seed` from the period width `s = s1 + s2` (m, > 0) and the duty ratio
        `delta = s1 / s` (in (0, 1)); `kwargs` are `Street.seed`'s other arguments.

        Example:
            >>> import jaxhump
            >>> road = jaxhump.Street.seed_from_width_duty(1.0, 0.45)
            >>> round(float(road.humps[0].s1), 3), round(float(road.period_length), 3)
            (0.45, 1.0)
        """
        from .seed import seed_street_from_width_duty

        return seed_street_from_width_duty("Street.seed ", width, duty, **kwargs)

    def seed_layout(self) -> dict | None:
        """The seed's parameters of a street of its form (one `Trapezoid` at 0 repeated with
        a `Roughness`), as `Street.seed` takes them (Python values; `s2` is
        `period_length - s1`), or None for any other street. Concrete streets only."""
        if not (len(self.humps) == 1 and isinstance(self.humps[0], Trapezoid)
                and self.roughness is not None and self.speed_profile is None
                and self.enveloping is None and not is_traced(self)
                and float(np.asarray(self.positions)[0]) == 0.0):
            return None
        hump, period = self.humps[0], float(self.period_length)
        return {"h": float(hump.h), "s1": float(hump.s1), "s2": period - float(hump.s1),
                "A": float(self.roughness.A), "sigma": float(self.roughness.sigma),
                "t_on": float(self.t_on),
                "n_humps": None if self.n_periods is None else float(self.n_periods),
                "corner_width": hump.corner_width, "rear_wheel": self.rear_wheel}

    def layout_parameters(self) -> dict:
        """`seed_layout()` for a street of the seed's form; none for another street (its
        fields say it all)."""
        return self.seed_layout() or {}

    def with_seed_layout(self, *, s1=None, s2=None, h=None, A=None, sigma=None) -> "Street":
        """This street (of the seed's form) with some of the seed's parameters replaced;
        traceable (no checks: the caller checked the values, e.g. a sweep's grid). The
        period becomes `s1 + s2` when either is given (`s2` defaults to the current gap)."""
        hump = self.humps[0]
        new_hump = dataclasses.replace(
            hump, **{k: v for k, v in (("s1", s1), ("h", h)) if v is not None})
        period = self.period_length
        if s1 is not None or s2 is not None:
            gap = period - hump.s1 if s2 is None else s2
            period = new_hump.s1 + gap
        rough = dataclasses.replace(
            self.roughness, **{k: v for k, v in (("A", A), ("sigma", sigma)) if v is not None})
        return dataclasses.replace(self, humps=(new_hump,), period_length=period,
                                   roughness=rough)

    # -- the road in space ------------------------------------------------------------------

    @property
    def is_periodic(self) -> bool:
        """Whether the street repeats (`period_length` set, `Street.periodic`), static."""
        return self.period_length is not None

    def _cut(self):
        """On a periodic street, how far before a hump's start its repetition begins, m:
        half the gap from the pattern's last end to its next start, so that each hump's
        rounding and enveloped reach lie inside one repetition."""
        span = self.positions[-1] + self.humps[-1].length - self.positions[0]
        return 0.5 * (self.period_length - span)

    def _local(self, p, i: int, cut):
        """Hump `i`'s own coordinate at road position `p` (m), and where it is on the road.

        On a finite street, `p - positions[i]`. On a periodic one, the position within the
        repetition that holds `p`: `p - positions[i] - k period_length`, in `[-cut,
        period_length - cut)`, with `0 <= k < n_periods` (flat before the first hump and
        after the zone). The repetition index is piecewise constant, so gradients in
        `period_length` and `positions` are those of the hump at its place.
        """
        x = p - self.positions[i]
        if self.period_length is None:
            return x, None
        k = jnp.floor((x + cut) / self.period_length)
        active = k >= 0.0
        if self.n_periods is not None:
            active = active & (k < self.n_periods)
        return x - k * self.period_length, active

    def _sum_humps(self, p, one):
        p = jnp.asarray(p, dtype=float)
        cut = None if self.period_length is None else self._cut()
        z = jnp.zeros_like(p)
        dz = jnp.zeros_like(p)
        for i, hump in enumerate(self.humps):
            x, active = self._local(p, i, cut)
            zi, dzi = one(hump, x)
            if active is not None:
                zi, dzi = jnp.where(active, zi, 0.0), jnp.where(active, dzi, 0.0)
            z, dz = z + zi, dz + dzi
        if self.roughness is not None:
            r, dr_sine, dr_env = self.roughness.height(
                p, self.positions[0], self._zone_end(), self.period_length)
            z, dz = z + r, dz + dr_sine + dr_env
        return z, dz

    def _zone_end(self):
        """Where a periodic street's zone ends, m (None when endless or finite)."""
        if self.period_length is None or self.n_periods is None:
            return None
        return self.positions[0] + self.n_periods * self.period_length

    def point_height(self, p):
        """Road height (m) and slope under a point contact at `p` (m), shapes of `p`."""
        return self._sum_humps(p, lambda hump, x: hump.height(x))

    def height(self, p):
        """Effective road height (m) and slope at `p` (m): enveloped if the street says so.

        Args:
            p: road position, m, any shape.

        Returns:
            `(z, dz/dp)`, shapes of `p`.
        """
        if self.enveloping is None:
            return self.point_height(p)
        return self._sum_humps(p, self.enveloping.apply)

    def hump_extents(self) -> Float[Array, "n 2"]:
        """Road interval (m) over which each hump acts on the wheel, shape `(n, 2)`.

        The hump itself, widened by half the enveloping model's reach on each side (on a
        periodic street: the first repetition).
        """
        lengths = jnp.stack([jnp.asarray(h.length, dtype=float) for h in self.humps])
        pad = 0.0 if self.enveloping is None else 0.5 * self.enveloping.reach
        return jnp.stack([self.positions - pad, self.positions + lengths + pad], axis=-1)

    def hump_crossings(self, speed, wheelbase):
        """When the front wheel reaches each hump and the last wheel leaves it, s.

        On a periodic street with a finite zone, every repetition's humps in order
        (`n_periods` concrete); on an endless one, the first repetition's.

        Args:
            speed: cruising speed, m/s (a scalar).
            wheelbase: `l_f + l_r`, m.

        Returns:
            `(arrive, leave)`, s, each of shape `(n,)` with `n` the humps crossed.
        """
        ext = self.hump_extents()
        if self.is_periodic and self.n_periods is not None:
            k = jnp.arange(int(self.n_periods), dtype=float)
            ext = (ext[None, :, :] + (k * self.period_length)[:, None, None]).reshape(-1, 2)
        shift = self._rear_shift(wheelbase)
        arrive = self.time_at(ext[:, 0] + jnp.minimum(0.0, shift), speed)
        leave = self.time_at(ext[:, 1] + jnp.maximum(0.0, shift), speed)
        return arrive, leave

    def _rear_shift(self, wheelbase):
        """How far the rear wheel is behind the front one, m (negative when it leads)."""
        return wheelbase if self.rear_wheel == "lag" else -wheelbase

    # -- the road in time -------------------------------------------------------------------

    def time_at(self, p, speed, t_on=None):
        """Time (s) at which the front wheel reaches road position `p` (m) at `speed` (m/s)."""
        t_on = self.t_on if t_on is None else t_on
        tau = p if self.speed_profile is None else self.speed_profile.tau(p)
        return t_on + tau / speed

    def crossing_times(self, speed, wheelbase):
        """When the first wheel reaches the first hump and the last wheel leaves the last, s.

        Args:
            speed: cruising speed, m/s (any shape).
            wheelbase: `l_f + l_r`, m.

        Returns:
            `(t_enter, t_exit)`, s, over the humps' extents (enveloping reach included), on
            a periodic street over its zone (`n_periods` whole periods); `t_exit` is `inf`
            where the zone is endless.
        """
        shift = self._rear_shift(wheelbase)
        extents = self.hump_extents()
        t_enter = self.time_at(extents[0, 0] + jnp.minimum(0.0, shift), speed)
        if self.is_periodic:
            end = self._zone_end()
            if end is None:
                return t_enter, jnp.full(jnp.shape(t_enter), jnp.inf)
        else:
            end = extents[-1, 1]
        return t_enter, self.time_at(end + jnp.maximum(0.0, shift), speed)

    def wheel_positions(self, t, speed, wheelbase):
        """Front and rear wheel positions (m) and the vehicle's speed (m/s) at `t` (s).

        Args:
            t: time, s.
            speed: cruising speed `simulate` was given, m/s.
            wheelbase: `l_f + l_r`, m.

        Returns:
            `(p_front, p_rear, v)`.
        """
        s = speed * (t - self.t_on)
        if self.speed_profile is None:
            p_f = s
            v = speed * jnp.ones_like(s)
        else:
            p_f = self.speed_profile.position(s)
            v = speed * self.speed_profile.ratio(p_f)
        return p_f, p_f - self._rear_shift(wheelbase), v

    def wheel_inputs(self, t, speed, wheelbase):
        """Road displacement under each wheel and its exact time derivative.

        Args:
            t: time, s.
            speed: cruising speed, m/s.
            wheelbase: `l_f + l_r`, m.

        Returns:
            `(x_fd, xdot_fd, x_rd, xdot_rd)` in m and m/s.
        """
        p_f, p_r, v = self.wheel_positions(t, speed, wheelbase)
        z_f, dz_f = self.height(p_f)
        z_r, dz_r = self.height(p_r)
        return z_f, v * dz_f, z_r, v * dz_r

    def inputs_at(self, t, speed, along, across=None):
        """Road displacement and its exact time derivative under wheels `along` m behind
        the front one (`AbstractRoad.inputs_at`); the street's humps span its width, so
        `across` is not read. Shapes `t.shape + (n,)`; the front and rear entries are
        `wheel_inputs`'s to the bit."""
        del across
        p_f, _, v = self.wheel_positions(t, speed, 0.0)
        zs, zds = [], []
        for offset in along:
            z, dz = self.height(p_f - self._rear_shift(offset))
            zs.append(z)
            zds.append(v * dz)
        return jnp.stack(zs, axis=-1), jnp.stack(zds, axis=-1)

    @property
    def has_kinks(self) -> bool:
        """True for point contact over profiles with slope jumps, or a roughness zone with
        sharp edges (enveloped inputs have none the controller could be told: a moving
        average is C1, a cam's switches are not known in advance)."""
        if self.enveloping is not None:
            return False
        sharp_zone = self.roughness is not None and self.roughness.edge_width == 0.0
        return sharp_zone or any(h.n_kinks > 0 for h in self.humps)

    def kink_positions(self, origins=None) -> Float[Array, "... k"]:
        """Road positions (m) of every slope jump of the point-contact profile, shape (k,);
        with `origins` (m, shape `(r,)`), those of the repetitions of the pattern whose
        street origin is at each (`positions[i] + origins`), shape `(r, k)`."""
        parts = []
        for i, hump in enumerate(self.humps):
            if hump.n_kinks > 0:
                at = self.positions[i] if origins is None else self.positions[i] + origins
                parts.append(hump.kinks_at(at))
        if not parts:
            shape = (0,) if origins is None else (jnp.shape(origins)[0], 0)
            return jnp.zeros(shape, dtype=float)
        return jnp.concatenate(parts, axis=-1)

    def kink_times(self, speed, wheelbase, t0, t1, max_humps: int = 0):
        """Times in [t0, t1] (s) where the input's slope jumps under either wheel.

        On a finite street every kink of every hump is listed (the street's humps are few,
        so `max_humps` is not needed and ignored). On a periodic street, the kinks of
        `max_humps` repetitions of the pattern from the first one the rear wheel can meet
        in `[t0, t1]` (`humps_bound` gives enough), and the zone's two edges where a
        roughness sine starts and stops sharply. Unused entries are `+inf`.

        Returns:
            Sorted times, s, shape `(2 k,)` with `k` the street's number of kinks, or
            `(2 (k max_humps + e),)` on a periodic street with `e` zone edges.
        """
        if not self.has_kinks:
            return jnp.zeros((0,), dtype=float)
        if not self.is_periodic:
            kinks = self.kink_positions()
        else:
            if max_humps <= 0:
                return jnp.zeros((0,), dtype=float)
            period = self.period_length
            k0 = jnp.floor((speed * (t0 - self.t_on) - wheelbase - self.positions[0])
                           / period) - 1.0
            k = jnp.maximum(k0, 0.0) + jnp.arange(max_humps, dtype=float)
            n = jnp.inf if self.n_periods is None else self.n_periods
            kinks = jnp.where((k < n)[:, None], self.kink_positions(k * period),
                              jnp.inf).reshape(-1)
            if self.roughness is not None and self.roughness.edge_width == 0.0:
                end = self._zone_end()
                edges = jnp.stack([self.positions[0], jnp.asarray(
                    jnp.inf if end is None else end, dtype=float)])
                kinks = jnp.concatenate([kinks, edges])
        shift = self._rear_shift(wheelbase)
        times = jnp.concatenate([self.time_at(kinks, speed),
                                 self.time_at(kinks + shift, speed)])
        times = jnp.where((times >= t0) & (times <= t1), times, jnp.inf)
        return jnp.sort(times)

    def humps_bound(self, speed=None, wheelbase=None, t0=None, t1=None) -> int:
        """Number of humps the step control needs to know of, a Python int.

        A finite street: all of them (static, the arguments are not needed). A periodic
        street: the repetitions of its pattern one wheel list must hold over `[t0, t1]` (s)
        at the largest `speed` (m/s) and `wheelbase` (m), a power of two, from concrete
        values (`hump_count_bound`).
        """
        if not self.is_periodic:
            return len(self.humps)
        if speed is None or wheelbase is None or t0 is None or t1 is None:
            raise TypeError("Street.humps_bound of a periodic street needs speed, wheelbase, "
                            "t0 and t1")
        return hump_count_bound(
            float(np.max(np.asarray(speed))), float(t0), float(t1),
            float(np.min(np.asarray(self.period_length))),
            float(np.max(np.asarray(wheelbase))),
        )

    @property
    def phase_origin(self):
        """`t_on`, s, on a periodic street: the front wheel is at the street's origin, so
        at the start of a hump for `Street.periodic`'s default `first_at = 0`.

        Raises:
            TypeError: the street is finite (it does not repeat).
        """
        if not self.is_periodic:
            return super().phase_origin
        return self.t_on

    def hump_period(self, speed):
        """Time between two repetitions at `speed` (m/s), s: `period_length / speed` on a
        periodic street; on a finite one the mean start-to-start time between humps (inf
        for one hump), for information (a finite street does not repeat)."""
        if self.is_periodic:
            return self.period_length / speed
        if len(self.humps) < 2:
            return jnp.asarray(jnp.inf)
        mean_spacing = (self.positions[-1] - self.positions[0]) / (len(self.humps) - 1)
        return mean_spacing / speed

    def steady_periods(self, wheelbase: float) -> tuple[float, float] | None:
        """Repetitions with both wheels inside the zone and clear of its edges, their
        rounding and the enveloping reach; None when the street is finite, a roughness sine
        does not repeat with the humps (`sigma` not whole), the pattern does not start at
        the origin of the phase, or no repetition is that far inside."""
        if not self.is_periodic or float(np.asarray(self.positions)[0]) != 0.0:
            return None
        if self.roughness is not None and not self.roughness.whole:
            return None
        reach = 0.0 if self.enveloping is None else float(self.enveloping.reach)
        rounding = max([getattr(h, "corner_width", 0.0) for h in self.humps]
                       + [0.0 if self.roughness is None else self.roughness.edge_width])
        margin = math.ceil((abs(float(wheelbase)) + reach + rounding)
                           / float(self.period_length)) + 1
        k_hi = math.inf if self.n_periods is None else float(self.n_periods) - margin - 1.0
        return (float(margin), k_hi) if k_hi >= margin else None

    def zone_periods(self, n_humps=None, zone_length=None) -> float:
        """The repetitions in a passage's zone: `n_humps` (the seed's word: one hump per
        repetition), or enough whole periods to cover `zone_length` (m), or the street's
        own `n_periods`.

        Raises:
            ValueError: both given, a finite street, or neither for an endless street.
        """
        if n_humps is not None and zone_length is not None:
            raise ValueError("give n_humps or zone_length, not both")
        if not self.is_periodic:
            if n_humps is not None or zone_length is not None:
                raise ValueError(
                    "n_humps and zone_length shape the zone of a periodic street "
                    "(Street.seed, Street.periodic); a finite Street is driven as it is")
            return float(len(self.humps))
        if n_humps is not None:
            check_int("n_humps", n_humps, 1)
            return float(n_humps)
        if zone_length is not None:
            check_real("zone_length", zone_length, lo=0.0, lo_open=True, unit="m")
            s = float(np.max(np.asarray(self.period_length)))
            # A zone holds whole periods (hump plus gap): round up, at least one hump.
            return float(max(1, math.ceil(float(zone_length) / s - 1e-9)))
        if self.n_periods is None:
            raise ValueError(
                "the road's zone is endless (n_humps = None): give n_humps or zone_length "
                "for a passage")
        return float(self.n_periods)

    def for_passage(self, t_on=None, n_humps=None, zone_length=None) -> "Street":
        """The road of one passage: a periodic street's zone made finite (`zone_periods`)
        and entered at `t_on` (default `T_ON_DEFAULT`, the seed's 2 s); a finite street
        as it is, `t_on` replaced where given."""
        n = self.zone_periods(n_humps, zone_length)
        if not self.is_periodic:
            return self if t_on is None else dataclasses.replace(self, t_on=t_on)
        t_on = T_ON_DEFAULT if t_on is None else t_on
        return dataclasses.replace(self, t_on=t_on, n_periods=n)

    def scalar_leaves(self) -> list:
        """The leaves that are one number in one street: `t_on`, the period, the zone's
        count, the roughness and the fields of the seed's trapezoid (a street's positions
        and other profiles' arrays have dimensions of their own)."""
        leaves = [self.t_on, self.period_length, self.n_periods]
        leaves += jax.tree.leaves(self.roughness)
        leaves += [leaf for h in self.humps if isinstance(h, Trapezoid)
                   for leaf in jax.tree.leaves(h)]
        return [leaf for leaf in leaves if leaf is not None]

    def passage_attrs(self) -> dict:
        """Dataset attributes that name the layout of a passage's street: `n_humps` (in the
        zone), `road_type`, and for the seed's form its `s1_m`, `s2_m`, `h_m`, `A_m`,
        `sigma`."""
        if self.is_periodic:
            n = -1 if self.n_periods is None else int(self.n_periods) * len(self.humps)
        else:
            n = len(self.humps)
        attrs = {"n_humps": n, "road_type": type(self).__name__}
        seed = self.seed_layout()
        if seed is not None:
            attrs.update(s1_m=seed["s1"], s2_m=seed["s2"], h_m=seed["h"], A_m=seed["A"],
                         sigma=seed["sigma"])
        return attrs

    def __getattr__(self, name):
        if name not in _FORMER_FIELDS:
            raise AttributeError(name)
        spelling = _FORMER_FIELDS[name][0]
        raise AttributeError(f"a Street has no {name}: the seed's road is a Street "
                             f"(Street.seed); its {name} is {spelling} (or street.seed_layout())")
