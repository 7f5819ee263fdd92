"""Figure of hump profiles with the inputs a tyre feels (point contact and enveloped).

Built as a `matplotlib.figure.Figure` (no pyplot), like the other `_plot_*` modules.
"""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from ..road.enveloping import AbstractEnveloping, MovingAverage, TandemCam
from ..road.profiles import AbstractProfile, standard_profiles

__all__ = ["plot_profiles"]


@eqx.filter_jit
def _apply(model, profile, x):
    return model.apply(profile, x)


def plot_profiles(profiles: dict[str, AbstractProfile] | None = None,
                  enveloping: dict[str, AbstractEnveloping] | None = None, *,
                  margin: float = 0.6, n: int = 1501):
    """One panel per profile: the road height and each enveloped input against position.

    Args:
        profiles: name -> profile; default `standard_profiles()` (national-practice
            geometries).
        enveloping: name -> enveloping model; default a 0.2 m moving average and the
            default tandem cams.
        margin: road shown before and after each hump, m.
        n: points per panel.

    Returns:
        A matplotlib `Figure`.

    Example:
        >>> import jaxhump
        >>> fig = jaxhump.plot_profiles({"round-top": jaxhump.RoundTop()})
        >>> len(fig.axes)
        1
    """
    from matplotlib.figure import Figure

    if profiles is None:
        profiles = standard_profiles()
    if enveloping is None:
        enveloping = {"moving average 0.2 m": MovingAverage(0.2), "tandem cams": TandemCam()}
    if not profiles:
        raise ValueError("profiles must name at least one profile")
    fig = Figure(figsize=(8.0, 2.3 * len(profiles)))
    axes = fig.subplots(len(profiles), 1, squeeze=False)[:, 0]
    for ax, (name, prof) in zip(axes, profiles.items()):
        length = float(prof.length)
        x = jnp.linspace(-margin, length + margin, n)
        ax.plot(x, 1e3 * np.asarray(prof.height(x)[0]), color="0.2", lw=2.0,
                label="road (point contact)")
        for (label, model), style in zip(enveloping.items(), ["--", ":", "-."]):
            ax.plot(x, 1e3 * np.asarray(_apply(model, prof, x)[0]), style, lw=1.5, label=label)
        ax.set_title(f"{name}: {type(prof).__name__}, {length:g} m long", fontsize=10)
        ax.set_ylabel("height [mm]")
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("position along the hump [m]")
    axes[0].legend(fontsize=8, loc="upper right")
    fig.tight_layout()
    return fig
