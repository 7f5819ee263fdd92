"""Sweeps over real streets, and the metric registry's names in every sweep store.

A street sweep is checked point by point against `comfort_vs_speed`, an independent path
(its own compiled call per street, vmapped over speeds only), on the same street, vehicle,
record and fixed RK4 step. Settings are tiny: two round-top humps a few metres apart, a
fraction of a second of settling, 2 speeds x 2 heights x 2 spacings in one block.
"""

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

import jaxhump
from jaxhump.cli import main as cli_main
from jaxhump.comfort.metrics import METRICS
from jaxhump.sweep import engine as _sweep
from jaxhump.sweep import store as _sweep_store

VEHICLE = jaxhump.vehicles.preset("mid_size_car")
STREET = jaxhump.Street.equally_spaced(jaxhump.RoundTop(), 2, 9.0, first_at=1.0)
METRIC_NAMES = ("rms_body_acc", "wk_rms", "vdv", "peak_body_acc", "p2p_disp")
SETTINGS = jaxhump.SweepSettings(metrics=METRIC_NAMES, t_settle=0.3, dt=1e-3, dt_save=2e-3)
SPEEDS = [20.0, 30.0]
AXES = dict(speed=SPEEDS, h=[0.05, 0.075], spacing=[6.0, 9.0])
# The same sweep from the command line: the same store.
CONFIG = """
[grid]
speed = [20.0, 30.0]
h = "0.05,0.075"
[sweep]
metrics = ["rms_body_acc", "wk_rms", "vdv", "peak_body_acc", "p2p_disp"]
t_settle = 0.3
dt = 0.001
dt_save = 0.002
chunk_size = 8
[road]
profile = "round_top"
n_humps = 2
spacing = 9.0
first_at = 1.0
"""


def load(store):
    return xr.open_zarr(store, consolidated=False).load()


@pytest.fixture(scope="module")
def street_store(tmp_path_factory):
    store = tmp_path_factory.mktemp("street") / "street.zarr"
    grid = jaxhump.SweepGrid(**AXES, road=STREET)
    summary = jaxhump.run_sweep(grid, store, vehicle=VEHICLE, settings=SETTINGS, chunk_size=8,
                                workers=0, progress=False)
    assert summary.complete and summary.n_failed == 0 and summary.n_chunks == 1
    return store


def test_street_sweep_equals_comfort_vs_speed_point_by_point(street_store):
    ds = jaxhump.open_sweep(street_store).load()
    assert ds[list(METRIC_NAMES)].to_array().notnull().all()
    t_end = float(json.loads(ds.attrs["sweep_job"])["n_save"] - 1) * SETTINGS.dt_save
    for spacing in AXES["spacing"]:
        for h in AXES["h"]:
            street = jaxhump.Street.equally_spaced(jaxhump.RoundTop(h=h), 2, spacing,
                                                   first_at=1.0)
            # One record length for the whole sweep (the slowest speed over the widest
            # spacing): the reference keeps as long a record after its own passage.
            _, t_out = street.crossing_times(SPEEDS[0] / 3.6, VEHICLE.wheelbase)
            settle = SETTINGS.t_settle + (t_end - SETTINGS.t_settle - float(t_out))
            # The sweep integrates every point from rest at t = 0 over the shared record,
            # as comfort_vs_speed does with record="shared".
            ref = jaxhump.comfort_vs_speed(VEHICLE, street, SPEEDS, t_settle=settle,
                                           dt=SETTINGS.dt, dt_save=SETTINGS.dt_save,
                                           record="shared", progress=False)
            assert ref.attrs["t_end_s"] == pytest.approx(t_end, abs=1e-9)
            point = ds.sel(h=h, spacing=spacing)
            for name in ("rms_body_acc", "wk_rms", "vdv", "peak_body_acc"):
                np.testing.assert_allclose(point[name].values, ref[name].values, rtol=1e-10,
                                           err_msg=f"{name} at h = {h}, spacing = {spacing}")
    # The spacing and the height both change the ride (the axes reach the physics).
    wk = ds["wk_rms"].values
    assert np.all(np.abs(np.diff(wk, axis=1)) > 1e-3 * wk.max())
    assert np.all(np.abs(np.diff(wk, axis=2)) > 1e-6 * wk.max())


def test_street_store_records_the_road_kind_the_axes_and_the_registry_names(street_store):
    ds = jaxhump.open_sweep(street_store)
    assert ds.attrs["road_kind"] == "street" and ds.attrs["road_profile"] == "round_top"
    assert ds.attrs["road_type"] == "Street" and ds.attrs["road_n_humps"] == 2
    assert ds.attrs["road_swept"] == ["h", "spacing"]
    assert json.loads(ds.attrs["road_hump"]) == {"length": 3.7}  # h is swept, not fixed
    assert "road_positions" not in ds.attrs  # the spacing is swept
    assert ds.attrs["vehicle_m_b"] == float(VEHICLE.m_b)
    assert list(ds.dims) == ["speed", "h", "spacing"]
    assert ds["h"].attrs == {"units": "m", "long_name": "hump height h (RoundTop.h)"}
    assert ds["spacing"].attrs["long_name"] == "hump spacing, start to start"
    for name in METRIC_NAMES:
        assert ds[name].attrs["units"] == METRICS[name].units
        assert ds[name].attrs["long_name"].startswith(METRICS[name].long_name)
        assert "over the passage" in ds[name].attrs["long_name"]


