"""Equal-accuracy speed benchmark of the speed scan: jaxhump against compiled CPU peers.

Two protocols, all methods in one run:

- seed: 126 speeds 45-70 km/h (every 0.2 km/h), 20 s from eq. 14 (`x0="seed"`), Poincare
  points `t_on + k T` for t >= 10 s (seed Figs. 3-4);
- settled: 6 speeds 45-70 km/h, 110 s from eq. 14, Poincare points for t >= 100 s (a long
  transient then a window: the motion has had four heave time constants to settle).

Methods (the peers' right-hand side is written from the seed's equations in `_peers.py`, not
from jaxhump's code, and checked against `jaxhump.vector_field` at the start; it takes the
springs' `|D|**n` from square roots for the seed's exponents 1.25 and 1.5, as a user who
knows them would, not from libm's `pow`, which made each peer 1.4-1.7x slower):

- jaxhump `scan_speeds` (Dopri8, the step controller told the corners), several rtol, and
  its fixed-step path (`SolverOptions(loop="scan", dt=...)`: RK4 on a grid of steps laid on
  every corner of both wheels), several dt; compilation is done beforehand on a chunk of the
  same shape, so the time is the steady state; the fixed-step path split over both cores
  (two host devices, `XLA_FLAGS=--xla_force_host_platform_device_count=2`, in a subprocess);
  and both with the suspension dampers' switches located inside the steps
  (`SolverOptions(locate_switches=True)`);
- CyRK's C++ DOP853 called from numba (`nbsolve2_ivp`, `cfunc` right-hand side), restarted at
  every corner of both wheels' trapezoids, several rtol (atol = rtol / 100 throughout);
- numba fixed-step RK4, `dt = T / N`, several N;
- SciPy DOP853 and RK45 restarted at every corner, on the reference speeds only, scaled to
  all speeds (their time per speed times the number of speeds).

Errors: max |error| of x_b (m) and theta (rad) over the Poincare points of a subset of the
speeds, against SciPy DOP853 at rtol 1e-13 (atol 1e-15) restarted at every corner.

Compilation: the cold first call (empty cache, new process), the warm first call in a new
process (cache filled by the cold one) and the steady-state call are measured in subprocesses
for the seed protocol at rtol 1e-8.

On a GPU (`JAX_PLATFORMS=cuda`, with a jaxlib built for CUDA) the same script runs jaxhump's
rows there and the peers on the CPU; it prints and stores the platform and the card. The
rows split over "2 cores" are then the same scan on the GPU's one device (the host-device
flag only splits a CPU).

Run: `python benchmarks/bench_accuracy.py` (about 20 min on a 2-core CPU) or `--quick` (a
smoke run of a minute or two). Each run is timed once after its compilation; `--repeats N`
times each jaxhump, CyRK and numba run N times and keeps the fastest (SciPy's run once).
Writes `benchmarks/out/accuracy.json` and `benchmarks/out/accuracy_pareto.png`.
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

try:
    import _peers
except ImportError as err:  # benchmark-only dependencies (pyproject extra "bench")
    raise SystemExit(f"bench_accuracy.py needs numba and CyRK: pip install 'jaxhump[bench]' "
                     f"({err})") from err

KMH = 1.0 / 3.6


def protocols(quick: bool) -> dict:
    seed_speeds = np.round(np.arange(45.0, 70.0 + 1e-9, 0.2), 1)
    if quick:
        return {
            "seed": dict(speeds=seed_speeds[::16], t_end=4.0, t_first=2.0, n_ref=3),
            "settled": dict(speeds=np.array([45.0, 70.0]), t_end=22.0, t_first=20.0, n_ref=2),
        }
    return {
        "seed": dict(speeds=seed_speeds, t_end=20.0, t_first=10.0, n_ref=6),
        "settled": dict(speeds=np.linspace(45.0, 70.0, 6), t_end=110.0, t_first=100.0, n_ref=2),
    }


def ref_subset(n: int, n_ref: int) -> np.ndarray:
    return np.unique(np.round(np.linspace(0, n - 1, n_ref)).astype(int))


def errors(points: list[np.ndarray], ref: list[np.ndarray]) -> tuple[float, float]:
    """Max |error| of x_b (m) and theta (rad) over every point of every speed."""
    e_x = max(float(np.max(np.abs(p[:, 0] - r[:, 0]))) for p, r in zip(points, ref))
    e_t = max(float(np.max(np.abs(p[:, 2] - r[:, 2]))) for p, r in zip(points, ref))
    return e_x, e_t


class Clock:
    """Wall time and this process's CPU time (all threads): the machine is shared, and CPU
    time is the fairer measure of work when other jobs take cores away."""

    def __init__(self):
        self.wall, self.cpu = time.perf_counter(), time.process_time()

    def read(self) -> tuple[float, float]:
        return time.perf_counter() - self.wall, time.process_time() - self.cpu


def best_of(repeats: int, call):
    """`call()` `repeats` times: `((wall, cpu), result)` of the run with the least wall time
    (the same for every method, jaxhump and peers alike)."""
    best = None
    for _ in range(repeats):
        t = Clock()
        result = call()
        times = t.read()
        if best is None or times[0] < best[0][0]:
            best = (times, result)
    return best


class CompileTimer:
    """Sums XLA backend compile time reported by jax.monitoring while active."""

    def __init__(self):
        import jax

        self.total = 0.0
        self.count = 0
        self.active = False
        jax.monitoring.register_event_duration_secs_listener(self._listen)

    def _listen(self, event, duration, **kwargs):
        if self.active and event == "/jax/core/compile/backend_compile_duration":
            self.total += duration
            self.count += 1

    def __enter__(self):
        self.total, self.count, self.active = 0.0, 0, True
        return self

    def __exit__(self, *exc):
        self.active = False


def jaxhump_scan(speeds, proto, rtol, dt=None, located=False):
    """The adaptive scan at `rtol`, or with `dt` the fixed-step one (RK4 on the corners;
    `located`: with the dampers' switches located inside the steps)."""
    import jaxhump

    if dt is None:
        options = jaxhump.SolverOptions(rtol=rtol, atol=rtol * 1e-2)
    else:
        options = jaxhump.SolverOptions(loop="scan", dt=dt, locate_switches=located)
    return jaxhump.scan_speeds(
        jaxhump.Vehicle(), jaxhump.Street.seed(), speeds, t_end=proto["t_end"],
        t_transient=proto["t_first"], x0="seed", options=options,
        samples_per_period=1, classify=False, progress=False,
    )


def jaxhump_points(ds) -> list[np.ndarray]:
    p = ds.poincare.values
    return [p[i, : int(n)] for i, n in enumerate(ds.n_valid.values)]


def warm_speeds(speeds: np.ndarray, chunk: int) -> np.ndarray:
    """A chunk of speeds with the full set's extremes: the same static shapes, so the same
    compiled program as the full scan (the protocol's sizes depend on min and max speed)."""
    chunk = min(chunk, speeds.size)
    return speeds[np.round(np.linspace(0, speeds.size - 1, chunk)).astype(int)]


def check_peers_against_jaxhump() -> dict:
    """The independent right-hand side and initial state against jaxhump's, at 54 km/h."""
    import jax.numpy as jnp

    import jaxhump

    veh, road = jaxhump.Vehicle(), jaxhump.Street.seed()
    v = 54.0 * KMH
    p = _peers.parameters(veh, road, v)
    y0 = _peers.seed_state(p)
    args = jaxhump.ModelArgs(vehicle=veh, road=road, speed=jnp.asarray(v))
    rng = np.random.default_rng(0)
    worst = 0.0
    for _ in range(200):
        t = rng.uniform(0.0, 20.0)
        y = y0 + rng.normal(size=8) * 0.05
        a = np.asarray(jaxhump.vector_field(t, jnp.asarray(y), args))
        b = np.empty(8)
        _peers.rhs(t, y, p, b)
        worst = max(worst, float(np.max(np.abs(a - b) / (1.0 + np.abs(a)))))
    d0 = float(np.max(np.abs(y0 - np.asarray(veh.seed_initial_state()))))
    return {"rhs_max_rel_diff": worst, "x0_max_diff": d0}


def cache_child(mode: str, quick: bool, rtol: float) -> None:
    """Run in a subprocess: time the first call (and with mode 'warm' the second)."""
    t0 = time.perf_counter()
    import jaxhump  # noqa: F401  (the import is part of a new process's cost)

    t_import = time.perf_counter() - t0
    proto = protocols(quick)["seed"]
    timer = CompileTimer()
    out = {"mode": mode, "import_s": t_import}
    with timer:
        t = Clock()
        jaxhump_scan(proto["speeds"], proto, rtol)
        out["first_call_s"], out["first_call_cpu_s"] = t.read()
    out["first_call_compile_s"], out["first_call_compiles"] = timer.total, timer.count
    if mode == "warm":
        with timer:
            t = Clock()
            jaxhump_scan(proto["speeds"], proto, rtol)
            out["steady_call_s"], out["steady_call_cpu_s"] = t.read()
        out["steady_call_compiles"] = timer.count
    print("CACHE_RESULT " + json.dumps(out))


def devices_child(name: str, quick: bool, dt: float, located: bool, repeats: int) -> None:
    """Run in a subprocess with two host devices: the fixed-step scan split over both CPU
    cores (warm-up call, then the timed ones, best of `repeats`); prints its times and the
    reference speeds' Poincare points."""
    import jax

    proto = protocols(quick)[name]
    speeds = proto["speeds"]
    jaxhump_scan(speeds, proto, None, dt=dt, located=located)
    (wall, cpu), ds = best_of(repeats, lambda: jaxhump_scan(speeds, proto, None, dt=dt,
                                                            located=located))
    sub = ref_subset(speeds.size, proto["n_ref"])
    pts = jaxhump_points(ds)
    print("DEVICES_RESULT " + json.dumps({
        "devices": len(jax.local_devices()), "time_s": wall, "cpu_s": cpu,
        "points": [pts[i].tolist() for i in sub],
        "steps_per_speed": float(ds.num_steps.mean())}))


def run_child(args: list[str], env: dict, tag: str, quick: bool) -> dict:
    """Run this script in a new process with `args`; the JSON its last `tag` line prints."""
    cmd = [sys.executable, str(Path(__file__).resolve()), *args] + (["--quick"] if quick else [])
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True, check=True)
    line = [ln for ln in proc.stdout.splitlines() if ln.startswith(tag + " ")][-1]
    return json.loads(line.removeprefix(tag + " "))


