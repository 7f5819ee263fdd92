"""Figures of the nonlinear dynamics: speed bifurcation diagrams (seed Figs. 3-4) and the
phase portrait / Poincare map / power spectrum panel of one speed (Figs. 5-7).

Figures are `matplotlib.figure.Figure` objects, not pyplot's: they leave the user's pyplot
state and backend alone, and importing this module does not import pyplot.
"""

from __future__ import annotations

import numpy as np

from ..model.vector_field import STATE_NAMES

__all__ = ["plot_bifurcation", "plot_motion_panel", "plot_trajectory_panel", "strobe_times"]

_UNITS = {"x_b": "m", "xdot_b": "m/s", "theta": "rad", "thetadot": "rad/s",
          "x_f": "m", "xdot_f": "m/s", "x_r": "m", "xdot_r": "m/s"}
_COLORS = {"periodic": "tab:green", "quasi-periodic": "tab:blue", "chaotic": "tab:red",
           "not settled": "0.6", "failed": "k"}


def plot_bifurcation(ds, state: str = "x_b", ax=None, shade: bool = True, title: str | None = None):
    """Speed bifurcation diagram: the Poincare points of one state against speed.

    Args:
        ds: a dataset from `scan_speeds` (or `load_scan`).
        state: one of `STATE_NAMES`.
        ax: matplotlib Axes to draw in (default: a new figure).
        shade: shade the speed regions of each class of motion when `ds` has `motion`.
        title: figure title (default from the scan's protocol).

    Returns:
        The matplotlib Figure.

    Example:
        >>> fig = jaxhump.plot_bifurcation(ds, "theta")  # doctest: +SKIP
        >>> fig.savefig("bifurcation_theta.png")  # doctest: +SKIP
    """
    names = [str(s) for s in ds.state.values] if "state" in ds.coords else list(STATE_NAMES)
    if state not in names:
        raise ValueError(f"state = {state!r} is not one of {names}")
    if ax is None:
        from matplotlib.figure import Figure

        fig = Figure(figsize=(8, 4.2))
        ax = fig.subplots()
    else:
        fig = ax.figure
    speeds = ds.speed.values
    pts = ds.poincare.sel(state=state).values
    vv = np.broadcast_to(speeds[:, None], pts.shape)
    ok = np.isfinite(pts)
    ax.plot(vv[ok], pts[ok], ",", color="k", alpha=0.8, rasterized=True)
    ax.scatter(vv[ok], pts[ok], s=0.6, c="k", lw=0, rasterized=True)
    if shade and "motion" in ds and speeds.size > 1:
        from ..analysis.classify import motion_regions

        half = 0.5 * float(np.min(np.diff(np.sort(speeds))))
        seen = set()
        for label, lo, hi in motion_regions(speeds, ds.motion.values):
            ax.axvspan(lo - half, hi + half, color=_COLORS.get(label, "0.8"), alpha=0.15, lw=0,
                       label=None if label in seen else label)
            seen.add(label)
        ax.legend(loc="upper left", fontsize=8, framealpha=0.8)
    ax.set_xlabel("speed v [km/h]")
    ax.set_ylabel(f"{state} at t = t_on + kT [{_UNITS.get(state, 'SI')}]")
    ax.set_xlim(speeds.min() - 0.2, speeds.max() + 0.2)
    ax.grid(alpha=0.3)
    if title is None:
        title = (f"Speed bifurcation diagram of {state}: t_end {ds.attrs.get('t_end', '?')} s, "
                 f"transient {ds.attrs.get('t_transient', '?')} s, x0 {ds.attrs.get('x0', '?')}")
    ax.set_title(title, fontsize=10)
    fig.tight_layout()
    return fig


def strobe_times(period: float, t_first: float, t_end: float, samples_per_period: int):
    """Save times `samples_per_period` per hump period from `t_first` to the last whole
    period before `t_end`, so that every multiple of the period is a save time. s, (n,)."""
    n_per = int(np.floor((t_end - t_first) / period + 1e-9))
    if n_per < 1:
        raise ValueError(
            f"the window [{t_first:g}, {t_end:g}] s holds no whole hump period ({period:g} s)"
        )
    k = np.arange(n_per * samples_per_period + 1) / samples_per_period
    return t_first + k * period


