"""Standard road-hump profiles: single humps as differentiable functions of their geometry.

Every profile is an immutable `equinox.Module` whose fields are in metres. It is written in
its own coordinate `x` (m from where the hump starts, the profile is zero outside
`[0, length]`) and gives, for any array of `x`:

- `height(x) -> (z, dz/dx)`: height (m) and slope (dimensionless), exact;
- `integral(x)`: `int_0^x z dx'` (m^2), exact (closed form), which the moving-average tyre
  follower of `_enveloping.py` needs;
- `kinks()`: the positions (m, local) where the slope jumps, a static number of them, so that
  the adaptive step control can step onto them.

`jax.grad` goes through every field (height, length, ramps, plateau, bar geometry).

Sources of the default geometries (checked where the text was reachable):

- UK round-top (Watts) hump: circular segment 3.7 m long, up to 100 mm high (TRL report 377,
  "the 'standard 3.7 metre long' circular profile hump which can be up to 100 mm high");
  75 mm is the usual height (TRL report 186: 75 mm humps, ramps 1:10-1:15). The UK
  Highways (Road Humps) Regulations 1999 allow 25-100 mm and a length of at least 0.9 m.
- Sinusoidal hump: Belgian Royal Decree of 3 May 2002, Annex 1: "verkeersdrempel" of length
  L = 4.80 m and maximum height T = 12 cm with a sinusoidal longitudinal profile. The
  Dutch CROW guideline ("Richtlijnen voor de toepassing van verkeersdrempels en -plateaus")
  builds humps from sinusoidal ramps: 12 cm with 2.40 m ramps for 30 km/h (total 4.80 m, the
  Belgian hump), 8 cm with 1.75 m ramps (30 km/h) or 3.0 m ramps (50 km/h), and plateaus.
  Both are written here as ramps `h sin^2(pi x / (2 a))` (zero slope where they meet the
  road and the plateau); without a plateau this is `h sin^2(pi x / L)`, the raised cosine.
  The decree's own formula is printed as an image in the copy consulted and could not be
  compared term by term; the table and figure it refers to show this raised-cosine shape.
- UK flat-top hump: 75 mm high, ramps 1:13, plateau at least 7 m (Leicestershire Highway
  Design Guide, after the 1999 Regulations).
- Trapezoid: the seed paper's hump, rising over a quarter of its width `s1`, flat over half
  of it and falling over the last quarter (`shared/SPEC.md`), as one hump.
- Rumble bars: 10-20 mm high, 0.1-0.4 m wide, often at converging spacing (road-authority
  delineation guides, collected in `shared/REALISM.md`); the defaults sit inside those
  ranges and are not one authority's standard.
"""

from __future__ import annotations

import abc
from typing import ClassVar

import equinox as eqx
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from ..core.validation import check_int, check_real, is_traced, to_real, to_static_real

__all__ = [
    "AbstractProfile",
    "FlatTop",
    "RoundTop",
    "RumbleBars",
    "Sinusoidal",
    "Trapezoid",
    "standard_profiles",
]

#: Accepted hump heights, m: above 0 (a zero hump is no hump), up to 0.3 m (three times
#: the UK legal maximum of 100 mm, enough for studies of bump stops and tall cushions).
HEIGHT_RANGE = (0.0, 0.3)
#: Accepted lengths of a hump or of its parts, m.
LENGTH_MAX = 50.0


def _f(x):
    return jnp.asarray(x, dtype=float)


def _check_height(name, h):
    check_real(name, h, lo=HEIGHT_RANGE[0], hi=HEIGHT_RANGE[1], lo_open=True, unit="m")


def _concrete(*values) -> bool:
    return not is_traced(*values)


def check_rounding(name: str, width, limit: float | None = None, bound: str = "") -> None:
    """Refuse a rounding width (m, a static option) that is not a Python float in
    `[0, limit]`, by name; `bound` says what the limit is ("s1/4"), None for no limit."""
    if is_traced(width):
        raise ValueError(f"{name} is a static option: give a Python float, not a traced value")
    check_real(name, width, lo=0.0, unit="m", scalar=True)
    if limit is not None and width > limit:
        raise ValueError(f"{name} = {width:g} m is outside the accepted range [0, {bound}] = "
                         f"[0, {limit:g}] m")


