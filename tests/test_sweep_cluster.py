"""Sweeps on a local Dask cluster of two spawned worker processes.

One cluster serves the whole module (starting spawned workers and compiling on each costs
seconds); the test that kills a worker runs last.
"""

import os

import numpy as np
import pytest
import xarray as xr

import jaxhump
from jaxhump.sweep import engine as _sweep

distributed = pytest.importorskip("distributed")

SETTINGS = jaxhump.SweepSettings(t_end=0.4, t_transient=0.2, dt_save=2e-3, dt=1e-3)
CHUNK = 4
GRID = dict(speed=[45.0, 50.0, 55.0, 60.0], width=[0.9, 1.1], duty=0.5, height=[0.01, 0.02])


def load(store):
    return xr.open_zarr(store, consolidated=False).load()


def kill_worker_once(marker, job, lanes, shard):
    """Block function whose first call kills its worker process (as a crash or OOM would)."""
    if not os.path.exists(marker):
        with open(marker, "w") as f:
            f.write(str(os.getpid()))
        os._exit(1)
    return _sweep.compute_block(job, lanes, shard)


@pytest.fixture(scope="module")
def client():
    import dask

    with dask.config.set({"distributed.worker.multiprocessing-method": "spawn"}):
        cluster = distributed.LocalCluster(n_workers=2, processes=True, threads_per_worker=1,
                                           dashboard_address=None)
    c = distributed.Client(cluster)
    yield c
    c.close()
    cluster.close()


@pytest.fixture(scope="module")
def single_process(tmp_path_factory):
    store = tmp_path_factory.mktemp("sweep") / "single.zarr"
    jaxhump.run_sweep(jaxhump.SweepGrid(**GRID), store, settings=SETTINGS, chunk_size=CHUNK,
                      workers=0, progress=False)
    return load(store)


def assert_same(a, b):
    for name in ("rms_body_acc", "p2p_disp", "solver_ok", "num_steps", "done"):
        np.testing.assert_allclose(a[name].values, b[name].values, rtol=1e-13, atol=0,
                                   err_msg=name)


def test_two_workers_equal_the_single_process_and_compile_once_each(client, single_process,
                                                                    tmp_path):
    store = tmp_path / "two.zarr"
    summary = jaxhump.run_sweep(jaxhump.SweepGrid(**GRID), store, settings=SETTINGS,
                                chunk_size=CHUNK, client=client, progress=False)
    assert summary.complete and len(summary.computed) == 4
    assert_same(load(store), single_process)
    # Workers run in float64 and trace the block function once for all their blocks.
    assert set(client.run(_sweep.trace_count).values()) <= {0, 1}
    assert sum(client.run(_sweep.trace_count).values()) >= 1
    pids = client.run(os.getpid)
    assert os.getpid() not in pids.values() and len(set(pids.values())) == 2


def test_scheduler_address_and_resume_on_the_cluster(client, single_process, tmp_path):
    store = tmp_path / "addr.zarr"
    address = client.scheduler.address
    first = jaxhump.run_sweep(jaxhump.SweepGrid(**GRID), store, settings=SETTINGS,
                              chunk_size=CHUNK, scheduler=address, progress=False, max_chunks=2)
    rest = jaxhump.run_sweep(jaxhump.SweepGrid(**GRID), store, settings=SETTINGS,
                             chunk_size=CHUNK, scheduler=address, progress=False)
    assert len(first.computed) == 2 and not first.complete
    assert rest.skipped == 2 and len(rest.computed) == 2 and rest.complete
    assert set(first.computed).isdisjoint(rest.computed)
    assert_same(load(store), single_process)


def test_a_worker_that_dies_has_its_chunk_redone(client, single_process, tmp_path):
    import functools

    marker = tmp_path / "killed"
    store = tmp_path / "killed.zarr"
    summary = jaxhump.run_sweep(
        jaxhump.SweepGrid(**GRID), store, settings=SETTINGS, chunk_size=CHUNK, client=client,
        progress=False, _block_fn=functools.partial(kill_worker_once, str(marker)),
    )
    assert marker.exists()  # a worker did die
    assert summary.complete and len(summary.computed) == 4
    assert_same(load(store), single_process)