def two_devices(name: str, quick: bool, dt: float, located: bool = False,
                repeats: int = 1) -> dict:
    env = dict(os.environ, XLA_FLAGS="--xla_force_host_platform_device_count=2")
    args = (["--devices-child", name, "--dt-child", str(dt), "--repeats", str(repeats)]
            + (["--located-child"] * located))
    return run_child(args, env, "DEVICES_RESULT", quick)


def measure_cache(quick: bool, rtol: float) -> dict:
    results = {}
    with tempfile.TemporaryDirectory(prefix="jaxhump-bench-cache-") as folder:
        env = dict(os.environ, JAXHUMP_CACHE_DIR=folder)
        env.pop("JAXHUMP_NO_CACHE", None)
        for mode in ("cold", "warm"):
            t = time.perf_counter()
            results[mode] = run_child(["--cache-child", mode, "--rtol-cache", repr(rtol)], env,
                                      "CACHE_RESULT", quick)
            results[mode]["process_wall_s"] = time.perf_counter() - t
        results["cache_size_mb"] = sum(f.stat().st_size for f in Path(folder).rglob("*")
                                       if f.is_file()) / 2**20
    return results


def run_protocol(name, proto, opts, timer, rows):
    import jaxhump

    speeds = proto["speeds"]
    n = speeds.size
    sub = ref_subset(n, proto["n_ref"])
    veh, road = jaxhump.Vehicle(), jaxhump.Street.seed()
    params = [_peers.parameters(veh, road, v * KMH) for v in speeds]
    y0 = _peers.seed_state(params[0])
    t_end, t_first = proto["t_end"], proto["t_first"]
    print(f"\n== protocol {name}: {n} speeds {speeds[0]:g}-{speeds[-1]:g} km/h, {t_end:g} s "
          f"from eq. 14, Poincare points for t >= {t_first:g} s; errors on {sub.size} speeds "
          f"({', '.join(f'{v:g}' for v in speeds[sub])} km/h)")

    t = time.perf_counter()
    ref = _peers.scipy_scan([params[i] for i in sub], y0, t_end, t_first, 1e-13, 1e-15)
    t_ref = time.perf_counter() - t
    print(f"reference SciPy DOP853 rtol 1e-13 restarted at every corner: {t_ref:.1f} s for "
          f"{sub.size} speeds")

    def add(method, setting, t_run, pts_sub, extra=None, scaled=False):
        t_run, cpu = t_run
        e = errors(pts_sub, ref)
        row = {"protocol": name, "method": method, "setting": setting, "time_s": t_run,
               "cpu_s": cpu, "err_x_b": e[0], "err_theta": e[1], "scaled": scaled,
               **(extra or {})}
        rows.append(row)
        note = " (scaled)" if scaled else ""
        more = "".join(f"  {k} {v:.3g}" if isinstance(v, float) else f"  {k} {v}"
                       for k, v in (extra or {}).items())
        print(f"  {method:<24} {setting:<12} {t_run:9.2f} s (CPU {cpu:8.2f} s){note:<9} "
              f"x_b {e[0]:.2e} m  "
              f"theta {e[1]:.2e} rad{more}", flush=True)

    # CyRK: compile its numba driver once (tiny run), then time each tolerance.
    _peers.cyrk_scan(params[:1], y0, 0.2, 0.1, 1e-6)
    for rtol in opts.cyrk_rtols:
        t_run, (pts, steps, ok) = best_of(
            opts.repeats, lambda rtol=rtol: _peers.cyrk_scan(params, y0, t_end, t_first, rtol))
        if not ok:
            print(f"  CyRK DOP853 rtol {rtol:g}: a piece failed")
        add("CyRK DOP853", f"rtol {rtol:g}", t_run, [pts[i] for i in sub],
            {"steps_per_speed": steps / n})

    _peers.rk4_scan(params[:1], y0, 0.2, 0.1, 8)
    for n_per in opts.rk4_steps:
        t_run, pts = best_of(opts.repeats,
                             lambda n_per=n_per: _peers.rk4_scan(params, y0, t_end, t_first, n_per))
        add("numba RK4", f"N = {n_per}", t_run, [pts[i] for i in sub])

    runs = [("jaxhump scan_speeds", f"rtol {r:g}", dict(rtol=r))
            for r in (opts.jax_rtols if name == "seed" else opts.jax_rtols[:2])]
    runs += [("jaxhump fixed steps", f"dt {dt:g}", dict(rtol=None, dt=dt))
             for dt in opts.jax_dts]
    runs += [("jaxhump fixed, located", f"dt {dt:g}", dict(rtol=None, dt=dt, located=True))
             for dt in opts.jax_dts_located]
    for method, setting, kw in runs:
        with timer:
            t = time.perf_counter()
            jaxhump_scan(warm_speeds(speeds, 64), proto, **kw)
            t_warm = time.perf_counter() - t
        compile_s = timer.total
        with timer:
            t_run, ds = best_of(opts.repeats, lambda kw=kw: jaxhump_scan(speeds, proto, **kw))
        if timer.count:
            print(f"  (jaxhump {setting}: {timer.count} compilation(s) in the timed call)")
        pts = jaxhump_points(ds)
        add(method, setting, t_run, [pts[i] for i in sub],
            {"compile_s": compile_s, "warmup_call_s": t_warm,
             "steps_per_speed": float(ds.num_steps.mean())})

    for located, dts in ((False, opts.jax_dts_devices), (True, opts.jax_dts_located_devices)):
        for dt in dts:
            res = two_devices(name, opts.quick, dt, located, opts.repeats)
            method = "jaxhump located, 2 cores" if located else "jaxhump fixed, 2 cores"
            add(method, f"dt {dt:g}", (res["time_s"], res["cpu_s"]),
                [np.asarray(p) for p in res["points"]],
                {"devices": res["devices"], "steps_per_speed": res["steps_per_speed"]})

    for method, rtol in (("DOP853", 1e-8), ("RK45", 1e-6)):
        t = Clock()
        pts = _peers.scipy_scan([params[i] for i in sub], y0, t_end, t_first, rtol,
                                method=method)
        t_run = tuple(x * n / sub.size for x in t.read())
        add(f"SciPy {method}", f"rtol {rtol:g}", t_run, pts, scaled=True)
    return {"reference_s": t_ref, "reference_speeds": speeds[sub].tolist()}


