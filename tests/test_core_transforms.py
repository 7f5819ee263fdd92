"""`simulate` under jit and vmap, input checks before compilation, solver failures."""

from __future__ import annotations

import dataclasses

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxhump
import jaxhump.numerics.simulate as simulate_module

T_END = 0.5
TS = np.linspace(0.0, T_END, 51)
MAX_HUMPS = 32  # passed explicitly: a traced speed cannot size the corner list itself
VEH = jaxhump.Vehicle()
ROAD = jaxhump.Street.seed()
SPEEDS = np.array([47.6, 54.0, 64.0])


Y0 = VEH.seed_initial_state()  # computed once: inside a jit it may differ by an ulp


def plain(vehicle=VEH, road=ROAD, speed=54.0, **kw):
    res = jaxhump.simulate(vehicle, road, speed, T_END, ts=TS, x0=Y0, max_humps=MAX_HUMPS, **kw)
    return np.asarray(res.ys), np.asarray(res.body_acc)


def stack(trees):
    return jax.tree.map(lambda *xs: jnp.stack(xs), *trees)


# ---------------------------------------------------------------- jit and vmap
# Adaptive step control is discontinuous at the ulp level: an initial state or constant
# that XLA folds differently inside a jit (e.g. `x0="seed"` computed in the graph) can flip
# one step's acceptance and move the result by ~rtol. So everything a plain call computes
# outside the solve is passed in as an argument here, and the answers agree to the bit.
@pytest.fixture(scope="module")
def speed_fn():
    @jax.jit
    @eqx.debug.assert_max_traces(max_traces=1)
    def f(vehicle, road, speed, ts, y0):
        res = jaxhump.simulate(vehicle, road, speed, T_END, ts=ts, x0=y0, max_humps=MAX_HUMPS)
        return res.ys, res.body_acc

    return f


def test_jit_equals_plain_and_does_not_retrace(speed_fn):
    for v in SPEEDS:
        ys, acc = speed_fn(VEH, ROAD, jnp.asarray(v), jnp.asarray(TS), Y0)
        ys0, acc0 = plain(speed=float(v))
        np.testing.assert_allclose(np.asarray(ys), ys0, rtol=0, atol=1e-13)
        np.testing.assert_allclose(np.asarray(acc), acc0, rtol=0, atol=1e-11)
    # A different vehicle and road of the same structure reuse the trace too.
    speed_fn(dataclasses.replace(VEH, m_b=1000.0), ROAD.with_seed_layout(s1=0.4),
             jnp.asarray(np.float64(50.0)), jnp.asarray(TS), Y0)


def test_jit_with_seed_start_in_graph_agrees_to_solver_tolerance():
    f = jax.jit(lambda v: jaxhump.simulate(VEH, ROAD, v, T_END, ts=TS, x0="seed",
                                           max_humps=MAX_HUMPS).ys)
    ys = np.asarray(f(54.0))
    ys0 = np.asarray(jaxhump.simulate(VEH, ROAD, 54.0, T_END, ts=TS, x0="seed",
                                      max_humps=MAX_HUMPS).ys)
    np.testing.assert_allclose(ys, ys0, rtol=0, atol=1e-6)


# Under vmap XLA batches (and may fuse) the arithmetic differently, so adaptive solves can
# differ by ~rtol through flipped step decisions; fixed steps have none and agree to the bit
# provided the road has rounded corners: a stage that lands on an exact corner (54 km/h on
# a 1e-4 s grid does) takes one slope or the other depending on the last ulp.
DT = 2e-4
ROUND = jaxhump.Street.seed(corner_width=0.01)


def test_vmap_over_speeds():
    def f(v, ts, y0, dt=None):
        road = ROAD if dt is None else ROUND
        return jaxhump.simulate(VEH, road, v, T_END, ts=ts, x0=y0, max_humps=MAX_HUMPS,
                                dt=dt).ys

    adaptive = jax.jit(jax.vmap(f, in_axes=(0, None, None)))
    fixed = jax.jit(jax.vmap(lambda v, ts, y0: f(v, ts, y0, DT), in_axes=(0, None, None)))
    ys_a = np.asarray(adaptive(jnp.asarray(SPEEDS), jnp.asarray(TS), Y0))
    ys_f = np.asarray(fixed(jnp.asarray(SPEEDS), jnp.asarray(TS), Y0))
    for i, v in enumerate(SPEEDS):
        np.testing.assert_allclose(ys_a[i], plain(speed=float(v))[0], rtol=0, atol=1e-6)
        np.testing.assert_allclose(ys_f[i], plain(road=ROUND, speed=float(v), dt=DT)[0],
                                   rtol=0, atol=1e-12)


