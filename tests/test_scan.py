"""Speed scans: equal to one-by-one `simulate` runs, labelled, round-trip through netCDF."""

import warnings

import jax.numpy as jnp
import numpy as np
import pytest
import xarray as xr

import jaxhump
from jaxhump.cli.scan import speed_range

# The settings of `jaxhump scan --v-min 50 --v-max 50.4 --step 0.2 --t-end 1.5
# --t-transient 0.5 --chunk-size 2`, so that tests/test_cli_scan.py reuses the compilation.
SPEEDS = speed_range(50.0, 50.4, 0.2)
KW = {"t_end": 1.5, "t_transient": 0.5, "chunk_size": 2, "progress": False}


@pytest.fixture(scope="module")
def model():
    return jaxhump.Vehicle(), jaxhump.Street.seed()


@pytest.fixture(scope="module")
def scan(model):
    return jaxhump.scan_speeds(*model, SPEEDS, **KW)


def test_protocol_and_labels(scan, model):
    _, road = model
    ds = scan
    assert ds.poincare.dims == ("speed", "point", "state")
    assert list(ds.state.values) == list(jaxhump.STATE_NAMES)
    assert ds.speed.attrs["units"] == "km/h"
    np.testing.assert_allclose(ds.speed.values, [50.0, 50.2, 50.4])
    period = float(road.period_length) / (SPEEDS / 3.6)
    np.testing.assert_allclose(ds.hump_period.values, period, rtol=1e-14)
    # First Poincare time: the first multiple of T at or after the transient.
    k = ds.t_first.values / period
    np.testing.assert_allclose(k, np.round(k), atol=1e-9)
    assert np.all(ds.t_first.values >= 0.5 - 1e-12) and np.all(ds.t_first.values < 0.5 + period)
    n = np.floor((1.5 - ds.t_first.values) / period + 1e-9).astype(int) + 1
    np.testing.assert_array_equal(ds.n_valid.values, n)
    for i, c in enumerate(n):  # padding past the window is NaN, the rest finite
        assert np.all(np.isfinite(ds.poincare.values[i, :c]))
        assert np.all(np.isnan(ds.poincare.values[i, c:]))
    assert np.all(ds.failed.values == 0)
    assert set(ds.motion.values) <= {"periodic", "quasi-periodic", "chaotic", "not settled"}
    assert ds.attrs["road_rear_wheel"] == "lag" and ds.attrs["x0"] == "equilibrium"


def test_equals_one_by_one_simulate(scan, model):
    """Poincare points and RMS body acceleration against `simulate` at the same times."""
    vehicle, road = model
    ds = scan
    n_sub = ds.attrs["samples_per_period"]
    m = int(ds.n_valid.min())
    for i, v in enumerate(SPEEDS):
        period = float(ds.hump_period[i])
        ts = float(ds.t_first[i]) + np.arange((m - 1) * n_sub + 1) / n_sub * period
        res = jaxhump.simulate(vehicle, road, v, ts[-1], ts=jnp.asarray(ts))
        ys = np.asarray(res.ys)
        scale = np.max(np.abs(ys), axis=0)
        np.testing.assert_allclose(ds.poincare.values[i, :m], ys[::n_sub],
                                   atol=1e-6 * float(scale.max()), rtol=0)
        for j, name in enumerate(jaxhump.STATE_NAMES):  # each state to its own scale
            err = np.max(np.abs(ds.poincare.values[i, :m, j] - ys[::n_sub, j]))
            assert err <= 1e-5 * scale[j], (name, err, scale[j])
        if ds.n_valid.values[i] == m:
            rms = np.sqrt(np.mean(np.asarray(res.body_acc)[1:] ** 2))
            np.testing.assert_allclose(float(ds.rms_body_acc[i]), rms, rtol=1e-6)
            rms_y = np.sqrt(np.mean(ys[1:] ** 2, axis=0))
            np.testing.assert_allclose(ds.rms_state.values[i], rms_y, rtol=1e-5)


def test_netcdf_round_trip(scan, model, tmp_path):
    path = jaxhump.save_scan(scan, tmp_path / "sub" / "scan.nc")
    back = jaxhump.load_scan(path)
    xr.testing.assert_identical(scan, back)
    vehicle, road = jaxhump.scan_params(back)
    v0, r0 = model
    assert float(vehicle.c_f2d) == float(v0.c_f2d) and road.seed_layout()["s1"] == r0.seed_layout()["s1"]
    assert road.n_periods is None and road.rear_wheel == r0.rear_wheel
    with pytest.raises(FileNotFoundError, match="does not exist"):
        jaxhump.load_scan(tmp_path / "missing.nc")


