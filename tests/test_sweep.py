"""Sweeps in one process: grid input, stored results, resuming, stores refused, maps, CLI.

The metrics are checked against `jaxhump.simulate`, an independent path (one run per point,
its own compiled call), at the same fixed RK4 step.
"""

import json
import shutil

import numpy as np
import pytest
import xarray as xr

import jaxhump
from jaxhump.cli import main as cli_main
from jaxhump.sweep import engine as _sweep

SETTINGS = jaxhump.SweepSettings(t_end=0.4, t_transient=0.2, dt_save=2e-3, dt=1e-3)
CHUNK = 4


def small_grid(**kw):
    spec = dict(speed=[45.0, 50.0, 55.0, 60.0], width=[0.9, 1.1], duty=0.5, height=[0.01, 0.02])
    spec.update(kw)
    return jaxhump.SweepGrid(**spec)


def load(store):
    return xr.open_zarr(store, consolidated=False).load()


def assert_same_results(a, b):
    for name in ("rms_body_acc", "p2p_disp", "solver_ok", "solver_result", "num_steps", "done"):
        np.testing.assert_array_equal(a[name].values, b[name].values, err_msg=name)


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    store = tmp_path_factory.mktemp("sweep") / "reference.zarr"
    summary = jaxhump.run_sweep(small_grid(), store, settings=SETTINGS, chunk_size=CHUNK,
                                workers=0, progress=False)
    return store, summary


# ------------------------------------------------------------------ grid and settings


def test_grid_specs_give_the_stated_values():
    grid = jaxhump.SweepGrid(speed="45:47:0.5", width={"start": 0.8, "stop": 1.2, "num": 3},
                             duty="0.55,0.45", height=0.02)
    np.testing.assert_allclose(grid.axes["speed"], [45.0, 45.5, 46.0, 46.5, 47.0])
    np.testing.assert_allclose(grid.axes["width"], [0.8, 1.0, 1.2])
    np.testing.assert_allclose(grid.axes["duty"], [0.45, 0.55])  # sorted
    assert grid.shape == (5, 3, 2, 1) and grid.size == 30
    # Axes not given take the road's values; A and sigma become axes only when given.
    road = jaxhump.Street.seed_from_width_duty(1.2, 0.4, h=0.03)
    grid = jaxhump.SweepGrid(speed=[50.0], road=road, A=[0.0, 0.001])
    assert grid.names == ("speed", "width", "duty", "height", "A")
    np.testing.assert_allclose([grid.axes[k][0] for k in ("width", "duty", "height")],
                               [1.2, 0.4, 0.03])


def test_block_shape_covers_the_grid_with_fixed_size_blocks():
    assert _sweep.block_shape((126, 3, 3, 2), 64) == (3, 3, 3, 2)  # trailing axes whole
    assert _sweep.block_shape((4, 2, 1, 2), 4) == (1, 2, 1, 2)
    assert _sweep.block_shape((3, 1, 1, 1), 100) == (3, 1, 1, 1)
    for shape, size in [((7, 5, 3, 2), 10), ((10, 10, 1, 1), 7)]:
        assert int(np.prod(_sweep.block_shape(shape, size))) <= size


@pytest.mark.parametrize("kw, words", [
    (dict(speed=[]), "speed: empty"),
    (dict(speed="50:40:1"), "bounds reversed"),
    (dict(speed={"start": 40, "stop": 50}), "one of 'step' or 'num'"),
    (dict(speed={"start": 40, "stop": 50, "step": 0}), "step = 0"),
    (dict(speed=[-5.0, 50.0]), "speed = -5"),
    (dict(speed=[float("nan")]), "speed = nan"),
    (dict(speed=[50.0], duty=[0.5, 1.0]), "duty = 1"),
    (dict(speed=[50.0], width=0.0), "width = 0"),
    (dict(speed=[50.0, 50.0]), "given twice"),
    (dict(speed="4x:50:1"), "START:STOP:STEP"),
    (dict(speed=None), "needs speeds"),
])
def test_bad_grid_is_refused_with_the_field_named(kw, words):
    with pytest.raises(ValueError, match=words.replace("(", r"\(").replace("'", "'")):
        jaxhump.SweepGrid(**kw)


