"""Compilation paid once: the cold first call, the warm first call and the steady-state call of
`scan_speeds`, each in a new process.

Problems (speeds 45-70 km/h):

- `seed`: the seed protocol shortened, 32 speeds, 20 s from eq. 14, Poincare points for
  t >= 10 s, Dopri8 at rtol 1e-6, atol 1e-8;
- `short`: 16 speeds, 6 s from the static equilibrium, points for t >= 3 s, the default
  Dopri8 at rtol 1e-8, atol 1e-10;
- `seed-fixed`, `short-fixed`: the same with the fixed-step path on the corners
  (`SolverOptions(loop="scan")`, dt 2 ms and 1 ms); `seed126-fixed`: the seed protocol's 126
  speeds with it; `seed126-located`: the same at 0.6 ms with the dampers' switches located,
  on both CPU cores as two host devices (the setting of `bench_accuracy.py`'s tight rows).

For each problem, in this order and each in a new Python process:

1. cold: the first call with `JAXHUMP_CACHE_DIR` an empty folder (compile + run);
2. warm: the first call with the folder the cold process filled;
3. steady: a process (same folder) that calls twice; the second call is the steady state
   (its first call is a second warm sample).

The imports (jaxhump's scan modules with JAX, diffrax and equinox; xarray, and the dask.array
that xarray loads on its first Dataset) are done and timed before the first call, apart: they
are no compilation. Each call's wall and CPU seconds (`time.process_time`, all the process's
threads) are printed, split into tracing, lowering, compiling or loading the scan's program
and compiling the small eager programs (JAX's monitoring events),
with the persistent cache's hits and refusals for the scan's program (from JAX's log), and
the ratio warm / steady (target: at most 2). `--baseline PATH` runs the same processes on
another checkout (e.g. `git archive main | tar -x -C /tmp/main`) first, for a before/after in
one run.

`--options` compares ways of saving the samples of a hump period (16 speeds, 6 s, rtol 1e-8,
each in a new process without the cache): the scan as it is (`SaveAt(ts=...)`, diffrax's
save-time checks left out of its trace), the same program with those checks kept (host
callbacks), the integration in the period's unit time `s = (t - t0) / T` (the save times
are then constants and the checks resolve at trace time; a prototype), and one solve per
sample interval saving its end (`SaveAt(t1=True)`, a prototype). It reports the host
callbacks in each lowered program, the first and second calls' times and the largest
difference of the Poincare points from the scan as it is.

`--traces-off` also runs the three processes of each problem with the store of traced
programs switched off (`JAXHUMP_NO_TRACES=1`, `jaxhump.numerics.traces`): the warm first call then
traces and lowers the scan as before the store, in the same run.

Run: `python benchmarks/bench_compile.py` (`--quick` for a smoke run, `--only NAME ...`,
`--options`, `--traces-off`, `--baseline PATH`). Writes `benchmarks/out/compile.json`.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent

PROBLEMS = {
    "seed": dict(n_speed=32, t_end=20.0, t_transient=10.0, x0="seed", rtol=1e-6, atol=1e-8),
    "short": dict(n_speed=16, t_end=6.0, t_transient=3.0, x0="equilibrium", rtol=1e-8,
                  atol=1e-10),
    "seed-fixed": dict(n_speed=32, t_end=20.0, t_transient=10.0, x0="seed", dt=2e-3),
    "short-fixed": dict(n_speed=16, t_end=6.0, t_transient=3.0, x0="equilibrium", dt=1e-3),
    "seed126-fixed": dict(n_speed=126, t_end=20.0, t_transient=10.0, x0="seed", dt=2e-3),
    "seed126-located": dict(n_speed=126, t_end=20.0, t_transient=10.0, x0="seed", dt=6e-4,
                            locate=True, devices=2),
}
QUICK = {
    "seed": dict(n_speed=8, t_end=3.0, t_transient=1.5, x0="seed", rtol=1e-6, atol=1e-8),
    "short": dict(n_speed=4, t_end=1.0, t_transient=0.5, x0="equilibrium", rtol=1e-8,
                  atol=1e-10),
    "seed-fixed": dict(n_speed=8, t_end=3.0, t_transient=1.5, x0="seed", dt=2e-3),
    "short-fixed": dict(n_speed=4, t_end=1.0, t_transient=0.5, x0="equilibrium", dt=1e-3),
    "seed126-fixed": dict(n_speed=16, t_end=3.0, t_transient=1.5, x0="seed", dt=2e-3),
    "seed126-located": dict(n_speed=16, t_end=3.0, t_transient=1.5, x0="seed", dt=1e-3,
                            locate=True, devices=2),
}


# --------------------------------------------------------------------------------------------
# Variants of the per-segment solve, for --options (prototypes, not package code).


def _solve_unit_time(vehicle, road, speed_ms, y0, t0, t1, ts, options):
    """`jaxhump.numerics.solve.solve` in the unit time `s = (t - t0) / (t1 - t0)` of the segment.

    The scan's save times are `t0 + k/n (t1 - t0)`, k = 1..n, so in unit time they are the
    constants `k/n` and diffrax resolves its checks of them while tracing.
    """
    import diffrax
    import jax
    import jax.numpy as jnp

    from jaxhump.core.validation import KMH_TO_MS
    from jaxhump.model.vector_field import ModelArgs, vector_field
    from jaxhump.numerics.solve import SimulationResult, _hump_period

    n = ts.shape[0]
    fractions = np.arange(1, n + 1, dtype=float) / n
    span = t1 - t0
    args = ModelArgs(vehicle=vehicle, road=road, speed=speed_ms, smoothing=options.smoothing)

    def unit_time_field(s, y, a):
        return span * vector_field(t0 + span * s, y, a)

    controller = diffrax.PIDController(rtol=options.rtol, atol=options.atol)
    if options.jump_times == "road" and road.has_kinks and options.max_humps > 0:
        jumps = road.kink_times(speed_ms, vehicle.wheelbase, t0, t1, options.max_humps)
        controller = diffrax.ClipStepSizeController(controller, jump_ts=(jumps - t0) / span)
    sol = diffrax.diffeqsolve(
        diffrax.ODETerm(unit_time_field), options.solver, 0.0, 1.0, None, y0, args,
        saveat=diffrax.SaveAt(ts=fractions), stepsize_controller=controller,
        adjoint=options.adjoint, max_steps=options.max_steps, throw=False,
    )
    ts_out = t0 + span * sol.ts
    dys = jax.vmap(vector_field, in_axes=(0, 0, None))(ts_out, sol.ys, args)
    ok = (sol.result == diffrax.RESULTS.successful) & jnp.all(jnp.isfinite(sol.ys))
    return SimulationResult(
        ts=ts_out, ys=sol.ys, body_acc=dys[:, 1], pitch_acc=dys[:, 3],
        hump_period=_hump_period(road, speed_ms), speed_kmh=speed_ms / KMH_TO_MS,
        num_steps=sol.stats["num_accepted_steps"], result=sol.result, ok=ok,
    )


def _solve_pieces(vehicle, road, speed_ms, y0, t0, t1, ts, options):
    """One solve per interval between save times, each saving its end (`SaveAt(t1=True)`)."""
    import diffrax
    import jax
    import jax.numpy as jnp

    from jaxhump.core.validation import KMH_TO_MS
    from jaxhump.model.vector_field import ModelArgs, vector_field
    from jaxhump.numerics.solve import SimulationResult, _hump_period

    args = ModelArgs(vehicle=vehicle, road=road, speed=speed_ms, smoothing=options.smoothing)
    starts = jnp.concatenate([jnp.reshape(t0, (1,)), ts[:-1]])

    def piece(carry, bounds):
        y, ok, steps = carry
        a, b = bounds
        controller = diffrax.PIDController(rtol=options.rtol, atol=options.atol)
        if options.jump_times == "road" and road.has_kinks and options.max_humps > 0:
            jumps = road.kink_times(speed_ms, vehicle.wheelbase, a, b, options.max_humps)
            controller = diffrax.ClipStepSizeController(controller, jump_ts=jumps)
        sol = diffrax.diffeqsolve(
            diffrax.ODETerm(vector_field), options.solver, a, b, None, y, args,
            saveat=diffrax.SaveAt(t1=True), stepsize_controller=controller,
            adjoint=options.adjoint, max_steps=options.max_steps, throw=False,
        )
        y1 = sol.ys[-1]
        ok = ok & (sol.result == diffrax.RESULTS.successful) & jnp.all(jnp.isfinite(y1))
        return (y1, ok, steps + sol.stats["num_accepted_steps"]), y1

    init = (y0, jnp.asarray(True), jnp.asarray(0, dtype=jnp.int64))
    (_, ok, steps), ys = jax.lax.scan(piece, init, (starts, ts))
    dys = jax.vmap(vector_field, in_axes=(0, 0, None))(ts, ys, args)
    return SimulationResult(
        ts=ts, ys=ys, body_acc=dys[:, 1], pitch_acc=dys[:, 3],
        hump_period=_hump_period(road, speed_ms), speed_kmh=speed_ms / KMH_TO_MS,
        num_steps=steps, result=jnp.where(ok, 0, 1), ok=ok,
    )


def _use_variant(variant: str) -> None:
    import contextlib

    import jaxhump.analysis.scan as scan_module

    if variant == "as-is":
        return
    if variant not in ("checks-kept", "unit-time", "pieces"):
        raise ValueError(f"unknown variant {variant!r}")
    # The prototypes keep equinox's checks too: they must not need them left out.
    scan_module._save_time_checks_left_out = contextlib.nullcontext
    if variant == "unit-time":
        scan_module.solve = _solve_unit_time
    elif variant == "pieces":
        scan_module.solve = _solve_pieces


# --------------------------------------------------------------------------------------------
# One process: import, calls, what the cache did.


def child(problem: dict, calls: int, variant: str, save: str | None) -> dict:
    import logging

    w0, c0 = time.perf_counter(), time.process_time()
    import xarray  # noqa: F401  (imported by the first scan otherwise)

    try:  # xarray imports it on its first Dataset when installed (0.7 s here)
        import dask.array  # noqa: F401
    except ImportError:
        pass

    import jaxhump
    import jaxhump.analysis.scan as scan_module  # with JAX, diffrax and equinox

    imports = {"wall_s": time.perf_counter() - w0, "cpu_s": time.process_time() - c0}
    import jax

    events = []
    jax.monitoring.register_event_duration_secs_listener(
        lambda event, duration, **kw: events.append((event, duration, kw.get("fun_name", ""))))
    messages = []

    class Keep(logging.Handler):
        def emit(self, record):
            messages.append(record.getMessage())

    log = logging.getLogger("jax._src.compiler")
    log.addHandler(Keep())
    log.setLevel(logging.DEBUG)
    chunk_args = []
    real_chunk = scan_module._scan_chunk
    _use_variant(variant)

    def record(*args):
        if not chunk_args:
            chunk_args.append(args)
        return real_chunk(*args)

    scan_module._scan_chunk = record
    speeds = np.linspace(45.0, 70.0, problem["n_speed"])
    kw = {k: problem[k] for k in ("t_end", "t_transient", "x0", "rtol", "atol") if k in problem}
    if "dt" in problem:  # the fixed-step path, on the corners
        kw["options"] = jaxhump.SolverOptions(loop="scan", dt=problem["dt"],
                                              locate_switches=problem.get("locate", False))
    # On several host devices, the default chunk (64 speeds per device).
    chunk = None if problem.get("devices") else 64
    out = []
    for _ in range(calls):
        events.clear()
        w0, c0 = time.perf_counter(), time.process_time()
        ds = jaxhump.scan_speeds(jaxhump.Vehicle(), jaxhump.Street.seed(), speeds,
                                 chunk_size=chunk, progress=False, classify=False, **kw)
        out.append({"wall_s": time.perf_counter() - w0, "cpu_s": time.process_time() - c0,
                    "parts": _parts(events)})
    callbacks = -1 if not chunk_args else len(re.findall(
        r"custom_call\s*@\w*callback", real_chunk.lower(*chunk_args[0]).as_text()))
    if save:
        np.savez(save, poincare=ds.poincare.values, num_steps=ds.num_steps.values)
    # The adaptive path's program is `_scan_chunk`, the fixed-step one's `_chunk`.
    scan_log = [m for m in messages if "_chunk" in m]
    return {
        "calls": out, "imports": imports, "host_callbacks": callbacks,
        "cache_hit": any("cache hit" in m for m in scan_log),
        "not_written": [m for m in scan_log if "Not writing" in m],
        "failed": int(ds.failed.sum()), "mean_steps": float(ds.num_steps.mean()),
    }


def _parts(events) -> dict:
    """Wall seconds of one call spent tracing, lowering and compiling (or loading) the scan's
    program, and compiling the other (small, eager) programs, from JAX's monitoring events."""
    parts = {"trace_s": 0.0, "lower_s": 0.0, "compile_or_load_s": 0.0, "cache_load_s": 0.0,
             "other_programs_s": 0.0, "other_programs": 0}
    for event, duration, name in events:
        scan = "_scan_chunk" in name or "_chunk_call" in name  # adaptive, fixed steps
        if event.endswith("jaxpr_trace_duration") and scan:
            parts["trace_s"] += duration
        elif event.endswith("jaxpr_to_mlir_module_duration") and scan:
            parts["lower_s"] += duration
        elif event.endswith("backend_compile_duration"):
            if scan:
                parts["compile_or_load_s"] += duration
            else:
                parts["other_programs_s"] += duration
                parts["other_programs"] += 1
        elif event.endswith("cache_retrieval_time_sec"):
            parts["cache_load_s"] += duration
    return parts


