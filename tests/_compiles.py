"""XLA compilations in this process, counted from JAX's monitoring events.

A check that refuses a value must do so before any computation is traced and compiled:
`with no_compilation(): ...` asserts that none was. `Compiles` lists the programs compiled
(or loaded from the persistent cache) inside a `with` block, by name.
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


class Compiles:
    """The names of the programs compiled (or loaded from the cache) inside the block."""

    def __init__(self):
        self.names = []

    def __call__(self, event, duration, **kwargs):
        if event == "/jax/core/compile/backend_compile_duration":
            self.names.append(str(kwargs.get("fun_name", "")))

    def __enter__(self):
        jax.monitoring.register_event_duration_secs_listener(self)
        return self

    def __exit__(self, *exc):
        jax.monitoring.unregister_event_duration_listener(self)