def test_unknown_axis_is_refused():
    with pytest.raises(ValueError, match="unknown grid axis"):
        jaxhump.SweepGrid.from_dict({"speed": 50.0, "mass": 1000.0})


@pytest.mark.parametrize("kw, words", [
    (dict(t_transient=0.5, t_end=0.4), "t_transient = 0.5"),
    (dict(dt_save=0.0), "dt_save = 0"),
    (dict(dt=-1e-3), "dt = -0.001"),
    (dict(metrics=("rms_body_acc", "jerk")), "metric 'jerk'"),
    (dict(metrics=()), "metrics: empty"),
    (dict(x0="rest"), "x0 = 'rest'"),
    (dict(max_steps=2.5), "max_steps"),
])
def test_bad_settings_are_refused(kw, words):
    with pytest.raises(ValueError, match=words):
        jaxhump.SweepSettings(**kw)


def test_bad_run_arguments_raise_before_anything_compiles(tmp_path):
    traces = _sweep.trace_count()
    for kw, words in [(dict(chunk_size=0), "chunk_size = 0"), (dict(workers=-1), "workers = -1"),
                      (dict(max_chunks=0), "max_chunks = 0")]:
        with pytest.raises(ValueError, match=words):
            jaxhump.run_sweep(small_grid(), tmp_path / "s.zarr", settings=SETTINGS,
                              progress=False, **kw)
    with pytest.raises(ValueError, match="corner_width"):
        jaxhump.run_sweep(small_grid(), tmp_path / "s.zarr", settings=SETTINGS, progress=False,
                          road=jaxhump.Street.seed(corner_width=0.12), workers=0)
    assert not (tmp_path / "s.zarr").exists()
    assert _sweep.trace_count() == traces


def test_config_file(tmp_path):
    cfg = tmp_path / "sweep.toml"
    cfg.write_text('[grid]\nspeed = {start = 40, stop = 50, step = 5}\nwidth = [0.9, 1.0]\n'
                   '[sweep]\nt_end = 1.0\nchunk_size = 8\n[road]\nA = 0.001\n')
    data = jaxhump.load_sweep_config(cfg)
    grid = jaxhump.SweepGrid.from_dict(data["grid"])
    assert grid.shape == (3, 2, 1, 1) and data["sweep"]["chunk_size"] == 8
    assert data["road"] == {"A": 0.001} and data["vehicle"] == {}
    with pytest.raises(FileNotFoundError, match="does not exist"):
        jaxhump.load_sweep_config(tmp_path / "missing.toml")
    cfg.write_text("[grid]\nspeed = 50\n[solver]\nrtol = 1e-6\n")
    with pytest.raises(ValueError, match=r"solver = \{'rtol': 1e-06\} is an unknown table "
                                         r"\(accepted: grid, sweep, vehicle, road\)"):
        jaxhump.load_sweep_config(cfg)
    cfg.write_text("[sweep]\nt_stop = 3\n")
    with pytest.raises(ValueError, match="t_stop"):
        jaxhump.load_sweep_config(cfg)


# ------------------------------------------------------------------ results