def test_cli_street_sweep_from_a_config_gives_the_same_store(street_store, tmp_path, capsys):
    cfg = tmp_path / "street.toml"
    cfg.write_text(CONFIG)
    out = tmp_path / "cli.zarr"
    # The command line's --spacing axis wins over the config's fixed spacing.
    args = ["sweep", "--config", str(cfg), "--out", str(out), "--workers", "0",
            "--no-progress", "--vehicle-preset", "mid_size_car", "--v-limit", "25",
            "--spacing", "6,9"]
    assert cli_main(args) == 0
    text = capsys.readouterr().out
    assert "over a street of 2 round_top hump(s)" in text
    a, b = load(out), load(street_store)
    for name in METRIC_NAMES:
        np.testing.assert_array_equal(a[name].values, b[name].values, err_msg=name)
    png = tmp_path / "cli_rms_body_acc.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_street_maps_have_one_panel_per_swept_axis(street_store, tmp_path):
    fig = jaxhump.plot_sweep_maps(street_store, "wk_rms", v_limit=25.0, out=tmp_path / "m.png")
    panels = [ax for ax in fig.axes if ax.get_ylabel()]
    assert sorted(ax.get_ylabel() for ax in panels)[:2] == ["h (m)", "spacing (m)"]
    with pytest.raises(ValueError, match=r"select: unknown axis/axes \['width'\]"):
        jaxhump.plot_sweep_maps(street_store, "wk_rms", select={"width": 1.0})


@pytest.mark.parametrize("kw, words", [
    (dict(ramp=[2.0]), r"unknown grid axis/axes \['ramp'\] for a street of round_top humps; "
                       r"accepted: \['h', 'length', 'spacing'\]"),
    (dict(height=[0.05]), r"unknown grid axis/axes \['height'\].*accepted: \['h', 'length'"),
    (dict(h=[0.05, 2.0]), r"RoundTop.h = 2 m is outside the accepted range"),
    (dict(spacing=[3.0, 9.0]), r"spacing = 3 m is outside the accepted range \[3.7"),
    (dict(h=[-0.05]), r"h = -0.05"),
])
def test_bad_street_axes_are_refused_naming_the_accepted_ones(kw, words):
    with pytest.raises(ValueError, match=words):
        jaxhump.SweepGrid(speed=SPEEDS, road=STREET, **kw)


def test_streets_a_sweep_cannot_follow_are_refused():
    uneven = jaxhump.Street(humps=(jaxhump.RoundTop(),) * 3, positions=[0.0, 10.0, 30.0])
    with pytest.raises(ValueError, match="equally spaced"):
        jaxhump.SweepGrid(speed=SPEEDS, road=uneven)
    mixed = jaxhump.Street(humps=(jaxhump.RoundTop(), jaxhump.RoundTop(h=0.05)),
                           positions=[0.0, 10.0])
    with pytest.raises(ValueError, match="identical humps"):
        jaxhump.SweepGrid(speed=SPEEDS, road=mixed)
    one = jaxhump.Street.equally_spaced(jaxhump.Sinusoidal(), 1, 10.0)
    with pytest.raises(ValueError, match=r"accepted: \['h', 'ramp', 'plateau'\] \(one hump"):
        jaxhump.SweepGrid(speed=SPEEDS, road=one, spacing=[10.0, 20.0])
    with pytest.raises(ValueError, match="leave road out"):
        jaxhump.run_sweep(jaxhump.SweepGrid(speed=SPEEDS, road=STREET), "never.zarr",
                          road=jaxhump.Street.seed(), workers=0)


@pytest.mark.parametrize("extra, words", [
    (["--profile", "speed_cushion"], "profile = 'speed_cushion' is not one of ['round_top'"),
    (["--profile", "sinusoidal", "--hump", "length=4"],
     "unknown grid axis/axes ['length'] for a street of sinusoidal humps; accepted: ['h', "
     "'ramp', 'plateau']"),
    (["--profile", "round_top", "--height", "0.05"], "--height is an axis of the seed's hump"),
    (["--profile", "round_top", "--humps", "3"], "--spacing: a street of 3 humps needs"),
    (["--profile", "round_top", "--humps", "2", "--spacing", "2"], "spacing = 2 m"),
    (["--hump", "h=0.05"], "give --profile NAME"),
    (["--profile", "round_top", "--enveloping", "moving_average", "--contact-length", "12"],
     "MovingAverage.length = 12 m is outside the accepted range"),
    (["--profile", "rumble_bars", "--hump", "pitch=0.4", "--enveloping", "moving_average",
      "--contact-length", "0.5"], "must not exceed the pitch of the rumble bars"),
    (["--profile", "round_top", "--contact-length", "0.2"], "give --enveloping moving_average"),
    (["--metrics", "rms_acc"], "metric 'rms_acc' is called 'rms_body_acc' now"),
])
def test_bad_street_options_are_one_line_before_any_work(tmp_path, capsys, extra, words):
    traces = _sweep.trace_count()
    args = ["sweep", "--speed", "20,30", "--workers", "0", "--no-plot",
            "--out", str(tmp_path / "s.zarr")]
    assert cli_main(args + extra) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and words in err, err
    assert _sweep.trace_count() == traces
    assert list(tmp_path.iterdir()) == []


