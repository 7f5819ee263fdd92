"""The scan's compiled program: free of host callbacks, kept in the persistent cache, shared
by nearby problem sizes (bucketed period counts) without changing the answers."""

import textwrap

import equinox._errors as eqx_errors
import jax
import numpy as np
import pytest
from _compiles import Compiles
from _probes import COMPILER_LOG, run_probe

import jaxhump
import jaxhump.analysis.scan as scan_module
from jaxhump.cli.scan import speed_range

# tests/test_scan.py's protocol, so that the compiled program is shared with it. Its counts
# (7 transient segments, 14 recorded periods) are not powers of two: both are padded.
SPEEDS = speed_range(50.0, 50.4, 0.2)
KW = {"t_end": 1.5, "t_transient": 0.5, "chunk_size": 2, "progress": False}


@pytest.fixture(scope="module")
def model():
    return jaxhump.Vehicle(), jaxhump.Street.seed()


@pytest.fixture(scope="module")
def scan(model):
    return jaxhump.scan_speeds(*model, SPEEDS, **KW)


class _Compiles(Compiles):
    """Counts the XLA compilations of the scan's program (a compile or a cache load)."""

    @property
    def scan_programs(self):
        return [n for n in self.names if "_scan_chunk" in n]


def test_scan_program_holds_no_host_callback(model, scan, monkeypatch):
    calls = []
    real_chunk = scan_module._scan_chunk

    def record(*args):
        calls.append(args)
        return real_chunk(*args)

    monkeypatch.setattr(scan_module, "_scan_chunk", record)
    user_setting = eqx_errors.EQX_ON_ERROR
    jaxhump.scan_speeds(*model, SPEEDS[:2], **KW)
    text = real_chunk.lower(*calls[0]).as_text()
    assert "stablehlo.while" in text  # the integration loop is in the text checked
    assert "callback" not in text, "the scan's program holds a host callback"
    # The checks are left out of the scan's trace only: the user's setting is back.
    assert eqx_errors.EQX_ON_ERROR == user_setting


_PROBE = COMPILER_LOG + textwrap.dedent("""
    import json
    import jaxhump

    ds = jaxhump.scan_speeds(jaxhump.Vehicle(), jaxhump.Street.seed(), [50.0], t_end=0.3,
                             samples_per_period=2, chunk_size=1, classify=False,
                             progress=False)
    print(json.dumps({
        "hits": [m for m in messages if "cache hit" in m and "_scan_chunk" in m],
        "not_written": [m for m in messages if "Not writing" in m and "_scan_chunk" in m],
        "poincare": ds.poincare.values.tolist(),
    }))
""")


def _probe(folder, **env_extra):
    return run_probe(_PROBE, folder, **env_extra)


def test_a_second_process_loads_the_scan_from_the_cache(tmp_path):
    folder = tmp_path / "cache"
    first = _probe(folder)
    assert first["not_written"] == [] and first["hits"] == []
    entries = sorted(p.name for p in folder.iterdir() if "_scan_chunk" in p.name)
    assert entries, "the scan's program was not written to the cache"
    second = _probe(folder)
    assert len(second["hits"]) == 1, second["hits"]
    # The entry hit is the one the first process wrote.
    assert any(name.split("-")[1] in second["hits"][0] for name in entries)
    assert sorted(p.name for p in folder.iterdir() if "_scan_chunk" in p.name) == entries
    np.testing.assert_array_equal(np.array(second["poincare"]), np.array(first["poincare"]))


def test_nearby_t_end_share_one_program(model, scan):
    # 15 instead of 14 recorded periods at the fastest speed: the same bucket (16).
    with _Compiles() as compiles:
        longer = jaxhump.scan_speeds(*model, SPEEDS, **dict(KW, t_end=1.6))
    assert compiles.scan_programs == []
    assert np.all(longer.n_valid.values > scan.n_valid.values)
    # The same integration, further: the common Poincare points are bit for bit the same.
    for i, n in enumerate(scan.n_valid.values):
        np.testing.assert_array_equal(longer.poincare.values[i, :n], scan.poincare.values[i, :n])
    assert longer.sizes["point"] == int(longer.n_valid.max())


def test_bucketing_does_not_change_the_answers(model, scan, monkeypatch):
    assert scan_module._bucket(7) == 8 and scan_module._bucket(14) == 16  # both padded
    assert [scan_module._bucket(n) for n in (0, 1, 2, 3, 16, 17)] == [0, 1, 2, 4, 16, 32]
    monkeypatch.setattr(scan_module, "_bucket", lambda n: int(n))
    with _Compiles() as compiles:
        exact = jaxhump.scan_speeds(*model, SPEEDS, **KW)
    assert len(compiles.scan_programs) == 1  # a program of its own: counts not padded
    for name in ("poincare", "rms_body_acc", "rms_state", "num_steps", "n_valid", "motion"):
        np.testing.assert_array_equal(exact[name].values, scan[name].values, err_msg=name)


def test_user_error_checks_still_raise_after_a_scan(scan):
    """The scan (the fixture ran first) leaves equinox's checks on for other programs."""
    import equinox as eqx
    import jax.numpy as jnp

    @jax.jit
    def checked(x):
        return eqx.error_if(x, x < 0, "x must be >= 0")

    with pytest.raises(Exception, match="x must be >= 0"):
        checked(jnp.asarray(-1.0)).block_until_ready()
