"""The equations of motion: the one vector field, and the half-vehicle's (seed eqs. 6-10).

`vector_field` is what every integrator calls; it is the vehicle model's own
(`AbstractVehicleModel.vector_field`). The half-vehicle's state, everywhere it is used:
`y = [x_b, xdot_b, theta, thetadot, x_f, xdot_f, x_r, xdot_r]`
(m, m/s, rad, rad/s, m, m/s, m, m/s), measured from the static equilibrium, so `y = 0` is
at rest on a flat road.

The same function serves the exact model (`sgn` in the springs, dampers switching at
zero relative velocity) and a smoothed one: with `smoothing = eps > 0`, `sgn(D)|D|**n`
becomes `D (D**2 + eps**2)**((n-1)/2)` (eps in m) and the damper switch a `tanh` over
`eps` (in m/s). As `eps -> 0` the smoothed model converges to the exact one.

The force elements real vehicles need (degressive dampers, bump and rebound stops,
unilateral tyres; `jaxhump.model.suspension`) are options of this same field, chosen by fields
of `Vehicle` and off by default: with them off every operation is the seed's, so its
trajectories are unchanged to the last bit.
"""

from __future__ import annotations

import functools

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jax.custom_derivatives import SymbolicZero
from jaxtyping import Array, Float

from ..core.trig import computed_once, sincos
from ..core.validation import is_traced
from ..road.abstract import AbstractRoad
from .interface import AbstractVehicleModel
from .suspension import damper_force, stop_force, tyre_contact_force
from .vehicle import STATE_NAMES, Vehicle

__all__ = ["ModelArgs", "Forces", "forces", "deformations", "element_forces", "accelerations",
           "vector_field", "half_vehicle_field", "power_forms", "STATE_NAMES"]


class ModelArgs(eqx.Module):
    """The `args` of the vector field: vehicle, road, speed and smoothing.

    Attributes:
        vehicle: the vehicle model (`jaxhump.Vehicle`, `jaxhump.QuarterCar`, any
            `jaxhump.AbstractVehicleModel`).
        road: the road (any `AbstractRoad`, e.g. the hump road).
        speed: forward speed, m/s (SI inside; the public API takes km/h).
        smoothing: smoothing width eps of the spring sign and damper switch (static);
            0 is the exact model.
        power_forms: how the springs' powers are taken, decided before tracing
            (`power_forms`, static); None (default): by each exponent's value in the program.
    """

    vehicle: AbstractVehicleModel
    road: AbstractRoad
    speed: Float[Array, ""]
    smoothing: float = eqx.field(default=0.0, static=True)
    power_forms: tuple[bool, bool, bool, bool] | None = eqx.field(default=None, static=True)


class Forces(eqx.Module):
    """Everything the vector field computes on the way, for diagnostics and energy checks.

    Deformations `D_*` (m) and their rates (m/s), spring forces `F_s*` and damper forces
    `F_c*` (N), road inputs under the wheels (m, m/s). Keys `f1, r1, f2, r2`. `F_stop`
    (keys `f2, r2`) holds the travel stops' forces and `F_tyre` (keys `f1, r1`) the tyres'
    contact forces when those options are on (None when off). In the seed's convention
    a force is positive in tension: a compressed spring's force is negative.
    """

    D: dict
    Ddot: dict
    F_s: dict
    F_c: dict
    road: tuple
    F_stop: dict | None = None
    F_tyre: dict | None = None

    def suspension(self, axle: str):
        """Total force of the front (`"f"`) or rear (`"r"`) suspension, N."""
        key = axle + "2"
        total = self.F_s[key] + self.F_c[key]
        if self.F_stop is not None:
            total = total + self.F_stop[key]
        return total

    def tyre(self, axle: str):
        """Total force of the front (`"f"`) or rear (`"r"`) tyre on its wheel, N."""
        key = axle + "1"
        if self.F_tyre is not None:
            return self.F_tyre[key]
        return self.F_s[key] + self.F_c[key]


def _is_multiple(p, denominator: int, xp=jnp):
    # p is one of 0, 1/denominator, ..., 3 (elementwise; `xp` NumPy for concrete values).
    scaled = p * denominator
    return (scaled == xp.round(scaled)) & (scaled >= 0) & (scaled <= 3 * denominator)


