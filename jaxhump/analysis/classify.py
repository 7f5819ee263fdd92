"""Classification of a steady motion: periodic, quasi-periodic, chaotic or not settled.

The decision, for the Poincare points `P` (`n_points` states, one per forcing period, in
time order) of one response, in this order:

1. **Periodic with period p** (in forcing periods) when the second half of the points
   repeats after `p` points: the points `P[i], P[i + p], P[i + 2p], ...` of every
   residue class lie within `rtol * scale + atol` of each other (peak to peak) in every
   state coordinate, with `p` the smallest such in `1..max_period` (and at most a
   quarter of the points). A transient that has died out within the tolerance by the
   second half does not stop a periodic label. If some shorter period misses by less
   than a factor 3, the motion is "not settled" instead: a transient at the tolerance's
   level can fit a long period by chance.
   `scale` is per state coordinate, best the size of each state's oscillation (its
   r.m.s. over the continuous response); by default the r.m.s. of the last quarter of
   the points about the state's origin (for a scan, over all speeds), so that `rtol`
   is relative to the orbit's size and hardly changed by a transient. A coordinate
   whose Poincare value lies near 0 then gets a strict tolerance: give `scale`.
2. **Not settled** (still transient) when the first and second halves of the points
   differ in their statistics: with each coordinate divided by its scale over all
   points, the change of the mean (r.m.s. over coordinates) or of the spread (r.m.s.
   distance from the mean) between the halves exceeds `drift_tol` times the larger
   spread. A lightly damped mode decaying onto a periodic orbit, a slow drift, or a
   growing oscillation all trip it; an attractor sampled well does not. Sampling noise
   of the halves' statistics is about `sqrt(4 / n_points)` and more for a chaotic band
   that wanders (Lorenz's two lobes give drifts up to about 0.17 over 760 points), so
   use some hundreds of points; a largest Lyapunov exponent above its threshold (step 3)
   overrides this test, since a chaotic band's wandering is not a transient.
   When the points approach a period-p orbit (the residual of step 1 for that `p`
   above 1 and halving or better from the third to the last quarter), the rate and
   the number of periods still needed are reported (`approach_period`, `shrink_rate`,
   `settling_periods`).
3. Otherwise the points fill a set: **chaotic**, **quasi-periodic** or a transient.
   - With Lyapunov exponents: chaotic when the largest exceeds the threshold
     `max(lyapunov_floor, n_sigma * lyapunov_error)` (1/s), quasi-periodic when it is
     within the threshold of 0. Below `-threshold`, the answer depends on the forcing:
     under a single periodic forcing (`forcing="periodic"`, the hump road with an
     integer `sigma`) a torus born in the dynamics has a zero largest exponent, so a
     non-repeating motion that contracts is a transient onto a periodic orbit: "not
     settled". Under a forcing with incommensurate frequencies
     (`forcing="quasi-periodic"`) the torus the forcing imposes contracts: quasi-periodic.
   - Without them, the spectrum decides: a line spectrum (quasi-periodic) puts 90 %
     of its power into few frequency bins, a broadband one (chaotic) into many. The
     *spectral occupancy* is the fraction of the bins (0 Hz excluded) needed to hold
     90 % of the power; above `occupancy_tol` it is broadband. The spectrum is the
     one given (`spectrum = (freqs, psd)` of a continuous response), or else the
     periodogram (Hann window) of the Poincare sequence itself, where quasi-periodic
     motion shows lines at its rotation number and chaos a continuum. This test is
     weaker than the Lyapunov one (a slowly decaying spiral also gives lines): give
     exponents where you can.

With a spectrum and the forcing frequency, the *commensurate fraction* (the share of
power within two bins of the multiples of `forcing_frequency / max(period, 1)`) is
reported too: near 1 for periodic motion, lower for incommensurate lines or a continuum.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..core.validation import check_int, check_real

__all__ = ["LABELS", "MotionClass", "ScanClassification", "classify_motion", "classify_scan",
           "motion_regions"]

#: The classes of motion, in the order of the table above.
LABELS = ("periodic", "quasi-periodic", "chaotic", "not settled")


@dataclasses.dataclass(frozen=True)
class MotionClass:
    """The class of one motion and the numbers that decided it.

    Attributes:
        label: "periodic", "quasi-periodic", "chaotic" or "not settled".
        period: period in forcing periods for "periodic", 0 otherwise.
        periodicity_residual: smallest over `p` of the largest spread of a residue class
            mod `p`, over `rtol * scale + atol`, in the second half; <= 1 is periodic.
        approach_period: for a motion converging onto a periodic orbit, its period: the
            smallest `p` whose repeat residual is above tolerance and shrinks (by more
            than half from the third to the last quarter of the points); the period for
            "periodic"; 0 otherwise.
        shrink_rate: the rate at which that residual shrinks, per forcing period (times
            the forcing frequency it estimates the largest Lyapunov exponent), NaN if none.
        settling_periods: forcing periods after the last point until that residual falls
            below the tolerance, at that rate (NaN if none): how much longer to run.
        drift: change between the halves' statistics relative to the spread (step 2).
        lyapunov_max: the largest Lyapunov exponent given, 1/s (NaN if none).
        lyapunov_threshold: the exponent above which the motion counts as chaotic, 1/s.
        spectral_occupancy: fraction of frequency bins holding 90 % of the power.
        commensurate_fraction: share of the given spectrum's power at multiples of the
            forcing frequency over the period (NaN without spectrum and forcing).
        n_points: number of Poincare points.
        reason: one sentence saying why.
    """

    label: str
    period: int
    periodicity_residual: float
    approach_period: int
    shrink_rate: float
    settling_periods: float
    drift: float
    lyapunov_max: float
    lyapunov_threshold: float
    spectral_occupancy: float
    commensurate_fraction: float
    n_points: int
    reason: str


@dataclasses.dataclass(frozen=True)
class ScanClassification:
    """The classes of motion over a scan (`classify_scan`).

    Attributes:
        labels: class of each motion, shape (n_speed,), str.
        periods: period in forcing periods where periodic (else 0), shape (n_speed,), int.
        details: the diagnostic arrays over speed (see `classify_scan`), or None.

    Unpacks as `labels, periods`, whether or not `details` is filled.
    """

    labels: np.ndarray
    periods: np.ndarray
    details: dict | None = None

    def __iter__(self):
        return iter((self.labels, self.periods))


def _occupancy(power, fraction: float = 0.9):
    """Fraction of the bins (last axis, first bin excluded) holding `fraction` of the power."""
    p = np.asarray(power, dtype=float)[..., 1:]
    total = p.sum(axis=-1, keepdims=True)
    ordered = -np.sort(-p, axis=-1)
    cum = np.cumsum(ordered, axis=-1)
    need = (cum < fraction * total).sum(axis=-1) + 1
    occ = need / p.shape[-1]
    return np.where(total[..., 0] > 0.0, occ, 0.0)


def _poincare_periodogram(points):
    """Summed periodogram (Hann) of each Poincare coordinate, normalised, (B, N // 2 + 1)."""
    z = points - points.mean(axis=1, keepdims=True)
    s = np.sqrt((z**2).mean(axis=1, keepdims=True))
    z = z / np.where(s > 0.0, s, 1.0)
    n = points.shape[1]
    w = 0.5 - 0.5 * np.cos(2.0 * np.pi * np.arange(n) / n)
    return (np.abs(np.fft.rfft(z * w[None, :, None], axis=1)) ** 2).sum(axis=2)


@dataclasses.dataclass(frozen=True)
class _Options:
    """The thresholds of the decision (see the module docstring), checked once."""

    rtol: float = 1e-3
    atol: float = 1e-12
    max_period: int = 16
    drift_tol: float = 0.2
    lyapunov_floor: float = 0.01
    n_sigma: float = 3.0
    occupancy_tol: float = 0.1
    forcing: str = "periodic"

    def __post_init__(self):
        if self.forcing not in ("periodic", "quasi-periodic"):
            raise ValueError(
                f"forcing = {self.forcing!r} is not one of 'periodic', 'quasi-periodic'"
            )
        check_real("rtol", self.rtol, lo=0.0, lo_open=True)
        check_real("atol", self.atol, lo=0.0)
        check_int("max_period", self.max_period, 1)
        check_real("drift_tol", self.drift_tol, lo=0.0, lo_open=True)
        check_real("lyapunov_floor", self.lyapunov_floor, lo=0.0, unit="1/s")
        check_real("n_sigma", self.n_sigma, lo=0.0)
        check_real("occupancy_tol", self.occupancy_tol, lo=0.0, hi=1.0, lo_open=True)


def _as_points(poincare, batched: bool) -> np.ndarray:
    p = np.asarray(poincare, dtype=float)
    if p.ndim == 1 and not batched:
        p = p[:, None]
    want = "(n_speed, n_point, n_state)" if batched else "(n_point, n_state)"
    if p.ndim != (3 if batched else 2):
        raise ValueError(f"poincare must have shape {want}, got shape {np.shape(poincare)}")
    if p.shape[-2] < 8:
        raise ValueError(
            f"poincare holds {p.shape[-2]} points per motion; at least 8 are needed "
            f"(some hundreds for a reliable class)"
        )
    if not np.all(np.isfinite(p)):
        bad = np.argwhere(~np.isfinite(p))[0]
        where = f" at speed index {bad[0]}" if batched else ""
        raise ValueError(f"poincare holds non-finite values{where} (a failed run?)")
    return p


def _as_scale(scale, points) -> np.ndarray | None:
    if scale is None:
        return None
    s = np.asarray(scale, dtype=float)
    if s.ndim > 1 or (s.ndim == 1 and s.shape[0] != points.shape[2]):
        raise ValueError(
            f"scale must be a scalar or have shape (n_state,) = ({points.shape[2]},), "
            f"got shape {s.shape}"
        )
    check_real("scale", s, lo=0.0)
    return s


def _as_lyapunov(value, n_batch: int, name: str) -> np.ndarray | None:
    if value is None:
        return None
    lam = np.asarray(value, dtype=float)
    if lam.ndim == 0:
        lam = lam[None]
    if lam.ndim == 1 and n_batch > 1:
        lam = lam[:, None]
    if lam.ndim == 1:
        lam = lam[None, :]
    if lam.ndim != 2 or lam.shape[0] != n_batch or lam.shape[1] < 1:
        raise ValueError(
            f"{name} must have shape (k,) for one motion or (n_speed, k) for a scan of "
            f"{n_batch}, got shape {np.shape(value)}"
        )
    check_real(name, lam)
    return lam


def _repeat_residual(part, p, tol):
    """Largest spread of a residue class mod `p` over `tol`, per motion (B,).

    The spread of every residue class i mod p, not just the step from i to i + p: a
    transient that turns nearly whole circles in p periods repeats from step to step, but
    its class still spreads over the whole stretch.
    """
    m = part.shape[1] // p
    classes = part[:, part.shape[1] - m * p:].reshape(part.shape[0], m, p, -1)
    return (np.ptp(classes, axis=1) / tol[:, None, :]).max(axis=(1, 2))


def _periodicity(second, tol, max_period):
    """Step 1: the smallest period that repeats, and whether it is borderline."""
    n_batch, n_h = second.shape[0], second.shape[1]
    period = np.zeros(n_batch, dtype=int)
    residual = np.full(n_batch, np.inf)
    for p in range(1, min(max_period, n_h // 2) + 1):
        r = _repeat_residual(second, p, tol)
        # A longer period is believed only when every shorter one misses clearly: a
        # transient at the tolerance's level can happen to fit p = 5 or 11 a little
        # better than p = 1.
        borderline = (period == 0) & (r <= 1.0) & (residual <= 3.0)
        period = np.where((period == 0) & (r <= 1.0) & ~borderline, p, period)
        period = np.where(borderline, -1, period)
        residual = np.minimum(residual, r)
    return np.maximum(period, 0), residual, period < 0


def _approach(second, tol, period, max_period):
    """A transient dying onto a period-p orbit: the residual of the true p shrinks
    geometrically, that of a p the orbit does not repeat after stays put."""
    n_batch, n_h = second.shape[0], second.shape[1]
    q = n_h // 2
    third, last = second[:, :q], second[:, q:]
    approach = np.where(period > 0, period, 0)
    rate = np.full(n_batch, np.nan)
    settling = np.full(n_batch, np.nan)
    for p in range(1, min(max_period, q // 2) + 1):
        r3, r4 = _repeat_residual(third, p, tol), _repeat_residual(last, p, tol)
        new = (approach == 0) & (r3 > 1.0) & (r4 < 0.5 * r3)
        approach = np.where(new, p, approach)
        per_period = np.log(np.where(new, r3, 1.0) / np.where(new, np.maximum(r4, 1e-300), 1.0)) / q
        rate = np.where(new, per_period, rate)
        left = np.log(np.maximum(r4, 1.0)) / np.where(new, per_period, 1.0) - last.shape[1]
        settling = np.where(new, np.maximum(left, 0.0), settling)
    return approach, rate, settling


def _drift(points, first, second, atol):
    """Step 2: change between the halves' mean and spread, relative to the spread."""
    scale = np.maximum(np.ptp(points, axis=1), np.sqrt((points**2).mean(axis=1))) + atol
    scale = np.where(scale > 0.0, scale, 1.0)[:, None, :]
    zf, zs = first / scale, second / scale
    mf, ms = zf.mean(axis=1), zs.mean(axis=1)
    spread_f = np.sqrt(((zf - mf[:, None]) ** 2).sum(axis=2).mean(axis=1))
    spread_s = np.sqrt(((zs - ms[:, None]) ** 2).sum(axis=2).mean(axis=1))
    shift = np.sqrt(((ms - mf) ** 2).sum(axis=1))
    denom = np.maximum(np.maximum(spread_f, spread_s), 1e-300)
    return np.maximum(np.abs(spread_s - spread_f), shift) / denom


def _lyapunov_threshold(lyapunov, lyapunov_error, n_batch, opts: _Options):
    """Step 3's largest exponent and the threshold it must clear (NaN without exponents)."""
    lam_max = np.full(n_batch, np.nan)
    lam_thr = np.full(n_batch, np.nan)
    if lyapunov is not None:
        lam_max = lyapunov[:, 0]
        err = 0.0 if lyapunov_error is None else lyapunov_error[:, 0]
        lam_thr = np.maximum(opts.lyapunov_floor, opts.n_sigma * np.abs(err)) * np.ones(n_batch)
    return lam_max, lam_thr


def _decide(b, d, has_lyapunov: bool, opts: _Options):
    """The label and its reason for motion `b`, from the diagnostics `d` (steps 1-3)."""
    lam_max, lam_thr = d["lyapunov_max"][b], d["lyapunov_threshold"][b]
    if d["period"][b] > 0:
        return "periodic", (
            f"the second half of the points repeats every {d['period'][b]} forcing "
            f"period(s) within the tolerance (residual {d['periodicity_residual'][b]:.3g} <= 1)")
    if d["borderline"][b]:
        return "not settled", (
            f"the points repeat within the tolerance only for a longer period while shorter "
            f"ones miss narrowly (residual {d['periodicity_residual'][b]:.3g}): a transient at "
            f"the tolerance's level")
    if d["drift"][b] > opts.drift_tol and not (has_lyapunov and lam_max > lam_thr):
        reason = (f"the halves of the Poincare points differ (drift {d['drift'][b]:.3g} > "
                  f"{opts.drift_tol:g}): the motion is still transient")
        if d["approach_period"][b] > 0:
            reason += (f"; it is approaching an orbit of period {d['approach_period'][b]}, "
                       f"whose repeat residual shrinks by {d['shrink_rate'][b]:.3g} per forcing "
                       f"period and reaches the tolerance about {d['settling_periods'][b]:.0f} "
                       f"forcing periods after the last point")
        return "not settled", reason
    if has_lyapunov and opts.forcing == "periodic" and lam_max < -lam_thr:
        return "not settled", (
            f"not periodic, yet the largest Lyapunov exponent {lam_max:.4g} 1/s is below "
            f"-{lam_thr:.3g} 1/s: under one periodic forcing, a contracting motion that does "
            f"not repeat is still a transient onto a periodic orbit")
    if has_lyapunov:
        chaotic = lam_max > lam_thr
        return ("chaotic" if chaotic else "quasi-periodic"), (
            f"not periodic, settled, and the largest Lyapunov exponent {lam_max:.4g} 1/s is "
            f"{'above' if chaotic else 'not above'} the threshold {lam_thr:.3g} 1/s")
    occupancy = d["spectral_occupancy"][b]
    chaotic = occupancy > opts.occupancy_tol
    return ("chaotic" if chaotic else "quasi-periodic"), (
        f"not periodic, settled, and the spectrum is "
        f"{'broadband' if chaotic else 'a line spectrum'} (occupancy {occupancy:.3g} "
        f"{'>' if chaotic else '<='} {opts.occupancy_tol:g})")


def _classify(points, lyapunov, lyapunov_error, occupancy_given, opts: _Options, scale=None):
    """Vectorised over the leading axis. Returns labels, periods and the diagnostics."""
    n_batch, n_points, _ = points.shape
    half = n_points // 2
    first, second = points[:, :half], points[:, half:]
    if scale is None:
        # The orbit's size from its most settled stretch, the last quarter, so that the
        # tolerance hardly depends on how much transient the window holds.
        scale = np.sqrt((second[:, second.shape[1] // 2:] ** 2).mean(axis=1))
    tol = opts.rtol * np.broadcast_to(scale, (n_batch, points.shape[2])) + opts.atol
    tol = np.where(tol > 0.0, tol, np.finfo(float).tiny)
    period, residual, borderline = _periodicity(second, tol, opts.max_period)
    approach, rate, settling = _approach(second, tol, period, opts.max_period)
    occupancy = occupancy_given
    if occupancy is None:
        occupancy = _occupancy(_poincare_periodogram(points))
    lam_max, lam_thr = _lyapunov_threshold(lyapunov, lyapunov_error, n_batch, opts)
    diag = {
        "periodicity_residual": residual, "approach_period": approach, "shrink_rate": rate,
        "settling_periods": settling, "drift": _drift(points, first, second, opts.atol),
        "lyapunov_max": lam_max, "lyapunov_threshold": lam_thr,
        "spectral_occupancy": np.asarray(occupancy, dtype=float),
    }
    steps = dict(diag, period=period, borderline=borderline)
    labels = np.empty(n_batch, dtype=object)
    reasons = np.empty(n_batch, dtype=object)
    for b in range(n_batch):
        labels[b], reasons[b] = _decide(b, steps, lyapunov is not None, opts)
    return labels, period, dict(diag, reason=reasons)


def classify_motion(
    poincare,
    *,
    lyapunov=None,
    lyapunov_error=None,
    spectrum=None,
    forcing_frequency: float | None = None,
    forcing: str = "periodic",
    rtol: float = 1e-3,
    atol: float = 1e-12,
    scale=None,
    max_period: int = 16,
    drift_tol: float = 0.2,
    lyapunov_floor: float = 0.01,
    n_sigma: float = 3.0,
    occupancy_tol: float = 0.1,
) -> MotionClass:
    """Classify one motion from its Poincare points (and its exponents or spectrum).

    The decision rules and thresholds are in the module docstring of `jaxhump.analysis.classify`
    (periodic first, then not settled, then chaotic vs quasi-periodic).

    Args:
        poincare: Poincare points, one per forcing period, in time order, shape
            (n_points, n_state) (or (n_points,)); n_points >= 8, some hundreds advised.
        lyapunov: Lyapunov exponents, 1/s, largest first, shape (k,), e.g. from
            `lyapunov_exponents`.
        lyapunov_error: their standard errors, 1/s, shape (k,) (`LyapunovResult.stderr`).
        spectrum: `(freqs_hz, psd)` of a continuous response, e.g. from `power_spectrum`.
        forcing_frequency: forcing frequency, Hz (`1 / T`), for the commensurate fraction.
        forcing: "periodic" (default: one forcing period, as the hump road) or
            "quasi-periodic" (incommensurate forcing frequencies); see step 3.
        rtol, atol: repeat tolerance, relative to `scale` and absolute (state units).
        scale: size of each state coordinate, state units, shape (n_state,) or scalar;
            default the r.m.s. of the last quarter of the points.
        max_period: largest period looked for, in forcing periods.
        drift_tol: largest change between the halves' statistics of a settled motion.
        lyapunov_floor: smallest exponent counted as positive, 1/s.
        n_sigma: how many standard errors the exponent must clear.
        occupancy_tol: largest spectral occupancy of a line spectrum.

    Returns:
        `MotionClass`.

    Example:
        >>> import numpy as np, jaxhump
        >>> pts = np.tile([[1.0, 0.0], [-1.0, 0.5]], (50, 1))  # period 2
        >>> c = jaxhump.classify_motion(pts)
        >>> c.label, c.period
        ('periodic', 2)
    """
    opts = _Options(rtol=rtol, atol=atol, max_period=max_period, drift_tol=drift_tol,
                    lyapunov_floor=lyapunov_floor, n_sigma=n_sigma,
                    occupancy_tol=occupancy_tol, forcing=forcing)
    points = _as_points(poincare, batched=False)[None]
    lam = _as_lyapunov(lyapunov, 1, "lyapunov")
    lam_err = _as_lyapunov(lyapunov_error, 1, "lyapunov_error")
    if lam_err is not None and lam is None:
        raise ValueError("lyapunov_error was given without lyapunov")
    occ = None
    commensurate = float("nan")
    if spectrum is not None:
        freqs, psd = _check_spectrum(spectrum)
        occ = _occupancy(psd[None])
    if forcing_frequency is not None:
        check_real("forcing_frequency", forcing_frequency, lo=0.0, lo_open=True, unit="Hz")
    labels, periods, diag = _classify(points, lam, lam_err, occ, opts, _as_scale(scale, points))
    if spectrum is not None and forcing_frequency is not None:
        commensurate = _commensurate(freqs, psd, float(forcing_frequency) / max(int(periods[0]), 1))
    return MotionClass(
        label=str(labels[0]), period=int(periods[0]),
        periodicity_residual=float(diag["periodicity_residual"][0]),
        approach_period=int(diag["approach_period"][0]),
        shrink_rate=float(diag["shrink_rate"][0]),
        settling_periods=float(diag["settling_periods"][0]), drift=float(diag["drift"][0]),
        lyapunov_max=float(diag["lyapunov_max"][0]),
        lyapunov_threshold=float(diag["lyapunov_threshold"][0]),
        spectral_occupancy=float(diag["spectral_occupancy"][0]),
        commensurate_fraction=commensurate, n_points=int(points.shape[1]),
        reason=str(diag["reason"][0]),
    )


def _check_spectrum(spectrum):
    try:
        freqs, psd = spectrum
    except (TypeError, ValueError):
        raise ValueError(
            "spectrum must be a pair (freqs_hz, psd), as power_spectrum returns"
        ) from None
    freqs, psd = np.asarray(freqs, dtype=float), np.asarray(psd, dtype=float)
    if freqs.ndim != 1 or psd.shape != freqs.shape or freqs.shape[0] < 3:
        raise ValueError(
            f"spectrum must be (freqs, psd) of equal 1-D shapes with at least 3 bins, got "
            f"{freqs.shape} and {psd.shape}"
        )
    check_real("spectrum freqs", freqs, lo=0.0, unit="Hz")
    check_real("spectrum psd", psd, lo=0.0)
    return freqs, psd


def _commensurate(freqs, psd, base_hz: float) -> float:
    df = freqs[1] - freqs[0]
    harmonic = np.round(freqs / base_hz)
    near = (harmonic >= 1) & (np.abs(freqs - harmonic * base_hz) <= 2.0 * df)
    total = psd[1:].sum()
    return float(psd[1:][near[1:]].sum() / total) if total > 0 else float("nan")


def classify_scan(
    poincare,
    lyapunov=None,
    *,
    lyapunov_error=None,
    forcing: str = "periodic",
    rtol: float = 1e-3,
    atol: float = 1e-12,
    scale=None,
    max_period: int = 16,
    drift_tol: float = 0.2,
    lyapunov_floor: float = 0.01,
    n_sigma: float = 3.0,
    occupancy_tol: float = 0.1,
    return_details: bool = False,
):
    """Classify the motion at every speed of a scan (the rules of `classify_motion`).

    Args:
        poincare: Poincare points, shape (n_speed, n_point, n_state).
        lyapunov: exponents, 1/s, shape (n_speed, k) or (n_speed,); optional.
        lyapunov_error: their standard errors, same shape; optional.
        scale: size of each state coordinate, shape (n_state,); default the r.m.s. over
            all speeds of the last quarter of the points, one tolerance for the scan.
        forcing, rtol, atol, max_period, drift_tol, lyapunov_floor, n_sigma, occupancy_tol:
            as in `classify_motion`.
        return_details: fill `details` with the diagnostic arrays over speed
            (`periodicity_residual`, `approach_period`, `shrink_rate`, `settling_periods`,
            `drift`, `lyapunov_max`, `lyapunov_threshold`, `spectral_occupancy`, `reason`).

    Returns:
        `ScanClassification`: `labels` and `periods`, numpy arrays of shape (n_speed,), str
        and int (periods in forcing periods, 0 where not periodic), and `details` (None
        without `return_details`). It unpacks as `labels, periods = classify_scan(...)`.

    Example:
        >>> import numpy as np, jaxhump
        >>> pts = np.stack([np.ones((40, 2)), np.tile([[1.0], [2.0]], (20, 2))])
        >>> labels, periods = jaxhump.classify_scan(pts)
        >>> labels.tolist(), periods.tolist()
        (['periodic', 'periodic'], [1, 2])
    """
    opts = _Options(rtol=rtol, atol=atol, max_period=max_period, drift_tol=drift_tol,
                    lyapunov_floor=lyapunov_floor, n_sigma=n_sigma,
                    occupancy_tol=occupancy_tol, forcing=forcing)
    points = _as_points(poincare, batched=True)
    lam = _as_lyapunov(lyapunov, points.shape[0], "lyapunov")
    lam_err = _as_lyapunov(lyapunov_error, points.shape[0], "lyapunov_error")
    if lam_err is not None and lam is None:
        raise ValueError("lyapunov_error was given without lyapunov")
    if scale is None:
        # The last quarter, as for one motion, but over all speeds: one tolerance.
        n = points.shape[1]
        last = points[:, n // 2 + (n - n // 2) // 2:]
        scale = np.sqrt((last**2).mean(axis=(0, 1)))
    labels, periods, diag = _classify(points, lam, lam_err, None, opts, _as_scale(scale, points))
    return ScanClassification(labels=labels.astype(str), periods=periods,
                              details=diag if return_details else None)


def motion_regions(speeds_kmh, labels) -> list[tuple[str, float, float]]:
    """Contiguous speed regions of equal label.

    Args:
        speeds_kmh: scanned speeds, km/h, shape (n,), distinct (sorted here).
        labels: the label at each speed, shape (n,) (any strings, e.g. from
            `classify_scan`, or labels with the period folded in).

    Returns:
        `[(label, v_lo, v_hi), ...]` in order of speed, where `v_lo` and `v_hi` are the
        first and last scanned speeds (km/h) of each run of equal labels.

    Example:
        >>> import jaxhump
        >>> jaxhump.motion_regions([45.0, 45.2, 45.4], ["periodic", "periodic", "chaotic"])
        [('periodic', 45.0, 45.2), ('chaotic', 45.4, 45.4)]
    """
    v = np.asarray(speeds_kmh, dtype=float)
    lab = np.asarray(labels).astype(str)
    if v.ndim != 1 or v.shape[0] < 1:
        raise ValueError(f"speeds_kmh must be a non-empty 1-D array, got shape {v.shape}")
    if lab.shape != v.shape:
        raise ValueError(f"labels must have the shape of speeds_kmh {v.shape}, got {lab.shape}")
    check_real("speeds_kmh", v, lo=0.0, lo_open=True, unit="km/h")
    order = np.argsort(v, kind="stable")
    v, lab = v[order], lab[order]
    if np.any(np.diff(v) == 0.0):
        raise ValueError("speeds_kmh must be distinct")
    regions = []
    start = 0
    for i in range(1, v.shape[0] + 1):
        if i == v.shape[0] or lab[i] != lab[start]:
            regions.append((str(lab[start]), float(v[start]), float(v[i - 1])))
            start = i
    return regions
