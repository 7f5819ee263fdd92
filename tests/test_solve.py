"""SolverOptions, the one solve, the chunked map and the road interface they ask for."""

import dataclasses
import warnings

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxhump
from jaxhump.numerics.batch import map_chunked, report_failures


class FlatRoad(jaxhump.AbstractRoad):
    """A road that is flat everywhere: the least a road must implement."""

    def height(self, p):
        return jnp.zeros_like(p), jnp.zeros_like(p)

    def wheel_inputs(self, t, speed, wheelbase):
        zero = jnp.zeros_like(jnp.asarray(t, dtype=float))
        return zero, zero, zero, zero

    def kink_times(self, speed, wheelbase, t0, t1, max_humps):
        return jnp.zeros((0,))

    @property
    def has_kinks(self):
        return False


@pytest.mark.parametrize("kwargs, error, message", [
    (dict(rtol=0.0), ValueError, r"rtol = 0 is outside the accepted range \(0, 0.1\]"),
    (dict(atol=-1.0), ValueError, r"atol = -1 is outside"),
    (dict(dt=0.0), ValueError, r"dt = 0 s is outside"),
    (dict(smoothing=-1e-3), ValueError, r"smoothing = -0.001 is outside"),
    (dict(max_steps=10.5), ValueError, r"max_steps = 10.5 is outside .* an integer >= 1"),
    (dict(max_humps=-1), ValueError, r"max_humps = -1 is outside .* an integer >= 0"),
    (dict(jump_times="all"), ValueError, r"jump_times = 'all' is not one of 'road', 'none'"),
    (dict(solver="dopri8"), TypeError, r"solver must be a diffrax solver"),
    (dict(loop="while"), ValueError, r"loop = 'while' is not one of 'diffrax', 'scan'"),
    (dict(loop="scan"), ValueError, r"loop = 'scan' needs a fixed step: give dt"),
    (dict(loop="scan", dt=1e-3, solver=diffrax.Kvaerno5()), TypeError,
     r"loop = 'scan' needs an explicit Runge-Kutta solver .* got Kvaerno5"),
])
def test_solver_options_refuse_bad_values_at_construction(kwargs, error, message):
    with pytest.raises(error, match=message):
        jaxhump.SolverOptions(**kwargs)


def test_keywords_are_shorthand_for_options_fields():
    base = jaxhump.SolverOptions(rtol=1e-6, atol=1e-9)
    both = jaxhump.SolverOptions.from_keywords(base, rtol=1e-7, dt=None)
    assert (both.rtol, both.atol, both.dt) == (1e-7, 1e-9, None)
    assert jaxhump.SolverOptions.from_keywords(base) is base
    resolved = base.resolved(span=1.0, max_humps=8)
    assert resolved.max_steps == jaxhump.default_max_steps(1.0) == 24096
    assert resolved.max_humps == 8 and type(resolved.solver).__name__ == "Dopri8"
    # Equal options hash equal: one compilation for both.
    assert hash(resolved) == hash(base.resolved(span=1.0, max_humps=8))


def test_options_and_keywords_give_the_same_trajectory():
    veh, road = jaxhump.Vehicle(), jaxhump.Street.seed()
    a = jaxhump.simulate(veh, road, 54.0, 0.3, rtol=1e-6, atol=1e-9)
    b = jaxhump.simulate(veh, road, 54.0, 0.3,
                         options=jaxhump.SolverOptions(rtol=1e-6, atol=1e-9))
    np.testing.assert_array_equal(np.asarray(a.ys), np.asarray(b.ys))
    assert bool(a.ok) and a.result == diffrax.RESULTS.successful and int(a.num_steps) > 0


def test_any_abstract_road_drives_simulate_as_the_hump_road_does():
    # A road of zero humps gives the same inputs as the flat road: with no jump times told
    # to either controller, the two runs are the same computation.
    veh = jaxhump.Vehicle()
    flat = jaxhump.simulate(veh, FlatRoad(), 50.0, 1.0)
    humps = jaxhump.simulate(veh, jaxhump.Street.seed(h=0.0, A=0.0), 50.0, 1.0,
                             options=jaxhump.SolverOptions(jump_times="none"))
    np.testing.assert_allclose(np.asarray(flat.ys), np.asarray(humps.ys), rtol=0, atol=1e-15)
    assert np.max(np.abs(np.asarray(flat.ys))) < 1e-8  # near the equilibrium it starts at
    assert np.isnan(float(flat.hump_period))  # a flat road does not repeat


def test_scan_refuses_a_road_that_does_not_repeat_by_name():
    with pytest.raises(TypeError, match="this FlatRoad does not repeat"):
        jaxhump.scan_speeds(jaxhump.Vehicle(), FlatRoad(), [50.0], t_end=1.0)


def test_comfort_refuses_a_road_without_crossing_times():
    with pytest.raises(TypeError, match="FlatRoad does not say when a vehicle enters"):
        jaxhump.comfort_vs_speed(jaxhump.Vehicle(), FlatRoad(), [50.0], progress=False)


