"""Maps of a stored sweep: the metric over speed and each layout axis.

Over the seed's hump road the panels are (speed, width) and (speed, duty); over a street,
(speed, each swept profile field or spacing). Axis labels and the metric's unit come from
the store (its coordinates' attributes, the metric registry).
"""

from __future__ import annotations

import numpy as np

from ..comfort.metrics import METRICS
from ..core.validation import check_real
from ..sweep.store import open_sweep

__all__ = ["plot_sweep_maps"]

# The seed's layout (s = 1 m, delta = 0.5, h = 0.02 m): the default slice through axes
# that a panel does not show.
_SEED_LAYOUT = {"width": 1.0, "duty": 0.5, "height": 0.02, "A": 0.0015, "sigma": 10.0}

#: "Not uncomfortable" below this r.m.s. acceleration, ISO 2631-1 Annex C, m/s^2.
ISO_COMFORT_LIMIT = 0.315


def _edges(values: np.ndarray) -> np.ndarray:
    """Cell edges around sorted centres (half a spacing beyond the ends)."""
    if values.size == 1:
        half = 0.05 * abs(values[0]) or 0.5
        return np.array([values[0] - half, values[0] + half])
    mid = 0.5 * (values[1:] + values[:-1])
    return np.concatenate([[2 * values[0] - mid[0]], mid, [2 * values[-1] - mid[-1]]])


def check_map_args(v_min=None, v_limit=None, threshold=None) -> None:
    """Refuse bad legal-range or threshold values (before a sweep is started for them)."""
    for name, v in (("v_min", v_min), ("v_limit", v_limit)):
        if v is not None:
            check_real(name, v, lo=0.0, unit="km/h")
    if v_min is not None and v_limit is not None and v_min > v_limit:
        raise ValueError(f"v_min = {v_min:g} km/h is above v_limit = {v_limit:g} km/h")
    if threshold is not None:
        check_real("threshold", threshold)


def _label(ds, name: str) -> str:
    unit = ds[name].attrs.get("units", "1")
    return f"{name} ({unit})" if unit != "1" else name


def _panels(ds, metric) -> list[str]:
    """The axes drawn against speed: width and duty over the hump road; over a street,
    every swept axis with more than one value (the first swept axis if none has)."""
    dims = [d for d in ds[metric].dims if d != "speed"]
    if ds.attrs.get("road_kind", "hump_road") == "hump_road":
        return [p for p in ("width", "duty") if p in dims]
    many = [d for d in dims if ds.sizes[d] > 1]
    return many or dims[:1]


