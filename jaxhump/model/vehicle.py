"""The seed's 4-DOF nonlinear half-vehicle: its parameters and static equilibrium.

Subscripts follow the paper: `f`/`r` front/rear, `1` tire, `2` suspension, `u` tension
(relative velocity >= 0), `d` compression. Defaults are the seed's Table 1 (damping
coefficients in N*s/m; the table prints "N*m/s").
"""

from __future__ import annotations

import dataclasses

import equinox as eqx
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from ..core.validation import check_real, to_real
from .interface import ANGLE_BOUND, DISPLACEMENT_BOUND, STATE_BOUND, AbstractVehicleModel
from .suspension import as_flag, check_vehicle_options

__all__ = ["Vehicle", "StaticDeflections", "STATE_NAMES"]

#: The half-vehicle's state, everywhere in jaxhump (m, m/s, rad, rad/s, m, m/s, m, m/s).
STATE_NAMES = ("x_b", "xdot_b", "theta", "thetadot", "x_f", "xdot_f", "x_r", "xdot_r")

# The one converter of every real field: a real scalar becomes a float64 array, anything
# else is kept as given for `__check_init__` to refuse by name.
_f = to_real

# Said when a field is an array: one constructor call is one vehicle.
_BATCH_HINT = "; a batch of vehicles is stacked from single ones, see help(jaxhump.Vehicle)"


_POSITIVE = {
    "m_b": "kg", "m_f": "kg", "m_r": "kg", "J": "kg*m^2", "l_f": "m", "l_r": "m",
    "k_f1": "N/m^n", "k_r1": "N/m^n", "k_f2": "N/m^n", "k_r2": "N/m^n",
    "n_f1": "", "n_r1": "", "n_f2": "", "n_r2": "",
}
_NONNEGATIVE = {
    "g": "m/s^2",
    "c_f1u": "N*s/m", "c_f1d": "N*s/m", "c_r1u": "N*s/m", "c_r1d": "N*s/m",
    "c_f2u": "N*s/m", "c_f2d": "N*s/m", "c_r2u": "N*s/m", "c_r2d": "N*s/m",
}


class StaticDeflections(eqx.Module):
    """Static spring deformations of eq. 12 (all positive, in metres)."""

    f1: Float[Array, "..."]
    r1: Float[Array, "..."]
    f2: Float[Array, "..."]
    r2: Float[Array, "..."]


