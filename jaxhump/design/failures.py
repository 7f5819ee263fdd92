"""The objectives' reports of a failed solve or a non-finite derivative (one wording for
the seed layout's `Objective` and the street's `StreetObjective`)."""

from __future__ import annotations

import numpy as np

import jaxhump


def check_solved(ok, value, dt: float) -> None:
    """Raise `jaxhump.SolverError` unless the solves succeeded (`ok`) and `value` is finite."""
    if not bool(ok) or not np.isfinite(float(value)):
        raise jaxhump.SolverError(
            "the objective's fixed-step solve failed or became non-finite for this design; "
            f"try a smaller dt (now {dt:g} s)")


def check_finite_derivatives(dt: float, *derivatives) -> None:
    """Raise `jaxhump.SolverError` if any of `derivatives` (arrays) is not finite."""
    if not all(np.all(np.isfinite(np.asarray(d))) for d in derivatives):
        raise jaxhump.SolverError(
            "the objective's gradient became non-finite for this design although its "
            f"value is finite; try a smaller dt (now {dt:g} s)")
