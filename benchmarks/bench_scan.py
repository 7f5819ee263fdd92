"""Time the seed's speed scan (Figs. 3-4) with jaxhump and with the baselines a user would write.

Protocol (seed section 4.1): 126 speeds, 45-70 km/h every 0.2 km/h, 20 s from the seed's
initial condition (eq. 14), Poincare points of x_b and theta at every multiple of the hump
period. Methods, all in this process:

- jaxhump `scan_speeds` (Dopri8, adaptive, told the trapezoid's corners), compile time apart;
- a numba-compiled fixed-step RK4 loop over the speeds, with `dt = T / N` so that it lands on
  the Poincare times, for several `N`;
- SciPy `solve_ivp` (RK45) on a few speeds, its time extrapolated to 126.

Accuracy: every method's Poincare points (x_b in m, theta in rad) on a subset of the speeds are
compared with a tight reference (jaxhump Dopri8 at rtol 1e-12, cross-checked with SciPy DOP853
at one speed), and the max error is printed next to the time. The RK4 step count that matches
jaxhump's error is found from RK4's measured convergence (its order on this discontinuous
forcing is printed) and its time extrapolated from the measured cost per step.

Run: `python benchmarks/bench_scan.py` (`--quick` for a smoke run). The equal-accuracy
comparison with compiled adaptive peers (CyRK) and an independent reference is
`benchmarks/bench_accuracy.py`; the speed claims in docs/performance.md quote that one.
"""

from __future__ import annotations

import argparse
import math
import os
import time

import numpy as np

import jaxhump
from jaxhump.core.validation import KMH_TO_MS

try:
    import numba
except ImportError as err:  # benchmark-only dependency (pyproject extra "bench")
    raise SystemExit("bench_scan.py needs numba: pip install 'jaxhump[bench]'") from err


