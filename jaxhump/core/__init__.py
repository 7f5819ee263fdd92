"""Helpers every layer uses: input validation, progress, vectorised trigonometry, the
compilation cache and the reading of files. Imports nothing else of jaxhump."""

from .lazy import submodules

__getattr__ = submodules(__name__)
