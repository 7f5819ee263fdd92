"""Dynamics of speed scans: Poincare sections and spectra, motion classification, Lyapunov
exponents and the speed scan itself. Imports the layers below and `comfort`'s metrics."""

from ..core.lazy import submodules

__getattr__ = submodules(__name__)
