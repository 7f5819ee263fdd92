"""Sweeps over layouts and vehicles: the grid, the chunked store and the engine that fills it.
Imports the layers below it."""

from ..core.lazy import submodules

__getattr__ = submodules(__name__)
