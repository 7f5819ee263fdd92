"""ISO 2631-1 whole-body vibration: frequency weightings, r.m.s., MTVV, VDV, comfort scale.

The frequency weightings are the analog filters of ISO 2631-1:1997 Annex A (the same
definition as ISO 8041-1): a band limitation (2nd-order Butterworth high-pass at `f1` and
low-pass at `f2`, Q = 1/sqrt 2) times an acceleration-velocity transition
`H_t(p) = (1 + p/w3) / (1 + p/(Q4 w4) + (p/w4)^2)` times an upward step
`H_s(p) = (1 + p/(Q5 w5) + (p/w5)^2) / (1 + p/(Q6 w6) + (p/w6)^2) * (w5/w6)^2`,
with `p = j 2 pi f` and `w_i = 2 pi f_i`. The constants (Hz), as tabulated in ISO 2631-1
Table A.1 and ISO 8041-1:

    weighting  use                          f1   f2   f3    f4    Q4    f5    Q5    f6    Q6
    Wk         vertical (z), seated         0.4  100  12.5  12.5  0.63  2.37  0.91  3.35  0.91
    Wd         horizontal (x, y), seated    0.4  100  2.0   2.0   0.63  -     -     -     -
    We         rotational (pitch, roll)     0.4  100  1.0   1.0   0.63  -     -     -     -
    Wc         seat-back (x)                0.4  100  8.0   8.0   0.63  -     -     -     -
    Wj         vertical, recumbent head     0.4  100  -     -     -     3.75  0.91  5.32  0.91

("-": that stage is absent.) With these, |Wk| is 0.482 at 1 Hz, about 1.04 at 5-8 Hz and
0.405 at 31.5 Hz, the tabulated values of ISO 2631-1 Table 3.

Why the weighting is applied in the frequency domain: the signal is zero-padded, transformed
with a real FFT, multiplied by the analog response `H(j 2 pi f)` at every bin and
transformed back. This gives the standard's magnitude *and* phase exactly at every frequency
below Nyquist (a bilinear-transform IIR filter warps the frequency axis and is exact at one
prewarped frequency only), costs O(n log n) with no sequential loop (a `lax.scan` IIR is
n dependent steps, slow to differentiate and to run on an accelerator), and is differentiable
with respect to the signal. The circular convolution of the FFT is made a linear one by
padding: the weighting's impulse response decays below 1e-9 of its peak within
`_TAIL_S` = 12 s (its slowest pole is the 0.4 Hz high-pass, time constant 0.56 s), so at
least that much zero padding is appended and nothing wraps around. The result is the
output of the causal analog filter starting at rest at the first sample, which is what a
vehicle at rest before the record gives. (Strictly, it filters the band-limited
interpolation of the samples, so a jump in the signal rings slightly ahead of itself: about
1e-5 of the jump 10 ms before it at dt = 1 ms, the price of exact phase. Simulated
accelerations, sampled well above the 100 Hz band limit, are smooth enough for this not
to matter.)
"""

from __future__ import annotations

import itertools
import math

import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from ..core.validation import check_real, is_traced

__all__ = [
    "COMFORT_SCALE",
    "WEIGHTINGS",
    "comfort_label",
    "crest_factor",
    "iso2631_response",
    "iso2631_weighting",
    "mtvv",
    "rms",
    "running_rms",
    "vdv",
    "weighted_rms",
]

#: Filter constants of the ISO 2631-1 / ISO 8041-1 weightings, Hz (Q dimensionless).
#: A missing key means that stage is absent (its factor is 1).
WEIGHTINGS: dict[str, dict[str, float]] = {
    "Wk": {"f1": 0.4, "f2": 100.0, "f3": 12.5, "f4": 12.5, "Q4": 0.63,
           "f5": 2.37, "Q5": 0.91, "f6": 3.35, "Q6": 0.91},
    "Wd": {"f1": 0.4, "f2": 100.0, "f3": 2.0, "f4": 2.0, "Q4": 0.63},
    "We": {"f1": 0.4, "f2": 100.0, "f3": 1.0, "f4": 1.0, "Q4": 0.63},
    "Wc": {"f1": 0.4, "f2": 100.0, "f3": 8.0, "f4": 8.0, "Q4": 0.63},
    "Wj": {"f1": 0.4, "f2": 100.0, "f5": 3.75, "Q5": 0.91, "f6": 5.32, "Q6": 0.91},
}