def run_child(problem: dict, calls: int, cache: str | None, variant: str = "as-is",
              pythonpath: str | None = None, save: str | None = None,
              env_extra: dict | None = None) -> dict:
    env = {k: v for k, v in os.environ.items()
           if k not in ("JAXHUMP_CACHE_DIR", "JAXHUMP_NO_CACHE", "JAXHUMP_NO_TRACES",
                        "JAX_COMPILATION_CACHE_DIR")}
    env.update(env_extra or {})
    if cache is None:
        env["JAXHUMP_NO_CACHE"] = "1"
    else:
        env["JAXHUMP_CACHE_DIR"] = cache
    if pythonpath:
        env["PYTHONPATH"] = pythonpath
    if problem.get("devices"):  # the CPU's cores as host devices
        env["XLA_FLAGS"] = f"--xla_force_host_platform_device_count={problem['devices']}"
    cmd = [sys.executable, str(Path(__file__).resolve()), "--child", json.dumps(problem),
           "--calls", str(calls), "--variant", variant] + (["--save", save] if save else [])
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"child failed:\n{proc.stderr[-3000:]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def _fmt(call: dict) -> str:
    return f"{call['wall_s']:7.2f} / {call['cpu_s']:7.2f}"


def three_calls(name: str, problem: dict, pythonpath: str | None, label: str,
                env_extra: dict | None = None) -> dict:
    with tempfile.TemporaryDirectory(prefix="jaxhump-bench-cache-") as cache:
        kw = {"pythonpath": pythonpath, "env_extra": env_extra}
        cold = run_child(problem, 1, cache, **kw)
        entries = sorted(p.name for p in Path(cache).iterdir()
                         if "_scan_chunk" in p.name or "_chunk_call" in p.name)
        traces = Path(cache) / "traces"
        stored = sorted(p.name for p in traces.iterdir()
                        if p.name.startswith(("_scan_chunk-", "_chunk_call-"))) \
            if traces.is_dir() else []
        warm = run_child(problem, 1, cache, **kw)
        steady = run_child(problem, 2, cache, **kw)
    rows = {"cold first call": cold["calls"][0], "warm first call": warm["calls"][0],
            "warm first call (2nd sample)": steady["calls"][0],
            "steady state": steady["calls"][1]}
    print(f"\n{label} / {name} {problem}")
    print(f"  scan entries written by the cold process: {len(entries)} compiled, "
          f"{len(stored)} traced; warm process: "
          f"cache hit {warm['cache_hit']}, host callbacks in the program "
          f"{warm['host_callbacks']}, refusals {len(warm['not_written'])}")
    print("  call                           wall / CPU [s]    of which (wall s): trace, lower, "
          "compile or load (cache read), other programs (count)")
    for key, call in rows.items():
        p = call["parts"]
        print(f"  {key:30s} {_fmt(call)}    {p['trace_s']:5.2f} {p['lower_s']:5.2f} "
              f"{p['compile_or_load_s']:6.2f} ({p['cache_load_s']:.2f}) "
              f"{p['other_programs_s']:5.2f} ({p['other_programs']})")
    ratio_wall = warm["calls"][0]["wall_s"] / steady["calls"][1]["wall_s"]
    ratio_cpu = warm["calls"][0]["cpu_s"] / steady["calls"][1]["cpu_s"]
    imp = warm["imports"]
    print(f"  warm / steady: {ratio_wall:.2f} (wall), {ratio_cpu:.2f} (CPU); target <= 2. "
          f"Imports before the first call (jaxhump's scan, JAX, diffrax, xarray, dask): "
          f"{_fmt(imp)} s, not in the calls; with them the warm first call is "
          f"{(warm['calls'][0]['wall_s'] + imp['wall_s']) / steady['calls'][1]['wall_s']:.2f}"
          f"x the steady state (wall)")
    return {"problem": problem, "rows": rows, "entries": entries, "traces": stored,
            "cold": cold, "warm": warm,
            "steady": steady, "warm_over_steady_wall": ratio_wall,
            "warm_over_steady_cpu": ratio_cpu}


