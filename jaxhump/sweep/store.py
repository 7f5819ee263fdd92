"""The sweep store: a zarr group that proves itself, created atomically, locked while written.

Layout of a store folder (zarr format 3, written through xarray and zarr):

- one coordinate per swept parameter and one variable per metric (named, described and
  given units by the metric registry, `jaxhump.comfort.metrics.metric_attrs`), plus `solver_ok`,
  `solver_result`, `num_steps` and `done`, chunked like the sweep's blocks, each with CF-style
  `units` and `long_name`; the group's attributes hold the schema version, the jaxhump
  version, the road's kind (`road_kind`: "hump_road" or "street", `road_type` and, for a
  street, `road_profile`), every fixed field of the vehicle and the road
  (`jaxhump.comfort.metrics.settings_attrs`, the swept ones left out), the solver settings, and the
  sweep's description and hash (a store made for other inputs is refused with the differing
  fields named);
- `_jaxhump/`, a zarr group of bookkeeping: `chunks/I.J.K.L.json`, one record per stored
  block with the SHA-256 of the block's values of every variable, and `lock`, present while a
  run writes the store.

Write order of a block: its data, then its record, then its `done` flag. Zarr's local store
and this module write every file under a temporary name and rename it into place, so a kill
at any instant leaves each file old or new, never half written. A block counts as stored
when its record is there and every variable's values hash to the recorded checksums; its
flags are bookkeeping, rebuilt from that proof when they were lost (a damaged `done` chunk, a
kill between the record and the flag). Any other block is recomputed on resume, and
`open_sweep` reports (and masks) a block that fails the check while flagged or recorded as
stored. A variable whose type or chunks were changed outside jaxhump is refused (it would
fail its checksums forever), and `overwrite` deletes only a folder all of whose files zarr
or jaxhump wrote.

Stores of version 2 (before the metric registry named the sweep's metrics) are read by
`open_sweep`, their `rms_acc` under the registry's name `rms_body_acc` (the same quantity,
computed the same way), with a note in `attrs["renamed_metrics"]` and a warning; they are not
resumed (a run refuses them, naming `overwrite`), since a resumed block would be computed and
recorded under other names than the blocks already there.

A new store is written under a temporary name beside the target (`.NAME.jaxhump-new-...`)
and renamed into place complete, with the run's lock already inside: a kill during creation
leaves nothing at the target. A store discarded by `overwrite` is first renamed aside
(`.NAME.jaxhump-old-...`) and then deleted. Leftover temporary folders of a process that is
no longer running on this host are deleted by the next run; others are left alone.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import re
import shutil
import socket
import uuid
import warnings
from pathlib import Path

import numpy as np

from ..comfort.metrics import metric_attrs
from .grid import AXES, LEGACY_METRICS, SweepGrid, block_counts, block_slices

__all__ = ["SweepStoreError", "SweepStoreBusyError", "open_sweep", "STORE_VERSION"]

#: Schema version of the store; a store of another version is refused (and may be
#: overwritten). 3: metrics named by the registry, the road's kind, street axes.
STORE_VERSION = 3

#: Versions `open_sweep` reads (older ones with their metrics renamed).
READABLE_VERSIONS = (2, 3)

_BOOK = "_jaxhump"  # the bookkeeping group's folder inside the store
_RECORDS = f"{_BOOK}/chunks"
_LOCK = f"{_BOOK}/lock"

#: Variables stored beside the metrics: name -> (dtype, fill value, unit, long name).
EXTRA_VARS = {
    "solver_ok": (bool, False, "1", "the point's run succeeded and stayed finite"),
    "solver_result": (np.int16, -1, "1", "diffrax result code (0 = successful)"),
    "num_steps": (np.int64, -1, "1", "accepted solver steps"),
    "done": (bool, False, "1",
             "the point's block is stored (set after its data and its checksum record)"),
}


class SweepStoreError(ValueError):
    """The store cannot be used: corrupt, not a sweep store, made for other inputs, or its
    folder cannot be written."""


class SweepStoreBusyError(SweepStoreError):
    """Another run is writing the store (its lock is held by a live process)."""


def _checkpoint(stage: str) -> None:
    """Called between the steps of a write ("created", "data", "record"); does nothing.

    The steps of a write that a kill may separate; tests replace this function to stop a
    subprocess there.
    """


def data_vars(metrics) -> list[str]:
    """The variables of a block that its checksum record covers."""
    return list(metrics) + ["solver_ok", "solver_result", "num_steps"]


def store_vars(metrics) -> list[str]:
    return data_vars(metrics) + ["done"]


def _dtype(name: str):
    return np.dtype(EXTRA_VARS[name][0] if name in EXTRA_VARS else np.float64)


def _fill(name: str):
    return EXTRA_VARS[name][1] if name in EXTRA_VARS else np.nan


def _digest(values: np.ndarray, name: str) -> str:
    return hashlib.sha256(np.ascontiguousarray(values, dtype=_dtype(name)).tobytes()).hexdigest()


def _write_atomic(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.{uuid.uuid4().hex[:12]}.partial")
    tmp.write_text(text)
    os.replace(tmp, path)


# --------------------------------------------------------------------------- paths


def _show(path: Path) -> str:
    return repr(str(path))


def _is_store_dir(path: Path) -> tuple[bool, list[str]]:
    """(whether `path` holds only a jaxhump sweep store, the entries that are not one)."""
    members = None  # the store's own folders; None: any zarr folder (a corrupt description)
    try:
        attrs = json.loads((path / "zarr.json").read_text()).get("attributes", {})
        ours = "jaxhump_sweep_version" in attrs
    except (OSError, ValueError, AttributeError):
        ours = False
    if ours:
        try:
            job = json.loads(attrs["sweep_job"])
            members = set(store_vars(job["settings"]["metrics"])) | set(job["grid"]) | {_BOOK}
        except (KeyError, TypeError, ValueError):
            pass
    foreign = []
    for entry in sorted(path.iterdir()):
        name = entry.name
        if name == "zarr.json" or (name.startswith("zarr.") and name.endswith(".partial")):
            continue
        if (entry.is_dir() and not entry.is_symlink() and (entry / "zarr.json").is_file()
                and (members is None or name in members)):
            # A variable, a coordinate or the bookkeeping group: all of its files must be.
            foreign += _foreign_files(entry, book=name == _BOOK)
            continue
        foreign.append(name + ("/" if entry.is_dir() else ""))
    return ours and not foreign, foreign


# The files of a store's folders: zarr's (metadata, chunk keys, its temporary files) and the
# bookkeeping's (checksum records, the lock, their temporary files).
_ZARR_FILE = re.compile(r"zarr\.json|zarr\.[0-9a-f]{32}\.partial")
_CHUNK_KEY = re.compile(r"\d+(\.[0-9a-f]{32}\.partial)?")
_RECORD_FILE = re.compile(r"\.?\d+(\.\d+)*\.json(\.[0-9a-f]{12}\.partial)?")
_LOCK_FILE = re.compile(r"lock|\.lock\.\d+\.[0-9a-f]{8}|lock\.stale-\d+")


def _foreign_files(folder: Path, *, book: bool) -> list[str]:
    """The entries under a store's variable (or bookkeeping) folder that zarr or jaxhump
    did not write, as paths relative to the store."""
    foreign = []
    for root, dirs, files in os.walk(folder):
        rel = Path(root).relative_to(folder)
        parts = rel.parts
        if book:
            allowed = {(): _LOCK_FILE, ("chunks",): _RECORD_FILE}.get(parts)
        else:
            allowed = _CHUNK_KEY if parts[:1] == ("c",) else None
        for name in files:
            path = Path(root) / name
            ok = not path.is_symlink() and (
                _ZARR_FILE.fullmatch(name) or (allowed is not None and allowed.fullmatch(name)))
            if not ok:
                foreign.append(str(Path(folder.name, rel, name)))
        for name in list(dirs):
            path = Path(root) / name
            ok = not path.is_symlink() and (
                (book and parts == () and name == "chunks")
                or (not book and (parts == () and name == "c"
                                  or parts[:1] == ("c",) and name.isdigit())))
            if not ok:
                foreign.append(str(Path(folder.name, rel, name)) + "/")
                dirs.remove(name)  # not walked: whatever is in it is not ours
    return foreign


def check_output(path: Path, overwrite: bool) -> str:
    """Check, changing nothing, that a sweep may write `path`.

    Returns:
        "new" (nothing there, or an empty folder), "resume" (a folder with contents, to be
        opened as a store) or "overwrite" (a sweep store to discard).

    Raises:
        SweepStoreError: `path` is a file or lies under one, or `overwrite` would delete
            something that is not a sweep store, the working folder or a folder above it.
        SweepStoreBusyError: `overwrite` would delete a store another run is writing.
    """
    for parent in [path, *path.parents]:
        if parent.exists() and not parent.is_dir():
            what = "is a file" if parent == path else f"lies under {str(parent)!r}, a file"
            raise SweepStoreError(f"{_show(path)} {what}, not a sweep store folder; "
                                  f"choose another output folder")
        if parent.exists():
            break
    here = Path.cwd().resolve()
    target = path.resolve()
    if target == here or target in here.parents:
        if path.exists() and any(path.iterdir()) and not overwrite:
            return "resume"  # resuming a store from inside it is harmless
        where = "is the working folder" if target == here else "holds the working folder"
        raise SweepStoreError(f"refusing to {'overwrite' if overwrite else 'create a store in'} "
                              f"{_show(path)}: it {where}; choose another output folder")
    if not path.exists() or not any(path.iterdir()):
        return "new"
    if not overwrite:
        return "resume"
    if path.is_symlink():
        raise SweepStoreError(f"refusing to overwrite {_show(path)}: it is a symbolic link")
    ours, foreign = _is_store_dir(path)
    if not ours:
        found = ", ".join(foreign[:5]) + (f" and {len(foreign) - 5} more" if len(foreign) > 5
                                          else "")
        raise SweepStoreError(
            f"refusing to overwrite {_show(path)}: it is not a jaxhump sweep store (it holds "
            f"{found or 'no sweep attributes'}); choose another output folder or remove it "
            f"yourself"
        )
    holder = _live_holder(path / _LOCK)
    if holder is not None:
        raise SweepStoreBusyError(f"{_show(path)} is being written by another run ({holder}); "
                                  f"wait for it to finish or choose another output folder")
    return "overwrite"


def _temp_name(path: Path, kind: str) -> Path:
    """`.NAME.jaxhump-KIND-HOST-PID-RANDOM` beside `path` (same file system: renames are
    atomic), naming the process that owns it."""
    return path.with_name(f".{path.name}.jaxhump-{kind}-{_host()}-{os.getpid()}-"
                          f"{uuid.uuid4().hex[:8]}")


def clean_leftovers(path: Path) -> list[Path]:
    """Delete the temporary folders beside `path` left by dead processes of this host.

    Folders of live processes and of other hosts are left alone.
    """
    removed = []
    if not path.parent.is_dir():
        return removed
    for kind in ("new", "old"):
        prefix = f".{path.name}.jaxhump-{kind}-"
        for tmp in path.parent.glob(prefix + "*"):
            host, _, rest = tmp.name[len(prefix):].rpartition("-")[0].rpartition("-")
            if not tmp.is_dir() or tmp.is_symlink() or host != _host() or not rest.isdigit():
                continue
            if not _pid_alive(int(rest)):
                shutil.rmtree(tmp, ignore_errors=True)
                removed.append(tmp)
    return removed


# --------------------------------------------------------------------------- lock


def _host() -> str:
    return socket.gethostname()


def _lock_owner(lock: Path) -> dict:
    try:
        owner = json.loads(lock.read_text())
        return owner if isinstance(owner, dict) else {}
    except (OSError, ValueError):
        return {}


def _pid_alive(pid) -> bool:
    if not isinstance(pid, int) or pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True  # another user's live process
    return True


def _live_holder(lock: Path) -> str | None:
    """A description of the live holder of `lock`, or None when it is free or stale.

    A lock of another host cannot be checked and counts as live; an unreadable lock file
    (a kill while it was written) counts as stale.
    """
    if not lock.exists():
        return None
    owner = _lock_owner(lock)
    if not owner:
        return None
    text = f"pid {owner.get('pid')} on {owner.get('host')}"
    if owner.get("host") != _host():
        return f"{text} (another host: delete the lock file {str(lock)!r} if it is not running)"
    return text if _pid_alive(owner.get("pid")) else None


class StoreLock:
    """The lock of a store: a file created with O_CREAT | O_EXCL holding pid and host."""

    def __init__(self, store: Path):
        self.store = Path(store)
        self.held = False

    @property
    def file(self) -> Path:
        return self.store / _LOCK

    def acquire(self) -> "StoreLock":
        # The lock's text is written to a private file first and then linked into place:
        # the link fails when the lock exists (as O_CREAT | O_EXCL would), and a lock is never
        # seen empty by another run.
        tmp = self.file.with_name(f".lock.{os.getpid()}.{uuid.uuid4().hex[:8]}")
        try:
            tmp.write_text(json.dumps({"pid": os.getpid(), "host": _host()}))
        except OSError as err:
            raise SweepStoreError(f"cannot write the sweep store {_show(self.store)}: "
                                  f"{err.strerror} ({err.filename})") from None
        try:
            return self._link(tmp)
        finally:
            tmp.unlink(missing_ok=True)

    def _link(self, tmp: Path) -> "StoreLock":
        for _ in range(3):
            try:
                os.link(tmp, self.file)
            except FileExistsError:
                holder = _live_holder(self.file)
                if holder is not None:
                    raise SweepStoreBusyError(
                        f"{_show(self.store)} is being written by another run ({holder}); wait "
                        f"for it to finish or choose another output folder"
                    ) from None
                # A stale lock (its process is gone): move it aside, then try again. Two runs
                # may find it stale at once; the one that moved a fresh lock puts it back.
                stale = _lock_owner(self.file)
                aside = self.file.with_name(f"lock.stale-{os.getpid()}")
                try:
                    os.replace(self.file, aside)
                except FileNotFoundError:
                    continue
                moved = _lock_owner(aside)
                if moved != stale:
                    with contextlib.suppress(OSError):
                        os.link(aside, self.file)
                    aside.unlink(missing_ok=True)
                    raise SweepStoreBusyError(
                        f"{_show(self.store)} is being written by another run (pid "
                        f"{moved.get('pid')} on {moved.get('host')}); wait for it to finish or "
                        f"choose another output folder"
                    ) from None
                aside.unlink(missing_ok=True)
                continue
            except OSError as err:
                raise SweepStoreError(f"cannot write the sweep store {_show(self.store)}: "
                                      f"{err.strerror} ({err.filename})") from None
            self.held = True
            return self
        raise SweepStoreBusyError(f"{_show(self.store)}: could not take its lock {self.file}")

    def move(self, store: Path) -> None:
        """The store folder was renamed to `store` with the lock inside."""
        self.store = Path(store)

    def release(self) -> None:
        if self.held:
            with contextlib.suppress(FileNotFoundError):
                if _lock_owner(self.file).get("pid") == os.getpid():
                    os.unlink(self.file)
            self.held = False


# --------------------------------------------------------------------------- create, discard


def _store_attrs(job: dict, settings_attrs: dict | None = None) -> dict:
    description = {k: v for k, v in job.items() if k != "hash"}
    settings = job["settings"]
    solver = {
        "method": "RK4 fixed step" if settings["dt"] is not None else "Dopri8 adaptive",
        "dt_s": settings["dt"], "rtol": settings["rtol"], "atol": settings["atol"],
        "max_steps": settings["max_steps"], "max_humps": job["max_humps"],
    }
    return {
        **(settings_attrs or {}),
        "title": "jaxhump sweep",
        "jaxhump_sweep_version": STORE_VERSION,
        "jaxhump_version": job["jaxhump_version"],
        "vehicle": json.dumps(job["vehicle"], sort_keys=True),
        "road": json.dumps(job["road"], sort_keys=True),
        "solver": json.dumps(solver, sort_keys=True),
        "settings": json.dumps(settings, sort_keys=True),
        "sweep_hash": job["hash"],
        "sweep_job": json.dumps(description, sort_keys=True),
        "block_shape": list(job["block"]),
    }


def _metric_window(job: dict) -> str:
    """Where the store's metrics are taken, for their descriptions."""
    settings = job["settings"]
    if job["road"].get("kind") == "street":
        return {"passage": "over the passage (first wheel on to last wheel off the humps)",
                "passage+settle": "over the passage and the settling after it",
                "record": "over the whole record from rest"}[settings["window"]]
    return f"over t >= {settings['t_transient']:g} s (after the transient)"