class Vehicle(AbstractVehicleModel):
    """Parameters of the nonlinear half-vehicle (seed eqs. 6-13, Table 1).

    A vehicle model (`jaxhump.AbstractVehicleModel`): body heave and pitch and the two
    wheels' hop, state `STATE_NAMES`, equations `jaxhump.vector_field` (seed eq. 10).

    Every field is a differentiable float (a JAX array after construction), so a
    `Vehicle` can be vmapped or differentiated like any pytree. Change one field with
    `dataclasses.replace(vehicle, m_b=1200.0)` or `equinox.tree_at`.

    Validation: the constructor describes one vehicle. Every field must be one real number
    in its range (masses, inertia, lengths, stiffnesses and exponents > 0; gravity and
    damping coefficients >= 0); a string, None, a bool, a complex number, NaN, an infinity,
    a value out of range or an array with dimensions is refused with a `ValueError` that
    names the field, the value and what is accepted. Traced values (inside `jit`, `vmap`,
    `grad`) cannot be inspected and are accepted as they are.

    Batches: a fleet is a `Vehicle` whose fields carry a leading axis, built by stacking
    checked single vehicles, `jax.tree.map(lambda *x: jnp.stack(x), *vehicles)`, and used
    under `jax.vmap` (the constructor is not called there, so nothing is re-checked). Change
    a field of a fleet with `equinox.tree_at`; `dataclasses.replace` calls the constructor,
    which refuses array-valued fields (a concrete array in the constructor would only fail
    later, inside `simulate`, which integrates one vehicle).

    Springs: `F = k * sgn(D) * |D|**n` (k in N/m**n). Dampers: `F = c * dD/dt` with
    `c = c_u` for `dD/dt >= 0` (tension) and `c = c_d` otherwise (compression).

    Example:
        >>> import jaxhump
        >>> car = jaxhump.Vehicle(m_b=1200.0)
        >>> float(car.wheelbase)
        2.5
    """

    m_b: Float[Array, ""] = eqx.field(default=1180.0, converter=_f)  # body mass, kg
    m_f: Float[Array, ""] = eqx.field(default=50.0, converter=_f)  # front unsprung mass, kg
    m_r: Float[Array, ""] = eqx.field(default=45.0, converter=_f)  # rear unsprung mass, kg
    J: Float[Array, ""] = eqx.field(default=633.615, converter=_f)  # body pitch inertia, kg m^2
    g: Float[Array, ""] = eqx.field(default=9.81, converter=_f)  # gravity, m/s^2
    l_f: Float[Array, ""] = eqx.field(default=1.123, converter=_f)  # CoM to front axle, m
    l_r: Float[Array, ""] = eqx.field(default=1.377, converter=_f)  # CoM to rear axle, m
    k_f1: Float[Array, ""] = eqx.field(default=14000.0, converter=_f)  # front tire stiffness
    k_r1: Float[Array, ""] = eqx.field(default=14000.0, converter=_f)  # rear tire stiffness
    k_f2: Float[Array, ""] = eqx.field(default=36952.0, converter=_f)  # front suspension
    k_r2: Float[Array, ""] = eqx.field(default=30130.0, converter=_f)  # rear suspension
    n_f1: Float[Array, ""] = eqx.field(default=1.25, converter=_f)  # front tire exponent
    n_r1: Float[Array, ""] = eqx.field(default=1.25, converter=_f)  # rear tire exponent
    n_f2: Float[Array, ""] = eqx.field(default=1.5, converter=_f)  # front suspension exponent
    n_r2: Float[Array, ""] = eqx.field(default=1.5, converter=_f)  # rear suspension exponent
    c_f1u: Float[Array, ""] = eqx.field(default=10.0, converter=_f)  # N s/m
    c_f1d: Float[Array, ""] = eqx.field(default=10.0, converter=_f)
    c_r1u: Float[Array, ""] = eqx.field(default=10.0, converter=_f)
    c_r1d: Float[Array, ""] = eqx.field(default=10.0, converter=_f)
    c_f2u: Float[Array, ""] = eqx.field(default=500.0, converter=_f)
    c_f2d: Float[Array, ""] = eqx.field(default=359.7, converter=_f)
    c_r2u: Float[Array, ""] = eqx.field(default=500.0, converter=_f)
    c_r2d: Float[Array, ""] = eqx.field(default=359.7, converter=_f)
    # Real-vehicle options (jaxhump.model.suspension), all off by default: the seed's model.
    # Degressive dampers F = c v / (1 + d |v|) (on with degressive_dampers=True), d in s/m.
    d_f2u: Float[Array, ""] = eqx.field(default=0.0, converter=_f)
    d_f2d: Float[Array, ""] = eqx.field(default=0.0, converter=_f)
    d_r2u: Float[Array, ""] = eqx.field(default=0.0, converter=_f)
    d_r2d: Float[Array, ""] = eqx.field(default=0.0, converter=_f)
    # Travel stops (on with travel_stops=True): suspension compression (m, from the unloaded
    # spring) where the bump and rebound stops touch; their law F = k p + k3 p**3.
    bump_stop_f: Float[Array, ""] = eqx.field(default=0.0, converter=_f)
    bump_stop_r: Float[Array, ""] = eqx.field(default=0.0, converter=_f)
    rebound_stop_f: Float[Array, ""] = eqx.field(default=0.0, converter=_f)
    rebound_stop_r: Float[Array, ""] = eqx.field(default=0.0, converter=_f)
    k_stop_f: Float[Array, ""] = eqx.field(default=0.0, converter=_f)  # N/m
    k_stop_r: Float[Array, ""] = eqx.field(default=0.0, converter=_f)
    k3_stop_f: Float[Array, ""] = eqx.field(default=0.0, converter=_f)  # N/m^3
    k3_stop_r: Float[Array, ""] = eqx.field(default=0.0, converter=_f)
    degressive_dampers: bool = eqx.field(default=False, static=True, converter=as_flag)
    travel_stops: bool = eqx.field(default=False, static=True, converter=as_flag)
    # True: the tyre pushes but never pulls, and a wheel can leave the road.
    unilateral_tyres: bool = eqx.field(default=False, static=True, converter=as_flag)

    def __check_init__(self):
        # Every field with the real converter is checked, in declaration order; a field in
        # neither table must still be one finite real number.
        for field in dataclasses.fields(self):
            if field.metadata.get("converter") is not _f:
                continue
            name = field.name
            if name in _POSITIVE:
                lo, lo_open, unit = 0.0, True, _POSITIVE[name]
            elif name in _NONNEGATIVE:
                lo, lo_open, unit = 0.0, False, _NONNEGATIVE[name]
            else:
                lo, lo_open, unit = None, False, ""
            check_real(f"Vehicle.{name}", getattr(self, name), lo=lo, lo_open=lo_open,
                       unit=unit, scalar=True, array_hint=_BATCH_HINT)
        check_vehicle_options(self)

    @property
    def wheelbase(self) -> Float[Array, "..."]:
        """Axle distance `l_f + l_r`, m."""
        return self.l_f + self.l_r

    # -- the vehicle-model interface (jaxhump.AbstractVehicleModel) -------------------------

    @property
    def state_names(self) -> tuple[str, ...]:
        """`STATE_NAMES`: `[x_b, xdot_b, theta, thetadot, x_f, xdot_f, x_r, xdot_r]`."""
        return STATE_NAMES

    @property
    def state_bounds(self) -> tuple[float, ...]:
        """10 m for the displacements, 1.5 rad for the pitch, 1000 for the rates (SI)."""
        d, a, r = DISPLACEMENT_BOUND, ANGLE_BOUND, STATE_BOUND
        return (d, r, a, r, d, r, d, r)

    @property
    def has_pitch(self) -> bool:
        """True: `theta` and `thetadot` are state entries 2 and 3."""
        return True

    def vector_field(self, t, y, args):
        """Seed eq. 10 with the real-vehicle options (`jaxhump.model.vector_field`)."""
        from .vector_field import half_vehicle_field

        return half_vehicle_field(t, y, args)

    def seat_range(self) -> tuple[float, float]:
        """Any point along the rigid body: `(-inf, inf)` m ahead of the centre of mass (a
        bus driver sits ahead of the front axle)."""
        return (-float("inf"), float("inf"))

    def power_forms(self, smoothing: float = 0.0):
        """The springs' power forms (`jaxhump.power_forms`)."""
        from .vector_field import power_forms

        return power_forms(self, smoothing)

    def switch_velocities(self, t, y, args):
        """The suspension dampers' relative velocities `[Ddot_f2, Ddot_r2]`, m/s: where they
        change sign, the dampers switch from `c_u` to `c_d`."""
        from .vector_field import deformations

        _, Ddot, _ = deformations(t, y, args)
        return jnp.stack([Ddot["f2"], Ddot["r2"]])

    @property
    def partial_masses(self) -> tuple[Float[Array, "..."], Float[Array, "..."]]:
        """Body mass carried by the front and rear axle, `(m_bf, m_br)` in kg (eq. 11)."""
        m_bf = self.m_b * self.l_r / self.wheelbase
        m_br = self.m_b * self.l_f / self.wheelbase
        return m_bf, m_br

    def static_deflections(self) -> StaticDeflections:
        """Static spring deformations from eq. 12 (positive, metres)."""
        m_bf, m_br = self.partial_masses

        def deflect(load, k, n):
            return (load / k) ** (1.0 / n)

        return StaticDeflections(
            f1=deflect((m_bf + self.m_f) * self.g, self.k_f1, self.n_f1),
            r1=deflect((m_br + self.m_r) * self.g, self.k_r1, self.n_r1),
            f2=deflect(m_bf * self.g, self.k_f2, self.n_f2),
            r2=deflect(m_br * self.g, self.k_r2, self.n_r2),
        )

    def seed_initial_state(self) -> Float[Array, "8"]:
        """The seed's initial condition, eqs. 13-14.

        It is *not* the static equilibrium (which is the zero state): it starts the body
        about 0.3 m away from it, so a run from it begins with a large transient.

        Returns:
            State `[x_b, xdot_b, theta, thetadot, x_f, xdot_f, x_r, xdot_r]`, shape (8,); a
            NumPy array for a vehicle whose leaves are NumPy arrays
            (`jaxhump.core.validation.on_host`), with the same bits.
        """
        ds = self.static_deflections()
        L = self.wheelbase
        delta_xb = (self.l_f * ds.r2 + self.l_r * ds.f2) / L
        # XLA's arcsine whatever the leaves: NumPy's differs from it in the last bit.
        delta_theta = jnp.arcsin((ds.f2 - ds.r2) / L)
        xp = np if isinstance(delta_xb, np.ndarray | np.generic) else jnp
        delta_theta = xp.asarray(delta_theta)
        zero = xp.zeros_like(delta_xb)
        return xp.stack([-delta_xb, zero, delta_theta, zero, -ds.f2, zero, -ds.r2, zero])