def test_humps_bound_is_a_power_of_two_that_covers_the_span():
    road = jaxhump.Street.seed(s1=0.4, s2=0.4)
    n = road.humps_bound(60 / 3.6, 2.5, 0.3, 1.524)
    assert n == 64 and n >= (60 / 3.6) * (1.524 - 0.3) / 0.8 + 2 * 2.5 / 0.8
    assert FlatRoad().humps_bound(60 / 3.6, 2.5, 0.0, 1.0) == 0


def test_map_chunked_pads_slices_and_keeps_finished_chunks_on_interrupt():
    calls = []

    def double(x, y):
        calls.append(x.shape)
        if len(calls) == 3:
            raise KeyboardInterrupt
        return {"x": 2 * x, "y": y + 1}

    with pytest.warns(UserWarning, match="demo interrupted: returning the 4 of 5 points"):
        out = map_chunked(double, [np.arange(5.0), np.zeros((5, 2))], chunk_size=2,
                          progress=False, unit="point", name="demo")
    assert calls == [(2,), (2,), (2,)]  # the last chunk was padded to the chunk size
    assert not out.complete and out.n_done == 4
    np.testing.assert_array_equal(out.outputs["x"], [0.0, 2.0, 4.0, 6.0])
    assert out.outputs["y"].shape == (4, 2)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        full = map_chunked(lambda x: x[:, None] * np.ones(3), [np.arange(5.0)], chunk_size=2,
                           progress=False)
    assert full.complete and full.outputs.shape == (5, 3)


def test_report_failures_names_the_speeds():
    ok = np.array([True, False, True, False])
    with pytest.raises(jaxhump.SolverError, match=r"it failed at 2, 4 km/h; try again"):
        report_failures([1.0, 2.0, 3.0, 4.0], ok, what="it failed", hint="try again")
    with pytest.warns(UserWarning, match="it failed at 2, 4 km/h"):
        mask = report_failures([1.0, 2.0, 3.0, 4.0], ok, what="it failed", hint="",
                               on_failure="nan")
    np.testing.assert_array_equal(mask, ~ok)


def test_kink_times_for_the_lyapunov_routine_follow_the_road():
    args = jaxhump.ModelArgs(jaxhump.Vehicle(), jaxhump.Street.seed(), jnp.asarray(15.0))
    kinks = jaxhump.KinkTimes.for_model(args, 0.1)
    assert isinstance(kinks, eqx.Module) and kinks.max_humps == args.road.humps_bound(
        15.0, args.vehicle.wheelbase, 0.0, 0.1)
    got = np.asarray(kinks(0.0, 0.1, args))
    want = np.asarray(args.road.kink_times(15.0, args.vehicle.wheelbase, 0.0, 0.1,
                                           kinks.max_humps))
    np.testing.assert_array_equal(got, want)
    rounded = jaxhump.ModelArgs(jaxhump.Vehicle(), jaxhump.Street.seed(corner_width=0.02),
                                jnp.asarray(15.0))
    assert jaxhump.KinkTimes.for_model(rounded, 0.1) is None


def _fixed_step_pair(solver, road, dt, span):
    base = jaxhump.SolverOptions(solver=solver, dt=dt, smoothing=1e-3)
    return [dataclasses.replace(base, loop=loop).resolved(span=span, max_humps=0)
            for loop in ("diffrax", "scan")]


@pytest.mark.parametrize("solver, road", [
    (jaxhump.RK4(), jaxhump.Street.seed()),
    (diffrax.Dopri5(), jaxhump.Street.equally_spaced(
        jaxhump.RoundTop(), 2, 8.0, first_at=1.0, enveloping=jaxhump.MovingAverage(0.2))),
])
def test_scan_loop_takes_diffrax_fixed_steps(solver, road):
    # The scan loop is the same method on the same step grid as diffrax's ConstantStepSize
    # (to rounding: the step times agree to 1e-15).
    vehicle = jaxhump.vehicles.small_car()
    span, dt = 0.8, 2e-3
    opts = _fixed_step_pair(solver, road, dt, span)
    res = [jaxhump.solve(vehicle, road, 30.0 / 3.6, jnp.zeros(8), 0.0, span, None, o)
           for o in opts]
    assert [int(r.num_steps) for r in res] == [400, 400]
    assert all(bool(r.ok) for r in res)
    np.testing.assert_allclose(res[1].ts, res[0].ts, rtol=1e-15, atol=0)
    scale = np.max(np.abs(np.asarray(res[0].ys)), axis=0)
    assert scale[0] > 1e-4                                   # the body moves
    err = np.max(np.abs(np.asarray(res[1].ys - res[0].ys)), axis=0) / scale
    assert np.all(err <= 1e-10), err                        # each state to its own scale
    np.testing.assert_allclose(res[1].body_acc, res[0].body_acc, rtol=1e-10, atol=1e-10)


