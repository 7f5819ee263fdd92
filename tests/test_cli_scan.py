"""`jaxhump scan` end to end on a small range, and its argument errors."""

import subprocess
import sys

import numpy as np
import pytest

import jaxhump
from jaxhump.cli import main

# Same protocol as tests/test_scan.py's fixture, so the compiled scan is shared.
ARGS = ["scan", "--v-min", "50", "--v-max", "50.4", "--step", "0.2", "--t-end", "1.5",
        "--t-transient", "0.5", "--chunk-size", "2", "--no-progress"]


def test_scan_end_to_end(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(ARGS + ["--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "regions of motion" in printed and "km/h" in printed
    ds = jaxhump.load_scan(out / "scan.nc")
    np.testing.assert_allclose(ds.speed.values, [50.0, 50.2, 50.4])
    assert ds.attrs["t_transient"] == 0.5 and "motion" in ds
    for name in ("bifurcation_x_b.png", "bifurcation_theta.png"):
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # Every region printed is one of the classes, with its bounds among the speeds.
    for label, lo, hi in jaxhump.motion_regions(ds.speed.values, ds.motion.values):
        assert f"{lo:7.2f} - {hi:7.2f} km/h  {label}" in printed


def test_fixed_steps(tmp_path):
    out = tmp_path / "run"
    assert main(ARGS + ["--fixed-steps", "--dt", "1e-3", "--out", str(out)]) == 0
    ds = jaxhump.load_scan(out / "scan.nc")
    assert ds.attrs["loop"] == "scan" and ds.attrs["dt"] == 1e-3
    assert ds.attrs["steps_per_period"] >= 32 and not ds.failed.any()
    assert ds.attrs["locate_switches"] == 0
    located = tmp_path / "located"
    assert main(ARGS + ["--fixed-steps", "--dt", "1e-3", "--locate-switches", "--out",
                        str(located)]) == 0
    ds_located = jaxhump.load_scan(located / "scan.nc")
    assert ds_located.attrs["locate_switches"] == 1
    assert np.all(ds_located.num_steps.values > ds.num_steps.values)  # steps split at switches


def test_params_file_and_overrides(tmp_path, capsys):
    params = tmp_path / "car.toml"
    params.write_text("[vehicle]\nm_b = 1200.0\n[road]\nh = 0.03\n")
    out = tmp_path / "run"
    argv = ARGS + ["--params", str(params), "--road", "A=0.001", "--out", str(out)]
    assert main(argv) == 0
    ds = jaxhump.load_scan(out / "scan.nc")
    assert ds.attrs["vehicle_m_b"] == 1200.0
    assert ds.attrs["road_h"] == 0.03 and ds.attrs["road_A"] == 0.001


@pytest.mark.parametrize(
    "extra, match",
    [
        (["--v-min", "-5"], "--v-min = -5"),
        (["--step", "0"], "--step = 0"),
        (["--v-max", "40"], "--v-max = 40"),
        (["--t-transient", "2"], "--t-transient = 2"),
        (["--params", "no_such_file.toml"], "does not exist"),
        (["--vehicle", "m_x=3"], "unknown key"),
        (["--vehicle", "m_b=heavy"], "vehicle parameter m_b = 'heavy' is not a number"),
        (["--road", "n_humps=inf"], "road n_humps = inf is outside the accepted range"),
        (["--fixed-steps"], "--fixed-steps needs --dt"),
        (["--locate-switches"], "--locate-switches needs --fixed-steps and --dt"),
    ],
)
def test_bad_arguments(tmp_path, capsys, extra, match):
    assert main(ARGS + extra + ["--out", str(tmp_path)]) == 2
    assert match in capsys.readouterr().err
    assert not (tmp_path / "scan.nc").exists()


def test_module_entry_point_reports_errors():
    proc = subprocess.run(
        [sys.executable, "-m", "jaxhump.cli", "scan", "--step", "-0.2"],
        capture_output=True, text=True, timeout=120, check=False,
    )
    assert proc.returncode == 2
    assert "--step = -0.2 km/h is outside the accepted range" in proc.stderr