def plot(rows, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = sorted({r["protocol"] for r in rows}, key=lambda s: s != "seed")
    if not names:  # e.g. --protocols none (the compilation figures only)
        return
    fig, axes = plt.subplots(1, len(names), figsize=(6.0 * len(names), 4.6), squeeze=False)
    style = {"jaxhump scan_speeds": "o-", "jaxhump fixed steps": "P-",
             "jaxhump fixed, 2 cores": "X--", "jaxhump fixed, located": "*-",
             "jaxhump located, 2 cores": "*--", "CyRK DOP853": "s-",
             "numba RK4": "^-",
             "SciPy DOP853": "D", "SciPy RK45": "v--"}
    for ax, name in zip(axes[0], names):
        sel = [r for r in rows if r["protocol"] == name]
        for method in style:
            rr = [r for r in sel if r["method"] == method]
            if not rr:
                continue
            rr.sort(key=lambda r: r["err_x_b"])
            ax.loglog([r["err_x_b"] for r in rr], [r["time_s"] for r in rr], style[method],
                      label=method + (" (scaled)" if rr[0]["scaled"] else ""))
            for r in rr:
                label = r["setting"].replace("rtol ", "").replace("dt ", "")
                ax.annotate(label, (r["err_x_b"], r["time_s"]), fontsize=7, xytext=(3, 3),
                            textcoords="offset points")
        ax.set_xlabel("max error of x_b at the Poincare points [m]")
        ax.set_ylabel("wall time for all speeds [s] (CPU times in accuracy.json)")
        ax.set_title(f"protocol: {name}")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def summary(rows):
    """Ratios at equal or better accuracy: for each jaxhump point, the cheapest peer run with
    an x_b error no larger than jaxhump's (None if no peer run is that accurate)."""
    lines = []
    for r in rows:
        if not r["method"].startswith("jaxhump"):
            continue
        for peer in ("CyRK DOP853", "numba RK4"):
            cand = [q for q in rows if q["protocol"] == r["protocol"] and q["method"] == peer
                    and q["err_x_b"] <= r["err_x_b"]]
            if cand:
                best = min(cand, key=lambda q: q["time_s"])
                lines.append(f"  {r['protocol']}: {r['method']} {r['setting']} (x_b "
                             f"{r['err_x_b']:.1e} "
                             f"m) {r['time_s']:.1f} s / {peer} {best['setting']} (x_b "
                             f"{best['err_x_b']:.1e} m) {best['time_s']:.2f} s = "
                             f"{r['time_s'] / best['time_s']:.2f}x wall, "
                             f"{r['cpu_s'] / best['cpu_s']:.2f}x CPU")
            else:
                lines.append(f"  {r['protocol']}: {r['method']} {r['setting']}: no {peer} "
                             f"run as "
                             f"accurate")
    # The targets' reading: for each peer run, the cheapest jaxhump run (adaptive or fixed
    # steps, one or two cores) at least as accurate.
    for q in rows:
        if q["method"] not in ("CyRK DOP853", "numba RK4"):
            continue
        cand = [r for r in rows if r["protocol"] == q["protocol"]
                and r["method"].startswith("jaxhump") and r["err_x_b"] <= q["err_x_b"]]
        if not cand:
            lines.append(f"  {q['protocol']}: {q['method']} {q['setting']}: no jaxhump run "
                         f"as accurate")
            continue
        for key in ("time_s", "cpu_s"):
            best = min(cand, key=lambda r: r[key])
            lines.append(f"  {q['protocol']}: {q['method']} {q['setting']} (x_b "
                         f"{q['err_x_b']:.1e} m) against the cheapest jaxhump as accurate, "
                         f"by {'wall' if key == 'time_s' else 'CPU'} time: {best['method']} "
                         f"{best['setting']} (x_b {best['err_x_b']:.1e} m) = "
                         f"{best[key] / q[key]:.2f}x")
    return lines


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="few speeds, short runs")
    ap.add_argument("--skip-cache", action="store_true", help="no cold/warm subprocesses")
    ap.add_argument("--protocols", default="seed,settled", help="comma-separated subset")
    ap.add_argument("--out", default=str(HERE / "out"))
    ap.add_argument("--repeats", type=int, default=1,
                    help="time each jaxhump, CyRK and numba run this many times and keep "
                         "the fastest (SciPy's runs once)")
    ap.add_argument("--cache-child", choices=("cold", "warm"), help=argparse.SUPPRESS)
    ap.add_argument("--rtol-cache", type=float, default=1e-8, help=argparse.SUPPRESS)
    ap.add_argument("--jax-rtols", type=float, nargs="+", help="jaxhump adaptive rtols")
    ap.add_argument("--jax-dts", type=float, nargs="+", help="jaxhump fixed steps dt, s")
    ap.add_argument("--jax-dts-devices", type=float, nargs="*",
                    help="dt of the fixed-step runs split over two host devices (subprocesses)")
    ap.add_argument("--jax-dts-located", type=float, nargs="*",
                    help="dt of fixed-step runs with the dampers' switches located")
    ap.add_argument("--jax-dts-located-devices", type=float, nargs="*",
                    help="the same, split over two host devices (subprocesses)")
    ap.add_argument("--devices-child", help=argparse.SUPPRESS)
    ap.add_argument("--located-child", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--dt-child", type=float, help=argparse.SUPPRESS)
    opts = ap.parse_args()
    if opts.repeats < 1:
        ap.error(f"--repeats must be at least 1, got {opts.repeats}")
    if opts.devices_child:
        devices_child(opts.devices_child, opts.quick, opts.dt_child, opts.located_child,
                      opts.repeats)
        return
    if opts.cache_child:
        cache_child(opts.cache_child, opts.quick, opts.rtol_cache)
        return
    if opts.jax_rtols is None:
        opts.jax_rtols = [1e-6, 1e-8] if opts.quick else [1e-6, 1e-8, 1e-10]
    if opts.jax_dts is None:
        opts.jax_dts = [2e-3, 1e-3] if opts.quick else [4e-3, 3e-3, 2e-3, 1e-3, 7e-4, 6e-4,
                                                         5e-4, 2.5e-4]
    if opts.jax_dts_located is None:
        opts.jax_dts_located = [1e-3] if opts.quick else [1e-3, 9e-4, 8e-4, 7e-4, 6e-4,
                                                          5e-4, 4e-4, 2.5e-4]
    if opts.jax_dts_located_devices is None:
        opts.jax_dts_located_devices = [] if opts.quick else [1e-3, 9e-4, 8e-4, 7e-4, 6e-4,
                                                              5e-4, 4e-4, 2.5e-4]
    if opts.jax_dts_devices is None:
        opts.jax_dts_devices = [2e-3] if opts.quick else [3e-3, 2e-3, 1e-3, 7e-4, 6e-4, 5e-4,
                                                          2.5e-4]
    opts.cyrk_rtols = [1e-5, 1e-7, 1e-9] if opts.quick else [1e-5, 1e-6, 1e-7, 1e-8, 1e-9,
                                                               1e-10]
    opts.rk4_steps = [128, 512] if opts.quick else [256, 1024]
    out = Path(opts.out)
    out.mkdir(parents=True, exist_ok=True)

    import jax

    device = jax.devices()[0]
    print(f"bench_accuracy: {os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.1f}, "
          f"jax {jax.__version__} on {device.platform} ({device.device_kind}, "
          f"{jax.device_count()} device(s)); the peers run on the CPU", flush=True)
    check = check_peers_against_jaxhump()
    print(f"peer right-hand side vs jaxhump.vector_field (200 random states, 54 km/h): max "
          f"relative difference {check['rhs_max_rel_diff']:.1e}; eq. 14 state "
          f"{check['x0_max_diff']:.1e}")
    timer = CompileTimer()
    rows, info = [], {"check": check, "platform": device.platform,
                      "device_kind": device.device_kind, "device_count": jax.device_count()}

    def save():
        (out / "accuracy.json").write_text(json.dumps({"rows": rows, "info": info,
                                                       "quick": opts.quick,
                                                       "repeats": opts.repeats}, indent=1))
        plot(rows, out / "accuracy_pareto.png")

    protos = protocols(opts.quick)
    chosen = opts.protocols.split(",")
    if "seed" in chosen:
        info["seed"] = run_protocol("seed", protos["seed"], opts, timer, rows)
        save()
    if not opts.skip_cache:
        print("\n== compilation (seed protocol, jaxhump rtol 1e-8, subprocesses)", flush=True)
        cache = measure_cache(opts.quick, 1e-8)
        info["cache"] = cache
        c, w = cache["cold"], cache["warm"]
        print(f"  cold first call (empty cache, new process): {c['first_call_s']:.1f} s "
              f"(XLA compile {c['first_call_compile_s']:.1f} s; import {c['import_s']:.1f} s)")
        print(f"  warm first call (filled cache, new process): {w['first_call_s']:.1f} s "
              f"(XLA compile {w['first_call_compile_s']:.1f} s; import {w['import_s']:.1f} s)")
        print(f"  steady-state call (same process):            {w['steady_call_s']:.1f} s "
              f"-> warm first / steady = {w['first_call_s'] / w['steady_call_s']:.2f}, cold "
              f"first / steady = {c['first_call_s'] / w['steady_call_s']:.2f}; cache "
              f"{cache['cache_size_mb']:.1f} MB")
        save()
    if "settled" in chosen:
        info["settled"] = run_protocol("settled", protos["settled"], opts, timer, rows)
        save()
    print("\n== ratios at equal or better accuracy (x_b)")
    for line in summary(rows):
        print(line)
    print(f"\nwrote {out / 'accuracy.json'} and {out / 'accuracy_pareto.png'}")


if __name__ == "__main__":
    main()
