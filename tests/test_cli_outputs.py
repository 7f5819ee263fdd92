"""`OutputSet`: output folders checked before any work, files written as one set, and never
a file overwritten or deleted that jaxhump did not write."""

import os

import pytest

from jaxhump.cli.outputs import MANIFEST, OutputSet, partial_name


def _write(outs, **files):
    with outs:
        for name, text in files.items():
            outs.path(name).write_text(text)
    return outs


def test_writes_the_set_and_creates_the_folder(tmp_path):
    out = tmp_path / "a" / "b"
    outs = _write(OutputSet(out, ["x.txt", "y.txt"], kind="k"), **{"x.txt": "1", "y.txt": "2"})
    assert sorted(p.name for p in out.iterdir()) == sorted([MANIFEST, "x.txt", "y.txt"])
    assert [p.name for p in outs.files] == ["x.txt", "y.txt"]
    assert (out / "x.txt").read_text() == "1"


def test_nothing_is_visible_until_commit(tmp_path):
    outs = OutputSet(tmp_path, ["x.txt"], kind="k").check()
    outs.path("x.txt").write_text("new")
    assert not (tmp_path / "x.txt").exists()
    outs.commit()
    assert (tmp_path / "x.txt").read_text() == "new"


def test_a_failed_run_leaves_the_folder_as_it_was(tmp_path):
    _write(OutputSet(tmp_path, ["x.txt"], kind="k"), **{"x.txt": "old"})
    before = sorted(os.listdir(tmp_path))
    with pytest.raises(RuntimeError):
        with OutputSet(tmp_path, ["x.txt"], kind="k") as outs:
            outs.path("x.txt").write_text("half")
            raise RuntimeError("the solve failed")
    assert sorted(os.listdir(tmp_path)) == before
    assert (tmp_path / "x.txt").read_text() == "old"


def test_a_failed_run_removes_the_folders_it_created(tmp_path):
    out = tmp_path / "new" / "deeper"
    with pytest.raises(ValueError):
        with OutputSet(out, ["x.txt"], kind="k"):
            raise ValueError("bad input")
    assert list(tmp_path.iterdir()) == []


def test_a_rerun_replaces_its_own_files_and_drops_the_ones_it_no_longer_writes(tmp_path):
    _write(OutputSet(tmp_path, ["scan.nc", "panel_50kmh.png"], kind="scan"),
           **{"scan.nc": "1", "panel_50kmh.png": "1"})
    _write(OutputSet(tmp_path, ["scan.nc"], kind="scan"), **{"scan.nc": "2"})
    assert (tmp_path / "scan.nc").read_text() == "2"
    assert not (tmp_path / "panel_50kmh.png").exists()  # would mix two runs


def test_other_kinds_of_run_share_the_folder(tmp_path):
    _write(OutputSet(tmp_path, ["response_54kmh.png"], kind="simulate 54 km/h"),
           **{"response_54kmh.png": "s"})
    _write(OutputSet(tmp_path, ["design.json"], kind="optimize"), **{"design.json": "d"})
    _write(OutputSet(tmp_path, ["design.json"], kind="optimize"), **{"design.json": "e"})
    assert (tmp_path / "response_54kmh.png").read_text() == "s"
    assert (tmp_path / "design.json").read_text() == "e"


@pytest.mark.parametrize("kind", ["k", "other"])
def test_a_file_not_written_by_jaxhump_is_refused_by_name(tmp_path, kind):
    (tmp_path / "x.txt").write_text("the user's")
    with pytest.raises(ValueError, match=r"--out .*'x.txt' there was not written by jaxhump"):
        OutputSet(tmp_path, ["x.txt"], kind=kind).check()
    assert (tmp_path / "x.txt").read_text() == "the user's"
    assert sorted(os.listdir(tmp_path)) == ["x.txt"]  # no staging folder left behind


def test_a_file_changed_since_it_was_written_is_the_users(tmp_path):
    _write(OutputSet(tmp_path, ["x.txt", "y.txt"], kind="k"), **{"x.txt": "1", "y.txt": "1"})
    (tmp_path / "x.txt").write_text("edited by hand")
    with pytest.raises(ValueError, match="'x.txt' there was not written by jaxhump"):
        OutputSet(tmp_path, ["x.txt"], kind="k").check()
    (tmp_path / "y.txt").write_text("edited too")
    _write(OutputSet(tmp_path, ["z.txt"], kind="k"), **{"z.txt": "1"})
    # Neither edited file was replaced or deleted as a stale output of the run.
    assert (tmp_path / "x.txt").read_text() == "edited by hand"
    assert (tmp_path / "y.txt").read_text() == "edited too"


