"""The scripts that the cache tests run in new processes: a piece of them, and how they run."""

import json
import os
import subprocess
import sys
import textwrap

#: Keeps the messages of JAX's compiler log (cache hits, programs not written) in `messages`.
COMPILER_LOG = textwrap.dedent("""
    import logging

    messages = []

    class Keep(logging.Handler):
        def emit(self, record):
            messages.append(record.getMessage())

    log = logging.getLogger("jax._src.compiler")
    log.addHandler(Keep())
    log.setLevel(logging.DEBUG)
""")


def run_probe(script: str, folder, **env_extra) -> dict:
    """Run `script` in a new process with `folder` as jaxhump's cache (nothing else of the
    suite's cache settings); the JSON its last line prints."""
    env = {k: v for k, v in os.environ.items()
           if k not in ("JAXHUMP_NO_CACHE", "JAXHUMP_NO_TRACES", "JAX_COMPILATION_CACHE_DIR")}
    env.update(JAXHUMP_CACHE_DIR=str(folder), JAX_PLATFORMS="cpu", **env_extra)
    out = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True,
                         text=True, timeout=600, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])
