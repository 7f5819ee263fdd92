"""Every expected failure of the command line is one line and an exit status, before any work.

The reproductions of the careless-user probes (issue 13, items 4-6) for simulate, scan,
comfort and optimize: an `--out` that cannot be written, a negative threshold, a bad
`--step-kmh`, a diverging objective. Each is run as the user runs it, in a subprocess, and
must print exactly one line `jaxhump COMMAND: error: ...` (no traceback), exit with 2 for bad
input or 1 for a failure, and leave no output files behind.
"""

import json
import os
import subprocess
import sys

import pytest

from jaxhump.cli import _in_option_names, build_parser, command_parsers, main

# Tiny runs: the checks must fire before these would compile anything.
CHEAP = {
    "simulate": ["--t-end", "0.05"],
    "scan": ["--v-min", "50", "--v-max", "50", "--t-end", "0.1", "--chunk-size", "1"],
    "comfort": ["--speeds", "40", "41", "1", "--n-humps", "1"],
}


def _jaxhump(*argv, cwd=None):
    proc = subprocess.run([sys.executable, "-m", "jaxhump.cli", *argv], capture_output=True,
                          text=True, timeout=300, check=False, cwd=cwd)
    lines = proc.stderr.strip().splitlines()
    return proc.returncode, lines


def _assert_one_line(lines, command, *fragments):
    assert len(lines) == 1, lines
    assert lines[0].startswith(f"jaxhump {command}: error: "), lines[0]
    for fragment in fragments:
        assert fragment in lines[0], lines[0]


@pytest.mark.parametrize("command", sorted(CHEAP))
def test_out_naming_a_file(tmp_path, command):
    (tmp_path / "f").write_text("mine")
    rc, lines = _jaxhump(command, *CHEAP[command], "--out", str(tmp_path / "f"))
    assert rc == 2
    _assert_one_line(lines, command, "--out", "is a file, not a folder")
    assert (tmp_path / "f").read_text() == "mine"


@pytest.mark.parametrize("command", sorted(CHEAP))
def test_out_under_a_file(tmp_path, command):
    (tmp_path / "f").write_text("mine")
    rc, lines = _jaxhump(command, *CHEAP[command], "--out", str(tmp_path / "f" / "sub"))
    assert rc == 2
    _assert_one_line(lines, command, "--out", "is a file, so no folder can be made under it")


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders; the "
                    "unwritable folder is covered by test_cli_outputs (simulated refusal) and "
                    "by the folder under a file above")
@pytest.mark.parametrize("command", sorted(CHEAP))
def test_out_read_only(tmp_path, command):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    try:
        rc, lines = _jaxhump(command, *CHEAP[command], "--out", str(ro))
    finally:
        ro.chmod(0o755)
    assert rc == 2
    _assert_one_line(lines, command, "--out", "cannot write in the folder")


@pytest.mark.parametrize("command", sorted(CHEAP))
def test_out_holding_a_file_jaxhump_did_not_write(tmp_path, command):
    name = {"simulate": "response_54kmh.png", "scan": "scan.nc",
            "comfort": "bands.json"}[command]
    (tmp_path / name).write_text("mine")
    rc, lines = _jaxhump(command, *CHEAP[command], "--out", str(tmp_path))
    assert rc == 2
    _assert_one_line(lines, command, f"'{name}' there was not written by jaxhump")
    assert sorted(os.listdir(tmp_path)) == [name] and (tmp_path / name).read_text() == "mine"


@pytest.mark.parametrize("threshold", ["-1", "-0.001", "nan"])
def test_comfort_threshold_must_not_be_negative(tmp_path, threshold):
    out = tmp_path / "new"
    rc, lines = _jaxhump("comfort", *CHEAP["comfort"], "--threshold", threshold,
                         "--out", str(out))
    assert rc == 2
    _assert_one_line(lines, "comfort", f"--threshold = {threshold}")
    assert not out.exists()  # the folder the check made is gone again


@pytest.mark.parametrize("command, argv, fragment", [
    ("scan", ["--v-min", "40", "--v-max", "60", "--step", "1e-9"], "--step = 1e-09 km/h makes"),
    ("comfort", ["--speeds", "40", "60", "1e-9"], "--speeds STEP = 1e-09 km/h makes"),
])
def test_a_speed_grid_too_fine_to_hold_is_refused(tmp_path, command, argv, fragment):
    rc, lines = _jaxhump(command, *argv, "--out", str(tmp_path / "o"))
    assert rc == 2
    _assert_one_line(lines, command, fragment)
    assert not (tmp_path / "o").exists()


