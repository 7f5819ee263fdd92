"""The persistent compilation cache: where it lives, switched off on request, really written."""

import os
import subprocess
import sys
import textwrap
from pathlib import Path

from jaxhump.core.cache import cache_dir

_PROBE = textwrap.dedent("""
    import jax, jax.numpy as jnp
    import jaxhump
    from jax._src import compilation_cache as cc
    checked_at_import = cc._cache_checked
    f = jax.jit(lambda x: jnp.sin(x) @ jnp.cos(x).T + jnp.linalg.inv(x + 3.0 * jnp.eye(64)))
    f(jnp.ones((64, 64))).block_until_ready()
    print(jax.config.jax_compilation_cache_dir, checked_at_import)
""")


def _probe(env_extra, tmp_path):
    env = {k: v for k, v in os.environ.items()
           if k not in ("JAXHUMP_CACHE_DIR", "JAXHUMP_NO_CACHE", "JAX_COMPILATION_CACHE_DIR")}
    env.update(env_extra)
    env["XDG_CACHE_HOME"] = str(tmp_path / "xdg")
    env["JAX_PLATFORMS"] = "cpu"
    out = subprocess.run([sys.executable, "-c", _PROBE], env=env, capture_output=True,
                         text=True, timeout=300, check=True)
    return out.stdout.split()


def test_cache_dir_resolution():
    assert cache_dir({"JAXHUMP_NO_CACHE": "1", "JAXHUMP_CACHE_DIR": "/x"}) is None
    assert cache_dir({"JAXHUMP_NO_CACHE": "0", "JAXHUMP_CACHE_DIR": "/x"}) == Path("/x")
    assert cache_dir({"XDG_CACHE_HOME": "/c"}) == Path("/c/jaxhump/jax")
    assert cache_dir({}) == Path("~/.cache/jaxhump/jax").expanduser()


def test_suite_does_not_write_the_users_cache():
    # conftest.py points the cache at a temporary folder before jaxhump is imported.
    import jax

    folder = Path(jax.config.jax_compilation_cache_dir)
    assert folder == Path(os.environ["JAXHUMP_CACHE_DIR"])
    assert folder != cache_dir({k: v for k, v in os.environ.items() if k != "JAXHUMP_CACHE_DIR"})


def test_cache_written_in_a_new_process(tmp_path):
    folder, checked_at_import = _probe({}, tmp_path)
    expected = tmp_path / "xdg" / "jaxhump" / "jax"
    assert Path(folder) == expected
    # Nothing compiled while jaxhump was imported, so the cache applies to the first program.
    assert checked_at_import == "False"
    assert any(expected.iterdir()), "the compiled program was not written to the cache"


def test_cache_switched_off(tmp_path):
    folder, _ = _probe({"JAXHUMP_NO_CACHE": "1"}, tmp_path)
    assert folder == "None"
    assert not (tmp_path / "xdg" / "jaxhump").exists()