def _write_metadata(path: Path, grid: SweepGrid, job: dict, block, attrs: dict | None) -> None:
    import dask.array as da
    import xarray as xr

    dims = grid.names
    coords = {name: (name, values, grid.axis_attrs(name)) for name, values in grid.axes.items()}
    data = {}
    where = _metric_window(job)
    for m in job["settings"]["metrics"]:
        data[m] = (dims, da.full(grid.shape, np.nan, chunks=block), metric_attrs(m, where))
    for name, (dtype, fill, unit, long_name) in EXTRA_VARS.items():
        data[name] = (dims, da.full(grid.shape, fill, dtype=dtype, chunks=block),
                      {"units": unit, "long_name": long_name})
    ds = xr.Dataset(data, coords=coords, attrs=_store_attrs(job, attrs))
    names = store_vars(job["settings"]["metrics"])
    encoding = {name: {"fill_value": _fill(name)} for name in names}
    ds.to_zarr(path, mode="w-", compute=False, consolidated=False, zarr_format=3,
               encoding=encoding)


def create_store(path: Path, grid: SweepGrid, job: dict, block,
                 attrs: dict | None = None) -> StoreLock | None:
    """Create the store at `path` (absent or an empty folder), locked for this run.

    `attrs` are added to the store's attributes (the vehicle's and road's fields).

    Returns:
        The held lock, or None when another run created the store first (open it instead).
    """
    import zarr

    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = _temp_name(path, "new")
        tmp.mkdir()
    except OSError as err:
        raise SweepStoreError(f"cannot create the sweep store {_show(path)}: {err.strerror} "
                              f"({err.filename})") from None
    try:
        _write_metadata(tmp, grid, job, block, attrs)
        book = zarr.open_group(tmp, mode="r+", zarr_format=3).require_group(_BOOK)
        book.attrs["about"] = ("jaxhump bookkeeping: chunks/ holds a SHA-256 record per stored "
                               "block, lock the pid and host of the run writing the store")
        (tmp / _RECORDS).mkdir()
        lock = StoreLock(tmp).acquire()
        _checkpoint("created")
        try:
            os.rename(tmp, path)  # onto an absent target or an empty folder, atomically
        except OSError:
            if path.is_dir() and any(path.iterdir()):
                shutil.rmtree(tmp, ignore_errors=True)
                return None  # another run was quicker
            raise
        lock.move(path)
        return lock
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def discard_store(path: Path) -> None:
    """Delete the sweep store at `path` (checked by `check_output`): rename it aside, delete."""
    lock = StoreLock(path).acquire()  # so that no run starts on it meanwhile
    trash = _temp_name(path, "old")
    os.rename(path, trash)
    lock.move(trash)
    # The lock goes last, so that a kill meanwhile leaves a folder the next run cleans.
    for entry in trash.iterdir():
        if entry.name == _BOOK:
            continue
        if entry.is_dir() and not entry.is_symlink():
            shutil.rmtree(entry)
        else:
            entry.unlink()
    shutil.rmtree(trash)


