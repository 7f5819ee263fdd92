"""Endless streets (`Street.periodic`): the finite street's road, repeated; speed scans on it."""

import diffrax
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxhump
from jaxhump import FlatTop, MovingAverage, RoundTop, RumbleBars, SpeedProfile, Street, TandemCam
from jaxhump.vehicles import preset

# Each profile with and without enveloping (the street places a hump and its enveloped input
# the same way for either tyre model; TandemCam's reach is checked in the refusals).
CASES = [
    (RoundTop(), None),
    (FlatTop(), MovingAverage(0.2)),
    (RumbleBars(n_bars=3, pitch=1.0), None),
    (RumbleBars(n_bars=3, pitch=1.0), MovingAverage(0.2)),
]


@pytest.mark.parametrize("hump, enveloping", CASES,
                         ids=lambda x: "point" if x is None else type(x).__name__)
def test_road_equals_the_finite_street_over_three_humps(hump, enveloping):
    spacing, first_at = 12.0, 1.0
    endless = Street.periodic(hump, spacing, first_at=first_at, enveloping=enveloping)
    finite = Street.equally_spaced(hump, 3, spacing, first_at=first_at, enveloping=enveloping)
    # The fourth hump's enveloped input starts at first_at + 3 spacing - reach / 2 > 3 spacing.
    # Off the kinks (where the slope's side would be a matter of rounding).
    p = jnp.linspace(-3.0, 3.0 * spacing, 1501) + 1.234567e-4
    for a, b in zip(endless.height(p), finite.height(p)):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-12)
    assert float(jnp.max(endless.height(p)[0])) > 0.01
    speed, wheelbase = 30.0 / 3.6, 2.7
    t = jnp.linspace(0.0, 3.0 * spacing / speed, 801) + 1.234567e-5
    for a, b in zip(endless.wheel_inputs(t, speed, wheelbase),
                    finite.wheel_inputs(t, speed, wheelbase)):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-12)
    # And it repeats: one period further on, the same input (the flat road before the
    # first hump is not repeated backwards).
    q = jnp.linspace(first_at - 1.0, first_at + spacing, 501) + 1.234567e-4
    for a, b in zip(endless.height(q + 7.0 * spacing), endless.height(q)):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-12)
    assert float(jnp.max(jnp.abs(endless.height(jnp.linspace(-20.0, -0.5, 101))[0]))) == 0.0


def test_a_pattern_of_two_humps_repeats():
    pattern = Street(humps=(RoundTop(), FlatTop()), positions=jnp.array([2.0, 10.0]),
                     period_length=25.0, enveloping=MovingAverage(0.2))
    finite = Street(humps=(RoundTop(), FlatTop()) * 3,
                    positions=jnp.array([2.0, 10.0, 27.0, 35.0, 52.0, 60.0]),
                    enveloping=MovingAverage(0.2))
    p = jnp.linspace(0.0, 75.0, 7501) + 1.234567e-4
    for a, b in zip(pattern.height(p), finite.height(p)):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-12)
    assert float(pattern.hump_period(5.0)) == pytest.approx(5.0)


def test_period_origin_and_kink_times():
    hump = FlatTop()
    endless = Street.periodic(hump, 15.0, first_at=4.0, t_on=0.5)
    assert endless.is_periodic and not Street.equally_spaced(hump, 3, 15.0).is_periodic
    speed, wheelbase = 10.0, 2.7
    assert float(endless.hump_period(speed)) == 1.5
    assert float(endless.phase_origin) == 0.5
    assert float(endless.crossing_times(speed, wheelbase)[1]) == np.inf
    # Far down the street, the listed kinks are a long finite street's, in the window.
    long = Street.equally_spaced(hump, 80, 15.0, first_at=4.0, t_on=0.5)
    for t0, t1 in [(0.0, 2.0), (37.3, 39.1), (100.0, 101.5)]:
        bound = endless.humps_bound(speed, wheelbase, t0, t1)
        got = np.asarray(endless.kink_times(speed, wheelbase, t0, t1, bound))
        want = np.asarray(long.kink_times(speed, wheelbase, t0, t1))
        want = want[np.isfinite(want)]
        assert want.size > 0
        np.testing.assert_allclose(got[np.isfinite(got)], want, rtol=1e-13)
    with pytest.raises(TypeError, match="does not repeat"):
        Street.equally_spaced(hump, 3, 15.0).phase_origin  # noqa: B018