def _root_power(a, p, denominator: int):
    # a**p from square roots and products, for p a multiple of 1/denominator (4 or 8) in
    # [0, 3]: a**(m + r/denominator) = a**m * a**(r/denominator), the fraction from the bits
    # of r over sqrt(a), a**(1/4) and a**(1/8). Rounded like a product of correctly rounded
    # roots (a few ulp); exp(p log a) loses |p log a| ulp more.
    scaled = jnp.round(p * denominator)
    m = jnp.floor(scaled / denominator)
    r = scaled - denominator * m
    root = jnp.sqrt(a)
    frac = jnp.where(r >= denominator / 2, root, 1.0)
    bit = denominator / 2
    while bit > 1:
        root, bit = jnp.sqrt(root), bit / 2
        frac = frac * jnp.where(jnp.floor(r / bit) % 2 == 1, root, 1.0)
    a2 = a * a
    whole = jnp.where(m == 0, 1.0, jnp.where(m == 1, a, jnp.where(m == 2, a2, a2 * a)))
    return whole * frac


def _exp_power(a, p, denominator: int):
    # exp(p log a) rather than a**p: XLA compiles it to a vectorised loop on the CPU, where
    # its power is a call per element.
    del denominator
    return jnp.exp(p * jnp.log(a))


@functools.partial(jax.custom_jvp, nondiff_argnums=(2, 3))
def _power(a, p, denominator: int, root: bool | None = None):
    """`a**p` for `a > 0` and a scalar exponent `p`, chosen by the value of `p`.

    The springs' exponents are quarter powers in the seed (1.25 and 1.5) and 1 in the
    real presets: for `p` a multiple of `1/denominator` in [0, 3] the power is taken from
    square roots (`a**1.5 = a sqrt(a)`), which costs about half of `exp(p log a)`, the
    form for every other `p`. With `root` None the choice is a `lax.cond` on the value, so
    a vehicle's forces are the same to the last bit on every path, whether its exponents
    are known when the program is traced or not; under a `vmap` over exponents both forms
    are computed and the value picks one. `root` True or False is the choice made before
    tracing (`power_forms`): no cond in the program, the same bits. A `root` of True for
    a `p` that is not such a multiple gives NaN, never a wrong power.
    """
    if root is True:
        return jnp.where(_is_multiple(p, denominator), _root_power(a, p, denominator),
                         jnp.nan)
    if root is False:
        return _exp_power(a, p, denominator)
    if jnp.ndim(p) != 0:
        return jnp.where(_is_multiple(p, denominator), _root_power(a, p, denominator),
                         _exp_power(a, p, denominator))
    return jax.lax.cond(_is_multiple(p, denominator),
                        functools.partial(_root_power, denominator=denominator),
                        functools.partial(_exp_power, denominator=denominator), a, p)


def _power_jvp(denominator, root, primals, tangents):
    # The root form is piecewise constant in p, so the derivative is written out:
    # d(a**p) = a**p (p da / a + log(a) dp), each term only where its tangent is not zero.
    a, p = primals
    da, dp = tangents
    y = _power(a, p, denominator, root)
    dy = jnp.zeros_like(y)
    if not isinstance(da, SymbolicZero):
        dy = dy + y * p * da / a
    if not isinstance(dp, SymbolicZero):
        dy = dy + y * jnp.log(a) * dp
    return y, dy


_power.defjvp(_power_jvp, symbolic_zeros=True)


def _spring_power(n, eps: float):
    # The exponent of the power in `_spring` and the denominator of its root form.
    return (n, 4) if eps == 0.0 else (0.5 * (n - 1.0), 8)


def _spring(k, n, D, eps: float, root: bool | None = None):
    # k sgn(D) |D|**n, with a gradient-safe power at D = 0.
    p, denominator = _spring_power(n, eps)
    if eps == 0.0:
        absD = jnp.abs(D)
        safe = jnp.where(absD > 0.0, absD, 1.0)
        return jnp.where(absD > 0.0, k * jnp.sign(D) * _power(safe, p, denominator, root), 0.0)
    return k * D * _power(D * D + eps * eps, p, denominator, root)