class AbstractProfile(eqx.Module):
    """One hump's longitudinal profile in its own coordinate `x` (m from its start).

    Subclasses give `length` (m, a field or a property), `height`, `integral` and `kinks`;
    the profile is zero for `x < 0` and `x > length`.
    """

    #: Number of slope jumps (static; the size of `kinks()`).
    n_kinks: ClassVar[int] = 0

    @abc.abstractmethod
    def height(self, x):
        """Height (m) and slope at local position `x` (m), both of the shape of `x`."""

    @abc.abstractmethod
    def integral(self, x):
        """`int_0^x z(x') dx'`, m^2, shape of `x` (constant, the area, beyond the hump)."""

    @abc.abstractmethod
    def kinks(self) -> Float[Array, " k"]:
        """Local positions (m) of the slope jumps, shape `(n_kinks,)`, sorted."""

    def kinks_at(self, origin) -> Float[Array, "... k"]:
        """Road positions (m) of the slope jumps of this hump laid from `origin` (m, any
        shape), shape `origin.shape + (n_kinks,)`."""
        return jnp.asarray(origin, dtype=float)[..., None] + self.kinks()

    def area(self) -> Float[Array, ""]:
        """Cross-section area of the hump, m^2 (the integral over its length)."""
        return self.integral(self.length)


def _table(x, h, a, w):
    """Linear ramps of length a up to height h, plateau w, ramps down: (z, dz, F)."""
    length = 2.0 * a + w
    xc = jnp.clip(x, 0.0, length)
    up = xc < a
    down = xc > a + w
    z = jnp.where(up, h * xc / a, jnp.where(down, h * (length - xc) / a, h))
    inside = (x > 0.0) & (x < length)
    dz = jnp.where(inside, jnp.where(up, h / a, jnp.where(down, -h / a, 0.0)), 0.0)
    z = jnp.where(inside, z, 0.0)
    # Antiderivative, piecewise: rise, plateau, fall (by symmetry with the rise).
    area = h * (a + w)
    f_up = 0.5 * h * xc**2 / a
    f_plateau = 0.5 * h * a + h * (xc - a)
    rest = length - xc
    f_down = area - 0.5 * h * rest**2 / a
    f = jnp.where(up, f_up, jnp.where(down, f_down, f_plateau))
    return z, dz, f


def _table_kinks(a, w):
    return jnp.stack([jnp.zeros_like(a), a, a + w, 2.0 * a + w])


class RoundTop(AbstractProfile):
    """Circular round-top ("Watts") hump: a circular segment of chord `length` and height `h`.

    The circle's radius is `R = (length^2 / 4 + h^2) / (2 h)`, so that
    `z(x) = sqrt(R^2 - u^2) - (R - h)` with `u = x - length / 2`. The slope jumps at both ends
    (from 0 to `+-length / 2 / sqrt(R^2 - length^2 / 4)`, 0.081 for 3.7 m x 75 mm).
    Defaults: UK standard 3.7 m long (TRL report 377), 75 mm high (TRL report 186).

    Attributes:
        h: height, m, in (0, 0.3] and below `length / 2` (a segment is at most a half circle).
        length: chord length along the road, m, in (0, 50].

    Example:
        >>> import jaxhump
        >>> hump = jaxhump.RoundTop()
        >>> z, slope = hump.height(1.85)
        >>> round(float(z), 4), round(float(hump.radius), 2)
        (0.075, 22.85)
    """

    h: Float[Array, ""] = eqx.field(default=0.075, converter=_f)
    length: Float[Array, ""] = eqx.field(default=3.7, converter=_f)
    n_kinks: ClassVar[int] = 2

    def __check_init__(self):
        _check_height("RoundTop.h", self.h)
        check_real("RoundTop.length", self.length, lo=0.0, hi=LENGTH_MAX, lo_open=True,
                   unit="m")
        if _concrete(self.h, self.length) and np.any(
            np.asarray(self.h) >= 0.5 * np.asarray(self.length)
        ):
            raise ValueError(
                f"RoundTop.h = {np.asarray(self.h):g} m is outside the accepted range "
                f"(0, length / 2) = (0, {0.5 * np.asarray(self.length):g}) m: a circular "
                f"segment is at most a half circle"
            )

    @property
    def radius(self) -> Float[Array, ""]:
        """Radius of the circle, m."""
        return (0.25 * self.length**2 + self.h**2) / (2.0 * self.h)

    def height(self, x):
        """Height (m) and slope at local position `x` (m), shapes of `x`."""
        half = 0.5 * self.length
        r = self.radius
        u = jnp.clip(x, 0.0, self.length) - half
        root = jnp.sqrt(r * r - u * u)
        # h - u^2 / (R + root) is sqrt(R^2 - u^2) - (R - h) without the cancellation.
        z = self.h - u * u / (r + root)
        inside = (x > 0.0) & (x < self.length)
        return jnp.where(inside, z, 0.0), jnp.where(inside, -u / root, 0.0)

    def integral(self, x):
        """`int_0^x z dx'`, m^2 (closed form of the circle's area), shape of `x`."""
        half = 0.5 * self.length
        r = self.radius

        def g(u):
            circle = 0.5 * (u * jnp.sqrt(r * r - u * u) + r * r * jnp.arcsin(u / r))
            return circle - (r - self.h) * u

        u = jnp.clip(x, 0.0, self.length) - half
        return g(u) - g(-half)

    def kinks(self):
        """The two ends, m (local)."""
        return jnp.stack([jnp.zeros_like(self.length), self.length])


