"""Traced programs kept on disk (`jaxhump.numerics.traces`): a new process skips the scan's trace,
with the same answers bit for bit; keys that tell apart what changes a trace; damaged
entries refused; everything the key cannot pin traced as usual."""

import textwrap

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from _probes import COMPILER_LOG, run_probe

import jaxhump
from jaxhump.model.vector_field import ModelArgs, vector_field
from jaxhump.numerics import traces as _traces
from jaxhump.numerics.traces import _fingerprint, _NotStorable, stored_jit

_PROBE = COMPILER_LOG + textwrap.dedent("""
    import json
    import jaxhump
    import jaxhump.numerics.scan_fixed as fixed

    traced = []
    real_chunk = fixed._chunk

    def counting(*args):  # runs at trace time only
        traced.append(1)
        return real_chunk(*args)

    fixed._chunk = counting
    ds = jaxhump.scan_speeds(jaxhump.Vehicle(), jaxhump.Street.seed(), [50.0, 52.0], t_end=0.6,
                             t_transient=0.2, x0="seed", chunk_size=2,
                             options=jaxhump.SolverOptions(loop="scan", dt=2e-3),
                             classify=False, progress=False)
    print(json.dumps({
        "traced": len(traced),
        "hits": [m for m in messages if "cache hit" in m and "_chunk_call" in m],
        "poincare": ds.poincare.values.tolist(),
        "rms": ds.rms_state.values.tolist(),
    }))
""")


def _probe(folder, **env_extra):
    return run_probe(_PROBE, folder, **env_extra)


def test_a_second_process_skips_the_trace_with_the_same_answers(tmp_path):
    folder = tmp_path / "cache"
    first = _probe(folder)
    assert first["traced"] == 1
    entries = sorted(p.name for p in (folder / "traces").iterdir())
    # The scan's chunk, and the road's corners of its set-up.
    assert [e.split("-")[0] for e in entries] == ["_chunk_call", "_unit_speed_kinks"], entries
    second = _probe(folder)
    assert second["traced"] == 0, "the second process traced the scan again"
    assert len(second["hits"]) == 1, second["hits"]  # and compiled nothing either
    assert sorted(p.name for p in (folder / "traces").iterdir()) == entries
    for name in ("poincare", "rms"):
        np.testing.assert_array_equal(np.array(second[name]), np.array(first[name]))
    # Switched off, the scan is traced as before, and gives the same answers.
    off = _probe(tmp_path / "off", JAXHUMP_NO_TRACES="1")
    assert off["traced"] == 1 and not (tmp_path / "off" / "traces").exists()
    np.testing.assert_array_equal(np.array(off["poincare"]), np.array(first["poincare"]))


@pytest.fixture
def store(tmp_path, monkeypatch):
    """An empty traces folder of its own for each test (`JAXHUMP_CACHE_DIR` is read at
    each call)."""
    monkeypatch.setenv("JAXHUMP_CACHE_DIR", str(tmp_path))
    monkeypatch.delenv("JAXHUMP_NO_TRACES", raising=False)
    return tmp_path / "traces"


def _field_inputs(smoothing=0.0):
    args = ModelArgs(vehicle=jaxhump.Vehicle(), road=jaxhump.Street.seed(),
                     speed=jnp.asarray(12.0), smoothing=smoothing)
    y = np.linspace(-0.01, 0.01, 8)
    return jnp.asarray(0.3), y, args