#: The springs in the order of `power_forms`.
_SPRINGS = ("f1", "f2", "r1", "r2")


def power_forms(vehicle: Vehicle, smoothing: float = 0.0) -> tuple[bool, ...] | None:
    """How the springs' powers `|D|**n` are taken, decided from the vehicle's exponents
    before a program is traced: for the springs `f1, f2, r1, r2`, True where every value
    of the exponent (one, or a stacked fleet's) is a multiple of a quarter in [0, 3]
    (square roots; of an eighth for the smoothed model's `(n - 1) / 2`), False where any
    is not (`exp(n log|D|)`, right for every exponent).

    A program traced with these forms has no `lax.cond` on the exponents inside its
    integration loops, where such a branch at every evaluation is a large share of a
    scan's time (benchmarks/README.md). Its
    powers are those of a program that decides, to the bit; so were the vmapped scans'
    results, while one unbatched trajectory's fused code may differ in the last bits.
    Returns None where any exponent is traced: the program then decides
    (`ModelArgs.power_forms`).
    """
    exponents = [getattr(vehicle, "n_" + key) for key in _SPRINGS]
    if is_traced(*exponents):
        return None
    forms = []
    for n in exponents:
        p, denominator = _spring_power(np.asarray(n, dtype=float), smoothing)
        forms.append(bool(np.all(_is_multiple(p, denominator, np))))
    return tuple(forms)


def _damper(c_u, c_d, Ddot, eps: float):
    if eps == 0.0:
        c = jnp.where(Ddot >= 0.0, c_u, c_d)
    else:
        c = c_d + (c_u - c_d) * 0.5 * (1.0 + jnp.tanh(Ddot / eps))
    return c * Ddot


def deformations(t, y: Float[Array, "8"], args: ModelArgs) -> tuple[dict, dict, tuple]:
    """Deformations `D` (m) and their rates `Ddot` (m/s), keys `f1, f2, r1, r2`, and the
    road inputs under the wheels (m, m/s), at time `t` (s) and state `y` (8,)."""
    veh, road, v = args.vehicle, args.road, args.speed
    x_b, xd_b, th, thd, x_f, xd_f, x_r, xd_r = (y[..., i] for i in range(8))
    ds = veh.static_deflections()
    x_fd, xd_fd, x_rd, xd_rd = road.wheel_inputs(t, v, veh.wheelbase)
    # Vectorised sine and cosine (XLA's float64 ones are a libm call per element), stored
    # once for the four deformations that use them.
    sin_th, cos_th = computed_once(sincos(th))
    D = {
        "f1": x_f - ds.f1 - x_fd,
        "f2": x_b - ds.f2 - x_f - veh.l_f * sin_th,
        "r1": x_r - ds.r1 - x_rd,
        "r2": x_b - ds.r2 - x_r + veh.l_r * sin_th,
    }
    Ddot = {
        "f1": xd_f - xd_fd,
        "f2": xd_b - xd_f - veh.l_f * cos_th * thd,
        "r1": xd_r - xd_rd,
        "r2": xd_b - xd_r + veh.l_r * cos_th * thd,
    }
    return D, Ddot, (x_fd, xd_fd, x_rd, xd_rd)


