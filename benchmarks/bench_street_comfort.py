"""A comfort scan of a real car over a three-hump street: before and after, in one run.

The scan (issue 10's speed requirement): `vehicles.preset("mid_size_car")` over three UK
round-top humps (75 mm x 3.7 m, `Street.equally_spaced(..., 3, 60.0)`, first at 20 m) with
tyre enveloping (`MovingAverage(0.2)`), 200 speeds from 15 to 50 km/h, every metric of
`comfort_vs_speed` over the passage window, chunks of 16 speeds, Dopri8 at rtol 1e-8.

Each configuration runs in a new process (the persistent compilation cache switched off,
`JAXHUMP_NO_CACHE=1`, so that every first call compiles) and calls the scan twice: the first
call (compilation and run, what a user waits for) and the second (the steady state). Wall and
CPU seconds of both, and the largest relative difference of each metric from the "before"
run's values:

- before: the code before the change (`comfort_vs_speed` at its default 1 ms samples, every
  speed integrated over the shared record from t = 0), from a checkout given by `--before`
  (`git worktree add --detach /tmp/road_before <commit>`), put first on `PYTHONPATH`;
- after, 1 ms: this checkout, the default (each speed over its own passage);
- after, 2 ms: the same at `dt_save = 2e-3` (Wk and Wd are band-limited to 80 Hz, 2 ms
  samples resolve 250 Hz), in chunks of 16 and of 32 speeds;
- with `--shared`, also this checkout with `record="shared"` (the old span, the new
  metrics code).

No compiled peer is timed: the benchmark peers (`_peers.py`) are written for the seed's
periodic road, not for a street with an enveloped input.

`--parts` times instead the parts of one chunk of 16 speeds over the shared 1 ms record
(integration alone, integration with the dense samples, the metrics, the vibration amplitude
alone), before and after, in CPU seconds: where the time goes.

Run: `python benchmarks/bench_street_comfort.py [--before /tmp/road_before] [--quick]
[--parts]`. Writes `benchmarks/out/street_comfort.json`.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent


def child(n_speeds: int, dt_save: float, record: str | None, chunk: int) -> dict:
    import numpy as np

    import jaxhump
    from jaxhump.model import vehicles

    car = vehicles.preset("mid_size_car")
    street = jaxhump.Street.equally_spaced(jaxhump.RoundTop(h=0.075, length=3.7), 3, 60.0,
                                           enveloping=jaxhump.MovingAverage(0.2))
    speeds = np.linspace(15.0, 50.0, n_speeds)
    kwargs = {} if record is None else {"record": record}
    times = []
    for _ in range(2):
        wall, cpu = time.perf_counter(), time.process_time()
        ds = jaxhump.comfort_vs_speed(car, street, speeds, dt_save=dt_save, chunk=chunk,
                                      progress=False, **kwargs)
        times.append((time.perf_counter() - wall, time.process_time() - cpu))
    return {"first_wall_s": times[0][0], "first_cpu_s": times[0][1],
            "steady_wall_s": times[1][0], "steady_cpu_s": times[1][1],
            "values": {k: ds[k].values.tolist() for k in ds.data_vars},
            "jaxhump_file": jaxhump.__file__}


def parts() -> dict:
    """CPU seconds of one chunk's parts (16 speeds, the shared 1 ms record, steady state)."""
    import equinox as eqx
    import jax
    import jax.numpy as jnp
    import numpy as np

    import jaxhump
    from jaxhump.comfort.comfort import METRICS, _comfort_chunk, record_times, window_mask
    from jaxhump.comfort.metrics import Record
    from jaxhump.model import vehicles
    from jaxhump.numerics.solve import SolverOptions, solve

    car = vehicles.preset("mid_size_car")
    street = jaxhump.Street.equally_spaced(jaxhump.RoundTop(h=0.075, length=3.7), 3, 60.0,
                                           enveloping=jaxhump.MovingAverage(0.2))
    v = np.linspace(15.0, 50.0, 16) / 3.6
    dt = 1e-3
    ts = record_times(street, car, float(v.min()), 3.0, dt, "record")
    opts = SolverOptions().resolved(span=float(ts[-1]), max_humps=3)
    names = tuple(METRICS)

    def cpu(f, *a):
        jax.block_until_ready(f(*a))                      # compiled first
        t = time.process_time()
        out = jax.block_until_ready(f(*a))
        return out, time.process_time() - t

    def solve_at(save):
        return eqx.filter_jit(lambda vv: jax.vmap(lambda s: solve(
            car, street, s, jnp.zeros(8), ts[0], ts[-1], save, opts))(vv))

    def metric_fn(keys):
        @eqx.filter_jit
        def f(ys, ba, pa):
            def one(y, b, p, s):
                t_in, t_out = street.crossing_times(s, car.wheelbase)
                rec = Record(y, b, p, window_mask(ts, t_in, t_out, "passage"), dt, 0.0)
                return {k: METRICS[k].fn(rec) for k in keys}
            return jax.vmap(one)(ys, ba, pa, v)
        return f

    out = {"samples": int(ts.shape[0])}
    _, out["chunk_s"] = cpu(lambda vv: _comfort_chunk(car, street, vv, ts, opts, "passage",
                                                      0.0, dt, names), v)
    res, out["solve_dense_s"] = cpu(solve_at(ts), v)
    _, out["solve_end_only_s"] = cpu(solve_at(ts[-1:]), v)
    args = (res.ys, res.body_acc, res.pitch_acc)
    _, out["metrics_all_s"] = cpu(metric_fn(names), *args)
    _, out["metric_vibration_amplitude_s"] = cpu(metric_fn(("max_vibration_amplitude",)), *args)
    return out


