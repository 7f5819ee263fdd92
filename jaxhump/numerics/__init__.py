"""How the equations are stepped: solvers, the one solve, fixed-step scans, chunked maps over
many runs, `simulate`, and the store of traced programs. Imports `core`, `road`, `model`."""

from ..core.lazy import submodules

__getattr__ = submodules(__name__)
