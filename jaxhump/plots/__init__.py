"""Figures of every result (matplotlib). Imports the layers below it; nothing imports it but
the command line, the design package and users."""

from ..core.lazy import submodules

__getattr__ = submodules(__name__)
