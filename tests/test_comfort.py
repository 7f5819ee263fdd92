"""Passages, seat acceleration, comfort scans, bands, gradients and the `comfort` command."""

import json

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxhump
from jaxhump.cli import main

VEHICLE = jaxhump.Vehicle()
# One small scan setting shared by the scan test and the command-line test (one compile).
SCAN = {"n_humps": 3, "t_settle": 0.5, "dt_save": 2e-3}
SPEEDS = [40.0, 50.0]


@pytest.fixture(scope="module")
def smooth_run():
    road = jaxhump.Street.seed(A=0.0, t_on=0.2, n_humps=4, corner_width=0.02)
    return jaxhump.simulate(VEHICLE, road, 30.0, 1.5, dt_save=1e-3)


def test_seat_acceleration_is_second_derivative_of_seat_height(smooth_run):
    res = smooth_run
    ys = np.asarray(res.ys)
    for x in (VEHICLE.l_f, -0.4):
        height = ys[:, 0] - float(x) * np.sin(ys[:, 2])
        fd = np.gradient(np.gradient(height, 1e-3), 1e-3)
        got = np.asarray(jaxhump.seat_acceleration(res, x))
        inner = slice(5, -5)
        scale = np.max(np.abs(got))
        assert np.max(np.abs(got[inner] - fd[inner])) < 2e-3 * scale
    np.testing.assert_array_equal(np.asarray(jaxhump.seat_acceleration(res, 0.0)),
                                  np.asarray(res.body_acc))


def test_vibration_amplitude_and_strength_of_known_signals():
    dt = 1e-3
    t = np.arange(0.0, 6.0, dt)
    va = np.asarray(jaxhump.vibration_amplitude(0.004 * np.sin(2 * np.pi * 0.7 * t) + 0.01, dt))
    # The window holds more than a period: half peak-to-peak is the amplitude (the offset
    # matters only while the window still reaches back before the record).
    assert va[-1] == pytest.approx(0.004, rel=1e-4)
    vs = np.asarray(jaxhump.vibration_strength(3.0 * np.sin(2 * np.pi * 5.0 * t), dt))
    assert vs[-1] == pytest.approx(3.0 / np.sqrt(2.0), rel=1e-3)


@pytest.fixture(scope="module")
def passage40():
    # The slowest speed of SPEEDS: its record has the scan's length, so one compile serves.
    return jaxhump.passage(VEHICLE, jaxhump.Street.seed(), SPEEDS[0], **SCAN)


def test_passage_windows_and_rest_before_the_zone(passage40):
    p = passage40
    v = SPEEDS[0] / 3.6
    assert float(p.t_enter) == pytest.approx(2.0)
    assert float(p.t_exit) == pytest.approx(2.0 + (3 * 1.0 + float(VEHICLE.wheelbase)) / v)
    assert p.t_end == pytest.approx(float(p.t_exit) + 0.5, abs=2e-3)
    ts = np.asarray(p.result.ts)
    mask = np.asarray(p.window("passage"))
    assert mask[(ts > 2.01) & (ts < float(p.t_exit) - 0.01)].min() == 1.0
    assert mask[ts < 1.99].max() == 0.0 and mask[ts > float(p.t_exit) + 0.01].max() == 0.0
    assert np.asarray(p.window("passage+settle"))[-1] == 1.0
    assert np.asarray(p.window("record")).min() == 1.0
    assert np.max(np.abs(np.asarray(p.result.body_acc)[ts < 1.99])) < 1e-9  # at rest


def test_zone_length_rounds_up_to_whole_periods():
    road = jaxhump.Street.seed(s1=0.4, s2=0.6)
    assert road.zone_periods(None, 2.5) == 3.0
    assert road.zone_periods(None, 3.0) == 3.0
    assert road.zone_periods(4, None) == 4.0


@pytest.fixture(scope="module")
def small_scan():
    return jaxhump.comfort_vs_speed(VEHICLE, jaxhump.Street.seed(), SPEEDS, progress=False, **SCAN)


def test_comfort_vs_speed_matches_a_single_passage(small_scan, passage40):
    ds = small_scan
    assert list(ds["speed"].values) == SPEEDS
    assert ds.attrs["metric"] == "wk_rms" and ds.attrs["complete"] == 1
    dt = SCAN["dt_save"]
    a = passage40.result.body_acc
    w = passage40.window("passage")
    assert float(ds["rms_body_acc"][0]) == pytest.approx(float(jaxhump.rms(a, where=w)),
                                                         rel=1e-7)
    assert float(ds["wk_rms"][0]) == pytest.approx(
        float(jaxhump.weighted_rms(a, dt, where=w)), rel=1e-7)
    assert float(ds["vdv"][0]) == pytest.approx(float(jaxhump.vdv(a, dt, where=w)), rel=1e-7)
    assert float(ds["mtvv"][0]) == pytest.approx(float(jaxhump.mtvv(a, dt, where=w)), rel=1e-7)
    # the faster passage is shorter and differs
    assert float(ds["wk_rms"][1]) != pytest.approx(float(ds["wk_rms"][0]), rel=1e-3)


