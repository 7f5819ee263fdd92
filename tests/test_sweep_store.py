"""The sweep store attacked: damaged chunks, overwrite of the wrong folder, two runs at once,
kills at the worst instants, and the bad inputs of the command line.

Every resumed or repaired store is compared bit for bit with an uninterrupted run of the same
sweep, its checksum records included.
"""

import json
import os
import random
import shutil
import signal
import socket
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

import jaxhump
from jaxhump.cli import main as cli_main
from jaxhump.sweep import store as _sweep_store

SETTINGS = jaxhump.SweepSettings(t_end=0.4, t_transient=0.2, dt_save=2e-3, dt=1e-3)
CHUNK = 4
KW = dict(settings=SETTINGS, chunk_size=CHUNK, workers=0, progress=False)
VARS = ("rms_body_acc", "p2p_disp", "solver_ok", "solver_result", "num_steps", "done")
# The same sweep from the command line (same grid, settings and chunks: the same store).
CLI_ARGS = ["sweep", "--speed", "45,50,55,60", "--width", "0.9,1.1", "--duty", "0.5",
            "--height", "0.01,0.02", "--t-end", "0.4", "--t-transient", "0.2", "--dt-save",
            "0.002", "--dt", "0.001", "--chunk-size", "4", "--workers", "0", "--no-plot",
            "--no-progress"]


def grid():
    return jaxhump.SweepGrid(speed=[45.0, 50.0, 55.0, 60.0], width=[0.9, 1.1], duty=0.5,
                             height=[0.01, 0.02])


def load(store):
    return xr.open_zarr(store, consolidated=False).load()


def records(store):
    folder = Path(store) / "_jaxhump" / "chunks"
    return {p.name: p.read_text() for p in sorted(folder.glob("*.json"))}


def assert_identical(store, ref):
    a, b = load(store), load(ref)
    for name in VARS:
        np.testing.assert_array_equal(a[name].values, b[name].values, err_msg=name)
    assert a.attrs == b.attrs
    assert records(store) == records(ref)
    assert not (Path(store) / "_jaxhump" / "lock").exists()


def chunk_file(store, var, index):
    return Path(store) / var / "c" / "/".join(map(str, index))


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    store = tmp_path_factory.mktemp("ref") / "reference.zarr"
    summary = jaxhump.run_sweep(grid(), store, **KW)
    assert summary.complete and summary.n_chunks == 4 and summary.block_shape == (1, 2, 1, 2)
    return store


@pytest.fixture
def copy(reference, tmp_path):
    store = tmp_path / "s.zarr"
    shutil.copytree(reference, store)
    return store


# ------------------------------------------------------------------ what a store carries


def test_store_carries_schema_version_units_and_the_settings_that_made_it(reference):
    ds = jaxhump.open_sweep(reference)
    assert ds.attrs["jaxhump_sweep_version"] == _sweep_store.STORE_VERSION
    assert ds.attrs["jaxhump_version"] == jaxhump.__version__
    assert json.loads(ds.attrs["vehicle"])["m_b"] == float(jaxhump.Vehicle().m_b)
    assert "corner_width" in json.loads(ds.attrs["road"])
    solver = json.loads(ds.attrs["solver"])
    assert solver["method"] == "RK4 fixed step" and solver["dt_s"] == 1e-3
    assert ds.attrs["bad_chunks"] == []
    for name in list(ds.data_vars) + list(ds.coords):
        assert ds[name].attrs["units"] and ds[name].attrs["long_name"], name
    assert set(records(reference)) == {"0.0.0.0.json", "1.0.0.0.json", "2.0.0.0.json",
                                       "3.0.0.0.json"}


# ------------------------------------------------------------------ damaged chunks