# --------------------------------------------------------------------------- blocks


def _grid_shape(job: dict) -> tuple[int, ...]:
    """The grid's shape, in the store's axis order (the recorded JSON sorts its keys, so the
    order is recorded apart, in "axes"; version 2 stores follow `AXES`)."""
    names = job.get("axes") or [name for name in AXES if name in job["grid"]]
    return tuple(len(job["grid"][name]) for name in names)


def _record_path(path: Path, index) -> Path:
    return path / _RECORDS / (".".join(str(int(i)) for i in index) + ".json")


def write_block(path: Path, grid: SweepGrid, block, index, res: dict, metrics,
                arrays: dict | None = None, redo: bool = False) -> None:
    """Write one computed block: its data, its checksum record, then its `done` flag.

    Args:
        res: per-lane results (padded lanes included), each shape (prod(block),).
        arrays: the store's zarr arrays by name (opened once by the caller), or None.
        redo: the block may be flagged as stored (it failed its check): unflag it first.
    """
    import zarr

    if arrays is None:
        group = zarr.open_group(path, mode="r+", zarr_format=3)
        arrays = {name: group[name] for name in store_vars(metrics)}
    sl = block_slices(grid.shape, block, index)
    keep = tuple(slice(0, s.stop - s.start) for s in sl)
    record = _record_path(path, index)
    if redo or record.exists():  # a block redone: unflag it before its data changes
        arrays["done"][sl] = False
        record.unlink(missing_ok=True)
    digests = {}
    for name in data_vars(metrics):
        values = np.asarray(res[name]).reshape(block)[keep].astype(_dtype(name))
        arrays[name][sl] = values
        digests[name] = _digest(values, name)
    _checkpoint("data")
    _write_atomic(record, json.dumps({"block": [int(i) for i in index], "sha256": digests},
                                     sort_keys=True))
    _checkpoint("record")
    arrays["done"][sl] = True