def _rhs_factory(vehicle, road):
    """A numba right-hand side identical to jaxhump.vector_field (exact model, lag rear)."""
    seed = road.seed_layout()
    if seed is None or seed["rear_wheel"] != "lag" or seed["n_humps"] is not None \
            or seed["corner_width"] != 0.0:
        raise ValueError("the numba baseline implements the seed's endless exact road, rear lag")
    p = {f: float(getattr(vehicle, f)) for f in (
        "m_b", "m_f", "m_r", "J", "g", "l_f", "l_r", "k_f1", "k_r1", "k_f2", "k_r2",
        "n_f1", "n_r1", "n_f2", "n_r2", "c_f1u", "c_f1d", "c_r1u", "c_r1d",
        "c_f2u", "c_f2d", "c_r2u", "c_r2d")}
    ds = vehicle.static_deflections()
    dsf1, dsr1, dsf2, dsr2 = (float(x) for x in (ds.f1, ds.r1, ds.f2, ds.r2))
    h, s1, s2, A, sigma, t_on = (seed[k] for k in ("h", "s1", "s2", "A", "sigma", "t_on"))
    s = s1 + s2
    a = 0.25 * s1
    wb = p["l_f"] + p["l_r"]
    m_b, m_f, m_r, J, g, l_f, l_r = (p[k] for k in ("m_b", "m_f", "m_r", "J", "g", "l_f", "l_r"))
    k_f1, k_r1, k_f2, k_r2 = p["k_f1"], p["k_r1"], p["k_f2"], p["k_r2"]
    n_f1, n_r1, n_f2, n_r2 = p["n_f1"], p["n_r1"], p["n_f2"], p["n_r2"]
    c = [p[k] for k in ("c_f1u", "c_f1d", "c_r1u", "c_r1d", "c_f2u", "c_f2d", "c_r2u", "c_r2d")]
    c_f1u, c_f1d, c_r1u, c_r1d, c_f2u, c_f2d, c_r2u, c_r2d = c
    phase = 2.0 * math.pi * sigma / s

    @numba.njit(cache=False, fastmath=False)
    def road_at(pos, v):
        k = math.floor((pos + 0.5 * s2) / s)
        u = pos - k * s
        z = 0.0
        dz = 0.0
        if k >= 0.0:
            for off, sgn in ((0.0, 1.0), (a, -1.0), (s1 - a, -1.0), (s1, 1.0)):
                x = u - off
                if x > 0.0:
                    z += sgn * x
                    dz += sgn
            z *= h / a
            dz *= h / a
        if pos >= 0.0:
            z += A * math.sin(phase * pos)
            dz += A * phase * math.cos(phase * pos)
        return z, v * dz

    @numba.njit(inline="always")
    def spring(k, n, d):
        if d > 0.0:
            return k * d**n
        if d < 0.0:
            return -k * (-d) ** n
        return 0.0

    @numba.njit
    def rhs(t, y, v, out):
        x_b, xd_b, th, thd, x_f, xd_f, x_r, xd_r = y[0], y[1], y[2], y[3], y[4], y[5], y[6], y[7]
        pf = v * (t - t_on)
        z_f, zd_f = road_at(pf, v)
        z_r, zd_r = road_at(pf - wb, v)
        sn, cs = math.sin(th), math.cos(th)
        d_f1 = x_f - dsf1 - z_f
        d_f2 = x_b - dsf2 - x_f - l_f * sn
        d_r1 = x_r - dsr1 - z_r
        d_r2 = x_b - dsr2 - x_r + l_r * sn
        dd_f1 = xd_f - zd_f
        dd_f2 = xd_b - xd_f - l_f * cs * thd
        dd_r1 = xd_r - zd_r
        dd_r2 = xd_b - xd_r + l_r * cs * thd
        front = spring(k_f2, n_f2, d_f2) + (c_f2u if dd_f2 >= 0.0 else c_f2d) * dd_f2
        rear = spring(k_r2, n_r2, d_r2) + (c_r2u if dd_r2 >= 0.0 else c_r2d) * dd_r2
        tire_f = spring(k_f1, n_f1, d_f1) + (c_f1u if dd_f1 >= 0.0 else c_f1d) * dd_f1
        tire_r = spring(k_r1, n_r1, d_r1) + (c_r1u if dd_r1 >= 0.0 else c_r1d) * dd_r1
        out[0] = xd_b
        out[1] = -(front + rear) / m_b - g
        out[2] = thd
        out[3] = cs / J * (front * l_f - rear * l_r)
        out[4] = xd_f
        out[5] = (front - tire_f) / m_f - g
        out[6] = xd_r
        out[7] = (rear - tire_r) / m_r - g

    @numba.njit
    def rk4_scan(speeds_ms, y0, t_end, n_per):
        # Fixed step dt = T / n_per, Poincare point every n_per steps, from t = 0 to t_end.
        n_speed = speeds_ms.shape[0]
        n_pts = math.floor(t_end * speeds_ms.max() / s + 1e-9) + 1
        out = np.full((n_speed, n_pts, 2), np.nan)
        k1 = np.empty(8)
        k2 = np.empty(8)
        k3 = np.empty(8)
        k4 = np.empty(8)
        tmp = np.empty(8)
        for i in range(n_speed):
            v = speeds_ms[i]
            period = s / v
            dt = period / n_per
            n_i = math.floor(t_end / period + 1e-9) + 1
            y = y0.copy()
            out[i, 0, 0] = y[0]
            out[i, 0, 1] = y[2]
            for m in range(1, n_i):
                for j in range(n_per):
                    t = ((m - 1) * n_per + j) * dt
                    rhs(t, y, v, k1)
                    for q in range(8):
                        tmp[q] = y[q] + 0.5 * dt * k1[q]
                    rhs(t + 0.5 * dt, tmp, v, k2)
                    for q in range(8):
                        tmp[q] = y[q] + 0.5 * dt * k2[q]
                    rhs(t + 0.5 * dt, tmp, v, k3)
                    for q in range(8):
                        tmp[q] = y[q] + dt * k3[q]
                    rhs(t + dt, tmp, v, k4)
                    for q in range(8):
                        y[q] += dt / 6.0 * (k1[q] + 2.0 * k2[q] + 2.0 * k3[q] + k4[q])
                out[i, m, 0] = y[0]
                out[i, m, 1] = y[2]
        return out

    return rhs, rk4_scan


