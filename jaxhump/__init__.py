"""jaxhump: a differentiable simulator of a nonlinear half-vehicle over consecutive humps.

Computations run in float64: importing jaxhump switches on `jax_enable_x64` unless the
environment variable `JAX_ENABLE_X64` is set (set it to 0 to keep float32).
"""

import importlib.metadata
import os

import jax

if "JAX_ENABLE_X64" not in os.environ:
    jax.config.update("jax_enable_x64", True)

from ._road import HumpRoad as HumpRoad
from ._simulate import SimulationResult as SimulationResult
from ._simulate import SolverError as SolverError
from ._simulate import initial_state as initial_state
from ._simulate import simulate as simulate
from ._solvers import RK4 as RK4
from ._validation import KMH_TO_MS as KMH_TO_MS
from ._vector_field import STATE_NAMES as STATE_NAMES
from ._vector_field import Forces as Forces
from ._vector_field import ModelArgs as ModelArgs
from ._vector_field import forces as forces
from ._vector_field import vector_field as vector_field
from ._vehicle import StaticDeflections as StaticDeflections
from ._vehicle import Vehicle as Vehicle

try:
    __version__ = importlib.metadata.version("jaxhump")
except importlib.metadata.PackageNotFoundError:  # running from a source tree
    __version__ = "0.0.0"
