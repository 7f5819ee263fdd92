"""A block split over two JAX devices gives the results of one device.

The forced host devices must be set before JAX starts, hence a fresh interpreter.
"""

import json
import os
import subprocess
import sys
import textwrap

SCRIPT = textwrap.dedent("""
    import json, sys
    import numpy as np
    import jax, jaxhump
    import xarray as xr
    from jaxhump.sweep import engine as _sweep

    grid = jaxhump.SweepGrid(speed=[45.0, 50.0, 55.0], width=[0.9, 1.1], duty=0.5, height=0.02)
    settings = jaxhump.SweepSettings(t_end=0.4, t_transient=0.2, dt_save=2e-3, dt=1e-3)
    out = {"devices": len(jax.local_devices()), "x64": bool(jax.config.jax_enable_x64)}
    values = {}
    for shard in (True, False):
        store = f"{sys.argv[1]}/shard_{shard}.zarr"
        s = jaxhump.run_sweep(grid, store, settings=settings, chunk_size=3, workers=0,
                              progress=False, shard=shard)
        values[shard] = xr.open_zarr(store, consolidated=False).load()
        out[f"complete_{shard}"] = s.complete
    meshes = [p[-1] for p in _sweep._PREPARED.values()]
    out["mesh_sizes"] = sorted(0 if m is None else m.size for m in meshes)
    out["equal"] = all(
        np.array_equal(values[True][v].values, values[False][v].values, equal_nan=True)
        for v in values[True].data_vars
    )
    out["rms"] = values[True]["rms_body_acc"].values.ravel().tolist()
    print(json.dumps(out))
""")


def test_block_sharded_over_two_host_devices_equals_one_device(tmp_path):
    env = dict(os.environ, XLA_FLAGS="--xla_force_host_platform_device_count=2",
               JAX_PLATFORMS="cpu")
    env.pop("JAX_ENABLE_X64", None)
    proc = subprocess.run([sys.executable, "-c", SCRIPT, str(tmp_path)], env=env,
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    assert out["devices"] == 2 and out["x64"]
    assert out["complete_True"] and out["complete_False"]
    # Blocks of 3 points are padded to 4 lanes, two per device; unsharded uses no mesh.
    assert out["mesh_sizes"] == [0, 2]
    assert out["equal"]
    assert all(0.0 < r < 1.0 for r in out["rms"])