def plot_trajectory_panel(result, *, t_transient: float = 0.0, origin: float = 0.0,
                          nperseg: int | None = None, title: str | None = None, fig=None):
    """Phase portrait, Poincare map and power spectrum of one trajectory (Figs. 5-7).

    Args:
        result: a `SimulationResult` with uniformly spaced save times (as
            `plot_motion_panel` saves them).
        t_transient: time before which the trajectory is not shown, s.
        origin: time at which the road's phase is zero, s (the road's `t_on`).
        nperseg: Welch segment length in samples (default from `power_spectrum`).
        title: figure title.
        fig: a Figure to draw in (default: a new one).

    Returns:
        The matplotlib Figure.
    """
    from ..analysis.poincare import poincare_points, power_spectrum

    ts = np.asarray(result.ts)
    ys = np.asarray(result.ys)
    keep = ts >= t_transient - 1e-12
    ts, ys = ts[keep], ys[keep]
    if ts.size < 16:
        raise ValueError(f"the trajectory holds {ts.size} samples after t_transient; 16 needed")
    dts = np.diff(ts)
    if np.ptp(dts) > 1e-6 * dts.mean():
        raise ValueError("the power spectrum needs uniformly spaced save times")
    period = float(result.hump_period)
    pts = poincare_points(ts, ys, period, origin=origin)
    freqs, psd = power_spectrum(ys[:, 0], float(dts.mean()), nperseg=nperseg)
    freqs, psd = np.asarray(freqs), np.asarray(psd)
    if fig is None:
        from matplotlib.figure import Figure

        fig = Figure(figsize=(12, 3.6))
    axes = fig.subplots(1, 3)
    axes[0].plot(ys[:, 0], ys[:, 1], lw=0.3, color="tab:blue")
    axes[0].plot(pts[:, 0], pts[:, 1], ".", ms=3, color="tab:red", label="Poincare points")
    axes[0].set_xlabel("x_b [m]")
    axes[0].set_ylabel("xdot_b [m/s]")
    axes[0].set_title("phase portrait", fontsize=10)
    axes[0].legend(fontsize=7, loc="upper right")
    axes[1].plot(pts[:, 0], pts[:, 1], ".", ms=2.5, color="k")
    axes[1].set_xlabel("x_b [m]")
    axes[1].set_ylabel("xdot_b [m/s]")
    axes[1].set_title(f"Poincare map ({pts.shape[0]} points, T = {period * 1e3:.2f} ms)",
                      fontsize=10)
    axes[2].semilogy(freqs[1:], psd[1:], lw=0.7)
    axes[2].set_xlabel("frequency [Hz]")
    axes[2].set_ylabel("PSD of x_b [m^2/Hz]")
    axes[2].set_xlim(0, min(freqs[-1], 12.0 / period))
    axes[2].set_title("power spectrum (Welch)", fontsize=10)
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.suptitle(title or f"{float(result.speed_kmh):g} km/h, t = {ts[0]:g}-{ts[-1]:g} s",
                 fontsize=11)
    fig.tight_layout()
    return fig


def plot_motion_panel(vehicle, road, speed_kmh: float, *, t_end: float,
                      t_transient: float = 0.0, x0="equilibrium", samples_per_period: int = 64,
                      nperseg: int | None = None, title: str | None = None, **simulate_kw):
    """Simulate one speed and draw its phase portrait, Poincare map and spectrum (Figs. 5-7).

    The run is saved `samples_per_period` times per hump period, aligned with the road's
    phase, so the Poincare points are save times (no interpolation) and the spectrum
    resolves the roughness sine (up to `samples_per_period / 2` hump harmonics).

    Args:
        vehicle, road: the half-vehicle and the hump road.
        speed_kmh: forward speed, km/h.
        t_end: simulated time, s.
        t_transient: time not shown (transient), s, in [0, t_end).
        x0: initial state ("equilibrium", "seed" or an array (8,)).
        samples_per_period: save times per hump period.
        nperseg: Welch segment length in samples.
        title: figure title.
        **simulate_kw: passed to `simulate` (rtol, atol, solver, dt, ...).

    Returns:
        `(fig, result)`: the Figure and the `SimulationResult` it shows.

    Example:
        >>> import jaxhump
        >>> fig, res = jaxhump.plot_motion_panel(jaxhump.Vehicle(), jaxhump.Street.seed(), 47.6,
        ...                                      t_end=4.0, t_transient=2.0)
    """
    from ..core.validation import KMH_TO_MS, SPEED_MAX_KMH, check_int, check_real
    from ..numerics.simulate import simulate

    check_real("speed_kmh", speed_kmh, lo=0.0, lo_open=True, hi=SPEED_MAX_KMH, unit="km/h")
    check_real("t_end", t_end, lo=0.0, lo_open=True, unit="s")
    check_real("t_transient", t_transient, lo=0.0, hi=float(t_end), hi_open=True, unit="s")
    check_int("samples_per_period", samples_per_period, 4)
    period = float(road.hump_period(float(speed_kmh) * KMH_TO_MS))
    t_on = float(road.t_on)
    # The first multiple of the period locked to the road at or after t_transient (>= 0).
    t_first = t_on + np.ceil((float(t_transient) - t_on) / period - 1e-9) * period
    ts = strobe_times(period, t_first, float(t_end), int(samples_per_period))
    res = simulate(vehicle, road, speed_kmh, float(ts[-1]), ts=ts, x0=x0, **simulate_kw)
    fig = plot_trajectory_panel(res, t_transient=t_first, origin=t_on, nperseg=nperseg,
                                title=title)
    return fig, res