def _read_all(array, name, grid_shape, block, indices) -> tuple[np.ndarray, dict]:
    """The whole array, and {block index: error} for blocks whose chunks cannot be read."""
    try:
        return np.asarray(array[...]), {}
    except Exception:  # noqa: BLE001 - any codec error: fall back to block by block
        pass
    out = np.full(grid_shape, _fill(name), dtype=array.dtype)
    errors = {}
    for index in indices:
        sl = block_slices(grid_shape, block, index)
        try:
            out[sl] = array[sl]
        except Exception as err:  # noqa: BLE001
            errors[index] = f"{type(err).__name__}"
    return out, errors


def _read_record(path: Path, index, names) -> dict | str | None:
    """A block's checksums `{variable: sha256}`; None when there is no record; a reason
    (str) when the record cannot be read or is not a record of this store's variables."""
    try:
        text = _record_path(path, index).read_bytes()
    except FileNotFoundError:
        return None
    except OSError as err:
        return f"checksum record unreadable ({err.strerror})"
    try:
        digests = json.loads(text)["sha256"]  # bytes that are not UTF-8: a ValueError
    except (ValueError, KeyError, TypeError):
        return "checksum record unreadable"
    if not (isinstance(digests, dict) and all(isinstance(digests.get(n), str) for n in names)):
        return "checksum record malformed"
    return digests


