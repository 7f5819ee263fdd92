"""The README's first Python example runs as written."""

from __future__ import annotations

import pathlib
import re

README = pathlib.Path(__file__).resolve().parents[1] / "README.md"


def first_python_block(text: str) -> str | None:
    match = re.search(r"^```python\n(.*?)^```", text, flags=re.S | re.M)
    return None if match is None else match.group(1)


def test_readme_example_runs():
    code = first_python_block(README.read_text())
    assert code is not None, "README.md has no ```python example"
    exec(compile(code, str(README), "exec"), {"__name__": "__readme__"})
