"""Throughput of sweeps: 1 and 2 local Dask workers beside one plain vmapped call.

All runs compute the same grid points with the same kernel and settings, in this one
script, so the figures are comparable:

- plain: one jitted, vmapped call over every point in this process (no chunks, no store);
- in-process: `run_sweep(workers=0)`, chunked and stored, no Dask;
- 1 worker, 2 workers: `run_sweep` on a spawned `LocalCluster`.

"warm" figures exclude start-up and compilation (the kernel is compiled beforehand, the
cluster already running: the steady state of a long sweep); "cold" figures include
starting the cluster and compiling on each worker (what a short sweep pays).

With `--baseline PATH` (a checkout of another jaxhump version, e.g. made by
`git worktree add /tmp/sweep_before main`), the in-process chunked sweep of the same grid is
also timed in fresh processes of both versions, alternately (each imports its checkout's
`jaxhump`, first on `sys.path`), so that a change is measured before and after in one run.

    python benchmarks/bench_sweep.py            # about 2-3 minutes on 2 cores
    python benchmarks/bench_sweep.py --quick    # under a minute
    python benchmarks/bench_sweep.py --baseline /tmp/sweep_before --skip-cluster
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import textwrap
import time

import numpy as np


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--speeds", type=int, default=32,
                        help="number of speeds (x 4 widths x 2 duties)")
    parser.add_argument("--t-end", type=float, default=2.0, help="simulated time per point, s")
    parser.add_argument("--chunk-size", type=int, default=32)
    parser.add_argument("--quick", action="store_true", help="a small grid, to check the script")
    parser.add_argument("--baseline", metavar="PATH", default=None,
                        help="checkout of another jaxhump to time beside this one")
    parser.add_argument("--repeats", type=int, default=2,
                        help="alternating runs per version with --baseline")
    parser.add_argument("--skip-cluster", action="store_true",
                        help="time only the plain call and the in-process sweep")
    args = parser.parse_args()
    if args.quick:
        args.speeds, args.t_end = 8, 1.0
    if args.baseline is not None:
        before_after(args)

    import dask
    import distributed

    import jaxhump
    from jaxhump.sweep import engine as _sweep

    grid = jaxhump.SweepGrid(speed={"start": 40.0, "stop": 70.0, "num": args.speeds},
                             width=[0.8, 0.9, 1.0, 1.2], duty=[0.45, 0.55], height=0.02)
    settings = jaxhump.SweepSettings(t_end=args.t_end, t_transient=args.t_end / 2,
                                     dt_save=2e-3, dt=1e-3)
    n = grid.size
    tmp = tempfile.mkdtemp(prefix="bench_sweep_")
    stores = iter(range(1000))
    print(f"{n} points ({grid}), t_end = {args.t_end:g} s, RK4 dt = 1 ms, chunk size "
          f"{args.chunk_size}; {os.cpu_count()} CPU cores")

    def sweep(**kw):
        store = os.path.join(tmp, f"s{next(stores)}.zarr")
        t = time.perf_counter()
        s = jaxhump.run_sweep(grid, store, settings=settings, chunk_size=args.chunk_size,
                              progress=False, **kw)
        elapsed = time.perf_counter() - t
        assert s.complete and s.n_failed == 0
        return elapsed, store

    # Plain: every point in one vmapped call.
    job = _sweep._job(grid, settings, jaxhump.Vehicle(), jaxhump.Street.seed(), grid.shape)
    lanes = _sweep._block_lanes(grid, grid.shape, (0,) * len(grid.shape))
    t = time.perf_counter()
    plain = _sweep.compute_block(job, lanes)
    plain_cold = time.perf_counter() - t
    t = time.perf_counter()
    plain = _sweep.compute_block(job, lanes)
    plain_warm = time.perf_counter() - t

    rows = [("plain vmapped call", plain_cold, plain_warm)]
    cold, _ = sweep(workers=0)
    warm, store = sweep(workers=0)
    stored = xr_load(store)
    metric = settings.metrics[0]
    np.testing.assert_allclose(stored[metric].values.reshape(-1), plain[metric], rtol=1e-12)
    rows.append(("in-process chunks", cold, warm))

    for workers in () if args.skip_cluster else (1, 2):
        t = time.perf_counter()
        with dask.config.set({"distributed.worker.multiprocessing-method": "spawn"}):
            cluster = distributed.LocalCluster(n_workers=workers, processes=True,
                                               threads_per_worker=1, dashboard_address=None)
        client = distributed.Client(cluster)
        start = time.perf_counter() - t
        first, _ = sweep(client=client)
        warm, store = sweep(client=client)
        np.testing.assert_allclose(xr_load(store)[metric].values.reshape(-1),
                                   plain[metric], rtol=1e-12)
        client.close()
        cluster.close()
        rows.append((f"{workers} local worker{'s' * (workers > 1)}", start + first, warm))

    print(f"\n{'':22s} {'cold s':>8s} {'warm s':>8s} {'points/s warm':>14s} {'vs plain':>9s}")
    for name, c, w in rows:
        print(f"{name:22s} {c:8.2f} {w:8.2f} {n / w:14.1f} {plain_warm / w:8.2f}x")
    store_overhead(grid, settings, args.chunk_size, tmp)
    shutil.rmtree(tmp, ignore_errors=True)


def store_overhead(grid, settings, chunk_size, tmp) -> None:
    """The store's own cost, without physics: a block function that returns constants.

    Creating the store and writing every block (data, SHA-256 record, done flag); then a run
    on the complete store (every block verified, none computed) and `open_sweep` with its
    check.
    """
    import jaxhump

    def constant_block(job, lanes, shard):
        n = next(iter(lanes.values())).size
        return {settings.metrics[0]: np.full(n, 0.1), "p2p_disp": np.full(n, 0.01),
                "solver_ok": np.ones(n, bool), "solver_result": np.zeros(n, np.int16),
                "num_steps": np.full(n, 400, np.int64)}

    store = os.path.join(tmp, "overhead.zarr")
    kw = dict(settings=settings, chunk_size=chunk_size, workers=0, progress=False,
              _block_fn=constant_block)
    t = time.perf_counter()
    s = jaxhump.run_sweep(grid, store, **kw)
    write = time.perf_counter() - t
    t = time.perf_counter()
    again = jaxhump.run_sweep(grid, store, **kw)
    resume = time.perf_counter() - t
    assert again.skipped == s.n_chunks
    t = time.perf_counter()
    jaxhump.open_sweep(store).load()
    opened = time.perf_counter() - t
    print(f"\nstore alone ({s.n_chunks} blocks): creating it and writing every block "
          f"{write:.2f} s; a run on the complete store (all verified) {resume:.2f} s; "
          f"open_sweep with its check and load {opened:.2f} s")


# Public names only, so that the same lines time any version of the sweep.
INPROCESS = textwrap.dedent("""
    import json, os, sys, tempfile, time
    root = os.environ["JAXHUMP_BENCH_ROOT"]
    # The checkout named, not an installed jaxhump (an editable install's finder comes
    # before PYTHONPATH).
    sys.meta_path[:] = [f for f in sys.meta_path
                        if "__editable__" not in getattr(f, "__module__", "")]
    sys.path.insert(0, root)
    import jaxhump
    assert jaxhump.__file__.startswith(root), (jaxhump.__file__, root)
    speeds, t_end, chunk = int(sys.argv[1]), float(sys.argv[2]), int(sys.argv[3])
    grid = jaxhump.SweepGrid(speed={"start": 40.0, "stop": 70.0, "num": speeds},
                             width=[0.8, 0.9, 1.0, 1.2], duty=[0.45, 0.55], height=0.02)
    settings = jaxhump.SweepSettings(t_end=t_end, t_transient=t_end / 2, dt_save=2e-3, dt=1e-3)
    tmp = tempfile.mkdtemp(prefix="bench_sweep_ba_")
    times = []
    for i in range(3):
        t = time.perf_counter()
        s = jaxhump.run_sweep(grid, os.path.join(tmp, f"s{i}.zarr"), settings=settings,
                              chunk_size=chunk, workers=0, progress=False)
        times.append(time.perf_counter() - t)
        assert s.complete and s.n_failed == 0
    print(json.dumps({"file": jaxhump.__file__, "n": grid.size, "times": times}))
