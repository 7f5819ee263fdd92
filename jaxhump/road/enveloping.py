"""Tyre enveloping: the effective road input a tyre of finite contact length feels.

A point-contact tyre follows the road height under the wheel centre. A real tyre envelops
obstacles shorter than its contact patch (about 0.15-0.25 m for a car, `2 sqrt(2 R0 delta)`
with `R0` the radius and `delta` the static deflection): it is lifted earlier, by less and
over a longer distance than the point would be. Both models here are computed in space (they
depend on the road geometry only, never on the speed) and are differentiable in the hump
geometry, so the vector field sees `z_eff(p)` and `v dz_eff/dp` as it would see the road.

- `MovingAverage(length)`: the two-point follower / moving average over a base `length`,
  `z_eff(p) = (1/l) int_{p-l/2}^{p+l/2} z`, exact through each profile's closed-form
  antiderivative; its slope is `(z(p + l/2) - z(p - l/2)) / l`. The IRI quarter-car uses a
  0.25 m moving average for the same purpose (Sayers, TRR 1501).
- `TandemCam(...)`: the tandem elliptical-cam model of Schmeitz (PhD thesis, TU Delft, 2004;
  Pacejka, "Tyre and Vehicle Dynamics", ch. 10): a cam `(x/a_e)^c_e + (z/b_e)^c_e = 1` is
  lowered onto the road at two points `l_s` apart; the effective height is the mean of the
  two cam heights. The cam height is the maximum over cam abscissae of road height plus cam
  contour, taken here over a fixed grid of abscissae plus the profile's kinks (so convex
  corners, where the contact sticks, are exact); the grid's error is measured in the tests
  and stated on the class.

Both add up over humps that are further apart than their reach (a moving average is linear;
a cam touches one hump at a time), which is why `Street` refuses a reach longer than the
hump spacing.
"""

from __future__ import annotations

import abc

import equinox as eqx
import jax.numpy as jnp
from jaxtyping import Array, Float

from ..core.validation import check_int, check_real
from .profiles import AbstractProfile

__all__ = ["AbstractEnveloping", "MovingAverage", "TandemCam"]


def _f(x):
    return jnp.asarray(x, dtype=float)


class AbstractEnveloping(eqx.Module):
    """A tyre-enveloping model: the effective height and slope of one profile."""

    @abc.abstractmethod
    def apply(self, profile: AbstractProfile, x):
        """Effective height (m) and slope at local position `x` (m) of `profile`."""

    @property
    @abc.abstractmethod
    def reach(self) -> float:
        """Length of road (m) that the effective input at one point depends on."""


class MovingAverage(AbstractEnveloping):
    """Moving average of the road over a base `length` (two-point follower), exact.

    Over a hump much longer than `length` the effective input equals the point input up to
    `length^2 / 24` times the profile's curvature; over an obstacle shorter than `length`
    it is spread over `obstacle + length` and its peak is at most `area / length`.

    Attributes:
        length: base length, m, in (0, 1] (a car tyre's contact length is 0.15-0.25 m;
            the IRI uses 0.25 m).

    Example:
        >>> import jaxhump
        >>> cleat = jaxhump.FlatTop(h=0.02, ramp=0.02, plateau=0.06)      # 0.1 m long
        >>> z, _ = jaxhump.MovingAverage(0.2).apply(cleat, 0.05)
        >>> round(float(z), 4)                                           # area / length
        0.008
    """

    length: Float[Array, ""] = eqx.field(default=0.2, converter=_f)

    def __check_init__(self):
        check_real("MovingAverage.length", self.length, lo=0.0, hi=1.0, lo_open=True, unit="m")

    @property
    def reach(self) -> float:
        return self.length

    def apply(self, profile: AbstractProfile, x):
        """Effective height (m) and slope at local position `x` (m), shapes of `x`."""
        half = 0.5 * self.length
        z = (profile.integral(x + half) - profile.integral(x - half)) / self.length
        dz = (profile.height(x + half)[0] - profile.height(x - half)[0]) / self.length
        return z, dz


