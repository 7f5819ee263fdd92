"""One chunked, vmapped map over speeds (or layouts): the loop every scan runs.

A scan of `n` points calls one compiled function on chunks of `chunk_size` points: the last
chunk is padded with copies of its last point (so every call has one shape and the function
compiles once), the padding is sliced off, a progress bar counts the points, and Ctrl-C
returns the chunks already finished. Failed points are reported by `report_failures`, by
value, never returned as silent NaN.

A sweep's block is one call of such a function on its lanes: `map_chunked(fn, lanes,
chunk_size=len(lanes[0]), multiple=n_devices)` runs it with the same padding and slicing (one
chunk, no bar), its lanes padded to a whole number per device.
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from collections.abc import Callable, Sequence

import jax
import numpy as np

from ..core.interrupt import wait_for
from ..core.validation import check_int
from .solve import SolverError

__all__ = ["ChunkedMap", "map_chunked", "report_failures"]


@dataclasses.dataclass(frozen=True)
class ChunkedMap:
    """What `map_chunked` returns.

    Attributes:
        outputs: the function's outputs for the points finished, a pytree of numpy arrays
            with leading axis `n_done`.
        n_done: points finished (all of them unless interrupted).
        n_total: points asked for.
    """

    outputs: object
    n_done: int
    n_total: int

    @property
    def complete(self) -> bool:
        """True when every point was computed (not interrupted)."""
        return self.n_done == self.n_total


def map_chunked(fn: Callable, inputs: Sequence, *, chunk_size: int, progress: bool = True,
                desc: str = "scan", unit: str = "speed", name: str = "scan",
                multiple: int = 1) -> ChunkedMap:
    """`fn` over the points of `inputs`, `chunk_size` points per call.

    Args:
        fn: `fn(*chunk_inputs) -> pytree of arrays`, each with leading axis `chunk_size`
            (usually a jitted `vmap`); looked up once per chunk.
        inputs: arrays with one leading axis of `n` points (numpy or JAX).
        chunk_size: points per call, >= 1 (at most `n` are used).
        progress: show a tqdm bar (on a terminal only).
        desc, unit: the bar's text.
        name: the caller's name in the interruption warning.
        multiple: every call gets a multiple of this many points, >= 1 (the chunk is rounded
            up and padded like the last one), e.g. the number of devices a call is split over.

    Returns:
        `ChunkedMap`. On KeyboardInterrupt after at least one chunk, the finished chunks
        with a warning; before, the interrupt is raised.

    Example:
        >>> import jax, jax.numpy as jnp, numpy as np
        >>> from jaxhump.numerics.batch import map_chunked
        >>> out = map_chunked(jax.vmap(lambda x: 2 * x), [np.arange(5.0)], chunk_size=2,
        ...                   progress=False)
        >>> out.outputs.tolist(), out.complete
        ([0.0, 2.0, 4.0, 6.0, 8.0], True)
    """
    from ..core.progress import tqdm

    check_int("chunk_size", chunk_size, 1)
    check_int("multiple", multiple, 1)
    arrays = [np.asarray(a) for a in inputs]
    n = arrays[0].shape[0]
    chunk = int(min(chunk_size, n))
    chunk = -(-chunk // int(multiple)) * int(multiple)
    parts = []
    n_done = 0
    bar = tqdm(total=n, desc=desc, unit=unit, disable=not progress)
    try:
        for c in range(math.ceil(n / chunk)):
            lo, hi = c * chunk, min((c + 1) * chunk, n)
            idx = np.minimum(np.arange(lo, lo + chunk), n - 1)  # pad with the last point
            k = hi - lo
            parts.append(wait_for(_call_sliced, fn, [a[idx] for a in arrays], k))
            n_done = hi
            bar.update(k)
    except KeyboardInterrupt:
        if n_done == 0:
            raise
        warnings.warn(
            f"{name} interrupted: returning the {n_done} of {n} {unit}s finished "
            f"(attribute complete = 0)", stacklevel=3,
        )
    finally:
        bar.close()
    outputs = jax.tree.map(lambda *xs: np.concatenate(xs), *parts)
    return ChunkedMap(outputs=outputs, n_done=n_done, n_total=n)


def _call_sliced(fn, chunk_inputs, k):
    out = fn(*chunk_inputs)
    return jax.tree.map(lambda x: np.asarray(x)[:k], out)


def report_failures(speeds_kmh, ok, *, what: str, hint: str, on_failure: str = "raise",
                    limit: int = 20) -> np.ndarray:
    """Raise `SolverError` (or warn) naming the speeds where `ok` is False.

    Args:
        speeds_kmh: the points' speeds, km/h, shape (n,).
        ok: success flag per point, shape (n,).
        what: what failed, e.g. "the solver failed (step limit reached ...)".
        hint: what to try, appended after a semicolon.
        on_failure: "raise", or "nan" to warn instead (the caller marks the points).
        limit: at most this many speeds are listed.

    Returns:
        The failure mask, shape (n,).
    """
    failed = ~np.asarray(ok, dtype=bool)
    if not np.any(failed):
        return failed
    bad = np.asarray(speeds_kmh)[failed]
    where = ", ".join(f"{v:g}" for v in bad[:limit])
    more = "" if bad.size <= limit else f" and {bad.size - limit} more"
    msg = f"{what} at {where}{more} km/h"
    if on_failure == "raise":
        raise SolverError(f"{msg}; {hint}")
    warnings.warn(f"{msg}; these speeds are NaN and flagged in `failed`", stacklevel=3)
    return failed
