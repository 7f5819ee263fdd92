"""Checks of user input, made once at the edge before anything is compiled.

Every check names the field, the value it got and the type and range it accepts, so that a
bad value is refused with a message a user can act on, e.g.

    Vehicle.m_b = 'heavy' is not a real number (accepted: a finite float > 0 kg)

Values that are JAX tracers (inside `jit`, `vmap` or `grad`) cannot be inspected and are let
through: they were checked where they entered, or they are the user's responsibility inside
a transform.

The parameter modules (`Vehicle`, the roads) use one converter, `to_real`, and one checker,
`check_real(..., scalar=True)`: the converter turns a real scalar into a float64 JAX array and
hands anything else (a string, None, a bool, a complex number, an array with dimensions) on
unchanged, so that `__check_init__` refuses it by field name. A module built by its
constructor describes one vehicle or one road (every field a scalar); batches are pytrees
stacked from single ones (see `Vehicle`), which never pass through the constructor.
"""

from __future__ import annotations

import numbers

import jax
import jax.numpy as jnp
import numpy as np

__all__ = [
    "check_int",
    "check_real",
    "check_record_size",
    "check_solver_options",
    "check_speeds",
    "is_traced",
    "on_host",
    "to_real",
    "to_static_real",
    "KMH_TO_MS",
    "MAX_RECORD_BYTES",
    "SPEED_MAX_KMH",
]

#: One km/h in m/s. Speeds are km/h at the user-facing API and m/s inside.
KMH_TO_MS = 1000.0 / 3600.0

#: The fastest speed accepted anywhere, km/h: above any road vehicle's (the record for a
#: production car is about 490 km/h); larger numbers are typing errors, not studies.
SPEED_MAX_KMH = 500.0

#: The most a record of samples may hold, bytes (the result and its copies must fit in a
#: machine's memory with room to spare).
MAX_RECORD_BYTES = 2 * 1024**3


def check_record_size(what: str, n_samples: float, n_values: int, hint: str) -> None:
    """Refuse, before any work, a record of `n_samples` samples of `n_values` float64 values
    larger than `MAX_RECORD_BYTES`, with the estimate and what to change (`hint`).

    Example:
        >>> from jaxhump.core.validation import check_record_size
        >>> check_record_size("simulate", 1e10, 8, "raise dt_save")  # doctest: +ELLIPSIS
        Traceback (most recent call last):
        ValueError: simulate would record 1e+10 samples of 8 values (6.4e+11 bytes), more ...
    """
    n_bytes = float(n_samples) * float(n_values) * 8.0
    if not n_bytes <= MAX_RECORD_BYTES:
        raise ValueError(f"{what} would record {float(n_samples):.3g} samples of {n_values} "
                         f"values ({n_bytes:.2g} bytes), more than the "
                         f"{MAX_RECORD_BYTES:.2g} bytes a record may hold: {hint}")

# A refused value is shown by its repr, cut to this many characters.
_MAX_SHOWN = 60


def is_traced(*values) -> bool:
    """True if any leaf of `values` is a JAX tracer (abstract value)."""
    leaves = jax.tree_util.tree_leaves(values)
    return any(isinstance(leaf, jax.core.Tracer) for leaf in leaves)


def on_host(tree):
    """`tree` with its JAX arrays copied to the host as NumPy arrays.

    Set-up arithmetic on concrete parameters (hump periods, static deflections, bounds) is
    then NumPy's, instead of one small XLA program per operation, each traced and compiled
    (or loaded from the cache) on a new process's first call. NumPy's addition,
    multiplication and division are IEEE's in both, and NumPy's power gives XLA's bits on
    the CPU (tested on the presets and random vehicles); a function whose bits differ (the
    arcsine) is left to JAX by the caller.

    Example:
        >>> import jax.numpy as jnp
        >>> from jaxhump.core.validation import on_host
        >>> type(on_host({"a": jnp.ones(2)})["a"]).__name__
        'ndarray'
    """
    return jax.tree.map(lambda x: np.asarray(x) if isinstance(x, jax.Array) else x, tree)


