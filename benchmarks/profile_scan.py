"""Where the time of `scan_speeds` goes, and candidate strategies measured at equal accuracy.

Measurements, not package code. On a reduced seed protocol (speeds 45-70 km/h from eq. 14,
Poincare points after a transient), every candidate is timed in its steady state (compiled
beforehand) and its x_b / theta error at the Poincare points is taken against SciPy DOP853 at
rtol 1e-13 restarted at every corner (`_peers.py`):

1. the right-hand side's own cost per evaluation: jaxhump's `vector_field` (one lane in a
   compiled loop, and per lane of a 64-wide vmap) against the numba function of `_peers.py`;
2. the current scan (`scan_speeds`, Dopri8, the controller clipped at the corners): steps,
   rejected steps (from diffrax's statistics on the same solve), time per step against the
   cost of its 12 evaluations, the save-time interpolation (32 samples per period, the
   default, against 1), the batch (chunk) size;
3. a segment-by-segment integration between the known corner times (no jump clipping; each
   piece a plain `diffeqsolve` from just after one corner to just before the next, saving only
   its end), with Dopri8, Dopri5 and Tsit5 at several tolerances;
4. two host devices (`XLA_FLAGS=--xla_force_host_platform_device_count=2`) with the chunk split
   over them by `shard_map` (subprocess);
5. the persistent compilation cache: whether the scan's programs can be written to it (the
   current one cannot: diffrax's `SaveAt(ts=...)` checks are host callbacks), and the cold and
   warm first calls of the segment prototype in new processes.

Run: `python benchmarks/profile_scan.py` (`--quick` for a smoke run). Writes
`benchmarks/out/profile.json`.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import _peers  # noqa: E402

KMH = 1.0 / 3.6


def problem(quick: bool) -> dict:
    if quick:
        return dict(speeds=np.linspace(45.0, 70.0, 8), t_end=3.0, t_first=1.5, n_ref=3)
    return dict(speeds=np.linspace(45.0, 70.0, 16), t_end=6.0, t_first=3.0, n_ref=3)


def make_segment_scan(vehicle, road, solver, rtol, atol, n_periods, max_steps=4096,
                      carry_dt=False, controller=None):
    """A vmapped scan integrating piece by piece between the corners of both wheels.

    Every hump period has 8 corners (4 per wheel; the rear ones shifted by the wheelbase and
    folded into the period); each piece is one `diffeqsolve` with a plain PID controller from
    just after a corner to just before the next (diffrax's own convention at jump times),
    saving only its end. With `carry_dt` each piece starts with the mean accepted step of the
    previous one instead of diffrax's initial-step heuristic (2 evaluations and, often, a
    rejected first step). Returns a jitted `f(speeds_ms, y0s) -> (ends (n, n_periods, 8),
    steps, rejected, ok)`: the state at the end of every hump period.
    """
    import diffrax
    import equinox as eqx
    import jax
    import jax.numpy as jnp

    import jaxhump

    term = diffrax.ODETerm(jaxhump.vector_field)
    if controller is None:
        controller = diffrax.PIDController(rtol=rtol, atol=atol)

    def one(speed, y0):
        args = jaxhump.ModelArgs(vehicle=vehicle, road=road, speed=speed)
        period = road.hump_period(speed)
        s1 = road.humps[0].s1
        a = 0.25 * s1
        front = jnp.stack([0.0 * a, a, s1 - a, s1]) / speed
        rear = jnp.mod(front + vehicle.wheelbase / speed, period)
        offs = jnp.sort(jnp.concatenate([front, rear]))

        def period_step(carry, k):
            y, steps, rej, ok, h = carry
            t_start = road.t_on + k * period
            starts = t_start + offs
            ends = jnp.concatenate([starts[1:], (t_start + period)[None]])

            def piece(c, se):
                y, steps, rej, ok, h = c
                t0 = jnp.nextafter(se[0], jnp.inf)
                t1 = jnp.maximum(jnp.nextafter(se[1], -jnp.inf), t0)
                dt0 = jnp.clip(h, 1e-9, jnp.maximum(t1 - t0, 1e-9)) if carry_dt else None
                sol = diffrax.diffeqsolve(
                    term, solver, t0, t1, dt0, y, args, saveat=diffrax.SaveAt(t1=True),
                    stepsize_controller=controller,
                    max_steps=max_steps, throw=False, adjoint=diffrax.ForwardMode(),
                )
                good = sol.result == diffrax.RESULTS.successful
                y1 = jnp.where(good, sol.ys[-1], y)
                n_acc = sol.stats["num_accepted_steps"]
                # A piece shorter than the step would shrink h for nothing: keep the larger.
                h = jnp.maximum((t1 - t0) / jnp.maximum(n_acc, 1), jnp.where(n_acc > 1, 0.0, h))
                return (y1, steps + n_acc, rej + sol.stats["num_rejected_steps"],
                        ok & good, h), None

            (y, steps, rej, ok, h), _ = jax.lax.scan(piece, (y, steps, rej, ok, h),
                                                     (starts, ends))
            return (y, steps, rej, ok, h), y

        init = (y0, jnp.asarray(0), jnp.asarray(0), jnp.asarray(True), jnp.asarray(1e-4))
        (y, steps, rej, ok, _), ys = jax.lax.scan(period_step, init,
                                                  jnp.arange(n_periods, dtype=float))
        return ys, steps, rej, ok

    return eqx.filter_jit(jax.vmap(one))


def make_period_scan(vehicle, road, solver, rtol, atol, n_periods, max_humps, controller=None,
                     whole=False, max_steps=4096):
    """The current scheme replicated (one `diffeqsolve` per hump period, the PID controller
    clipped at the period's corners), with another controller, or (`whole`) one solve per
    speed over all periods, clipped at all corners, saving only the period ends."""
    import diffrax
    import equinox as eqx
    import jax
    import jax.numpy as jnp

    import jaxhump

    term = diffrax.ODETerm(jaxhump.vector_field)
    inner = controller if controller is not None else diffrax.PIDController(rtol=rtol, atol=atol)

    def solve(speed, y, t0, t1, ts, n_humps, steps):
        args = jaxhump.ModelArgs(vehicle=vehicle, road=road, speed=speed)
        jumps = road.kink_times(speed, vehicle.wheelbase, t0, t1, n_humps)
        ctrl = diffrax.ClipStepSizeController(inner, jump_ts=jumps)
        return diffrax.diffeqsolve(term, solver, t0, t1, None, y, args,
                                   saveat=diffrax.SaveAt(ts=ts), stepsize_controller=ctrl,
                                   max_steps=steps, throw=False, adjoint=diffrax.ForwardMode())

    def one(speed, y0):
        period = road.hump_period(speed)
        if whole:
            ts = period * jnp.arange(1, n_periods + 1, dtype=float)
            t1 = ts[-1]
            sol = solve(speed, y0, jnp.asarray(0.0), t1, ts, n_periods + 8,
                        max_steps * n_periods)
            ok = sol.result == diffrax.RESULTS.successful
            return (sol.ys, sol.stats["num_accepted_steps"], sol.stats["num_rejected_steps"],
                    ok)

        def step(c, k):
            y, acc, rej, ok = c
            t0, t1 = k * period, (k + 1.0) * period
            sol = solve(speed, y, t0, t1, t1[None], max_humps, max_steps)
            good = sol.result == diffrax.RESULTS.successful
            y1 = jnp.where(good, sol.ys[-1], y)
            return (y1, acc + sol.stats["num_accepted_steps"],
                    rej + sol.stats["num_rejected_steps"], ok & good), y1

        init = (y0, jnp.asarray(0), jnp.asarray(0), jnp.asarray(True))
        (y, acc, rej, ok), ys = jax.lax.scan(step, init, jnp.arange(n_periods, dtype=float))
        return ys, acc, rej, ok

    return eqx.filter_jit(jax.vmap(one))


def segment_points(ends, y0, speeds, road, prob):
    """Poincare points (for t >= t_first, up to t_end) from the period-end states."""
    s, t_on = float(road.period_length), float(road.t_on)
    out = []
    for i, v in enumerate(speeds):
        period = s / (v * KMH)
        m0 = int(np.ceil((prob["t_first"] - t_on) / period - 1e-9))
        m1 = int(np.floor((prob["t_end"] - t_on) / period + 1e-9))
        states = np.concatenate([y0[None], ends[i]], axis=0)
        out.append(states[m0:m1 + 1])
    return out


def n_periods_for(speeds, road, prob):
    return int(np.floor((prob["t_end"] - float(road.t_on)) * speeds.max() * KMH
                        / float(road.period_length) + 1e-9))


def rhs_costs(n_eval: int) -> dict:
    """CPU seconds per right-hand-side evaluation: numba, jaxhump one lane, jaxhump per lane of
    a 64-wide vmap (a chain of dependent evaluations, so none is optimised away)."""
    import jax
    import jax.numpy as jnp
    import numba

    import jaxhump

    veh, road = jaxhump.Vehicle(), jaxhump.Street.seed()
    v = 54.0 * KMH
    p = _peers.parameters(veh, road, v)
    y0 = _peers.seed_state(p)

    @numba.njit
    def loop(y, p, n):
        dy = np.empty(8)
        t = 0.0
        for _ in range(n):
            _peers.rhs(t, y, p, dy)
            for q in range(8):
                y[q] += 1e-12 * dy[q]
            t += 1e-6
        return y

    loop(y0.copy(), p, 10)
    t = time.process_time()
    loop(y0.copy(), p, n_eval)
    numba_s = (time.process_time() - t) / n_eval

    args = jaxhump.ModelArgs(vehicle=veh, road=road, speed=jnp.asarray(v))

    def chain(y, n):
        def body(i, c):
            t, y = c
            return t + 1e-6, y + 1e-12 * jaxhump.vector_field(t, y, args)
        return jax.lax.fori_loop(0, n, body, (jnp.asarray(0.0), y))[1]

    one = jax.jit(chain, static_argnums=1)
    many = jax.jit(jax.vmap(chain, in_axes=(0, None)), static_argnums=1)
    yj = jnp.asarray(y0)
    y64 = jnp.tile(yj, (64, 1)) + 1e-3 * jnp.arange(64.0)[:, None]
    one(yj, n_eval).block_until_ready()
    t = time.process_time()
    one(yj, n_eval).block_until_ready()
    jax_one = (time.process_time() - t) / n_eval
    m = max(n_eval // 16, 1000)
    many(y64, m).block_until_ready()
    t = time.process_time()
    many(y64, m).block_until_ready()
    jax_lane = (time.process_time() - t) / (m * 64)
    return {"numba_s": numba_s, "jax_one_lane_s": jax_one, "jax_per_lane_vmap64_s": jax_lane}


def timed(fn, *a):
    """Steady-state (wall, CPU) seconds of `fn(*a)` (called once before, to compile), and its
    output. CPU time is this process's, all threads: the fairer measure on a shared machine."""
    fn(*a)
    t, c = time.perf_counter(), time.process_time()
    out = fn(*a)
    return (time.perf_counter() - t, time.process_time() - c), out


def shard_child(quick: bool, rtol: float) -> None:
    """Subprocess with 2 host devices: the segment prototype on 1 device and split over 2."""
    import diffrax
    import jax
    import jax.numpy as jnp
    from jax.sharding import Mesh, PartitionSpec

    import jaxhump

    prob = problem(quick)
    veh, road = jaxhump.Vehicle(), jaxhump.Street.seed()
    n_p = n_periods_for(prob["speeds"], road, prob)
    f = make_segment_scan(veh, road, diffrax.Dopri8(), rtol, rtol * 1e-2, n_p, carry_dt=True)
    sp = jnp.asarray(prob["speeds"] * KMH)
    y0 = jnp.tile(jnp.asarray(veh.seed_initial_state()), (sp.size, 1))
    t1, _ = timed(lambda a, b: jax.block_until_ready(f(a, b)), sp, y0)
    mesh = Mesh(np.array(jax.devices()[:2]), ("d",))
    g = jax.jit(jax.shard_map(lambda a, b: f(a, b), mesh=mesh,
                              in_specs=(PartitionSpec("d"), PartitionSpec("d")),
                              out_specs=PartitionSpec("d"), check_vma=False))
    t2, _ = timed(lambda a, b: jax.block_until_ready(g(a, b)), sp, y0)
    print("SHARD_RESULT " + json.dumps({"devices": len(jax.devices()), "one_device_s": t1[0],
                                        "one_device_cpu_s": t1[1], "two_devices_s": t2[0],
                                        "two_devices_cpu_s": t2[1]}))


def cache_child(quick: bool, rtol: float) -> None:
    """Subprocess: first call of the segment prototype (cold or warm cache, by the caller)."""
    t0 = time.perf_counter()
    import diffrax
    import jax
    import jax.numpy as jnp

    import jaxhump

    t_import = time.perf_counter() - t0
    prob = problem(quick)
    veh, road = jaxhump.Vehicle(), jaxhump.Street.seed()
    f = make_segment_scan(veh, road, diffrax.Dopri8(), rtol, rtol * 1e-2,
                          n_periods_for(prob["speeds"], road, prob), carry_dt=True)
    sp = jnp.asarray(prob["speeds"] * KMH)
    y0 = jnp.tile(jnp.asarray(veh.seed_initial_state()), (sp.size, 1))
    t = time.perf_counter()
    jax.block_until_ready(f(sp, y0))
    first = time.perf_counter() - t
    t = time.perf_counter()
    jax.block_until_ready(f(sp, y0))
    steady = time.perf_counter() - t
    print("CACHE_RESULT " + json.dumps({"import_s": t_import, "first_call_s": first,
                                        "steady_call_s": steady}))


def _child(args, env):
    cmd = [sys.executable, str(Path(__file__).resolve())] + args
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True)
    if proc.returncode:
        raise RuntimeError(proc.stderr[-3000:])
    return proc.stdout


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--out", default=str(HERE / "out"))
    ap.add_argument("--sections", default="rhs,current,strategies,solvers,shard,cache",
                    help="comma-separated subset of rhs,current,strategies,solvers,shard,cache")
    ap.add_argument("--child", choices=("shard", "cache"), help=argparse.SUPPRESS)
    opts = ap.parse_args()
    if opts.child == "shard":
        shard_child(opts.quick, 1e-8)
        return
    if opts.child == "cache":
        cache_child(opts.quick, 1e-8)
        return

    import diffrax
    import jax
    import jax.numpy as jnp

    import jaxhump
    from jaxhump.numerics.simulate import _max_humps

    prob = problem(opts.quick)
    sections = set(opts.sections.split(","))
    speeds = prob["speeds"]
    veh, road = jaxhump.Vehicle(), jaxhump.Street.seed()
    sub = np.unique(np.round(np.linspace(0, speeds.size - 1, prob["n_ref"])).astype(int))
    params = [_peers.parameters(veh, road, v * KMH) for v in speeds]
    y0 = _peers.seed_state(params[0])
    report = {"problem": {k: (v.tolist() if isinstance(v, np.ndarray) else v)
                          for k, v in prob.items()}, "load_average": os.getloadavg()[0]}
    print(f"profile_scan: {speeds.size} speeds, {prob['t_end']:g} s from eq. 14, Poincare "
          f"points for t >= {prob['t_first']:g} s; load average {os.getloadavg()[0]:.1f}",
          flush=True)
    ref = _peers.scipy_scan([params[i] for i in sub], y0, prob["t_end"], prob["t_first"],
                            1e-13, 1e-15)

    def err(pts):
        return (max(float(np.max(np.abs(pts[i][:, 0] - r[:, 0]))) for i, r in zip(sub, ref)),
                max(float(np.max(np.abs(pts[i][:, 2] - r[:, 2]))) for i, r in zip(sub, ref)))

    rows = []

    def add(name, t_run, pts, **extra):
        (t_run, cpu), e = t_run, err(pts)
        rows.append({"name": name, "time_s": t_run, "cpu_s": cpu, "err_x_b": e[0],
                     "err_theta": e[1], **extra})
        more = "".join(f"  {k} {v:.4g}" for k, v in extra.items())
        print(f"  {name:<46} {t_run:7.2f} s (CPU {cpu:7.2f} s)  x_b {e[0]:.1e}  theta "
              f"{e[1]:.1e}{more}", flush=True)

    # 1. The right-hand side's own cost.
    costs = {} if "rhs" not in sections else rhs_costs(200_000 if opts.quick else 2_000_000)
    report["rhs"] = costs
    if costs:
        print(f"right-hand side per evaluation: numba {costs['numba_s'] * 1e9:.0f} ns, jaxhump "
              f"one lane {costs['jax_one_lane_s'] * 1e9:.0f} ns, jaxhump per lane of a 64-wide "
              f"vmap {costs['jax_per_lane_vmap64_s'] * 1e9:.0f} ns", flush=True)

    # 2. The current scan.
    def scan(rtol, **kw):
        kw.setdefault("samples_per_period", 1)
        return jaxhump.scan_speeds(veh, road, speeds, t_end=prob["t_end"],
                                   t_transient=prob["t_first"], x0="seed", rtol=rtol,
                                   atol=rtol * 1e-2, classify=False, progress=False, **kw)

    def pts_of(ds):
        return [ds.poincare.values[i, : int(n)] for i, n in enumerate(ds.n_valid.values)]

    if "current" in sections:
        print("current scan_speeds (Dopri8, clipped at the corners, one period per solve):")
        for rtol in (1e-6, 1e-8):
            t_run, ds = timed(lambda r=rtol: scan(r))
            steps = float(ds.num_steps.mean())
            add(f"scan_speeds rtol {rtol:g}", t_run, pts_of(ds), steps_per_speed=steps,
                cpu_us_per_step=t_run[1] / (steps * speeds.size) * 1e6)
        t_run, ds = timed(lambda: scan(1e-8, samples_per_period=32))
        add("scan_speeds rtol 1e-8, 32 samples/period", t_run, pts_of(ds))
        for chunk in (1, 4):
            t_run, ds = timed(lambda c=chunk: scan(1e-8, chunk_size=c))
            add(f"scan_speeds rtol 1e-8, chunk {chunk}", t_run, pts_of(ds))

    n_p = n_periods_for(speeds, road, prob)
    sp = jnp.asarray(speeds * KMH)
    y0s = jnp.tile(jnp.asarray(veh.seed_initial_state()), (speeds.size, 1))
    s_w, wb = float(road.period_length), float(veh.wheelbase)
    v_lo = float(speeds.min()) * KMH
    mh = _max_humps(float(speeds.max()) * KMH, 0.0, s_w / v_lo + wb / v_lo, s_w, wb)

    def run_variant(label, f):
        t = time.perf_counter()
        jax.block_until_ready(f(sp, y0s))
        t_first = time.perf_counter() - t
        t_run, (ends, acc, rej, ok) = timed(lambda: jax.block_until_ready(f(sp, y0s)))
        add(label, t_run,
            segment_points(np.asarray(ends), np.asarray(y0s[0]), speeds, road, prob),
            steps_per_speed=float(np.mean(acc)), rejected_per_speed=float(np.mean(rej)),
            first_call_s=t_first, ok=float(np.all(ok)),
            cpu_us_per_step=t_run[1] / (float(np.sum(acc)) + float(np.sum(rej))) * 1e6)

    def pid(rtol, **kw):
        return diffrax.PIDController(rtol=rtol, atol=rtol * 1e-2, **kw)

    if "strategies" in sections:
        print("strategies (Dopri8; steps = accepted, rejected apart):")
        for rtol in (1e-6, 1e-8):
            run_variant(f"per period, clipped (as now) rtol {rtol:g}", make_period_scan(
                veh, road, diffrax.Dopri8(), rtol, rtol * 1e-2, n_p, mh))
        run_variant("per period, clipped, PI 0.3/0.4 rtol 1e-08", make_period_scan(
            veh, road, diffrax.Dopri8(), 1e-8, 1e-10, n_p, mh,
            controller=pid(1e-8, pcoeff=0.3, icoeff=0.4)))
        if opts.quick:
            run_variant("per period, clipped, factormax 4 rtol 1e-08", make_period_scan(
                veh, road, diffrax.Dopri8(), 1e-8, 1e-10, n_p, mh,
                controller=pid(1e-8, factormax=4)))
        run_variant("one solve per speed, all corners rtol 1e-08", make_period_scan(
            veh, road, diffrax.Dopri8(), 1e-8, 1e-10, n_p, mh, whole=True))
        run_variant("pieces, initial-step heuristic rtol 1e-08", make_segment_scan(
            veh, road, diffrax.Dopri8(), 1e-8, 1e-10, n_p))
        for rtol in (1e-6, 1e-8):
            run_variant(f"pieces, step carried over rtol {rtol:g}", make_segment_scan(
                veh, road, diffrax.Dopri8(), rtol, rtol * 1e-2, n_p, carry_dt=True))

    if "solvers" in sections:
        print("solvers and tolerances (pieces, step carried over):")
        cands = [("Dopri8", diffrax.Dopri8(), 1e-10), ("Dopri5", diffrax.Dopri5(), 1e-8),
                 ("Tsit5", diffrax.Tsit5(), 1e-8)]
        for name, solver, rtol in cands:
            run_variant(f"pieces {name} rtol {rtol:g}", make_segment_scan(
                veh, road, solver, rtol, rtol * 1e-2, n_p, carry_dt=True))

    # CyRK on the same problem, for scale.
    _peers.cyrk_scan(params[:1], y0, 0.2, 0.1, 1e-6)
    for rtol in (1e-7, 1e-9):
        t, c = time.perf_counter(), time.process_time()
        pts, steps, ok = _peers.cyrk_scan(params, y0, prob["t_end"], prob["t_first"], rtol)
        t_run = (time.perf_counter() - t, time.process_time() - c)
        add(f"CyRK DOP853 rtol {rtol:g}", t_run, pts, steps_per_speed=steps / speeds.size,
            cpu_us_per_step=t_run[1] / steps * 1e6)

    # 4. Two host devices.
    if "shard" in sections:
        env = dict(os.environ, XLA_FLAGS="--xla_force_host_platform_device_count=2",
                   JAXHUMP_NO_CACHE="1")
        args = ["--child", "shard"] + (["--quick"] if opts.quick else [])
        line = [ln for ln in _child(args, env).splitlines() if ln.startswith("SHARD_RESULT")][-1]
        report["shard"] = sh = json.loads(line.split(" ", 1)[1])
        print(f"two host devices (pieces Dopri8 rtol 1e-8, step carried): one device "
              f"{sh['one_device_s']:.2f} s (CPU {sh['one_device_cpu_s']:.2f} s), split over two "
              f"{sh['two_devices_s']:.2f} s (CPU {sh['two_devices_cpu_s']:.2f} s)", flush=True)

    # 5. The persistent cache with the prototype (no SaveAt(ts) checks, so no host callbacks).
    if "cache" in sections:
        with tempfile.TemporaryDirectory(prefix="jaxhump-profile-cache-") as folder:
            env = dict(os.environ, JAXHUMP_CACHE_DIR=folder)
            env.pop("JAXHUMP_NO_CACHE", None)
            res = {}
            for mode in ("cold", "warm"):
                args = ["--child", "cache"] + (["--quick"] if opts.quick else [])
                line = [ln for ln in _child(args, env).splitlines()
                        if ln.startswith("CACHE_RESULT")][-1]
                res[mode] = json.loads(line.split(" ", 1)[1])
            res["cache_files"] = len(list(Path(folder).glob("jit_*")))
        report["prototype_cache"] = res
        print(f"persistent cache, pieces Dopri8 rtol 1e-8 in new processes: cold first call "
              f"{res['cold']['first_call_s']:.1f} s, warm first call "
              f"{res['warm']['first_call_s']:.1f} s, steady {res['warm']['steady_call_s']:.2f} s",
              flush=True)

    report["rows"] = rows
    out = Path(opts.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "profile.json").write_text(json.dumps(report, indent=1))
    print(f"wrote {out / 'profile.json'}")


if __name__ == "__main__":
    main()
