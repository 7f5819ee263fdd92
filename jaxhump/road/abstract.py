"""What every road gives the vehicle models and solvers (`AbstractRoad`).

A road is a height profile in space and the way the vehicle's wheels travel over it: the
vector field asks it for the input under each wheel, the step-size control for the times the
input's slope jumps.
"""

from __future__ import annotations

import abc
import dataclasses
import math

import equinox as eqx
import jax.numpy as jnp

__all__ = ["AbstractRoad", "hump_count_bound"]


def hump_count_bound(speed, t0, t1, s, wheelbase) -> int:
    """How many humps of period `s` (m) a wheel list must hold over `[t0, t1]` (s) at `speed`.

    The list starts one wheelbase behind the front wheel (the lagging rear wheel) and must
    reach one wheelbase ahead of it (the leading rear wheel of `rear_wheel="seed"`), hence
    twice the wheelbase (m). Rounded up to a power of two: it sets an array size, so nearby
    speeds share a trace. All arguments concrete floats; returns a Python int.
    """
    need = int(math.ceil(speed * (t1 - t0) / s + 2.0 * wheelbase / s)) + 3
    return 1 << (need - 1).bit_length()


class AbstractRoad(eqx.Module):
    """What the vector field and the solvers ask of a road: every road implements this.

    A road is a height profile in space, `z(p)` with `p` the road position in metres, and the
    way the vehicle's wheels travel over it. The vector field only calls `wheel_inputs`;
    the step-size control only calls `kink_times` and `humps_bound`. Subclasses are
    equinox modules whose array fields are differentiable and whose discrete options are
    static.
    """

    @abc.abstractmethod
    def height(self, p):
        """Road height (m) and slope (dimensionless) at road position `p` (m), shapes of `p`."""

    @abc.abstractmethod
    def wheel_inputs(self, t, speed, wheelbase):
        """Road displacement under each wheel and its exact time derivative.

        Args:
            t: time, s.
            speed: forward speed, m/s.
            wheelbase: `l_f + l_r`, m.

        Returns:
            `(x_fd, xdot_fd, x_rd, xdot_rd)` in m and m/s.
        """

    def inputs_at(self, t, speed, along, across=None):
        """Road displacement and its exact time derivative under any set of wheels.

        Args:
            t: time, s.
            speed: forward speed, m/s.
            along: each wheel's distance behind the front wheel, m, a sequence of `n`
                (the front wheel 0).
            across: each wheel's distance left of the vehicle's centre line, m, or None
                (on it); a road without lateral extent (full-width humps) reads none.

        Returns:
            `(z, zdot)`, m and m/s, shapes `t.shape + (n,)`. The default serves one wheel or
            two (the front one and one `along[-1]` behind it) from `wheel_inputs`; a road
            for more wheels overrides it.
        """
        del across
        z_f, zd_f, z_r, zd_r = self.wheel_inputs(t, speed, along[-1])
        if len(along) == 1:
            return z_f[..., None], zd_f[..., None]
        if len(along) == 2:
            return jnp.stack([z_f, z_r], axis=-1), jnp.stack([zd_f, zd_r], axis=-1)
        raise TypeError(f"{type(self).__name__} gives the inputs of two wheels "
                        f"(wheel_inputs); {len(along)} wheels need its inputs_at")

    @abc.abstractmethod
    def kink_times(self, speed, wheelbase, t0, t1, max_humps: int):
        """Times in [t0, t1] (s) where the input's slope jumps, sorted, `+inf`-padded.

        The array's size is static and may only depend on `max_humps` (a Python int from
        `humps_bound`). A road without kinks returns an empty array.
        """

    @property
    @abc.abstractmethod
    def has_kinks(self) -> bool:
        """Whether the input has slope jumps worth telling the step-size controller (static)."""

    def humps_bound(self, speed, wheelbase, t0, t1) -> int:
        """A bound on the humps (kink groups) one wheel meets in `[t0, t1]`, a Python int.

        It sizes the array `kink_times` returns, so it must come from concrete values: the
        largest speed (m/s), the largest wheelbase (m) and the span's ends (s). Listing
        fewer kinks than the road has only costs rejected steps, never accuracy. The default
        is 0 (list none); a road with kinks should override it.
        """
        del speed, wheelbase, t0, t1
        return 0

    @property
    def is_periodic(self) -> bool:
        """Whether the input repeats with `hump_period`, so that a Poincare (stroboscopic)
        map is defined (static). Default False; speed scans refuse such a road."""
        return False

    def hump_period(self, speed):
        """Time between two repetitions of the input, s, at `speed` (m/s); periodic roads only."""
        raise TypeError(f"{type(self).__name__} does not repeat: it has no hump period")

    def steady_periods(self, wheelbase: float) -> tuple[float, float] | None:
        """Hump periods over which the input is one and the same function of the phase.

        Period `k` is `[phase_origin + k T, phase_origin + (k + 1) T]`. A fixed-step scan
        evaluates the input once for such periods instead of once per period. Called on
        the host with a concrete road.

        Args:
            wheelbase: `l_f + l_r`, m.

        Returns:
            `(k_lo, k_hi)`, both included (`k_hi` may be inf), or None (the default) when
            the input is not known to repeat exactly.
        """
        del wheelbase
        return None

    @property
    def phase_origin(self):
        """Time at which the periodic input's phase is zero, s (the Poincare times are
        `phase_origin + k hump_period`); periodic roads only."""
        raise TypeError(f"{type(self).__name__} does not repeat: it has no phase origin")

    def for_passage(self, t_on=None, n_humps=None, zone_length=None) -> AbstractRoad:
        """The road of one passage (`jaxhump.passage`, `comfort_vs_speed`): entered at
        `t_on` (s) and of finite extent.

        The default drives the road as it is, with `t_on` replacing its field of that name
        where given; a road whose zone can be shaped (the seed's) overrides this.

        Raises:
            ValueError: `n_humps` or `zone_length` given for a road without a zone to
                shape, or `t_on` for a road without that field.
        """
        if n_humps is not None or zone_length is not None:
            raise ValueError(
                f"n_humps and zone_length shape a periodic street's zone; a {type(self).__name__} "
                f"is driven as it is"
            )
        if t_on is None:
            return self
        if "t_on" not in {f.name for f in dataclasses.fields(self)}:
            raise ValueError(f"t_on = {t_on!r} s: a {type(self).__name__} has no t_on to set")
        return dataclasses.replace(self, t_on=t_on)

    def scalar_leaves(self) -> list:
        """The leaves that are scalars in one road (more dimensions: a batch of roads);
        none by default, where layout arrays have dimensions of their own."""
        return []

    def layout_parameters(self) -> dict:
        """The road's layout by the parameters a person gives it (the seed's `h`, `s1`,
        `s2`, ...), Python values, for results' attributes; none by default."""
        return {}

    def passage_attrs(self) -> dict:
        """Dataset attributes that name the layout of a passage's road (`n_humps` -1 where
        the road has no zone of humps to count)."""
        return {"n_humps": -1, "road_type": type(self).__name__}

    def hump_crossings(self, speed, wheelbase):
        """When the vehicle reaches each hump and leaves it, s, `(arrive, leave)` of shape
        `(n,)`: per-hump windows (`jaxhump.crossing_windows`) need this; the default
        raises."""
        raise TypeError(f"{type(self).__name__} does not list its humps "
                        f"(AbstractRoad.hump_crossings)")

    def crossing_times(self, speed, wheelbase):
        """When the first wheel reaches the road's excitation and the last wheel leaves it, s.

        Args:
            speed: forward speed, m/s (any shape).
            wheelbase: `l_f + l_r`, m.

        Returns:
            `(t_enter, t_exit)`, s; `t_exit` is `inf` for an endless excitation. Comfort
            windows ("passage") need this; the default raises.
        """
        raise TypeError(
            f"{type(self).__name__} does not say when a vehicle enters and leaves it "
            f"(AbstractRoad.crossing_times)"
        )