""")


def _inprocess(pythonpath, args) -> dict:
    env = dict(os.environ, JAXHUMP_NO_CACHE="1", JAXHUMP_BENCH_ROOT=pythonpath)
    proc = subprocess.run([sys.executable, "-c", INPROCESS, str(args.speeds), str(args.t_end),
                           str(args.chunk_size)], env=env, capture_output=True, text=True,
                          check=True)
    return json.loads(proc.stdout.strip().splitlines()[-1])


def before_after(args) -> None:
    """The in-process chunked sweep in fresh processes of `args.baseline` and of this
    checkout, alternately; the first run of each process includes compilation."""
    here = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    runs = {"baseline": [], "this": []}
    for _ in range(args.repeats):
        for name, path in (("baseline", os.path.abspath(args.baseline)), ("this", here)):
            runs[name].append(_inprocess(path, args))
    print("in-process chunked sweep, fresh processes, alternating (first run compiles):")
    for name, rs in runs.items():
        n = rs[0]["n"]
        warm = [t for r in rs for t in r["times"][1:]]
        print(f"  {name:8s} {rs[0]['file']}: first {[round(r['times'][0], 2) for r in rs]} s, "
              f"warm {[round(t, 2) for t in warm]} s, median warm {n / np.median(warm):.1f} "
              f"points/s ({n} points)")
    print()


def xr_load(store):
    import xarray as xr

    return xr.open_zarr(store, consolidated=False).load()


if __name__ == "__main__":
    main()
