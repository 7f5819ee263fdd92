"""Progress bars that show on a terminal or in a notebook, and nowhere else.

Every progress bar of the package comes from `progress` (also importable as `tqdm`, so a
call site keeps its `tqdm(...)` call). Where output goes to a file, a pipe or a CI log
the bar is switched off (tqdm's `disable=None`), so logs hold no carriage-return
frames; the command line's `-q/--quiet` switches every bar off with `set_quiet`.
"""

from __future__ import annotations

__all__ = ["progress", "set_quiet", "tqdm"]

_quiet = False


def set_quiet(quiet: bool = True) -> None:
    """Switch every progress bar of the package off (`True`) or back on (`False`)."""
    global _quiet
    _quiet = bool(quiet)


def progress(iterable=None, *, disable: bool | None = False, **kw):
    """A tqdm progress bar, shown only on a terminal or in a notebook, and not when quiet.

    Args:
        iterable: what to iterate over (or None with `total=` and `update()` calls).
        disable: True hides the bar (a caller's `progress=False`); False or None shows it
            where it can be seen.
        **kw: passed to tqdm (`total`, `desc`, `unit`, ...).

    Returns:
        A `tqdm` instance (the notebook widget in Jupyter).

    Example:
        >>> from jaxhump.core.progress import progress
        >>> sum(progress(range(3), desc="demo"))
        3
    """
    from tqdm.auto import tqdm as auto_tqdm
    from tqdm.autonotebook import tqdm as notebook_tqdm
    from tqdm.std import tqdm as std_tqdm

    if disable or _quiet:
        disable = True
    elif notebook_tqdm is std_tqdm:  # not in a notebook (tqdm.auto adds asyncio either way)
        disable = None  # tqdm's rule: off unless the output stream is a terminal
    else:
        disable = False  # a notebook widget: the notebook is where the user looks
    return auto_tqdm(iterable, disable=disable, **kw)


tqdm = progress