# Zero padding long enough for the weighting's impulse response to die out (see above), s.
_TAIL_S = 12.0

_SQRT2 = math.sqrt(2.0)


def _check_weighting(weighting) -> dict[str, float]:
    if weighting not in WEIGHTINGS:
        raise ValueError(
            f"weighting = {weighting!r} is not one of {sorted(WEIGHTINGS)} (ISO 2631-1)"
        )
    return WEIGHTINGS[weighting]


def iso2631_response(f_hz, weighting: str = "Wk"):
    """Complex frequency response `H(j 2 pi f)` of an ISO 2631-1 weighting.

    Args:
        f_hz: frequencies, Hz, any shape (>= 0; `H(0) = 0` from the high-pass).
        weighting: one of `WEIGHTINGS` ("Wk", "We", "Wd", "Wc", "Wj").

    Returns:
        Complex array of the shape of `f_hz`; `abs(...)` is the weighting factor.

    Example:
        >>> import jaxhump
        >>> round(float(abs(jaxhump.iso2631_response(1.0, "Wk"))), 3)
        0.482
    """
    c = _check_weighting(weighting)
    p = 2j * jnp.pi * jnp.asarray(f_hz, dtype=float)
    w = {k: 2.0 * jnp.pi * v for k, v in c.items() if k.startswith("f")}
    # Written in the powers of p (not of 1/p) so that p = 0 is a regular point.
    h = p * p / (p * p + _SQRT2 * w["f1"] * p + w["f1"] ** 2)
    h = h / (1.0 + _SQRT2 * p / w["f2"] + (p / w["f2"]) ** 2)
    if "f4" in c:
        h = h * (1.0 + p / w["f3"]) / (1.0 + p / (c["Q4"] * w["f4"]) + (p / w["f4"]) ** 2)
    if "f5" in c:
        num = 1.0 + p / (c["Q5"] * w["f5"]) + (p / w["f5"]) ** 2
        den = 1.0 + p / (c["Q6"] * w["f6"]) + (p / w["f6"]) ** 2
        h = h * num / den * (w["f5"] / w["f6"]) ** 2
    return h


def _check_dt(dt) -> float:
    if is_traced(dt):
        raise ValueError(
            "dt must be a concrete number (it sets the FFT length), not a traced value"
        )
    check_real("dt", dt, lo=0.0, lo_open=True, unit="s")
    return float(dt)


def _as_signal(signal) -> Array:
    x = jnp.asarray(signal, dtype=float)
    if x.ndim == 0 or x.shape[-1] < 2:
        raise ValueError(
            f"signal must have at least 2 samples along its last axis, got shape {x.shape}"
        )
    if not is_traced(x):
        check_real("signal", np.asarray(x))
    return x


def iso2631_weighting(signal, dt: float, weighting: str = "Wk") -> Float[Array, "... n"]:
    """The ISO 2631-1 frequency-weighted signal (analog weighting applied exactly by FFT).

    The filter starts at rest at the first sample (the signal is taken as zero before it).
    Differentiable with respect to `signal`; works under `jit`/`vmap` (with `dt` static).

    Args:
        signal: acceleration samples, m/s^2 (rad/s^2 for We), shape (..., n), sampled
            every `dt`; the last axis is time.
        dt: sample spacing, s (a Python number).
        weighting: "Wk" (vertical, default), "We" (rotational), "Wd", "Wc" or "Wj".

    Returns:
        The weighted signal, same shape and unit as `signal`.

    Example:
        >>> import jax.numpy as jnp, jaxhump
        >>> t = jnp.arange(0.0, 30.0, 1e-3)
        >>> a_w = jaxhump.iso2631_weighting(jnp.sin(2 * jnp.pi * 5.0 * t), 1e-3)
        >>> round(float(jnp.max(jnp.abs(a_w[-2000:]))), 2)  # |Wk(5 Hz)|
        1.04
    """
    dt = _check_dt(dt)
    _check_weighting(weighting)
    x = _as_signal(signal)
    n = x.shape[-1]
    n_fft = 1 << (n + math.ceil(_TAIL_S / dt) - 1).bit_length()
    spectrum = jnp.fft.rfft(x, n=n_fft, axis=-1)
    h = iso2631_response(np.fft.rfftfreq(n_fft, d=dt), weighting)
    return jnp.fft.irfft(spectrum * h, n=n_fft, axis=-1)[..., :n]