def verify_store(path: Path, job: dict):
    """Check every block of the store against its checksum record (and its flags).

    A block is stored when its record is there and every variable's values hash to the
    recorded checksums: the record is written after the data and before the `done` flag,
    so a block whose flags were lost (a damaged `done` chunk, a kill after the record) is
    rebuilt from its verified data rather than recomputed.

    Returns:
        (good, bad, arrays, reflag): `good` a bool array over blocks (stored and verified);
        `bad` {block index: reason} for blocks that fail the check and were flagged, or
        recorded, as stored, or whose data cannot be read; `arrays` {name: numpy array} of
        every variable as read, `done` as it should be (True exactly on the good blocks);
        `reflag` the block indices whose stored `done` differs from that.
    """
    import itertools

    import zarr

    grid_shape = _grid_shape(job)
    block = tuple(job["block"])
    counts = block_counts(grid_shape, block)
    indices = list(itertools.product(*(range(n) for n in counts)))
    group = zarr.open_group(path, mode="r", zarr_format=3)
    names = data_vars(job["settings"]["metrics"])
    done, done_errors = _read_all(group["done"], "done", grid_shape, block, indices)
    done = done.astype(bool)
    arrays, unreadable = {}, {}
    for name in names:
        arrays[name], errors = _read_all(group[name], name, grid_shape, block, indices)
        for index, err in errors.items():
            unreadable.setdefault(index, f"{name} unreadable ({err})")
    good = np.zeros(counts, dtype=bool)
    bad, reflag = {}, []
    for index in indices:
        sl = block_slices(grid_shape, block, index)
        flags = done[sl]
        flagged = index in done_errors or bool(flags.any())
        record = _read_record(path, index, names)
        if index in unreadable:
            if flagged or record is not None:
                bad[index] = unreadable[index]
        elif isinstance(record, dict):
            wrong = [n for n in names if record[n] != _digest(arrays[n][sl], n)]
            if wrong:
                bad[index] = f"{', '.join(wrong)} do(es) not match the checksum"
            else:
                good[index] = True
        elif isinstance(record, str):
            bad[index] = record
        elif flagged:
            bad[index] = ("done flag unreadable" if index in done_errors
                          else "checksum record missing")
        if index in done_errors or np.any(flags != good[index]):
            reflag.append(index)
        done[sl] = good[index]
    arrays["done"] = done
    return good, bad, arrays, reflag