class Sinusoidal(AbstractProfile):
    """Sinusoidal hump: ramps `h sin^2(pi x / (2 ramp))`, an optional plateau, ramps down.

    The slope is continuous everywhere (zero where a ramp meets the road or the plateau), so
    the profile has no kinks. Without a plateau it is `h sin^2(pi x / L)`, `L = 2 ramp`.
    Defaults: the Belgian hump (Royal Decree of 3 May 2002, Annex 1), L = 4.80 m, 12 cm,
    which is also CROW's 30 km/h hump of 12 cm (ramps of 2.40 m). CROW's 8 cm humps:
    `Sinusoidal(h=0.08, ramp=1.75)` (30 km/h) and `Sinusoidal(h=0.08, ramp=3.0)` (50 km/h).

    Attributes:
        h: height, m, in (0, 0.3].
        ramp: length of each ramp, m, in (0, 50].
        plateau: length of the flat top, m, in [0, 50].

    Example:
        >>> import jaxhump
        >>> hump = jaxhump.Sinusoidal()
        >>> float(hump.length), round(float(hump.height(1.2)[0]), 4)   # h sin^2(pi / 4) = h / 2
        (4.8, 0.06)
    """

    h: Float[Array, ""] = eqx.field(default=0.12, converter=_f)
    ramp: Float[Array, ""] = eqx.field(default=2.4, converter=_f)
    plateau: Float[Array, ""] = eqx.field(default=0.0, converter=_f)

    def __check_init__(self):
        _check_height("Sinusoidal.h", self.h)
        check_real("Sinusoidal.ramp", self.ramp, lo=0.0, hi=LENGTH_MAX, lo_open=True, unit="m")
        check_real("Sinusoidal.plateau", self.plateau, lo=0.0, hi=LENGTH_MAX, unit="m")

    @property
    def length(self):
        return 2.0 * self.ramp + self.plateau

    def height(self, x):
        """Height (m) and slope at local position `x` (m), shapes of `x`."""
        a, w, h = self.ramp, self.plateau, self.h
        length = self.length
        xc = jnp.clip(x, 0.0, length)
        # Distance into the nearer ramp, 0..a (a on the plateau).
        up = xc < a
        down = xc > a + w
        d = jnp.where(up, xc, jnp.where(down, length - xc, a))
        k = jnp.pi / (2.0 * a)
        z = h * jnp.sin(k * d) ** 2
        slope = h * k * jnp.sin(2.0 * k * d)
        slope = jnp.where(up, slope, jnp.where(down, -slope, 0.0))
        inside = (x > 0.0) & (x < length)
        return jnp.where(inside, z, 0.0), jnp.where(inside, slope, 0.0)

    def integral(self, x):
        """`int_0^x z dx'`, m^2, shape of `x`."""
        a, w, h = self.ramp, self.plateau, self.h
        length = self.length
        xc = jnp.clip(x, 0.0, length)

        def rise(d):  # int_0^d h sin^2(pi s / (2a)) ds
            return h * (0.5 * d - a / (2.0 * jnp.pi) * jnp.sin(jnp.pi * d / a))

        area = h * (a + w)
        up = xc < a
        down = xc > a + w
        return jnp.where(
            up, rise(xc), jnp.where(down, area - rise(length - xc), 0.5 * h * a + h * (xc - a))
        )

    def kinks(self):
        """None: the slope is continuous. Shape (0,)."""
        return jnp.zeros((0,), dtype=float)