def _weights(where, shape):
    """`where` as float weights of the signal's shape; a concrete empty window is refused.

    A window that selects no sample would make the r.m.s. 0 / 0 (NaN), the VDV and MTVV 0:
    a number for a ride that was never measured. When `where` is concrete that is refused
    here; a traced `where` (under `jit`/`vmap`) cannot be inspected, and the r.m.s. of an
    empty window is then NaN, never a number that looks like a ride.
    """
    if where is None:
        return None
    w = jnp.asarray(where, dtype=float)
    if w.ndim == 0 or w.shape != tuple(shape[len(shape) - w.ndim:]):
        raise ValueError(f"where must have the signal's shape {shape} (or its trailing part), "
                         f"got {w.shape}")
    if not is_traced(where):
        wn = np.asarray(where, dtype=float)
        check_real("where", wn, lo=0.0)
        total = wn.sum(axis=-1)
        if np.any(total <= 0.0):
            row = np.unravel_index(int(np.argmax(total <= 0.0)), total.shape)
            at = f" at batch index {tuple(int(i) for i in row)}" if total.ndim else ""
            raise ValueError(
                f"where selects no sample{at} (all {wn.shape[-1]} entries are False or 0): "
                f"the metric of an empty window is undefined; select at least one sample"
            )
    return jnp.broadcast_to(w, shape)


def _safe_root(x, power: float):
    # x**power with a finite gradient at x = 0 (a zero signal has zero r.m.s. and zero slope).
    # A NaN (a non-finite signal under jit, or an empty window's 0 / 0) stays NaN, not 0.
    pos = x > 0.0
    return jnp.where(pos, jnp.where(pos, x, 1.0) ** power, jnp.where(x == 0.0, 0.0, jnp.nan))


def rms(signal, *, where=None) -> Float[Array, "..."]:
    """Root mean square over the last axis: `sqrt(mean(x^2))`.

    Args:
        signal: samples, shape (..., n).
        where: optional weights or mask of shape (n,) or (..., n) (1 inside the window, 0
            outside); the r.m.s. is taken over the samples it selects.

    Returns:
        Shape (...), the unit of `signal`.

    Raises:
        ValueError: a concrete `where` that selects no sample (an empty window). Under
            `jit` an empty window gives NaN, as does a non-finite signal.

    Example:
        >>> import jax.numpy as jnp, jaxhump
        >>> t = jnp.linspace(0.0, 1.0, 1000, endpoint=False)
        >>> round(float(jaxhump.rms(2.0 * jnp.sin(2 * jnp.pi * 5 * t))), 4)  # 2 / sqrt 2
        1.4142
    """
    x = _as_signal(signal)
    w = _weights(where, x.shape)
    if w is None:
        return _safe_root(jnp.mean(x * x, axis=-1), 0.5)
    return _safe_root(jnp.sum(w * x * x, axis=-1) / jnp.sum(w, axis=-1), 0.5)


def _maybe_weight(signal, dt, weighting):
    if weighting is None:
        return _as_signal(signal)
    return iso2631_weighting(signal, dt, weighting)


def weighted_rms(signal, dt: float, weighting: str = "Wk", *, where=None) -> Float[Array, "..."]:
    """Frequency-weighted r.m.s. acceleration `a_w` of ISO 2631-1 (eq. 1).

    The weighting runs over the whole record (its history counts); `where` then picks the
    samples the mean is taken over.

    Args:
        signal: acceleration, m/s^2, shape (..., n), sampled every `dt` s.
        dt: sample spacing, s.
        weighting: "Wk" (vertical, default), "We", "Wd", "Wc", "Wj".
        where: optional window mask/weights, shape (n,) or (..., n); a concrete window
            that selects no sample is refused (`ValueError`), a traced one gives NaN.

    Returns:
        `a_w`, m/s^2, shape (...).

    Example:
        >>> import jax.numpy as jnp, jaxhump
        >>> t = jnp.arange(0.0, 30.0, 1e-3)
        >>> x = jnp.sin(2 * jnp.pi * 1.0 * t)
        >>> round(float(jaxhump.weighted_rms(x, 1e-3, where=t > 15.0)), 3)  # 0.482 / sqrt 2
        0.341
    """
    _weights(where, jnp.shape(signal))  # an empty window is refused before the FFT
    return rms(iso2631_weighting(signal, dt, weighting), where=where)


