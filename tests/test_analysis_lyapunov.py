"""Lyapunov exponents (Benettin) against systems whose exponents are known."""

import dataclasses

import diffrax
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxhump

SIGMA, RHO, BETA = 10.0, 28.0, 8.0 / 3.0
# Largest Lorenz exponent, 0.9056 (Sprott, "Chaos and Time-Series Analysis", 2003, table A.1);
# the sum of all three equals the trace of the Jacobian, -(sigma + 1 + beta), exactly.
LORENZ_L1 = 0.9056
LORENZ_SUM = -(SIGMA + 1.0 + BETA)


def lorenz(t, y, args):
    s, r, b = args
    return jnp.stack([s * (y[1] - y[0]), y[0] * (r - y[2]) - y[1], y[0] * y[1] - b * y[2]])


def oscillator(t, y, args):
    zeta, omega = args
    return jnp.stack([y[1], -2.0 * zeta * omega * y[1] - omega**2 * y[0]])


@pytest.fixture(scope="module")
def lorenz_result():
    return jaxhump.lyapunov_spectrum(
        lorenz, jnp.array([1.0, 1.0, 1.0]), (SIGMA, RHO, BETA),
        t_end=1020.0, t_transient=20.0, k=3, renorm_interval=0.5,
    )


def test_lorenz_spectrum(lorenz_result):
    lam = np.asarray(lorenz_result.exponents)
    err = np.asarray(lorenz_result.stderr)
    # 1000 s of averaging: the finite-time estimate fluctuates by about 0.01 (stderr).
    assert abs(lam[0] - LORENZ_L1) < 0.04
    assert abs(lam[1]) < 0.015  # the exponent along the flow
    assert abs(lam.sum() - LORENZ_SUM) < 1e-5  # fixed by the tolerance, not by the averaging
    assert np.all(np.diff(lam) < 0.0)
    assert np.all((err > 0.0) & (err < 0.03))
    assert abs(lam[0] - LORENZ_L1) < 4.0 * err[0] + 0.005


def test_lorenz_running_estimate(lorenz_result):
    res = lorenz_result
    assert res.running.shape == (2000, 3) and res.times.shape == (2000,)
    np.testing.assert_allclose(res.running[-1], res.exponents)
    np.testing.assert_allclose(np.asarray(res.times)[[0, -1]], [20.5, 1020.0])
    # The tail of the running estimate is flat: converged.
    assert np.max(np.abs(res.running[-500:, 0] - res.exponents[0])) < 0.03


def test_lorenz_classified_chaotic(lorenz_result):
    ts = jnp.arange(0.0, 1000.0 + 1e-9, 0.5)
    sol = diffrax.diffeqsolve(
        diffrax.ODETerm(lorenz), diffrax.Dopri8(), 0.0, ts[-1], None, jnp.array([1.0, 1.0, 1.0]),
        (SIGMA, RHO, BETA), saveat=diffrax.SaveAt(ts=ts),
        stepsize_controller=diffrax.PIDController(rtol=1e-9, atol=1e-11), max_steps=10**6,
    )
    pts = jaxhump.poincare_points(np.asarray(ts), np.asarray(sol.ys), 0.5, t_transient=20.0)
    c = jaxhump.classify_motion(
        pts, lyapunov=lorenz_result.exponents, lyapunov_error=lorenz_result.stderr
    )
    assert c.label == "chaotic" and c.period == 0
    assert c.lyapunov_max > c.lyapunov_threshold
    # Without exponents, the Poincare sequence's broadband spectrum says the same.
    assert jaxhump.classify_motion(pts).label == "chaotic"


def test_damped_oscillator_under_vmap():
    # x'' + 2 zeta omega x' + omega^2 x = 0: both exponents -zeta omega when underdamped,
    # -omega (zeta -+ sqrt(zeta^2 - 1)) when overdamped.
    omega = 2.0
    zetas = jnp.array([0.05, 0.3, 2.0])

    def one(zeta):
        return jaxhump.lyapunov_exponents(
            oscillator, jnp.array([1.0, 0.0]), (zeta, omega), t_end=400.0, k=2,
            renorm_interval=0.5,
        )

    lam = np.asarray(jax.jit(jax.vmap(one))(zetas))
    for z, (l1, l2) in zip(np.asarray(zetas), lam):
        if z < 1.0:
            expect = [-z * omega, -z * omega]
        else:
            root = np.sqrt(z * z - 1.0)
            expect = [-omega * (z - root), -omega * (z + root)]
        # Finite-time error ~ log(eigenbasis condition) / t, a few 1e-3 over 400 s.
        np.testing.assert_allclose([l1, l2], expect, atol=6e-3)
        assert abs(l1 + l2 + 2.0 * z * omega) < 1e-6  # the trace, exactly