def _shown(value) -> str:
    """A short text for a refused value: its repr, or the shape and dtype of an array."""
    if isinstance(value, (np.ndarray, jax.Array)) and np.ndim(value) > 0:
        return f"array of shape {tuple(np.shape(value))} and dtype {value.dtype}"
    text = repr(value)
    return text if len(text) <= _MAX_SHOWN else text[: _MAX_SHOWN - 3] + "..."


def _range_text(lo, hi, lo_open, hi_open) -> str:
    # An unbounded side is open: infinity itself is never accepted.
    left = "(" if lo_open or lo is None else "["
    right = ")" if hi_open or hi is None else "]"
    lo_s = "-inf" if lo is None else f"{lo:g}"
    hi_s = "inf" if hi is None else f"{hi:g}"
    return f"{left}{lo_s}, {hi_s}{right}"


def _accepted_text(lo, hi, lo_open, hi_open, unit, integer_valued=False) -> str:
    """What a check accepts, in words: 'a finite float > 0 kg', 'a finite float in (0, 1)'."""
    what = "a finite whole number" if integer_valued else "a finite float"
    if lo is None and hi is None:
        return f"{what} in {unit}" if unit else what
    if hi is None:
        cond = f"{'>' if lo_open else '>='} {lo:g}"
    elif lo is None:
        cond = f"{'<' if hi_open else '<='} {hi:g}"
    else:
        cond = f"in {_range_text(lo, hi, lo_open, hi_open)}"
    return f"{what} {cond} {unit}" if unit else f"{what} {cond}"


def _type_problem(value) -> str | None:
    """Why `value` is not real numbers ('is a bool, not a real number', ...), or None."""
    if isinstance(value, (bool, np.bool_)):
        return "is a bool, not a real number"
    if isinstance(value, (complex, np.complexfloating)):
        return "is complex, not a real number"
    if value is None or isinstance(value, (str, bytes)):
        return "is not a real number"
    if isinstance(value, numbers.Real):  # int, float, NumPy scalars, Fraction, ...
        return None
    try:
        kind = np.asarray(value).dtype.kind
    except (TypeError, ValueError):  # ragged nested sequences, unconvertible objects
        return "is not a real number"
    if kind in "iuf":
        return None
    if kind == "b":
        return "holds bools, not real numbers"
    if kind == "c":
        return "holds complex numbers, not real numbers"
    return "is not a real number"


def to_real(value):
    """The converter of the real-valued fields of the parameter modules.

    A real scalar (Python or NumPy number, 0-d array, or a tracer) becomes a float64 JAX
    array. Anything else (a string, None, a bool, a complex number, an array with
    dimensions) is returned unchanged, so that the module's `__check_init__` refuses it with
    `check_real`, naming the field.

    Example:
        >>> from jaxhump.core.validation import to_real
        >>> to_real(2).dtype, to_real("2")
        (dtype('float64'), '2')
    """
    if is_traced(value):
        return jnp.asarray(value, dtype=float)
    if _type_problem(value) is not None or np.ndim(value) != 0:
        return value
    # Through NumPy, a JAX array too, and onto the device by a plain transfer: converting
    # on the device (`jnp.asarray`) compiles a program the first time, before the value
    # is checked, and XLA's CPU conversion flushes a subnormal to zero.
    return jax.device_put(np.asarray(value, dtype=np.float64))


def to_static_real(value):
    """The converter of static real fields (hashable options such as a width): a Python float.

    Anything that is not a concrete real scalar is returned unchanged for `check_real`
    (an array as a list: an array in a static field would be hashed by identity).

    Example:
        >>> from jaxhump.core.validation import to_static_real
        >>> to_static_real(1), to_static_real(True)
        (1.0, True)
    """
    if is_traced(value):
        return value
    if isinstance(value, (np.ndarray, np.generic, jax.Array)):
        # As Python values (an array in a static field would be hashed by identity), so
        # that a bool or complex scalar reaches `check_real` as what it holds.
        array = np.asarray(value)
        if array.ndim > 0:
            return array.tolist()
        if array.dtype.kind in "bc":
            return array.item()
    if _type_problem(value) is not None or np.ndim(value) != 0:
        return value
    return float(value)