def element_forces(veh: Vehicle, D: dict, Ddot: dict, eps: float, road: tuple = (),
                   forms: tuple[bool, ...] | None = None) -> Forces:
    """The forces of the springs, dampers, stops and tyres at deformations `D` (m) and
    rates `Ddot` (m/s), keys `f1, f2, r1, r2`, as `Forces` (with `road`, the road inputs
    under the wheels, if given; `forms`: the springs' `power_forms`, if decided).

    Every element's force depends on its own key's `D` and `Ddot` only.
    """
    roots = dict(zip(_SPRINGS, forms if forms is not None else (None,) * 4))
    F_s = {key: _spring(getattr(veh, "k_" + key), getattr(veh, "n_" + key), D[key], eps,
                        roots[key]) for key in _SPRINGS}
    F_c = {
        "f1": _damper(veh.c_f1u, veh.c_f1d, Ddot["f1"], eps),
        "f2": _damper(veh.c_f2u, veh.c_f2d, Ddot["f2"], eps),
        "r1": _damper(veh.c_r1u, veh.c_r1d, Ddot["r1"], eps),
        "r2": _damper(veh.c_r2u, veh.c_r2d, Ddot["r2"], eps),
    }
    if veh.degressive_dampers:
        F_c["f2"] = damper_force(veh.c_f2u, veh.c_f2d, veh.d_f2u, veh.d_f2d, Ddot["f2"], eps)
        F_c["r2"] = damper_force(veh.c_r2u, veh.c_r2d, veh.d_r2u, veh.d_r2d, Ddot["r2"], eps)
    F_stop = None
    if veh.travel_stops:
        F_stop = {
            "f2": stop_force(D["f2"], veh.bump_stop_f, veh.rebound_stop_f, veh.k_stop_f,
                             veh.k3_stop_f, eps),
            "r2": stop_force(D["r2"], veh.bump_stop_r, veh.rebound_stop_r, veh.k_stop_r,
                             veh.k3_stop_r, eps),
        }
    F_tyre = None
    if veh.unilateral_tyres:
        ds = veh.static_deflections()
        m_bf, m_br = veh.partial_masses
        # Force width of the smoothed contact: eps metres of the tyre's secant stiffness.
        k_f = (m_bf + veh.m_f) * veh.g / ds.f1
        k_r = (m_br + veh.m_r) * veh.g / ds.r1
        F_tyre = {
            "f1": tyre_contact_force(F_s["f1"] + F_c["f1"], D["f1"], k_f, eps),
            "r1": tyre_contact_force(F_s["r1"] + F_c["r1"], D["r1"], k_r, eps),
        }
    return Forces(D=D, Ddot=Ddot, F_s=F_s, F_c=F_c, road=road, F_stop=F_stop, F_tyre=F_tyre)


def forces(t, y: Float[Array, "8"], args: ModelArgs) -> Forces:
    """Spring and damper deformations and forces at time `t` (s) and state `y` (8,)."""
    D, Ddot, road = deformations(t, y, args)
    return element_forces(args.vehicle, D, Ddot, args.smoothing, road, args.power_forms)


def vector_field(t, y: Float[Array, " n"], args: ModelArgs) -> Float[Array, " n"]:
    """Right-hand side of the state equations of `args.vehicle`, diffrax signature.

    The one vector field every integrator calls: it is the vehicle model's own
    (`AbstractVehicleModel.vector_field`; the half-vehicle's is `half_vehicle_field`).

    Args:
        t: time, s.
        y: state, shape (n_states,), order `args.vehicle.state_names`.
        args: `ModelArgs`.

    Returns:
        dy/dt, shape (n_states,).
    """
    return args.vehicle.vector_field(t, y, args)


def half_vehicle_field(t, y: Float[Array, "8"], args: ModelArgs) -> Float[Array, "8"]:
    """Right-hand side of the half-vehicle's state equations (seed eq. 10).

    Args:
        t: time, s.
        y: state, shape (8,), order `STATE_NAMES`.
        args: `ModelArgs` of a `Vehicle`.

    Returns:
        dy/dt, shape (8,).
    """
    fr = forces(t, y, args)
    # Each total force enters several rows of dy/dt: stored once, not evaluated per row
    # (`computed_once`; the same values to the bit).
    totals = computed_once((fr.suspension("f"), fr.suspension("r"), fr.tyre("f"),
                            fr.tyre("r")))
    return accelerations(args.vehicle, y, *totals)


def accelerations(veh: Vehicle, y: Float[Array, "8"], front, rear, tire_f,
                  tire_r) -> Float[Array, "8"]:
    """dy/dt (8,) at state `y` (8,) from the total forces (N) of the front and rear
    suspensions and tyres (`Forces.suspension`, `Forces.tyre`)."""
    acc_b = -(front + rear) / veh.m_b - veh.g
    acc_th = computed_once(sincos(y[..., 2]))[1] / veh.J * (front * veh.l_f - rear * veh.l_r)
    acc_f = (front - tire_f) / veh.m_f - veh.g
    acc_r = (rear - tire_r) / veh.m_r - veh.g
    return jnp.stack(
        [y[..., 1], acc_b, y[..., 3], acc_th, y[..., 5], acc_f, y[..., 7], acc_r], axis=-1
    )
