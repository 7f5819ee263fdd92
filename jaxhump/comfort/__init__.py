"""Ride comfort: ISO 2631-1 weightings, the metric registry, comfort against speed and the
metrics of one crossing. Imports `core`, `road`, `model`, `numerics`."""

from ..core.lazy import submodules

__getattr__ = submodules(__name__)