def test_a_stored_program_equals_the_function_and_is_read_back(store, monkeypatch):
    t, y, args = _field_inputs()
    jitted = eqx.filter_jit(vector_field)  # the same program, traced as usual
    direct = np.asarray(jitted(t, y, args))
    field = stored_jit(vector_field)
    np.testing.assert_array_equal(np.asarray(field(t, y, args)), direct)
    files = list(store.iterdir())
    assert len(files) == 1 and files[0].name.startswith("vector_field-")
    # A new wrapper (a new process's) reads the entry instead of tracing.
    fresh = stored_jit(vector_field)
    fresh._jitted = None  # only the stored program can answer
    with monkeypatch.context() as m:
        m.setattr(_traces.StoredJit, "_export",
                  lambda *a: pytest.fail("the program was traced again"))
        np.testing.assert_array_equal(np.asarray(fresh(t, y, args)), direct)
        # Other array values, the same program.
        np.testing.assert_array_equal(np.asarray(fresh(t, 2 * y, args)),
                                      np.asarray(jitted(t, 2 * y, args)))
    assert len(list(store.iterdir())) == 1
    # Another static value (the smoothing), a program of its own.
    field(*_field_inputs(smoothing=1e-4))
    assert len(list(store.iterdir())) == 2
    assert not [p for p in store.iterdir() if p.name.endswith(".tmp")]


def test_a_damaged_entry_is_reported_and_rewritten(store):
    t, y, args = _field_inputs()
    stored_jit(vector_field)(t, y, args)
    (path,) = store.iterdir()
    blob = bytearray(path.read_bytes())
    blob[-10] ^= 0xFF
    path.write_bytes(bytes(blob))
    with pytest.warns(RuntimeWarning, match="failed its check"):
        out = stored_jit(vector_field)(t, y, args)
    np.testing.assert_array_equal(np.asarray(out),
                                  np.asarray(eqx.filter_jit(vector_field)(t, y, args)))
    assert _traces._read(path) is not None  # written anew, whole


def test_what_the_key_cannot_pin_is_traced_as_usual(store):
    t, y, args = _field_inputs()

    def local_field(t, y, args):  # not a module-level function of jaxhump
        return vector_field(t, y, args)

    np.testing.assert_array_equal(np.asarray(stored_jit(local_field)(t, y, args)),
                                  np.asarray(eqx.filter_jit(vector_field)(t, y, args)))
    # Under a transformation the arguments are tracers: no program of its own is stored.
    field = stored_jit(vector_field)
    jac = jax.jacfwd(lambda y_: field(t, y_, args))(jnp.asarray(y))
    np.testing.assert_allclose(jac, jax.jacfwd(lambda y_: vector_field(t, y_, args))(
        jnp.asarray(y)), rtol=1e-12, atol=1e-12)
    assert not store.exists() or not list(store.iterdir())


def test_fingerprints_pin_values_and_refuse_what_they_cannot_pin():
    meshes = []
    # Non-array leaves by value, to the last bit; arrays by type only.
    assert _fingerprint(0.1, meshes) != _fingerprint(np.nextafter(0.1, 1.0).item(), meshes)
    assert _fingerprint(np.zeros(3), meshes) == _fingerprint(np.ones(3), meshes)
    assert _fingerprint(np.zeros(3), meshes) != _fingerprint(np.zeros(4), meshes)
    assert _fingerprint(np.zeros(3), meshes) != _fingerprint(np.zeros(3, np.float32), meshes)
    assert _fingerprint(jnp.asarray(1.0), meshes) != _fingerprint(1.0, meshes)
    # The package's own objects, diffrax's solvers and their settings are pinned.
    assert _fingerprint((jaxhump.Vehicle(), diffrax.Dopri8()), meshes) == \
        _fingerprint((jaxhump.Vehicle(), diffrax.Dopri8()), meshes)
    assert _fingerprint(diffrax.Dopri8(), meshes) != _fingerprint(diffrax.Dopri5(), meshes)
    assert _fingerprint(jaxhump.SolverOptions(dt=1e-3), meshes) != \
        _fingerprint(jaxhump.SolverOptions(dt=2e-3), meshes)

    class Mine:
        pass

    for value in (lambda x: x, Mine(), Mine, object(), {1: 2.0}):
        with pytest.raises(_NotStorable):
            _fingerprint(value, meshes)
