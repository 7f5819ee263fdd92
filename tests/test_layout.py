"""The package's layout: subpackages by idea, imports one way, no private name across them."""

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "jaxhump"

# Bottom to top: a subpackage imports only those before it. Of the root package, the layers
# take `__version__` and the table of public names (the command line's error handler reads it
# without importing anything); the design package, on top, uses the public names.
ROOT_NAMES = {"__version__", "_WHERE"}
LAYERS = ("core", "road", "model", "numerics", "comfort", "analysis", "sweep", "plots", "cli",
          "design")


def _imports(path: Path):
    """`(module, names, line)` of every import of jaxhump in `path`, as absolute dotted names."""
    package = path.relative_to(PACKAGE.parent).parent.parts  # ("jaxhump", "road")
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.split(".")[0] == "jaxhump":
                    yield alias.name, [], node.lineno
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[: len(package) - node.level + 1]
                module = ".".join(base + ((node.module,) if node.module else ()))
            else:
                module = node.module or ""
            if module.split(".")[0] == "jaxhump":
                yield module, [a.name for a in node.names], node.lineno


def _layer(module: str) -> str | None:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 and parts[1] in LAYERS else None


def _modules():
    return sorted(p for p in PACKAGE.rglob("*.py") if p.parent != PACKAGE)


def test_every_module_sits_in_a_layer():
    for path in _modules():
        assert path.relative_to(PACKAGE).parts[0] in LAYERS, path


def test_imports_run_one_way():
    wrong = []
    for path in _modules():
        own = path.relative_to(PACKAGE).parts[0]
        for module, names, line in _imports(path):
            target = _layer(module)
            if target is None:
                allowed = module == "jaxhump" and (own == "design" or set(names) <= ROOT_NAMES)
                if not allowed:
                    wrong.append(f"{path.relative_to(PACKAGE)}:{line} imports {module} {names}")
                continue
            if LAYERS.index(target) > LAYERS.index(own):
                wrong.append(f"{path.relative_to(PACKAGE)}:{line} ({own}) imports {module} "
                             f"({target}, a higher layer)")
    assert not wrong, "\n".join(wrong)


def test_no_private_name_crosses_a_subpackage():
    wrong = []
    for path in _modules():
        own = path.relative_to(PACKAGE).parts[0]
        for module, names, line in _imports(path):
            if _layer(module) in (None, own):
                continue
            private = [n for n in names if n.startswith("_") and n not in ROOT_NAMES]
            private += [p for p in module.split(".") if p.startswith("_")]
            if private:
                wrong.append(f"{path.relative_to(PACKAGE)}:{line} imports {private} from {module}")
    assert not wrong, "\n".join(wrong)


def test_the_lower_layers_never_import_the_design_package():
    for path in _modules():
        if path.relative_to(PACKAGE).parts[0] == "design":
            continue
        for module, names, line in _imports(path):
            assert _layer(module) != "design" and not (module == "jaxhump" and "design" in names), \
                f"{path.relative_to(PACKAGE)}:{line}"


def test_no_module_shadows_a_public_name_of_its_package():
    # Importing `package.name` binds the module as the package's attribute `name`, over a
    # public function of that name (`jaxhump.design.search` the function, not a module).
    import importlib

    for package in ("jaxhump", "jaxhump.design"):
        module = importlib.import_module(package)
        folder = PACKAGE.parent.joinpath(*package.split("."))
        modules = {p.stem for p in folder.glob("*.py")} | {p.name for p in folder.iterdir()
                                                          if (p / "__init__.py").is_file()}
        public = set(module.__all__) - {"vehicles", "presets"}  # namespaces by design
        assert not modules & public, f"{package}: modules {sorted(modules & public)}"


def test_the_former_package_name_names_each_modules_new_place():
    import importlib

    import pytest

    import optimize
    from jaxhump import design

    assert optimize is design
    for old, new in (("_street", "street"), ("_search", "multistart"),
                     ("_street_search", "multistart"), ("_problem", "seed_problem"),
                     ("_street_verify", "street_verify")):
        with pytest.raises(ModuleNotFoundError, match=rf"optimize\.{old} is now "
                                                      rf"jaxhump\.design\.{new}:"):
            importlib.import_module(f"optimize.{old}")
        importlib.import_module(f"jaxhump.design.{new}")  # which exists
