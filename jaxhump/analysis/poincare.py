"""Analysis of one response: Poincare (stroboscopic) map and power spectrum (Welch).

Phase portraits need nothing beyond the saved states (`ys[:, i]` against `ys[:, i+1]`);
the plots live with the other figures.
"""

from __future__ import annotations

import functools
import math

import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from ..core.validation import check_int, check_real, is_traced

__all__ = ["poincare_points", "poincare_times", "power_spectrum"]


def poincare_times(period: float, t_start: float, t_stop: float, *, phase: float = 0.0,
                   origin: float = 0.0) -> np.ndarray:
    """The strobe times `origin + (m + phase) * period` (integer m) within [t_start, t_stop].

    Times within `1e-9 * period` of either end count as inside, so that a run saved to
    `t_stop = n T` keeps its last point.

    Args:
        period: forcing period `T`, s, > 0.
        t_start, t_stop: the time window, s.
        phase: position in the period as a fraction of it, in [0, 1).
        origin: time at which the forcing's phase is zero, s (the road's `t_on`).

    Returns:
        Times, s, shape (n_points,).

    Example:
        >>> import jaxhump
        >>> jaxhump.poincare_times(0.5, 1.0, 2.0).tolist()
        [1.0, 1.5, 2.0]
    """
    check_real("period", period, lo=0.0, lo_open=True, unit="s")
    check_real("t_start", t_start, unit="s")
    check_real("t_stop", t_stop, lo=float(t_start), unit="s")
    check_real("phase", phase, lo=0.0, hi=1.0, hi_open=True)
    check_real("origin", origin, unit="s")
    period, phase, origin = float(period), float(phase), float(origin)
    eps = 1e-9
    m_lo = math.ceil((float(t_start) - origin) / period - phase - eps)
    m_hi = math.floor((float(t_stop) - origin) / period - phase + eps)
    return origin + (np.arange(m_lo, m_hi + 1, dtype=float) + phase) * period


def poincare_points(
    ts,
    ys,
    period: float,
    *,
    t_transient: float = 0.0,
    phase: float = 0.0,
    origin: float = 0.0,
    return_times: bool = False,
):
    """Poincare (stroboscopic) points: the states once per forcing period.

    The points are the states at `t_m = origin + (m + phase) * period` for every integer
    `m` with `t_m` in `[max(ts[0], t_transient), ts[-1]]`. Where a saved time equals
    `t_m` (within `1e-9 * period`) its state is taken as it is; otherwise the state is
    interpolated by the cubic through the four nearest saved states (linear at the ends),
    which is accurate only when the saved states resolve the fastest motion well
    (error about `(2 pi f dt_save)**4 / 40` at frequency `f`): for the hump road's
    roughness sine, save at the strobe times themselves (`poincare_times`), as
    `jaxhump.scan_speeds` does.

    Args:
        ts: save times, s, increasing, shape (n,).
        ys: states, shape (n, n_state) or (n,).
        period: forcing period `T`, s (`road.hump_period(v)` for the hump road).
        t_transient: time before which points are dropped, s (same clock as `ts`).
        phase: position in the period as a fraction of it, in [0, 1).
        origin: time at which the forcing's phase is zero, s (the road's `t_on`).
        return_times: also return the strobe times.

    Returns:
        Points, numpy, shape (n_points, n_state) (or (n_points,) for 1-D `ys`); with
        `return_times`, `(points, times)`.

    Example:
        >>> import numpy as np, jaxhump
        >>> ts = np.linspace(0.0, 10.0, 1001)
        >>> ys = np.stack([np.cos(2 * np.pi * ts), np.sin(2 * np.pi * ts)], axis=1)
        >>> pts = jaxhump.poincare_points(ts, ys, 1.0, t_transient=5.0)
        >>> pts.shape, bool(abs(pts - [1.0, 0.0]).max() < 1e-9)
        ((6, 2), True)
    """
    if is_traced(ts, ys):
        raise ValueError("poincare_points works on concrete arrays; save at the strobe times "
                         "inside jit instead (see poincare_times)")
    ts = np.asarray(ts, dtype=float)
    ys = np.asarray(ys, dtype=float)
    if ts.ndim != 1 or ts.shape[0] < 2:
        raise ValueError(f"ts must be a 1-D array of at least 2 save times, got shape {ts.shape}")
    if ys.shape[:1] != ts.shape or ys.ndim not in (1, 2):
        raise ValueError(
            f"ys must have shape (n,) or (n, n_state) with n = len(ts) = {ts.shape[0]}, "
            f"got shape {ys.shape}"
        )
    check_real("ts", ts, unit="s")
    check_real("ys", ys)
    if np.any(np.diff(ts) <= 0.0):
        raise ValueError("ts must be strictly increasing")
    check_real("t_transient", t_transient, unit="s")
    t_start = max(float(ts[0]), float(t_transient))
    if t_start > ts[-1]:
        raise ValueError(
            f"t_transient = {float(t_transient):g} s is outside the accepted range "
            f"(-inf, {ts[-1]:g}] s (the last save time)"
        )
    times = poincare_times(period, t_start, float(ts[-1]), phase=phase, origin=origin)
    flat = ys.reshape(ts.shape[0], -1)
    pts = np.empty((times.shape[0], flat.shape[1]))
    tol = 1e-9 * float(period)
    n = ts.shape[0]
    for i, t in enumerate(times):
        j = int(np.clip(np.searchsorted(ts, t), 1, n - 1))  # ts[j - 1] < t <= ts[j]
        near = j if abs(ts[j] - t) <= tol else (j - 1 if abs(ts[j - 1] - t) <= tol else -1)
        if near >= 0:
            pts[i] = flat[near]
            continue
        sel = np.arange(j - 2, j + 2) if 2 <= j <= n - 2 else np.array([j - 1, j])
        # Lagrange weights of the nodes ts[sel] at t.
        w = np.ones(sel.shape[0])
        for a, ja in enumerate(sel):
            for jb in sel:
                if jb != ja:
                    w[a] *= (t - ts[jb]) / (ts[ja] - ts[jb])
        pts[i] = w @ flat[sel]
    pts = pts.reshape((times.shape[0],) + ys.shape[1:])
    return (pts, times) if return_times else pts


