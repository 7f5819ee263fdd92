"""How the cost of `scan_speeds` grows: time and peak memory against the number of speeds and
against `t_end`.

- speeds: n = 1 ... 10^4 speeds spread over 45-70 km/h, `t_end` short (0.25 s from eq. 14,
  Poincare points from t = 0), the default chunk of 64 speeds;
- t_end: 16 speeds, `t_end` = 1 ... 8 s.

Each call is timed in its steady state: its program is compiled beforehand on one chunk of the
same static shapes (compile time reported apart). Peak memory is the rise of the process's
peak resident set (`VmHWM`, reset before each call through `/proc/self/clear_refs`) above the
resident set before the call: it includes the result arrays and should stay bounded by the
chunk's working set plus the Poincare points (`n_speed * n_point * 8 * 8` bytes).

Run: `python benchmarks/bench_growth.py` (`--quick`: up to 10^3 speeds and 4 s; `--dt DT`:
the fixed-step path on the corners, `SolverOptions(loop="scan", dt=DT)`). Writes
`benchmarks/out/growth.json` and `benchmarks/out/growth.png` (`growth_fixed.*` with `--dt`).
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent


def _status_kb(key: str) -> int:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith(key + ":"):
            return int(line.split()[1])
    raise KeyError(key)


def _reset_peak() -> bool:
    try:
        Path("/proc/self/clear_refs").write_text("5")
        return True
    except OSError:
        return False


CPU = {}


def measure(fn):
    """(wall seconds, peak memory rise in MiB, output) of one call; its CPU seconds (this
    process, all threads: the fairer measure on a shared machine) go to `CPU["last"]`."""
    base = _status_kb("VmRSS")
    resettable = _reset_peak()
    t, c = time.perf_counter(), time.process_time()
    out = fn()
    dt = time.perf_counter() - t
    CPU["last"] = time.process_time() - c
    peak = _status_kb("VmHWM") if resettable else float("nan")
    return dt, (peak - base) / 1024.0, out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--out", default=str(HERE / "out"))
    ap.add_argument("--dt", type=float, help="the fixed-step path with this step, s")
    opts = ap.parse_args()

    import jaxhump

    veh, road = jaxhump.Vehicle(), jaxhump.Street.seed()
    chunk = 64
    options = None if opts.dt is None else jaxhump.SolverOptions(loop="scan", dt=opts.dt)
    name = "growth" if opts.dt is None else "growth_fixed"
    path_name = "adaptive Dopri8" if opts.dt is None else f"fixed steps, dt {opts.dt:g} s"

    def scan(speeds, t_end):
        return jaxhump.scan_speeds(veh, road, speeds, t_end=t_end, x0="seed",
                                   samples_per_period=1, classify=False, progress=False,
                                   chunk_size=chunk, options=options)

    def spread(n):
        return np.linspace(45.0, 70.0, n) if n > 1 else np.array([70.0])

    t_short = 0.25
    ns = [1, 8, 64, 256, 1024] if opts.quick else [1, 8, 64, 256, 1024, 4096, 10000]
    t_ends = [1.0, 2.0, 4.0] if opts.quick else [1.0, 2.0, 4.0, 8.0]
    print(f"bench_growth: load average {os.getloadavg()[0]:.1f}; chunk {chunk}; {path_name}",
          flush=True)
    rows = []
    # Calibration: a call that allocates 200 MiB must read about 200 MiB.
    _, cal, _ = measure(lambda: float(np.ones(200 * 2**17).sum()))
    print(f"  memory probe: a 200 MiB array reads +{cal:.0f} MiB", flush=True)
    compiled = set()
    for n in ns:
        speeds = spread(n)
        key = ("n", min(n, chunk))
        compile_s = None
        if key not in compiled:  # one chunk of the same shapes: compile outside the timing
            t = time.perf_counter()
            scan(speeds[np.round(np.linspace(0, n - 1, min(n, chunk))).astype(int)], t_short)
            compile_s = time.perf_counter() - t
            compiled.add(key)
        dt, mem, ds = measure(lambda s=speeds: scan(s, t_short))
        pts_mb = ds.poincare.nbytes / 2**20
        rows.append({"axis": "n_speeds", "n_speeds": n, "t_end": t_short, "time_s": dt,
                     "cpu_s": CPU["last"],
                     "peak_mem_mib": mem, "poincare_mib": pts_mb, "compile_call_s": compile_s,
                     "rss_mib": _status_kb("VmRSS") / 1024.0})
        print(f"  n = {n:>6} speeds, t_end {t_short:g} s: {dt:8.2f} s, CPU {CPU['last']:7.2f} s "
              f"({CPU['last'] / n * 1e3:.2f} ms per speed), peak memory +{mem:.1f} MiB "
              f"(Poincare points {pts_mb:.2f} MiB)"
              + f", resident {_status_kb('VmRSS') / 1024:.0f} MiB"
              + (f"; first chunk with compilation {compile_s:.1f} s" if compile_s else ""),
              flush=True)
    speeds = spread(16)
    for t_end in t_ends:
        t = time.perf_counter()
        scan(speeds, t_end)  # compile (the number of periods is a static shape)
        first = time.perf_counter() - t
        dt, mem, ds = measure(lambda te=t_end: scan(speeds, te))
        rows.append({"axis": "t_end", "n_speeds": 16, "t_end": t_end, "time_s": dt,
                     "cpu_s": CPU["last"],
                     "peak_mem_mib": mem, "poincare_mib": ds.poincare.nbytes / 2**20,
                     "compile_call_s": first})
        print(f"  16 speeds, t_end {t_end:>5g} s: {dt:8.2f} s, CPU {CPU['last']:7.2f} s "
              f"({CPU['last'] / t_end:.2f} CPU s per simulated s), peak memory +{mem:.1f} MiB; "
              f"first call (compiles) {first:.1f} s", flush=True)

    out = Path(opts.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / f"{name}.json").write_text(json.dumps({"rows": rows, "quick": opts.quick,
                                                   "path": path_name}, indent=1))
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    a = [r for r in rows if r["axis"] == "n_speeds"]
    b = [r for r in rows if r["axis"] == "t_end"]
    ax = axes[0]
    ax.loglog([r["n_speeds"] for r in a], [r["cpu_s"] for r in a], "o-", label="CPU time [s]")
    ax.loglog([r["n_speeds"] for r in a], [max(r["peak_mem_mib"], 1e-2) for r in a], "s--",
              label="peak memory rise [MiB]")
    ax.set_xlabel(f"number of speeds (t_end = {t_short:g} s)")
    ax.legend()
    ax.grid(True, which="both", alpha=0.3)
    ax = axes[1]
    ax.plot([r["t_end"] for r in b], [r["cpu_s"] for r in b], "o-", label="CPU time [s]")
    ax.plot([r["t_end"] for r in b], [r["peak_mem_mib"] for r in b], "s--",
            label="peak memory rise [MiB]")
    ax.set_xlabel("t_end [s] (16 speeds)")
    ax.legend()
    ax.grid(True, alpha=0.3)
    fig.suptitle(f"scan_speeds: cost growth (steady state, chunk 64, {path_name})")
    fig.tight_layout()
    fig.savefig(out / f"{name}.png", dpi=120)
    print(f"wrote {out / (name + '.json')} and {out / (name + '.png')}")


if __name__ == "__main__":
    main()