class TandemCam(AbstractEnveloping):
    """Tandem elliptical cams (Schmeitz 2004; Pacejka, ch. 10), sampled on a fixed grid.

    A super-elliptical cam `(x/a_e)^c_e + (z/b_e)^c_e = 1` is lowered onto the road; its
    lowest point then sits at `w(X) = max_x [z(X + x) - b_e + b_e (1 - |x/a_e|^c_e)^(1/c_e)]`
    for `|x| <= a_e`. Two cams `l_s` apart give the effective height
    `(w(X + l_s/2) + w(X - l_s/2)) / 2` and its slope, the mean of the two cams' slopes (the
    exact derivative of that height, so that the vector field's input and its time
    derivative agree; Schmeitz's effective plane angle `(w_f - w_r) / l_s` is not used by a
    model without longitudinal tyre forces).

    The maximum is taken over `n_points` abscissae evenly spread over `[-a_e, a_e]` plus the
    profile's kinks that fall under the cam (where contact sticks on convex corners, so
    those are exact). Against 20001 abscissae the default 401 points are within 2e-5 m on
    the standard profiles and a 20 mm cleat (measured: at most 1.7e-6 m), and on a straight
    1:20 ramp within 4.8e-7 m of the exact maximum (`tests/test_enveloping.py`). On a
    sloped road the cam's contact moves uphill, so its height sits above the road by
    about `b_e s^2 / 2`-like amounts (1.6e-4 m on a 1:20 ramp): a property of the model.

    Parameters from the Magic Formula `.tir` `[CONTACT_PATCH]` section: `ELLIPS_LENGTH`,
    `ELLIPS_HEIGHT` and `ELLIPS_ORDER` scale the cam (`a_e = ELLIPS_LENGTH * R0`,
    `b_e = ELLIPS_HEIGHT * R0`, `c_e = ELLIPS_ORDER`) and `ELLIPS_SHIFT` the distance between
    the cams (`l_s = ELLIPS_SHIFT * a`, `a` the half contact length); this normalisation is
    the one of Schmeitz's thesis as recalled from Pacejka's book and was not checked against
    the text. The defaults (R0 = 0.3 m, a = 0.1 m, ELLIPS_SHIFT = 0.8, ELLIPS_LENGTH = 1,
    ELLIPS_HEIGHT = 1, ELLIPS_ORDER = 1.8) are the values of the example MF-Swift tyre
    property files found in public parsers.

    Attributes:
        semi_length: `a_e`, m, in (0, 1].
        semi_height: `b_e`, m, in (0, 1].
        order: `c_e`, in [1, 10].
        shift: `l_s`, distance between the two cams, m, in [0, 1].
        n_points: abscissae of the sampled maximum (static, odd so that 0 is one), >= 3.

    Example:
        >>> import jaxhump
        >>> cam = jaxhump.TandemCam()
        >>> round(float(cam.apply(jaxhump.RoundTop(), 1.85)[0]), 4)      # on a long hump's top
        0.075
    """

    semi_length: Float[Array, ""] = eqx.field(default=0.3, converter=_f)
    semi_height: Float[Array, ""] = eqx.field(default=0.3, converter=_f)
    order: Float[Array, ""] = eqx.field(default=1.8, converter=_f)
    shift: Float[Array, ""] = eqx.field(default=0.08, converter=_f)
    n_points: int = eqx.field(default=401, static=True)

    def __check_init__(self):
        check_real("TandemCam.semi_length", self.semi_length, lo=0.0, hi=1.0, lo_open=True,
                   unit="m")
        check_real("TandemCam.semi_height", self.semi_height, lo=0.0, hi=1.0, lo_open=True,
                   unit="m")
        check_real("TandemCam.order", self.order, lo=1.0, hi=10.0)
        check_real("TandemCam.shift", self.shift, lo=0.0, hi=1.0, unit="m")
        check_int("TandemCam.n_points", self.n_points, 3)
        if self.n_points % 2 == 0:
            raise ValueError(
                f"TandemCam.n_points = {self.n_points} must be odd (the grid then holds the "
                f"cam's lowest point)"
            )

    @classmethod
    def from_tir(cls, unloaded_radius=0.3, half_contact_length=0.1, ellips_shift=0.8,
                 ellips_length=1.0, ellips_height=1.0, ellips_order=1.8, **kwargs):
        """Cams from a `.tir` file's `[CONTACT_PATCH]` values and the tyre's size.

        Args:
            unloaded_radius: `R0`, m.
            half_contact_length: `a`, m.
            ellips_shift, ellips_length, ellips_height, ellips_order: the `.tir` values.
            **kwargs: `n_points`.

        Example:
            >>> import jaxhump
            >>> round(float(jaxhump.TandemCam.from_tir(0.31, 0.09).shift), 3)
            0.072
        """
        check_real("unloaded_radius", unloaded_radius, lo=0.0, hi=1.0, lo_open=True, unit="m")
        check_real("half_contact_length", half_contact_length, lo=0.0, hi=1.0, lo_open=True,
                   unit="m")
        return cls(semi_length=ellips_length * unloaded_radius,
                   semi_height=ellips_height * unloaded_radius, order=ellips_order,
                   shift=ellips_shift * half_contact_length, **kwargs)

    @property
    def reach(self) -> float:
        return 2.0 * self.semi_length + self.shift

    def _contour(self, x):
        # Cam contour below its centre, relative to its lowest point (<= 0), at abscissae x.
        u = jnp.clip(jnp.abs(x) / self.semi_length, 0.0, 1.0)
        inner = jnp.maximum(1.0 - u**self.order, 0.0)
        safe = jnp.where(inner > 0.0, inner, 1.0)
        root = jnp.where(inner > 0.0, safe ** (1.0 / self.order), 0.0)
        return self.semi_height * (root - 1.0)

    def _contour_slope(self, x):
        u = jnp.clip(jnp.abs(x) / self.semi_length, 0.0, 1.0)
        inner = jnp.maximum(1.0 - u**self.order, 1e-12)
        safe_u = jnp.where(u > 0.0, u, 1.0)
        power = jnp.where(u > 0.0, safe_u ** (self.order - 1.0), 0.0)
        return (-self.semi_height / self.semi_length * jnp.sign(x) * power
                * inner ** (1.0 / self.order - 1.0))

    def cam_height(self, profile: AbstractProfile, x):
        """Height (m) and slope of one cam's lowest point at local position `x` (m).

        The slope is the exact derivative of the sampled maximum: the road's slope where a
        grid abscissa touches, minus the contour's slope where a kink touches.
        """
        x = jnp.asarray(x, dtype=float)
        grid = self.semi_length * jnp.linspace(-1.0, 1.0, self.n_points)
        grid = jnp.broadcast_to(grid, x.shape + grid.shape)
        z, dz = profile.height(x[..., None] + grid)
        value = z + self._contour(grid)
        slope = dz
        kinks = profile.kinks()
        if kinks.shape[0] > 0:
            off = kinks - x[..., None]
            under = jnp.abs(off) <= self.semi_length
            off = jnp.where(under, off, 0.0)
            zk, _ = profile.height(x[..., None] + off)
            vk = jnp.where(under, zk + self._contour(off), -jnp.inf)
            value = jnp.concatenate([value, vk], axis=-1)
            slope = jnp.concatenate([slope, -self._contour_slope(off)], axis=-1)
        best = jnp.argmax(value, axis=-1)[..., None]
        w = jnp.take_along_axis(value, best, axis=-1)[..., 0]
        return w, jnp.take_along_axis(slope, best, axis=-1)[..., 0]

    def apply(self, profile: AbstractProfile, x):
        """Effective height (m) and slope at local position `x` (m), shapes of `x`."""
        half = 0.5 * self.shift
        w_f, s_f = self.cam_height(profile, jnp.asarray(x, dtype=float) + half)
        w_r, s_r = self.cam_height(profile, jnp.asarray(x, dtype=float) - half)
        return 0.5 * (w_f + w_r), 0.5 * (s_f + s_r)
