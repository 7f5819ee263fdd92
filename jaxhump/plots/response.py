"""Figure of one trajectory: body heave, pitch, wheels and body acceleration over time."""

from __future__ import annotations

import numpy as np


def plot_response(result, title: str | None = None):
    """Plot a `SimulationResult`: states and body acceleration against time.

    Returns:
        A `matplotlib.figure.Figure` (not registered with pyplot).

    Example:
        >>> import jaxhump
        >>> from jaxhump.plots.response import plot_response
        >>> res = jaxhump.simulate(jaxhump.Vehicle(), jaxhump.Street.seed(), 54.0, 1.0)
        >>> plot_response(res).savefig("response.png")  # doctest: +SKIP
    """
    from matplotlib.figure import Figure

    ts = np.asarray(result.ts)
    ys = np.asarray(result.ys)
    if ys.shape[-1] != 8:
        raise ValueError(f"plot_response draws the half-vehicle's 8 states (body heave and "
                         f"pitch, two wheels); this result has {ys.shape[-1]}")
    fig = Figure(figsize=(9, 9))
    axes = fig.subplots(4, 1, sharex=True)
    axes[0].plot(ts, ys[:, 0] * 1e3, lw=0.8)
    axes[0].set_ylabel("body heave x_b [mm]")
    axes[1].plot(ts, np.degrees(ys[:, 2]), lw=0.8)
    axes[1].set_ylabel("pitch theta [deg]")
    axes[2].plot(ts, ys[:, 4] * 1e3, lw=0.6, label="front x_f")
    axes[2].plot(ts, ys[:, 6] * 1e3, lw=0.6, label="rear x_r")
    axes[2].set_ylabel("wheels [mm]")
    axes[2].legend(loc="upper right")
    axes[3].plot(ts, np.asarray(result.body_acc), lw=0.5)
    axes[3].set_ylabel("body acc. [m/s^2]")
    axes[3].set_xlabel("time [s]")
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.suptitle(title or f"Half-vehicle response at {float(result.speed_kmh):g} km/h")
    fig.tight_layout()
    return fig
