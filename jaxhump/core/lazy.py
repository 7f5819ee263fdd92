"""Submodules loaded on first attribute access (PEP 562), as eager imports would bind them.

`jaxhump.comfort.crossing` then works after `import jaxhump` alone, while importing a
subpackage stays free: its modules (and JAX behind them) load only when used.
"""

import importlib

__all__ = ["submodules"]


def submodules(package: str):
    """A module-level `__getattr__` for `package` that imports `package.<name>` on demand."""

    def __getattr__(name: str):
        if name.startswith("__"):
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        try:
            return importlib.import_module(f"{package}.{name}")
        except ModuleNotFoundError as err:
            if err.name != f"{package}.{name}":
                raise  # a dependency of the submodule is missing: say so
            raise AttributeError(f"module {package!r} has no attribute {name!r}") from None

    return __getattr__
