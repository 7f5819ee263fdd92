"""Cost of the design objective's gradient and of a whole search, beside their baselines.

Prints, in one run on the demo's problem (seed vehicle, 6 legal + 3 above-limit speeds,
2 start phases, 1.5 s records with the metric over 0.5-1.5 s, RK4 at dt = 1 ms):
- one objective evaluation (baseline) and one gradient, forward mode (the default) and
  reverse mode (diffrax's checkpointed adjoint), and their ratios (target: at most 4x);
- central finite differences over the design variables (2 n_vars evaluations) as the
  gradient's other baseline;
- peak memory of the compiled gradient and of the evaluation (XLA's memory analysis);
- a whole search (3 starts x 10 Adam steps) beside the same number of batched gradients
  (the search's own overhead) and of batched plain evaluations;
- before and after (`--before REV`, default 4f9161f: the objective on diffrax's loop), in
  fresh processes: one search step (4 starts, the search's own vmapped Adam step, steady
  state) of `jaxhump optimize --v-min 20 --v-limit 30 --width-bounds 0.7 3.0
  --duty-bounds 0.2 0.8`, and the largest difference of the steps' gradients.

On a shared machine the timings move with the load; the functions compared are timed
interleaved, best of several runs, so the ratios are fair even when the totals are not.

Run: `.venv/bin/python benchmarks/bench_optimize.py` (`--before none`: no comparison)
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import jax
import jax.numpy as jnp
import numpy as np
from _trees import ROOT, checkout, head, run_worker

import jaxhump
from jaxhump import design as optimize

_STEP_WORKER = r'''
import json, sys, time
import jax, jax.numpy as jnp, numpy as np, optax
import jaxhump, optimize
try:  # the one search of every design problem
    from jaxhump.design.multistart import start_points, step_function

    def make_step(obj, opt):
        step = step_function(obj, opt)
        return lambda u, s: step(u, s, jnp.zeros((u.shape[0], obj.n_constraints)),
                                 jnp.full(u.shape[0], 10.0))
except ImportError:  # a checkout from before it
    from optimize._search import _step_fn as make_step, start_points
repeat = int(sys.argv[1])
problem = optimize.DesignProblem(v_min=20.0, v_limit=30.0, width_bounds=(0.7, 3.0),
                                 duty_bounds=(0.2, 0.8),
                                 road=jaxhump.Street.seed(h=0.03, A=0.0))
obj = optimize.Objective(problem)
u = jnp.asarray(np.stack([np.asarray(obj.to_u(x)) for x in start_points(problem, 4)]))
opt = optax.adam(0.15)
state = jax.vmap(opt.init)(u)
step = make_step(obj, opt)
t = time.perf_counter()
out = jax.block_until_ready(step(u, state))
first = time.perf_counter() - t
w, c = [], []
for _ in range(repeat):
    t, p = time.perf_counter(), time.process_time()
    out = jax.block_until_ready(step(u, state))
    w.append(time.perf_counter() - t); c.append(time.process_time() - p)
print("RESULT " + json.dumps({"file": jaxhump.__file__, "first_s": first, "step_s": min(w),
                             "step_cpu_s": min(c),
                             "grad": np.asarray(out[2]["grad_x"]).ravel().tolist()}))
'''


def _before_after(rev: str, repeat: int = 3) -> None:
    """One search step of the issue's seed-layout problem on `rev` and now."""
    with checkout(rev) as before:
        b = run_worker(before, _STEP_WORKER, repeat)
        a = run_worker(ROOT, _STEP_WORKER, repeat)
    gb, ga = np.asarray(b["grad"]), np.asarray(a["grad"])
    print(f"search step of jaxhump optimize --v-min 20 --v-limit 30 --width-bounds 0.7 3.0 "
          f"--duty-bounds 0.2 0.8 (4 starts), before ({rev}) and after ({head()}):")
    print(f"  wall {b['step_s']:.3f} -> {a['step_s']:.3f} s ({a['step_s'] / b['step_s']:.2f}x)"
          f"   CPU {b['step_cpu_s']:.3f} -> {a['step_cpu_s']:.3f} s "
          f"({a['step_cpu_s'] / b['step_cpu_s']:.2f}x)   first call (compilation) "
          f"{b['first_s']:.1f} -> {a['first_s']:.1f} s")
    print(f"  the steps' gradients: largest relative difference "
          f"{float(np.max(np.abs(ga - gb) / np.abs(gb))):.1e}")


