"""Griffe extensions for the API reference (loaded by mkdocstrings, see mkdocs.yml).

- `ExampleSection`: jaxhump's docstrings head their doctest examples `Example:`, which Google
  style (and Sphinx's napoleon) accept; griffe knows only `Examples:` and would render the
  `>>>` lines as quoted prose.
- `PublicNames`: a package that exports its names lazily (PEP 562 `__getattr__` with an
  `__all__`, so that importing it stays cheap) has no import statements for griffe to read;
  this adds each name of `__all__` as an alias of the object that defines it, as griffe does
  by itself for `from ._x import y as y`.
"""

from __future__ import annotations

import importlib
import inspect
import re
from typing import Any

import griffe

_EXAMPLE = re.compile(r"^(\s*)Example:\s*$", flags=re.M)


class ExampleSection(griffe.Extension):
    """Rename each `Example:` section header to `Examples:` before the docstring is parsed."""

    def on_instance(self, *, obj: griffe.Object, **kwargs: Any) -> None:
        if obj.docstring is not None:
            obj.docstring.value = _EXAMPLE.sub(r"\1Examples:", obj.docstring.value)


def _modules(pkg: griffe.Module):
    """Every module below `pkg`, its subpackages' too."""
    for sub in pkg.modules.values():
        if not sub.is_alias:  # `from .model import vehicles` is not a module of its own
            yield sub
            yield from _modules(sub)


def defining_path(pkg: griffe.Module, module, name: str) -> str | None:
    """The dotted path, inside `pkg`, of the object that `module.name` is at run time."""
    obj = getattr(module, name)
    if inspect.ismodule(obj):
        return obj.__name__
    owner = getattr(obj, "__module__", None)
    candidates = [sub for sub in _modules(pkg)
                  if name in sub.members and not sub.members[name].is_alias]
    candidates.sort(key=lambda sub: sub.path != owner)  # the object's own module first
    if candidates:
        return f"{candidates[0].path}.{name}"
    qualname = getattr(obj, "__qualname__", None)
    if owner and qualname and owner.split(".")[0] == pkg.path.split(".")[0]:
        return f"{owner}.{qualname}"
    return None


class PublicNames(griffe.Extension):
    """Add the names of a package's `__all__` that griffe did not find as aliases.

    `packages` are dotted paths: a subpackage (`jaxhump.design`) is handled when the package
    that holds it is loaded.
    """

    def __init__(self, packages: list[str] | None = None) -> None:
        self.packages = set(packages or ["jaxhump", "jaxhump.design"])

    def on_package(self, *, pkg: griffe.Module, **kwargs: Any) -> None:
        for path in sorted(self.packages):
            head, *rest = path.split(".")
            if head != pkg.name:
                continue
            sub = pkg
            for part in rest:
                sub = sub.modules.get(part) if sub is not None else None
            if sub is not None:
                self._add_aliases(sub)

    @staticmethod
    def _add_aliases(pkg: griffe.Module) -> None:
        module = importlib.import_module(pkg.path)
        for name in getattr(module, "__all__", ()):
            member = pkg.members.get(name)
            if member is not None and not (
                    member.is_module and not member.is_alias
                    and inspect.ismodule(getattr(module, name))
                    and getattr(module, name).__name__ != member.path):
                continue  # found by griffe, unless it is a module file that names another
            target = defining_path(pkg, module, name)
            if target is not None:
                pkg.set_member(name, griffe.Alias(name, target, parent=pkg))