# ------------------------------------------------------------------ registry names


def test_sweep_metrics_are_the_registry_and_old_names_point_to_it():
    assert set(jaxhump.sweep.engine.SWEEP_METRICS) == set(METRICS)
    assert "p2p_disp" in METRICS and METRICS["p2p_disp"].units == "m"
    with pytest.raises(ValueError, match="'rms_acc' is called 'rms_body_acc'"):
        jaxhump.SweepSettings(metrics=("rms_acc",))


def _as_version_2(store: Path) -> None:
    """Rewrite a store as a version 2 store was written: `rms_acc` for `rms_body_acc`."""
    (store / "rms_body_acc").rename(store / "rms_acc")
    meta = json.loads((store / "zarr.json").read_text())
    attrs = meta["attributes"]
    attrs["jaxhump_sweep_version"] = 2
    job = json.loads(attrs["sweep_job"])
    job["settings"]["metrics"] = ["rms_acc" if m == "rms_body_acc" else m
                                  for m in job["settings"]["metrics"]]
    job["version"] = 2
    del job["axes"]
    attrs["sweep_job"] = json.dumps(job, sort_keys=True)
    (store / "zarr.json").write_text(json.dumps(meta))
    for record in (store / "_jaxhump" / "chunks").glob("*.json"):
        data = json.loads(record.read_text())
        data["sha256"]["rms_acc"] = data["sha256"].pop("rms_body_acc")
        record.write_text(json.dumps(data))


def test_a_version_2_store_is_read_under_the_registry_names_but_not_resumed(tmp_path, capsys):
    # The grid and blocks of test_sweep.py's: one compiled block function serves both.
    grid = jaxhump.SweepGrid(speed=[45.0, 50.0], width=[0.9, 1.1], duty=0.5,
                             height=[0.01, 0.02])
    settings = jaxhump.SweepSettings(t_end=0.4, t_transient=0.2, dt_save=2e-3, dt=1e-3)
    new = tmp_path / "new.zarr"
    jaxhump.run_sweep(grid, new, settings=settings, chunk_size=4, workers=0, progress=False)
    old = tmp_path / "old.zarr"
    shutil.copytree(new, old)
    _as_version_2(old)
    with pytest.warns(UserWarning, match="rms_acc read as rms_body_acc"):
        ds = jaxhump.open_sweep(old).load()
    assert ds.attrs["bad_chunks"] == [] and "rms_acc" not in ds
    assert ds.attrs["renamed_metrics"] == "rms_acc read as rms_body_acc"
    np.testing.assert_array_equal(ds["rms_body_acc"].values, load(new)["rms_body_acc"].values)
    with pytest.raises(jaxhump.SweepStoreError, match="version 2.*cannot be resumed.*overwrite"):
        jaxhump.run_sweep(grid, old, settings=settings, chunk_size=4, workers=0,
                          progress=False)
    args = ["sweep", "--speed", "45,50", "--width", "0.9,1.1", "--height", "0.01,0.02",
            "--t-end", "0.4", "--t-transient", "0.2", "--dt-save", "0.002", "--dt", "0.001",
            "--chunk-size", "4", "--workers", "0", "--no-plot", "--no-progress", "--out",
            str(old)]
    assert cli_main(args) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "cannot be resumed" in err
    assert cli_main(args + ["--overwrite"]) == 0
    assert _sweep_store.STORE_VERSION == 3 and load(old).attrs["jaxhump_sweep_version"] == 3


def test_map_chunked_pads_every_call_to_a_multiple_as_a_sweep_block_needs():
    from jaxhump.numerics.batch import map_chunked

    shapes = []

    def block(x):
        shapes.append(x.shape)
        return 2 * x

    out = map_chunked(block, [np.arange(3.0)], chunk_size=3, multiple=2, progress=False)
    assert shapes == [(4,)]  # 3 lanes padded to 2 per device
    np.testing.assert_array_equal(out.outputs, [0.0, 2.0, 4.0])
    assert out.complete and out.n_done == 3
    shapes.clear()
    out = map_chunked(block, [np.arange(5.0)], chunk_size=3, multiple=2, progress=False)
    assert shapes == [(4,), (4,)]
    np.testing.assert_array_equal(out.outputs, 2 * np.arange(5.0))
    with pytest.raises(ValueError, match="multiple = 0"):
        map_chunked(block, [np.arange(3.0)], chunk_size=3, multiple=0, progress=False)
