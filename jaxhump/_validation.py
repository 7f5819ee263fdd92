"""Checks of user input, made once at the edge before anything is compiled.

Every check names the field, the value it got and the range it accepts, so that a
bad value is refused with a message a user can act on. Values that are JAX tracers
(inside `jit`, `vmap` or `grad`) cannot be inspected and are let through: they were
checked where they entered, or they are the user's responsibility inside a transform.
"""

from __future__ import annotations

import math

import jax
import numpy as np

__all__ = ["check_int", "check_real", "check_solver_options", "is_traced", "KMH_TO_MS"]

#: One km/h in m/s. Speeds are km/h at the user-facing API and m/s inside.
KMH_TO_MS = 1000.0 / 3600.0


def is_traced(*values) -> bool:
    """True if any leaf of `values` is a JAX tracer (abstract value)."""
    leaves = jax.tree_util.tree_leaves(values)
    return any(isinstance(leaf, jax.core.Tracer) for leaf in leaves)


def _range_text(lo, hi, lo_open, hi_open) -> str:
    # An unbounded side is open: infinity itself is never accepted.
    left = "(" if lo_open or lo is None else "["
    right = ")" if hi_open or hi is None else "]"
    lo_s = "-inf" if lo is None else f"{lo:g}"
    hi_s = "inf" if hi is None else f"{hi:g}"
    return f"{left}{lo_s}, {hi_s}{right}"


def check_real(
    name: str,
    value,
    *,
    lo: float | None = None,
    hi: float | None = None,
    lo_open: bool = False,
    hi_open: bool = False,
    unit: str = "",
) -> None:
    """Raise `ValueError` unless every element of `value` is real, finite and in range.

    Args:
        name: the field's name, as the user wrote it.
        value: a Python number or an array of any shape. Tracers are skipped.
        lo, hi: the bounds of the accepted range (None for unbounded).
        lo_open, hi_open: whether the bound itself is excluded.
        unit: the unit, printed after the value.
    """
    if is_traced(value):
        return
    unit_s = f" {unit}" if unit else ""
    rng = _range_text(lo, hi, lo_open, hi_open)
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(
            f"{name} must be a real number{unit_s} in {rng}, got {value!r}"
        ) from None
    flat = arr.reshape(-1)
    for v in flat:
        bad = not math.isfinite(v)
        if not bad and lo is not None:
            bad = v <= lo if lo_open else v < lo
        if not bad and hi is not None:
            bad = v >= hi if hi_open else v > hi
        if bad:
            shown = f"{v:g}" if arr.ndim == 0 else f"{v:g} (in an array of shape {arr.shape})"
            raise ValueError(
                f"{name} = {shown}{unit_s} is outside the accepted range {rng}{unit_s}"
            )


def check_int(name: str, value, lo: int, hi: int | None = None, note: str = "") -> None:
    """Raise `ValueError` unless `value` is an integer (not a bool) in [lo, hi]."""
    ok = isinstance(value, (int, np.integer)) and not isinstance(value, bool)
    ok = ok and value >= lo and (hi is None or value <= hi)
    if not ok:
        rng = f">= {lo}" if hi is None else f"in [{lo}, {hi}]"
        raise ValueError(
            f"{name} = {value!r} is outside the accepted range: an integer {rng}{note}"
        )


def check_solver_options(*, rtol, atol, smoothing=0.0, dt=None) -> None:
    """Check the numerical options shared by every integrating entry point.

    Args:
        rtol, atol: tolerances of the adaptive step-size controller, > 0.
        smoothing: smoothing width of the spring sign and damper switch, >= 0.
        dt: a fixed step in s (> 0), or None for adaptive steps.
    """
    check_real("rtol", rtol, lo=0.0, lo_open=True)
    check_real("atol", atol, lo=0.0, lo_open=True)
    check_real("smoothing", smoothing, lo=0.0)
    if dt is not None:
        check_real("dt", dt, lo=0.0, lo_open=True, unit="s")