def run_child(n_speeds, dt_save, record, chunk, pythonpath):
    env = dict(os.environ, JAXHUMP_NO_CACHE="1")
    if pythonpath:
        env["PYTHONPATH"] = os.pathsep.join([pythonpath, env.get("PYTHONPATH", "")])
    cmd = [sys.executable, __file__, "--child", str(n_speeds), str(dt_save), record or "-",
           str(chunk)]
    out = subprocess.run(cmd, env=env, capture_output=True, text=True, check=True,
                         cwd="/" if pythonpath else str(ROOT))
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    if len(sys.argv) > 1 and sys.argv[1] == "--parts-child":
        print(json.dumps(parts()))
        return
    if len(sys.argv) > 1 and sys.argv[1] == "--child":
        n, dt, record, chunk = int(sys.argv[2]), float(sys.argv[3]), sys.argv[4], int(sys.argv[5])
        print(json.dumps(child(n, dt, None if record == "-" else record, chunk)))
        return
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--before", default="/tmp/road_before",
                    help="checkout of the code before the change (default /tmp/road_before)")
    ap.add_argument("--quick", action="store_true", help="20 speeds (a smoke run)")
    ap.add_argument("--shared", action="store_true",
                    help="also time record=\"shared\" (the old span with the new metrics)")
    ap.add_argument("--parts", action="store_true",
                    help="instead: CPU time of one chunk's parts (integration, dense saving, "
                    "metrics), before and after")
    args = ap.parse_args()
    if args.parts:
        for name, path in (("before", args.before), ("after", None)):
            env = dict(os.environ, JAXHUMP_NO_CACHE="1")
            if path:
                env["PYTHONPATH"] = os.pathsep.join([path, env.get("PYTHONPATH", "")])
            proc = subprocess.run([sys.executable, __file__, "--parts-child"], env=env,
                                  capture_output=True, text=True, check=True,
                                  cwd="/" if path else str(ROOT))
            r = json.loads(proc.stdout.strip().splitlines()[-1])
            print(f"{name}: one chunk of 16 speeds, {r['samples']} samples of 1 ms, CPU s: "
                  f"whole chunk {r['chunk_s']:.2f}; integration alone {r['solve_end_only_s']:.2f},"
                  f" with the dense samples {r['solve_dense_s']:.2f}; all metrics "
                  f"{r['metrics_all_s']:.2f}, of which the vibration amplitude "
                  f"{r['metric_vibration_amplitude_s']:.2f}", flush=True)
        print(f"load average {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
        return
    n = 20 if args.quick else 200
    load = os.getloadavg()
    configs = [("before, 1 ms", 1e-3, None, 16, args.before),
               ("after, 1 ms", 1e-3, "own", 16, None),
               ("after, 2 ms", 2e-3, "own", 16, None),
               ("after, 2 ms, chunks of 32", 2e-3, "own", 32, None)]
    if args.shared:
        configs.append(("after, shared record, 1 ms", 1e-3, "shared", 16, None))
    if not (Path(args.before) / "jaxhump" / "__init__.py").is_file():
        raise SystemExit(f"--before {args.before!r} is not a jaxhump checkout")
    rows = {}
    for name, dt, record, chunk, path in configs:
        rows[name] = run_child(n, dt, record, chunk, path)
        r = rows[name]
        print(f"{name:<28} ({r['jaxhump_file']})")
        print(f"{name:<28} first call {r['first_wall_s']:7.1f} s wall ({r['first_cpu_s']:6.1f}"
              f" CPU), steady {r['steady_wall_s']:6.1f} s wall ({r['steady_cpu_s']:6.1f} CPU)",
              flush=True)
    import numpy as np

    ref = rows["before, 1 ms"]["values"]
    for name, r in rows.items():
        diffs = {k: float(np.max(np.abs(np.subtract(v, ref[k])) / np.abs(ref[k])))
                 for k, v in r["values"].items()}
        r["max_rel_diff_from_before"] = diffs
        worst = max(diffs, key=diffs.get)
        print(f"{name:<28} largest relative difference from before: {diffs[worst]:.2e} "
              f"({worst}); wk_rms {diffs['wk_rms']:.2e}")
    load_after = os.getloadavg()
    print(f"{n} speeds; load average before {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}, "
          f"after {load_after[0]:.2f} {load_after[1]:.2f} {load_after[2]:.2f}")
    out = HERE / "out"
    out.mkdir(exist_ok=True)
    (out / "street_comfort.json").write_text(json.dumps(
        {"n_speeds": n, "load_before": load, "load_after": load_after,
         "configs": {k: {kk: vv for kk, vv in v.items() if kk != "values"}
                     for k, v in rows.items()}}, indent=2))


if __name__ == "__main__":
    main()