def describe_bad(bad: dict) -> str:
    """One line naming the bad blocks and why (at most five)."""
    items = [f"{'.'.join(map(str, k))} ({v})" for k, v in sorted(bad.items())]
    return "; ".join(items[:5]) + (f"; and {len(items) - 5} more" if len(items) > 5 else "")


# --------------------------------------------------------------------------- open


def diff_jobs(old: dict, new: dict) -> list[str]:
    out = []
    for key in sorted(set(old) | set(new)):
        a, b = old.get(key), new.get(key)
        if isinstance(a, dict) and isinstance(b, dict):
            out += [f"{key}.{k}" for k in sorted(set(a) | set(b)) if a.get(k) != b.get(k)]
        elif a != b:
            out.append(key)
    return out


def _open_unverified(path: Path):
    """(lazy Dataset, recorded job) of the store at `path`, its structure checked."""
    import xarray as xr

    if not path.exists():
        raise FileNotFoundError(f"sweep store {_show(path)} does not exist")
    if not path.is_dir():
        raise SweepStoreError(f"{_show(path)} is a file, not a sweep store folder")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # zarr's warnings about foreign files
            ds = xr.open_zarr(path, consolidated=False)
    except Exception as err:  # zarr raises several types for unreadable metadata
        raise SweepStoreError(
            f"{_show(path)} is not a readable zarr store ({type(err).__name__}: {err}); "
            f"choose another output folder or delete it"
        ) from None
    if "sweep_hash" not in ds.attrs or "sweep_job" not in ds.attrs:
        raise SweepStoreError(f"{_show(path)} is a zarr store but not a jaxhump sweep store")
    if ds.attrs.get("jaxhump_sweep_version") not in READABLE_VERSIONS:
        raise SweepStoreError(
            f"{_show(path)} has sweep store version {ds.attrs.get('jaxhump_sweep_version')!r}, "
            f"this jaxhump reads versions {list(READABLE_VERSIONS)}; use overwrite=True "
            f"(--overwrite) to discard it"
        )
    try:
        job = json.loads(ds.attrs["sweep_job"])
        grid = job["grid"]
        metrics = job["settings"]["metrics"]
    except (json.JSONDecodeError, KeyError, TypeError):
        raise SweepStoreError(
            f"{_show(path)}: the sweep description in its attributes is corrupt"
        ) from None
    missing = [v for v in store_vars(metrics) if v not in ds.variables]
    missing += [c for c in grid if c not in ds.coords]
    if missing:
        raise SweepStoreError(f"{_show(path)} is corrupt: variables {missing} are missing")
    block = tuple(job.get("block", ()))
    for name in store_vars(metrics):
        # A variable re-typed or re-chunked outside jaxhump would fail its checksums at
        # every resume, and be recomputed forever: refused instead.
        stored = np.dtype(ds[name].encoding.get("dtype", ds[name].dtype))
        chunks = tuple(ds[name].encoding.get("chunks") or ())
        if stored != _dtype(name) or chunks != block:
            raise SweepStoreError(
                f"{_show(path)} was changed outside jaxhump: its variable {name!r} is stored "
                f"as {stored} in chunks {chunks}, a sweep store holds {_dtype(name)} in "
                f"chunks {block} (the sweep's blocks); use overwrite=True (--overwrite) to "
                f"recompute it, or another output folder"
            )
    for name, values in grid.items():
        try:
            stored = np.asarray(ds[name].values, dtype=float)
        except Exception as err:
            raise SweepStoreError(
                f"{_show(path)} is corrupt: coordinate {name!r} unreadable ({err})"
            ) from None
        if stored.shape != (len(values),) or not np.array_equal(stored, np.asarray(values)):
            raise SweepStoreError(f"{_show(path)} is corrupt: coordinate {name!r} does not "
                                  f"match the grid recorded in its attributes")
    if not (path / _RECORDS).is_dir():
        raise SweepStoreError(f"{_show(path)} is corrupt: its folder {_RECORDS}/ is missing")
    return ds, job


