"""Welch spectrum against scipy.signal.welch; Poincare points against closed forms."""

import jax
import numpy as np
import pytest
import scipy.signal

import jaxhump


@pytest.mark.parametrize(
    "n, nperseg, noverlap, detrend",
    [
        (4096, 512, None, "constant"),
        (5000, 777, 100, "linear"),  # odd segment, no Nyquist bin
        (3000, 256, 0, None),
        (1000, 1000, None, "constant"),  # one segment
    ],
)
def test_welch_matches_scipy(n, nperseg, noverlap, detrend):
    rng = np.random.default_rng(n)
    dt = 2e-3
    t = np.arange(n) * dt
    x = 0.3 + 0.01 * t + np.sin(2 * np.pi * 37.0 * t) + 0.5 * rng.normal(size=n)
    f, p = jaxhump.power_spectrum(x, dt, nperseg=nperseg, noverlap=noverlap, detrend=detrend)
    fs, ps = scipy.signal.welch(
        x, fs=1.0 / dt, nperseg=nperseg, noverlap=noverlap,
        detrend=False if detrend is None else detrend,
    )
    np.testing.assert_allclose(f, fs, rtol=1e-12)
    np.testing.assert_allclose(p, ps, rtol=1e-9, atol=1e-12 * ps.max())


def test_welch_batched_and_jitted():
    rng = np.random.default_rng(3)
    x = rng.normal(size=(3, 2, 2048))
    _f, p = jaxhump.power_spectrum(x, 1e-3, nperseg=256)
    assert p.shape == (3, 2, 129)
    _fs, ps = scipy.signal.welch(x, fs=1e3, nperseg=256, axis=-1)
    np.testing.assert_allclose(p, ps, rtol=1e-9)
    jitted = jax.jit(lambda s: jaxhump.power_spectrum(s, 1e-3, nperseg=256)[1])
    np.testing.assert_allclose(jitted(x), p, rtol=1e-12)
    # Default segment: a power of two near a quarter of the record.
    _f, p = jaxhump.power_spectrum(x[0, 0], 1e-3)
    assert p.shape == (257,)


def test_welch_parseval():
    # The integral of the one-sided density is the signal's variance (white noise).
    rng = np.random.default_rng(4)
    x = rng.normal(scale=2.0, size=2**16)
    f, p = jaxhump.power_spectrum(x, 0.01, nperseg=1024)
    assert float(np.sum(p) * (f[1] - f[0])) == pytest.approx(4.0, rel=0.02)


def test_welch_bad_arguments():
    x = np.ones(100)
    with pytest.raises(ValueError, match="dt"):
        jaxhump.power_spectrum(x, 0.0)
    with pytest.raises(ValueError, match="nperseg"):
        jaxhump.power_spectrum(x, 1.0, nperseg=101)
    with pytest.raises(ValueError, match="noverlap"):
        jaxhump.power_spectrum(x, 1.0, nperseg=10, noverlap=10)
    with pytest.raises(ValueError, match="detrend"):
        jaxhump.power_spectrum(x, 1.0, detrend="quadratic")
    with pytest.raises(ValueError, match="signal"):
        jaxhump.power_spectrum(np.array([1.0, np.nan, 2.0]), 1.0)
    with pytest.raises(ValueError, match="2 samples"):
        jaxhump.power_spectrum(np.ones(1), 1.0)


def test_poincare_points_exact_and_interpolated():
    period, w = 0.5, 2 * np.pi * 3.3  # an off-period frequency
    # Saved at exact multiples of the period: taken as they are.
    ts = np.arange(0, 401) * (period / 8)
    ys = np.stack([np.cos(w * ts), np.sin(w * ts)], axis=1)
    pts, times = jaxhump.poincare_points(ts, ys, period, t_transient=10.0, return_times=True)
    np.testing.assert_allclose(times, 10.0 + 0.5 * np.arange(31))
    np.testing.assert_array_equal(pts, ys[160::8])
    # Saved off the strobe times (jittered grid): cubic interpolation, error O((w h)^4).
    errors = []
    for n in (4000, 8000):
        h = 50.0 / n
        jitter = np.random.default_rng(n).uniform(-0.3, 0.3, n + 1) * h
        ts2 = np.linspace(0.0, 50.0, n + 1) + np.r_[0.0, jitter[1:-1], 0.0]
        ys2 = np.stack([np.cos(w * ts2), np.sin(w * ts2)], axis=1)
        pts2, times2 = jaxhump.poincare_points(ts2, ys2, period, phase=0.25, return_times=True)
        np.testing.assert_allclose(times2, 0.125 + 0.5 * np.arange(100))
        exact = np.stack([np.cos(w * times2), np.sin(w * times2)], axis=1)
        errors.append(np.max(np.abs(pts2 - exact)))
        assert errors[-1] < (w * h) ** 4 / 20
    assert 10.0 < errors[0] / errors[1] < 25.0  # fourth order
    # 1-D states and an origin.
    p1 = jaxhump.poincare_points(ts, ys[:, 0], period, origin=0.25)
    np.testing.assert_array_equal(p1, ys[4::8, 0])


def test_poincare_bad_arguments():
    ts = np.linspace(0, 1, 11)
    with pytest.raises(ValueError, match="period"):
        jaxhump.poincare_points(ts, ts, 0.0)
    with pytest.raises(ValueError, match="ys must have shape"):
        jaxhump.poincare_points(ts, ts[:5], 0.1)
    with pytest.raises(ValueError, match="strictly increasing"):
        jaxhump.poincare_points(ts[::-1], ts, 0.1)
    with pytest.raises(ValueError, match="t_transient"):
        jaxhump.poincare_points(ts, ts, 0.1, t_transient=2.0)
    with pytest.raises(ValueError, match="phase"):
        jaxhump.poincare_points(ts, ts, 0.1, phase=1.0)
