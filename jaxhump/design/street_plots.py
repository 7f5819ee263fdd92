"""The search history of a street design (objective, constraints, design variables)."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

__all__ = ["plot_street_history"]


def plot_street_history(result, constraint_names) -> Figure:
    """Objective, every constraint (normalised, <= 0 is met) and the design variables
    (as fractions of their bounds) against the search step.

    Args:
        result: a `jaxhump.design.SearchResult` of a street problem (its best start is
            drawn).
        constraint_names: one label per constraint.

    Returns:
        A `matplotlib.figure.Figure`.
    """
    h = result.path
    steps = np.arange(h["objective"].shape[0])
    fig = Figure(figsize=(8, 8))
    ax1, ax2, ax3 = fig.subplots(3, 1, sharex=True)
    ax1.plot(steps, h["objective"], label="objective f")
    ax1.plot(steps, h["lagrangian"], ls="--", label="augmented Lagrangian")
    ax1.axvline(result.best_step, color="k", lw=0.8, ls=":", label="chosen design")
    # The Lagrangian grows with the penalty while a requirement stays unmet: a symmetric
    # log scale keeps the objective readable beside it.
    ax1.set_yscale("symlog", linthresh=1.0)
    ax1.set_ylabel("objective")
    ax1.legend(fontsize=8)
    for j, name in enumerate(constraint_names):
        ax2.plot(steps, h["constraints"][:, j], label=name)
    ax2.axhline(0.0, color="k", lw=0.8)
    ax2.set_ylabel("constraint c (<= 0 met)")
    ax2.legend(fontsize=7, ncol=2)
    lo, hi = result.problem.box
    for i, name in enumerate(result.problem.names):
        ax3.plot(steps, (h["x"][:, i] - lo[i]) / (hi[i] - lo[i]),
                 label=f"{name} [{lo[i]:g}, {hi[i]:g}]")
    ax3.set_ylim(-0.02, 1.02)
    ax3.set_ylabel("variable, fraction of its bounds")
    ax3.set_xlabel("Adam step")
    ax3.legend(fontsize=7)
    fig.suptitle("Street design search (smoothed fixed-step model)")
    fig.tight_layout()
    return fig