class FlatTop(AbstractProfile):
    """Flat-top hump (speed table): linear ramps of length `ramp` to a plateau of height `h`.

    Four slope jumps: the foot and the top of each ramp. Defaults: UK flat-top hump, 75 mm,
    ramps 1:13 (0.975 m), plateau 7 m (Leicestershire Highway Design Guide). Give the ramp by
    its gradient with `FlatTop.from_gradient(h, 1 / 13, plateau)`.

    Attributes:
        h: height, m, in (0, 0.3].
        ramp: length of each ramp along the road, m, in [h, 50]: a ramp steeper than 1:1 is
            a step, which a point-contact tyre cannot follow.
        plateau: length of the flat top, m, in [0, 50].

    Example:
        >>> import jaxhump
        >>> table = jaxhump.FlatTop()
        >>> round(float(table.length), 3), round(float(table.height(0.5)[1]), 4)  # slope 1/13
        (8.95, 0.0769)
    """

    h: Float[Array, ""] = eqx.field(default=0.075, converter=_f)
    ramp: Float[Array, ""] = eqx.field(default=0.975, converter=_f)
    plateau: Float[Array, ""] = eqx.field(default=7.0, converter=_f)
    n_kinks: ClassVar[int] = 4

    def __check_init__(self):
        _check_height("FlatTop.h", self.h)
        check_real("FlatTop.plateau", self.plateau, lo=0.0, hi=LENGTH_MAX, unit="m")
        lo = float(np.max(np.asarray(self.h))) if _concrete(self.h) else 0.0
        check_real("FlatTop.ramp", self.ramp, lo=lo, hi=LENGTH_MAX, unit="m")

    @classmethod
    def from_gradient(cls, h=0.075, gradient=1.0 / 13.0, plateau=7.0) -> "FlatTop":
        """A table from its ramp gradient (rise over run, e.g. 1/13), in (0, 1].

        Example:
            >>> import jaxhump
            >>> round(float(jaxhump.FlatTop.from_gradient(0.1, 1 / 10, 3.0).ramp), 3)
            1.0
        """
        check_real("FlatTop gradient", gradient, lo=0.0, hi=1.0, lo_open=True)
        return cls(h=h, ramp=jnp.asarray(h, dtype=float) / gradient, plateau=plateau)

    @property
    def length(self):
        return 2.0 * self.ramp + self.plateau

    def height(self, x):
        """Height (m) and slope at local position `x` (m), shapes of `x`."""
        z, dz, _ = _table(x, self.h, self.ramp, self.plateau)
        return z, dz

    def integral(self, x):
        """`int_0^x z dx'`, m^2, shape of `x`."""
        return _table(x, self.h, self.ramp, self.plateau)[2]

    def kinks(self):
        """Foot and top of each ramp, m (local), shape (4,)."""
        return _table_kinks(self.ramp, self.plateau)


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


def _ramp_integral(x, w: float):
    """`int_-inf^x ramp(x') dx'` of `_ramp`: x^2 / 2 (+ w^2 / 40 past the rounding, the
    parabolic bump's variance w^2 / 20 over two), and `w^2 (tau^4 / 4 - tau^5 / 10)` within."""
    if w == 0.0:
        return 0.5 * jnp.maximum(x, 0.0) ** 2
    tau = jnp.clip(x / w + 0.5, 0.0, 1.0)
    inner = w * w * (0.25 * tau**4 - 0.1 * tau**5)
    return jnp.where(x >= 0.5 * w, 0.5 * x * x + w * w / 40.0, inner)


