"""The design package's former name: `import optimize` gives `jaxhump.design`.

Its modules moved too: `optimize._street` is `jaxhump.design.street` (and the seed layout's
`_design`, `_objective`, `_problem`, `_search`, `_verify` are `jaxhump.design.seed_*`).
Importing a module by its old name fails with a message that names the new one.
"""

import importlib.abc
import sys

_SEED = ("_design", "_objective", "_problem", "_search", "_verify")


class _MovedModules(importlib.abc.MetaPathFinder):
    """Refuses `optimize.<module>` by name, with the module's new spelling."""

    def find_spec(self, fullname, path=None, target=None):
        if not fullname.startswith("optimize."):
            return None
        old = fullname.split(".")[1]
        new = "seed" + old if old in _SEED else old.lstrip("_")
        raise ModuleNotFoundError(
            f"{fullname} is now jaxhump.design.{new}: import that instead", name=fullname)


sys.meta_path.insert(0, _MovedModules())

import jaxhump.design  # noqa: E402

sys.modules[__name__] = jaxhump.design