def check_real(
    name: str,
    value,
    *,
    lo: float | None = None,
    hi: float | None = None,
    lo_open: bool = False,
    hi_open: bool = False,
    unit: str = "",
    scalar: bool = False,
    integer_valued: bool = False,
    note: str = "",
    array_hint: str = "",
) -> None:
    """Raise `ValueError` unless `value` is real, finite and in range, naming `name`.

    Refused, in this order: anything that is not real numbers (strings, None, bools,
    complex numbers, objects), an array where `scalar` asks for one number, non-finite
    values, values outside the range, and (with `integer_valued`) fractions. Arrays are
    checked element by element and the first offending element is shown.

    Args:
        name: the field's name, as the user wrote it (`Vehicle.m_b`, `speed_kmh`).
        value: a Python number or an array of any shape. Tracers are skipped.
        lo, hi: the bounds of the accepted range (None for unbounded).
        lo_open, hi_open: whether the bound itself is excluded.
        unit: the unit, printed after the value.
        scalar: refuse arrays with dimensions (a 0-d array is a scalar).
        integer_valued: refuse values that are not whole numbers (1.0 is accepted).
        note: appended to the accepted range in every message (e.g. ", or None").
        array_hint: appended to the message refusing an array where `scalar` is set.

    Example:
        >>> from jaxhump.core.validation import check_real
        >>> check_real("Vehicle.m_b", "heavy", lo=0.0, lo_open=True, unit="kg")
        Traceback (most recent call last):
        ValueError: Vehicle.m_b = 'heavy' is not a real number (accepted: a finite float > 0 kg)
    """
    if is_traced(value):
        return
    accepted = _accepted_text(lo, hi, lo_open, hi_open, unit, integer_valued) + note
    problem = _type_problem(value)
    if problem is not None:
        raise ValueError(f"{name} = {_shown(value)} {problem} (accepted: {accepted})")
    arr = np.asarray(value, dtype=np.float64)
    if scalar and arr.ndim != 0:
        raise ValueError(
            f"{name} = {_shown(value)} is not a scalar (accepted: one number, {accepted})"
            f"{array_hint}"
        )
    unit_s = f" {unit}" if unit else ""
    flat = arr.reshape(-1)
    bad = ~np.isfinite(flat)
    if lo is not None:
        bad |= (flat <= lo) if lo_open else (flat < lo)
    if hi is not None:
        bad |= (flat >= hi) if hi_open else (flat > hi)
    where = f" (in an array of shape {arr.shape})" if arr.ndim else ""
    if bad.any():
        v = flat[np.argmax(bad)]
        raise ValueError(
            f"{name} = {v:g}{where}{unit_s} is outside the accepted range "
            f"{_range_text(lo, hi, lo_open, hi_open)}{unit_s}{note}"
        )
    if integer_valued:
        frac = flat % 1.0 != 0.0
        if frac.any():
            raise ValueError(
                f"{name} = {flat[np.argmax(frac)]:g}{where} is not a whole number "
                f"(accepted: {accepted})"
            )


def check_int(name: str, value, lo: int, hi: int | None = None, note: str = "") -> int:
    """Raise `ValueError` unless `value` is an integer in [lo, hi]; return it as an `int`.

    The one rule: Python ints and NumPy integer scalars are integers; bools, floats (even
    2.0), strings, arrays and everything else are not.

    Args:
        name: the option's name, as the user wrote it.
        value: the value to check.
        lo, hi: the accepted range, both included (`hi=None`: unbounded).
        note: appended to the message (e.g. " (the state size)").

    Example:
        >>> from jaxhump.core.validation import check_int
        >>> check_int("chunk_size", 2.0, 1)
        Traceback (most recent call last):
        ValueError: chunk_size = 2.0 is outside the accepted range: an integer >= 1 (got a float)
    """
    rng = f">= {lo}" if hi is None else f"in [{lo}, {hi}]"
    is_int = isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_))
    if is_int and value >= lo and (hi is None or value <= hi):
        return int(value)
    got = "" if is_int else f" (got a {type(value).__name__})"
    raise ValueError(
        f"{name} = {_shown(value)} is outside the accepted range: an integer {rng}{note}{got}"
    )