def _damage(store, how):
    """Damage block (1, 0, 0, 0); return the variable hit."""
    target = chunk_file(store, "rms_body_acc", (1, 0, 0, 0))
    if how == "deleted":
        target.unlink()
    elif how == "truncated":
        target.write_bytes(target.read_bytes()[:7])
    elif how == "garbage":
        target.write_bytes(os.urandom(len(target.read_bytes())))
    elif how == "swapped":  # valid data of another block: only the checksum can tell
        target.write_bytes(chunk_file(store, "rms_body_acc", (2, 0, 0, 0)).read_bytes())
    elif how == "num_steps":  # valid data written behind the sweep's back
        import zarr

        zarr.open_array(Path(store) / "num_steps", mode="r+")[1:2] = 7
    elif how == "record deleted":
        (Path(store) / "_jaxhump" / "chunks" / "1.0.0.0.json").unlink()
    elif how == "record garbage":
        (Path(store) / "_jaxhump" / "chunks" / "1.0.0.0.json").write_text("{garbage")


DAMAGES = ["deleted", "truncated", "garbage", "swapped", "num_steps", "record deleted",
           "record garbage"]


@pytest.mark.parametrize("how", DAMAGES)
def test_damaged_chunk_is_reported_by_open_sweep_and_repaired_by_resume(copy, reference, how,
                                                                        tmp_path):
    _damage(copy, how)
    with pytest.warns(RuntimeWarning, match=r"1 block\(s\) fail their checksum check"):
        ds = jaxhump.open_sweep(copy)
    assert len(ds.attrs["bad_chunks"]) == 1 and ds.attrs["bad_chunks"][0].startswith("1.0.0.0")
    ref = load(reference)
    bad = ds.isel(speed=1)
    assert not bad["done"].any() and np.isnan(bad["rms_body_acc"]).all()
    assert not bad["solver_ok"].any()
    # Everything else reads as stored.
    others = ds.drop_isel(speed=1)
    for name in VARS:
        np.testing.assert_array_equal(others[name].values, ref.drop_isel(speed=1)[name].values)
    if how == "deleted":  # the map of a damaged store is drawn, the bad block blank
        with pytest.warns(RuntimeWarning, match="checksum"):
            jaxhump.plot_sweep_maps(copy, v_min=48.0, v_limit=57.0, out=tmp_path / "m.png")
        assert (tmp_path / "m.png").stat().st_size > 0

    with pytest.warns(RuntimeWarning, match=r"1 stored chunk\(s\).*recomputed: 1\.0\.0\.0"):
        summary = jaxhump.run_sweep(grid(), copy, **KW)
    assert summary.computed == [(1, 0, 0, 0)] and list(summary.repaired) == [(1, 0, 0, 0)]
    assert summary.skipped == 3 and summary.complete
    assert_identical(copy, reference)
    assert jaxhump.open_sweep(copy).attrs["bad_chunks"] == []


def test_cli_reports_repaired_chunks(copy, reference, capsys):
    _damage(copy, "garbage")
    assert cli_main(CLI_ARGS + ["--out", str(copy)]) == 0
    out = capsys.readouterr().out
    assert "1 stored chunk(s) failed their checksum check and were recomputed: 1.0.0.0" in out
    assert "1 chunk(s) computed, 3 already stored" in out
    assert_identical(copy, reference)


@pytest.mark.parametrize("how", ["garbage", "truncated", "deleted"])
def test_a_damaged_done_chunk_is_rebuilt_from_the_verified_data(copy, reference, how):
    # The flags are bookkeeping: the checksum records prove which blocks are stored.
    target = chunk_file(copy, "done", (1, 0, 0, 0))
    if how == "garbage":
        target.write_bytes(os.urandom(len(target.read_bytes())))
    elif how == "truncated":
        target.write_bytes(target.read_bytes()[:3])
    else:
        target.unlink()
    ds = jaxhump.open_sweep(copy)
    assert ds.attrs["bad_chunks"] == [] and ds["done"].values.all()
    summary = jaxhump.run_sweep(grid(), copy, **KW)
    assert summary.computed == [] and summary.skipped == 4 and summary.repaired == {}
    assert_identical(copy, reference)


@pytest.mark.parametrize("record", ['{"sha256": [1, 2]}', '[]', '{"sha256": {"rms_body_acc": 5}}',
                                    '{"block": [1, 0, 0, 0]}', '"text"', '\x00\xff'])
