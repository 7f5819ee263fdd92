"""The design package's former name: `import optimize` gives `jaxhump.design`.

Its modules moved too: `optimize._street` is `jaxhump.design.street`, the seed layout's
`_design`, `_objective`, `_problem` and `_verify` are `jaxhump.design.seed_*`, and both
searches (`_search`, `_street_search`) are the one `jaxhump.design.multistart`. Importing a
module by its old name fails with a message that names the new one.
"""

import importlib.abc
import sys

#: The modules whose new name is not the old one without its underscore.
_RENAMED = {"_design": "seed_design", "_objective": "seed_objective",
            "_problem": "seed_problem", "_verify": "seed_verify", "_search": "multistart",
            "_street_search": "multistart"}


class _MovedModules(importlib.abc.MetaPathFinder):
    """Refuses `optimize.<module>` by name, with the module's new spelling."""

    def find_spec(self, fullname, path=None, target=None):
        if not fullname.startswith("optimize."):
            return None
        old = fullname.split(".")[1]
        new = _RENAMED.get(old, old.lstrip("_"))
        raise ModuleNotFoundError(
            f"{fullname} is now jaxhump.design.{new}: import that instead", name=fullname)


sys.meta_path.insert(0, _MovedModules())

import jaxhump.design  # noqa: E402

sys.modules[__name__] = jaxhump.design
