"""Standard hump profiles: exact heights, slopes, antiderivatives, gradients, validation."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.integrate import quad

import jaxhump
from jaxhump import FlatTop, RoundTop, RumbleBars, Sinusoidal, Trapezoid

PROFILES = {
    "round-top": RoundTop(),
    "sinusoidal": Sinusoidal(),
    "sinusoidal-plateau": Sinusoidal(h=0.08, ramp=1.75, plateau=2.4),
    "flat-top": FlatTop(),
    "trapezoid": Trapezoid(),
    "rumble-bars": RumbleBars(n_bars=3, pitch=jnp.array([1.0, 0.7])),
}


def _grid(profile, n=2001):
    return np.linspace(-0.3, float(profile.length) + 0.3, n)


@pytest.mark.parametrize("name", PROFILES)
def test_slope_is_the_derivative_of_the_height(name):
    prof = PROFILES[name]
    x = _grid(prof)
    kinks = np.asarray(prof.kinks())
    # Away from the kinks (where the derivative is one-sided), autodiff of z equals dz/dx.
    x = x[np.min(np.abs(x[:, None] - kinks[None, :]), axis=1, initial=np.inf) > 1e-6]
    auto = jax.vmap(jax.grad(lambda xi: prof.height(xi)[0]))(jnp.asarray(x))
    np.testing.assert_allclose(auto, prof.height(jnp.asarray(x))[1], atol=1e-12)


@pytest.mark.parametrize("name", PROFILES)
def test_integral_against_scipy_quad(name):
    prof = PROFILES[name]
    breaks = [float(k) for k in np.asarray(prof.kinks())] or None

    def z(xi):
        return float(prof.height(jnp.asarray(xi))[0])

    for x in (0.3 * float(prof.length), 0.71 * float(prof.length), float(prof.length) + 1.0):
        pts = None if breaks is None else [b for b in breaks if 0.0 < b < x]
        ref, _ = quad(z, 0.0, x, points=pts or None, limit=200, epsabs=1e-14, epsrel=1e-12)
        assert float(prof.integral(x)) == pytest.approx(ref, rel=1e-9, abs=1e-13)
    assert float(prof.integral(-1.0)) == 0.0


@pytest.mark.parametrize("name", PROFILES)
def test_zero_outside_and_continuous(name):
    prof = PROFILES[name]
    z, dz = prof.height(jnp.array([-1.0, -1e-9, float(prof.length) + 1e-9, 100.0]))
    np.testing.assert_array_equal(z, 0.0)
    np.testing.assert_array_equal(dz, 0.0)
    x = jnp.asarray(_grid(prof, 20001))
    z = np.asarray(prof.height(x)[0])
    slope_max = float(np.max(np.abs(prof.height(x)[1])))
    assert np.max(np.abs(np.diff(z))) <= slope_max * float(x[1] - x[0]) * (1 + 1e-3)


def test_round_top_is_a_circle_of_the_stated_chord_and_height():
    hump = RoundTop(h=0.075, length=3.7)
    x = jnp.linspace(0.0, 3.7, 11)
    z, dz = hump.height(x)
    r = float(hump.radius)
    # Every point lies on the circle of radius R centred at (L/2, h - R).
    np.testing.assert_allclose((x - 1.85) ** 2 + (z - (0.075 - r)) ** 2, r * r, rtol=1e-13)
    assert float(hump.height(1.85)[0]) == pytest.approx(0.075, abs=1e-15)
    assert r == pytest.approx((1.85**2 + 0.075**2) / 0.15, rel=1e-14)
    # End slope jump: 1.85 / sqrt(R^2 - 1.85^2).
    assert float(dz[1]) < float(hump.height(1e-9)[1]) + 1e-6
    assert float(hump.height(1e-12)[1]) == pytest.approx(1.85 / np.sqrt(r * r - 1.85**2), rel=1e-9)
    assert float(hump.area()) == pytest.approx(
        r * r * np.arcsin(1.85 / r) - 1.85 * (r - 0.075), rel=1e-12
    )


def test_sinusoidal_forms_and_defaults():
    full = Sinusoidal()                         # Belgian 4.80 m x 12 cm
    x = jnp.linspace(0.0, 4.8, 9)
    np.testing.assert_allclose(full.height(x)[0], 0.12 * np.sin(np.pi * x / 4.8) ** 2,
                               atol=1e-15)
    assert full.n_kinks == 0 and full.kinks().shape == (0,)
    crow = Sinusoidal(h=0.08, ramp=1.75, plateau=2.4)
    assert float(crow.length) == pytest.approx(5.9)
    assert float(crow.height(3.0)[0]) == pytest.approx(0.08)
    assert float(crow.area()) == pytest.approx(0.08 * (1.75 + 2.4), rel=1e-12)


def test_flat_top_defaults_and_gradient_form():
    table = FlatTop()                          # UK: 75 mm, 1:13, 7 m
    assert float(table.height(0.5)[1]) == pytest.approx(1 / 13)
    assert float(table.length) == pytest.approx(2 * 0.975 + 7.0)
    t2 = FlatTop.from_gradient(0.075, 1 / 13, 7.0)
    assert float(t2.ramp) == pytest.approx(0.975)
    np.testing.assert_allclose(table.kinks(), [0.0, 0.975, 7.975, 8.95])


def test_trapezoid_matches_one_period_of_the_seed_road():
    trap = Trapezoid(h=0.02, s1=0.5)
    road = jaxhump.Street.seed(h=0.02, s1=0.5, s2=0.5, A=0.0, n_humps=1)
    x = jnp.linspace(-0.2, 0.9, 1101)
    np.testing.assert_allclose(trap.height(x)[0], road.height(x)[0], atol=1e-15)


def test_rumble_bars_positions_and_converging_pitch():
    bars = RumbleBars(n_bars=4, h=0.015, width=0.3, pitch=jnp.array([2.0, 1.5, 1.0]))
    np.testing.assert_allclose(bars.starts, [0.0, 2.0, 3.5, 4.5])
    assert bars.kinks().shape == (16,)
    assert float(bars.area()) == pytest.approx(4 * 0.015 * (0.3 - 0.02), rel=1e-12)
    z, _ = bars.height(jnp.array([0.15, 1.0, 3.65, 4.65]))
    np.testing.assert_allclose(z, [0.015, 0.0, 0.015, 0.015])


@pytest.mark.parametrize(
    "make, base",
    [
        (lambda p: RoundTop(h=p), 0.06),
        (lambda p: RoundTop(length=p), 3.7),
        (lambda p: Sinusoidal(h=p), 0.06),
        (lambda p: Sinusoidal(ramp=p), 1.2),
        (lambda p: Sinusoidal(plateau=p), 2.0),
        (lambda p: FlatTop(h=p), 0.06),
        (lambda p: FlatTop(ramp=p), 1.2),
        (lambda p: FlatTop(plateau=p), 2.0),
        (lambda p: Trapezoid(h=p), 0.06),
        (lambda p: Trapezoid(s1=p), 0.8),
        (lambda p: RumbleBars(h=p), 0.015),
        (lambda p: RumbleBars(width=p), 0.3),
        (lambda p: RumbleBars(bevel=p), 0.03),
        (lambda p: RumbleBars(pitch=p), 1.2),
    ],
)
def test_gradients_against_central_differences(make, base):
    x = jnp.linspace(0.0623, 2.3123, 7)

    def total(p):
        prof = make(p)
        z, dz = prof.height(x)
        return jnp.sum(z) + 0.1 * jnp.sum(dz) + prof.integral(x[-1])

    g = jax.grad(total)(jnp.asarray(base))
    e = 1e-6
    fd = (total(base + e) - total(base - e)) / (2 * e)
    assert float(g) == pytest.approx(float(fd), rel=1e-5, abs=1e-8)


@pytest.mark.parametrize(
    "make, text",
    [
        (lambda: RoundTop(h=-0.01), "RoundTop.h = -0.01 m is outside the accepted range (0, 0.3]"),
        (lambda: RoundTop(h=0.0), "RoundTop.h = 0 m"),
        (lambda: RoundTop(length=-1.0), "RoundTop.length = -1 m is outside"),
        (lambda: RoundTop(h=0.2, length=0.3), "RoundTop.h = 0.2 m is outside the accepted range "
                                              "(0, length / 2)"),
        (lambda: Sinusoidal(ramp=0.0), "Sinusoidal.ramp = 0 m"),
        (lambda: Sinusoidal(plateau=-1.0), "Sinusoidal.plateau = -1 m"),
        (lambda: FlatTop(h=0.5), "FlatTop.h = 0.5 m is outside the accepted range (0, 0.3]"),
        (lambda: FlatTop(ramp=0.05), "FlatTop.ramp = 0.05 m is outside the accepted range "
                                     "[0.075, 50]"),
        (lambda: FlatTop(ramp=float("nan")), "FlatTop.ramp = nan m"),
        (lambda: Trapezoid(s1=60.0), "Trapezoid.s1 = 60 m is outside the accepted range (0, 50]"),
        (lambda: Trapezoid(corner_width=0.2), "Trapezoid.corner_width = 0.2 m is outside"),
        (lambda: RumbleBars(pitch=0.2), "RumbleBars.pitch = 0.2 m is outside the accepted "
                                        "range [0.3, 50]"),
        (lambda: RumbleBars(bevel=0.2), "RumbleBars.bevel = 0.2 m"),
        (lambda: RumbleBars(n_bars=0), "RumbleBars.n_bars = 0"),
        (lambda: RumbleBars(n_bars=3, pitch=jnp.ones(3)), "RumbleBars.pitch must be a scalar"),
        (lambda: FlatTop.from_gradient(0.075, 2.0), "FlatTop gradient = 2"),
    ],
)
def test_bad_geometry_is_refused_by_name(make, text):
    with pytest.raises(ValueError) as err:
        make()
    assert text in str(err.value)


def test_standard_profiles_and_jit_vmap():
    profs = jaxhump.standard_profiles()
    assert set(profs) == {"round-top", "sinusoidal", "flat-top", "trapezoid", "rumble-bars"}
    hs = jnp.array([0.05, 0.075, 0.1])
    z = jax.vmap(lambda h: RoundTop(h=h).height(1.85)[0])(hs)
    np.testing.assert_allclose(z, hs, atol=1e-15)
    f = jax.jit(lambda p, x: p.height(x))
    np.testing.assert_allclose(f(FlatTop(), jnp.array(4.0))[0], 0.075)


def test_plot_profiles_draws_one_panel_per_profile():
    fig = jaxhump.plot_profiles({"table": FlatTop(), "bars": RumbleBars(n_bars=2)},
                                {"moving average": jaxhump.MovingAverage(0.2)})
    assert len(fig.axes) == 2
    assert len(fig.axes[0].lines) == 2
    with pytest.raises(ValueError, match="at least one profile"):
        jaxhump.plot_profiles({})