def test_a_malformed_checksum_record_marks_its_block_for_recomputing(copy, reference, record):
    path = Path(copy) / "_jaxhump" / "chunks" / "1.0.0.0.json"
    path.write_bytes(record.encode("latin-1"))
    with pytest.warns(RuntimeWarning, match=r"1\.0\.0\.0 \(checksum record"):
        ds = jaxhump.open_sweep(copy)
    assert not ds.isel(speed=1)["done"].any()
    with pytest.warns(RuntimeWarning, match=r"recomputed: 1\.0\.0\.0"):
        summary = jaxhump.run_sweep(grid(), copy, **KW)
    assert summary.computed == [(1, 0, 0, 0)] and summary.complete
    assert_identical(copy, reference)


@pytest.mark.parametrize("change", ["dtype", "chunks"])
def test_a_variable_retyped_or_rechunked_outside_jaxhump_is_refused(copy, change):
    meta = Path(copy) / "rms_body_acc" / "zarr.json"
    data = json.loads(meta.read_text())
    if change == "dtype":
        data["data_type"] = "float32"
        data["fill_value"] = "NaN"
    else:
        data["chunk_grid"]["configuration"]["chunk_shape"] = [2, 2, 1, 2]
    meta.write_text(json.dumps(data))
    for call in (lambda: jaxhump.open_sweep(copy), lambda: jaxhump.run_sweep(grid(), copy, **KW)):
        with pytest.raises(jaxhump.SweepStoreError,
                           match=r"changed outside jaxhump: its variable 'rms_body_acc'"):
            call()
    assert cli_main(CLI_ARGS + ["--out", str(copy)]) == 2


def test_overwrite_refuses_a_store_with_a_users_file_deep_inside(copy):
    for where in ("rms_body_acc/c/notes.txt", "_jaxhump/chunks/mine.csv", "speed/notes"):
        path = Path(copy) / where
        path.write_text("mine")
        with pytest.raises(jaxhump.SweepStoreError, match=f"it holds {where}"):
            jaxhump.run_sweep(grid(), copy, overwrite=True, **KW)
        assert path.read_text() == "mine"
        path.unlink()


# ------------------------------------------------------------------ overwrite


