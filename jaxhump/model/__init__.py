"""Vehicle models: suspension elements, the vehicle's parameters, the vector field, linear
modes and the sourced vehicle presets. Imports `core` and `road`."""

from ..core.lazy import submodules

__getattr__ = submodules(__name__)
