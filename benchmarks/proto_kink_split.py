"""Prototype: fixed steps split at the dampers' switches, against fixed steps that are not.

The fixed-step scan lays its steps on the road's corners, but the suspension dampers switch
from `c_u` to `c_d` where their relative velocity crosses zero, a kink of the vector field
that no grid knows. This script measures what locating those switches inside the steps would
buy, before any of it is built into jaxhump: one speed at a time, in numba, on the peers'
right-hand side (`_peers.py`, written from the seed's equations), the seed protocol's 6
reference speeds (45-70 km/h, 20 s from eq. 14, Poincare points for t >= 10 s), errors in
`x_b` against SciPy DOP853 at rtol 1e-13 restarted at every corner, as in
`bench_accuracy.py`.

Every piece between two corners is cut into equal steps of at most `dt` (at each speed; the
scan's `dt` is the largest step at the slowest speed, so its grid is finer). Modes:

- `plain`: an explicit Runge-Kutta step over each step of the grid;
- `split`: the same step, then, where the relative velocity of a suspension damper changes
  sign over it, the switch time from the cubic Hermite interpolant of that velocity (its
  values and rates at both ends) and the step taken again as two steps, to the switch and
  from it.

Prints, per tableau and `dt`, the largest error and the right-hand side evaluations per
speed (the evaluation at a step's end is the next step's first unless the step is split),
and writes `out/kink_split.json` and `out/kink_split.png`.

Run: `.venv/bin/python benchmarks/proto_kink_split.py` (`--dts`, `--solvers`).
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import _peers as peers
import diffrax
import numba
import numpy as np

import jaxhump
from jaxhump.numerics.solve import erk_coefficients

HERE = Path(__file__).resolve().parent


def tableau(name: str):
    """`(c, A, b)` as dense arrays for numba."""
    if name == "RK4":
        c = np.array([0.0, 0.5, 0.5, 1.0])
        a = np.zeros((4, 4))
        a[1, 0], a[2, 1], a[3, 2] = 0.5, 0.5, 1.0
        return c, a, np.array([1.0, 2.0, 2.0, 1.0]) / 6.0
    c, rows, b = erk_coefficients({"Tsit5": diffrax.Tsit5, "Dopri8": diffrax.Dopri8}[name]())
    a = np.zeros((c.size, c.size))
    for j, row in enumerate(rows):
        a[j + 1, : row.size] = row
    return c, a, b


@numba.njit
def _switching(y, dy, p):
    # Relative velocities of the front and rear suspension dampers and their rates.
    l_f, l_r = p[12], p[13]
    sn, cs = math.sin(y[2]), math.cos(y[2])
    g_f = y[1] - y[5] - l_f * cs * y[3]
    g_r = y[1] - y[7] + l_r * cs * y[3]
    rate_f = dy[1] - dy[5] - l_f * (cs * dy[3] - sn * y[3] * y[3])
    rate_r = dy[1] - dy[7] + l_r * (cs * dy[3] - sn * y[3] * y[3])
    return g_f, g_r, rate_f, rate_r


@numba.njit
def _erk(y, t, h, p, k1, out, c, a, b):
    s = c.size
    k = np.empty((s, 8))
    k[0] = k1
    tmp = np.empty(8)
    for j in range(1, s):
        for q in range(8):
            acc = y[q]
            for m in range(j):
                acc += h * a[j, m] * k[m, q]
            tmp[q] = acc
        peers.rhs(t + c[j] * h, tmp, p, k[j])
    for q in range(8):
        acc = y[q]
        for j in range(s):
            acc += h * b[j] * k[j, q]
        out[q] = acc
    return s - 1


@numba.njit
def _hermite_root(g0, d0, g1, d1, h):
    lo, hi = 0.0, 1.0
    for _ in range(60):
        s = 0.5 * (lo + hi)
        val = ((2 * s**3 - 3 * s**2 + 1) * g0 + (s**3 - 2 * s**2 + s) * h * d0
               + (-2 * s**3 + 3 * s**2) * g1 + (s**3 - s**2) * h * d1)
        if (val > 0) == (g0 > 0):
            lo = s
        else:
            hi = s
    return 0.5 * (lo + hi) * h


@numba.njit
def _run(p, y0, ts, record, n_pts, dt, split, c, a, b):
    pts = np.full((n_pts, 8), np.nan)
    y = y0.copy()
    k1, y1, y_mid = np.empty(8), np.empty(8), np.empty(8)
    k_mid, k_end = np.empty(8), np.empty(8)
    if record[0] >= 0:
        pts[record[0]] = y
    evals = 0
    for i in range(ts.size - 1):
        p[34] = 0.5 * (ts[i] + ts[i + 1])  # the trapezoid's piece of this interval
        n = max(1, math.ceil((ts[i + 1] - ts[i]) / dt - 1e-9))
        h = (ts[i + 1] - ts[i]) / n
        for j in range(n):
            t = ts[i] + j * h
            peers.rhs(t, y, p, k1)
            evals += 1 + _erk(y, t, h, p, k1, y1, c, a, b)
            if split:
                # The next step's first evaluation where the step is not split: counted
                # only where it is.
                peers.rhs(t + h, y1, p, k_end)
                g0 = _switching(y, k1, p)
                g1 = _switching(y1, k_end, p)
                tau = h
                for w in range(2):
                    if g0[w] * g1[w] < 0.0:
                        tau = min(tau, _hermite_root(g0[w], g0[w + 2], g1[w], g1[w + 2], h))
                if tau < h:
                    evals += 1 + _erk(y, t, tau, p, k1, y_mid, c, a, b)
                    peers.rhs(t + tau, y_mid, p, k_mid)
                    evals += 1 + _erk(y_mid, t + tau, h - tau, p, k_mid, y1, c, a, b)
            y[:] = y1
        if record[i + 1] >= 0:
            pts[record[i + 1]] = y
    return pts, evals


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--solvers", nargs="+", default=["RK4", "Tsit5", "Dopri8"])
    ap.add_argument("--dts", type=float, nargs="+", default=[4e-3, 2e-3, 1e-3, 5e-4, 2.5e-4])
    ap.add_argument("--out", default=str(HERE / "out"))
    opts = ap.parse_args()
    out = Path(opts.out)
    out.mkdir(parents=True, exist_ok=True)

    vehicle, road = jaxhump.Vehicle(), jaxhump.Street.seed()
    speeds = np.round(np.arange(45.0, 70.0 + 1e-9, 0.2), 1)
    chosen = speeds[np.unique(np.round(np.linspace(0, speeds.size - 1, 6)).astype(int))]
    params = [peers.parameters(vehicle, road, v * jaxhump.KMH_TO_MS) for v in chosen]
    y0 = peers.seed_state(params[0])
    t0 = time.perf_counter()
    ref = peers.scipy_scan(params, y0, 20.0, 10.0, 1e-13)
    print(f"reference SciPy DOP853 rtol 1e-13: {time.perf_counter() - t0:.1f} s for "
          f"{chosen.size} speeds ({', '.join(f'{v:g}' for v in chosen)} km/h)", flush=True)
    rows = []
    for name in opts.solvers:
        c, a, b = tableau(name)
        for dt in opts.dts:
            line = f"  {name:7s} dt {dt:<7g}"
            for split in (False, True):
                err, evals = 0.0, 0
                for p, r in zip(params, ref):
                    ts, record, poincare = peers.breakpoints(p, 10.0, 20.0)
                    pts, e = _run(p.copy(), y0, ts, record, poincare.size, dt, split, c, a, b)
                    err = max(err, float(np.max(np.abs(pts[:, 0] - r[:, 0]))))
                    evals += e
                mode = "split" if split else "plain"
                rows.append(dict(solver=name, dt=dt, mode=mode, err_x_b=err,
                                 evals_per_speed=evals / len(params)))
                line += f"  {mode} x_b {err:.1e} m ({evals / len(params) / 1e3:.0f}k evals)"
            print(line, flush=True)
    (out / "kink_split.json").write_text(json.dumps(rows, indent=1))

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    for name in opts.solvers:
        for mode, style in (("plain", "o--"), ("split", "s-")):
            sel = [r for r in rows if r["solver"] == name and r["mode"] == mode]
            ax.loglog([r["evals_per_speed"] for r in sel], [r["err_x_b"] for r in sel], style,
                      label=f"{name}, {mode}")
    ax.set_xlabel("right-hand side evaluations per speed")
    ax.set_ylabel("max |error| of x_b at the Poincare points [m]")
    ax.set_title("Fixed steps on the corners, split at the dampers' switches or not")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "kink_split.png", dpi=120)
    print(f"wrote {out / 'kink_split.json'} and {out / 'kink_split.png'}")


if __name__ == "__main__":
    main()