def test_cli_comfort_end_to_end(tmp_path, capsys, small_scan):
    out = tmp_path / "c"
    rc = main(["comfort", "--speeds", "40", "50", "10", "--n-humps", "3", "--t-settle", "0.5",
               "--dt-save", "0.002", "--threshold", "0.0", "--no-progress", "--out", str(out)])
    assert rc == 0
    printed = capsys.readouterr().out
    assert "threshold 0 m/s^2 (absolute)" in printed
    summary = json.loads((out / "bands.json").read_text())
    assert summary["bands_kmh"] == [{"low": 40.0, "high": 50.0, "open_low": True,
                                     "open_high": True}]
    assert (out / "comfort_vs_speed.png").stat().st_size > 1000
    import xarray as xr

    with xr.open_dataset(out / "comfort_vs_speed.nc") as saved:
        assert saved.attrs["threshold"] == 0.0 and saved.attrs["metric"] == "wk_rms"
        np.testing.assert_allclose(saved["vdv"].values, small_scan["vdv"].values, rtol=1e-12)
    csv = (out / "comfort_vs_speed.csv").read_text().splitlines()
    assert csv[0].startswith("speed [km/h],") and len(csv) == 3  # headed with units
    got = float(csv[1].split(",")[csv[0].split(",").index("wk_rms [m/s^2]")])
    assert got == pytest.approx(float(small_scan["wk_rms"][0]), rel=1e-9)


@pytest.mark.parametrize(
    "argv",
    [["--speeds", "50", "40", "1"], ["--speeds", "40", "50", "0"], ["--relative", "-1"],
     ["--road", "s1=-0.5"], ["--n-humps", "0"]],
)
def test_cli_comfort_bad_inputs(tmp_path, argv, capsys):
    assert main(["comfort", "--no-progress", "--out", str(tmp_path)] + argv) == 2
    assert "error" in capsys.readouterr().err


def test_vibration_bands_on_synthetic_curve():
    speeds = np.linspace(20.0, 90.0, 71)
    # Two triangular bumps above a base of 1: their crossings of 2 are known exactly.
    values = 1.0 + np.maximum(0.0, 3.0 - np.abs(speeds - 40.0) / 2.0) \
        + np.maximum(0.0, 2.0 - np.abs(speeds - 70.25) / 1.5)
    bands = jaxhump.vibration_bands(speeds, values, 2.0)
    assert len(bands) == 2
    assert bands[0] == pytest.approx((36.0, 44.0), abs=1e-12)
    # The second bump's top lies between grid speeds: edges by linear interpolation.
    lo, hi = bands[1]
    assert 68.75 <= lo <= 69.0 and 71.5 <= hi <= 71.75
    assert not bands[0].open_low and not bands[1].open_high
    rising = jaxhump.vibration_bands(speeds, speeds, 85.5)
    assert rising == [(85.5, 90.0)] and rising[0].open_high and not rising[0].open_low
    assert jaxhump.vibration_bands(speeds, values, 10.0) == []
    assert jaxhump.vibration_bands([1.0, 2.0], [2.0, 2.0], 2.0) == []  # strictly above


def test_relative_threshold():
    assert jaxhump.relative_threshold([1.0, 5.0, 2.0], 2.0) == 4.0


@pytest.mark.parametrize(
    "call",
    [lambda: jaxhump.vibration_bands([1.0], [1.0], 0.5),
     lambda: jaxhump.vibration_bands([1.0, 2.0], [1.0, 2.0, 3.0], 0.5),
     lambda: jaxhump.vibration_bands([2.0, 1.0], [1.0, 2.0], 0.5),
     lambda: jaxhump.vibration_bands([1.0, 2.0], [1.0, np.nan], 0.5),
     lambda: jaxhump.relative_threshold([], 1.5),
     lambda: jaxhump.relative_threshold([1.0], 0.0),
     lambda: jaxhump.passage(VEHICLE, jaxhump.Street.seed(), 50.0),  # endless zone
     lambda: jaxhump.passage(VEHICLE, jaxhump.Street.seed(), 50.0, n_humps=3, zone_length=3.0),
     lambda: jaxhump.passage(VEHICLE, jaxhump.Street.seed(), -5.0, n_humps=3),
     lambda: jaxhump.passage(VEHICLE, jaxhump.Street.seed(), 50.0, n_humps=2.5),
     lambda: jaxhump.comfort_vs_speed(VEHICLE, jaxhump.Street.seed(), [], n_humps=3),
     lambda: jaxhump.comfort_vs_speed(VEHICLE, jaxhump.Street.seed(), [50, 40], n_humps=3),
     lambda: jaxhump.comfort_vs_speed(VEHICLE, jaxhump.Street.seed(), [40], n_humps=3,
                                      metric="loudness"),
     lambda: jaxhump.comfort_vs_speed(VEHICLE, jaxhump.Street.seed(), [40], n_humps=3,
                                      window="all"),
     lambda: jaxhump.seat_acceleration(None, float("nan")),
     lambda: jaxhump.presets.round_top_humps(spacing=2.0),
     lambda: jaxhump.presets.rumble_bars(pitch=0.2, width=0.3)],
)
def test_bad_inputs_raise(call):
    with pytest.raises(ValueError):
        call()


