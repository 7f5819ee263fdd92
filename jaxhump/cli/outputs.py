"""The files of one run: checked before any work, written as one set.

A command names the files it will write before it computes anything. `OutputSet.check`
then makes sure that the folder can be created and written (by creating a staging folder
in it, which is the only test that also holds for root, who ignores permission bits) and
that no file it would replace was written by someone else. The run writes into the
staging folder; `commit` moves the files into place together and forgets the files of
the same kind of run that this one did not rewrite, so a folder never mixes two runs.

Which files jaxhump wrote is recorded in `MANIFEST` inside the folder, with each file's
size and modification time: a file that is not recorded, or that changed since, is the
user's and is never overwritten or deleted.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from pathlib import Path

__all__ = ["MANIFEST", "OutputSet"]

#: Name of the record of the files jaxhump wrote into a folder.
MANIFEST = ".jaxhump-outputs.json"
_SCHEMA_VERSION = 1


def _stamp(path: Path) -> list[int]:
    st = path.stat()
    return [st.st_size, st.st_mtime_ns]


class OutputSet:
    """The files one run writes into one folder.

    Args:
        folder: the output folder (created, with its parents, by `check`).
        names: file names the run writes, relative to `folder`.
        kind: what wrote them, e.g. `"simulate 54 km/h"`; files recorded under the same
            kind and not rewritten are removed on `commit`, so one folder holds one run of
            each kind.
        option: how the user named the folder in errors (default `"--out"`).

    Example:
        >>> import tempfile, jaxhump
        >>> outs = jaxhump.OutputSet(tempfile.mkdtemp() + "/run", ["a.txt"], kind="demo")
        >>> with outs:
        ...     _ = outs.path("a.txt").write_text("hello")
        >>> outs.files[0].read_text()
        'hello'
    """

    def __init__(self, folder, names, *, kind: str, option: str = "--out"):
        self.folder = Path(folder)
        self.names = list(dict.fromkeys(str(n) for n in names))
        self.kind = str(kind)
        self.option = option
        self._staging: Path | None = None
        self._created: Path | None = None  # the topmost folder check() created
        self.files: list[Path] = []

    # ------------------------------------------------------------------ checks
    def _error(self, why: str) -> ValueError:
        return ValueError(f"{self.option} {str(self.folder)!r}: {why}")

    def _manifest(self) -> dict:
        try:
            data = json.loads((self.folder / MANIFEST).read_text())
            return dict(data.get("files", {}))
        except (OSError, ValueError, AttributeError):
            return {}

    def _owned(self, name: str, record: dict | None) -> bool:
        path = self.folder / name
        return record is not None and path.is_file() and _stamp(path) == record.get("stamp")

    def check(self) -> OutputSet:
        """Create the folder if needed and make sure the whole set can be written there.

        Raises:
            ValueError: naming the folder and what is in the way (a file where a folder
                should be, a folder that cannot be created or written, a file that
                jaxhump did not write and would have to replace).
        """
        folder = self.folder
        if folder.exists() and not folder.is_dir():
            raise self._error("is a file, not a folder; name a folder (new or existing)")
        missing = []
        parent = folder
        while not parent.exists():
            missing.append(parent)
            if parent.parent == parent:
                break
            parent = parent.parent
        if parent.exists() and not parent.is_dir():
            raise self._error(f"{str(parent)!r} is a file, so no folder can be made under it")
        try:
            folder.mkdir(parents=True, exist_ok=True)
        except OSError as err:
            raise self._error(f"cannot create the folder ({err.strerror or err})") from None
        self._created = missing[-1] if missing else None
        try:
            self._staging = Path(tempfile.mkdtemp(prefix=".jaxhump-staging-", dir=folder))
        except OSError as err:
            self._remove_created()
            raise self._error(f"cannot write in the folder ({err.strerror or err}); "
                              f"choose a writable {self.option}") from None
        records = self._manifest()
        for name in self.names:
            path = folder / name
            if path.is_dir():
                self.discard()
                raise self._error(f"{name!r} there is a folder; choose another {self.option}")
            if path.exists() and not self._owned(name, records.get(name)):
                self.discard()
                raise self._error(
                    f"{name!r} there was not written by jaxhump (or was changed since) and "
                    f"would be replaced; move it away or choose another {self.option}")
            if path.exists() and records[name].get("kind") != self.kind:
                self.discard()
                raise self._error(
                    f"{name!r} there belongs to another run ({records[name].get('kind')}); "
                    f"choose another {self.option}")
        return self

    # ------------------------------------------------------------------ writing
    def path(self, name: str) -> Path:
        """Where the run writes `name` (inside the staging folder until `commit`)."""
        if self._staging is None:
            self.check()
        if str(name) not in self.names:
            raise ValueError(f"{name!r} is not one of the files announced: {self.names}")
        return self._staging / str(name)

    def commit(self) -> list[Path]:
        """Move the written files into place and record them; returns their final paths.

        Files recorded under the same `kind` that this run did not write (and that were
        not changed since) are removed, so the folder holds this run's set only.
        """
        if self._staging is None:
            raise RuntimeError("commit() before check()")
        records = self._manifest()
        for name, record in list(records.items()):
            if name not in self.names and record.get("kind") == self.kind:
                if self._owned(name, record):
                    (self.folder / name).unlink()
                del records[name]
        self.files = []
        for name in self.names:
            src = self._staging / name
            if not src.exists():  # announced but not produced by this run
                continue
            dest = self.folder / name
            dest.parent.mkdir(parents=True, exist_ok=True)
            os.replace(src, dest)
            records[name] = {"kind": self.kind, "stamp": _stamp(dest)}
            self.files.append(dest)
        tmp = self._staging / MANIFEST
        tmp.write_text(json.dumps({"schema_version": _SCHEMA_VERSION, "files": records},
                                  indent=1, sort_keys=True))
        os.replace(tmp, self.folder / MANIFEST)
        shutil.rmtree(self._staging, ignore_errors=True)
        self._staging = None
        return self.files

    def discard(self) -> None:
        """Drop what the run staged, and the folders `check` created, leaving no trace."""
        if self._staging is not None:
            shutil.rmtree(self._staging, ignore_errors=True)
            self._staging = None
        self._remove_created()

    def _remove_created(self) -> None:
        if self._created is None:
            return
        # Only empty folders, innermost first: nothing but our own folders goes.
        path = self.folder
        while True:
            try:
                path.rmdir()
            except OSError:
                break
            if path == self._created:
                break
            path = path.parent
        self._created = None

    def __enter__(self) -> OutputSet:
        if self._staging is None:
            self.check()
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            self.commit()
        else:
            self.discard()
