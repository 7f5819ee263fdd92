"""The peers of jaxhump's scan, written from the seed's equations, not from jaxhump's code.

The right-hand side below is eqs. 6-12 of the seed (see /work/shared/SPEC.md) with the road of
eqs. 1-5 written in space: hump `k >= 0` occupies `[k s, k s + s1]` of the road, rises over
`s1 / 4`, stays at `h`, falls over `s1 / 4`; the roughness sine `A sin(2 pi sigma p / s)` is on
for `p >= 0`; the rear wheel is one wheelbase behind the front one (physical lag). The state is
measured from the static equilibrium as in jaxhump (the deformations subtract the static
deflections of eq. 12), and the initial state of eq. 14 is computed here from eq. 13.

Every peer integrates piecewise between the trapezoid's corners under both wheels (the road's
slope, hence the tire damper force, jumps there). On each piece the trapezoid is one straight
line: the piece is chosen from the piece's middle time (`t_branch`), so that an evaluation at
a corner itself takes the right side's slope, never a rounding-dependent one.

- `cyrk_scan`: CyRK's C++ integrators (DOP853, RK45, ...) called from numba (`nbsolve2_ivp`,
  the right-hand side a numba `cfunc`), restarted at every corner: the fastest documented way to
  call CyRK from compiled code.
- `rk4_scan`: fixed-step classical RK4 in numba, `dt = T / n` (lands on the Poincare times, not
  on the rear wheel's corners).
- `scipy_scan`: SciPy `solve_ivp` (DOP853 or RK45) restarted at every corner (also the
  reference at rtol 1e-13).
"""

from __future__ import annotations

import math

import numba
import numpy as np

# Layout of the parameter vector `p` shared by every peer.
P_NAMES = (
    "v", "t_on", "h", "s1", "s2", "A", "sigma",
    "m_b", "m_f", "m_r", "J", "g", "l_f", "l_r",
    "k_f1", "k_r1", "k_f2", "k_r2", "n_f1", "n_r1", "n_f2", "n_r2",
    "c_f1u", "c_f1d", "c_r1u", "c_r1d", "c_f2u", "c_f2d", "c_r2u", "c_r2d",
    "Ds_f1", "Ds_r1", "Ds_f2", "Ds_r2", "t_branch",
)
IDX = {name: i for i, name in enumerate(P_NAMES)}
N_P = len(P_NAMES)
_VEHICLE_FIELDS = P_NAMES[7:30]
_ROAD_FIELDS = ("t_on", "h", "s1", "s2", "A", "sigma")


def parameters(vehicle, road, speed_ms: float) -> np.ndarray:
    """The parameter vector for one speed (m/s): Table 1 values, road, eq. 12 deflections."""
    p = np.zeros(N_P)
    p[IDX["v"]] = speed_ms
    for name in _ROAD_FIELDS:
        p[IDX[name]] = float(getattr(road, name))
    for name in _VEHICLE_FIELDS:
        p[IDX[name]] = float(getattr(vehicle, name))
    m_b, m_f, m_r, g = (p[IDX[k]] for k in ("m_b", "m_f", "m_r", "g"))
    l_f, l_r = p[IDX["l_f"]], p[IDX["l_r"]]
    m_bf, m_br = m_b * l_r / (l_f + l_r), m_b * l_f / (l_f + l_r)  # eq. 11
    loads = {"f1": (m_bf + m_f) * g, "r1": (m_br + m_r) * g, "f2": m_bf * g, "r2": m_br * g}
    for key, load in loads.items():  # eq. 12: k Ds**n = load
        p[IDX["Ds_" + key]] = (load / p[IDX["k_" + key]]) ** (1.0 / p[IDX["n_" + key]])
    p[IDX["t_branch"]] = np.nan  # NaN: choose the trapezoid's piece at the evaluation time
    return p


def seed_state(p: np.ndarray) -> np.ndarray:
    """The seed's initial state, eqs. 13-14."""
    l_f, l_r = p[IDX["l_f"]], p[IDX["l_r"]]
    ds_f2, ds_r2 = p[IDX["Ds_f2"]], p[IDX["Ds_r2"]]
    delta_xb = (l_f * ds_r2 + l_r * ds_f2) / (l_f + l_r)
    delta_th = math.asin((ds_f2 - ds_r2) / (l_f + l_r))
    return np.array([-delta_xb, 0.0, delta_th, 0.0, -ds_f2, 0.0, -ds_r2, 0.0])


@numba.njit(inline="always")
def _road(pos, pos_branch, h, s1, s2, A, sigma):
    """Height (m) and slope at road position `pos`, on the trapezoid piece of `pos_branch`."""
    s = s1 + s2
    a = 0.25 * s1
    z = 0.0
    dz = 0.0
    if pos_branch >= 0.0:
        k = math.floor(pos_branch / s)
        ub = pos_branch - k * s
        u = pos - k * s
        if ub < a:
            z, dz = h * u / a, h / a
        elif ub < s1 - a:
            z, dz = h, 0.0
        elif ub < s1:
            z, dz = h * (s1 - u) / a, -h / a
        w = 2.0 * math.pi * sigma / s
        z += A * math.sin(w * pos)
        dz += A * w * math.cos(w * pos)
    return z, dz