def test_overwrite_refuses_a_folder_that_is_not_a_store_and_leaves_it_intact(tmp_path, capsys,
                                                                              monkeypatch):
    folder = tmp_path / "v"
    (folder / "sub").mkdir(parents=True)
    (folder / "a.txt").write_text("x")
    with pytest.raises(jaxhump.SweepStoreError,
                       match=r"not a jaxhump sweep store \(it holds a\.txt, sub/\)"):
        jaxhump.run_sweep(grid(), folder, overwrite=True, **KW)
    assert cli_main(CLI_ARGS + ["--out", str(folder), "--overwrite"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "not a jaxhump sweep store" in err
    assert sorted(p.name for p in folder.iterdir()) == ["a.txt", "sub"]
    assert (folder / "a.txt").read_text() == "x"

    monkeypatch.chdir(folder)
    for out, words in ((".", "is the working folder"), ("..", "holds the working folder"),
                       (str(folder), "is the working folder")):
        assert cli_main(CLI_ARGS + ["--out", out, "--overwrite"]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and words in err, err
    assert sorted(p.name for p in folder.iterdir()) == ["a.txt", "sub"]


def test_overwrite_refuses_a_store_holding_other_files(copy):
    (copy / "notes.txt").write_text("mine")
    xr.Dataset({"x": ("i", np.arange(3.0))}).to_zarr(copy / "mine.zarr", consolidated=False)
    with pytest.raises(jaxhump.SweepStoreError, match=r"it holds mine\.zarr/, notes\.txt"):
        jaxhump.run_sweep(grid(), copy, overwrite=True, **KW)
    assert (copy / "notes.txt").read_text() == "mine"
    assert (copy / "mine.zarr" / "zarr.json").is_file()


def test_overwrite_replaces_a_store_and_leftovers_of_dead_runs_are_cleaned(copy, reference):
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True).stdout.strip()
    host = socket.gethostname()
    dead_tmp = copy.with_name(f".s.zarr.jaxhump-new-{host}-{dead}-0badf00d")
    live_tmp = copy.with_name(f".s.zarr.jaxhump-old-{host}-{os.getpid()}-0badf00d")
    for tmp in (dead_tmp, live_tmp):
        (tmp / "rms_body_acc").mkdir(parents=True)
    other = copy.with_name("unrelated")
    other.mkdir()
    summary = jaxhump.run_sweep(grid(), copy, overwrite=True, **KW)
    assert summary.skipped == 0 and len(summary.computed) == 4
    assert_identical(copy, reference)
    assert not dead_tmp.exists()  # a dead process's leftover
    assert live_tmp.exists() and other.exists()  # a live process's, and not ours at all
    assert sorted(p.name for p in copy.parent.iterdir()) == sorted(
        ["s.zarr", live_tmp.name, "unrelated"])


# ------------------------------------------------------------------ lock


def test_a_store_being_written_by_another_run_is_refused_and_a_stale_lock_taken_over(
        copy, reference, capsys):
    lock = copy / "_jaxhump" / "lock"
    sleeper = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(120)"])
    try:
        lock.write_text(json.dumps({"pid": sleeper.pid, "host": socket.gethostname()}))
        _damage(copy, "deleted")
        with pytest.raises(jaxhump.SweepStoreBusyError, match=f"pid {sleeper.pid} on"):
            jaxhump.run_sweep(grid(), copy, **KW)
        with pytest.raises(jaxhump.SweepStoreBusyError):
            jaxhump.run_sweep(grid(), copy, overwrite=True, **KW)
        assert cli_main(CLI_ARGS + ["--out", str(copy)]) == 1
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "being written by another run" in err
        assert lock.exists()
    finally:
        sleeper.kill()
        sleeper.wait()
    lock.write_text(json.dumps({"pid": sleeper.pid, "host": "elsewhere.example"}))
    with pytest.raises(jaxhump.SweepStoreBusyError, match="another host"):
        jaxhump.run_sweep(grid(), copy, **KW)
    # The same pid on this host, now dead: the lock is stale and taken over.
    lock.write_text(json.dumps({"pid": sleeper.pid, "host": socket.gethostname()}))
    with pytest.warns(RuntimeWarning, match="recomputed"):
        summary = jaxhump.run_sweep(grid(), copy, **KW)
    assert summary.computed == [(1, 0, 0, 0)]
    assert_identical(copy, reference)


def test_two_runs_creating_one_store_at_once_one_computes_the_other_is_refused(
        reference, tmp_path, monkeypatch):
    store = tmp_path / "s.zarr"
    sleeper = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(120)"])

    def other_run_is_quicker(stage):
        # While this run's new store waits to be renamed into place, another run's arrives.
        if stage == "created" and not store.exists():
            shutil.copytree(reference, store)
            (store / "_jaxhump" / "lock").write_text(
                json.dumps({"pid": sleeper.pid, "host": socket.gethostname()}))

    monkeypatch.setattr(_sweep_store, "_checkpoint", other_run_is_quicker)
    try:
        with pytest.raises(jaxhump.SweepStoreBusyError, match=f"pid {sleeper.pid}"):
            jaxhump.run_sweep(grid(), store, **KW)
    finally:
        sleeper.kill()
        sleeper.wait()
    assert [p.name for p in tmp_path.iterdir()] == ["s.zarr"]  # this run's copy is gone
    (store / "_jaxhump" / "lock").unlink()
    assert_identical(store, reference)


# ------------------------------------------------------------------ bad input, one line


@pytest.mark.parametrize("extra, code, words", [
    ([], 2, "speed: the grid needs speeds"),
    (["--speed", "40:60:1e-9"], 2, "holds 2e+10 values"),
    (["--speed", "40:60:0.001", "--width", "0.5:1.5:0.0001"], 2, "holds 4e+08 points"),
    (["--speed", "50", "--scheduler", "tcp://127.0.0.1:1"], 1, "cannot reach the Dask"),
    (["--speed", "50", "--scheduler", "nowhere"], 2, "is not an address like"),
])
def test_bad_sweep_input_is_one_line_before_any_work(tmp_path, capsys, extra, code, words):
    args = [a for a in CLI_ARGS if a not in ("45,50,55,60",)]
    args.remove("--speed")
    out = tmp_path / "s.zarr"
    traces = jaxhump.sweep.engine.trace_count()
    assert cli_main(args + extra + ["--out", str(out)]) == code
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and words in err, err
    assert jaxhump.sweep.engine.trace_count() == traces
    assert list(tmp_path.iterdir()) == []  # no store, no leftover


def test_bad_out_paths_are_one_line_before_any_work(tmp_path, capsys, monkeypatch):
    afile = tmp_path / "f"
    afile.write_text("x")
    cases = [(afile, "is a file"), (afile / "s.zarr", "lies under")]
    if os.geteuid() != 0:  # permissions do not bind root
        ro = tmp_path / "ro"
        ro.mkdir()
        ro.chmod(0o555)
        cases.append((ro / "s.zarr", "Permission denied"))
    traces = jaxhump.sweep.engine.trace_count()
    for out, words in cases:
        assert cli_main(CLI_ARGS + ["--out", str(out)]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and words in err, err
    if os.geteuid() == 0:  # as root, a folder that refuses new entries is simulated
        def refused(self, *args, **kwargs):
            raise PermissionError(13, "Permission denied", str(self))

        monkeypatch.setattr(Path, "mkdir", refused)
        assert cli_main(CLI_ARGS + ["--out", str(tmp_path / "ro" / "s.zarr")]) == 2
        monkeypatch.undo()
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "cannot create the sweep store" in err, err
        assert "Permission denied" in err
    with_plot = [a for a in CLI_ARGS if a != "--no-plot"]
    assert cli_main(with_plot + ["--out", str(tmp_path / "s.zarr"), "--plot",
                                 str(afile / "m.png")]) == 2
    assert "lies under" in capsys.readouterr().err
    assert jaxhump.sweep.engine.trace_count() == traces
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        ["f"] + (["ro"] if os.geteuid() != 0 else []))


def test_the_map_is_an_output_like_any_other(reference, tmp_path, capsys):
    # Checked before the sweep: a wrong extension, and a file of the user's under its name.
    with_plot = [a for a in CLI_ARGS if a != "--no-plot"]
    store, png = tmp_path / "s.zarr", tmp_path / "map.png"
    traces = jaxhump.sweep.engine.trace_count()
    assert cli_main(with_plot + ["--out", str(store), "--plot", str(tmp_path / "m.jpg")]) == 2
    assert "the map is a PNG file" in capsys.readouterr().err
    png.write_text("mine")
    assert cli_main(with_plot + ["--out", str(store), "--plot", str(png)]) == 2
    assert "'map.png' there was not written by jaxhump" in capsys.readouterr().err
    assert png.read_text() == "mine" and not store.exists()
    assert jaxhump.sweep.engine.trace_count() == traces
    # Its own map is replaced by the next run, and no staging folder is left beside it.
    png.unlink()
    shutil.copytree(reference, store)
    for _ in range(2):
        assert cli_main(with_plot + ["--out", str(store), "--plot", str(png)]) == 0
        assert png.read_bytes()[:4] == b"\x89PNG"
    assert sorted(p.name for p in tmp_path.iterdir()) == [".jaxhump-outputs.json", "map.png",
                                                          "s.zarr"]


# ------------------------------------------------------------------ kills

KILLED = textwrap.dedent("""
    import os, random, signal, sys, threading, time
    stage, nth = sys.argv[1], int(sys.argv[2])
    from jaxhump.sweep import store as _sweep_store
    import zarr.storage._local as local
    seen = {}

    def kill_later(seed):
        # SIGKILL at a random instant of the sweep, from a thread of its own.
        delay = random.Random(seed).uniform(0.0, 2.0)
        threading.Timer(delay, os.kill, (os.getpid(), signal.SIGKILL)).start()

    def stop(name):
        seen[name] = seen.get(name, 0) + 1
        print(f"AT {name} {seen[name]}", flush=True)
        if stage == "random" and name == "created":
            kill_later(nth)
        if name == stage and seen[name] == nth:
            print("PAUSED", flush=True)
            time.sleep(600)

    _sweep_store._checkpoint = stop
    put = local._put

    def slow_put(path, value, exclusive=False):
        # A kill while zarr writes a done flag: half the bytes are in its temporary file.
        if "/done/c/" in str(path):
            stop("flag-half")
            if stage == "flag" and seen.get("flag-half") == nth:
                data = bytes(value.as_buffer_like())
                path.parent.mkdir(parents=True, exist_ok=True)
                with open(str(path) + ".deadbeef.partial", "wb") as f:
                    f.write(data[: len(data) // 2])
                    f.flush()
                print("PAUSED", flush=True)
                time.sleep(600)
        return put(path, value, exclusive)

    local._put = slow_put
    from jaxhump.cli import main
    sys.exit(main(sys.argv[3:]))
""")

KILLS = [
    ("created", 1),  # the new store is written, not yet renamed into place
    ("data", 2),  # the second block's data is written, its record not
    ("record", 2),  # the second block's record is written, its flag not
    ("flag", 2),  # in the middle of writing the second block's flag (zarr's write)
    ("random", random.randrange(2**31)),  # SIGKILL at a random instant (the seed)
]


@pytest.fixture(scope="module")
def killed_runs(tmp_path_factory):
    """One sweep subprocess per kill, all started at once (each stops at its instant)."""
    runs = {}
    for stage, nth in KILLS:
        folder = tmp_path_factory.mktemp(f"kill_{stage}")
        store = folder / "s.zarr"
        proc = subprocess.Popen([sys.executable, "-c", KILLED, stage, str(nth)] + CLI_ARGS
                                + ["--out", str(store)], stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True)
        runs[stage] = (proc, folder, store, nth)
    yield runs
    for proc, *_ in runs.values():
        if proc.poll() is None:
            proc.kill()
        proc.wait()
        proc.stdout.close()
        proc.stderr.close()


def _wait_for(proc, word, timeout=600.0):
    t0 = time.monotonic()
    lines = []
    while time.monotonic() - t0 < timeout:
        line = proc.stdout.readline()
        if not line:
            break
        lines.append(line)
        if line.startswith(word):
            return lines
    proc.kill()
    raise AssertionError(f"no {word!r} from the sweep: {lines} {proc.stderr.read()[-2000:]}")


@pytest.mark.parametrize("stage", [k[0] for k in KILLS])
def test_a_sweep_killed_at_any_instant_resumes_to_the_uninterrupted_store(
        reference, killed_runs, stage):
    proc, folder, store, nth = killed_runs[stage]
    if stage == "random":
        proc.wait(timeout=600)
        assert proc.returncode in (0, -signal.SIGKILL), proc.stderr.read()[-2000:]
    else:
        _wait_for(proc, "PAUSED")
        if stage != "created":  # the paused run holds the store
            with pytest.raises(jaxhump.SweepStoreBusyError, match=f"pid {proc.pid}"):
                jaxhump.run_sweep(grid(), store, **KW)
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    if stage == "created":
        assert not store.exists()  # nothing at the target, only a temporary folder beside
        assert [p.name.split("-")[1] for p in folder.iterdir()] == ["new"]
    # A kill leaves no bad chunk, only chunks not done: nothing to report.
    ds = jaxhump.open_sweep(store) if store.exists() else None
    assert ds is None or ds.attrs["bad_chunks"] == []
    done_before = 0 if ds is None else int(ds["done"].sum()) // CHUNK
    summary = jaxhump.run_sweep(grid(), store, **KW)
    assert summary.repaired == {} and summary.complete, f"seed {nth}"
    assert summary.skipped == done_before
    if stage == "data":
        assert done_before == 1 and summary.computed[0] == (1, 0, 0, 0)
    if stage in ("record", "flag"):  # the block's data is verified by its record: kept
        assert done_before == 2 and (1, 0, 0, 0) not in summary.computed
    assert_identical(store, reference)
    assert [p.name for p in folder.iterdir()] == ["s.zarr"]  # leftovers cleaned