def test_vmap_over_vehicles_and_roads():
    vehicles = [dataclasses.replace(VEH, m_b=m, c_f2u=c) for m, c in [(1100.0, 450.0),
                                                                        (1250.0, 550.0)]]
    roads = [jaxhump.Street.seed(s1=s1, s2=s2, h=h, corner_width=0.01) for s1, s2, h in [(0.4, 0.6, 0.02),
                                                                     (0.55, 0.5, 0.03)]]

    def f(vehicle, road):
        return jaxhump.simulate(vehicle, road, 54.0, T_END, ts=TS, x0=Y0,
                                max_humps=MAX_HUMPS, dt=DT).ys

    ys = np.asarray(jax.vmap(f)(stack(vehicles), stack(roads)))
    for i in range(2):
        np.testing.assert_allclose(ys[i], plain(vehicles[i], roads[i], dt=DT)[0], rtol=0,
                                   atol=1e-12)


def test_vector_field_vmaps_over_states_and_times():
    args = jaxhump.ModelArgs(VEH, ROAD, jnp.asarray(15.0))
    ys = jnp.asarray(np.random.default_rng(1).normal(scale=1e-2, size=(5, 8)))
    ts = jnp.linspace(0.0, 1.0, 5)
    batched = jax.vmap(jaxhump.vector_field, in_axes=(0, 0, None))(ts, ys, args)
    for i in range(5):
        np.testing.assert_allclose(batched[i], jaxhump.vector_field(ts[i], ys[i], args),
                                   rtol=1e-13, atol=1e-13)


# ---------------------------------------------------------------- bad input
@pytest.fixture
def no_compile(monkeypatch):
    """Any call that reaches the compiled solve fails the test."""

    def refuse(*args, **kwargs):
        raise AssertionError("reached the compiled solve")

    monkeypatch.setattr(simulate_module, "_simulate_core", refuse)


SIM_CASES = [
    (dict(speed_kmh=-5.0), r"speed_kmh = -5 km/h is outside the accepted range \(0, 500\]"),
    (dict(speed_kmh=0.0), r"speed_kmh = 0 km/h .*\(0, 500\]"),
    (dict(speed_kmh=501.0), r"speed_kmh = 501 km/h .*\(0, 500\]"),
    (dict(speed_kmh=float("nan")), r"speed_kmh = nan"),
    (dict(speed_kmh=float("inf")), r"speed_kmh = inf"),
    (dict(speed_kmh=np.array([50.0, 60.0])), r"speed_kmh must be one speed .* shape \(2,\)"),
    (dict(x0="bogus"), r"x0 = 'bogus' is not one of 'equilibrium', 'seed'"),
    (dict(x0=np.zeros(7)), r"x0 must have shape \(8,\), got shape \(7,\)"),
    (dict(x0=np.r_[np.zeros(7), np.nan]), r"x0 = nan \(in an array of shape \(8,\)\)"),
    (dict(t0=2.0), r"t_end = 1 s is outside the accepted range \(2, inf\) s \(after t0\)"),
    (dict(t0=float("nan")), r"t0 = nan"),
    (dict(t_end=-1.0), r"t_end = -1 s is outside the accepted range \(0, inf\) s \(after t0\)"),
    (dict(dt=-1e-3), r"dt = -0.001 s is outside the accepted range \(0, 0.01\] s"),
    (dict(rtol=0.0), r"rtol = 0 is outside the accepted range \(0, 0.1\]"),
    (dict(ts=[0.0, 0.5, 0.2]), r"ts must be non-decreasing"),
    (dict(ts=[0.0, 0.5, 1.5]), r"ts = 1.5 \(in an array of shape \(3,\)\) s is outside .*\[0, 1\]"),
    (dict(max_steps=0), r"max_steps = 0 is outside the accepted range: an integer >= 1"),
    (dict(max_humps=2.5), r"max_humps = 2.5 is outside the accepted range: an integer >= 0"),
]


