"""Run a benchmark worker on another revision of the code, for before/after tables.

`checkout(rev)` puts a revision into a temporary git worktree; `run_worker(tree, code,
*args)` runs a Python snippet in a fresh process that imports jaxhump (and optimize) from
that tree (`PYTHONPATH`, no compilation cache) and returns the JSON it printed on its
`RESULT ` line.
"""

from __future__ import annotations

import contextlib
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


@contextlib.contextmanager
def checkout(rev: str):
    """A temporary worktree of `rev` (removed on exit), as a Path."""
    with tempfile.TemporaryDirectory() as tmp:
        tree = Path(tmp) / "before"
        subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", "--quiet",
                        str(tree), rev], check=True)
        try:
            yield tree
        finally:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force",
                            str(tree)], check=False)


def head() -> str:
    """The short hash of HEAD (the after side runs the working tree)."""
    return subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"],
                          capture_output=True, text=True).stdout.strip()


def run_worker(tree: Path, code: str, *args, cache_dir: Path | None = None) -> dict:
    """Run `code` with `args` in a new process on `tree`; its `RESULT {json}` line, parsed.

    Without `cache_dir` the persistent compilation cache is off; with it, the process uses
    that folder (give each tree its own).
    Raises if the process fails or imported jaxhump from anywhere but `tree`.
    """
    env = dict(os.environ, PYTHONPATH=str(tree))
    if cache_dir is None:
        env["JAXHUMP_NO_CACHE"] = "1"
    else:
        env.pop("JAXHUMP_NO_CACHE", None)
        env["JAXHUMP_CACHE_DIR"] = str(cache_dir)
    proc = subprocess.run([sys.executable, "-c", code, *map(str, args)], env=env,
                          cwd=tempfile.gettempdir(), capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"worker {args} on {tree} failed:\n{proc.stderr[-3000:]}")
    line = [ln for ln in proc.stdout.splitlines() if ln.startswith("RESULT ")][-1]
    res = json.loads(line[7:])
    if not Path(res["file"]).resolve().is_relative_to(Path(tree).resolve()):
        raise RuntimeError(f"worker {args}: imported {res['file']}, not the tree {tree}")
    return res