def test_presets_are_the_documented_layouts():
    bars = jaxhump.presets.rumble_bars(2.0).seed_layout()
    assert (bars["s1"], bars["s2"], bars["h"], bars["A"]) == (0.3, 1.7, 0.02, 0.0)
    humps = jaxhump.presets.round_top_humps(100.0, n_humps=4)
    assert float(humps.period_length) == 100.0 and float(humps.n_periods) == 4.0
    seed = jaxhump.presets.seed_humps(1.2, 0.55)
    assert float(seed.humps[0].s1) == pytest.approx(0.66) and float(seed.roughness.sigma) == 10.0


# --- gradients of the weighted r.m.s. with respect to the layout -------------------------

GRAD_ROAD = jaxhump.Street.seed(s1=0.5, s2=0.5, A=0.0015, t_on=0.3, n_humps=5, corner_width=0.02)
GRAD_DT = 2e-3


def weighted_rms_of_layout(s1, s2):
    # Fixed-step RK4 on the smoothed model: the discrete solution is a smooth function of
    # s1 and s2, so its exact gradient and central differences agree tightly (an adaptive
    # controller's step choices would add step-size noise to the differences).
    road = GRAD_ROAD.with_seed_layout(s1=s1, s2=s2)
    ts = jnp.arange(0.0, 1.4 + GRAD_DT / 2, GRAD_DT)
    res = jaxhump.simulate(VEHICLE, road, 40.0, 1.4, ts=ts, dt=5e-4, smoothing=1e-3,
                           max_humps=16)
    return jaxhump.weighted_rms(jaxhump.seat_acceleration(res, 0.5), GRAD_DT)


def test_gradient_of_weighted_rms_wrt_layout_matches_central_differences():
    f = jax.jit(weighted_rms_of_layout)
    g1, g2 = jax.jit(jax.grad(weighted_rms_of_layout, argnums=(0, 1)))(0.5, 0.5)
    h = 1e-6  # the smoothed corners curve sharply: larger steps carry O(h^2) error
    fd1 = (f(0.5 + h, 0.5) - f(0.5 - h, 0.5)) / (2 * h)
    fd2 = (f(0.5, 0.5 + h) - f(0.5, 0.5 - h)) / (2 * h)
    assert abs(float(g1)) > 1e-3 and abs(float(g2)) > 1e-3
    assert float(g1) == pytest.approx(float(fd1), rel=1e-5)
    assert float(g2) == pytest.approx(float(fd2), rel=1e-5)


def test_comfort_dataset_carries_the_registry_names_and_cf_attributes(small_scan):
    assert set(small_scan.data_vars) == set(jaxhump.comfort.comfort.METRICS)
    assert small_scan.speed.attrs == jaxhump.SPEED_ATTRS
    for name, var in small_scan.data_vars.items():
        assert var.attrs["units"] == jaxhump.METRICS[name].units
        assert var.attrs["long_name"] == jaxhump.METRICS[name].long_name


# --- each speed over its own passage, against the shared record from t = 0 -----------------

def test_own_passage_records_match_the_shared_record_on_a_street():
    # A real car over two enveloped round-tops (the settings of tests/test_road_args.py's
    # command, so that one compilation serves both): every metric of the "passage" window
    # from each speed's own short record equals the one from the shared record from t = 0
    # (the reference) to the solver's tolerance, at three speeds.
    car = jaxhump.vehicles.preset("mid_size_car")
    street = jaxhump.Street.equally_spaced(jaxhump.RoundTop(0.075, 3.7), 2, 8.0, first_at=5.0,
                                           enveloping=jaxhump.MovingAverage(0.2))
    kw = dict(t_on=0.0, dt_save=0.002, chunk=2, progress=False)
    speeds = [30.0, 35.0, 40.0]
    own = jaxhump.comfort_vs_speed(car, street, speeds, **kw)
    ref = jaxhump.comfort_vs_speed(car, street, speeds, record="shared", **kw)
    assert own.attrs["record"] == "own passage" and ref.attrs["record"] == "shared from t = 0"
    for name in own.data_vars:
        np.testing.assert_allclose(own[name].values, ref[name].values, rtol=1e-6, err_msg=name)
    first, n = jaxhump.comfort.comfort.passage_samples(street, car, np.array(speeds) / 3.6, 0.002)
    assert n < own.attrs["t_end_s"] / 0.002 and first.max() > 0   # shorter, later start