def check_speeds(name: str, speeds_kmh, *, min_size: int = 1) -> np.ndarray:
    """Check a grid of speeds and return it as a float64 NumPy array, km/h.

    Accepted: a 1-D array (list, tuple, range, NumPy or JAX array) of at least `min_size`
    finite, positive, strictly increasing (so sorted and unique) speeds in km/h. The first
    offending entry is named with its index and value. A scalar is refused: write `[50.0]`
    for a scan of one speed.

    Args:
        name: the argument's name, as the user wrote it (`speeds_kmh`).
        speeds_kmh: the speeds, km/h.
        min_size: the fewest speeds accepted.

    Returns:
        The speeds, shape (n,), float64.

    Example:
        >>> from jaxhump.core.validation import check_speeds
        >>> check_speeds("speeds_kmh", [40, 50, -1])
        Traceback (most recent call last):
        ValueError: speeds_kmh = -1 km/h at index 2 is outside the accepted range (0, 500] km/h
    """
    accepted = (f"a 1-D array of finite speeds in (0, {SPEED_MAX_KMH:g}] km/h, strictly "
                f"increasing")
    if is_traced(speeds_kmh):
        raise ValueError(f"{name} must be concrete speeds, not traced values ({accepted})")
    problem = _type_problem(speeds_kmh)
    if problem is not None:
        raise ValueError(f"{name} = {_shown(speeds_kmh)} {problem} (accepted: {accepted})")
    arr = np.asarray(speeds_kmh, dtype=np.float64)
    if arr.ndim != 1:
        got = f"the scalar {float(arr):g}" if arr.ndim == 0 else f"shape {arr.shape}"
        raise ValueError(f"{name} must be {accepted}; got {got}")
    if arr.size < max(min_size, 1):
        if arr.size == 0:
            raise ValueError(f"{name} is empty; give a non-empty 1-D array of speeds in km/h")
        raise ValueError(f"{name} has {arr.size} speed(s); at least {min_size} are needed")
    bad = ~np.isfinite(arr) | (arr <= 0.0) | (arr > SPEED_MAX_KMH)
    if bad.any():
        i = int(np.argmax(bad))
        raise ValueError(
            f"{name} = {arr[i]:g} km/h at index {i} is outside the accepted range "
            f"(0, {SPEED_MAX_KMH:g}] km/h"
        )
    steps = np.flatnonzero(np.diff(arr) <= 0.0)
    if steps.size:
        i = int(steps[0]) + 1
        raise ValueError(
            f"{name} = {arr[i]:g} km/h at index {i} does not increase from the speed before "
            f"it ({arr[i - 1]:g} km/h at index {i - 1}); speeds must be sorted and unique"
        )
    return arr


#: Loosest relative tolerance accepted: beyond 10 % an adaptive step controls nothing.
RTOL_MAX = 0.1
#: Loosest absolute tolerance accepted, SI state units (1 cm, 0.01 rad).
ATOL_MAX = 0.01
#: Longest fixed step accepted, s: a wheel hops at 10-20 Hz, and a step of 10 ms already
#: takes only 5-10 steps a hop period.
DT_MAX = 0.01


def check_solver_options(*, rtol, atol, smoothing=0.0, dt=None) -> None:
    """Check the numerical options shared by every integrating entry point.

    Args:
        rtol: relative tolerance of the adaptive step-size controller, in (0, RTOL_MAX].
        atol: its absolute tolerance (SI units of the state: m, m/s, rad, rad/s), in
            (0, ATOL_MAX].
        smoothing: smoothing width of the spring sign and damper switch, >= 0.
        dt: a fixed step in s, in (0, DT_MAX], or None for adaptive steps.
    """
    check_real("rtol", rtol, lo=0.0, lo_open=True, hi=RTOL_MAX)
    check_real("atol", atol, lo=0.0, lo_open=True, hi=ATOL_MAX)
    check_real("smoothing", smoothing, lo=0.0)
    if dt is not None:
        check_real("dt", dt, lo=0.0, lo_open=True, hi=DT_MAX, unit="s")