def test_hump_model_flat_road_linear_limit():
    # On a flat road the half-vehicle rests at equilibrium and its tangent dynamics is the
    # linearisation there (dampers made symmetric, so that the roundoff-level flicker of
    # their switch leaves it linear): the exponents are the real parts of its eigenvalues,
    # in pairs (heave about -0.049 1/s, pitch about -0.126 1/s). Over a finite time each
    # pair's two exponents scatter about their mean, but the pair's sum, the growth of
    # the mode's plane, is exact once the vectors have turned into it.
    veh = jaxhump.Vehicle()
    veh = dataclasses.replace(
        veh, c_f1d=veh.c_f1u, c_r1d=veh.c_r1u, c_f2d=veh.c_f2u, c_r2d=veh.c_r2u
    )
    args = jaxhump.ModelArgs(veh, jaxhump.Street.seed(h=0.0, A=0.0), jnp.asarray(50.0 / 3.6))
    y0 = jnp.zeros(8)
    jac = jax.jacfwd(lambda y: jaxhump.vector_field(0.0, y, args))(y0)
    ref = np.sort(np.linalg.eigvals(np.asarray(jac)).real)[::-1][:4]
    lam = np.asarray(jaxhump.lyapunov_exponents(
        jaxhump.vector_field, y0, args, t_end=100.0, t_transient=50.0, k=4,
        renorm_interval=1.0, rtol=1e-6, atol=1e-8,
    ))
    np.testing.assert_allclose(lam, ref, atol=0.015)
    np.testing.assert_allclose(lam[:2].sum(), ref[:2].sum(), rtol=1e-3)
    np.testing.assert_allclose(lam.sum(), ref.sum(), rtol=1e-3)


def test_solver_failure_is_reported():
    with pytest.raises(jaxhump.SolverError, match="max_steps"):
        jaxhump.lyapunov_exponents(
            oscillator, jnp.array([1.0, 0.0]), (0.1, 50.0), t_end=10.0, k=1,
            renorm_interval=1.0, max_steps=2,
        )


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"t_end": 0.0}, "t_end"),
        ({"t_end": 10.0, "t0": 10.0}, "t_end"),
        ({"t_end": 10.0, "t_transient": 10.0}, "t_transient"),
        ({"t_end": 10.0, "t_transient": -1.0}, "t_transient"),
        ({"t_end": 10.0, "k": 0}, "k = 0"),
        ({"t_end": 10.0, "k": 3}, r"\[1, 2\]"),
        ({"t_end": 10.0, "renorm_interval": -0.1}, "renorm_interval"),
        ({"t_end": 10.0, "renorm_interval": 20.0}, "renorm_interval"),
        ({"t_end": 10.0, "rtol": 0.0}, "rtol"),
        ({"t_end": 10.0, "dt": 0.0}, "dt"),
        ({"t_end": 10.0, "renorm_interval": 2.0}, "n_batches"),
        ({"t_end": float("nan")}, "t_end"),
    ],
)
def test_bad_arguments(kwargs, match):
    with pytest.raises(ValueError, match=match):
        jaxhump.lyapunov_exponents(oscillator, jnp.array([1.0, 0.0]), (0.1, 1.0), **kwargs)


def test_bad_state_and_field():
    with pytest.raises(ValueError, match="y0"):
        jaxhump.lyapunov_exponents(oscillator, jnp.array([np.nan, 0.0]), (0.1, 1.0), t_end=10.0)
    with pytest.raises(ValueError, match="1-D"):
        jaxhump.lyapunov_exponents(oscillator, jnp.zeros((2, 2)), (0.1, 1.0), t_end=10.0)
    with pytest.raises(ValueError, match="shape of y0"):
        jaxhump.lyapunov_exponents(lambda t, y, a: y[:1], jnp.zeros(2), None, t_end=10.0)
    with pytest.raises(ValueError, match="could not be evaluated"):
        jaxhump.lyapunov_exponents(oscillator, jnp.zeros(2), None, t_end=10.0)
    with pytest.raises(TypeError, match="callable"):
        jaxhump.lyapunov_exponents("lorenz", jnp.zeros(2), None, t_end=10.0)
