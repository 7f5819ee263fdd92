"""Cost of the street design's objective, its gradient and a whole search, side by side.

The `make run` problem (30 km/h street, round-top humps, height, length and spacing moved;
small car and mid-size car with comfort and deterrent requirements, a van with a pass
requirement: 9 crossings of 3.8 s records, RK4 at 2 ms). Prints, in one run:

- one evaluation of the objective and every constraint (the baseline);
- the gradient of the search's augmented Lagrangian (what each Adam step needs), forward
  mode (the default: one tangent per shape variable, 2 here) and reverse mode (JAX's
  through the scan of steps), and the full Jacobian of objective and constraints in
  forward mode; ratios to the evaluation (target: at most 3x);
- central finite differences over the 3 design variables (6 evaluations);
- a whole search (40 Adam steps, compilation included, in a new objective) and, apart, the
  exact verification of one design on the dense grid;
- before and after (`--before REV`, default 4f9161f: the objective on diffrax's loop, one
  vmapped solve per vehicle, a tangent per design variable): the same evaluation and
  gradient, and the steady cost of one search step, each tree in fresh processes
  (`_trees.py`), with the largest difference of their objective and gradient.

Timings are the best of several interleaved runs (wall) and the process's CPU time for the
same calls: on a machine shared with other jobs the wall times move with the load, the
ratios much less.

Run: `.venv/bin/python benchmarks/bench_design.py` (`--quick`: fewer repeats, 4 steps;
`--before none` skips the comparison).
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
from _trees import ROOT, checkout, head, run_worker

from jaxhump import design as optimize

_WORKER = r'''
import json, sys, time
import jax, jax.numpy as jnp, numpy as np
import jaxhump, optimize
repeat, s1 = (int(a) for a in sys.argv[1:3])
problem = optimize.StreetProblem("round-top", 30.0)
obj = optimize.StreetObjective(problem)
x = jnp.asarray(problem.vector(problem.initial))
lam, rho = jnp.ones(len(problem.fleet) + 1), 10.0
def lagr(x):
    f, c, _, _, _ = obj.value(x)
    return f + jnp.sum(jnp.maximum(0.0, lam + rho * c) ** 2 - lam**2) / (2 * rho), 0.0
ev = jax.jit(lambda x: obj.value(x)[0])
gr = jax.jit(lambda x: obj.scalar_value_and_grad(lagr, x))
def best(fn):
    jax.block_until_ready(fn())
    w, c = [], []
    for _ in range(repeat):
        t, p = time.perf_counter(), time.process_time()
        jax.block_until_ready(fn())
        w.append(time.perf_counter() - t); c.append(time.process_time() - p)
    return min(w), min(c)
(ew, ec), (gw, gc) = best(lambda: ev(x)), best(lambda: gr(x))
(L, _), g = gr(x)
def search(steps):
    t, p = time.perf_counter(), time.process_time()
    optimize.street_search(problem, steps=steps, inner=4, progress=False)
    return time.perf_counter() - t, time.process_time() - p
# The first search compiles and fills the persistent cache; the second loads the same
# programs from it, so its time is the steps' (plus loading, an upper bound).
(w0, _), (w1, c1) = search(s1), search(s1)
print("RESULT " + json.dumps({
    "file": jaxhump.__file__, "eval_s": ew, "eval_cpu_s": ec, "grad_s": gw, "grad_cpu_s": gc,
    "step_s": w1 / (s1 + 1), "step_cpu_s": c1 / (s1 + 1),
    "search_s": w0, "objective": float(ev(x)), "gradient": np.asarray(g).tolist()}))
'''


def _before_after(rev: str, repeat: int, steps: int) -> None:
    """The evaluation, the Lagrangian gradient and one search step on `rev` and now."""
    with checkout(rev) as before, tempfile.TemporaryDirectory() as cache:
        runs = {"before": run_worker(before, _WORKER, repeat, steps,
                                     cache_dir=Path(cache) / "before"),
                "after": run_worker(ROOT, _WORKER, repeat, steps,
                                    cache_dir=Path(cache) / "after")}
    b, a = runs["before"], runs["after"]
    print(f"before ({rev}) and after ({head()}, working tree), fresh processes; "
          f"search step = a search of {steps} steps / {steps + 1} evaluations, after a first "
          f"one filled the compilation cache")
    for label, key in [("evaluation", "eval"), ("Lagrangian gradient", "grad"),
                       ("search step", "step")]:
        print(f"{label:20s} wall {b[key + '_s'] * 1e3:8.1f} -> {a[key + '_s'] * 1e3:8.1f} ms "
              f"({a[key + '_s'] / b[key + '_s']:4.2f}x)   CPU {b[key + '_cpu_s'] * 1e3:8.1f} -> "
              f"{a[key + '_cpu_s'] * 1e3:8.1f} ms ({a[key + '_cpu_s'] / b[key + '_cpu_s']:4.2f}x)")
    print(f"first search of {steps} steps (compilation included): {b['search_s']:.1f} -> "
          f"{a['search_s']:.1f} s wall")
    gb, ga = np.asarray(b["gradient"]), np.asarray(a["gradient"])
    print(f"objective: relative difference {abs(a['objective'] / b['objective'] - 1):.1e}; "
          f"Lagrangian gradient: largest relative difference "
          f"{float(np.max(np.abs(ga - gb) / np.abs(gb))):.1e}")


def _best_of(fns, repeat):
    for fn in fns:
        jax.block_until_ready(fn())  # compile and warm up
    wall = [[] for _ in fns]
    cpu = [[] for _ in fns]
    for _ in range(repeat):
        for fn, w, c in zip(fns, wall, cpu):
            t, p = time.perf_counter(), time.process_time()
            jax.block_until_ready(fn())
            w.append(time.perf_counter() - t)
            c.append(time.process_time() - p)
    return [min(w) for w in wall], [min(c) for c in cpu]


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--before", default="4f9161f",
                        help="revision to compare with ('none': no comparison)")
    args = parser.parse_args(argv)
    repeat, steps = (2, 4) if args.quick else (5, 40)

    problem = optimize.StreetProblem("round-top", 30.0)
    if args.before != "none":
        _before_after(args.before, repeat, 8 if args.quick else 40)
    fwd = optimize.StreetObjective(problem)
    rev = optimize.StreetObjective(problem, gradient="reverse")
    x = jnp.asarray(problem.vector(problem.initial))
    lam = jnp.ones(len(problem.fleet) + 1)
    rho = 10.0

    def lagrangian(obj):
        def fn(x):
            f, c, _, _, _ = obj.value(x)
            return f + jnp.sum(jnp.maximum(0.0, lam + rho * c) ** 2 - lam**2) / (2 * rho), 0.0

        return jax.jit(lambda x: obj.scalar_value_and_grad(fn, x))

    ev = jax.jit(lambda x: fwd.value(x)[:2])
    g_fwd, g_rev = lagrangian(fwd), lagrangian(rev)
    jac = jax.jit(fwd.value_and_jacobian)
    n = x.shape[0]
    basis = np.eye(n) * np.array([1e-6, 1e-5, 1e-4])

    def central():
        return [ev(x + e)[0] - ev(x - e)[0] for e in basis]

    names = ["evaluation", "Lagrangian gradient, forward", "Lagrangian gradient, reverse",
             "Jacobian f and c, forward", "central differences (6 evaluations)"]
    fns = [lambda: ev(x), lambda: g_fwd(x), lambda: g_rev(x), lambda: jac(x), central]
    t_compile = time.perf_counter()
    wall, cpu = _best_of(fns, repeat)
    print(f"compile + first calls: {time.perf_counter() - t_compile:.1f} s wall")
    for name, w, c in zip(names, wall, cpu):
        print(f"{name:38s} {w * 1e3:9.1f} ms wall ({w / wall[0]:5.2f}x)   "
              f"{c * 1e3:9.1f} ms CPU ({c / cpu[0]:5.2f}x)")
    (_, _), gf = g_fwd(x)
    (_, _), gr = g_rev(x)
    print(f"forward vs reverse gradient: max relative difference "
          f"{float(jnp.max(jnp.abs(gf - gr) / jnp.abs(gr))):.1e}")

    t, p = time.perf_counter(), time.process_time()
    res = optimize.street_search(problem, steps=steps, inner=8, progress=False)
    print(f"whole search, {steps} steps (new objective, compilation included): "
          f"{time.perf_counter() - t:.1f} s wall, {time.process_time() - p:.1f} s CPU; "
          f"worst constraint at the chosen step "
          f"{float(res.path['constraints'][res.best_step].max()):+.4f}")
    t, p = time.perf_counter(), time.process_time()
    optimize.verify_street(problem, res.best_x, progress=False)
    print(f"exact verification of one design, {optimize.verification_speeds(problem).size} "
          f"speeds x {len(problem.vehicle_names)} vehicles (compilation included): "
          f"{time.perf_counter() - t:.1f} s wall, {time.process_time() - p:.1f} s CPU")


if __name__ == "__main__":
    main()
