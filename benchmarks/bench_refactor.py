"""The scan, the comfort scan and the design gradient before and after a refactor.

A refactor (the one-path one: one `SolverOptions` and one solve, one result type, one
chunked map, one metric registry; the one-road one: the seed's road a `Street`) must change
no number and cost no time. This script measures both, in one run: it checks out the code
as it was before (`--before`, default `f1b1425`, the last commit with the five solve paths)
into a temporary git worktree, and runs each workload in fresh processes, alternating old
and new code (`PYTHONPATH` picks the tree), so that load from the rest of the machine hits
both alike.

Workloads, all on the seed vehicle and road:
- `scan`: `scan_speeds` at 32 speeds 45-70 km/h, 20 s from the equilibrium, Poincare
  points for t >= 10 s, Dopri8 at rtol 1e-8 (the defaults);
- `comfort`: `comfort_vs_speed` over a zone of 5 humps, all ten metrics over the passage,
  16 speeds 20-60 km/h;
- `design`: one objective evaluation and one forward-mode gradient of the seed layout
  problem (`optimize.DesignProblem`, 6 legal + 3 above-limit speeds, 2 phases).

Each process compiles and warms up, then reports the best of `--repeat` steady-state
calls, in wall time and in the process's CPU time (all threads; much less sensitive to
other processes' load than wall time). The table gives, per workload, the median over
`--rounds` processes of each tree, their ratios (after / before; below 1 is faster), the
first call (compilation included, no persistent cache), and the largest difference between
the two trees' results (which must be at round-off level).

Run: `.venv/bin/python benchmarks/bench_refactor.py [--rounds 3] [--before REF]`
"""

from __future__ import annotations

import argparse
import os

import numpy as np
from _trees import ROOT, checkout, head, run_worker

_WORKER = r'''
import json, sys, time
import numpy as np
import jax
import jaxhump
which, repeat = sys.argv[1], int(sys.argv[2])

def best(fn):
    t0 = time.perf_counter(); out = fn(); first = time.perf_counter() - t0
    ts, cs = [], []
    for _ in range(repeat):
        t, c = time.perf_counter(), time.process_time()
        out = fn()
        ts.append(time.perf_counter() - t); cs.append(time.process_time() - c)
    best.cpu = min(cs)
    return first, min(ts), out

# `HumpRoad`: the seed road's name in every revision (a class before the seed's road was a
# Street, its named constructor since).
veh, road = jaxhump.Vehicle(), jaxhump.HumpRoad()
if which == "scan":
    speeds = np.linspace(45.0, 70.0, 32)
    def fn():
        ds = jaxhump.scan_speeds(veh, road, speeds, t_end=20.0, t_transient=10.0,
                                 classify=False, progress=False)
        return np.concatenate([np.nan_to_num(ds["poincare"].values).ravel(),
                               ds["rms_body_acc"].values])
elif which == "comfort":
    speeds = np.linspace(20.0, 60.0, 16)
    import inspect
    metric = ("wk_rms" if "wk_rms" in str(inspect.signature(jaxhump.comfort_vs_speed))
              else "weighted_rms")
    def fn():
        ds = jaxhump.comfort_vs_speed(veh, road, speeds, metric=metric, n_humps=5,
                                      progress=False)
        # Both trees list the same ten metrics in the same order (names changed).
        return np.concatenate([np.asarray(ds[v].values, float).ravel()
                               for v in ds.data_vars])
elif which == "design":
    import jax.numpy as jnp
    from jaxhump import design as optimize
    problem = optimize.DesignProblem(
        initial={"width": 2.5, "duty": 0.25}, road=jaxhump.HumpRoad(h=0.03, A=0.0),
        above_weight=1.0, n_speeds=6, n_above=3, n_phases=2)
    obj = optimize.Objective(problem)
    x = jnp.asarray([2.5, 0.25])
    value = jax.jit(lambda x: obj.value(x)[0])
    grad = jax.jit(lambda x: obj.value_and_grad_x(x)[1])
    def fn():
        v = jax.block_until_ready(value(x))
        return np.asarray(v).ravel()
    first_g, t_g, g = best(lambda: np.asarray(jax.block_until_ready(grad(x))).ravel())
    c_g = best.cpu
first, t, out = best(fn)
res = {"file": jaxhump.__file__, "first_s": first, "steady_s": t, "cpu_s": best.cpu,
       "out": out.tolist()}
if which == "design":
    res["grad_steady_s"], res["grad_cpu_s"] = t_g, c_g
    res["out"] = out.tolist() + g.tolist()
print("RESULT " + json.dumps(res))
'''


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--before", default="f1b1425", help="git revision before the refactor")
    ap.add_argument("--rounds", type=int, default=3, help="processes per tree and workload")
    ap.add_argument("--repeat", type=int, default=3, help="steady-state calls per process")
    ap.add_argument("--workloads", nargs="+", default=["scan", "comfort", "design"])
    args = ap.parse_args(argv)
    with checkout(args.before) as before:
        rev = head()
        print(f"before: {args.before}   after: {rev} (working tree)   "
              f"load average at start: {os.getloadavg()[0]:.1f}")
        print(f"{'workload':10s} {'wall before/after s':>20s} {'ratio':>6s} "
              f"{'CPU before/after s':>19s} {'ratio':>6s} {'first call b/a s':>17s} "
              f"{'max |diff|':>10s}")
        for which in args.workloads:
            runs = {"before": [], "after": []}
            for _ in range(args.rounds):
                runs["before"].append(run_worker(before, _WORKER, which, args.repeat))
                runs["after"].append(run_worker(ROOT, _WORKER, which, args.repeat))

            def med(key, runs=runs):
                return {k: float(np.median([r[key] for r in v])) for k, v in runs.items()}

            a = np.asarray(runs["before"][0]["out"])
            b = np.asarray(runs["after"][0]["out"])
            diff = float(np.max(np.abs(a - b))) if a.shape == b.shape else float("nan")
            rows = [(which, "steady_s", "cpu_s", "first_s")]
            if which == "design":
                rows.append(("  gradient", "grad_steady_s", "grad_cpu_s", None))
            for label, wall, cpu, first in rows:
                w, c = med(wall), med(cpu)
                f = f"{med(first)['before']:8.1f}/{med(first)['after']:<8.1f}" if first else ""
                print(f"{label:10s} {w['before']:9.3f}/{w['after']:<10.3f} "
                      f"{w['after'] / w['before']:6.2f} {c['before']:9.3f}/{c['after']:<9.3f} "
                      f"{c['after'] / c['before']:6.2f} {f:>17s} "
                      f"{diff if first else float('nan'):10.1e}")
        print(f"load average at end: {os.getloadavg()[0]:.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
