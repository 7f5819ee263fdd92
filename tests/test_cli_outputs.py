"""`OutputSet`: output folders checked before any work, files written as one set, and never
a file overwritten or deleted that jaxhump did not write."""

import os

import pytest

from jaxhump.cli.outputs import MANIFEST, OutputSet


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