def _err(points, ref):
    """Max |error| of (x_b, theta) Poincare points over the valid points: (x_b m, theta rad)."""
    d = np.abs(points - ref)
    return float(np.nanmax(d[..., 0])), float(np.nanmax(d[..., 1]))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="short smoke run (3 s, 16 speeds)")
    ap.add_argument("--chunk-size", type=int, default=16)
    opts = ap.parse_args()
    t_end = 3.0 if opts.quick else 20.0
    speeds = np.round(np.arange(45.0, 70.0 + 1e-9, 0.2), 1)
    if opts.quick:
        speeds = speeds[::8]
    sub = np.unique(np.r_[np.arange(0, speeds.size, max(1, speeds.size // 8)), speeds.size - 1])
    vehicle, road = jaxhump.Vehicle(), jaxhump.Street.seed()
    y0 = np.asarray(vehicle.seed_initial_state())
    v_ms = speeds * KMH_TO_MS
    print(f"seed scan: {speeds.size} speeds {speeds[0]:g}-{speeds[-1]:g} km/h, {t_end:g} s, "
          f"x0 = seed; accuracy on {sub.size} speeds; {os.cpu_count()} CPUs, "
          f"load average {os.getloadavg()[0]:.1f}")

    def scan(sp, **kw):
        return jaxhump.scan_speeds(vehicle, road, sp, t_end=t_end, x0="seed", classify=False,
                                   progress=False, samples_per_period=1, **kw)

    def xb_theta(ds):
        return ds.poincare.sel(state=["x_b", "theta"]).values

    t = time.perf_counter()
    ref = xb_theta(scan(speeds[sub], rtol=1e-12, atol=1e-14, max_steps=200000,
                        chunk_size=sub.size))
    print(f"reference (jaxhump Dopri8 rtol 1e-12): {time.perf_counter() - t:.1f} s")
    from scipy.integrate import solve_ivp

    rhs, rk4_scan = _rhs_factory(vehicle, road)

    def fun(tt, y, v):
        out = np.empty(8)
        rhs(tt, y, v, out)
        return out

    i0 = int(sub[len(sub) // 2])
    period = float(road.period_length) / v_ms[i0]
    n_i = int(np.sum(np.isfinite(ref[len(sub) // 2, :, 0])))
    t_eval = np.arange(n_i) * period
    sol = solve_ivp(fun, (0.0, t_eval[-1]), y0, method="DOP853", t_eval=t_eval, rtol=1e-12,
                    atol=1e-14, args=(v_ms[i0],))
    dop = np.stack([sol.y[0], sol.y[2]], -1)
    e = _err(dop, ref[len(sub) // 2, :n_i])
    print(f"  cross-check SciPy DOP853 rtol 1e-12 at {speeds[i0]:g} km/h: max diff "
          f"x_b {e[0]:.1e} m, theta {e[1]:.1e} rad")

    rows = []
    print("\nmethod                                     time [s]   err x_b [m]  err theta [rad]")
    for rtol, atol in ((1e-8, 1e-10), (1e-6, 1e-8)):
        label = f"jaxhump scan_speeds Dopri8 rtol {rtol:g}"
        t = time.perf_counter()
        # Warm up on a chunk that holds the slowest and the fastest speed: the scan's static
        # shapes (periods, step limit, corner count) depend on both, so this compiles the very
        # program the full scan runs and the timed call below excludes compilation.
        warm = speeds[np.round(np.linspace(0, speeds.size - 1, opts.chunk_size)).astype(int)]
        scan(warm, rtol=rtol, atol=atol, chunk_size=opts.chunk_size)
        t_compile = time.perf_counter() - t
        t = time.perf_counter()
        ds = scan(speeds, rtol=rtol, atol=atol, chunk_size=opts.chunk_size)
        t_run = time.perf_counter() - t
        e = _err(xb_theta(ds)[sub][:, :ref.shape[1]], ref)
        rows.append((label, t_run, e))
        print(f"{label:<42} {t_run:8.2f}   {e[0]:.2e}     {e[1]:.2e}   "
              f"(first call incl. compile {t_compile:.1f} s, {int(ds.num_steps.sum())} steps)")

    # numba: compile once on a tiny run, then time.
    rk4_scan(v_ms[:1], y0, 0.2, 8)
    errs, costs = [], []
    n_list = [16, 64, 256] if opts.quick else [32, 128, 512]
    for n_per in n_list:
        t = time.perf_counter()
        pts = rk4_scan(v_ms, y0, t_end, n_per)
        t_run = time.perf_counter() - t
        e = _err(pts[sub][:, :ref.shape[1]], ref)
        errs.append(max(e[0] / 1e-3, e[1] / 1e-3))  # combined, relative to ~1 mm / 1 mrad
        n_steps = sum((math.floor(t_end / (float(road.period_length) / v) + 1e-9)) * n_per
                      for v in v_ms)
        costs.append(t_run / n_steps)
        print(f"{'numba RK4 dt = T/' + str(n_per):<42} {t_run:8.2f}   {e[0]:.2e}     {e[1]:.2e}")
    order = -np.polyfit(np.log(n_list), np.log(errs), 1)[0]
    print(f"  RK4 observed order on this forcing: {order:.2f} (the road's slope jumps at the "
          f"trapezoid's corners, so the tire damper force is discontinuous in time)")
    cost = float(np.median(costs))
    total_periods = sum(math.floor(t_end / (float(road.period_length) / v) + 1e-9) for v in v_ms)
    for label, t_jax, e in rows:
        target = max(e[0] / 1e-3, e[1] / 1e-3)
        n_match = n_list[-1] * (errs[-1] / target) ** (1.0 / order)
        t_match = cost * total_periods * n_match
        print(f"  RK4 matching {label.split()[-1]:>5} accuracy: N = T/dt ~ {n_match:.3g}, "
              f"extrapolated {t_match:.3g} s -> jaxhump / numba = {t_jax / t_match:.2g}")
        if t_match < (30.0 if opts.quick else 300.0):  # affordable: run it to confirm
            n_run = math.ceil(n_match / 8.0) * 8  # keep dt landing on the corners
            t = time.perf_counter()
            pts = rk4_scan(v_ms, y0, t_end, n_run)
            t_run = time.perf_counter() - t
            e_run = _err(pts[sub][:, :ref.shape[1]], ref)
            print(f"{'numba RK4 dt = T/' + str(n_run) + ' (run)':<42} {t_run:8.2f}   "
                  f"{e_run[0]:.2e}     {e_run[1]:.2e}   -> jaxhump / numba = {t_jax / t_run:.2g}")

    # SciPy RK45 on 3 speeds, extrapolated.
    pick = sub[[0, len(sub) // 2, -1]]
    for rtol in (1e-8, 1e-6):
        t = time.perf_counter()
        e_max = [0.0, 0.0]
        for j, i in enumerate(pick):
            per = float(road.period_length) / v_ms[i]
            k = int(np.where(sub == i)[0][0])
            n_i = int(np.sum(np.isfinite(ref[k, :, 0])))
            te = np.arange(n_i) * per
            sol = solve_ivp(fun, (0.0, te[-1]), y0, method="RK45", t_eval=te, rtol=rtol,
                            atol=rtol * 1e-2, args=(v_ms[i],))
            e = _err(np.stack([sol.y[0], sol.y[2]], -1), ref[k, :n_i])
            e_max = [max(e_max[0], e[0]), max(e_max[1], e[1])]
        t_run = (time.perf_counter() - t) * speeds.size / len(pick)
        label = f"SciPy RK45 rtol {rtol:g} (3 speeds, x{speeds.size / 3:.0f})"
        print(f"{label:<42} {t_run:8.2f}   {e_max[0]:.2e}     {e_max[1]:.2e}")
        for lab, t_jax, _ in rows:
            if lab.endswith(f"{rtol:g}"):
                print(f"  jaxhump / SciPy RK45 at rtol {rtol:g}: {t_jax / t_run:.2g}")


if __name__ == "__main__":
    main()
