"""Ctrl-C at a random instant of every command that writes: the result is complete under
its final names (exit 0), or what finished is under partial names (exit 130), or nothing
was written (exit 130); never a partial result under a final name, never a staging folder
left behind.

Each command runs as a user runs it, in a subprocess, and gets one SIGINT at a random
instant (seeded; the seed is in the failure message) after its output folder was checked,
so the signal lands in the computation or in the writing. The sweep's store, which resumes
rather than writes a final result, is tested with kills of its own in test_sweep_store;
here its map, which is a final result, is checked.
"""

import os
import random
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import xarray as xr

import jaxhump
from jaxhump.cli.outputs import OutputSet, partial_name

SEED = random.randrange(2**31)

# Each job lasts well beyond the latest instant drawn, so most signals land in its work.
COMMANDS = {
    "simulate": (["--speed", "30", "--t-end", "400"], ["response_30kmh.npz",
                                                        "response_30kmh.png"]),
    "scan": (["--v-min", "20", "--v-max", "80", "--step", "0.25", "--t-end", "8",
              "--t-transient", "4", "--chunk-size", "16"],
             ["scan.nc", "bifurcation_x_b.png", "bifurcation_theta.png"]),
    "comfort": (["--speed", "20:80:0.1", "--n-humps", "20"],
                ["comfort_vs_speed.csv", "comfort_vs_speed.nc", "comfort_vs_speed.png",
                 "bands.json"]),
    "optimize": (["--v-min", "35", "--v-limit", "50", "--width-bounds", "2.0", "3.5",
                  "--duty-bounds", "0.15", "0.45", "--n-speeds", "2", "--n-phases", "1",
                  "--starts", "1", "--steps", "400", "--no-lyapunov"],
                 ["history.npz", "design.json", "report.html"]),
}


def test_ctrl_c_during_a_sweep_leaves_a_resumable_store_and_no_map(tmp_path):
    delay = random.Random(f"{SEED}-sweep").uniform(1.0, 7.0)
    what = f"sweep interrupted {delay:.2f} s after its start (seed {SEED})"
    store, png = tmp_path / "s.zarr", tmp_path / "map.png"
    argv = ["sweep", "--speed", "20:80:2", "--width", "0.9,1.1", "--duty", "0.5", "--height",
            "0.02", "--t-end", "3", "--t-transient", "1", "--dt", "0.001", "--chunk-size",
            "8", "--workers", "0", "--no-progress", "--plot", str(png), "--out", str(store)]
    proc = subprocess.Popen([sys.executable, "-m", "jaxhump.cli", *argv],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(delay)
    proc.send_signal(signal.SIGINT)
    _, stderr = proc.communicate(timeout=120)
    assert proc.returncode in (0, 130, -signal.SIGINT), f"{what}: {stderr[-2000:]}"
    if proc.returncode != 0:
        assert not png.exists(), what
    if store.exists():
        assert jaxhump.open_sweep(store).attrs["bad_chunks"] == [], what
    assert not list(tmp_path.glob(".jaxhump-staging-*")), what


def _interrupt(argv, out, delay, *, twice=False):
    """Run `jaxhump ARGV --out OUT -q`; SIGINT `delay` s after its staging folder appears."""
    proc = subprocess.Popen([sys.executable, "-m", "jaxhump.cli", *argv, "--out", str(out),
                             "-q"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while proc.poll() is None and time.monotonic() < deadline:
        if out.is_dir() and any(p.name.startswith(".jaxhump-staging-") for p in out.iterdir()):
            break
        time.sleep(0.02)
    time.sleep(delay)
    for _ in range(2 if twice else 1):
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
        time.sleep(0.3)
    stdout, stderr = proc.communicate(timeout=120)
    return proc.returncode, stdout, stderr


def _check_outcome(out, names, rc, stderr, what):
    listing = sorted(os.listdir(out)) if out.exists() else []
    final = [n for n in names if (out / n).exists()]
    partial = [n for n in names if (out / partial_name(n)).exists()]
    assert rc in (0, 130, -signal.SIGINT), f"{what}: exit {rc}\n{stderr[-2000:]}"
    if rc == 0:
        assert final == names and not partial, (what, listing)
    else:
        assert not final, f"{what}: a partial result under a final name: {listing}"
        if partial:
            assert "what finished is under partial names" in stderr, (what, stderr)
    return partial


@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_ctrl_c_at_a_random_instant(tmp_path, command):
    argv, names = COMMANDS[command]
    rng = random.Random(f"{SEED}-{command}")
    delay = rng.uniform(1.0, 7.0)
    what = f"{command} interrupted {delay:.2f} s into its work (seed {SEED})"
    out = tmp_path / "out"
    rc, _, stderr = _interrupt([command, *argv], out, delay)
    partial = _check_outcome(out, names, rc, stderr, what)
    assert not list(out.glob(".jaxhump-staging-*")), what
    if "scan.nc" in partial:
        with xr.open_dataset(out / partial_name("scan.nc")) as ds:
            assert ds.attrs["complete"] == 0 and 0 < ds.speed.size < 241, what
    if "comfort_vs_speed.nc" in partial:
        with xr.open_dataset(out / partial_name("comfort_vs_speed.nc")) as ds:
            assert ds.attrs["complete"] == 0 and 0 < ds.speed.size < 601, what
    if "history.npz" in partial:
        with np.load(out / partial_name("history.npz")) as h:
            assert 0 < h["accepted"].shape[0] < 400, what


def test_a_second_ctrl_c_stops_at_once_and_the_next_run_tidies_up(tmp_path):
    argv, names = COMMANDS["comfort"]
    out = tmp_path / "out"
    delay = random.Random(f"{SEED}-twice").uniform(0.5, 3.0)
    what = f"comfort interrupted twice {delay:.2f} s into its work (seed {SEED})"
    rc, _, stderr = _interrupt(["comfort", *argv], out, delay, twice=True)
    _check_outcome(out, names, rc, stderr, what)
    OutputSet(out, names, kind="comfort").check().discard()
    assert not list(out.glob(".jaxhump-staging-*")), (what, sorted(os.listdir(out)))
