"""Sine and cosine of one angle in float64, in operations XLA's CPU compiler vectorises.

XLA compiles a float64 `jnp.sin` or `jnp.cos` on the CPU to LLVM's `llvm.sin` intrinsic,
which LLVM breaks into one libm call per element, several times the cost of a `sqrt`; the
pitch angle's sine and cosine at every evaluation of the vector field then dominate a fixed
step's time.

`sincos` is the algorithm of fdlibm (Sun's freely distributable libm, as in musl): the
angle reduced by `pi/2` in three parts of 33 bits and their tails (Cody and Waite,
151 bits of `pi/2`, exact for `|x| < 2**20 pi/2`), then the kernels' minimax polynomials
on `[-pi/4, pi/4]`, with the reduction's tail carried into them. The branches of fdlibm
are all taken and selected, so every lane runs the same operations. Within 1.5 ulp of the
correctly rounded values for `|x| < 2**20 pi/2` (about 1.6e6 rad, 260000 turns; within 1
ulp for `|x| <= pi/4`; the tests compare with NumPy's long-double libm); beyond that the
reduction loses bits and the error grows with `|x|`. A pitch angle that large is a vehicle
that has rolled over many times: its result is wrong whatever its sine.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

__all__ = ["computed_once", "sincos"]

_INV_PIO2 = 6.36619772367581382433e-01  # 2 / pi
# pi/2 in three parts of 33 bits (each times an integer below 2**20 is exact) and the tails
# after the second and third (fdlibm's first-round tail is replaced by the second round's).
_PIO2_1 = 1.57079632673412561417e00
_PIO2_2 = 6.07710050630396597660e-11
_PIO2_2T = 2.02226624879595063154e-21
_PIO2_3 = 2.02226624871116645580e-21
_PIO2_3T = 8.47842766036889956997e-32

_S1 = -1.66666666666666324348e-01
_S2 = 8.33333333332248946124e-03
_S3 = -1.98412698298579493134e-04
_S4 = 2.75573137070700676789e-06
_S5 = -2.50507602534068634195e-08
_S6 = 1.58969099521155010221e-10

_C1 = 4.16666666666666019037e-02
_C2 = -1.38888888888741095749e-03
_C3 = 2.48015872894767294178e-05
_C4 = -2.75573143513906633035e-07
_C5 = 2.08757232129817482790e-09
_C6 = -1.13596475577881948265e-11


def _reduce(x):
    # x = n pi/2 + (y0 + y1), |y0 + y1| <= pi/4 (fdlibm's __rem_pio2, medium range, with
    # its second and third rounds always taken).
    fn = jnp.round(x * _INV_PIO2)
    r = x - fn * _PIO2_1
    for part, tail in ((_PIO2_2, _PIO2_2T), (_PIO2_3, _PIO2_3T)):
        t = r
        w = fn * part
        r = t - w
        w = fn * tail - ((t - r) - w)
    y0 = r - w
    y1 = (r - y0) - w
    return fn, y0, y1


def _kernel_sin(x, y):
    # sin(x + y) for |x| <= pi/4, |y| <= ulp(x) / 2 (fdlibm's __kernel_sin).
    z = x * x
    w = z * z
    r = _S2 + z * (_S3 + z * _S4) + z * w * (_S5 + z * _S6)
    v = z * x
    return x - ((z * (0.5 * y - v * r) - y) - v * _S1)


def _kernel_cos(x, y):
    # cos(x + y) for |x| <= pi/4 (fdlibm's __kernel_cos).
    z = x * x
    w = z * z
    r = z * (_C1 + z * (_C2 + z * _C3)) + w * w * (_C4 + z * (_C5 + z * _C6))
    hz = 0.5 * z
    w = 1.0 - hz
    return w + (((1.0 - w) - hz) + (z * r - x * y))


@jax.custom_jvp
def sincos(x):
    """`(sin(x), cos(x))` of an angle `x` (rad, any shape, float64), elementwise.

    Within 1.5 ulp of the correctly rounded values for `|x| < 2**20 pi/2`; NaN for a NaN or
    infinite `x`. Differentiable: `d sin = cos dx`, `d cos = -sin dx`.
    """
    fn, y0, y1 = _reduce(x)
    s, c = _kernel_sin(y0, y1), _kernel_cos(y0, y1)
    quadrant = fn - 4.0 * jnp.floor(fn * 0.25)  # 0, 1, 2 or 3 (NaN for a NaN x)
    odd = (quadrant == 1.0) | (quadrant == 3.0)
    sin_x = jnp.where(odd, c, s)
    cos_x = jnp.where(odd, s, c)
    sin_x = jnp.where(quadrant >= 2.0, -sin_x, sin_x)
    cos_x = jnp.where((quadrant == 1.0) | (quadrant == 2.0), -cos_x, cos_x)
    return sin_x, cos_x


@sincos.defjvp
def _sincos_jvp(primals, tangents):
    (x,), (dx,) = primals, tangents
    s, c = sincos(x)
    return (s, c), (c * dx, -s * dx)


def computed_once(tree):
    """The arrays of `tree`, unchanged, as values XLA computes once and stores.

    XLA's CPU compiler fuses a value into every fused kernel that uses it and, inside a
    kernel whose result is a stack (the vector field's `dy/dt`), evaluates it again for
    each row that needs it: the pitch angle's sine and cosine, and the springs' powers,
    four times per evaluation. A reduction is never fused into its users, so `max(x,
    -inf)` taken as a reduction over a stack of the two is `x` to the bit (NaN stays NaN)
    and is computed once. The vector field alone, RK4 steps over 128 speeds: 12.6 ns per
    evaluation and speed with the sine, cosine and total forces passed through this,
    against 31 ns with neither (libm's sine and cosine) and 68 ns with `sincos` unfenced.

    Derivatives pass through unchanged (a custom JVP: JAX's rule for a max finds the
    maximum by comparing it with its operands, and a value that XLA computes in two
    kernels, one with a fused multiply-add and one without, can differ from itself in
    the last bit, which made that rule return 0/0).
    """
    return jax.tree.map(_once, tree)


@jax.custom_jvp
def _once(x):
    x = jnp.asarray(x)
    return jnp.max(jnp.stack([x, jnp.full_like(x, -jnp.inf)]), axis=0)


@_once.defjvp
def _once_jvp(primals, tangents):
    return _once(primals[0]), tangents[0]