def _detrend(segs, detrend):
    if detrend == "constant":
        return segs - jnp.mean(segs, axis=-1, keepdims=True)
    if detrend == "linear":
        m = segs.shape[-1]
        x = jnp.arange(m, dtype=segs.dtype) - 0.5 * (m - 1)
        slope = jnp.sum(segs * x, axis=-1, keepdims=True) / jnp.sum(x * x)
        return segs - jnp.mean(segs, axis=-1, keepdims=True) - slope * x
    return segs


def _default_nperseg(n: int) -> int:
    # A power of two holding about a quarter of the record: seven half-overlapping
    # segments, enough averaging to tame the variance, fine enough to split close lines.
    if n < 64:
        return n
    return 1 << math.floor(math.log2(n / 4))


def power_spectrum(
    signal,
    dt: float,
    *,
    nperseg: int | None = None,
    noverlap: int | None = None,
    detrend: str | None = "constant",
) -> tuple[Float[Array, " n_freq"], Float[Array, "... n_freq"]]:
    """One-sided power spectral density by Welch's method (Hann window, mean of segments).

    The record is cut into segments of `nperseg` samples overlapping by `noverlap`;
    each is detrended, multiplied by the periodic Hann window and Fourier transformed;
    the densities `2 |X|^2 / (fs sum w^2)` (not doubled at 0 Hz and Nyquist) are
    averaged. This is `scipy.signal.welch` with its defaults apart from `nperseg`.
    Works under `jit` (with static `nperseg`, `noverlap`, `detrend`).

    Args:
        signal: samples at spacing `dt`, shape (..., n); the spectrum is taken along
            the last axis.
        dt: sample spacing, s, > 0.
        nperseg: segment length in samples, in [2, n]; default the power of two nearest
            below n / 4 (n when n < 64).
        noverlap: overlap in samples, in [0, nperseg); default nperseg // 2.
        detrend: "constant" (remove each segment's mean, default), "linear" (its
            least-squares line) or None.

    Returns:
        `(freqs, psd)`: frequencies in Hz, shape (nperseg // 2 + 1,), and the density in
        (signal unit)^2 / Hz, shape (..., nperseg // 2 + 1).

    Example:
        >>> import numpy as np, jaxhump
        >>> t = np.arange(4096) * 1e-3
        >>> f, p = jaxhump.power_spectrum(np.sin(2 * np.pi * 50.0 * t), 1e-3, nperseg=1000)
        >>> float(f[int(np.argmax(p))])
        50.0
    """
    check_real("dt", dt, lo=0.0, lo_open=True, unit="s")
    x = jnp.asarray(signal)
    if not jnp.issubdtype(x.dtype, jnp.floating):
        x = x.astype(float)
    if x.ndim < 1:
        raise ValueError("signal must have at least one axis (time last), got a scalar")
    n = x.shape[-1]
    if n < 2:
        raise ValueError(f"signal must hold at least 2 samples along its last axis, got {n}")
    check_real("signal", x)
    if nperseg is None:
        nperseg = _default_nperseg(n)
    check_int("nperseg", nperseg, 2, n)
    if noverlap is None:
        noverlap = nperseg // 2
    check_int("noverlap", noverlap, 0, nperseg - 1)
    if detrend not in ("constant", "linear", None, False):
        raise ValueError(f"detrend = {detrend!r} is not one of 'constant', 'linear', None")
    return _welch(x, jnp.asarray(dt, dtype=x.dtype), int(nperseg), int(noverlap), detrend or None)


@functools.partial(jax.jit, static_argnums=(2, 3, 4))
def _welch(x, dt, nperseg: int, noverlap: int, detrend):
    # One compiled function rather than a string of eager operations, each compiled apart.
    n = x.shape[-1]
    step = nperseg - noverlap
    n_seg = (n - nperseg) // step + 1
    index = np.arange(n_seg)[:, None] * step + np.arange(nperseg)[None, :]
    segs = _detrend(x[..., index], detrend)
    window = 0.5 - 0.5 * jnp.cos(2.0 * jnp.pi * jnp.arange(nperseg) / nperseg)
    spec = jnp.abs(jnp.fft.rfft(segs * window, axis=-1)) ** 2
    spec = spec * (dt / jnp.sum(window**2))
    double = np.full(nperseg // 2 + 1, 2.0)
    double[0] = 1.0
    if nperseg % 2 == 0:
        double[-1] = 1.0
    psd = jnp.mean(spec, axis=-2) * double
    freqs = jnp.arange(nperseg // 2 + 1) / (nperseg * dt)
    return freqs, psd