class Trapezoid(AbstractProfile):
    """The seed paper's trapezoidal hump: rises over `s1 / 4`, flat over `s1 / 2` (eqs. 1-4).

    One period of the seed's road without its roughness sine; `Street.seed` repeats it.
    Written as the seed writes it, four ramps `h / a (r(x) - r(x - a) - r(x - s1 + a) +
    r(x - s1))` with `a = s1 / 4`. With `corner_width` > 0 each ramp `r` is `max(x, 0)`
    convolved with a parabolic bump of that width: the corners are rounded, the height is
    C2 and smooth in `h` and `s1`, which gradients with respect to the layout need, and the
    hump reaches `corner_width / 2` beyond `[0, s1]`. Defaults: the seed's `h = 0.02 m`,
    `s1 = 0.5 m`, exact corners.

    Attributes:
        h: height, m, in [0, 0.3] (0: a flat road, the seed's linear checks).
        s1: hump width along the road, m, in (0, 50] (the seed's Table 2 goes down to
            0.05 m at 20 mm: ramps steeper than 1:1 are the seed's, not a street's).
        corner_width: rounding of the corners, m (static), in [0, s1 / 4].

    Example:
        >>> import jaxhump
        >>> float(jaxhump.Trapezoid().height(0.25)[0])
        0.02
    """

    h: Float[Array, ""] = eqx.field(default=0.02, converter=to_real)
    s1: Float[Array, ""] = eqx.field(default=0.5, converter=to_real)
    corner_width: float = eqx.field(default=0.0, static=True, converter=to_static_real)

    def __check_init__(self):
        check_real("Trapezoid.h", self.h, lo=HEIGHT_RANGE[0], hi=HEIGHT_RANGE[1], unit="m")
        check_real("Trapezoid.s1", self.s1, lo=0.0, hi=LENGTH_MAX, lo_open=True, unit="m")
        limit = float(np.min(np.asarray(self.s1))) / 4.0 if _concrete(self.s1) else None
        check_rounding("Trapezoid.corner_width", self.corner_width, limit, "s1/4")

    @property
    def n_kinks(self) -> int:
        """The four corners, or none when they are rounded (static)."""
        return 4 if self.corner_width == 0.0 else 0

    @property
    def length(self):
        return self.s1

    def _ramps(self, x, fn):
        a = 0.25 * self.s1
        return [fn(x, self.corner_width), fn(x - a, self.corner_width),
                fn(x - (self.s1 - a), self.corner_width), fn(x - self.s1, self.corner_width)]

    def height(self, x):
        """Height (m) and slope at local position `x` (m), shapes of `x`."""
        a = 0.25 * self.s1
        (r0, d0), (r1, d1), (r2, d2), (r3, d3) = self._ramps(x, _ramp)
        return self.h / a * (r0 - r1 - r2 + r3), self.h / a * (d0 - d1 - d2 + d3)

    def integral(self, x):
        """`int_0^x z dx'`, m^2, shape of `x` (from the rounding's start, `-corner_width / 2`)."""
        a = 0.25 * self.s1
        f0, f1, f2, f3 = self._ramps(x, _ramp_integral)
        return self.h / a * (f0 - f1 - f2 + f3)

    def kinks(self):
        """The four corners, m (local), shape (4,); none (shape (0,)) when rounded."""
        return self.kinks_at(jnp.zeros(()))

    def kinks_at(self, origin):
        """The corners of the hump laid from `origin` (m), shape `origin.shape + (4,)`
        (`(0,)` when rounded), each measured from `origin + s1` or `origin` as the seed's
        eq. 2 does."""
        o = jnp.asarray(origin, dtype=float)
        if self.corner_width > 0.0:
            return jnp.zeros(o.shape + (0,), dtype=float)
        a = 0.25 * self.s1
        return jnp.stack([o, o + a, o + self.s1 - a, o + self.s1], axis=-1)


