"""`jaxhump.core.trig`: the vectorisable sine and cosine against libm, and the fence's identity."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxhump.core.trig import computed_once, sincos


def _ulps(got, x, fn):
    # Error in units of the last place of the result, against long double libm.
    exact = fn(x.astype(np.longdouble))
    return np.abs((got - exact) / np.spacing(np.abs(fn(x)))).astype(float)


@pytest.mark.parametrize("bound", [1e-6, 0.3, np.pi / 4, 10.0, 1e3, 1.6e6])
def test_sincos_within_one_and_a_half_ulp_of_libm(bound):
    rng = np.random.default_rng(int(bound * 1e6) % 2**32)
    x = rng.uniform(-bound, bound, 200_000)
    s, c = (np.asarray(a) for a in jax.jit(sincos)(jnp.asarray(x)))
    assert _ulps(s, x, np.sin).max() <= 1.5
    assert _ulps(c, x, np.cos).max() <= 1.5
    if bound <= np.pi / 4:  # no reduction: the kernels' own error
        assert _ulps(s, x, np.sin).max() <= 1.0
        assert _ulps(c, x, np.cos).max() <= 1.0


def test_sincos_special_values():
    x = jnp.array([0.0, np.pi / 2, np.pi, -np.pi / 2, 3 * np.pi / 2, np.nan, np.inf, -np.inf])
    s, c = (np.asarray(a) for a in sincos(x))
    np.testing.assert_allclose(s[:5], np.sin(np.asarray(x[:5])), rtol=0, atol=1e-15)
    np.testing.assert_allclose(c[:5], np.cos(np.asarray(x[:5])), rtol=0, atol=1e-15)
    assert np.all(np.isnan(s[5:])) and np.all(np.isnan(c[5:]))


def test_sincos_derivatives():
    x = jnp.linspace(-7.0, 7.0, 41)
    (s, c), (ds, dc) = jax.jvp(sincos, (x,), (jnp.ones_like(x),))
    np.testing.assert_allclose(ds, np.cos(np.asarray(x)), rtol=0, atol=2e-16)
    np.testing.assert_allclose(dc, -np.sin(np.asarray(x)), rtol=0, atol=2e-16)
    g = jax.grad(lambda x: jnp.sum(sincos(x)[0] * sincos(x)[1]))(x)
    np.testing.assert_allclose(g, np.cos(2 * np.asarray(x)), rtol=0, atol=1e-15)


def test_computed_once_is_the_identity_to_the_bit():
    x = jnp.array([1.5, -0.0, 0.0, -np.inf, np.inf, np.nan, 5e-324, -1e308])
    y = jax.jit(computed_once)({"a": x, "b": (x[::-1],)})
    assert np.array_equal(np.asarray(y["a"]), np.asarray(x), equal_nan=True)
    assert np.array_equal(np.signbit(np.asarray(y["a"])), np.signbit(np.asarray(x)))
    assert np.array_equal(np.asarray(y["b"][0]), np.asarray(x[::-1]), equal_nan=True)
    # Derivatives pass through unchanged, forward and reverse.
    f = lambda v: jnp.sum(computed_once(v) ** 2)  # noqa: E731
    v = jnp.array([0.5, -2.0, 3.0])
    np.testing.assert_array_equal(jax.grad(f)(v), 2 * v)
    np.testing.assert_array_equal(jax.jvp(computed_once, (v,), (jnp.ones(3),))[1], jnp.ones(3))