@numba.njit(inline="always")
def _power(a, n):
    # a**n for a > 0: from square roots for the exponents of the seed (1.25, 1.5) and of
    # the presets (1), as a user who knows them writes it (libm's pow costs about as much
    # as the rest of the right-hand side); pow for any other.
    if n == 1.0:
        return a
    if n == 1.5:
        return a * math.sqrt(a)
    if n == 1.25:
        return a * math.sqrt(math.sqrt(a))
    return a**n


@numba.njit(inline="always")
def _spring(k, n, d):
    if d > 0.0:
        return k * _power(d, n)
    if d < 0.0:
        return -k * _power(-d, n)
    return 0.0


@numba.njit(inline="always")
def _damper(c_u, c_d, dd):
    return (c_u if dd >= 0.0 else c_d) * dd


@numba.njit
def rhs(t, y, p, dy):
    """Seed eq. 10 at time t (s), state y (8,), parameters p; writes dy (8,)."""
    v = p[0]
    t_b = p[34] if p[34] == p[34] else t  # NaN: the piece at t itself
    pf = v * (t - p[1])
    pfb = v * (t_b - p[1])
    wb = p[12] + p[13]
    z_f, dzf = _road(pf, pfb, p[2], p[3], p[4], p[5], p[6])
    z_r, dzr = _road(pf - wb, pfb - wb, p[2], p[3], p[4], p[5], p[6])
    m_b, m_f, m_r, J, g, l_f, l_r = p[7], p[8], p[9], p[10], p[11], p[12], p[13]
    sn, cs = math.sin(y[2]), math.cos(y[2])
    d_f1 = y[4] - p[30] - z_f
    d_r1 = y[6] - p[31] - z_r
    d_f2 = y[0] - p[32] - y[4] - l_f * sn
    d_r2 = y[0] - p[33] - y[6] + l_r * sn
    dd_f1 = y[5] - v * dzf
    dd_r1 = y[7] - v * dzr
    dd_f2 = y[1] - y[5] - l_f * cs * y[3]
    dd_r2 = y[1] - y[7] + l_r * cs * y[3]
    f_f2 = _spring(p[16], p[20], d_f2) + _damper(p[26], p[27], dd_f2)
    f_r2 = _spring(p[17], p[21], d_r2) + _damper(p[28], p[29], dd_r2)
    f_f1 = _spring(p[14], p[18], d_f1) + _damper(p[22], p[23], dd_f1)
    f_r1 = _spring(p[15], p[19], d_r1) + _damper(p[24], p[25], dd_r1)
    dy[0] = y[1]
    dy[1] = -(f_f2 + f_r2) / m_b - g
    dy[2] = y[3]
    dy[3] = cs / J * (f_f2 * l_f - f_r2 * l_r)
    dy[4] = y[5]
    dy[5] = (f_f2 - f_f1) / m_f - g
    dy[6] = y[7]
    dy[7] = (f_r2 - f_r1) / m_r - g


def breakpoints(p: np.ndarray, t_first: float, t_last: float):
    """Corner times of both wheels in [0, t_last] and where the Poincare points fall.

    Returns:
        `(ts, record)`: times `0 = ts[0] < ts[1] < ... = t_last` (s) and, per time, the index
        of the Poincare point taken there (-1 for none). Poincare times `t_on + k T` are the
        front wheel's corners at the start of each hump, so they are breakpoints already.
    """
    v, t_on, s1, s2 = p[IDX["v"]], p[IDX["t_on"]], p[IDX["s1"]], p[IDX["s2"]]
    s, a, wb = s1 + s2, 0.25 * s1, p[IDX["l_f"]] + p[IDX["l_r"]]
    period = s / v
    k = np.arange(0, math.ceil(v * (t_last - t_on) / s) + 2)
    corner = (k[:, None] * s + np.array([0.0, a, s1 - a, s1])[None, :]).ravel()
    times = np.concatenate([t_on + corner / v, t_on + (corner + wb) / v])
    m0 = math.ceil((t_first - t_on) / period - 1e-9)
    n_pts = math.floor((t_last - (t_on + m0 * period)) / period + 1e-9) + 1
    poincare = t_on + (m0 + np.arange(n_pts)) * period
    times = times[(times > 0.0) & (times < poincare[-1] - 1e-12)]
    times = np.unique(np.concatenate([[0.0], times, poincare]))
    keep = np.r_[True, np.diff(times) > 1e-12]  # merge corners closer than 1e-12 s
    times = times[keep]
    record = np.full(times.size, -1, dtype=np.int64)
    for j, tp in enumerate(poincare):
        record[int(np.argmin(np.abs(times - tp)))] = j
    return times, record, poincare