def _best_of(fns, repeat=7):
    """Best wall time of each function, measured interleaved so that load from other
    processes on the machine hits all of them alike."""
    for fn in fns:
        jax.block_until_ready(fn())  # compile and warm up
    times = [[] for _ in fns]
    for _ in range(repeat):
        for fn, ts in zip(fns, times):
            t = time.perf_counter()
            jax.block_until_ready(fn())
            ts.append(time.perf_counter() - t)
    return [min(ts) for ts in times]


def _peak_mb(jitted, *args):
    mem = jitted.lower(*args).compile().memory_analysis()
    if mem is None:
        return float("nan")
    return (mem.temp_size_in_bytes + mem.argument_size_in_bytes + mem.output_size_in_bytes) / 2**20


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--before", default="4f9161f",
                        help="revision to compare with ('none': no comparison)")
    args = parser.parse_args(argv)
    if args.before != "none":
        _before_after(args.before)
    problem = optimize.DesignProblem(
        initial={"width": 2.5, "duty": 0.25}, road=jaxhump.Street.seed(h=0.03, A=0.0),
        above_weight=1.0, n_speeds=6, n_above=3, n_phases=2,
    )
    obj = optimize.Objective(problem)
    obj_rev = optimize.Objective(dataclasses.replace(problem, gradient="reverse"))
    x = jnp.asarray([2.5, 0.25])
    value = jax.jit(lambda x: obj.value(x)[0])
    grad = jax.jit(lambda x: obj.value_and_grad_x(x)[1])
    grad_rev = jax.jit(lambda x: obj_rev.value_and_grad_x(x)[1])

    def central_fd():
        h = 1e-5
        out = []
        for i in range(x.shape[0]):
            e = jnp.zeros_like(x).at[i].set(h)
            out.append((value(x + e) - value(x - e)) / (2 * h))
        return jnp.stack(out)

    t_eval, t_grad, t_rev, t_fd = _best_of(
        [lambda: value(x), lambda: grad(x), lambda: grad_rev(x), central_fd])
    g, g_fd = np.asarray(grad(x)), np.asarray(central_fd())
    g_rev = np.asarray(grad_rev(x))
    n_samples = len(problem.vehicles) * (problem.n_speeds + problem.n_above) * problem.n_phases
    print(f"problem: {n_samples} solves of {problem.window[1]:g} s at dt = {problem.dt:g} s")
    print(f"objective evaluation        {1e3 * t_eval:8.1f} ms   (baseline)")
    print(f"gradient, forward mode      {1e3 * t_grad:8.1f} ms   = {t_grad / t_eval:.2f}x one "
          f"evaluation (target <= 4x; the default)")
    print(f"gradient, reverse mode      {1e3 * t_rev:8.1f} ms   = {t_rev / t_eval:.2f}x one "
          f"evaluation (JAX's reverse mode through the scan of steps)")
    print(f"central differences (2x{x.shape[0]})  {1e3 * t_fd:8.1f} ms   = "
          f"{t_fd / t_eval:.2f}x one evaluation")
    print(f"gradient vs central differences: max relative difference "
          f"{np.max(np.abs(g - g_fd) / np.abs(g_fd)):.1e} (forward), "
          f"{np.max(np.abs(g_rev - g_fd) / np.abs(g_fd)):.1e} (reverse)")
    print(f"peak memory (XLA memory analysis): evaluation {_peak_mb(value, x):.1f} MiB, "
          f"forward gradient {_peak_mb(grad, x):.1f} MiB, reverse gradient "
          f"{_peak_mb(grad_rev, x):.1f} MiB")

    starts, steps = 3, 10
    optimize.search(problem, starts=starts, steps=1, objective=obj, progress=False)  # compile
    t = time.perf_counter()
    optimize.search(problem, starts=starts, steps=steps, objective=obj, progress=False)
    t_search = time.perf_counter() - t
    xs = jnp.tile(x, (starts, 1))
    many = jax.jit(jax.vmap(lambda x: obj.value(x)[0]))
    many_grad = jax.jit(jax.vmap(lambda x: obj.value_and_grad_x(x)[1]))
    t_many, t_many_grad = _best_of([lambda: many(xs), lambda: many_grad(xs)], repeat=2)
    n = steps + 1
    print(f"search {starts} starts x {steps} steps  {t_search:8.2f} s    beside {n} batched "
          f"gradients of {starts} designs {n * t_many_grad:.2f} s and {n} batched evaluations "
          f"{n * t_many:.2f} s")


if __name__ == "__main__":
    main()