def plot_sweep_maps(
    store,
    metric: str = "rms_body_acc",
    *,
    v_min: float | None = None,
    v_limit: float | None = None,
    threshold: float | None = None,
    select: dict | None = None,
    out=None,
):
    """Figure of a stored metric over speed and the layout axes, with bands marked.

    The legal speed range `[v_min, v_limit]` is drawn with dashed lines and the speeds
    outside it are greyed; the bad bands, where the metric reaches `threshold`, are
    outlined by a contour and hatched. Points not yet computed are blank, failed points
    are crossed. Over the hump road the panels are (speed, width) and (speed, duty), and
    the axes a panel does not show are held at the grid value nearest to `select` (default
    the seed's layout: s = 1 m, delta = 0.5, h = 0.02 m). Over a street there is one panel
    per swept axis with several values, the others held at `select` (default their first
    value).

    Args:
        store: a sweep store folder, or a Dataset from `open_sweep`.
        metric: stored metric to map (a registry name, e.g. "rms_body_acc", "wk_rms").
        v_min: lowest legal (or expected) speed, km/h.
        v_limit: speed limit, km/h.
        threshold: metric value that marks a bad band, in the metric's unit; default
            0.315 m/s^2 (ISO 2631-1 "not uncomfortable" limit) for accelerations, none
            otherwise.
        select: values of the axes held fixed, e.g. `{"height": 0.02}`.
        out: PNG path to write, or None.

    Returns:
        The matplotlib figure.

    Example:
        >>> fig = jaxhump.plot_sweep_maps("sweep.zarr", v_min=30, v_limit=50,
        ...                               out="sweep_map.png")  # doctest: +SKIP
    """
    from matplotlib.figure import Figure

    ds = store if hasattr(store, "data_vars") else open_sweep(store)
    if metric not in ds.data_vars or metric not in METRICS:
        stored = [m for m in METRICS if m in ds.data_vars]
        raise ValueError(f"metric {metric!r} is not in the store; stored metrics: {stored}")
    check_map_args(v_min, v_limit, threshold)
    unit = METRICS[metric].units
    if threshold is None and unit == "m/s^2":
        threshold = ISO_COMFORT_LIMIT
    if threshold is not None:
        check_real("threshold", threshold, unit=unit)
    layout_axes = [d for d in ds[metric].dims if d != "speed"]
    unknown = sorted(set(select or {}) - set(layout_axes))
    if unknown:
        raise ValueError(f"select: unknown axis/axes {unknown}; accepted: {layout_axes}")
    seed = ds.attrs.get("road_kind", "hump_road") == "hump_road"
    select = dict(_SEED_LAYOUT if seed else {}, **(select or {}))

    panels = _panels(ds, metric)
    reached = False
    speed = np.asarray(ds["speed"].values)
    if not panels:  # speed is the only axis: the metric against speed
        fig = Figure(figsize=(6.0, 4.6), layout="constrained")
        ax = fig.subplots()
        cut = ds[[metric, "done"]].load()
        ax.plot(speed, np.where(cut["done"].values, cut[metric].values, np.nan), "o-")
        if threshold is not None:
            ax.axhline(threshold, color="red", lw=1.0)
        for v in (v_min, v_limit):
            if v is not None:
                ax.axvline(v, color="0.3", ls="--", lw=1.0)
        ax.set_xlabel(_label(ds, "speed"))
        ax.set_ylabel(f"{metric} ({unit})")
        if out is not None:
            fig.savefig(out, dpi=120)
        return fig
    fig = Figure(figsize=(6.0 * len(panels), 4.6), layout="constrained")
    axes = fig.subplots(1, len(panels), squeeze=False)
    for ax, panel in zip(axes[0], panels):
        fixed = {}
        for dim in ds[metric].dims:
            if dim in ("speed", panel):
                continue
            values = np.asarray(ds[dim].values)
            fixed[dim] = float(values[np.argmin(np.abs(values - select.get(dim, values[0])))])
        cut = ds[[metric, "solver_ok", "done"]].sel(fixed).load()
        z = np.where(cut["done"].values, cut[metric].values, np.nan)
        z = z.transpose() if cut[metric].dims[0] == "speed" else z
        failed = cut["done"].values & ~cut["solver_ok"].values
        y = np.asarray(ds[panel].values)
        mesh = ax.pcolormesh(_edges(speed), _edges(y), z, shading="flat", cmap="viridis")
        fig.colorbar(mesh, ax=ax, label=f"{metric} ({unit})")
        reached |= threshold is not None and bool(np.any(z >= threshold))
        if (threshold is not None and speed.size > 1 and y.size > 1
                and np.isfinite(z).any() and np.nanmax(z) >= threshold):
            zc = np.ma.masked_invalid(z)
            ax.contourf(speed, y, zc, levels=[threshold, np.inf], colors="none",
                        hatches=["//"])
            if np.nanmin(z) < threshold:
                ax.contour(speed, y, zc, levels=[threshold], colors="red", linewidths=1.5)
        if failed.any():
            i_speed, i_y = np.nonzero(failed if cut[metric].dims[0] == "speed" else failed.T)
            ax.plot(speed[i_speed], y[i_y], "kx", ms=5, label="solver failed")
        lo_edge, hi_edge = _edges(speed)[[0, -1]]
        for v, side in ((v_min, "low"), (v_limit, "high")):
            if v is None:
                continue
            ax.axvline(v, color="white", ls="--", lw=1.5)
            span = (lo_edge, v) if side == "low" else (v, hi_edge)
            if span[0] < span[1]:
                ax.axvspan(*span, color="0.5", alpha=0.45, lw=0)
        ax.set_xlim(lo_edge, hi_edge)
        ax.set_xlabel(_label(ds, "speed"))
        ax.set_ylabel(_label(ds, panel))
        held = ", ".join(f"{k} = {v:g}" for k, v in fixed.items())
        ax.set_title(f"{metric} over speed and {panel}" + (f"\n({held})" if held else ""),
                     fontsize=10)
    legal = []
    if v_min is not None or v_limit is not None:
        legal.append(f"legal speeds {v_min if v_min is not None else 0:g}-"
                     f"{v_limit if v_limit is not None else np.inf:g} km/h (outside greyed)")
    if threshold is not None:
        legal.append(f"bad bands: {metric} >= {threshold:g} {unit} "
                     + ("(red contour, hatched)" if reached else "(reached nowhere here)"))
    if legal:
        fig.suptitle("; ".join(legal), fontsize=9)
    if out is not None:
        fig.savefig(out, dpi=120)
    return fig
