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

A run that was interrupted writes what it finished under partial names
(`comfort_vs_speed.partial.csv`; `mark_partial`), never under the final ones. A commit is
written to the manifest before any file moves, so a run killed in the middle of its moves
is completed by the next run in that folder (the staged files are all there), and the
staging folders of killed runs are removed by the next run.
"""

from __future__ import annotations

import json
import os
import shutil
import socket
import tempfile
from pathlib import Path

from ..core.interrupt import deferred

__all__ = ["MANIFEST", "OutputSet", "interrupted", "partial_name"]

#: Name of the record of the files jaxhump wrote into a folder.
MANIFEST = ".jaxhump-outputs.json"
_SCHEMA_VERSION = 2
_STAGING_PREFIX = ".jaxhump-staging-"
_OWNER = ".owner.json"  # inside a staging folder: the process that made it
_PARTIAL = " (partial)"
_ACTIVE: set[Path] = set()  # staging folders of this process's sets still at work


def _stamp(path: Path) -> list[int]:
    st = path.stat()
    return [st.st_size, st.st_mtime_ns]


def partial_name(name: str) -> str:
    """Where an interrupted run writes `name`: `a/b.csv` -> `a/b.partial.csv`."""
    path = Path(name)
    return str(path.with_name(f"{path.stem}.partial{path.suffix}"))


def interrupted(command: str, done: str, files) -> int:
    """Say on stderr what an interrupted run finished and where; returns exit status 130."""
    import sys

    where = ", ".join(str(f) for f in files) or "nothing written"
    print(f"jaxhump {command}: interrupted after {done}; what finished is under partial "
          f"names: {where}", file=sys.stderr)
    return 130


def _inside(name: str) -> bool:
    """Whether a name read from a manifest stays inside its folder."""
    path = Path(name)
    return bool(name) and not path.is_absolute() and ".." not in path.parts


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OverflowError, ValueError):
        return True  # someone else's process, or not a pid: leave its folder alone
    return True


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
        self.partial = False
        self._staging: Path | None = None
        self._created: Path | None = None  # the topmost folder check() created
        self.files: list[Path] = []

    # ------------------------------------------------------------------ checks
    def _error(self, why: str) -> ValueError:
        return ValueError(f"{self.option} {str(self.folder)!r}: {why}")

    def _read_manifest(self) -> dict:
        try:
            data = json.loads((self.folder / MANIFEST).read_text())
        except (OSError, ValueError):
            return {"files": {}}
        if not isinstance(data, dict) or not isinstance(data.get("files"), dict):
            return {"files": {}}
        return data

    def _manifest(self) -> dict:
        return dict(self._read_manifest()["files"])

    def _write_manifest(self, records: dict, pending: dict | None = None) -> None:
        data = {"schema_version": _SCHEMA_VERSION, "files": records}
        if pending is not None:
            data["pending"] = pending
        fd, tmp = tempfile.mkstemp(prefix=".jaxhump-manifest-", dir=self.folder)
        mask = os.umask(0)
        os.umask(mask)
        os.fchmod(fd, 0o666 & ~mask)  # as an ordinary new file (mkstemp makes it private)
        with os.fdopen(fd, "w") as f:
            f.write(json.dumps(data, indent=1, sort_keys=True))
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, self.folder / MANIFEST)

    def _owned(self, name: str, record: dict | None) -> bool:
        path = self.folder / name
        return (isinstance(record, dict) and path.is_file()
                and _stamp(path) == record.get("stamp"))

    def _finish_pending(self) -> None:
        """Complete the commit of a run killed while it moved its files into place."""
        data = self._read_manifest()
        pending = data.get("pending")
        if not isinstance(pending, dict):
            return
        if self._running(self.folder / str(pending.get("staging"))):
            return  # another run is committing right now
        try:
            self._apply(dict(data["files"]), pending)
        except (OSError, KeyError, TypeError, AttributeError):
            # A damaged record: keep what is recorded, forget the commit it described.
            self._write_manifest(dict(data["files"]))

    def _apply(self, records: dict, pending: dict) -> dict:
        """Carry out a commit written to the manifest; returns the new records.

        Only names inside the folder are touched, whatever the manifest says.
        """
        staging_name = str(pending["staging"])
        if not (staging_name.startswith(_STAGING_PREFIX) and _inside(staging_name)
                and "/" not in staging_name):
            raise KeyError("staging")
        staging = self.folder / staging_name
        for name in pending["remove"]:
            if _inside(name) and self._owned(name, records.get(name)):
                (self.folder / name).unlink()
            records.pop(name, None)
        for dest_name, move in pending["add"].items():
            if not (_inside(dest_name) and _inside(str(move["src"]))):
                continue
            src, dest = staging / str(move["src"]), self.folder / dest_name
            if src.is_file():
                dest.parent.mkdir(parents=True, exist_ok=True)
                os.replace(src, dest)
            if dest.is_file() and _stamp(dest) == move["stamp"]:
                records[dest_name] = {"kind": pending["kind"], "stamp": move["stamp"]}
        self._write_manifest(records)
        shutil.rmtree(staging, ignore_errors=True)
        return records

    def _running(self, staging: Path) -> bool | None:
        """Whether the run that made `staging` still runs (None: not a staging folder)."""
        try:
            owner = json.loads((staging / _OWNER).read_text())
            pid, host = int(owner["pid"]), str(owner["host"])
        except (OSError, ValueError, KeyError, TypeError):
            return None
        if host != socket.gethostname():
            return True  # no way to tell from here
        if pid == os.getpid():  # this process: is the set that made it still at work?
            return staging.resolve() in _ACTIVE
        return _alive(pid)

    def _remove_stale_staging(self) -> None:
        """Staging folders whose run died on this host (interrupted, killed)."""
        for path in self.folder.glob(_STAGING_PREFIX + "*"):
            # Not recognisably ours (None), or still in use: left alone.
            if path != self._staging and self._running(path) is False:
                shutil.rmtree(path, ignore_errors=True)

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
            self._staging = Path(tempfile.mkdtemp(prefix=_STAGING_PREFIX, dir=folder))
            _ACTIVE.add(self._staging.resolve())
            (self._staging / _OWNER).write_text(
                json.dumps({"pid": os.getpid(), "host": socket.gethostname()}))
            self._finish_pending()
        except OSError as err:
            self.discard()
            raise self._error(f"cannot write in the folder ({err.strerror or err}); "
                              f"choose a writable {self.option}") from None
        self._remove_stale_staging()
        records = self._manifest()
        for name in self.names + [partial_name(n) for n in self.names]:
            path = folder / name
            if path.is_dir():
                self.discard()
                raise self._error(f"{name!r} there is a folder; choose another {self.option}")
            if path.exists() and not self._owned(name, records.get(name)):
                self.discard()
                raise self._error(
                    f"{name!r} there was not written by jaxhump (or was changed since) and "
                    f"would be replaced; move it away or choose another {self.option}")
            kind = str(records[name].get("kind")) if path.exists() else self.kind
            if kind.removesuffix(_PARTIAL) != self.kind:
                self.discard()
                raise self._error(
                    f"{name!r} there belongs to another run ({kind}); "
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

    def mark_partial(self) -> None:
        """Commit under partial names (`partial_name`): the run did not finish its work.

        A partial commit replaces the partial files of an earlier run of the same kind and
        leaves its complete files alone; a complete commit removes both.
        """
        self.partial = True

    def commit(self) -> list[Path]:
        """Move the written files into place and record them; returns their final paths.

        Files recorded under the same `kind` that this run did not write (and that were
        not changed since) are removed, so the folder holds this run's set only. After
        `mark_partial`, the files go under their partial names.
        """
        if self._staging is None:
            raise RuntimeError("commit() before check()")
        with deferred():  # a first Ctrl-C waits until the files are in place
            return self._commit()

    def _commit(self) -> list[Path]:
        kind = self.kind + _PARTIAL if self.partial else self.kind
        dest = {name: partial_name(name) if self.partial else name for name in self.names}
        records = self._manifest()
        replaced = {kind} if self.partial else {self.kind, self.kind + _PARTIAL}
        add = {dest[name]: {"src": name, "stamp": _stamp(self._staging / name)}
               for name in self.names if (self._staging / name).is_file()}
        pending = {"staging": self._staging.name, "kind": kind, "add": add,
                   "remove": sorted(n for n, r in records.items()
                                    if n not in add and isinstance(r, dict)
                                    and r.get("kind") in replaced)}
        self._write_manifest(records, pending)  # from here on the commit can be finished
        try:
            self._apply(records, pending)
        finally:  # done, or left for the next run in the folder to finish
            _ACTIVE.discard(self._staging.resolve())
        self._staging = None
        self.files = [self.folder / name for name in add]
        return self.files

    def discard(self) -> None:
        """Drop what the run staged, and the folders `check` created, leaving no trace."""
        if self._staging is not None:
            shutil.rmtree(self._staging, ignore_errors=True)
            _ACTIVE.discard(self._staging.resolve())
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