def test_optimize_refuses_a_bad_step_before_the_search(tmp_path):
    # Refused before the search: no history.npz or design.json appears, and a folder of an
    # earlier run is left as it was (here, a file of the user's).
    (tmp_path / "notes.txt").write_text("mine")
    for step, fragment in (("-1", "--step-kmh = -1 km/h is outside the accepted range"),
                           ("1e-9", "--step-kmh = 1e-09 km/h would make each verification")):
        rc, lines = _jaxhump("optimize", "--step-kmh", step, "--out", str(tmp_path))
        assert rc == 2
        _assert_one_line(lines, "optimize", fragment)
    assert sorted(os.listdir(tmp_path)) == ["notes.txt"]


def test_optimize_refuses_an_out_under_a_file_before_the_search(tmp_path):
    (tmp_path / "f").write_text("mine")
    rc, lines = _jaxhump("optimize", "--out", str(tmp_path / "f" / "design"))
    assert rc == 2
    _assert_one_line(lines, "optimize", "--out", "is a file, so no folder can be made under it")


def test_diverging_objective_is_one_line_naming_real_options(tmp_path, capsys):
    # Springs 1e10 N/m make the fixed-step objective blow up at every evaluation.
    cfg = tmp_path / "design.toml"
    cfg.write_text("[design]\nwindow = [0.3, 0.6]\nn_above = 1\nstep_kmh = 15.0\n")
    out = tmp_path / "out"
    rc = main(["optimize", "--config", str(cfg), "--v-min", "35", "--v-limit", "50",
               "--width-bounds", "2.0", "3.5", "--duty-bounds", "0.15", "0.45", "--n-speeds",
               "2", "--n-phases", "1", "--starts", "1", "--steps", "1", "--no-lyapunov",
               "--vehicle", "k_f1=1e10", "k_r1=1e10", "--out", str(out), "-q"])
    assert rc == 1
    lines = capsys.readouterr().err.strip().splitlines()
    _assert_one_line(lines, "optimize", "--dt", "--vehicle")
    parser = command_parsers(build_parser())["optimize"]
    named = {w.strip("(),;") for w in lines[0].split() if w.startswith("--")}
    assert named <= {s for a in parser._actions for s in a.option_strings}, named
    assert not out.exists()


def test_solver_failure_is_one_line_exit_1_naming_the_options(tmp_path):
    out = tmp_path / "o"
    rc, lines = _jaxhump("simulate", *CHEAP["simulate"], "--max-steps", "2", "--out", str(out))
    assert rc == 1
    _assert_one_line(lines, "simulate", "--max-steps = 2", "raise --max-steps",
                     "--rtol/--atol")
    assert not out.exists()


def test_library_hints_are_spelled_as_the_commands_options():
    scan = command_parsers(build_parser())["scan"]
    text = _in_option_names("the solver failed (step limit 12 per hump period reached); "
                            "raise max_steps, loosen rtol/atol or pass on_failure='nan'", scan)
    assert text.endswith("raise --max-steps, loosen --rtol/--atol or pass --on-failure nan")
    # Words that are no option of the command stay as they are.
    assert _in_option_names("speeds_kmh is empty", scan) == "speeds_kmh is empty"


def test_usage_errors_are_one_line_too(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["comfort", "--threshold", "0.3", "--relative", "2"])
    assert exc.value.code == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert lines == ["jaxhump comfort: error: argument --relative: not allowed with argument "
                     "--threshold (see jaxhump comfort --help)"]


def test_unexpected_exception_keeps_its_traceback(monkeypatch, capsys):
    from jaxhump.cli import simulate as _cli_simulate

    def broken(args):
        return {}["no such key"]

    monkeypatch.setattr(_cli_simulate, "run", broken)
    assert main(["simulate"]) == 1
    err = capsys.readouterr().err
    assert "Traceback" in err and "KeyError" in err and "please report it" in err


def test_quiet_prints_results_only(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["simulate", *CHEAP["simulate"], "--out", str(out), "-q"]) == 0
    printed = capsys.readouterr()
    assert printed.out.strip().splitlines() == [
        line for line in printed.out.strip().splitlines() if "RMS body acceleration" in line]
    assert printed.err == ""
    assert sorted(p.name for p in out.iterdir() if not p.name.startswith(".")) == [
        "response_54kmh.npz", "response_54kmh.png"]
    manifest = json.loads((out / ".jaxhump-outputs.json").read_text())
    assert set(manifest["files"]) == {"response_54kmh.npz", "response_54kmh.png"}