def options(problem: dict) -> dict:
    results = {}
    with tempfile.TemporaryDirectory(prefix="jaxhump-bench-options-") as tmp:
        for variant in ("as-is", "checks-kept", "unit-time", "pieces"):
            save = str(Path(tmp) / f"{variant}.npz")
            res = run_child(problem, 2, None, variant=variant, save=save)
            res["poincare"] = np.load(save)["poincare"]
            results[variant] = res
    ref = results["as-is"]["poincare"]
    print(f"\noptions, {problem['n_speed']} speeds 45-70 km/h {problem} (no cache; wall / CPU s)")
    print("  variant       host callbacks  first call        second call       steps/speed"
          "  max |dP| [m, rad, ...]")
    out = {}
    for variant, res in results.items():
        diff = float(np.nanmax(np.abs(res["poincare"] - ref)))
        print(f"  {variant:13s} {res['host_callbacks']:14d}  {_fmt(res['calls'][0])}  "
              f"{_fmt(res['calls'][1])}  {res['mean_steps']:11.0f}  {diff:.1e}")
        out[variant] = {k: v for k, v in res.items() if k != "poincare"} | {"max_diff": diff}
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--only", nargs="+", choices=sorted(PROBLEMS))
    parser.add_argument("--options", action="store_true")
    parser.add_argument("--traces-off", action="store_true",
                        help="also run each problem with the store of traced programs off")
    parser.add_argument("--baseline", help="another checkout to measure first (PYTHONPATH)")
    parser.add_argument("--child", help=argparse.SUPPRESS)
    parser.add_argument("--calls", type=int, default=1, help=argparse.SUPPRESS)
    parser.add_argument("--variant", default="as-is", help=argparse.SUPPRESS)
    parser.add_argument("--save", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        print(json.dumps(child(json.loads(args.child), args.calls, args.variant, args.save)))
        return
    problems = QUICK if args.quick else PROBLEMS
    names = args.only or list(problems)
    print(f"load average at start: {os.getloadavg()}")
    report = {"load_start": os.getloadavg(), "quick": args.quick}
    if args.options:
        report["options"] = options(problems["short"])
    for name in names:
        if args.baseline:
            report[f"baseline_{name}"] = three_calls(name, problems[name], args.baseline,
                                                     "baseline")
        if args.traces_off:
            report[f"traces_off_{name}"] = three_calls(
                name, problems[name], None, "this checkout, traces off",
                env_extra={"JAXHUMP_NO_TRACES": "1"})
        report[name] = three_calls(name, problems[name], None, "this checkout")
    report["load_end"] = os.getloadavg()
    print(f"\nload average at end: {report['load_end']}")
    out = HERE / "out"
    out.mkdir(exist_ok=True)
    (out / "compile.json").write_text(json.dumps(report, indent=1, default=str))


if __name__ == "__main__":
    main()
