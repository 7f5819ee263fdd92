"""What simulate, scans, comfort, sweeps and design ask of a vehicle model.

A vehicle model is an equinox module of its parameters (differentiable array fields,
static options) that says how its state moves over a road. The integrators, scans and
comfort metrics see nothing else of it: a new model is one new module (a subclass of
`AbstractVehicleModel`) and its presets. The seed's half-vehicle (`jaxhump.Vehicle`) and a
quarter car (`jaxhump.QuarterCar`) are the models today.

The conventions every model keeps, so that the metrics read any model's results alike:

- the state is measured from the static equilibrium on a flat road (`y = 0` is at rest);
- its first two entries are the body's heave (m, positive up) and its rate (m/s), so a
  result's body acceleration is `dy[1]`;
- the road enters through `args.road.inputs_at(t, args.speed, *self.wheel_offsets)`: the
  heights under each wheel, placed along the road behind the front wheel and across it
  from the centre line, with their rates; `args.road.wheel_inputs(t, args.speed,
  self.wheelbase)` is the same for the front wheel and one `wheelbase` behind it.
"""

from __future__ import annotations

import abc

import equinox as eqx
import jax.numpy as jnp

__all__ = ["AbstractVehicleModel"]


#: The default bound of every state entry (m, m/s, rad, rad/s): no vehicle on humps of at
#: most 0.3 m comes near it (a wheel's rate is at most the speed times the steepest ramp,
#: some 200 m/s at 500 km/h on the seed's 1:0.6 ramps).
STATE_BOUND = 1000.0
#: The bound of a displacement, m: a body or a wheel 10 m from its rest over humps of at
#: most 0.3 m means the run has left any physical meaning.
DISPLACEMENT_BOUND = 10.0
#: The bound of an angle, rad (86 degrees: a body standing on its end).
ANGLE_BOUND = 1.5


class AbstractVehicleModel(eqx.Module):
    """A vehicle model: its parameters and the equations of its motion over a road.

    Subclasses define the abstract members; the others have defaults that fit a model of
    that shape.
    """

    @property
    @abc.abstractmethod
    def state_names(self) -> tuple[str, ...]:
        """The state's entries, in order (the first two: body heave and its rate)."""

    @property
    @abc.abstractmethod
    def wheelbase(self):
        """Distance from the front wheel to the last one along the road, m (0 for one
        axle): what the road needs to place the wheels and bound their inputs."""

    @abc.abstractmethod
    def vector_field(self, t, y, args):
        """`dy/dt` at time `t` (s) and state `y` (n_states,), for `args` a
        `jaxhump.ModelArgs` (this model, the road, the speed in m/s, the smoothing and the
        springs' power forms). The diffrax signature, through `jaxhump.vector_field`."""

    @property
    def wheel_offsets(self) -> tuple[tuple, tuple]:
        """Where the wheels meet the road: `(along, across)`, each wheel's distance behind
        the front wheel and left of the centre line, m; what the road is asked under
        (`AbstractRoad.inputs_at`). Default: the front wheel and, for a wheelbase, one at
        its end, both on the centre line."""
        return (0.0, self.wheelbase), (0.0, 0.0)

    @property
    def n_states(self) -> int:
        """Length of the state."""
        return len(self.state_names)

    @property
    def state_bounds(self) -> tuple[float, ...]:
        """The largest |entry| of each state a run may reach (SI units, from the static
        equilibrium): a run beyond any of them has left the model's physical meaning (it
        diverged, or a fixed step was too long) and is reported failed. Default
        `STATE_BOUND` for every entry; a model gives tighter ones where it can."""
        return (STATE_BOUND,) * self.n_states

    @property
    def has_pitch(self) -> bool:
        """Whether the body pitches (state entries 2 and 3 are its angle and rate)."""
        return False

    def rest_state(self):
        """The static equilibrium, the zero state, shape (n_states,)."""
        return jnp.zeros(self.n_states, dtype=float)

    def seed_initial_state(self):
        """The seed paper's initial condition, for a model that has one."""
        raise TypeError(f"{type(self).__name__} has no seed initial state: start it from "
                        f"'equilibrium' or a state of shape ({self.n_states},)")

    def body_accelerations(self, dys):
        """Body heave (m/s^2) and pitch (rad/s^2) accelerations from `dy/dt` (..., n_states);
        a model without pitch gives zeros for it."""
        heave = dys[..., 1]
        pitch = dys[..., 3] if self.has_pitch else jnp.zeros_like(heave)
        return heave, pitch

    def seat_range(self) -> tuple[float, float]:
        """Seat positions along the body, m ahead of its centre of mass, that the model can
        report (a model without pitch: only its centre, 0)."""
        return (0.0, 0.0)

    def check_seat(self, seat, field: str = "seat", owner: str | None = None) -> None:
        """Refuse a seat position outside `seat_range`, naming `field` and the vehicle
        (`owner`, default its class)."""
        lo, hi = self.seat_range()
        if not lo <= float(seat) <= hi:
            owner = f"a {type(self).__name__}" if owner is None else owner
            raise ValueError(f"{field} = {float(seat):g} m is outside the accepted range "
                             f"[{lo:g}, {hi:g}] m of {owner} (its seat_range)")

    def power_forms(self, smoothing: float = 0.0):
        """How the springs' powers are taken, decided before tracing (see
        `jaxhump.power_forms`); None where the model has no such choice."""
        del smoothing
        return None

    def switch_velocities(self, t, y, args):
        """The relative velocities (m/s) whose change of sign switches a damper, a kink of
        the vector field that a fixed-step scan can locate; shape (k,), k >= 0."""
        del t, y, args
        return jnp.zeros((0,))
