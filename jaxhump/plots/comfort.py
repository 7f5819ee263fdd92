"""Figures of ride comfort: metric against speed with bad-vibration bands, VA/VS histories,
and the ISO 2631-1 weighting curves.

Figures are built as `matplotlib.figure.Figure` objects, not through pyplot: they need no
display and leave the user's pyplot state and backend alone; matplotlib is imported only
when a figure is made, so `import jaxhump` stays light.
"""

from __future__ import annotations

import numpy as np

from ..comfort.comfort import METRICS, vibration_amplitude, vibration_bands, vibration_strength
from ..comfort.iso2631 import iso2631_response
from ..core.validation import check_real

__all__ = ["plot_comfort_vs_speed", "plot_vibration_histories", "plot_weightings"]


def _figure(figsize):
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize)
    return fig, fig.subplots()


def plot_comfort_vs_speed(data, metric: str | None = None, threshold: float | None = None, *,
                          values=None, bands=None, reference_bands=None, ax=None,
                          label: str | None = None, title: str | None = None):
    """Plot a comfort metric against speed, the threshold and the bands above it shaded.

    Args:
        data: an `xarray.Dataset` from `comfort_vs_speed`, or the speeds (km/h, shape (m,))
            with `values` given.
        metric: the variable to plot (default: the dataset's `metric` attribute).
        threshold: the bad-vibration level; drawn, and its bands shaded when `bands` is None.
        values: the metric's values when `data` is an array of speeds.
        bands: the bands to shade (default: `vibration_bands(speeds, values, threshold)`).
        reference_bands: bands to mark for comparison (e.g. the paper's), list of (lo, hi).
        ax: axes to draw in (default: a new figure).
        label: legend label of the curve.
        title: figure title.

    Returns:
        The matplotlib Figure.

    Example:
        >>> import jaxhump
        >>> fig = jaxhump.plot_comfort_vs_speed([40, 50, 60], 0.1, values=[0.0, 0.2, 0.0])
    """
    if values is None:
        metric = metric or data.attrs.get("metric", "wk_rms")
        speeds = np.asarray(data["speed"])
        values = np.asarray(data[metric])
        unit = data[metric].attrs.get("units", "")
    else:
        speeds = np.asarray(data, dtype=float)
        values = np.asarray(values, dtype=float)
        unit = METRICS.get(metric, ("",))[0] if metric else ""
    if ax is None:
        fig, ax = _figure((8, 4.2))
    else:
        fig = ax.figure
    ax.plot(speeds, values, ".-", lw=1.0, ms=3, label=label or metric)
    if threshold is not None:
        ax.axhline(threshold, color="k", ls="--", lw=0.8, label=f"threshold {threshold:.4g} {unit}")
        if bands is None:
            bands = vibration_bands(speeds, values, threshold)
    for i, band in enumerate(bands or []):
        ax.axvspan(band[0], band[1], color="tab:red", alpha=0.18,
                   label="bad-vibration band" if i == 0 else None)
    for i, (lo, hi) in enumerate(reference_bands or []):
        ax.axvspan(lo, hi, ymin=0.0, ymax=0.06, color="tab:green", alpha=0.6,
                   label="paper's band" if i == 0 else None)
    ax.set_xlabel("speed [km/h]")
    ax.set_ylabel(f"{metric or 'metric'} [{unit}]" if unit else (metric or "metric"))
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    if title:
        ax.set_title(title)
    fig.tight_layout()
    return fig


def plot_vibration_histories(results, t_on: float | None = 2.0, *, title: str | None = None):
    """The seed's Figs. 8-9: VA and VS against time, one curve per simulated speed.

    VA (running half peak-to-peak of body heave over 2 s) and VS (running 1 s r.m.s. of
    body acceleration) are defined in `jaxhump.vibration_amplitude` and
    `jaxhump.vibration_strength`.

    Args:
        results: `SimulationResult`s sampled at a uniform spacing (e.g. one per speed).
        t_on: zone entry time to mark, s (None: not marked).
        title: figure title.

    Returns:
        `(fig_va, fig_vs)`: two matplotlib Figures.

    Example:
        >>> import jaxhump
        >>> res = jaxhump.simulate(jaxhump.Vehicle(), jaxhump.Street.seed(t_on=0.5), 54.0, 2.0)
        >>> fig_va, fig_vs = jaxhump.plot_vibration_histories([res], t_on=0.5)
    """
    colors = ["tab:blue", "tab:red", "tab:green", "tab:purple", "tab:orange", "tab:brown"]
    fig_va, ax_va = _figure((8, 3.8))
    fig_vs, ax_vs = _figure((8, 3.8))
    for i, res in enumerate(results):
        ts = np.asarray(res.ts)
        dt = float(ts[1] - ts[0])
        va = np.asarray(vibration_amplitude(res.ys[:, 0], dt))
        vs = np.asarray(vibration_strength(res.body_acc, dt))
        lab = f"{float(res.speed_kmh):g} km/h"
        ax_va.plot(ts, va * 1e3, color=colors[i % len(colors)], lw=1.0, label=lab)
        ax_vs.plot(ts, vs, color=colors[i % len(colors)], lw=1.0, label=lab)
    for ax, ylab in [(ax_va, "VA: half peak-to-peak of x_b over 2 s [mm]"),
                     (ax_vs, "VS: 1 s running r.m.s. of body acc. [m/s^2]")]:
        if t_on is not None:
            ax.axvline(t_on, color="k", lw=0.7, ls=":", label="zone entry")
        ax.set_xlabel("time [s]")
        ax.set_ylabel(ylab, fontsize=9)
        ax.grid(alpha=0.3)
        ax.legend(loc="best", fontsize=8)
    if title:
        ax_va.set_title(f"{title}: vibration amplitude (VA)")
        ax_vs.set_title(f"{title}: vibration strength (VS)")
    fig_va.tight_layout()
    fig_vs.tight_layout()
    return fig_va, fig_vs


def plot_weightings(weightings=("Wk", "We", "Wd"), f_min: float = 0.1, f_max: float = 400.0):
    """Magnitude of ISO 2631-1 weightings against frequency (log-log).

    Args:
        weightings: names from `WEIGHTINGS` ("Wk", "We", "Wd", "Wc", "Wj").
        f_min, f_max: frequency range, Hz, 0 < f_min < f_max.

    Returns:
        The matplotlib Figure.

    Example:
        >>> import jaxhump
        >>> fig = jaxhump.plot_weightings()
    """
    check_real("f_min", f_min, lo=0.0, lo_open=True, unit="Hz")
    check_real("f_max", f_max, lo=float(f_min), lo_open=True, unit="Hz")
    f = np.logspace(np.log10(f_min), np.log10(f_max), 400)
    fig, ax = _figure((7, 4))
    for w in weightings:
        ax.loglog(f, np.abs(np.asarray(iso2631_response(f, w))), label=w)
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel("weighting factor |H|")
    ax.set_ylim(1e-3, 2)
    ax.grid(alpha=0.3, which="both")
    ax.legend()
    ax.set_title("ISO 2631-1 frequency weightings")
    fig.tight_layout()
    return fig
