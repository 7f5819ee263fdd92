"""Ctrl-C that is heard while a compiled computation runs.

Python runs its SIGINT handler only between bytecodes of the main thread, so while the main
thread waits inside XLA (a long `simulate`, one chunk of a scan) Ctrl-C does nothing until
the computation returns. `wait_for(fn)` runs `fn` in a worker thread and waits for it in
short slices, so the interrupt reaches the main thread at once: the caller keeps what it had
finished and the abandoned computation runs on in the background until the process exits.

This is switched on by the command line (`set_responsive(True)`), which ends the process
right after it has written what was finished. Library calls run `fn` in the calling thread
(a notebook keeps its thread-local JAX settings, and no computation is left running), so
there an interrupt lands between chunks.
"""

from __future__ import annotations

import contextlib
import threading
from collections.abc import Callable

__all__ = ["abandoned", "deferred", "deferring", "request", "set_responsive", "wait_for"]

_responsive = False
_requested = threading.Event()
_deferring = 0
_WORKER = "jaxhump-compute"


def set_responsive(on: bool = True) -> None:
    """Make `wait_for` answer Ctrl-C at once (the command line) or between calls (default).

    Either way the record of an interrupt (`request`) is cleared.
    """
    global _responsive
    _responsive = bool(on)
    _requested.clear()


def request() -> None:
    """Record a Ctrl-C: every later `wait_for` raises KeyboardInterrupt at once.

    The command line's SIGINT handler calls this before it raises, so an interrupt that
    lands where it is swallowed (inside a library's callback, which only prints it) still
    stops the run at its next computation.
    """
    _requested.set()


@contextlib.contextmanager
def deferred():
    """Hold Ctrl-C while the block writes what finished (`deferring` is True inside).

    The command line's SIGINT handler records a first Ctrl-C that comes inside such a block
    and lets the block finish, so finished results are written whole; a second Ctrl-C still
    ends the process at once.

    Example:
        >>> from jaxhump.core.interrupt import deferred, deferring
        >>> with deferred():
        ...     deferring()
        True
    """
    global _deferring
    _deferring += 1
    try:
        yield
    finally:
        _deferring -= 1


def deferring() -> bool:
    """Whether a `deferred` block is running."""
    return _deferring > 0


def abandoned() -> bool:
    """Whether a computation `wait_for` gave up on (Ctrl-C) still runs."""
    return any(t.name == _WORKER and t.is_alive() for t in threading.enumerate())


def wait_for(fn: Callable, *args, poll_s: float = 0.05):
    """`fn(*args)`, interruptible by Ctrl-C while it runs when `set_responsive` is on.

    Args:
        fn: a blocking call (a compiled computation and the copy of its result to numpy).
        *args: its arguments.
        poll_s: how often, s, the main thread looks for an interrupt.

    Returns:
        What `fn` returns; what it raises is raised here.

    Raises:
        KeyboardInterrupt: at once on Ctrl-C (the computation is abandoned, not stopped).

    Example:
        >>> from jaxhump.core.interrupt import wait_for
        >>> wait_for(sum, [1, 2, 3])
        6
    """
    if _requested.is_set() and not _deferring:
        raise KeyboardInterrupt
    if not _responsive or threading.current_thread() is not threading.main_thread():
        return fn(*args)
    box: dict = {}

    def work():
        try:
            box["value"] = fn(*args)
        except BaseException as err:  # noqa: BLE001  (re-raised in the caller's thread)
            box["error"] = err

    worker = threading.Thread(target=work, name=_WORKER, daemon=True)
    worker.start()
    while worker.is_alive():
        worker.join(poll_s)  # KeyboardInterrupt arrives here, between slices
        if _requested.is_set() and not _deferring:
            raise KeyboardInterrupt
    if "error" in box:
        raise box["error"]
    return box["value"]
