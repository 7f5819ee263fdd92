"""Gradients of a trajectory scalar against central finite differences.

The scalar is the mean squared body acceleration over the second half of a 1.5 s run at
54 km/h; the parameters are the hump width `s1`, the gap `s2`, the height `h` and two
vehicle parameters (front suspension tension damping `c_f2u`, stiffness `k_f2`).

Which settings give reliable agreement, measured on d mean(body_acc**2) / d s1 over a
2 s run at 54 km/h with corner_width 0.02 m and Dopri8 (atol = rtol / 100):

    smoothing  rtol    jax.grad   central differences (step 1e-4, 3e-5, 1e-5 m)
    0          1e-8    0.012811   0.012725  0.012719  0.012716
    0          1e-10   0.012747
    0          1e-12   0.012748
    1e-5       1e-12   0.012749
    1e-3       1e-8    0.012720
    1e-3       1e-10   0.012685   0.012699  0.012685  0.012684

- The gradient converges with the tolerance (step sizes are frozen under differentiation,
  so what is differentiated is the discrete solution): at rtol 1e-8 it is ~0.5 % off; at
  rtol 1e-10 it is good to ~1e-4, with the exact model too.
- Finite differences are the unreliable side when smoothing = 0: every stage that lands
  on either side of a damper's zero relative velocity (and every step-size decision)
  makes the discrete solution non-smooth in the parameters, so they sit ~0.2 % low here,
  and wander by ~0.5 % with their step at other settings, whatever the tolerance.
- So: to *check* gradients use smoothing > 0 (1e-3), corner_width > 0 (with the exact
  trapezoid the response depends on the layout through kinks that move with s1, s2),
  rtol 1e-10 / atol 1e-12 and relative steps ~3e-5 (at 1e-3 the truncation error is
  ~2 %: hump k moves by k * ds1; below ~1e-5 solver noise takes over). Agreement is
  then ~1e-4. Smoothing 1e-3 is a slightly different model (this derivative moves by
  0.5-1 %); for design work the exact model's gradient at rtol <= 1e-10 is accurate.
- Fixed RK4 steps need dt <= 1e-4 s for 1e-5 agreement (2e-4 s: 0.3 %).
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxhump

T_END = 1.5
TS = jnp.linspace(0.0, T_END, 1501)
WINDOW = slice(500, None)  # t >= 0.5 s
NAMES = ("s1", "s2", "h", "c_f2u", "k_f2")
P0 = np.array([0.5, 0.5, 0.02, 500.0, 36952.0])
FD_STEP = 3e-5  # relative
TOL = 1e-3  # relative


def objective(p):
    s1, s2, h, c_f2u, k_f2 = p
    road = jaxhump.Street.seed(s1=s1, s2=s2, h=h, corner_width=0.02)
    vehicle = dataclasses.replace(jaxhump.Vehicle(), c_f2u=c_f2u, k_f2=k_f2)
    res = jaxhump.simulate(vehicle, road, 54.0, T_END, ts=TS, rtol=1e-10, atol=1e-12,
                           smoothing=1e-3, max_humps=64)
    return jnp.mean(res.body_acc[WINDOW] ** 2)


@pytest.fixture(scope="module")
def gradient_and_fd():
    value = jax.jit(objective)
    grad = np.asarray(jax.jit(jax.grad(objective))(jnp.asarray(P0)))
    fd = np.empty(len(P0))
    for i in range(len(P0)):
        d = np.zeros(len(P0))
        d[i] = FD_STEP * P0[i]
        fd[i] = (float(value(jnp.asarray(P0 + d))) - float(value(jnp.asarray(P0 - d)))) / (
            2 * d[i])
    return grad, fd


@pytest.mark.parametrize("i", range(len(NAMES)), ids=NAMES)
def test_gradient_matches_central_differences(gradient_and_fd, i):
    grad, fd = gradient_and_fd
    assert abs(fd[i]) > 0.0
    assert grad[i] == pytest.approx(fd[i], rel=TOL), NAMES[i]
