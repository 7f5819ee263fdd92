"""Cost of the design objective's gradient and of a whole search, beside their baselines.

Prints, in one run on the demo's problem (seed vehicle, 6 legal + 3 above-limit speeds,
2 start phases, 1.5 s windows at dt = 1 ms):
- one objective evaluation (baseline) and one reverse-mode gradient, and their ratio
  (target: at most 4x);
- central finite differences over the design variables (2 n_vars evaluations) as the
  gradient's other baseline;
- peak memory of the compiled gradient and of the evaluation (XLA's memory analysis);
- a whole search (3 starts x 10 Adam steps) beside the same number of plain evaluations.

Run: `.venv/bin/python benchmarks/bench_optimize.py`
"""

from __future__ import annotations

import time

import jax
import jax.numpy as jnp
import numpy as np

import jaxhump
import optimize


def _best_of(fn, repeat=5):
    fn()  # compile and warm up
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        jax.block_until_ready(fn())
        times.append(time.perf_counter() - t)
    return min(times)


def _peak_mb(jitted, *args):
    mem = jitted.lower(*args).compile().memory_analysis()
    if mem is None:
        return float("nan")
    return (mem.temp_size_in_bytes + mem.argument_size_in_bytes + mem.output_size_in_bytes) / 2**20


def main():
    problem = optimize.DesignProblem(
        initial={"width": 2.5, "duty": 0.25}, road=jaxhump.HumpRoad(h=0.03, A=0.0),
        above_weight=1.0, n_speeds=6, n_above=3, n_phases=2,
    )
    obj = optimize.Objective(problem)
    x = jnp.asarray([2.5, 0.25])
    value = jax.jit(lambda x: obj.value(x)[0])
    grad = jax.jit(lambda x: obj.value_and_grad_x(x)[1])

    def central_fd():
        h = 1e-5
        out = []
        for i in range(x.shape[0]):
            e = jnp.zeros_like(x).at[i].set(h)
            out.append((value(x + e) - value(x - e)) / (2 * h))
        return jnp.stack(out)

    t_eval = _best_of(lambda: value(x))
    t_grad = _best_of(lambda: grad(x))
    t_fd = _best_of(central_fd)
    g, g_fd = np.asarray(grad(x)), np.asarray(central_fd())
    n_samples = len(problem.vehicles) * (problem.n_speeds + problem.n_above) * problem.n_phases
    print(f"problem: {n_samples} solves of {problem.window[1]:g} s at dt = {problem.dt:g} s")
    print(f"objective evaluation        {1e3 * t_eval:8.1f} ms   (baseline)")
    print(f"reverse-mode gradient       {1e3 * t_grad:8.1f} ms   = {t_grad / t_eval:.2f}x one "
          f"evaluation (target <= 4x)")
    print(f"central differences (2x{x.shape[0]})  {1e3 * t_fd:8.1f} ms   = "
          f"{t_fd / t_eval:.2f}x one evaluation")
    print(f"gradient vs central differences: max relative difference "
          f"{np.max(np.abs(g - g_fd) / np.abs(g_fd)):.1e}")
    print(f"peak memory (XLA memory analysis): evaluation {_peak_mb(value, x):.1f} MiB, "
          f"gradient {_peak_mb(grad, x):.1f} MiB")

    starts, steps = 3, 10
    optimize.search(problem, starts=starts, steps=1, objective=obj, progress=False)  # compile
    t = time.perf_counter()
    optimize.search(problem, starts=starts, steps=steps, objective=obj, progress=False)
    t_search = time.perf_counter() - t
    xs = jnp.tile(x, (starts, 1))
    many = jax.jit(jax.vmap(lambda x: obj.value(x)[0]))
    t_many = _best_of(lambda: many(xs), repeat=2) * (steps + 1)
    print(f"search {starts} starts x {steps} steps  {t_search:8.2f} s    beside "
          f"{steps + 1} batched evaluations of {starts} designs {t_many:.2f} s "
          f"(= {t_search / t_many:.2f}x)")


if __name__ == "__main__":
    main()