@pytest.mark.parametrize(
    "make, text",
    [
        (lambda: Street.periodic(RoundTop(), 3.0),
         "Street.period_length = 3 m is outside the accepted range [3.7, inf) m: one period "
         "must hold the hump (3.7 m) plus the enveloping reach (0 m)"),
        (lambda: Street.periodic(RoundTop(), 4.0, enveloping=TandemCam()),
         "Street.period_length = 4 m is outside the accepted range [4.38, inf) m"),
        (lambda: Street.periodic(RoundTop(), -1.0), "Street.period_length = -1 m is outside"),
        (lambda: Street.periodic(RoundTop(), "ten"), "Street.period_length = 'ten' is not a "
         "real number"),
        (lambda: Street.periodic(RoundTop(), float("nan")), "Street.period_length"),
        (lambda: Street.periodic("RoundTop", 10.0), "hump must be a hump profile"),
        (lambda: Street(humps=(RoundTop(),), positions=jnp.zeros(1), period_length=10.0,
                        speed_profile=SpeedProfile([0.0, 10.0], [30.0, 20.0])),
         "Street.speed_profile must be None on a periodic street (Street.period_length set): "
         "a speed profile makes the road non-periodic in time"),
    ],
)
def test_refusals_name_the_field(make, text):
    with pytest.raises((ValueError, TypeError)) as err:
        make()
    assert text in str(err.value)


def test_scan_refuses_a_finite_street_and_points_to_the_periodic_one():
    with pytest.raises(TypeError, match="Street.periodic and Street.seed build streets that do"):
        jaxhump.scan_speeds(jaxhump.Vehicle(), Street.equally_spaced(RoundTop(), 3, 20.0),
                            [20.0], t_end=4.0, progress=False)


def test_simulate_over_the_first_three_humps_equals_the_finite_street():
    car = preset("mid_size_car")
    endless = Street.periodic(RoundTop(), 10.0, first_at=1.0)
    finite = Street.equally_spaced(RoundTop(), 3, 10.0, first_at=1.0)
    # At 30 km/h the front wheel reaches the fourth hump (31 m) at 3.72 s.
    ts = jnp.linspace(0.0, 3.6, 361)
    a = jaxhump.simulate(car, endless, 30.0, 3.6, ts=ts, rtol=1e-10, atol=1e-12)
    b = jaxhump.simulate(car, finite, 30.0, 3.6, ts=ts, rtol=1e-10, atol=1e-12)
    scale = np.max(np.abs(np.asarray(b.ys)), axis=0)
    assert scale[0] > 1e-3
    np.testing.assert_allclose(a.ys, b.ys, rtol=0, atol=1e-7 * float(scale.max()))


def test_scan_poincare_points_are_simulate_states_at_the_strobe_times():
    car = preset("mid_size_car")
    street = Street.periodic(RoundTop(), 10.0)
    ds = jaxhump.scan_speeds(car, street, [20.0, 30.0], t_end=6.0, t_transient=2.0,
                             classify=False, progress=False)
    period = 10.0 / (np.array([20.0, 30.0]) / 3.6)
    np.testing.assert_allclose(ds.hump_period.values, period, rtol=1e-14)
    np.testing.assert_array_equal(ds.n_valid.values, [2, 4])
    np.testing.assert_allclose(ds.t_first.values, [2.0 * period[0], 2.0 * period[1]],
                               rtol=1e-12)
    assert ds.attrs["road_type"] == "Street" and np.all(ds.failed.values == 0)
    for i, v in enumerate([20.0, 30.0]):
        n = int(ds.n_valid.values[i])
        ts = float(ds.t_first.values[i]) + period[i] * np.arange(n)
        res = jaxhump.simulate(car, street, v, float(ts[-1]), ts=jnp.asarray(ts))
        ys = np.asarray(res.ys)
        scale = np.max(np.abs(ys), axis=0)
        assert scale[0] > 1e-3                                  # the car is moving
        for j, name in enumerate(jaxhump.STATE_NAMES):          # each state to its own scale
            err = np.max(np.abs(ds.poincare.values[i, :n, j] - ys[:, j]))
            assert err <= 1e-5 * scale[j], (v, name, err, scale[j])