def running_rms(signal, dt: float, tau: float = 1.0) -> Float[Array, "... n"]:
    """Running r.m.s. with linear integration over the last `tau` seconds (ISO 2631-1 eq. 2).

    `a(t) = sqrt(1/tau * integral_{t - tau}^{t} x^2 dt')`; before the record the signal is
    taken as zero (a vehicle at rest), so the first `tau` seconds ramp up. Apply
    `iso2631_weighting` first for the standard's weighted running r.m.s.

    Args:
        signal: samples, shape (..., n), sampled every `dt` s.
        dt: sample spacing, s.
        tau: integration time, s (ISO 2631-1 recommends 1 s).

    Returns:
        Shape (..., n), the unit of `signal`.

    Example:
        >>> import jax.numpy as jnp, jaxhump
        >>> x = jnp.ones(3000)
        >>> float(jaxhump.running_rms(x, 1e-3)[-1])
        1.0
    """
    dt = _check_dt(dt)
    check_real("tau", tau, lo=0.0, lo_open=True, unit="s")
    x = _as_signal(signal)
    m = max(round(float(tau) / dt), 1)
    energy = jnp.cumsum(x * x, axis=-1) * dt
    pad = jnp.zeros(x.shape[:-1] + (m,), dtype=float)
    energy_lag = jnp.concatenate([pad, energy], axis=-1)[..., : x.shape[-1]]
    return _safe_root(jnp.maximum(energy - energy_lag, 0.0) / (m * dt), 0.5)


def mtvv(signal, dt: float, weighting: str | None = "Wk", *, tau: float = 1.0,
         where=None) -> Float[Array, "..."]:
    """Maximum transient vibration value: the largest weighted running r.m.s. (ISO 2631-1 6.3.1).

    Args:
        signal: acceleration, m/s^2, shape (..., n), sampled every `dt` s.
        dt: sample spacing, s.
        weighting: ISO weighting applied first, or None for the raw signal.
        tau: running r.m.s. integration time, s (1 s in the standard).
        where: optional mask of the samples over which the maximum is taken; a concrete
            mask that selects no sample is refused (`ValueError`).

    Returns:
        MTVV, m/s^2, shape (...).

    Example:
        >>> import jax.numpy as jnp, jaxhump
        >>> round(float(jaxhump.mtvv(jnp.ones(3000), 1e-3, weighting=None)), 6)
        1.0
    """
    _weights(where, jnp.shape(signal))  # an empty window is refused before any work
    run = running_rms(_maybe_weight(signal, dt, weighting), dt, tau)
    if where is not None:
        run = jnp.where(_weights(where, run.shape) > 0.0, run, 0.0)
    return jnp.max(run, axis=-1)


def vdv(signal, dt: float, weighting: str | None = "Wk", *, where=None) -> Float[Array, "..."]:
    """Fourth-power vibration dose value `(integral a_w^4 dt)^(1/4)` (ISO 2631-1 6.3.2, eq. 5).

    Args:
        signal: acceleration, m/s^2, shape (..., n), sampled every `dt` s.
        dt: sample spacing, s.
        weighting: ISO weighting applied first (default "Wk"), or None.
        where: optional mask/weights of the samples integrated over; a concrete mask
            that selects no sample is refused (`ValueError`).

    Returns:
        VDV, m/s^1.75, shape (...).

    Example:
        >>> import jax.numpy as jnp, jaxhump
        >>> t = jnp.arange(0.0, 8.0, 1e-3)  # a unit sine for 8 s: VDV = (3 * 8 / 8)**0.25
        >>> round(float(jaxhump.vdv(jnp.sin(2 * jnp.pi * 2 * t), 1e-3, weighting=None)), 4)
        1.3161
    """
    dt = _check_dt(dt)
    _weights(where, jnp.shape(signal))  # an empty window is refused before any work
    x = _maybe_weight(signal, dt, weighting)
    x4 = x**4
    if where is not None:
        x4 = x4 * _weights(where, x.shape)
    return _safe_root(jnp.sum(x4, axis=-1) * dt, 0.25)


