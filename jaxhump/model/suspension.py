"""Force elements that real vehicles need: degressive dampers, travel stops, tyre lift-off.

Every element is an option of the one vector field (`jaxhump.vector_field`), switched on by
fields of `jaxhump.Vehicle` and off by default, so the seed's model is unchanged:

- **Degressive dampers** (`degressive_dampers=True`, with `d_f2u, d_f2d, d_r2u, d_r2d`,
  s/m): `F = c v / (1 + d |v|)` with `(c_u, d_u)` in rebound (`v >= 0`, the damper
  extends) and `(c_d, d_d)` in compression, the form of Chrono's `DegressiveDamperForce`
  (projectchrono/chrono, `src/chrono_vehicle/ChSubsysDefs.cpp`); `d = 0` is the linear
  damper with separate rebound and compression coefficients. Off, the seed's code path is
  kept, so its results stay bit-identical.
- **Travel stops** (`travel_stops=True`, with `bump_stop_*`, `rebound_stop_*`, `k_stop_*`,
  `k3_stop_*`): the suspension deformation is written as a compression `delta = -D_2` (m,
  from the spring's unloaded length; at ride height `delta` is the static suspension
  deflection). The bump stop touches at `delta = bump_stop` and the rebound stop at
  `delta = rebound_stop`; past contact each pushes back with the progressive law
  `F = k p + k3 p**3` on the penetration `p` (m). Both stops are elastic (no damping), so
  they store energy and give it back (`stop_energy`). A vehicle whose static suspension
  deflection reaches its bump stop (no travel left in compression) or sits on its rebound
  stop is refused at construction.
- **Unilateral tyre contact** (`unilateral_tyres=True`): the tyre pushes but never pulls.
  Its force (spring plus damper, the seed's convention: negative = compressive) is
  `min(F_s + F_c, 0)` while the tyre is compressed (`D_1 < 0`) and zero when it is not, so
  a wheel can leave the road; `airborne_time` reports how long each wheel flew. The state
  stays measured from the static equilibrium: the tyre deformation is
  `D_1 = x_w - Ds_1 - x_road`, so a wheel leaves the road when it rises by its static
  tyre deflection `Ds_1` above its equilibrium height relative to the road.

With `smoothing = eps > 0` (the vector field's convention) the switches become smooth: the
penetration of a stop `max(x, 0)` becomes `(x + sqrt(x**2 + eps**2)) / 2` (eps in m), the
tyre's `min(F, 0)` the same smooth minimum over a force width `eps * k_secant` (the tyre's
static load over its static deflection times eps), and its contact gate a `tanh` step over
eps in the tyre deflection. The exact versions (eps = 0) are the default.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from ..core.validation import KMH_TO_MS, check_real, is_traced

__all__ = [
    "AirborneTime",
    "airborne_time",
    "as_flag",
    "check_vehicle_options",
    "damper_force",
    "stop_energy",
    "stop_force",
    "tyre_contact_force",
]


def as_flag(x):
    """Converter of the static switches: 0/1 numbers (as read back from files) to bool.

    Anything else is kept as it is, for `check_vehicle_options` to refuse by name.
    """
    if isinstance(x, (bool, np.bool_)):
        return bool(x)
    try:
        value = float(np.asarray(x))
    except (TypeError, ValueError):
        return x
    return bool(value) if value in (0.0, 1.0) else x


def _smooth_pos(x, eps: float):
    # max(x, 0), or its smooth version (x + sqrt(x^2 + eps^2)) / 2.
    if eps == 0.0:
        return jnp.maximum(x, 0.0)
    return 0.5 * (x + jnp.sqrt(x * x + eps * eps))


def damper_force(c_u, c_d, d_u, d_d, Ddot, eps: float):
    """Degressive asymmetric damper `F = c v / (1 + d |v|)`, N (tension positive).

    Args:
        c_u, c_d: damping coefficients in rebound (`Ddot >= 0`) and compression, N s/m.
        d_u, d_d: degressivities in rebound and compression, s/m (0: linear).
        Ddot: deformation rate, m/s.
        eps: smoothing width of the rebound/compression switch, m/s (0: exact).

    Returns:
        Damper force, N, same shape as `Ddot`.
    """
    speed = jnp.abs(Ddot)
    cu = c_u / (1.0 + d_u * speed)
    cd = c_d / (1.0 + d_d * speed)
    if eps == 0.0:
        c = jnp.where(Ddot >= 0.0, cu, cd)
    else:
        c = cd + (cu - cd) * 0.5 * (1.0 + jnp.tanh(Ddot / eps))
    return c * Ddot


def stop_force(D, bump_stop, rebound_stop, k, k3, eps: float):
    """Force of the bump and rebound stops on a suspension deformation `D`, N.

    The seed's sign convention: a compressive force is negative (it pushes the body up and
    the wheel down). With `delta = -D` the suspension compression (m), the bump stop adds
    `-(k p + k3 p**3)` for `p = max(delta - bump_stop, 0)` and the rebound stop
    `+(k p + k3 p**3)` for `p = max(rebound_stop - delta, 0)`.

    Args:
        D: suspension deformation, m (negative in compression).
        bump_stop: compression at which the bump stop touches, m.
        rebound_stop: compression at which the rebound stop touches, m (< bump_stop).
        k: linear stop stiffness, N/m; k3: cubic stop stiffness, N/m^3.
        eps: smoothing width of the contact, m (0: exact).
    """
    delta = -D
    p_b = _smooth_pos(delta - bump_stop, eps)
    p_r = _smooth_pos(rebound_stop - delta, eps)
    return -(k * p_b + k3 * p_b**3) + (k * p_r + k3 * p_r**3)


def stop_energy(D, bump_stop, rebound_stop, k, k3):
    """Elastic energy stored in the stops at deformation `D` (exact model), J.

    `k p**2 / 2 + k3 p**4 / 4` on each stop's penetration `p`. In the seed's sign convention
    `stop_force = dE/dD` (as `F_s = dE/dD` for the main spring), so the stops are
    conservative: with zero damping they store energy and give all of it back.
    """
    delta = -D
    p_b = jnp.maximum(delta - bump_stop, 0.0)
    p_r = jnp.maximum(rebound_stop - delta, 0.0)
    return 0.5 * k * (p_b**2 + p_r**2) + 0.25 * k3 * (p_b**4 + p_r**4)


def tyre_contact_force(F_total, D, width_force, eps: float):
    """A tyre that pushes but never pulls: the contact force of a unilateral tyre, N.

    Args:
        F_total: spring plus damper force of the tyre, N (negative = compressive, pushing
            the wheel up).
        D: tyre deformation, m (negative when compressed; positive: wheel above the road).
        width_force: force width of the smooth minimum, N (used when eps > 0).
        eps: smoothing width, m (0: exact).

    Returns:
        `min(F_total, 0)` where `D < 0`, else 0 (exact); a smooth version for eps > 0.
    """
    if eps == 0.0:
        return jnp.where(D < 0.0, jnp.minimum(F_total, 0.0), 0.0)
    w = width_force * eps
    push = 0.5 * (-F_total + jnp.sqrt(F_total * F_total + w * w))
    gate = 0.5 * (1.0 - jnp.tanh(D / eps))
    return -push * gate


# ------------------------------------------------------------------- validation
def _check_flag(name, value):
    if not isinstance(value, (bool, np.bool_)) and value not in (0, 1):
        raise ValueError(f"Vehicle.{name} = {value!r} must be True or False")


def check_vehicle_options(vehicle) -> None:
    """Refuse inconsistent real-vehicle options, naming the field, its value and its range.

    Called once when a `Vehicle` is built. Traced values (inside jit/vmap/grad) are let
    through, as every check in jaxhump does.
    """
    _check_flag("unilateral_tyres", vehicle.unilateral_tyres)
    _check_flag("travel_stops", vehicle.travel_stops)
    _check_flag("degressive_dampers", vehicle.degressive_dampers)
    for name in ("d_f2u", "d_f2d", "d_r2u", "d_r2d"):
        check_real(f"Vehicle.{name}", getattr(vehicle, name), lo=0.0, unit="s/m")
    for axle in ("f", "r"):
        check_real(f"Vehicle.k_stop_{axle}", getattr(vehicle, f"k_stop_{axle}"), lo=0.0,
                   unit="N/m")
        check_real(f"Vehicle.k3_stop_{axle}", getattr(vehicle, f"k3_stop_{axle}"), lo=0.0,
                   unit="N/m^3")
        bump = getattr(vehicle, f"bump_stop_{axle}")
        rebound = getattr(vehicle, f"rebound_stop_{axle}")
        check_real(f"Vehicle.bump_stop_{axle}", bump, unit="m")
        check_real(f"Vehicle.rebound_stop_{axle}", rebound, unit="m")
        if not vehicle.travel_stops or is_traced(vehicle):
            continue
        ds = vehicle.static_deflections()
        static = np.asarray(ds.f2 if axle == "f" else ds.r2, dtype=float)
        if static.ndim or not math.isfinite(float(static)):
            continue
        static, bump, rebound = float(static), float(bump), float(rebound)
        if not bump > static:
            raise ValueError(
                f"Vehicle.bump_stop_{axle} = {bump:g} m leaves no suspension travel: the "
                f"static suspension deflection is {static:g} m, so the accepted range is "
                f"({static:g}, inf) m (the bump stop must clear the ride height)"
            )
        if not rebound < static:
            raise ValueError(
                f"Vehicle.rebound_stop_{axle} = {rebound:g} m is outside the accepted range "
                f"(-inf, {static:g}) m: at ride height (static suspension deflection "
                f"{static:g} m) the suspension would already sit on its rebound stop"
            )


# ------------------------------------------------------------------- time in the air
class AirborneTime(NamedTuple):
    """Time each wheel spent off the road over a trajectory.

    Attributes:
        front, rear: total time in the air, s.
        flights_front, flights_rear: number of separate flights.
        longest_front, longest_rear: longest single flight, s.
    """

    front: float
    rear: float
    flights_front: int
    flights_rear: int
    longest_front: float
    longest_rear: float


def _flights(ts: np.ndarray, D: np.ndarray) -> tuple[float, int, float]:
    # Intervals where the tyre deformation is positive (uncompressed: the wheel is off the
    # road), with the crossing times interpolated linearly between samples.
    air = D > 0.0
    if not air.any():
        return 0.0, 0, 0.0

    def crossing(i):  # between samples i and i+1
        d0, d1 = D[i], D[i + 1]
        return ts[i] + (ts[i + 1] - ts[i]) * d0 / (d0 - d1)

    edges = np.flatnonzero(np.diff(air.astype(np.int8)))
    starts = [ts[0]] if air[0] else []
    ends = []
    for i in edges:
        (starts if air[i + 1] else ends).append(crossing(i))
    if air[-1]:
        ends.append(ts[-1])
    durations = np.asarray(ends) - np.asarray(starts)
    return float(durations.sum()), int(durations.size), float(durations.max())


def airborne_time(result, vehicle, road) -> AirborneTime:
    """How long each wheel was off the road, from the tyre deflection along a trajectory.

    A wheel is in the air while its tyre is not compressed (`D_1 > 0`, the tyre's
    deformation measured from its unloaded radius); meaningful for a vehicle with
    `unilateral_tyres=True` (a bilateral tyre pulls the wheel back instead). Crossing
    times are interpolated linearly between the saved samples, so the error is of the order
    of the save spacing squared times the deflection's curvature; save densely (`dt_save`)
    for short flights.

    Args:
        result: a `SimulationResult` (uses `ts`, `ys`, `speed_kmh`).
        vehicle: the vehicle that was simulated.
        road: the road it was simulated on.

    Returns:
        `AirborneTime` (seconds, counts).

    Example:
        >>> import jaxhump
        >>> from jaxhump import vehicles
        >>> car = vehicles.preset("small_car", unilateral_tyres=True)
        >>> road = jaxhump.Street.seed(h=0.0, A=0.0)
        >>> res = jaxhump.simulate(car, road, 30.0, 0.5)
        >>> vehicles.airborne_time(res, car, road).front
        0.0
    """
    ts = jnp.asarray(result.ts)
    ds = vehicle.static_deflections()
    speed = jnp.asarray(result.speed_kmh, dtype=float) * KMH_TO_MS
    x_fd, _, x_rd, _ = jax.vmap(lambda t: road.wheel_inputs(t, speed, vehicle.wheelbase))(ts)
    ys = jnp.asarray(result.ys)
    D_f = np.asarray(ys[:, 4] - ds.f1 - x_fd)
    D_r = np.asarray(ys[:, 6] - ds.r1 - x_rd)
    t = np.asarray(ts)
    f = _flights(t, D_f)
    r = _flights(t, D_r)
    return AirborneTime(f[0], r[0], f[1], r[1], f[2], r[2])