@numba.njit
def _rk4_run(p, y0, t_end, n_per, t_first):
    period = (p[3] + p[4]) / p[0]
    dt = period / n_per
    n_total = math.floor((t_end - p[1]) / period + 1e-9)
    m0 = math.ceil((t_first - p[1]) / period - 1e-9)
    out = np.full((n_total - m0 + 1, 8), np.nan)
    y = y0.copy()
    k1, k2, k3, k4, tmp = np.empty(8), np.empty(8), np.empty(8), np.empty(8), np.empty(8)
    t = 0.0
    # From t = 0 to the first period boundary t_on (0 for the seed's road), then periods.
    if m0 == 0:
        out[0] = y
    for m in range(1, n_total + 1):
        for j in range(n_per):
            t = p[1] + ((m - 1) * n_per + j) * dt
            rhs(t, y, p, k1)
            for q in range(8):
                tmp[q] = y[q] + 0.5 * dt * k1[q]
            rhs(t + 0.5 * dt, tmp, p, k2)
            for q in range(8):
                tmp[q] = y[q] + 0.5 * dt * k2[q]
            rhs(t + 0.5 * dt, tmp, p, k3)
            for q in range(8):
                tmp[q] = y[q] + dt * k3[q]
            rhs(t + dt, tmp, p, k4)
            for q in range(8):
                y[q] += dt / 6.0 * (k1[q] + 2.0 * k2[q] + 2.0 * k3[q] + k4[q])
        if m >= m0:
            out[m - m0] = y
    return out


def rk4_scan(params: list[np.ndarray], y0, t_end: float, t_first: float, n_per: int):
    """Fixed-step RK4, `dt = T / n_per`, Poincare points from `t_first` (t_on must be 0)."""
    return [_rk4_run(p, y0, t_end, n_per, t_first) for p in params]


_rhs = rhs


@numba.cfunc(numba.types.void(numba.types.CPointer(numba.types.float64), numba.types.float64,
                              numba.types.CPointer(numba.types.float64),
                              numba.types.CPointer(numba.types.float64)))
def _cyrk_diffeq(dy, t, y, args):
    _rhs(t, numba.carray(y, 8), numba.carray(args, N_P), numba.carray(dy, 8))


def _make_cyrk_run():
    from CyRK import nbsolve2_ivp

    @numba.njit
    def run(addr, p, y0, ts, record, n_pts, method, rtol, atol):
        out = np.full((n_pts, 8), np.nan)
        y = y0.copy()
        q = p.copy()
        steps = 0
        ok = True
        if record[0] >= 0:
            out[record[0]] = y
        for i in range(ts.size - 1):
            q[34] = 0.5 * (ts[i] + ts[i + 1])
            res = nbsolve2_ivp(addr, (ts[i], ts[i + 1]), y, method=method, args=q,
                               rtol=rtol, atol=atol)
            ok = ok and res.success
            steps += res.steps_taken
            yy = res.y
            for j in range(8):
                y[j] = yy[j, yy.shape[1] - 1]
            res.free()
            if record[i + 1] >= 0:
                out[record[i + 1]] = y
        return out, steps, ok

    return run


_CYRK_RUN = None


def cyrk_scan(params, y0, t_end: float, t_first: float, rtol: float, method: str = "DOP853"):
    """CyRK (C++ integrators from numba) restarted at every corner.

    Returns:
        `(points, steps, ok)`: a list of (n_pts, 8) Poincare points per speed, the total
        number of steps and whether every piece succeeded.
    """
    global _CYRK_RUN
    if _CYRK_RUN is None:
        _CYRK_RUN = _make_cyrk_run()
    addr = _cyrk_diffeq.address
    pts, total, all_ok = [], 0, True
    for p in params:
        ts, record, poincare = breakpoints(p, t_first, t_end)
        out, steps, ok = _CYRK_RUN(addr, p, y0, ts, record, poincare.size, method,
                                   rtol, rtol * 1e-2)
        pts.append(out)
        total += int(steps)
        all_ok &= bool(ok)
    return pts, total, all_ok


@numba.njit
def _rhs_alloc(t, y, p):
    dy = np.empty(8)
    rhs(t, y, p, dy)
    return dy


def scipy_scan(params, y0, t_end, t_first, rtol, atol=None, method="DOP853"):
    """SciPy `solve_ivp` restarted at every corner; returns a list of (n_pts, 8) points."""
    from scipy.integrate import solve_ivp

    atol = rtol * 1e-2 if atol is None else atol
    out = []
    for p in params:
        ts, record, poincare = breakpoints(p, t_first, t_end)
        pts = np.full((poincare.size, 8), np.nan)
        y = y0.copy()
        q = p.copy()
        if record[0] >= 0:
            pts[record[0]] = y
        for i in range(ts.size - 1):
            q[IDX["t_branch"]] = 0.5 * (ts[i] + ts[i + 1])
            sol = solve_ivp(_rhs_alloc, (ts[i], ts[i + 1]), y, method=method, rtol=rtol,
                            atol=atol, args=(q,))
            if sol.status != 0:
                raise RuntimeError(f"SciPy {method} failed at t = {ts[i]:g} s: {sol.message}")
            y = sol.y[:, -1]
            if record[i + 1] >= 0:
                pts[record[i + 1]] = y
        out.append(pts)
    return out
