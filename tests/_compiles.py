"""XLA compilations in this process, counted from JAX's monitoring events.

A check that refuses a value must do so before any computation is traced and compiled:
`with no_compilation(): ...` asserts that none was.
"""

import contextlib

import jax

_COMPILES = [0]


def _count(event: str, duration: float, **kwargs) -> None:
    if event.endswith("backend_compile_duration"):
        _COMPILES[0] += 1


jax.monitoring.register_event_duration_secs_listener(_count)


@contextlib.contextmanager
def no_compilation():
    before = _COMPILES[0]
    yield
    assert _COMPILES[0] == before, "an XLA computation was compiled before the value was refused"