def test_a_file_of_another_run_kind_is_refused(tmp_path):
    _write(OutputSet(tmp_path, ["x.txt"], kind="simulate 54 km/h"), **{"x.txt": "1"})
    with pytest.raises(ValueError, match=r"belongs to another run \(simulate 54 km/h\)"):
        OutputSet(tmp_path, ["x.txt"], kind="scan").check()


def test_out_naming_a_file(tmp_path):
    (tmp_path / "f").write_text("x")
    with pytest.raises(ValueError, match="is a file, not a folder"):
        OutputSet(tmp_path / "f", ["x.txt"], kind="k").check()


def test_out_under_a_file(tmp_path):
    (tmp_path / "f").write_text("x")
    with pytest.raises(ValueError, match="'.*f' is a file, so no folder can be made under it"):
        OutputSet(tmp_path / "f" / "g" / "h", ["x.txt"], kind="k").check()


def test_a_name_that_is_a_folder_there(tmp_path):
    (tmp_path / "x.txt").mkdir()
    with pytest.raises(ValueError, match="'x.txt' there is a folder"):
        OutputSet(tmp_path, ["x.txt"], kind="k").check()


def test_a_folder_that_refuses_the_probe_file(tmp_path, monkeypatch):
    # What a read-only folder does for a normal user, simulated so that it holds for root too.
    import jaxhump.cli.outputs as outputs

    def refuse(**kw):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(outputs.tempfile, "mkdtemp", refuse)
    with pytest.raises(ValueError, match=r"cannot write in the folder \(Permission denied\)"):
        OutputSet(tmp_path / "new", ["x.txt"], kind="k").check()
    assert list(tmp_path.iterdir()) == []  # the folder it had made is gone again


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders (the "
                    "probe's failure is simulated in the test above)")
