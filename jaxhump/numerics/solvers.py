"""Solvers beyond diffrax's own: the classical fourth-order Runge-Kutta of the seed."""

from __future__ import annotations

from collections.abc import Callable
from typing import ClassVar

import diffrax
import numpy as np

__all__ = ["RK4", "default_solver"]

_rk4_tableau = diffrax.ButcherTableau(
    a_lower=(np.array([0.5]), np.array([0.0, 0.5]), np.array([0.0, 0.0, 1.0])),
    b_sol=np.array([1 / 6, 1 / 3, 1 / 3, 1 / 6]),
    b_error=np.array([0.0, 0.0, 0.0, 0.0]),
    c=np.array([0.5, 0.5, 1.0]),
)


class RK4(diffrax.AbstractERK):
    """The classical fourth-order Runge-Kutta method ("RK4"), for fixed steps only.

    This is the integrator the seed paper used (MATLAB, step not given). It has no error
    estimate, so use it with `diffrax.ConstantStepSize` (jaxhump's `dt=...`).
    """

    tableau: ClassVar[diffrax.ButcherTableau] = _rk4_tableau
    interpolation_cls: ClassVar[
        Callable[..., diffrax.ThirdOrderHermitePolynomialInterpolation]
    ] = diffrax.ThirdOrderHermitePolynomialInterpolation.from_k

    def order(self, terms):
        del terms
        return 4


def default_solver(dt: float | None) -> diffrax.AbstractSolver:
    """The solver used when none is given: `RK4` with a fixed step `dt`, else `Dopri8`."""
    return RK4() if dt is not None else diffrax.Dopri8()
