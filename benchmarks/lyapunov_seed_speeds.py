"""Lyapunov exponents and motion classes of the seed model at the paper's three speeds.

The seed (section 4.1) calls the motion periodic at 47.6 km/h, quasi-periodic at 54.0 and
chaotic at 64.0 km/h, from 20 s runs started at eq. 14. Here each speed is run from the
static equilibrium and from eq. 14 for a long transient (default 400 s), then:

- the Poincare points (states at multiples of the hump period T) over the next
  `--t-average` seconds are classified (`jaxhump.classify_motion`),
- the first `--k` Lyapunov exponents are averaged over the same window (Benettin, after
  `--t-align` seconds in which the tangent vectors turn into the leading directions),
- and, for comparison, the seed's own protocol (20 s from eq. 14, all points) is classified
  from the Poincare points alone.

Usage:
    python benchmarks/lyapunov_seed_speeds.py [--t-transient 400] [--t-average 100]
        [--k 2] [--renorm 0.5] [--rear-wheel lag|seed]

It prints one line per speed and initial condition, and a table at the end.
"""

from __future__ import annotations

import argparse
import time

import jax.numpy as jnp
import numpy as np

import jaxhump

SPEEDS_KMH = (47.6, 54.0, 64.0)
CLAIMS = {47.6: "periodic", 54.0: "quasi-periodic", 64.0: "chaotic"}


def strobe(vehicle, road, speed_kmh, x0, t_start, t_stop):
    """Poincare points (states at multiples of T) over [t_start, t_stop], times, period."""
    period = float(road.hump_period(speed_kmh * jaxhump.KMH_TO_MS))
    times = jaxhump.poincare_times(period, t_start, t_stop, origin=float(road.t_on))
    res = jaxhump.simulate(vehicle, road, speed_kmh, float(times[-1]), ts=times, x0=x0)
    return np.asarray(res.ys), times, period


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--t-transient", type=float, default=400.0, help="transient, s (400)")
    ap.add_argument("--t-average", type=float, default=100.0, help="analysed window, s (100)")
    ap.add_argument("--t-align", type=float, default=10.0,
                    help="tangent alignment before averaging, s (10)")
    ap.add_argument("--k", type=int, default=2, help="number of exponents (2)")
    ap.add_argument("--renorm", type=float, default=0.5, help="renormalisation interval, s")
    ap.add_argument("--rear-wheel", choices=["lag", "seed"], default="lag")
    ap.add_argument("--speeds", type=float, nargs="+", default=list(SPEEDS_KMH))
    opts = ap.parse_args()

    vehicle = jaxhump.Vehicle()
    road = jaxhump.Street.seed(rear_wheel=opts.rear_wheel)
    t_tr, t_av, t_al = opts.t_transient, opts.t_average, opts.t_align
    print(f"seed vehicle and road (rear wheel: {opts.rear_wheel}); transient {t_tr:g} s, "
          f"window {t_av:g} s, {opts.k} exponents, renormalised every {opts.renorm:g} s")
    rows = []
    for v in opts.speeds:
        # The seed's protocol: 20 s from eq. 14, every Poincare point.
        pts20, _, period = strobe(vehicle, road, v, "seed", 0.0, 20.0)
        seed_class = jaxhump.classify_motion(pts20)
        for x0 in ("equilibrium", "seed"):
            t = time.perf_counter()
            # The transient without tangents (a third of the cost), then the window.
            ys, times, _ = strobe(vehicle, road, v, x0, t_tr - t_al, t_tr + t_av)
            y_align = jnp.asarray(ys[0])
            pts = ys[times >= t_tr - 1e-9 * period]
            args = jaxhump.ModelArgs(vehicle, road, jnp.asarray(v * jaxhump.KMH_TO_MS))
            lyap = jaxhump.lyapunov_spectrum(
                jaxhump.vector_field, y_align, args, t0=float(times[0]),
                t_end=float(times[0]) + t_al + t_av, t_transient=t_al, k=opts.k,
                renorm_interval=opts.renorm, jump_times=jaxhump.KinkTimes(max_humps=64),
            )
            # The running estimate's range over the second half bounds its error; the
            # batch-means stderr overstates it for the lightly damped body modes.
            lam, err = np.asarray(lyap.exponents), np.asarray(lyap.spread)
            # Default repeat tolerance: 1e-3 of each state's r.m.s. about the equilibrium
            # over the last quarter (the body's own oscillation at the hump frequency is
            # so small that 1e-3 of it lies under the solver's noise at rtol = 1e-8).
            c = jaxhump.classify_motion(pts, lyapunov=lam, lyapunov_error=err)
            c_geo = jaxhump.classify_motion(pts)
            half = lyap.running.shape[0] // 2
            rows.append((v, x0, c, c_geo, lam, err, np.asarray(lyap.running[half]), seed_class))
            print(f"{v:5.1f} km/h from {x0:11s}: {c.label:14s} period {c.period}  "
                  f"lambda = {np.array2string(lam, precision=4)} 1/s "
                  f"(spread {np.array2string(err, precision=4)}, stderr "
                  f"{np.array2string(np.asarray(lyap.stderr), precision=4)}; at half time "
                  f"{np.array2string(np.asarray(lyap.running[half]), precision=4)})  "
                  f"Poincare alone: {c_geo.label}; drift {c.drift:.3g}, repeat residual "
                  f"{c.periodicity_residual:.3g}, occupancy {c.spectral_occupancy:.3g}, "
                  f"approach period {c.approach_period}, shrink rate x f "
                  f"{c.shrink_rate / period:.3g} 1/s, settles {c.settling_periods * period:.3g} s "
                  f"after the window; {len(pts)} points; {time.perf_counter() - t:.0f} s")
            print(f"      seed protocol: {seed_class.reason}")
    print()
    print("| speed km/h | seed's claim | seed protocol (20 s from eq. 14) | x0 | "
          f"class after {t_tr:g} s | period | lambda_1 1/s | spread | lambda_2 1/s |")
    print("|---|---|---|---|---|---|---|---|---|")
    for v, x0, c, _, lam, err, _, sc in rows:
        l2 = f"{lam[1]:.4f}" if lam.shape[0] > 1 else ""
        print(f"| {v:g} | {CLAIMS.get(v, '')} | {sc.label} | {x0} | {c.label} | {c.period} | "
              f"{lam[0]:.4f} | {err[0]:.4f} | {l2} |")


if __name__ == "__main__":
    main()
