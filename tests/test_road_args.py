"""The street options of the commands: `--profile`, `--hump`, `--humps`, `--spacing`, ...

Building the road needs no compilation, so the option tests are cheap; two commands run end
to end at tiny settings and are compared with the library calls they stand for.
"""

import argparse
import json

import numpy as np
import pytest

import jaxhump
from jaxhump.cli import add_param_arguments, add_road_arguments, main, road_from_args
from jaxhump.model import vehicles


def _args(argv):
    p = argparse.ArgumentParser()
    add_param_arguments(p)
    add_road_arguments(p)
    return p.parse_args(argv)


def test_the_issue_street_is_built_as_written():
    street = road_from_args(_args(
        "--profile round_top --hump height=0.075 length=3.7 --humps 3 --spacing 60 "
        "--enveloping moving_average --contact-length 0.25".split()))
    assert isinstance(street, jaxhump.Street)
    assert [float(p) for p in street.positions] == [20.0, 80.0, 140.0]
    assert all(isinstance(h, jaxhump.RoundTop) for h in street.humps)
    assert float(street.humps[0].h) == 0.075 and float(street.humps[0].length) == 3.7
    assert float(street.enveloping.length) == 0.25


def test_positions_profiles_cams_and_slowing():
    st = road_from_args(_args("--profile flat-top --hump h=0.1 plateau=3 --positions 5,40.5"
                              .split()))
    np.testing.assert_array_equal(np.asarray(st.positions), [5.0, 40.5])
    assert float(st.humps[1].plateau) == 3.0 and float(st.humps[1].ramp) == 0.975
    bars = road_from_args(_args("--profile rumble_bars --hump n_bars=3 pitch=1".split()))
    assert bars.humps[0].n_bars == 3
    cams = road_from_args(_args("--profile sinusoidal --enveloping tandem_cam "
                                "--contact-length 0.18 --tyre-radius 0.31".split()))
    ref = jaxhump.TandemCam.from_tir(0.31, 0.09)
    assert float(cams.enveloping.shift) == pytest.approx(float(ref.shift), rel=1e-15)
    assert float(cams.enveloping.semi_length) == pytest.approx(0.31, rel=1e-15)
    slow = road_from_args(_args("--profile round_top --humps 2 --spacing 80 --first-at 60 "
                                "--slow-to 20 --slow-from 50 --braking 1.5".split()))
    prof = slow.speed_profile
    assert float(prof.reference_kmh) == 50.0
    assert float(prof.speed_kmh(60.0)) == pytest.approx(20.0, abs=1e-9)  # at the hump
    assert float(prof.speed_kmh(0.0)) == pytest.approx(50.0, abs=1e-9)   # before braking


def test_seed_is_the_default_and_toml_street_table(tmp_path):
    seed = jaxhump.Street.seed()
    assert road_from_args(_args([]), seed) is seed
    cfg = tmp_path / "p.toml"
    cfg.write_text('[street]\nprofile = "round_top"\nhumps = 2\nspacing = 50.0\n'
                   '[street.hump]\nheight = 0.09\n')
    st = road_from_args(_args(["--params", str(cfg)]))
    assert [float(p) for p in st.positions] == [20.0, 70.0] and float(st.humps[0].h) == 0.09
    over = road_from_args(_args(["--params", str(cfg), "--spacing", "70", "--hump", "h=0.05"]))
    assert [float(p) for p in over.positions] == [20.0, 90.0] and float(over.humps[0].h) == 0.05
    bad = tmp_path / "b.toml"
    bad.write_text('[street]\nprofile = "round_top"\ngap = 3\n')
    with pytest.raises(ValueError, match=r"\[street\] gap = 3 is an unknown key \(accepted: "
                                         r"profile, hump, humps, spacing"):
        road_from_args(_args(["--params", str(bad)]))