def test_entry_points_that_save_at_given_times_refuse_the_scan_loop():
    opts = jaxhump.SolverOptions(dt=1e-3, loop="scan")
    with pytest.raises(ValueError, match="simulate and comfort_vs_speed save at given times"):
        jaxhump.simulate(jaxhump.Vehicle(), jaxhump.Street.seed(), 50.0, 0.2, options=opts)
    with pytest.raises(ValueError, match="simulate and comfort_vs_speed save at given times"):
        jaxhump.comfort_vs_speed(jaxhump.Vehicle(), jaxhump.Street.seed(), [50.0], options=opts,
                                 progress=False)


def test_scan_loop_reports_the_step_limit_and_refuses_save_times():
    opts = jaxhump.SolverOptions(dt=1e-2, max_steps=10, loop="scan").resolved(
        span=0.2, max_humps=0)
    res = jaxhump.solve(jaxhump.Vehicle(), jaxhump.Street.seed(), 15.0, jnp.zeros(8), 0.0, 0.2,
                        None, opts)
    assert res.result == diffrax.RESULTS.max_steps_reached and not bool(res.ok)
    assert int(np.sum(np.isfinite(np.asarray(res.ts)))) == 10
    with pytest.raises(ValueError, match="loop = 'scan' saves every step"):
        jaxhump.solve(jaxhump.Vehicle(), jaxhump.Street.seed(), 15.0, jnp.zeros(8), 0.0, 0.2,
                      jnp.linspace(0.0, 0.2, 5), opts)


@pytest.mark.parametrize("vehicle, smoothing", [
    (jaxhump.Vehicle(), 1e-3),
    (jaxhump.Vehicle(), 0.0),
    (jaxhump.vehicles.preset("small_car", unilateral_tyres=True, travel_stops=True), 1e-3),
    (jaxhump.vehicles.preset("suv", travel_stops=True), 1e-3),
    (jaxhump.vehicles.preset("suv", travel_stops=True), 0.0),
], ids=["seed", "seed, exact", "small_car, tyres and stops",
        "suv, degressive dampers, tyres and stops", "suv, exact"])
def test_solve_with_tangents_is_the_forward_derivative_of_the_scan_loop(vehicle, smoothing):
    # The forward sensitivities carried beside the state are the JVP of the discrete
    # solution, along every direction of the road's parameters (here height and width of
    # rounded trapezoids, and the roughness's amplitude), with every force element.
    opts = jaxhump.SolverOptions(dt=2e-3, smoothing=smoothing, loop="scan").resolved(
        span=0.6, max_humps=0)

    def road_of(p):
        return jaxhump.Street.seed(h=p[0], s1=p[1], s2=0.6, A=p[2], corner_width=0.05)

    def ys_of(p):
        res = jaxhump.solve(vehicle, road_of(p), 12.0, jnp.zeros(8), 0.0, 0.6, None, opts)
        return res.ys, res.body_acc, res.pitch_acc

    p = jnp.array([0.04, 0.5, 1e-3])
    directions = jnp.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.3, -0.2, 2.0]])
    res, tangents = jaxhump.solve_with_tangents(vehicle, road_of, p, directions, 12.0,
                                                jnp.zeros(8), 0.0, 0.6, opts)
    plain = jaxhump.solve(vehicle, road_of(p), 12.0, jnp.zeros(8), 0.0, 0.6, None, opts)
    assert bool(res.ok) and np.array_equal(np.asarray(res.ts), np.asarray(plain.ts))
    np.testing.assert_allclose(res.ys, plain.ys, rtol=0, atol=1e-14)
    np.testing.assert_allclose(res.body_acc, plain.body_acc, rtol=0, atol=1e-11)
    for i, e in enumerate(directions):
        _, (dys, dbody, dpitch) = jax.jvp(ys_of, (p,), (e,))
        assert float(jnp.max(jnp.abs(dys))) > 1e-3                # the direction moves it
        np.testing.assert_allclose(tangents.ys[i], dys, rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(tangents.body_acc[i], dbody, rtol=1e-10, atol=1e-9)
        np.testing.assert_allclose(tangents.pitch_acc[i], dpitch, rtol=1e-10, atol=1e-9)
    with pytest.raises(ValueError, match=r"directions has shape \(3,\); the accepted shape "
                                         r"is \(k, 3\): k directions of p"):
        jaxhump.solve_with_tangents(vehicle, road_of, p, directions[0], 12.0, jnp.zeros(8),
                                    0.0, 0.6, opts)
    with pytest.raises(ValueError, match="solve_with_tangents needs SolverOptions"):
        jaxhump.solve_with_tangents(vehicle, road_of, p, directions, 12.0, jnp.zeros(8), 0.0,
                                    0.6, jaxhump.SolverOptions(dt=2e-3).resolved(
                                        span=0.6, max_humps=0))
