"""A quarter car: one corner's body mass on its suspension, over one wheel and its tyre.

The smallest vehicle model with a body and a wheel hop: body heave `x_b` over a suspension
spring and a damper switching between tension and compression, and the wheel's hop `x_w`
over a linear tyre. State `[x_b, xdot_b, x_w, xdot_w]` (m, m/s, m, m/s) from the static
equilibrium; the springs are linear, so gravity and the static deflections cancel.

    m_b xddot_b = -F_s,            F_s = k_s D_s + c(Ddot_s) Ddot_s,  D_s = x_b - x_w
    m_w xddot_w = F_s - F_t,       F_t = k_t D_t + c_t Ddot_t,        D_t = x_w - z

with `c = c_su` in tension (`Ddot_s >= 0`) and `c_sd` in compression, smoothed as the
half-vehicle's dampers are (`tanh` over `smoothing` m/s). The tyre stays in contact (it can
pull). It reads the road under its one wheel (`AbstractRoad.inputs_at`).
"""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp
from jaxtyping import Array, Float

from ..core.validation import check_real, to_real
from .interface import DISPLACEMENT_BOUND, STATE_BOUND, AbstractVehicleModel
from .vector_field import _damper

__all__ = ["QuarterCar"]

_f = to_real

# Accepted range of each field: (lower bound, bound excluded, unit).
_RANGES = {
    "m_b": (0.0, True, "kg"), "m_w": (0.0, True, "kg"),
    "k_s": (0.0, True, "N/m"), "c_su": (0.0, False, "N*s/m"), "c_sd": (0.0, False, "N*s/m"),
    "k_t": (0.0, True, "N/m"), "c_t": (0.0, False, "N*s/m"),
}


class QuarterCar(AbstractVehicleModel):
    """A linear quarter car with a switching damper (a `jaxhump.AbstractVehicleModel`).

    Defaults: the front corner of `jaxhump.vehicles.mid_size_car()` (CommonRoad's 1981 BMW
    320i), `QuarterCar.from_vehicle(mid_size_car(), "front")` rounded: its body mass on the
    front axle and per side, one front wheel, one spring, damper and tyre.

    Attributes:
        m_b: body mass of the corner, kg.
        m_w: wheel (unsprung) mass, kg.
        k_s: suspension spring, N/m.
        c_su, c_sd: suspension damping in tension and compression, N s/m.
        k_t: tyre stiffness, N/m.
        c_t: tyre damping, N s/m.

    Example:
        >>> import jaxhump
        >>> res = jaxhump.simulate(jaxhump.QuarterCar(), jaxhump.Street.seed(), 30.0, 0.5)
        >>> res.ys.shape
        (501, 4)
    """

    m_b: Float[Array, ""] = eqx.field(default=266.4, converter=_f)
    m_w: Float[Array, ""] = eqx.field(default=31.9, converter=_f)
    k_s: Float[Array, ""] = eqx.field(default=24450.0, converter=_f)
    c_su: Float[Array, ""] = eqx.field(default=1786.0, converter=_f)
    c_sd: Float[Array, ""] = eqx.field(default=1786.0, converter=_f)
    k_t: Float[Array, ""] = eqx.field(default=158300.0, converter=_f)
    c_t: Float[Array, ""] = eqx.field(default=0.0, converter=_f)

    def __check_init__(self):
        for name, (lo, lo_open, unit) in _RANGES.items():
            check_real(f"QuarterCar.{name}", getattr(self, name), lo=lo, lo_open=lo_open,
                       unit=unit, scalar=True)

    @classmethod
    def from_vehicle(cls, vehicle, axle: str = "front") -> QuarterCar:
        """One corner of a half-vehicle with linear springs (`n = 1`): the body mass its axle
        carries (eq. 11) and every per-axle value halved (one side).

        Args:
            vehicle: a `jaxhump.Vehicle` whose springs of that axle are linear.
            axle: "front" or "rear".
        """
        if axle not in ("front", "rear"):
            raise ValueError(f"axle = {axle!r} is not one of 'front', 'rear'")
        a = "f" if axle == "front" else "r"
        for key in ("1", "2"):
            n = float(getattr(vehicle, f"n_{a}{key}"))
            if n != 1.0:
                raise ValueError(f"Vehicle.n_{a}{key} = {n:g} is outside the accepted range "
                                 f"[1, 1]: a quarter car's springs are linear")
        m_bf, m_br = vehicle.partial_masses
        return cls(m_b=0.5 * (m_bf if a == "f" else m_br),
                   m_w=0.5 * getattr(vehicle, f"m_{a}"),
                   k_s=0.5 * getattr(vehicle, f"k_{a}2"),
                   c_su=0.5 * getattr(vehicle, f"c_{a}2u"),
                   c_sd=0.5 * getattr(vehicle, f"c_{a}2d"),
                   k_t=0.5 * getattr(vehicle, f"k_{a}1"),
                   c_t=0.5 * getattr(vehicle, f"c_{a}1u"))

    @property
    def state_names(self) -> tuple[str, ...]:
        return ("x_b", "xdot_b", "x_w", "xdot_w")

    @property
    def state_bounds(self) -> tuple[float, ...]:
        """10 m for the displacements, 1000 for the rates (SI)."""
        return (DISPLACEMENT_BOUND, STATE_BOUND, DISPLACEMENT_BOUND, STATE_BOUND)

    @property
    def wheelbase(self) -> float:
        """0: one axle."""
        return 0.0

    def _suspension_rate(self, y):
        """`xdot_b - xdot_w`, m/s: the damper's velocity, positive in tension."""
        return y[..., 1] - y[..., 3]

    @property
    def wheel_offsets(self) -> tuple[tuple, tuple]:
        """One wheel, at the front, on the centre line."""
        return (0.0,), (0.0,)

    def vector_field(self, t, y, args):
        """`dy/dt` (4,) at time `t` (s) and state `y` (4,) (the module's equations)."""
        z, zdot = (u[..., 0] for u in args.road.inputs_at(t, args.speed, *self.wheel_offsets))
        x_b, xd_b, x_w, xd_w = (y[..., i] for i in range(4))
        f_s = self.k_s * (x_b - x_w) + _damper(self.c_su, self.c_sd, self._suspension_rate(y),
                                               args.smoothing)
        f_t = self.k_t * (x_w - z) + self.c_t * (xd_w - zdot)
        return jnp.stack([xd_b, -f_s / self.m_b, xd_w, (f_s - f_t) / self.m_w], axis=-1)

    def switch_velocities(self, t, y, args):
        """The suspension's relative velocity `[xdot_b - xdot_w]`, m/s."""
        del t, args
        return jnp.stack([self._suspension_rate(y)])
