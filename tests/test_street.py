"""Streets of humps: layout, kinks for the step control, speed profiles, simulation."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.integrate import quad

import jaxhump
from jaxhump import FlatTop, MovingAverage, RoundTop, SpeedProfile, Street, Trapezoid


def test_equally_spaced_and_mixed_layouts():
    st = Street.equally_spaced(RoundTop(), 3, spacing=70.0, first_at=10.0)
    np.testing.assert_allclose(st.positions, [10.0, 80.0, 150.0])
    z, _ = st.height(jnp.array([11.85, 81.85, 151.85, 50.0]))
    np.testing.assert_allclose(z, [0.075, 0.075, 0.075, 0.0], atol=1e-15)
    mixed = Street(humps=(RoundTop(), FlatTop(), jaxhump.Sinusoidal()),
                   positions=jnp.array([5.0, 40.0, 120.0]))
    assert float(mixed.height(44.0)[0]) == pytest.approx(0.075)
    assert float(mixed.height(122.4)[0]) == pytest.approx(0.12)
    assert float(mixed.hump_period(10.0)) == pytest.approx(5.75)


@pytest.mark.parametrize(
    "make, text",
    [
        (lambda: Street(humps=(RoundTop(), FlatTop()), positions=jnp.array([0.0, 3.0])),
         "Street humps 0 (RoundTop, 0-3.7 m) and 1 (FlatTop) overlap: Street.positions[1] = 3 m "
         "is outside the accepted range [3.7, inf) m"),
        (lambda: Street(humps=(RoundTop(),), positions=jnp.array([0.0, 3.0])),
         "Street.positions must have shape (1,)"),
        (lambda: Street(humps=RoundTop(), positions=jnp.array([0.0])), "tuple of profiles"),
        (lambda: Street(humps=(), positions=jnp.zeros(0)), "non-empty tuple"),
        (lambda: Street.equally_spaced(RoundTop(), 3, spacing=2.0), "spacing = 2 m is outside "
         "the accepted range [3.7, inf) m"),
        (lambda: Street.equally_spaced(RoundTop(), 0, spacing=20.0), "n_humps = 0"),
        (lambda: Street.equally_spaced(Trapezoid(), 2, spacing=0.6,
                                       enveloping=MovingAverage(0.8)),
         "MovingAverage reach (contact length) = 0.8 m is outside the accepted range (0, 0.6] m"),
        (lambda: Street(humps=(jaxhump.RumbleBars(pitch=0.5),), positions=jnp.zeros(1),
                        enveloping=jaxhump.TandemCam()),
         "TandemCam reach (contact length) = 0.68 m is outside the accepted range (0, 0.5] m"),
        (lambda: SpeedProfile([0.0, 10.0, 20.0], [30.0, 0.0, 30.0]),
         "SpeedProfile.speeds_kmh[1] = 0 km/h at position 10 m is outside the accepted range "
         "(0, 250] km/h (a speed profile that reaches zero never passes that point)"),
        (lambda: SpeedProfile([0.0, 10.0, 10.0], [30.0, 20.0, 30.0]),
         "SpeedProfile.positions[2] = 10 m is outside the accepted range (10, inf) m"),
        (lambda: SpeedProfile([0.0, 10.0], [30.0, -5.0]), "SpeedProfile.speeds_kmh[1] = -5"),
        (lambda: SpeedProfile([0.0], [30.0]), "at least 2 positions"),
    ],
)
def test_bad_layouts_are_refused_by_name(make, text):
    with pytest.raises((ValueError, TypeError)) as err:
        make()
    assert text in str(err.value)


def _numeric_slope_jumps(street, lo, hi, n=400001):
    # Independent of `kinks()`: where the finite-difference slope changes between samples.
    p = np.linspace(lo, hi, n)
    z = np.asarray(street.point_height(jnp.asarray(p))[0])
    slope = np.diff(z) / np.diff(p)
    jumps = np.abs(np.diff(slope)) > 1e-3
    return p[1:-1][jumps]


def test_kink_positions_are_the_real_slope_jumps():
    street = Street(humps=(RoundTop(), jaxhump.Sinusoidal(), FlatTop()),
                    positions=jnp.array([2.0, 10.0, 20.0]))
    kinks = np.asarray(street.kink_positions())
    assert kinks.shape == (2 + 0 + 4,)              # round-top 2, sinusoid none, table 4
    found = _numeric_slope_jumps(street, 0.0, 32.0)
    # Every numerically found jump lies within one sample of a listed kink, and back.
    step = 32.0 / 400000
    assert np.all(np.min(np.abs(found[:, None] - kinks[None, :]), axis=1) <= 2 * step)
    assert np.all(np.min(np.abs(kinks[:, None] - found[None, :]), axis=1) <= 2 * step)


def test_kink_times_with_and_without_speed_profile():
    street = Street(humps=(FlatTop(),), positions=jnp.array([10.0]))
    v, wb = 5.0, 2.5
    t = np.asarray(street.kink_times(v, wb, 0.0, 100.0))
    expect = np.sort(np.concatenate([(10.0 + np.asarray(FlatTop().kinks())) / v,
                                     (10.0 + wb + np.asarray(FlatTop().kinks())) / v]))
    np.testing.assert_allclose(t, expect, rtol=1e-14)
    assert np.all(np.isinf(np.asarray(street.kink_times(v, wb, 0.0, 1.0))))
    smooth = Street(humps=(jaxhump.Sinusoidal(),), positions=jnp.array([10.0]))
    assert not smooth.has_kinks and smooth.kink_times(v, wb, 0.0, 9.0).shape == (0,)
    assert not Street(humps=(FlatTop(),), positions=jnp.array([10.0]),
                      enveloping=MovingAverage(0.2)).has_kinks


PROFILE = SpeedProfile([0.0, 15.0, 25.0, 40.0, 60.0], [50.0, 20.0, 20.0, 35.0, 50.0])


def test_speed_profile_time_against_quadrature_and_inverse():
    nodes, ratios = np.asarray(PROFILE.positions), np.asarray(PROFILE.ratios)
    for p in (-7.0, 0.0, 9.0, 15.0, 21.0, 33.3, 60.0, 85.0):
        ref, _ = quad(lambda q: 1.0 / np.interp(q, nodes, ratios), 0.0, p,
                      points=[15.0, 25.0, 40.0], epsabs=1e-13, epsrel=1e-13, limit=200)
        assert float(PROFILE.tau(p)) == pytest.approx(ref, rel=1e-11, abs=1e-11)
    p = jnp.linspace(-10.0, 90.0, 1001)
    np.testing.assert_allclose(PROFILE.position(PROFILE.tau(p)), p, atol=1e-11)
    # The inverse's derivative is the speed ratio: dp/dtau = ratio(p).
    d = jax.jit(jax.vmap(jax.grad(PROFILE.position)))(PROFILE.tau(p))
    np.testing.assert_allclose(d, PROFILE.ratio(p), rtol=1e-9)
    flat = SpeedProfile([0.0, 10.0], [30.0, 30.0])
    np.testing.assert_allclose(flat.tau(p), p, atol=1e-12)


def test_speed_profile_is_relative_to_the_cruising_speed():
    street = Street(humps=(RoundTop(),), positions=jnp.array([18.0]), speed_profile=PROFILE)
    # Driven at its reference speed the vehicle is at 20 km/h over the hump (18-22 m) ...
    t_mid = street.time_at(20.0, 50.0 / 3.6)
    _, _, v = street.wheel_positions(t_mid, 50.0 / 3.6, 2.5)
    assert float(v) * 3.6 == pytest.approx(20.0, rel=1e-10)
    # ... and at 40 % of it when cruising at 30 km/h.
    t_mid = street.time_at(20.0, 30.0 / 3.6)
    _, _, v = street.wheel_positions(t_mid, 30.0 / 3.6, 2.5)
    assert float(v) * 3.6 == pytest.approx(12.0, rel=1e-10)


def test_wheel_input_velocity_is_the_time_derivative():
    street = Street(humps=(RoundTop(), jaxhump.Sinusoidal()), positions=jnp.array([17.0, 30.0]),
                    speed_profile=PROFILE, enveloping=MovingAverage(0.2))
    speed, wb = 40.0 / 3.6, 2.6
    ts = jnp.linspace(1.0, 6.0, 41) + 1.234e-3
    for k in (0, 2):
        auto = jax.jit(jax.vmap(jax.grad(lambda t, k=k: street.wheel_inputs(t, speed, wb)[k])))(ts)
        np.testing.assert_allclose(auto, street.wheel_inputs(ts, speed, wb)[k + 1],
                                   rtol=1e-9, atol=1e-12)


def _car():
    return jaxhump.Vehicle()


def test_street_of_one_trapezoid_simulates_like_the_seed_road():
    # The same excitation written two ways: a Street with one Trapezoid and the seed's
    # HumpRoad of one hump without roughness. The trajectories must agree to solver precision.
    trap = Street(humps=(Trapezoid(h=0.02, s1=0.5),), positions=jnp.array([0.0]), t_on=0.3)
    seed = jaxhump.Street.seed(h=0.02, s1=0.5, s2=0.5, A=0.0, n_humps=1, t_on=0.3)
    a = jaxhump.simulate(_car(), trap, 36.0, 1.5, rtol=1e-10, atol=1e-12)
    b = jaxhump.simulate(_car(), seed, 36.0, 1.5, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(a.ys, b.ys, atol=1e-9)
    assert float(jnp.max(jnp.abs(a.body_acc))) > 0.05


def test_speed_profile_in_simulate_matches_a_time_shifted_constant_speed_run():
    # A profile at constant ratio 0.5 is the same as driving at half the speed.
    half = SpeedProfile([0.0, 1.0], [10.0, 10.0], reference_kmh=20.0)
    st = Street(humps=(RoundTop(),), positions=jnp.array([3.0]), speed_profile=half)
    st_plain = Street(humps=(RoundTop(),), positions=jnp.array([3.0]))
    # Tolerances well below the comparison's: the two runs take different steps (their
    # roads' kinks are listed at different times), so at the default rtol 1e-8 they differ
    # by up to 7e-8 m/s in a wheel's velocity.
    a = jaxhump.simulate(_car(), st, 20.0, 3.0, rtol=1e-11, atol=1e-13)
    b = jaxhump.simulate(_car(), st_plain, 10.0, 3.0, rtol=1e-11, atol=1e-13)
    np.testing.assert_allclose(a.ys, b.ys, atol=1e-9)


def test_gradient_of_a_crossing_with_respect_to_the_hump_geometry():
    # Through simulate: d(mean square body acceleration)/d(height, ramp) of a sinusoidal hump,
    # against central differences.
    car = _car()

    def msa(params):
        h, ramp = params
        street = Street(humps=(jaxhump.Sinusoidal(h=h, ramp=ramp),), positions=jnp.array([1.0]))
        res = jaxhump.simulate(car, street, 20.0, 1.5, rtol=1e-10, atol=1e-12, smoothing=1e-3)
        return jnp.mean(res.body_acc**2)

    p0 = jnp.array([0.08, 1.75])
    g = jax.grad(msa)(p0)
    for i, e in enumerate((1e-5, 1e-4)):
        step = jnp.zeros(2).at[i].set(e)
        fd = (msa(p0 + step) - msa(p0 - step)) / (2 * e)
        assert float(g[i]) == pytest.approx(float(fd), rel=1e-4)


def test_slowing_for_humps_brakes_and_accelerates_at_the_given_rates():
    st = Street.equally_spaced(RoundTop(), 2, 60.0, first_at=40.0)
    prof = SpeedProfile.slowing_for(st, 50.0, 20.0, braking=1.5, acceleration=1.0,
                                    node_spacing=0.5)
    vc, vx = 50 / 3.6, 20 / 3.6
    # Over the humps (and until the rear wheel has left): the crossing speed.
    for p in (40.0, 42.0, 46.2, 100.0, 106.2):
        assert float(prof.speed_kmh(p)) == pytest.approx(20.0, rel=1e-12)
    # Braking: v^2 = vx^2 + 2 b d, d before the hump (linear between nodes: within 2e-3 m/s).
    for d in (3.0, 10.0, 25.0):
        v = float(prof.speed_kmh(40.0 - d)) / 3.6
        assert v == pytest.approx(np.sqrt(vx**2 + 2 * 1.5 * d), abs=2e-3)
    assert float(prof.speed_kmh(-20.0)) == pytest.approx(50.0)     # braking starts 54 m before
    # Between the humps (54 m) the driver never regains 50 km/h: accelerating from 46.2 m and
    # braking for 100 m meet where both speeds agree.
    mid = np.linspace(46.2, 100.0, 2001)
    assert float(jnp.max(prof.speed_kmh(mid))) < 50.0
    assert float(prof.speed_kmh(200.0)) == pytest.approx(50.0)
    assert vc > vx
    with pytest.raises(ValueError, match="crossing_kmh = 60 km/h is outside"):
        SpeedProfile.slowing_for(st, 50.0, 60.0, braking=1.5, acceleration=1.0)


def test_street_names_bad_positions_and_takes_a_list_of_humps():
    with pytest.raises(ValueError, match=r"Street.positions = \('x',\) is not an array of "
                                         r"numbers"):
        Street(humps=(RoundTop(),), positions=("x",))
    street = Street(humps=[RoundTop(), RoundTop()], positions=[0.0, 10.0])
    assert isinstance(street.humps, tuple) and len(street.humps) == 2