def test_stored_metrics_equal_single_runs_of_simulate(reference):
    store, summary = reference
    assert summary.complete and summary.n_chunks == 4 and summary.n_failed == 0
    ds = jaxhump.open_sweep(store)
    assert ds["speed"].attrs["units"] == "km/h" and ds["width"].attrs["units"] == "m"
    assert ds["rms_body_acc"].attrs["units"] == "m/s^2"
    assert ds["rms_body_acc"].encoding["chunks"] == summary.block_shape
    ds = ds.load()
    assert ds["done"].all() and ds["solver_ok"].all()
    ts = np.linspace(SETTINGS.t_transient, SETTINGS.t_end, SETTINGS.n_save)
    for speed, width, height in [(45.0, 0.9, 0.01), (60.0, 1.1, 0.02), (50.0, 1.1, 0.01)]:
        road = jaxhump.Street.seed_from_width_duty(width, 0.5, h=height)
        res = jaxhump.simulate(jaxhump.Vehicle(), road, speed, SETTINGS.t_end, ts=ts,
                               dt=SETTINGS.dt, max_humps=64)
        point = ds.sel(speed=speed, width=width, duty=0.5, height=height)
        acc = np.asarray(res.body_acc)
        np.testing.assert_allclose(float(point["rms_body_acc"]), np.sqrt(np.mean(acc**2)),
                                   rtol=1e-12)
        np.testing.assert_allclose(float(point["p2p_disp"]), np.ptp(np.asarray(res.ys)[:, 0]),
                                   rtol=1e-12)
        assert int(point["num_steps"]) == int(res.num_steps)


def test_interrupted_sweep_resumes_to_identical_results_redoing_nothing(reference, tmp_path):
    ref_store, _ = reference
    store = tmp_path / "s.zarr"
    calls = []

    def interrupted_after_two(job, lanes, shard):
        if len(calls) == 2:
            raise KeyboardInterrupt  # as Ctrl-C would, in the middle of the sweep
        if len(calls) == 1:
            # Readable while the sweep runs: the first block is there, whole.
            now = jaxhump.open_sweep(store).load()
            assert int(now["done"].sum()) == CHUNK
            assert np.isfinite(now["rms_body_acc"].where(now["done"])).sum() == CHUNK
        calls.append(lanes["speed"][0])
        return _sweep.compute_block(job, lanes, shard)

    with pytest.raises(KeyboardInterrupt):
        jaxhump.run_sweep(small_grid(), store, settings=SETTINGS, chunk_size=CHUNK, workers=0,
                          progress=False, _block_fn=interrupted_after_two)
    partial = load(store)
    assert int(partial["done"].sum()) == 2 * CHUNK  # the two finished blocks, nothing else
    first = [tuple(i) for i in zip(*np.nonzero(partial["done"].values.any(axis=(1, 2, 3))))]

    second = jaxhump.run_sweep(small_grid(), store, settings=SETTINGS, chunk_size=CHUNK,
                               workers=0, progress=False, max_chunks=1)
    third = jaxhump.run_sweep(small_grid(), store, settings=SETTINGS, chunk_size=CHUNK,
                              workers=0, progress=False)
    fourth = jaxhump.run_sweep(small_grid(), store, settings=SETTINGS, chunk_size=CHUNK,
                               workers=0, progress=False)
    assert (second.skipped, len(second.computed), second.complete) == (2, 1, False)
    assert (third.skipped, len(third.computed), third.complete) == (3, 1, True)
    assert (fourth.skipped, fourth.computed) == (4, [])
    redone = {c[0] for c in second.computed + third.computed}
    assert redone.isdisjoint(i for (i,) in first)
    assert_same_results(load(store), load(ref_store))


def test_block_with_data_and_record_but_no_done_flag_is_kept_and_flagged(reference, tmp_path):
    ref_store, _ = reference
    store = tmp_path / "s.zarr"
    shutil.copytree(ref_store, store)
    # A kill between a block's checksum record and its done flag leaves exactly this: its
    # data is verified by the record, so it is kept and flagged, not recomputed.
    dims = ("speed", "width", "duty", "height")
    xr.Dataset({"done": (dims, np.zeros((1, 2, 1, 2), bool))}).to_zarr(
        store, region={"speed": slice(2, 3), "width": slice(0, 2), "duty": slice(0, 1),
                       "height": slice(0, 2)}, consolidated=False)
    assert jaxhump.open_sweep(store)["done"].values.all()
    summary = jaxhump.run_sweep(small_grid(), store, settings=SETTINGS, chunk_size=CHUNK,
                                workers=0, progress=False)
    assert summary.computed == [] and summary.skipped == 4 and summary.complete
    assert_same_results(load(store), load(ref_store))
    assert load(store)["done"].values.all()