def test_read_only_folder(tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    try:
        with pytest.raises(ValueError, match="cannot write in the folder"):
            OutputSet(ro, ["x.txt"], kind="k").check()
        with pytest.raises(ValueError, match="cannot create the folder"):
            OutputSet(ro / "sub", ["x.txt"], kind="k").check()
    finally:
        ro.chmod(0o755)


def test_unannounced_file_is_refused(tmp_path):
    outs = OutputSet(tmp_path, ["x.txt"], kind="k").check()
    with pytest.raises(ValueError, match="not one of the files announced"):
        outs.path("y.txt")
    outs.discard()
    assert list(tmp_path.iterdir()) == []


def test_partial_name():
    assert partial_name("comfort_vs_speed.csv") == "comfort_vs_speed.partial.csv"
    assert partial_name("maps/a.b.png") == "maps/a.b.partial.png"
    assert partial_name("notes") == "notes.partial"


def _partial(outs, **files):
    with outs:
        for name, text in files.items():
            outs.path(name).write_text(text)
        outs.mark_partial()
    return outs


def test_an_interrupted_run_writes_under_partial_names_only(tmp_path):
    _write(OutputSet(tmp_path, ["x.txt", "y.txt"], kind="k"), **{"x.txt": "1", "y.txt": "1"})
    outs = _partial(OutputSet(tmp_path, ["x.txt", "y.txt"], kind="k"), **{"x.txt": "2"})
    assert [p.name for p in outs.files] == ["x.partial.txt"]
    # The earlier complete set is left whole, beside the partial file.
    assert sorted(os.listdir(tmp_path)) == [MANIFEST, "x.partial.txt", "x.txt", "y.txt"]
    assert (tmp_path / "x.txt").read_text() == "1"
    # A second interrupted run replaces the first one's partial files ...
    _partial(OutputSet(tmp_path, ["x.txt", "y.txt"], kind="k"), **{"y.txt": "3"})
    assert sorted(os.listdir(tmp_path)) == [MANIFEST, "x.txt", "y.partial.txt", "y.txt"]
    # ... and a complete run replaces everything of its kind.
    _write(OutputSet(tmp_path, ["x.txt"], kind="k"), **{"x.txt": "4"})
    assert sorted(os.listdir(tmp_path)) == [MANIFEST, "x.txt"]


def test_a_users_file_under_a_partial_name_is_refused(tmp_path):
    (tmp_path / "x.partial.txt").write_text("mine")
    with pytest.raises(ValueError, match="'x.partial.txt' there was not written by jaxhump"):
        OutputSet(tmp_path, ["x.txt"], kind="k").check()


def test_a_run_killed_between_its_moves_is_completed_by_the_next_run(tmp_path, monkeypatch):
    import jaxhump.cli.outputs as outputs

    _write(OutputSet(tmp_path, ["a.txt", "b.txt", "c.txt"], kind="k"),
           **{"a.txt": "old", "b.txt": "old", "c.txt": "old"})
    moves = []
    real_replace = os.replace

    def dies_after_one_file(src, dest):
        if str(dest).endswith(".txt"):
            if moves:
                raise SystemExit("killed")  # as a SIGKILL would: nothing after this runs
            moves.append(dest)
        real_replace(src, dest)

    monkeypatch.setattr(outputs.os, "replace", dies_after_one_file)
    outs = OutputSet(tmp_path, ["a.txt", "b.txt"], kind="k").check()
    for name in ("a.txt", "b.txt"):
        outs.path(name).write_text("new")
    with pytest.raises(SystemExit):
        outs.commit()
    monkeypatch.setattr(outputs.os, "replace", real_replace)
    # The folder now mixes two runs; the next run in it finishes the first one's commit.
    assert {(tmp_path / n).read_text() for n in ("a.txt", "b.txt")} == {"old", "new"}
    OutputSet(tmp_path, ["a.txt"], kind="k").check().discard()
    assert sorted(os.listdir(tmp_path)) == [MANIFEST, "a.txt", "b.txt"]
    assert [(tmp_path / n).read_text() for n in ("a.txt", "b.txt")] == ["new", "new"]
    _write(OutputSet(tmp_path, ["a.txt", "b.txt"], kind="k"), **{"a.txt": "3", "b.txt": "3"})


def test_staging_folders_of_dead_runs_go_and_others_stay(tmp_path):
    import json
    import socket
    import subprocess
    import sys

    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True, check=True).stdout.strip()
    here = socket.gethostname()
    folders = {"dead": {"pid": int(dead), "host": here},
               "alive": {"pid": os.getppid(), "host": here},
               "elsewhere": {"pid": int(dead), "host": here + "-other"},
               "unowned": None,
               "this process's, done": {"pid": os.getpid(), "host": here}}
    for name, owner in folders.items():
        path = tmp_path / f".jaxhump-staging-{name}"
        path.mkdir()
        if owner is not None:
            (path / ".owner.json").write_text(json.dumps(owner))
    OutputSet(tmp_path, ["x.txt"], kind="k").check().discard()
    left = sorted(p.name.removeprefix(".jaxhump-staging-") for p in tmp_path.iterdir())
    assert left == ["alive", "elsewhere", "unowned"]


def test_a_manifest_naming_paths_outside_its_folder_touches_nothing_there(tmp_path):
    import json

    out, victim = tmp_path / "out", tmp_path / "victim.txt"
    _write(OutputSet(out, ["x.txt"], kind="k"), **{"x.txt": "1"})
    victim.write_text("theirs")
    outside = tmp_path / ".jaxhump-staging-outside"
    outside.mkdir()
    (outside / "keep").write_text("theirs")
    st = victim.stat()
    data = json.loads((out / MANIFEST).read_text())
    data["files"]["../victim.txt"] = {"kind": "k", "stamp": [st.st_size, st.st_mtime_ns]}
    data["pending"] = {"staging": "../.jaxhump-staging-outside", "kind": "k",
                       "remove": ["../victim.txt"], "add": {}}
    (out / MANIFEST).write_text(json.dumps(data))
    _write(OutputSet(out, ["x.txt"], kind="k"), **{"x.txt": "2"})
    assert victim.read_text() == "theirs" and (outside / "keep").read_text() == "theirs"
    assert (out / "x.txt").read_text() == "2"
