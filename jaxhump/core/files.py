"""Reading the files users give: TOML, as UTF-8 text, with errors that name the file."""

from __future__ import annotations

import tomllib
from pathlib import Path

__all__ = ["read_toml"]


def read_toml(path, what: str = "parameter file") -> dict:
    """Read a TOML file, naming it as `what` in the errors.

    Raises:
        FileNotFoundError: the file does not exist.
        ValueError: the file is not UTF-8 text or not valid TOML.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{what} {str(path)!r} does not exist")
    data = path.read_bytes()
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as err:
        raise ValueError(f"{what} {str(path)!r} is not a UTF-8 text file (byte {err.start} is "
                         f"{data[err.start]:#04x}): a TOML file is expected") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise ValueError(f"{what} {str(path)!r} is not valid TOML: {err}") from None