def test_plots(scan, model):
    fig = jaxhump.plot_bifurcation(scan, "theta")
    assert fig.axes[0].get_xlabel().startswith("speed")
    with pytest.raises(ValueError, match="not one of"):
        jaxhump.plot_bifurcation(scan, "z")
    fig, res = jaxhump.plot_motion_panel(*model, 50.0, t_end=1.5, t_transient=0.5)
    assert len(fig.axes) == 3
    period = float(res.hump_period)
    k = (np.asarray(res.ts) - float(model[1].t_on)) / period
    assert abs(k[0] - round(k[0])) < 1e-9 and res.ts[0] >= 0.5 - 1e-12


@pytest.mark.parametrize(
    "kw, match",
    [
        ({"speeds_kmh": [50.0, -1.0]}, "speeds_kmh = -1"),
        ({"speeds_kmh": []}, "non-empty"),
        ({"speeds_kmh": [np.nan]}, "speeds_kmh = nan"),
        ({"t_transient": 1.5}, "t_transient = 1.5"),
        ({"t_end": -1.0}, "t_end = -1"),
        ({"t_end": 0.55}, "fewer than 2 hump periods"),
        ({"x0": np.zeros(7)}, "shape"),
        ({"x0": "rest"}, "x0"),
        ({"on_failure": "ignore"}, "on_failure"),
        ({"chunk_size": 0}, "chunk_size = 0"),
        ({"samples_per_period": 1.5}, "samples_per_period = 1.5 .* an integer >= 1"),
        # Refused before the scan is integrated, not after it.
        ({"lyapunov": True, "lyapunov_options": {"n_periods": 5}}, "n_periods = 5"),
        ({"lyapunov": True, "lyapunov_options": {"t_end": 3.0}}, r"unknown key\(s\) \['t_end'\]"),
    ],
)
def test_bad_arguments(model, kw, match):
    args = dict(speeds_kmh=SPEEDS, **KW)
    args.update(kw)
    speeds = args.pop("speeds_kmh")
    with pytest.raises(ValueError, match=match):
        jaxhump.scan_speeds(*model, speeds, **args)


def test_failures_are_reported(model):
    kw = dict(KW, max_steps=3, classify=False)
    with pytest.raises(jaxhump.SolverError, match=r"50, 50\.2, 50\.4 km/h"):
        jaxhump.scan_speeds(*model, SPEEDS, **kw)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        ds = jaxhump.scan_speeds(*model, SPEEDS, on_failure="nan", **kw)
    assert any("failed" in str(w.message) for w in caught)
    assert np.all(ds.failed.values == 1)
    assert np.all(np.isnan(ds.poincare.values)) and np.all(np.isnan(ds.rms_body_acc.values))


def test_lyapunov_option_matches_direct_call(scan, model):
    vehicle, road = model
    ds = jaxhump.scan_speeds(vehicle, road, SPEEDS, lyapunov=True,
                             lyapunov_options={"n_periods": 20}, **KW)
    assert ds.lyapunov.dims == ("speed", "exponent") and ds.lyapunov.shape == (3, 1)
    np.testing.assert_array_equal(ds.poincare.values, scan.poincare.values)
    i = 1
    last = int(ds.n_valid[i]) - 1
    period = float(ds.hump_period[i])
    t0 = float(ds.t_first[i]) + last * period
    args = jaxhump.ModelArgs(vehicle=vehicle, road=road,
                             speed=jnp.asarray(SPEEDS[i] * jaxhump.KMH_TO_MS))
    direct = jaxhump.lyapunov_exponents(jaxhump.vector_field, jnp.asarray(ds.poincare.values[i, last]),
                                        args, t0=t0, t_end=t0 + 20 * period, renorm_interval=period,
                                        jump_times=jaxhump.KinkTimes.for_model(args, period))
    np.testing.assert_allclose(ds.lyapunov.values[i], np.asarray(direct), rtol=1e-10)
    assert "motion" in ds and np.all(np.isfinite(ds.lyapunov_stderr.values))


def test_interrupted_scan_keeps_finished_chunks(scan, model, monkeypatch):
    import jaxhump.analysis.scan as scan_module

    real_chunk = scan_module._scan_chunk
    calls = []

    def interrupt_second_chunk(*args):
        calls.append(1)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return real_chunk(*args)

    monkeypatch.setattr(scan_module, "_scan_chunk", interrupt_second_chunk)
    with pytest.warns(UserWarning, match="interrupted: returning the 2 of 3 speeds"):
        partial = jaxhump.scan_speeds(*model, SPEEDS, **KW)
    assert partial.attrs["complete"] == 0 and scan.attrs["complete"] == 1
    assert partial.sizes["speed"] == 2
    xr.testing.assert_identical(
        partial.poincare, scan.poincare.isel(speed=slice(0, 2))
    )


def test_every_variable_and_coordinate_has_cf_units_and_long_name(scan):
    for name, var in list(scan.data_vars.items()) + list(scan.coords.items()):
        assert {"units", "long_name"} <= set(var.attrs), name
    assert scan.rms_body_acc.attrs["units"] == jaxhump.METRICS["rms_body_acc"].units