@pytest.mark.parametrize("kwargs, message", SIM_CASES)
def test_simulate_refuses_bad_input_before_compiling(no_compile, kwargs, message):
    call = dict(vehicle=VEH, road=ROAD, speed_kmh=54.0, t_end=1.0)
    call.update(kwargs)
    with pytest.raises(ValueError, match=message):
        jaxhump.simulate(**call)


@pytest.mark.parametrize(
    "make, message",
    [
        (lambda: jaxhump.Vehicle(m_b=-1.0), r"Vehicle.m_b = -1 kg is outside the accepted range \(0, inf\)"),
        (lambda: jaxhump.Vehicle(m_f=0.0), r"Vehicle.m_f = 0 kg .*\(0, inf\)"),
        (lambda: jaxhump.Vehicle(J=float("nan")), r"Vehicle.J = nan"),
        (lambda: jaxhump.Vehicle(k_f2=float("inf")), r"Vehicle.k_f2 = inf"),
        (lambda: jaxhump.Vehicle(c_r2d=-1.0), r"Vehicle.c_r2d = -1 N\*s/m .*\[0, inf\)"),
        (lambda: jaxhump.Street.seed(s1=0.0), r"Street.seed s1 = 0 m .*\(0, 50\]"),
        (lambda: jaxhump.Street.seed(s2=-0.1), r"Street.seed s2 = -0.1 m .*\(0, inf\)"),
        (lambda: jaxhump.Street.seed(h=float("nan")), r"Street.seed h = nan"),
        (lambda: jaxhump.Street.seed(n_humps=2.5), r"Street.seed n_humps = 2.5 is not a whole number"),
        (lambda: jaxhump.Street.seed(corner_width=0.3), r"Street.seed corner_width = 0.3 m .*\[0, 0.125\]"),
        (lambda: jaxhump.Street.seed(rear_wheel="lead"), r"Street.seed rear_wheel = 'lead' is not one of"),
        (lambda: jaxhump.Street.seed_from_width_duty(1.0, 1.2), r"duty = 1.2 is outside the accepted range \(0, 1\)"),
        (lambda: jaxhump.Street.seed_from_width_duty(1.0, 0.0), r"duty = 0 .*\(0, 1\)"),
        (lambda: jaxhump.Street.seed_from_width_duty(-1.0, 0.5), r"width = -1 m .*\(0, inf\)"),
    ],
)
def test_parameters_refuse_bad_values(make, message):
    with pytest.raises(ValueError, match=message):
        make()


# ---------------------------------------------------------------- solver failure
def test_step_limit_raises_solver_error():
    with pytest.raises(jaxhump.SolverError, match="max_steps = 10"):
        jaxhump.simulate(VEH, ROAD, 54.0, T_END, ts=TS, max_humps=MAX_HUMPS, max_steps=10)


def test_diverging_fixed_step_raises_solver_error():
    # RK4 with a step of 10 ms (the longest accepted) far beyond its stability limit for the
    # wheel hop on tyres of 1e8 N/m (some 1600 rad/s).
    stiff = dataclasses.replace(VEH, k_f1=1e8, k_r1=1e8)
    with pytest.raises(jaxhump.SolverError,
                       match=r"left its physical bound: \w+ = \S+ at t = .* at 54 km/h"):
        jaxhump.simulate(stiff, ROAD, 54.0, 5.0, dt=0.01, dt_save=0.01)


def test_failures_raise_under_jit_too():
    @jax.jit
    def limited(v):
        return jaxhump.simulate(VEH, ROAD, v, T_END, ts=TS, max_humps=MAX_HUMPS,
                                max_steps=10).ys

    with pytest.raises(Exception, match="solver failed"):
        jax.block_until_ready(limited(54.0))

    @jax.jit
    def diverging(v):
        stiff = dataclasses.replace(VEH, k_f1=1e8, k_r1=1e8)  # see the test above
        return jaxhump.simulate(stiff, ROAD, v, 5.0, dt=0.01, dt_save=0.01, max_humps=8).ys

    with pytest.raises(Exception, match="non-finite"):
        jax.block_until_ready(diverging(54.0))
