"""The persistent compilation cache: compiled XLA programs kept on disk between processes.

A scan or a simulation compiles its integration loop once per process (tens of seconds on
a small CPU); with the cache the next process loads the compiled program from disk instead.
Importing jaxhump switches the cache on, in the user's cache folder:

- `$JAXHUMP_CACHE_DIR` if set, else `$XDG_CACHE_HOME/jaxhump/jax`, else
  `~/.cache/jaxhump/jax`;
- `JAXHUMP_NO_CACHE=1` switches it off (nothing is read or written);
- a cache folder chosen by the user for JAX itself (`JAX_COMPILATION_CACHE_DIR` or
  `jax.config.update("jax_compilation_cache_dir", ...)` before the import) is kept.

JAX's own thresholds (programs compiled in under 1 s are not written) are lowered to zero, so
that every program is cached, down to the one-operation programs of eager evaluation, which
compile an order of magnitude slower than they load. The cache is consulted
from the first compilation of the process on: import jaxhump before compiling anything else
with JAX.
The folder may be deleted at any time; it is filled again as programs are compiled.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

__all__ = ["cache_dir", "enable_compilation_cache"]

# Programs compiled faster than this are not written: none (see the module docstring).
MIN_COMPILE_TIME_S = 0.0


def truthy(value: str | None) -> bool:
    return value is not None and value.strip().lower() not in ("", "0", "false", "no", "off")


def cache_dir(environ=None) -> Path | None:
    """The folder jaxhump's compilation cache uses, or None when it is switched off.

    Args:
        environ: a mapping of environment variables (default `os.environ`).

    Returns:
        `$JAXHUMP_CACHE_DIR`, else `$XDG_CACHE_HOME/jaxhump/jax`, else `~/.cache/jaxhump/jax`;
        None if `JAXHUMP_NO_CACHE` is set to a true value (1, true, yes, on).

    Example:
        >>> from jaxhump.core.cache import cache_dir
        >>> str(cache_dir({"XDG_CACHE_HOME": "/tmp/c"}))
        '/tmp/c/jaxhump/jax'
    """
    env = os.environ if environ is None else environ
    if truthy(env.get("JAXHUMP_NO_CACHE")):
        return None
    if env.get("JAXHUMP_CACHE_DIR"):
        return Path(env["JAXHUMP_CACHE_DIR"]).expanduser()
    base = env.get("XDG_CACHE_HOME") or str(Path("~/.cache").expanduser())
    return Path(base) / "jaxhump" / "jax"


def enable_compilation_cache() -> Path | None:
    """Switch JAX's persistent compilation cache on in jaxhump's cache folder.

    Called once when jaxhump is imported. A folder the user already gave JAX is kept
    (only the thresholds are lowered); `JAXHUMP_NO_CACHE=1` leaves JAX untouched.

    Returns:
        The cache folder in use, or None when the cache is off.

    Example:
        >>> from jaxhump.core.cache import enable_compilation_cache
        >>> enable_compilation_cache()  # doctest: +SKIP
        PosixPath('/home/me/.cache/jaxhump/jax')
    """
    folder = cache_dir()
    if folder is None:
        return None
    jax = sys.modules.get("jax")
    current = (jax.config.jax_compilation_cache_dir if jax is not None
               else os.environ.get("JAX_COMPILATION_CACHE_DIR"))
    if current:
        folder = Path(current)
    else:
        try:
            folder.mkdir(parents=True, exist_ok=True)
        except OSError:  # a read-only home: run without the cache rather than fail
            return None
    settings = {"jax_compilation_cache_dir": str(folder),
                "jax_persistent_cache_min_compile_time_secs": MIN_COMPILE_TIME_S,
                "jax_persistent_cache_min_entry_size_bytes": -1}
    for name, value in settings.items():
        if jax is not None:  # JAX already read its configuration: update it
            jax.config.update(name, value)
        else:  # JAX reads these variables when it is first imported, by whichever module
            os.environ.setdefault(name.upper(), str(value))
    return folder
