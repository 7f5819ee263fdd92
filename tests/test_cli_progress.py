"""Progress bars show on a terminal only, and never when quiet."""

import io

import pytest

from jaxhump.core import progress as _progress
from jaxhump.core.progress import progress, set_quiet


class _Terminal(io.StringIO):
    def isatty(self):
        return True


@pytest.fixture(autouse=True)
def _loud():
    set_quiet(False)
    yield
    set_quiet(False)


def test_no_bar_in_a_log_file():
    log = io.StringIO()  # not a terminal, as a file, a pipe or a CI log
    assert sum(progress(range(5), desc="scan", file=log)) == 10
    assert log.getvalue() == ""


def test_bar_on_a_terminal():
    term = _Terminal()
    list(progress(range(5), desc="scan", file=term))
    assert "scan" in term.getvalue() and "5/5" in term.getvalue()


@pytest.mark.parametrize("how", ["quiet", "caller"])
def test_no_bar_when_quiet_or_switched_off(how):
    term = _Terminal()
    if how == "quiet":
        set_quiet(True)
    bar = progress(total=3, desc="scan", file=term, disable=(how == "caller"))
    bar.update(3)
    bar.close()
    assert term.getvalue() == ""
    assert _progress._quiet is (how == "quiet")


def test_cli_quiet_switch(tmp_path):
    from jaxhump.cli import main

    # Refused at once (bad speed), but the switch is set first, as for any command.
    assert main(["simulate", "--speed", "-1", "--out", str(tmp_path / "o"), "-q"]) == 2
    assert _progress._quiet is True
