"""The docstring examples of jaxhump (its design package too) run, as optax runs its doctests."""

import doctest
import importlib
import pkgutil

import numpy as np
import pytest

import jaxhump
from jaxhump import design as optimize


def _modules():
    """Every module of the package, subpackages' too; not `jaxhump.vehicles` (another name of
    `jaxhump.model.vehicles`) nor `python -m` entry modules."""
    walked = pkgutil.walk_packages(jaxhump.__path__, "jaxhump.")
    return ["jaxhump"] + [m.name for m in walked
                         if m.name != "jaxhump.vehicles" and not m.name.endswith(".__main__")]


@pytest.mark.parametrize("name", _modules())
def test_docstring_examples_run(name, monkeypatch, tmp_path):
    monkeypatch.chdir(tmp_path)  # examples that write files write them here
    module = importlib.import_module(name)
    finder = doctest.DocTestFinder(exclude_empty=True)
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    globs = {"jaxhump": jaxhump, "optimize": optimize, "np": np}
    for test in finder.find(module, name, globs=globs):
        if test.examples:
            runner.run(test)
    result = runner.summarize(verbose=False)
    assert result.failed == 0, f"{result.failed} of {result.attempted} examples failed in {name}"
