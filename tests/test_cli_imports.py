"""Imports run one way, and the command line's help needs no JAX.

`jaxhump --help` and every `jaxhump COMMAND --help` are answered without importing JAX,
diffrax or pyplot; `import jaxhump` (even with every public name loaded) imports neither the
design package `jaxhump.design` (once `optimize`) nor `matplotlib.pyplot`; and no jaxhump
module below the design package imports it.
"""

import ast
import importlib.metadata
import json
import os
import subprocess
import sys
from pathlib import Path

import jaxhump

ROOT = Path(jaxhump.__file__).resolve().parent
HEAVY = ("jax", "diffrax", "equinox", "matplotlib.pyplot", "xarray")


def _python(code: str) -> str:
    env = {k: v for k, v in os.environ.items() if k != "JAX_ENABLE_X64"}
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=300, check=False, env=env)
    assert proc.returncode == 0, proc.stderr
    return proc.stdout.strip().splitlines()[-1]


def test_help_of_every_command_imports_nothing_heavy():
    code = f"""
import contextlib, io, json, sys
from jaxhump.cli import build_parser, command_parsers, main
commands = list(command_parsers(build_parser()))
texts = {{}}
for argv in [["--help"], ["--version"]] + [[c, "--help"] for c in commands]:
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        try:
            main(argv)
        except SystemExit as e:
            assert e.code == 0, (argv, e.code)
    texts[" ".join(argv)] = buf.getvalue()
print(json.dumps({{"commands": commands, "texts": texts,
                  "heavy": [m for m in {HEAVY!r} if m in sys.modules]}}))
"""
    out = json.loads(_python(code))
    assert out["heavy"] == []
    assert out["commands"] == ["simulate", "scan", "comfort", "sweep", "vehicles", "optimize"]
    assert out["texts"]["--version"].strip() == f"jaxhump {jaxhump.__version__}"
    for argv, text in out["texts"].items():
        if argv != "--version":  # every help names the exit codes; every command has -q
            assert "exit status: 0 success; 1" in " ".join(text.split()), argv
        if argv.endswith(" --help"):
            assert "-q, --quiet" in text, argv


def test_import_jaxhump_imports_neither_optimize_nor_pyplot():
    code = """
import sys
import jaxhump
names = [getattr(jaxhump, n) for n in jaxhump.__all__]  # load every public name
import jax.numpy as jnp
print(sorted(m for m in ("optimize", "jaxhump.design", "matplotlib.pyplot") if m in sys.modules),
      jnp.zeros(1).dtype)
"""
    assert _python(code) == "[] float64"


def test_float64_also_when_jax_is_imported_first():
    assert _python("import jax, jaxhump; print(jax.numpy.zeros(1).dtype)") == "float64"


def test_no_jaxhump_module_imports_optimize():
    """Below the design package, nothing imports it, by its old name or its new one."""
    for path in ROOT.rglob("*.py"):
        if path.relative_to(ROOT).parts[0] == "design":
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0:
                names = [node.module or ""]
            else:
                continue
            assert not any(n.split(".")[0] == "optimize" or n.startswith("jaxhump.design")
                           for n in names), path.name


def test_optimize_command_comes_from_its_entry_point():
    found = importlib.metadata.entry_points(group="jaxhump.commands")
    assert {ep.name: ep.value for ep in found}["optimize"] == "jaxhump.design.cli:register"


def test_console_script_version():
    script = Path(sys.executable).with_name("jaxhump")
    proc = subprocess.run([str(script), "--version"], capture_output=True, text=True,
                          timeout=120, check=False)
    assert proc.returncode == 0 and proc.stdout.strip() == f"jaxhump {jaxhump.__version__}"


def test_comfort_choices_match_the_library():
    from jaxhump.cli import comfort as _cli_comfort
    from jaxhump.comfort import comfort as _comfort
    from jaxhump.road import presets as _presets

    assert list(_cli_comfort.METRIC_NAMES) == list(_comfort.METRICS)
    assert list(_cli_comfort.WINDOW_NAMES) == list(_comfort.WINDOWS)
    assert sorted(_cli_comfort.LAYOUT_NAMES) == sorted(_presets.PRESETS)


def test_public_names_resolve_and_are_listed():
    assert "simulate" in dir(jaxhump) and jaxhump.presets.seed_humps
    for name in jaxhump.__all__:
        assert getattr(jaxhump, name) is not None


def test_modules_of_subpackages_are_attributes_after_import_jaxhump():
    # As the flat package's modules were: `jaxhump.<subpackage>.<module>` after `import
    # jaxhump` alone, in a new process (nothing else imported them before).
    code = """
import sys
import jaxhump
print(callable(jaxhump.vehicles.preset), callable(jaxhump.model.vehicles.preset),
      hasattr(jaxhump.comfort.crossing, "crossing_metrics"), "jaxhump.design" in sys.modules)
"""
    assert _python(code) == "True True True False"