def test_store_of_another_grid_or_settings_is_refused(reference, tmp_path):
    ref_store, _ = reference
    store = tmp_path / "s.zarr"
    shutil.copytree(ref_store, store)
    with pytest.raises(jaxhump.SweepStoreError, match=r"another grid.*grid\.speed"):
        jaxhump.run_sweep(small_grid(speed=[45.0, 50.0, 55.0, 65.0]), store, settings=SETTINGS,
                          chunk_size=CHUNK, workers=0, progress=False)
    other = jaxhump.SweepSettings(t_end=0.4, t_transient=0.1, dt_save=2e-3, dt=1e-3)
    with pytest.raises(jaxhump.SweepStoreError, match="settings.t_transient"):
        jaxhump.run_sweep(small_grid(), store, settings=other, chunk_size=CHUNK, workers=0,
                          progress=False)
    with pytest.raises(jaxhump.SweepStoreError, match="vehicle.m_b"):
        jaxhump.run_sweep(small_grid(), store, settings=SETTINGS, chunk_size=CHUNK, workers=0,
                          progress=False, vehicle=jaxhump.Vehicle(m_b=1200.0))
    with pytest.raises(jaxhump.SweepStoreError, match="block"):
        jaxhump.run_sweep(small_grid(), store, settings=SETTINGS, chunk_size=2, workers=0,
                          progress=False)
    assert_same_results(load(store), load(ref_store))  # nothing was mixed in
    summary = jaxhump.run_sweep(small_grid(speed=[45.0]), store, settings=SETTINGS,
                                chunk_size=CHUNK, workers=0, progress=False, overwrite=True)
    assert summary.complete and load(store)["rms_body_acc"].shape == (1, 2, 1, 2)


def test_corrupt_stores_are_refused(reference, tmp_path):
    ref_store, _ = reference
    kw = dict(settings=SETTINGS, chunk_size=CHUNK, workers=0, progress=False)

    junk = tmp_path / "junk"
    junk.mkdir()
    (junk / "notes.txt").write_text("not a store")
    with pytest.raises(jaxhump.SweepStoreError, match="not a readable zarr store"):
        jaxhump.run_sweep(small_grid(), junk, **kw)

    foreign = tmp_path / "foreign.zarr"
    xr.Dataset({"x": ("i", np.arange(3.0))}).to_zarr(foreign, consolidated=False)
    with pytest.raises(jaxhump.SweepStoreError, match="not a jaxhump sweep store"):
        jaxhump.run_sweep(small_grid(), foreign, **kw)

    broken = tmp_path / "broken.zarr"
    shutil.copytree(ref_store, broken)
    chunk_files = [p for p in (broken / "done").rglob("*") if p.is_file() and p.name != "zarr.json"]
    chunk_files[0].write_bytes(b"\x00garbage")
    # A damaged flag chunk is rebuilt from the verified data (see test_sweep_store).
    jaxhump.run_sweep(small_grid(), broken, **kw)
    assert_same_results(load(broken), load(ref_store))

    missing = tmp_path / "missing.zarr"
    shutil.copytree(ref_store, missing)
    shutil.rmtree(missing / "rms_body_acc")
    with pytest.raises(jaxhump.SweepStoreError, match=r"corrupt.*\['rms_body_acc'\]"):
        jaxhump.run_sweep(small_grid(), missing, **kw)

    attrs = tmp_path / "attrs.zarr"
    shutil.copytree(ref_store, attrs)
    meta = json.loads((attrs / "zarr.json").read_text())
    meta["attributes"]["sweep_job"] = "{not json"
    (attrs / "zarr.json").write_text(json.dumps(meta))
    with pytest.raises(jaxhump.SweepStoreError, match="corrupt"):
        jaxhump.open_sweep(attrs)
    with pytest.raises(FileNotFoundError):
        jaxhump.open_sweep(tmp_path / "nowhere.zarr")


