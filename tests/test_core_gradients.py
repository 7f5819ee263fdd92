"""Gradients of a trajectory scalar against central finite differences.

The scalar is the mean squared body acceleration over the second half of a 1.5 s run at
54 km/h; the parameters are the hump width `s1`, the gap `s2`, the height `h` and two
vehicle parameters (front suspension tension damping `c_f2u`, stiffness `k_f2`).

Settings under which `jax.grad` and finite differences agree (here to about 1e-4), for
d J / d s1 of this kind of objective (measured at 54 km/h):
- `smoothing > 0` (1e-3). With the exact damper switch the discrete solution is not smooth
  in the parameters at the 1e-9 level (stages straddling a zero relative velocity, step
  sizes that change with the parameter), so finite differences wander by ~0.5-1 % with
  their step whatever the tolerance. The gradient itself is fine there: at smoothing=0 it
  converges with rtol (0.010824, 0.010797, 0.010795 at rtol 1e-8, 1e-10, 1e-12 over a 2 s
  run, and 0.010795 at smoothing=1e-4), so use smoothing to *check* gradients, not
  necessarily to optimise. Note that smoothing=1e-3 is a slightly different model: it
  moves this derivative by ~1 % (to 0.01067).
- `corner_width > 0` (0.02 m): with the exact trapezoid the response depends on the
  layout through kinks whose times move with `s1`, `s2`.
- tight tolerances (rtol 1e-10, atol 1e-12): at rtol 1e-8 the gradient of the adaptive
  solve (step sizes are frozen under differentiation) is off by ~0.3-0.4 %.
- finite-difference steps of ~3e-5 relative: at 1e-3 relative the truncation error is
  ~2 % (hump k moves by k * ds1, so J varies fast in s1); below ~1e-5 the solver's
  noise (~1e-12 in J) takes over. Fixed RK4 steps need dt <= 1e-4 s (2e-4 s: 0.3 %).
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
    road = jaxhump.HumpRoad(s1=s1, s2=s2, h=h, corner_width=0.02)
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