class RumbleBars(AbstractProfile):
    """A group of narrow transverse bars: each a flat bar of height `h` with bevelled edges.

    Bar `i` starts at `starts[i]` (m, local): 0 for the first, then the cumulative sum of
    `pitch` (start-to-start spacing; one value, or one per gap for a converging pattern).
    Each bar rises over `bevel`, stays flat and falls over `bevel` (four kinks per bar).

    Attributes:
        n_bars: number of bars (static), >= 1.
        h: bar height, m, in (0, 0.3] (typically 10-20 mm).
        width: bar width along the road, m, in (0, 50] (typically 0.1-0.4 m).
        pitch: start-to-start spacing, m: a scalar or shape `(n_bars - 1,)`, each at least
            `width` (bars may touch but not overlap).
        bevel: length of each bevelled edge, m, in [h, width / 2].

    Example:
        >>> import jaxhump
        >>> bars = jaxhump.RumbleBars(n_bars=3, pitch=1.0)
        >>> [float(s) for s in bars.starts], round(float(bars.length), 3)
        ([0.0, 1.0, 2.0], 2.3)
    """

    n_bars: int = eqx.field(default=6, static=True)
    h: Float[Array, ""] = eqx.field(default=0.015, converter=_f)
    width: Float[Array, ""] = eqx.field(default=0.3, converter=_f)
    pitch: Float[Array, "..."] = eqx.field(default=1.5, converter=_f)
    bevel: Float[Array, ""] = eqx.field(default=0.02, converter=_f)

    def __check_init__(self):
        check_int("RumbleBars.n_bars", self.n_bars, 1)
        _check_height("RumbleBars.h", self.h)
        if _concrete(self.h, self.width, self.bevel, self.pitch):
            check_real("RumbleBars.width", self.width, lo=0.0, hi=LENGTH_MAX, lo_open=True,
                       unit="m")
            check_real("RumbleBars.bevel", self.bevel, lo=float(self.h),
                       hi=0.5 * float(self.width), unit="m")
            pitch = np.asarray(self.pitch)
            if pitch.ndim not in (0, 1) or (pitch.ndim == 1
                                            and pitch.shape[0] != self.n_bars - 1):
                raise ValueError(
                    f"RumbleBars.pitch must be a scalar or have shape ({self.n_bars - 1},) "
                    f"(one per gap), got shape {pitch.shape}"
                )
            check_real("RumbleBars.pitch", pitch, lo=float(self.width), hi=LENGTH_MAX,
                       unit="m")

    @property
    def n_kinks(self) -> int:
        """Four slope jumps per bar (static)."""
        return 4 * self.n_bars

    @property
    def starts(self) -> Float[Array, " n_bars"]:
        """Local start of each bar, m, shape `(n_bars,)`."""
        gaps = jnp.broadcast_to(self.pitch, (self.n_bars - 1,))
        return jnp.concatenate([jnp.zeros((1,)), jnp.cumsum(gaps)])

    @property
    def length(self):
        return self.starts[-1] + self.width

    def _bars(self, x):
        xs = jnp.asarray(x, dtype=float)[..., None] - self.starts
        return _table(xs, self.h, self.bevel, self.width - 2.0 * self.bevel)

    def height(self, x):
        """Height (m) and slope at local position `x` (m), shapes of `x`."""
        z, dz, _ = self._bars(x)
        return z.sum(-1), dz.sum(-1)

    def integral(self, x):
        """`int_0^x z dx'`, m^2, shape of `x`."""
        return self._bars(x)[2].sum(-1)

    def kinks(self):
        """Four corners per bar, m (local), shape `(4 n_bars,)`, sorted."""
        corners = _table_kinks(self.bevel, self.width - 2.0 * self.bevel)
        return (self.starts[:, None] + corners[None, :]).reshape(-1)


def standard_profiles() -> dict[str, AbstractProfile]:
    """The standard profiles with their national-practice defaults, by name.

    Example:
        >>> import jaxhump
        >>> sorted(jaxhump.standard_profiles())[:2]
        ['flat-top', 'round-top']
    """
    return {
        "round-top": RoundTop(),
        "sinusoidal": Sinusoidal(),
        "flat-top": FlatTop(),
        "trapezoid": Trapezoid(),
        "rumble-bars": RumbleBars(),
    }