def test_solver_failures_are_flagged_per_point_not_silent(tmp_path):
    short = jaxhump.SweepSettings(t_end=0.4, t_transient=0.2, dt_save=2e-3, dt=1e-3,
                                  max_steps=100)  # 400 steps are needed
    with pytest.warns(RuntimeWarning, match="2 sweep point"):
        summary = jaxhump.run_sweep(small_grid(speed=[50.0], width=[1.0], height=[0.01, 0.02]),
                                    tmp_path / "s.zarr", settings=short, workers=0,
                                    progress=False)
    assert summary.n_failed == 2 and {p["height"] for p in summary.failed_points} == {0.01, 0.02}
    ds = load(tmp_path / "s.zarr")
    assert ds["done"].all() and not ds["solver_ok"].any()
    assert np.isnan(ds["rms_body_acc"]).all()
    assert (ds["solver_result"] != 0).all()


# ------------------------------------------------------------------ maps and CLI


def test_maps_from_the_store(reference, tmp_path):
    store, _ = reference
    png = tmp_path / "map.png"
    rms = load(store)["rms_body_acc"]
    threshold = float(rms.median())
    fig = jaxhump.plot_sweep_maps(store, "rms_body_acc", v_min=48.0, v_limit=57.0,
                                  threshold=threshold, select={"height": 0.02}, out=png)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert len(fig.axes) == 4  # two panels and their colour bars
    with pytest.raises(ValueError, match="v_min = 60 km/h is above v_limit = 50"):
        jaxhump.plot_sweep_maps(store, v_min=60.0, v_limit=50.0)
    with pytest.raises(ValueError, match="stored metrics"):
        jaxhump.plot_sweep_maps(store, "wk_rms")


def test_cli_runs_resumes_and_refuses_another_grid(reference, tmp_path, capsys):
    ref_store, _ = reference
    cfg = tmp_path / "sweep.toml"
    cfg.write_text('[grid]\nspeed = {start = 45, stop = 60, step = 5}\nwidth = [0.9, 1.1]\n'
                   'height = "0.01,0.02"\n[sweep]\nt_end = 0.4\nt_transient = 0.2\n'
                   'dt_save = 0.002\ndt = 0.001\nchunk_size = 4\n')
    out = tmp_path / "cli.zarr"
    args = ["sweep", "--config", str(cfg), "--out", str(out), "--workers", "0", "--no-progress",
            "--v-min", "48", "--v-limit", "57"]
    assert cli_main(args + ["--max-chunks", "3"]) == 0
    assert "incomplete" in capsys.readouterr().out
    assert cli_main(args) == 0
    assert "1 chunk(s) computed, 3 already stored" in capsys.readouterr().out
    assert_same_results(load(out), load(ref_store))
    assert (tmp_path / "cli_rms_body_acc.png").is_file()
    assert cli_main(args + ["--speed", "45:65:5"]) == 2
    assert "another grid" in capsys.readouterr().err
    assert cli_main(args + ["--duty", "0"]) == 2
    assert "duty = 0" in capsys.readouterr().err


def test_cli_config_tables_keep_their_toml_types(tmp_path):
    # A switch of the [vehicle] table is a TOML boolean: it reaches the vehicle as one (it
    # was once turned into KEY=VALUE text and refused as "not a number").
    from jaxhump.cli import main

    cfg = tmp_path / "sweep.toml"
    cfg.write_text("[grid]\nspeed = 50\nwidth = 1.0\nduty = 0.5\n"
                   "[sweep]\nt_end = 0.2\nt_transient = 0.1\nmetrics = ['rms_body_acc']\n"
                   "[vehicle]\nunilateral_tyres = true\nm_b = 1200.0\n")
    store = tmp_path / "s.zarr"
    assert main(["sweep", "--config", str(cfg), "--out", str(store), "--no-plot", "-q"]) == 0
    attrs = jaxhump.open_sweep(store).attrs
    assert attrs["vehicle_m_b"] == 1200.0 and bool(attrs["vehicle_unilateral_tyres"])