def _mean_square_acc(params, adjoint):
    h, spacing = params
    street = Street.periodic(jaxhump.Sinusoidal(h=h, ramp=1.75), spacing, first_at=0.5)
    res = jaxhump.simulate(jaxhump.Vehicle(), street, 20.0, 2.0, dt=1e-3, smoothing=1e-3,
                           adjoint=adjoint)
    return jnp.mean(res.body_acc**2)


P0 = jnp.array([0.08, 6.0])                       # h (m), spacing (m): two humps in 2 s


def _central_differences(f):
    out = []
    for i, e in enumerate((1e-5, 1e-4)):
        step = jnp.zeros(2).at[i].set(e)
        out.append(float((f(P0 + step) - f(P0 - step)) / (2 * e)))
    return np.array(out)


def test_road_gradient_in_height_and_spacing_against_central_differences():
    # Reverse mode through the street itself: a functional of both wheels' inputs.
    t = jnp.linspace(0.0, 2.0, 801) + 1.234567e-5

    def f(params):
        h, spacing = params
        street = Street.periodic(jaxhump.Sinusoidal(h=h, ramp=1.75), spacing, first_at=0.5,
                                 enveloping=MovingAverage(0.2))
        return jnp.mean(jnp.stack(street.wheel_inputs(t, 20.0 / 3.6, 2.5)) ** 2)

    fd = _central_differences(f)
    assert np.all(np.abs(fd) > 1e-6)
    np.testing.assert_allclose(jax.grad(f)(P0), fd, rtol=1e-6)


def test_simulate_derivative_in_height_and_spacing_against_central_differences():
    # Forward mode (diffrax.ForwardMode), one direction per parameter.
    f = lambda p: _mean_square_acc(p, diffrax.ForwardMode())  # noqa: E731
    fd = _central_differences(f)
    assert np.all(np.abs(fd) > 1e-6)
    for i in range(2):
        _, d = jax.jvp(f, (P0,), (jnp.zeros(2).at[i].set(1.0),))
        assert float(d) == pytest.approx(fd[i], rel=1e-4)


def test_scan_loop_gradients_in_height_and_spacing_against_central_differences():
    # JAX's own forward and reverse modes through solve's scan loop agree with central
    # differences in the spacing too (the loop carries no diffrax adjoint).
    opts = jaxhump.SolverOptions(dt=1e-3, smoothing=1e-3, loop="scan").resolved(
        span=2.0, max_humps=0)

    def f(params):
        h, spacing = params
        street = Street.periodic(jaxhump.Sinusoidal(h=h, ramp=1.75), spacing, first_at=0.5)
        res = jaxhump.solve(jaxhump.Vehicle(), street, 20.0 / 3.6, jnp.zeros(8), 0.0, 2.0,
                            None, opts)
        return jnp.mean(res.body_acc**2)

    fd = _central_differences(f)
    assert np.all(np.abs(fd) > 1e-6)
    np.testing.assert_allclose(jax.grad(f)(P0), fd, rtol=1e-4)
    np.testing.assert_allclose(jax.jacfwd(f)(P0), fd, rtol=1e-4)


@pytest.mark.xfail(strict=True, reason="reverse mode through simulate in a street's layout "
                   "disagrees with central differences (finite streets too); forward mode "
                   "agrees: an open defect of the adjoint path, not of the road")
def test_simulate_reverse_mode_gradient_in_spacing():
    f = lambda p: _mean_square_acc(p, None)  # noqa: E731
    g = jax.grad(f)(P0)
    assert float(g[1]) == pytest.approx(_central_differences(f)[1], rel=1e-3)
