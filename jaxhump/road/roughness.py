"""The seed's roughness sine (seed eq. 1's second term) as an overlay of a periodic street.

`z_r(p) = A sin(2 pi sigma p / s)` over the hump zone of a street that repeats every `s`
metres (`Street.period_length`), zero outside it: `sigma` waves per hump period, so that a
whole `sigma` keeps the road periodic with the humps. The zone's edges are sharp, or
smoothed over `edge_width` by a C2 step, since the sine is not zero there in general.
"""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp
from jaxtyping import Array, Float

from ..core.trig import computed_once, sincos
from ..core.validation import check_real, to_real, to_static_real
from .profiles import check_rounding

__all__ = ["Roughness"]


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


class Roughness(eqx.Module):
    """A sine of `sigma` waves per hump period over a periodic street's zone (seed eq. 1).

    Attributes:
        A: amplitude, m, >= 0 (the seed: 1.5 mm).
        sigma: waves per hump period, > 0 (the seed's `f2 = sigma f1`, 10); a whole number
            keeps the road periodic with the humps.
        edge_width: width over which the zone's start and end are smoothed, m (static,
            >= 0; 0 is the seed's sharp zone).

    Example:
        >>> import jaxhump
        >>> r = jaxhump.Roughness(A=0.001, sigma=2.0)
        >>> z, _, _ = r.height(0.125, start=0.0, end=None, period=1.0)
        >>> round(float(z), 6)
        0.001
    """

    A: Float[Array, ""] = eqx.field(default=0.0015, converter=to_real)
    sigma: Float[Array, ""] = eqx.field(default=10.0, converter=to_real)
    edge_width: float = eqx.field(default=0.0, static=True, converter=to_static_real)

    def __check_init__(self):
        check_real("Roughness.A", self.A, lo=0.0, unit="m", scalar=True)
        check_real("Roughness.sigma", self.sigma, lo=0.0, lo_open=True, scalar=True)
        check_rounding("Roughness.edge_width", self.edge_width)

    @property
    def whole(self) -> bool:
        """Whether `sigma` is a whole number (the sine repeats with the humps); concrete."""
        return float(self.sigma).is_integer()

    def height(self, p, start, end, period):
        """The overlay at road position `p` (m) over the zone `[start, end]` (m; `end` None
        for an endless zone) of a street of hump period `period` (m).

        Returns:
            `(z, env dz_sine, d env * sine)`: the height (m) and its slope in two parts, the
            sine's slope under the zone's envelope and the envelope's slope times the sine,
            shapes of `p`.
        """
        w = self.edge_width
        env, denv = _step(p - start, w)
        if end is not None:
            e_end, de_end = _step(p - end, w)
            env, denv = env * (1.0 - e_end), denv * (1.0 - e_end) - env * de_end
        phase = 2.0 * jnp.pi * self.sigma / period
        sin_p, cos_p = computed_once(sincos(phase * (p - start)))  # vectorised, stored once
        sine = self.A * sin_p
        dsine = self.A * phase * cos_p
        return env * sine, env * dsine, denv * sine
