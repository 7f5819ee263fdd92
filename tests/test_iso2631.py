"""ISO 2631-1 weightings and metrics against the standard's formulas and closed forms."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxhump
from jaxhump.comfort.iso2631 import WEIGHTINGS


def standard_magnitude(f, c):
    """|H(f)| written as ISO 2631-1 Annex A gives the magnitudes of its four factors."""
    f = np.asarray(f, dtype=float)
    mag = 1.0 / np.sqrt(1.0 + (c["f1"] / f) ** 4)  # high-pass, Butterworth
    mag = mag / np.sqrt(1.0 + (f / c["f2"]) ** 4)  # low-pass, Butterworth
    if "f4" in c:
        mag = mag * np.sqrt(
            (1.0 + (f / c["f3"]) ** 2)
            / ((1.0 - (f / c["f4"]) ** 2) ** 2 + (f / (c["Q4"] * c["f4"])) ** 2)
        )
    if "f5" in c:
        num = (1.0 - (f / c["f5"]) ** 2) ** 2 + (f / (c["Q5"] * c["f5"])) ** 2
        den = (1.0 - (f / c["f6"]) ** 2) ** 2 + (f / (c["Q6"] * c["f6"])) ** 2
        mag = mag * np.sqrt(num / den) * (c["f5"] / c["f6"]) ** 2
    return mag


# One-third-octave centre frequencies, 0.5-80 Hz (nominal values).
THIRD_OCTAVES = [0.5, 0.63, 0.8, 1.0, 1.25, 1.6, 2.0, 2.5, 3.15, 4.0, 5.0, 6.3, 8.0, 10.0,
                 12.5, 16.0, 20.0, 25.0, 31.5, 40.0, 50.0, 63.0, 80.0]


@pytest.mark.parametrize("weighting", sorted(WEIGHTINGS))
def test_response_magnitude_matches_standard_formula(weighting):
    got = np.abs(np.asarray(jaxhump.iso2631_response(np.array(THIRD_OCTAVES), weighting)))
    want = standard_magnitude(THIRD_OCTAVES, WEIGHTINGS[weighting])
    np.testing.assert_allclose(got, want, rtol=1e-12)


def test_constants_as_tabulated():
    assert WEIGHTINGS["Wk"] == {"f1": 0.4, "f2": 100.0, "f3": 12.5, "f4": 12.5, "Q4": 0.63,
                                "f5": 2.37, "Q5": 0.91, "f6": 3.35, "Q6": 0.91}
    assert WEIGHTINGS["We"] == {"f1": 0.4, "f2": 100.0, "f3": 1.0, "f4": 1.0, "Q4": 0.63}


# Weighting factors of ISO 2631-1 Table 3 (x 1000) at nominal frequencies, as printed.
@pytest.mark.parametrize(
    "weighting, f, factor",
    [("Wk", 0.5, 418), ("Wk", 1.0, 482), ("Wk", 2.0, 531), ("Wk", 4.0, 967),
     ("Wk", 8.0, 1036), ("Wk", 31.5, 405), ("Wk", 80.0, 132),
     ("Wd", 1.0, 1011), ("Wd", 2.0, 890), ("Wd", 8.0, 253)],
)
def test_response_matches_table(weighting, f, factor):
    got = float(abs(jaxhump.iso2631_response(f, weighting)))
    assert got == pytest.approx(factor / 1000, abs=1.5e-3)


def fit_sine(t, y, f):
    basis = np.stack([np.sin(2 * np.pi * f * t), np.cos(2 * np.pi * f * t)], axis=1)
    (a, b), *_ = np.linalg.lstsq(basis, y, rcond=None)
    return a + 1j * b  # y = a sin + b cos = |c| sin(w t + arg c)


@pytest.mark.parametrize("weighting", ["Wk", "We"])
def test_filter_gain_and_phase_on_sines(weighting):
    # The implemented filter's steady response to sines: gain |H| and phase arg H.
    dt = 2e-3
    t = np.arange(0.0, 30.0, dt)
    freqs = [0.5, 1.0, 2.5, 5.0, 12.5, 40.0]
    signals = np.stack([np.sin(2 * np.pi * f * t) for f in freqs])
    out = np.asarray(jaxhump.iso2631_weighting(signals, dt, weighting))
    tail = t > 18.0  # after the 0.4 Hz high-pass transient (time constant 0.56 s)
    for f, y in zip(freqs, out):
        c = fit_sine(t[tail], y[tail], f)  # y = Re(c) sin + Im(c) cos = |H| sin(wt + arg H)
        h = complex(jaxhump.iso2631_response(f, weighting))
        assert abs(c) == pytest.approx(abs(h), rel=1e-4), f
        assert math.atan2(c.imag, c.real) == pytest.approx(np.angle(h), abs=1e-4), f


def test_weighting_is_causal_and_starts_at_rest():
    dt = 1e-3
    x = np.zeros(4000)
    x[2000:] = 1.0
    y = np.asarray(jaxhump.iso2631_weighting(x, dt, "Wk"))
    # The FFT filters the band-limited interpolation of the samples, so a discontinuity
    # rings slightly ahead of itself; far ahead nothing is seen, and nothing wraps around.
    assert np.max(np.abs(y[:1990])) < 1e-4
    assert np.max(np.abs(y[:1500])) < 1e-6
    assert np.max(np.abs(y[2000:])) > 0.1


def test_weighting_batched_equals_single():
    rng = np.random.default_rng(0)
    x = rng.normal(size=(3, 1500))
    batch = np.asarray(jaxhump.iso2631_weighting(x, 1e-3, "We"))
    one = np.asarray(jaxhump.iso2631_weighting(x[1], 1e-3, "We"))
    np.testing.assert_allclose(batch[1], one, atol=1e-12)


def test_rms_of_sine():
    t = np.linspace(0.0, 2.0, 4000, endpoint=False)
    x = 3.0 * np.sin(2 * np.pi * 5.0 * t)
    assert float(jaxhump.rms(x)) == pytest.approx(3.0 / math.sqrt(2.0), rel=1e-12)


def test_weighted_rms_of_sine_is_gain_over_sqrt2():
    dt = 1e-3
    t = np.arange(0.0, 30.0, dt)
    for f in [1.0, 6.3]:
        x = np.sin(2 * np.pi * f * t)
        a_w = float(jaxhump.weighted_rms(x, dt, "Wk", where=t >= 15.0))
        gain = float(abs(jaxhump.iso2631_response(f, "Wk")))
        assert a_w == pytest.approx(gain / math.sqrt(2.0), rel=1e-4)


def test_vdv_of_sine_closed_form():
    # integral of (a sin)^4 over whole periods = 3 a^4 T / 8.
    dt = 1e-4
    a, duration = 2.0, 4.0
    t = np.arange(0.0, duration, dt)
    x = a * np.sin(2 * np.pi * 3.0 * t)
    want = a * (3.0 * duration / 8.0) ** 0.25
    assert float(jaxhump.vdv(x, dt, weighting=None)) == pytest.approx(want, rel=1e-9)


def test_running_rms_mtvv_crest_factor():
    dt = 1e-3
    t = np.arange(0.0, 6.0, dt)
    x = np.where((t >= 2.0) & (t < 3.0), 2.0 * np.sin(2 * np.pi * 10.0 * t), 0.0)
    run = np.asarray(jaxhump.running_rms(x, dt, tau=1.0))
    assert run[int(1.9 / dt)] == 0.0
    assert float(jaxhump.mtvv(x, dt, weighting=None)) == pytest.approx(math.sqrt(2.0), rel=1e-3)
    cf = float(jaxhump.crest_factor(x, dt, weighting=None, where=(t >= 2.0) & (t < 3.0)))
    assert cf == pytest.approx(math.sqrt(2.0), rel=1e-4)


def test_gradient_of_weighted_rms_wrt_signal_scale():
    dt = 1e-3
    t = jnp.arange(0.0, 5.0, dt)
    x = jnp.sin(2 * jnp.pi * 4.0 * t)
    g = jax.grad(lambda a: jaxhump.weighted_rms(a * x, dt))(2.0)
    assert float(g) == pytest.approx(float(jaxhump.weighted_rms(x, dt)), rel=1e-10)
    assert jnp.isfinite(jax.grad(lambda a: jaxhump.rms(a * x))(0.0))


@pytest.mark.parametrize(
    "a, label",
    [(0.0, "not uncomfortable"), (0.3149, "not uncomfortable"),
     (0.315, "a little uncomfortable"), (0.56, "a little uncomfortable"),
     (0.57, "fairly uncomfortable"), (0.9, "uncomfortable"), (1.5, "very uncomfortable"),
     (2.24, "extremely uncomfortable"), (10.0, "extremely uncomfortable")],
)
def test_comfort_label_midpoint(a, label):
    assert jaxhump.comfort_label(a) == label


def test_comfort_label_overlap_rules():
    assert jaxhump.comfort_label(0.6, overlap="milder") == "a little uncomfortable"
    assert jaxhump.comfort_label(0.6, overlap="harsher") == "fairly uncomfortable"
    assert jaxhump.comfort_label(2.0, overlap="harsher") == "extremely uncomfortable"
    assert jaxhump.comfort_label(2.4, overlap="milder") == "very uncomfortable"
    assert jaxhump.comfort_label(2.5, overlap="milder") == "extremely uncomfortable"


@pytest.mark.parametrize(
    "call",
    [lambda: jaxhump.comfort_label(-0.1), lambda: jaxhump.comfort_label(float("nan")),
     lambda: jaxhump.comfort_label(0.5, overlap="upper"),
     lambda: jaxhump.iso2631_weighting(np.ones(10), 1e-3, "Wz"),
     lambda: jaxhump.iso2631_weighting(np.ones(10), -1e-3),
     lambda: jaxhump.iso2631_weighting(np.ones(1), 1e-3),
     lambda: jaxhump.rms(np.array([1.0, np.nan])),
     lambda: jaxhump.running_rms(np.ones(10), 1e-3, tau=0.0),
     lambda: jaxhump.rms(np.ones(10), where=np.ones(5))],
)
def test_bad_inputs_raise(call):
    with pytest.raises(ValueError):
        call()


def test_non_finite_signal_and_empty_window_give_nan_not_zero():
    x = jnp.ones(100)
    assert np.isnan(float(jax.jit(jaxhump.rms)(x.at[3].set(jnp.nan))))
    assert np.isnan(float(jax.jit(jaxhump.rms)(x, where=jnp.zeros(100))))  # traced window
    assert float(jaxhump.rms(jnp.zeros(100))) == 0.0