def crest_factor(signal, dt: float, weighting: str | None = "Wk", *,
                 where=None) -> Float[Array, "..."]:
    """Crest factor: peak |a_w| over r.m.s. a_w (ISO 2631-1 6.2.1).

    Above 9 the standard's basic r.m.s. method underestimates shocks; use VDV or MTVV then.

    Args:
        signal: acceleration, m/s^2, shape (..., n), sampled every `dt` s.
        dt: sample spacing, s.
        weighting: ISO weighting applied first (default "Wk"), or None.
        where: optional window mask; a concrete mask that selects no sample is refused
            (`ValueError`).

    Returns:
        Dimensionless, shape (...).

    Example:
        >>> import jax.numpy as jnp, jaxhump
        >>> t = jnp.linspace(0.0, 1.0, 1000, endpoint=False)
        >>> round(float(jaxhump.crest_factor(jnp.sin(2 * jnp.pi * 5 * t), 1e-3, None)), 4)
        1.4142
    """
    dt = _check_dt(dt)
    _weights(where, jnp.shape(signal))  # an empty window is refused before any work
    x = _maybe_weight(signal, dt, weighting)
    peak = jnp.abs(x)
    if where is not None:
        peak = jnp.where(_weights(where, x.shape) > 0.0, peak, 0.0)
    return jnp.max(peak, axis=-1) / rms(x, where=where)


#: ISO 2631-1 Annex C comfort reactions in public transport: (label, low, high) in m/s^2,
#: as printed (the ranges overlap).
COMFORT_SCALE = (
    ("not uncomfortable", 0.0, 0.315),
    ("a little uncomfortable", 0.315, 0.63),
    ("fairly uncomfortable", 0.5, 1.0),
    ("uncomfortable", 0.8, 1.6),
    ("very uncomfortable", 1.25, 2.5),
    ("extremely uncomfortable", 2.0, math.inf),
)


def _label_edges(overlap: str) -> list[float]:
    edges = []
    for (_, _, hi_prev), (_, lo, _) in itertools.pairwise(COMFORT_SCALE):
        if overlap == "midpoint":
            edges.append(math.sqrt(lo * hi_prev) if lo < hi_prev else lo)
        elif overlap == "milder":
            edges.append(hi_prev)
        elif overlap == "harsher":
            edges.append(lo)
        else:
            raise ValueError(
                f"overlap = {overlap!r} is not one of 'midpoint', 'milder', 'harsher'"
            )
    return edges


def comfort_label(a_w_rms, overlap: str = "midpoint") -> str:
    """The ISO 2631-1 Annex C comfort reaction for a weighted r.m.s. acceleration.

    The standard's ranges overlap (0.5-0.63, 0.8-1.0, 1.25-1.6, 2.0-2.5 m/s^2) because
    reactions there depend on the passenger and the trip. A label needs one boundary per
    overlap; `overlap` says which:

    - "midpoint" (default): the geometric middle of the overlap (the scale is logarithmic,
      steps of about 2 dB), i.e. boundaries 0.315, 0.561, 0.894, 1.414, 2.236 m/s^2.
    - "milder": the milder reaction holds through the overlap: 0.315, 0.63, 1.0, 1.6, 2.5.
    - "harsher": the harsher one holds from the overlap's start: 0.315, 0.5, 0.8, 1.25, 2.0.

    A value exactly on a boundary gets the harsher label ("less than 0.315 m/s^2" is "not
    uncomfortable", so 0.315 is "a little uncomfortable").

    Args:
        a_w_rms: weighted r.m.s. acceleration (usually Wk, or the vector sum), m/s^2, >= 0.
        overlap: "midpoint", "milder" or "harsher".

    Returns:
        The label.

    Example:
        >>> import jaxhump
        >>> jaxhump.comfort_label(0.4)
        'a little uncomfortable'
    """
    check_real("a_w_rms", a_w_rms, lo=0.0, unit="m/s^2")
    a = float(a_w_rms)
    label = COMFORT_SCALE[0][0]
    for edge, (name, _, _) in zip(_label_edges(overlap), COMFORT_SCALE[1:]):
        if a >= edge:
            label = name
    return label