def open_sweep(store, *, verify: bool = True) -> "xarray.Dataset":  # noqa: F821
    """Open a sweep store (complete or still being written) as an xarray Dataset.

    Points whose `done` is False are not computed yet (their metrics are NaN); points with
    `solver_ok` False failed (metrics NaN) and are listed by the sweep's summary. Every
    block is checked against its SHA-256 record (`done` is set from that check, so lost
    flags are rebuilt); a block that fails (a chunk file deleted, truncated, overwritten, a
    record damaged) is never read as data: its points get
    `done = False`, NaN metrics and `solver_ok = False`, the attribute `bad_chunks` names
    it and a `RuntimeWarning` is issued (running the sweep again recomputes it). A store of
    version 2 is read with its `rms_acc` under the registry's name `rms_body_acc` (a
    `UserWarning` and `attrs["renamed_metrics"]` say so).

    Args:
        store: the store's folder.
        verify: check the blocks (reads the whole store once); False opens it lazily
            without the check.

    Returns:
        The Dataset: lazy (dask) when every block passes or `verify` is False, in memory
        otherwise. `attrs["bad_chunks"]` lists the failed blocks as "I.J.K.L (reason)".

    Raises:
        FileNotFoundError: no store at `store`.
        SweepStoreError: the folder is not a readable jaxhump sweep store.

    Example:
        >>> ds = jaxhump.open_sweep("sweep.zarr")  # doctest: +SKIP
        >>> ds.rms_body_acc.where(ds.done).sel(width=1.0, duty=0.5).plot()  # doctest: +SKIP
    """
    path = Path(store)
    ds, job = _open_unverified(path)
    if not verify:
        return _renamed(ds, path)
    good, bad, arrays, reflag = verify_store(path, job)
    ds.attrs["bad_chunks"] = [f"{'.'.join(map(str, k))} ({v})" for k, v in sorted(bad.items())]
    if not bad and not reflag:
        return _renamed(ds, path)
    if bad:
        warnings.warn(f"sweep store {_show(path)}: {len(bad)} block(s) fail their checksum "
                      f"check and are masked (done = False): {describe_bad(bad)}; run the "
                      f"sweep again to recompute them", RuntimeWarning, stacklevel=2)
    grid_shape = _grid_shape(job)
    block = tuple(job["block"])
    for index in bad:
        sl = block_slices(grid_shape, block, index)
        for name in arrays:
            arrays[name][sl] = _fill(name)
    for name, values in arrays.items():
        ds[name] = ds[name].copy(data=values)
    return _renamed(ds, path)


