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

import math

import equinox as eqx
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from ..core.validation import check_real, is_traced, to_real
from .abstract import AbstractRoad, hump_count_bound
from .enveloping import AbstractEnveloping
from .profiles import AbstractProfile, RumbleBars

__all__ = ["SpeedProfile", "Street"]

#: Accepted speeds of a speed profile, km/h.
SPEED_RANGE_KMH = (0.0, 250.0)


def _f(x):
    return jnp.asarray(x, dtype=float)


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
            (default) for a finite street. Set, the street is endless from its first hump
            on (see `Street.periodic`); it must hold the pattern plus the enveloping reach.

    A finite street does not repeat, so it has no Poincare section: speed scans
    (`jaxhump.scan_speeds`) need the periodic form, `Street.periodic`.

    Example:
        >>> import jaxhump
        >>> street = jaxhump.Street.equally_spaced(jaxhump.RoundTop(), 3, spacing=70.0)
        >>> [float(p) for p in street.positions]
        [20.0, 90.0, 160.0]
        >>> res = jaxhump.simulate(jaxhump.Vehicle(), street, 20.0, 5.0)   # doctest: +SKIP
    """

    humps: tuple
    positions: Float[Array, " n"] = eqx.field(converter=_f)
    speed_profile: SpeedProfile | None = None
    enveloping: AbstractEnveloping | None = None
    t_on: Float[Array, ""] = eqx.field(default=0.0, converter=_f)
    period_length: Float[Array, ""] | None = eqx.field(default=None, converter=_f_or_none)

    def __check_init__(self):
        if isinstance(self.humps, AbstractProfile):
            raise TypeError("Street.humps must be a tuple of profiles; wrap one hump as (hump,)")
        if not isinstance(self.humps, tuple) or len(self.humps) == 0:
            raise ValueError(
                f"Street.humps must be a non-empty tuple of hump profiles, got {self.humps!r}"
            )
        for i, hump in enumerate(self.humps):
            if not isinstance(hump, AbstractProfile):
                raise TypeError(
                    f"Street.humps[{i}] must be a hump profile (RoundTop, Sinusoidal, FlatTop, "
                    f"Trapezoid, RumbleBars), got {type(hump).__name__}"
                )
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
        check_real("spacing", spacing, lo=float(hump.length), unit="m")
        check_real("first_at", first_at, unit="m")
        positions = first_at + spacing * jnp.arange(n_humps, dtype=float)
        return cls(humps=(hump,) * int(n_humps), positions=positions, **kwargs)

    # -- the road in space ------------------------------------------------------------------

    @property
    def is_periodic(self) -> bool:
        """Whether the street repeats (`period_length` set, `Street.periodic`), static."""
        return self.period_length is not None

    def _local(self, p, i: int, pad):
        """Hump `i`'s own coordinate at road position `p` (m), and where it is on the road.

        On a finite street, `p - positions[i]`. On a periodic one, the position within the
        repetition whose (widened) hump holds `p`: `p - positions[i] - k period_length`, in
        `[-pad, period_length - pad)`, with `k >= 0` (flat before the first hump). The
        repetition index is piecewise constant, so gradients in `period_length` and
        `positions` are those of the hump at its place.
        """
        x = p - self.positions[i]
        if self.period_length is None:
            return x, None
        k = jnp.floor((x + pad) / self.period_length)
        return x - k * self.period_length, k >= 0.0

    def _sum_humps(self, p, pad, one):
        p = jnp.asarray(p, dtype=float)
        z = jnp.zeros_like(p)
        dz = jnp.zeros_like(p)
        for i, hump in enumerate(self.humps):
            x, active = self._local(p, i, pad)
            zi, dzi = one(hump, x)
            if active is not None:
                zi, dzi = jnp.where(active, zi, 0.0), jnp.where(active, dzi, 0.0)
            z, dz = z + zi, dz + dzi
        return z, dz

    def point_height(self, p):
        """Road height (m) and slope under a point contact at `p` (m), shapes of `p`."""
        return self._sum_humps(p, 0.0, lambda hump, x: hump.height(x))

    def height(self, p):
        """Effective road height (m) and slope at `p` (m): enveloped if the street says so.

        Args:
            p: road position, m, any shape.

        Returns:
            `(z, dz/dp)`, shapes of `p`.
        """
        if self.enveloping is None:
            return self.point_height(p)
        return self._sum_humps(p, 0.5 * self.enveloping.reach, self.enveloping.apply)

    def hump_extents(self) -> Float[Array, "n 2"]:
        """Road interval (m) over which each hump acts on the wheel, shape `(n, 2)`.

        The hump itself, widened by half the enveloping model's reach on each side (on a
        periodic street: the first repetition).
        """
        lengths = jnp.stack([jnp.asarray(h.length, dtype=float) for h in self.humps])
        pad = 0.0 if self.enveloping is None else 0.5 * self.enveloping.reach
        return jnp.stack([self.positions - pad, self.positions + lengths + pad], axis=-1)

    # -- the road in time -------------------------------------------------------------------

    def time_at(self, p, speed, t_on=None):
        """Time (s) at which the front wheel reaches road position `p` (m) at `speed` (m/s)."""
        t_on = self.t_on if t_on is None else t_on
        tau = p if self.speed_profile is None else self.speed_profile.tau(p)
        return t_on + tau / speed

    def crossing_times(self, speed, wheelbase):
        """When the front wheel reaches the first hump and the rear wheel leaves the last, s.

        Args:
            speed: cruising speed, m/s (any shape).
            wheelbase: `l_f + l_r`, m.

        Returns:
            `(t_enter, t_exit)`, s, over the humps' extents (enveloping reach included);
            `t_exit` is `inf` on a periodic street.
        """
        extents = self.hump_extents()
        t_enter = self.time_at(extents[0, 0], speed)
        if self.is_periodic:
            return t_enter, jnp.full(jnp.shape(t_enter), jnp.inf)
        return t_enter, self.time_at(extents[-1, 1] + wheelbase, speed)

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
        return p_f, p_f - wheelbase, v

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

    @property
    def has_kinks(self) -> bool:
        """True for point contact over profiles with slope jumps (enveloped inputs have none
        the controller could be told: a moving average is C1, a cam's switches are not known
        in advance)."""
        return self.enveloping is None and any(h.n_kinks > 0 for h in self.humps)

    def kink_positions(self) -> Float[Array, " k"]:
        """Road positions (m) of every slope jump of the point-contact profile, shape (k,)."""
        parts = [h.kinks() + self.positions[i] for i, h in enumerate(self.humps)
                 if h.n_kinks > 0]
        if not parts:
            return jnp.zeros((0,), dtype=float)
        return jnp.concatenate(parts)

    def kink_times(self, speed, wheelbase, t0, t1, max_humps: int = 0):
        """Times in [t0, t1] (s) where the input's slope jumps under either wheel.

        On a finite street every kink of every hump is listed (the street's humps are few,
        so `max_humps` is not needed and ignored). On a periodic street, the kinks of
        `max_humps` repetitions of the pattern from the first one the rear wheel can meet
        in `[t0, t1]` (as `HumpRoad.kink_times`; `humps_bound` gives enough). Unused
        entries are `+inf`.

        Returns:
            Sorted times, s, shape `(2 k,)` with `k` the street's number of kinks, or
            `(2 k max_humps,)` on a periodic street.
        """
        if not self.has_kinks:
            return jnp.zeros((0,), dtype=float)
        kinks = self.kink_positions()
        if self.is_periodic:
            if max_humps <= 0:
                return jnp.zeros((0,), dtype=float)
            period = self.period_length
            k0 = jnp.floor((speed * (t0 - self.t_on) - wheelbase - self.positions[0])
                           / period) - 1.0
            k = jnp.maximum(k0, 0.0) + jnp.arange(max_humps, dtype=float)
            kinks = (kinks[None, :] + k[:, None] * period).reshape(-1)
        times = jnp.concatenate([self.time_at(kinks, speed),
                                 self.time_at(kinks + wheelbase, speed)])
        times = jnp.where((times >= t0) & (times <= t1), times, jnp.inf)
        return jnp.sort(times)

    def humps_bound(self, speed=None, wheelbase=None, t0=None, t1=None) -> int:
        """Number of humps the step control needs to know of, a Python int.

        A finite street: all of them (static, the arguments are not needed). A periodic
        street: the repetitions of its pattern one wheel list must hold over `[t0, t1]` (s)
        at the largest `speed` (m/s) and `wheelbase` (m), a power of two, from concrete
        values (as `HumpRoad.humps_bound`).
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