@pytest.mark.parametrize("argv, text", [
    ("--profile roundtop", "--profile = 'roundtop' is not one of seed, round-top"),
    ("--profile round_top --hump h=-0.01",
     "--hump: RoundTop.h = -0.01 m is outside the accepted range (0, 0.3] m"),
    ("--profile round_top --hump width=3", "--hump: unknown field(s) ['width'] of profile"),
    ("--profile round_top --hump length=-2",
     "--hump: RoundTop.length = -2 m is outside the accepted range (0, 50] m"),
    ("--profile round_top --humps 3", "--humps = 3 needs --spacing M"),
    ("--profile round_top --humps 3 --spacing 2",
     "--spacing = 2 m is outside the accepted range [3.7, inf) m"),
    ("--profile round_top --positions 0,2",
     "--positions: Street humps 0 (RoundTop, 0-3.7 m) and 1 (RoundTop) overlap"),
    ("--profile trapezoid --humps 2 --spacing 0.6 --enveloping moving_average "
     "--contact-length 0.8", "--contact-length: MovingAverage reach (contact length) = 0.8 m "
     "is outside the accepted range (0, 0.6] m"),
    ("--profile round_top --enveloping moving_average --contact-length -0.2",
     "--contact-length = -0.2 m is outside the accepted range (0, inf) m"),
    ("--profile round_top --slow-to 60", "--slow-to = 60 km/h is outside the accepted range "
     "(0, 50] km/h"),
    ("--profile round_top --slow-to 20 --braking 0", "--braking = 0 m/s^2 is outside"),
    ("--humps 3", "--humps: options of a street of standard humps; give --profile"),
    ("--profile round_top --road h=0.1", "--road sets the seed road's fields"),
    ("--profile round_top --positions 0,60 --humps 2", "give --positions, or --humps"),
    ("--profile round_top --contact-length 0.3",
     "--contact-length: not used with --enveloping none"),
    ("--profile round_top --braking 2", "--braking: used only with --slow-to KMH"),
])
def test_bad_street_options_are_one_line_before_any_work(tmp_path, capsys, argv, text):
    out = tmp_path / "o"
    assert main(["simulate", "--out", str(out), *argv.split()]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("jaxhump simulate: error: "), err
    assert text in err[0], err[0]
    assert not out.exists() or not any(out.iterdir())


def test_comfort_and_simulate_commands_drive_the_street(tmp_path, capsys):
    # The issue's command at tiny settings: two humps 8 m apart, two speeds.
    street_argv = ["--vehicle-preset", "mid_size_car", "--profile", "round_top", "--hump",
                   "height=0.075", "length=3.7", "--humps", "2", "--spacing", "8",
                   "--first-at", "5", "--enveloping", "moving_average"]
    out = tmp_path / "c"
    rc = main(["comfort", *street_argv, "--speed", "30:40:num=2", "--t-on", "0",
               "--dt-save", "0.002", "--threshold", "0.315", "--no-progress", "--out",
               str(out)])
    assert rc == 0, capsys.readouterr().err
    printed = capsys.readouterr().out
    assert "(2 humps), 30-40 km/h" in printed
    car = vehicles.preset("mid_size_car")
    street = jaxhump.Street.equally_spaced(jaxhump.RoundTop(0.075, 3.7), 2, 8.0, first_at=5.0,
                                           enveloping=jaxhump.MovingAverage(0.2))
    ds = jaxhump.comfort_vs_speed(car, street, [30.0, 40.0], t_on=0.0, dt_save=0.002,
                                  progress=False)
    import xarray as xr

    with xr.open_dataset(out / "comfort_vs_speed.nc") as saved:
        np.testing.assert_allclose(saved["wk_rms"].values, ds["wk_rms"].values, rtol=1e-12)
        assert saved.attrs["layout"].startswith("2 x RoundTop h=0.075 length=3.7 at 5-13 m")
    summary = json.loads((out / "bands.json").read_text())
    assert summary["n_humps"] == 2 and summary["layout"] == saved.attrs["layout"]
    assert (out / "comfort_vs_speed.png").stat().st_size > 1000

    sim = tmp_path / "s"
    assert main(["simulate", *street_argv, "--speed", "30", "--t-end", "1.5", "--dt-save",
                 "0.002", "--out", str(sim)]) == 0
    data = np.load(sim / "response_30kmh.npz")
    res = jaxhump.simulate(car, street, 30.0, 1.5, dt_save=0.002)
    np.testing.assert_allclose(data["body_acc"], np.asarray(res.body_acc), rtol=1e-12,
                               atol=1e-12)
    assert np.max(np.abs(data["body_acc"])) > 0.5       # the humps were felt


def test_a_scan_gets_the_endless_street_and_refuses_finite_layouts(capsys, tmp_path):
    args = _args("--profile round_top --hump height=0.05 length=1.5 --spacing 12 "
                 "--enveloping moving_average".split())
    street = road_from_args(args, periodic=True)
    assert street.is_periodic and float(street.period_length) == 12.0
    assert float(street.hump_period(10.0)) == pytest.approx(1.2)
    ref = jaxhump.Street.periodic(jaxhump.RoundTop(h=0.05, length=1.5), 12.0, first_at=20.0,
                                  enveloping=jaxhump.MovingAverage(0.2))
    p = np.linspace(0.0, 60.0, 601)
    np.testing.assert_array_equal(np.asarray(street.height(p)), np.asarray(ref.height(p)))
    for extra, flag in (("--humps 3", "--humps"), ("--positions 0,12", "--positions"),
                        ("--slow-to 20", "--slow-to")):
        with pytest.raises(ValueError, match=flag):
            road_from_args(_args(f"--profile round_top --spacing 12 {extra}".split()),
                           periodic=True)
    # At the command line: one line, exit 2, before anything is computed.
    assert main(["scan", "--profile", "round_top", "--humps", "3", "--spacing", "12",
                 "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--humps" in err[0] and "endless street" in err[0]
    assert not (tmp_path / "out").exists()


def test_a_params_file_without_a_street_table_leaves_the_seed_road(tmp_path):
    params = tmp_path / "car.toml"
    params.write_text("[vehicle]\nm_b = 1200.0\n[road]\nh = 0.03\n")
    seed = jaxhump.Street.seed(h=0.03)
    assert road_from_args(_args(["--params", str(params)]), seed) is seed
    assert road_from_args(_args(["--params", str(params)]), seed, periodic=True) is seed