def _renamed(ds, path: Path):
    """A store of an older version with its metrics under the registry's names."""
    if ds.attrs.get("jaxhump_sweep_version") == STORE_VERSION:
        return ds
    old = {k: v for k, v in LEGACY_METRICS.items() if k in ds.data_vars}
    if not old:
        return ds
    note = ", ".join(f"{k} read as {v}" for k, v in old.items())
    warnings.warn(f"sweep store {_show(path)} has version {ds.attrs['jaxhump_sweep_version']}: "
                  f"{note} (the metric registry's name of the same quantity); it can be read "
                  f"but not resumed", UserWarning, stacklevel=3)
    ds = ds.rename(old)
    ds.attrs["renamed_metrics"] = note
    return ds


def open_for_resume(path: Path, job: dict):
    """Open an existing store for `job`, locked for this run.

    Returns:
        (lock, good, bad): the held lock, a bool array over blocks (stored and verified),
        {block index: reason} for blocks to recompute that were flagged as stored.
    """
    ds, old = _open_unverified(path)
    version = ds.attrs.get("jaxhump_sweep_version")
    if version != STORE_VERSION:
        raise SweepStoreError(
            f"{_show(path)} is a sweep store of version {version} (an older jaxhump's); "
            f"open_sweep reads it, but it cannot be resumed: use overwrite=True (--overwrite) "
            f"to recompute it, or another output folder"
        )
    if ds.attrs["sweep_hash"] != job["hash"]:
        new = {k: v for k, v in job.items() if k != "hash"}
        differ = diff_jobs(old, new)
        raise SweepStoreError(
            f"{_show(path)} holds a sweep of another grid or other settings (they differ in: "
            f"{', '.join(differ) or 'the recorded hash'}); results would be mixed. Use another "
            f"output folder, or overwrite=True (--overwrite) to discard the stored results"
        )
    lock = StoreLock(path).acquire()
    try:
        good, bad, arrays, reflag = verify_store(path, job)
        if reflag:  # flags lost or left behind: set them from the verified data
            import zarr

            done = zarr.open_group(path, mode="r+", zarr_format=3)["done"]
            grid_shape, block = _grid_shape(job), tuple(job["block"])
            for index in reflag:
                sl = block_slices(grid_shape, block, index)
                done[sl] = arrays["done"][sl]
    except BaseException:
        lock.release()
        raise
    return lock, good, bad
