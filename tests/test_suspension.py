"""Force elements of real vehicles: degressive dampers, travel stops, unilateral tyres.

References: trajectories of the seed vehicle pinned bit for bit
(tests/data/seed_trajectories.npz), an independent SciPy DOP853 model of
a dropped car with event-driven tyre contact, energy conservation with elastic stops,
Chrono's damper formula written out, and central differences for a damper gradient.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.integrate import solve_ivp

import jaxhump
from jaxhump.model import vehicles
from jaxhump.model.suspension import damper_force, stop_energy, stop_force, tyre_contact_force

DATA = Path(__file__).resolve().parent / "data"
FLAT = jaxhump.Street.seed(h=0.0, A=0.0)


# ---------------------------------------------------------------- the seed is untouched
def test_default_vehicle_trajectories_are_pinned_bit_for_bit():
    # With every force option off the vector field is the seed's, operation for operation.
    # The file was computed on main before those options existed, and computed again when
    # the springs' power became exp(n log |D|) (the same to 2 ulp), and again when quarter
    # powers came to be taken from square roots (closer to the exact power): each time the
    # RK4 run moved by 2e-16 m (3e-16 m the second time) and the adaptive runs by up to
    # 1.3e-7 m (1.1e-7 m), inside their tolerance (the step controller's choices follow the
    # last bits). Computed again when the pitch angle's sine and cosine came from
    # `jaxhump.core.trig.sincos` (within 1.5 ulp of libm's): the runs from equilibrium, RK4 and
    # adaptive, kept every bit; the seed's start moved by 7.2e-9 (in a rate; 8e-14 m in
    # x_b) and the smoothed run by 4.7e-8 (1.6e-10 m in x_b). And again when the road's
    # roughness sine did too: the RK4 run by 6e-17, the adaptive ones by up to 7.0e-8
    # (5.9e-10 m in x_b).
    ref = np.load(DATA / "seed_trajectories.npz")
    veh, road = jaxhump.Vehicle(), jaxhump.Street.seed()
    runs = {
        "exact": jaxhump.simulate(veh, road, 54.0, 1.0, dt_save=0.005),
        "seed_x0": jaxhump.simulate(veh, road, 47.6, 1.0, dt_save=0.005, x0="seed"),
        "smoothed": jaxhump.simulate(veh, jaxhump.Street.seed(corner_width=0.02), 54.0, 0.5,
                                     dt_save=0.005, smoothing=1e-3),
        "rk4": jaxhump.simulate(veh, road, 54.0, 0.5, dt_save=0.005, dt=1e-3),
    }
    for key, res in runs.items():
        assert np.array_equal(np.asarray(res.ys), ref[key]), key  # ==, not approx
    assert np.array_equal(np.asarray(runs["exact"].body_acc), ref["exact_acc"])


# ---------------------------------------------------------------- force laws
def chrono_degressive(c_c, d_c, c_e, d_e, vel):
    # ChSubsysDefs.cpp, DegressiveDamperForce::evaluate, with the sign flipped to jaxhump's
    # convention (tension positive): vel >= 0 is expansion.
    if vel >= 0:
        return c_e * vel / (1.0 + d_e * vel)
    return c_c * vel / (1.0 - d_c * vel)


def test_degressive_damper_is_chronos_formula():
    for v in np.linspace(-1.5, 1.5, 31):
        got = float(damper_force(9704.6, 4528.1, 1.0, 3.0, jnp.asarray(v), 0.0))
        assert got == pytest.approx(chrono_degressive(4528.1, 3.0, 9704.6, 1.0, v), rel=1e-14)
    # d = 0: the linear asymmetric damper
    assert float(damper_force(500.0, 359.7, 0.0, 0.0, jnp.asarray(-0.2), 0.0)) == -0.2 * 359.7
    # smoothed -> exact away from v = 0
    v = jnp.asarray(0.3)
    assert float(damper_force(2.0, 1.0, 1.0, 3.0, v, 1e-6)) == pytest.approx(
        float(damper_force(2.0, 1.0, 1.0, 3.0, v, 0.0)), rel=1e-12)


def test_degressive_dampers_in_the_vector_field():
    suv = vehicles.preset("suv")
    args = jaxhump.ModelArgs(suv, FLAT, jnp.asarray(10.0))
    y = jnp.zeros(8).at[1].set(-0.4)  # body moving down: both dampers compress at 0.4 m/s
    fr = jaxhump.forces(0.0, y, args)
    expect = -float(suv.c_f2d) * 0.4 / (1 + float(suv.d_f2d) * 0.4)
    assert float(fr.F_c["f2"]) == pytest.approx(expect, rel=1e-14)
    linear = dataclasses.replace(suv, degressive_dampers=False)
    assert float(jaxhump.forces(0.0, y, jaxhump.ModelArgs(linear, FLAT, 10.0)).F_c["f2"]) \
        == pytest.approx(-float(suv.c_f2d) * 0.4, rel=1e-14)


def test_stop_force_is_the_derivative_of_its_energy():
    kw = dict(bump_stop=0.20, rebound_stop=0.08, k=1.9e5, k3=1.25e8)
    dE = jax.grad(lambda D: stop_energy(D, **kw))
    for D in (-0.25, -0.21, -0.15, -0.1, -0.05, 0.0):
        assert float(stop_force(jnp.asarray(D), eps=0.0, **kw)) == pytest.approx(
            float(dE(jnp.asarray(D))), rel=1e-12, abs=1e-9)
    # free travel between the stops: no force
    assert float(stop_force(jnp.asarray(-0.15), eps=0.0, **kw)) == 0.0
    # the bump stop pushes (negative: compressive), the rebound stop pulls
    assert float(stop_force(jnp.asarray(-0.23), eps=0.0, **kw)) < 0
    assert float(stop_force(jnp.asarray(-0.05), eps=0.0, **kw)) > 0
    # 10 mm into the bump stop: k p + k3 p^3
    assert float(stop_force(jnp.asarray(-0.21), eps=0.0, **kw)) == pytest.approx(
        -(1.9e5 * 0.01 + 1.25e8 * 1e-6), rel=1e-9)
    # the smoothed stop converges to the exact one
    for D in (-0.23, -0.15, -0.05):
        assert float(stop_force(jnp.asarray(D), eps=1e-7, **kw)) == pytest.approx(
            float(stop_force(jnp.asarray(D), eps=0.0, **kw)), rel=1e-6, abs=1e-6)


def test_unilateral_tyre_never_pulls():
    rng = np.random.default_rng(0)
    F = jnp.asarray(rng.normal(0.0, 5000.0, 200))
    D = jnp.asarray(rng.normal(0.0, 0.01, 200))
    exact = np.asarray(tyre_contact_force(F, D, 3.0e5, 0.0))
    assert np.all(exact <= 0.0)
    assert np.all(exact[np.asarray(D) >= 0] == 0.0)
    pushing = (np.asarray(D) < 0) & (np.asarray(F) < 0)
    np.testing.assert_array_equal(exact[pushing], np.asarray(F)[pushing])
    smooth = np.asarray(tyre_contact_force(F, D, 3.0e5, 1e-9))
    far = np.abs(np.asarray(D)) > 1e-6
    np.testing.assert_allclose(smooth[far], exact[far], rtol=1e-6, atol=1e-3)


# ---------------------------------------------------------------- bad input
def test_vehicle_without_suspension_travel_is_refused():
    car = vehicles.preset("small_car")
    static = float(car.static_deflections().f2)
    with pytest.raises(ValueError, match=r"Vehicle.bump_stop_f = .* leaves no suspension "
                                         r"travel.*accepted range is \(0.15"):
        dataclasses.replace(car, bump_stop_f=static - 0.01)
    with pytest.raises(ValueError, match="Vehicle.bump_stop_r"):
        dataclasses.replace(car, bump_stop_r=0.0)
    with pytest.raises(ValueError, match="Vehicle.rebound_stop_f = .* accepted range"):
        dataclasses.replace(car, rebound_stop_f=static + 0.01)
    with pytest.raises(ValueError, match="Vehicle.k_stop_f"):
        dataclasses.replace(car, k_stop_f=-1.0)
    with pytest.raises(ValueError, match="Vehicle.d_f2u"):
        dataclasses.replace(car, d_f2u=float("nan"))
    with pytest.raises(ValueError, match="Vehicle.travel_stops"):
        dataclasses.replace(car, travel_stops="yes")
    # a softer spring that sags onto the bump stop is refused too (static deflection)
    with pytest.raises(ValueError, match="leaves no suspension travel"):
        dataclasses.replace(car, k_f2=car.k_f2 / 3)
    # with the stops off the same positions are not checked
    dataclasses.replace(car, k_f2=car.k_f2 / 3, travel_stops=False)


# ---------------------------------------------------------------- energy with stops
def energy(veh, y, fr):
    """Kinetic + elastic (springs, unilateral tyres, stops) + gravitational energy, J."""
    kin = 0.5 * (veh.m_b * y[1] ** 2 + veh.J * y[3] ** 2 + veh.m_f * y[5] ** 2
                 + veh.m_r * y[7] ** 2)
    springs = 0.5 * (veh.k_f2 * fr.D["f2"] ** 2 + veh.k_r2 * fr.D["r2"] ** 2)
    tyres = 0.5 * (veh.k_f1 * jnp.minimum(fr.D["f1"], 0.0) ** 2
                   + veh.k_r1 * jnp.minimum(fr.D["r1"], 0.0) ** 2)
    stops = (stop_energy(fr.D["f2"], veh.bump_stop_f, veh.rebound_stop_f, veh.k_stop_f,
                         veh.k3_stop_f)
             + stop_energy(fr.D["r2"], veh.bump_stop_r, veh.rebound_stop_r, veh.k_stop_r,
                           veh.k3_stop_r))
    grav = veh.g * (veh.m_b * y[0] + veh.m_f * y[4] + veh.m_r * y[6])
    return kin + springs + tyres + stops + grav


def test_elastic_stops_conserve_energy_in_a_free_oscillation():
    zero = {n: 0.0 for n in ("c_f1u", "c_f1d", "c_r1u", "c_r1d",
                             "c_f2u", "c_f2d", "c_r2u", "c_r2d")}
    car = vehicles.preset("small_car", **zero)
    assert car.travel_stops and car.unilateral_tyres
    y0 = jnp.zeros(8).at[0].set(-0.13).at[2].set(0.02)  # body pushed 130 mm down, pitched
    ts = np.linspace(0.0, 1.0, 2001)
    res = jaxhump.simulate(car, FLAT, 30.0, 1.0, ts=ts, x0=y0, rtol=1e-11, atol=1e-13,
                           max_humps=0)
    args = jaxhump.ModelArgs(car, FLAT, jnp.asarray(30.0 / 3.6))
    fr = jax.vmap(jaxhump.forces, in_axes=(0, 0, None))(res.ts, res.ys, args)
    E = np.asarray(jax.vmap(lambda y, f: energy(car, y, f))(res.ys, fr))
    # the stops really were hit, both of them, on both axles
    for axle in ("f", "r"):
        comp = -np.asarray(fr.D[axle + "2"])
        assert comp.max() - float(getattr(car, f"bump_stop_{axle}")) > 0.005
        assert float(getattr(car, f"rebound_stop_{axle}")) - comp.min() > 0.005
    scale = np.max(np.abs(E - E.min())) + abs(E[0])
    assert np.max(np.abs(E - E[0])) < 1e-8 * scale


# ---------------------------------------------------------------- time in the air
def dropped_car_reference(car, height, t_end):
    """SciPy DOP853 model of a car dropped from `height` (m) on a flat road.

    Written from the half-vehicle's equations; the tyres (no damping) push with k_1 D
    while compressed and are absent in the air, switched by terminal events at D_1 = 0.
    Returns the list of flights (start, end) of each wheel and the final state.
    """
    m_b, J, m_f, m_r, g = (float(getattr(car, n)) for n in ("m_b", "J", "m_f", "m_r", "g"))
    a, b = float(car.l_f), float(car.l_r)
    kf1, kr1, kf2, kr2 = (float(getattr(car, n)) for n in ("k_f1", "k_r1", "k_f2", "k_r2"))
    cf2, cr2 = float(car.c_f2u), float(car.c_r2u)
    assert cf2 == float(car.c_f2d) and float(car.c_f1u) == 0.0
    m_bf, m_br = m_b * b / (a + b), m_b * a / (a + b)
    ds_f1, ds_r1 = (m_bf + m_f) * g / kf1, (m_br + m_r) * g / kr1
    ds_f2, ds_r2 = m_bf * g / kf2, m_br * g / kr2

    def rhs(t, y, contact):
        xb, vb, th, w, xf, vf, xr, vr = y
        Ff = kf2 * (xb - ds_f2 - xf - a * math.sin(th)) + cf2 * (vb - vf - a * math.cos(th) * w)
        Fr = kr2 * (xb - ds_r2 - xr + b * math.sin(th)) + cr2 * (vb - vr + b * math.cos(th) * w)
        Tf = kf1 * (xf - ds_f1) if contact[0] else 0.0
        Tr = kr1 * (xr - ds_r1) if contact[1] else 0.0
        return [vb, -(Ff + Fr) / m_b - g, w, math.cos(th) / J * (Ff * a - Fr * b),
                vf, (Ff - Tf) / m_f - g, vr, (Fr - Tr) / m_r - g]

    def event(i):
        # D_1 = 0 of wheel i; while the wheel flies only a landing (D_1 falling) counts,
        # while it touches only a lift-off (D_1 rising), so a restart on the switching
        # surface does not fire the event it has just handled.
        def g_(t, y, contact):
            return y[4 + 2 * i] - (ds_f1, ds_r1)[i]

        g_.terminal = True
        g_.direction = 1.0 if contact[i] else -1.0
        return g_

    y = np.array([height, 0, 0, 0, height, 0, height, 0], dtype=float)
    contact = [y[4] - ds_f1 < 0, y[6] - ds_r1 < 0]
    flights = {0: [], 1: []}
    start = {i: (0.0 if not contact[i] else None) for i in (0, 1)}
    t = 0.0
    while t < t_end:
        sol = solve_ivp(rhs, (t, t_end), y, method="DOP853", rtol=1e-12, atol=1e-14,
                        events=(event(0), event(1)), args=(list(contact),))
        t, y = sol.t[-1], sol.y[:, -1]
        if sol.status != 1:
            break
        i = 0 if sol.t_events[0].size else 1
        t, y = sol.t_events[i][0], sol.y_events[i][0]
        contact[i] = not contact[i]
        if contact[i]:
            flights[i].append((start[i], t))
        else:
            start[i] = t
    for i in (0, 1):
        if not contact[i]:
            flights[i].append((start[i], t_end))
    return flights, y


def test_airborne_time_of_a_dropped_car_against_an_event_driven_reference():
    # Dampers at 30 % (worn): after the first landing each wheel bounces off the road again.
    new = vehicles.preset("small_car", travel_stops=False)
    car = dataclasses.replace(new, **{n: 0.3 * getattr(new, n)
                                      for n in ("c_f2u", "c_f2d", "c_r2u", "c_r2d")})
    height, t_end = 0.05, 1.0
    flights, y_end = dropped_car_reference(car, height, t_end)
    y0 = jnp.array([height, 0, 0, 0, height, 0, height, 0], dtype=float)
    res = jaxhump.simulate(car, FLAT, 30.0, t_end, x0=y0, dt_save=1e-4, rtol=1e-11,
                           atol=1e-13, max_humps=0)
    air = vehicles.airborne_time(res, car, FLAT)
    ref_front = sum(e - s for s, e in flights[0])
    ref_rear = sum(e - s for s, e in flights[1])
    assert len(flights[0]) >= 2 and len(flights[1]) >= 2  # dropped, then bounced off
    assert min(e - s for s, e in flights[0] + flights[1]) > 0.01  # real flights
    assert air.flights_front == len(flights[0]) and air.flights_rear == len(flights[1])
    assert air.front == pytest.approx(ref_front, abs=2e-6)
    assert air.rear == pytest.approx(ref_rear, abs=2e-6)
    assert air.longest_front == pytest.approx(max(e - s for s, e in flights[0]), abs=2e-6)
    np.testing.assert_allclose(np.asarray(res.ys[-1]), y_end, atol=1e-7)
    # the same drop with the seed's bilateral tyres: the tyre pulls the wheel down, so the
    # wheel never leaves the road by more than the static deflection's worth of tension
    pulled = dataclasses.replace(car, unilateral_tyres=False)
    res_b = jaxhump.simulate(pulled, FLAT, 30.0, t_end, x0=y0, dt_save=1e-4, rtol=1e-11,
                             atol=1e-13, max_humps=0)
    assert not np.allclose(np.asarray(res_b.ys[-1]), y_end, atol=1e-4)


# ---------------------------------------------------------------- gradients
def test_gradient_wrt_a_damper_coefficient_matches_central_differences():
    suv = vehicles.preset("suv")  # degressive dampers, stops, unilateral tyres
    road = jaxhump.Street.seed(h=0.06, s1=2.0, s2=10.0, A=0.0, t_on=0.1, n_humps=1,
                            corner_width=0.02)

    def metric(c):
        veh = dataclasses.replace(suv, c_f2u=c)
        res = jaxhump.simulate(veh, road, 25.0, 1.0, dt_save=2e-3, smoothing=1e-3,
                               rtol=1e-10, atol=1e-12, max_humps=4)
        return jnp.mean(res.body_acc**2)

    c0 = float(suv.c_f2u)
    grad = float(jax.grad(metric)(c0))
    h = 1e-3 * c0
    fd = (float(metric(c0 + h)) - float(metric(c0 - h))) / (2 * h)
    assert grad != 0.0
    assert grad == pytest.approx(fd, rel=1e-4)
