"""Figures of a design: the metric against speed before and after, the search path, each
vehicle's metric against speed for a fleet, and the hump profile drawn to scale.

Figures are `matplotlib.figure.Figure` objects, never pyplot's, so they need no display and
leave the user's pyplot state alone; the fleet and profile figures are written as PNG files
(Agg) for the design report.
"""

from __future__ import annotations

import math
import os
import pathlib
import re
from collections.abc import Mapping

import numpy as np
from matplotlib.figure import Figure

__all__ = ["plot_metric_vs_speed", "plot_search_path", "plot_fleet_metric",
           "plot_profile_to_scale"]


def _fmt(problem, x):
    lay = problem.layout(x)
    text = f"s = {lay['width']:.2f} m, delta = {lay['duty']:.2f}"
    if "height" in lay:
        text += f", h = {1000 * lay['height']:.0f} mm"
    return text


def plot_metric_vs_speed(problem, before, after, x_before, x_after):
    """The verification scans of the initial and optimised layouts, with the legal range,
    the threshold of bad vibration and the bands above it marked."""
    fig = Figure(figsize=(8, 5.2))
    ax = fig.subplots()
    ax.axvspan(problem.v_min, problem.v_limit, color="0.9", label="legal range")
    ax.axvline(problem.v_limit, color="0.4", lw=1)
    ax.axhline(problem.band_threshold, color="k", ls=":", lw=1,
               label=f"bad vibration > {problem.band_threshold:g} m/s$^2$")
    top = max(before.metric.max(), after.metric.max()) * 1.12
    for ver, x, color, name, row in ((before, x_before, "tab:red", "initial", 1.06),
                                     (after, x_after, "tab:blue", "optimised", 1.02)):
        ax.plot(ver.speeds_kmh, ver.metric, color=color, label=f"{name}: {_fmt(problem, x)}")
        for lo, hi in ver.bands:
            ax.plot([lo, hi], [top / 1.12 * row] * 2, color=color, lw=5, solid_capstyle="butt")
    ax.set_ylim(0, top)
    ax.set_xlabel("speed, km/h")
    label = "RMS body acceleration" if problem.metric == "rms_body_acc" else "Wk-weighted RMS"
    ax.set_ylabel(f"{label}, m/s$^2$")
    ax.set_title("Exact model, dense scan (bars: bands of bad vibration)")
    ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=2)
    fig.tight_layout()
    return fig


def plot_search_path(problem, result, grid_w, grid_d, grid_J):
    """The search paths of all starts over the (width, duty) plane on the objective map."""
    fig = Figure(figsize=(6.5, 5))
    ax = fig.subplots()
    cs = ax.contourf(grid_w, grid_d, grid_J.T, levels=20, cmap="viridis")
    fig.colorbar(cs, ax=ax, label="objective (smoothed model), m/s$^2$")
    x = result.history["x"]
    for s in range(x.shape[1]):
        ax.plot(x[:, s, 0], x[:, s, 1], "-", color="w", lw=1)
        ax.plot(x[0, s, 0], x[0, s, 1], "o", color="w", ms=5)
        ax.plot(x[-1, s, 0], x[-1, s, 1], "s", color="orange", ms=5)
    ax.plot(result.best_x[0], result.best_x[1], "*", color="red", ms=14, label="best")
    ax.plot(x[0, 0, 0], x[0, 0, 1], "o", color="red", ms=7, label="initial layout")
    ax.set_xlim(*problem.width_bounds)
    ax.set_ylim(*problem.duty_bounds)
    ax.set_xlabel("hump period width s, m")
    ax.set_ylabel("duty ratio delta")
    ax.set_title("Search paths (circles: starts, squares: ends)")
    ax.legend(fontsize=8, loc="upper left")
    fig.tight_layout()
    return fig


# -- fleet and profile figures of the design report ------------------------------------------

_ROLE_STYLE = {"comfort": ("tab:green", "\u2264"), "deterrent": ("tab:orange", "\u2265"),
               "pass": ("tab:purple", "\u2264")}
_DPI = 100


def _tex_unit(unit: str) -> str:
    """`m/s^1.75` -> `m/s$^{1.75}$` (mathtext superscripts for powers)."""
    return re.sub(r"\^(-?[0-9.]+)", r"$^{\1}$", unit)


def _series(value, where: str, n: int | None = None) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{where}: expected an array of numbers, got {value!r}") from None
    if arr.ndim != 1 or arr.size < 2:
        raise ValueError(f"{where}: expected a 1-D array of at least 2 values, "
                         f"got shape {arr.shape}")
    if n is not None and arr.size != n:
        raise ValueError(f"{where}: has {arr.size} values, expected {n} (one per speed)")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{where}: holds non-finite values (NaN or inf)")
    return arr


def _save(fig: Figure, path) -> pathlib.Path:
    path = pathlib.Path(os.fspath(path))
    if not path.parent.is_dir():
        raise ValueError(f"path: the folder {str(path.parent)!r} does not exist")
    fig.savefig(path, format="png", dpi=_DPI)
    return path


def _fleet_figure(curves, requirements, target_kmh) -> Figure:
    if not isinstance(curves, Mapping) or not curves:
        raise ValueError("curves: expected a non-empty mapping {vehicle: curve}")
    target = float(target_kmh)
    if not math.isfinite(target) or target <= 0:
        raise ValueError(f"target_kmh = {target_kmh!r} must be a positive speed in km/h")
    data = {}
    for vehicle, curve in curves.items():
        where = f"curves[{vehicle!r}]"
        for key in ("speeds_kmh", "initial", "optimised", "metric", "unit"):
            if key not in curve:
                raise ValueError(f"{where}: missing key {key!r}")
        v = _series(curve["speeds_kmh"], where + "['speeds_kmh']")
        data[vehicle] = (v, _series(curve["initial"], where + "['initial']", v.size),
                         _series(curve["optimised"], where + "['optimised']", v.size),
                         str(curve["metric"]), str(curve["unit"]))
    by_vehicle = {vehicle: [] for vehicle in curves}
    for i, req in enumerate(requirements):
        for key in ("vehicle", "role", "metric", "threshold", "at_kmh", "initial", "optimised",
                    "met", "met_initial"):
            if key not in req:
                raise ValueError(f"requirements[{i}]: missing key {key!r}")
        for key in ("threshold", "at_kmh", "initial", "optimised"):
            try:
                ok = math.isfinite(float(req[key]))
            except (TypeError, ValueError):
                ok = False
            if not ok:
                raise ValueError(f"requirements[{i}]['{key}'] = {req[key]!r} must be a "
                                 "finite number")
        if req["vehicle"] not in by_vehicle:
            raise ValueError(f"requirements[{i}]: vehicle {req['vehicle']!r} has no curve "
                             f"(curves are given for {', '.join(map(repr, curves))})")
        if req["role"] not in _ROLE_STYLE:
            raise ValueError(f"requirements[{i}]: role {req['role']!r} is not one of "
                             f"{', '.join(_ROLE_STYLE)}")
        by_vehicle[req["vehicle"]].append(req)

    n = len(curves)
    fig = Figure(figsize=(8.5, 2.9 * n + 0.5))
    axes = fig.subplots(n, 1, squeeze=False)[:, 0]
    for ax, (vehicle, (v, ini, opt, metric, unit)) in zip(axes, data.items()):
        ax.plot(v, ini, "--", color="0.45", lw=1.4, label="initial")
        ax.plot(v, opt, "-", color="tab:blue", lw=2.0, label="optimised")
        ax.axvline(target, color="k", lw=1.0, ls=":", label=f"target {target:g} km/h")
        elsewhere = []
        for req in by_vehicle[vehicle]:
            color, sign = _ROLE_STYLE[req["role"]]
            if req["metric"] != metric:  # another metric, another unit: in the table only
                elsewhere.append(f"{req['role']} on {req['metric']}")
                continue
            ax.axhline(float(req["threshold"]), color=color, lw=1.2, ls="-.",
                       label=f"{req['role']} {sign} {float(req['threshold']):g} "
                             f"{_tex_unit(unit)}")
            at = float(req["at_kmh"])
            for value, met, filled in ((req["initial"], req["met_initial"], False),
                                       (req["optimised"], req["met"], True)):
                mcolor = "tab:green" if met else "tab:red"
                ax.plot([at], [float(value)], "o" if met else "X", ms=9 if filled else 8,
                        mec=mcolor, mfc=mcolor if filled else "none", mew=1.6, zorder=5)
            ax.annotate("met" if req["met"] else "NOT MET", (at, float(req["optimised"])),
                        xytext=(7, 5), textcoords="offset points", fontsize=8,
                        color="tab:green" if req["met"] else "tab:red", weight="bold")
        reqs = [r for r in by_vehicle[vehicle] if r["metric"] == metric]
        n_met = sum(bool(r["met"]) for r in reqs)
        if reqs:
            noun = "requirement" if len(reqs) == 1 else "requirements"
            if n_met < len(reqs):
                state = f"{len(reqs) - n_met} of {len(reqs)} {noun} NOT MET"
            else:
                state = f"{noun} met" if len(reqs) == 1 else f"all {len(reqs)} {noun} met"
            tcolor = "tab:green" if n_met == len(reqs) else "tab:red"
        else:
            state, tcolor = "no requirement on this metric", "0.2"
        title = f"{vehicle}: {state}"
        if elsewhere:
            title += f" (also {', '.join(elsewhere)}: see the table)"
        ax.set_title(title, fontsize=10, color=tcolor, loc="left")
        ax.set_ylabel(f"{metric} [{_tex_unit(unit)}]", fontsize=9)
        if min(ini.min(), opt.min()) >= 0:
            ax.set_ylim(bottom=0)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7.5, loc="upper left", ncol=2)
    axes[-1].set_xlabel("speed [km/h]")
    fig.tight_layout()
    return fig


def plot_fleet_metric(curves, requirements, target_kmh, path) -> pathlib.Path:
    """Each vehicle's metric against speed, before and after, with its requirements marked.

    One panel per vehicle: the metric of the initial (dashed) and optimised (solid) design,
    each requirement's threshold as a horizontal line coloured by role (comfort green,
    deterrent orange, pass purple), the target speed as a vertical line, and each requirement
    at its speed as a marker: a green circle when met, a red cross when not (open: the initial
    design), the optimised one labelled "met" / "NOT MET". A requirement on another metric
    than the panel's curve is named in the panel's title and left to the report's table.

    Args:
        curves: `{vehicle: {"speeds_kmh": (n,), "initial": (n,), "optimised": (n,),
            "metric": str, "unit": str}}`, speeds in km/h, metric values in `unit`.
        requirements: the design's requirements, dicts with `vehicle, role, metric,
            threshold, at_kmh, initial, optimised, met, met_initial` (as in `design.json`).
        target_kmh: the street's target speed, km/h.
        path: the PNG file to write (its folder must exist).

    Returns:
        The path written.

    Raises:
        ValueError: a curve or requirement is missing a key, holds non-finite values or
            names a vehicle without a curve.

    Example:
        >>> from jaxhump.design.plots import plot_fleet_metric
        >>> v = np.linspace(10.0, 50.0, 9)
        >>> curves = {"van": {"speeds_kmh": v, "initial": 0.01 * v, "optimised": 0.008 * v,
        ...                   "metric": "peak seat acceleration", "unit": "g"}}
        >>> req = {"vehicle": "van", "role": "comfort", "metric": "peak seat acceleration",
        ...        "threshold": 0.3, "at_kmh": 30.0, "initial": 0.3, "optimised": 0.24,
        ...        "met": True, "met_initial": False}
        >>> plot_fleet_metric(curves, [req], 30.0, "fleet.png").name
        'fleet.png'
    """
    return _save(_fleet_figure(curves, requirements, target_kmh), path)


def _profile_figure(profiles) -> tuple[Figure, float]:
    """The figure and its lower panel's vertical exaggeration (display length of a metre up
    over that of a metre across)."""
    if not isinstance(profiles, Mapping) or not profiles:
        raise ValueError("profiles: expected a non-empty mapping {label: (x_m, height_m)}")
    data = {}
    for label, pair in profiles.items():
        where = f"profiles[{label!r}]"
        if not isinstance(pair, (tuple, list)) or len(pair) != 2:
            raise ValueError(f"{where}: expected a pair (x_m, height_m)")
        x = _series(pair[0], where + " x_m")
        h = _series(pair[1], where + " height_m", x.size)
        if np.any(np.diff(x) <= 0):
            raise ValueError(f"{where}: x_m must increase strictly")
        data[label] = (x, h)
    x_lo = min(x[0] for x, _ in data.values())
    x_hi = max(x[-1] for x, _ in data.values())
    h_lo = min(0.0, min(h.min() for _, h in data.values()))
    h_hi = max(h.max() for _, h in data.values())
    if h_hi <= h_lo:
        raise ValueError("profiles: every profile is flat (no height above the road)")

    fig = Figure(figsize=(9.0, 6.0))
    ax_true, ax_exag = fig.subplots(2, 1, gridspec_kw={"height_ratios": [1, 2]})
    colors = [f"C{i}" for i in range(10)]
    styles = ["--", "-", "-.", ":"]
    for i, (label, (x, h)) in enumerate(data.items()):
        color, style = colors[i % 10], styles[i % 4] if len(data) > 1 else "-"
        ax_true.fill_between(x, 0.0, h, color=color, alpha=0.25, lw=0)
        ax_true.plot(x, h, style, color=color, lw=1.2)
        ax_exag.plot(x, 1e3 * h, style, color=color, lw=1.8,
                     label=f"{label} (peak {1e3 * h.max():.0f} mm)")
    for ax in (ax_true, ax_exag):
        ax.axhline(0.0, color="0.3", lw=0.8)
        ax.set_xlim(x_lo, x_hi)
        ax.grid(alpha=0.3)
    ax_exag.set_ylim(1e3 * h_lo - 0.05e3 * (h_hi - h_lo), 1.15e3 * h_hi)
    ax_exag.set_xlabel("position along the road [m]")
    ax_exag.set_ylabel("height [mm]")
    ax_exag.legend(fontsize=8, loc="upper right")
    ax_true.set_ylabel("height [m]")
    ax_true.set_title("drawn to scale (equal axes: 1 m up = 1 m across)", fontsize=10,
                      loc="left")
    exag_title = "vertical scale exaggerated \u00d7{:.0f} (heights in mm)"
    ax_exag.set_title(exag_title.format(888), fontsize=10, loc="left")  # room for the title
    fig.tight_layout()
    # To scale: the vertical span follows from the panel's shape, so a metre is as long
    # up as across (aspect 1, nothing left for matplotlib to adjust).
    w_in, h_in = _box_inches(fig, ax_true)
    span = (x_hi - x_lo) * h_in / w_in
    bottom = h_lo - 0.25 * max(span - (h_hi - h_lo), 0.0)
    ax_true.set_ylim(bottom, bottom + span)
    ax_true.set_aspect("equal", adjustable="box")
    w_in, h_in = _box_inches(fig, ax_exag)
    lo, hi = ax_exag.get_ylim()
    factor = (h_in / ((hi - lo) / 1e3)) / (w_in / (x_hi - x_lo))
    ax_exag.set_title(exag_title.format(factor), fontsize=10, loc="left")
    return fig, factor


def _box_inches(fig: Figure, ax) -> tuple[float, float]:
    ax.apply_aspect()
    pos = ax.get_position()
    w, h = fig.get_size_inches()
    return pos.width * w, pos.height * h


def plot_profile_to_scale(profiles, path) -> pathlib.Path:
    """The hump profile(s) drawn to scale, and again with the vertical scale exaggerated.

    The upper panel has equal axes, so a 75 mm x 3.7 m hump looks as flat as it is; the lower
    one shows heights in mm, its title stating the exaggeration factor measured from the
    figure's own axes.

    Args:
        profiles: `{label: (x_m, height_m)}`, positions along the road (m, strictly
            increasing) and road heights (m), e.g. the initial and optimised designs sampled
            over one hump with some flat road either side.
        path: the PNG file to write (its folder must exist).

    Returns:
        The path written.

    Raises:
        ValueError: a profile is not a pair of equally long finite arrays, its positions do
            not increase, or every profile is flat.

    Example:
        >>> from jaxhump.design.plots import plot_profile_to_scale
        >>> x = np.linspace(-0.5, 4.2, 200)
        >>> u = np.clip(x, 0.0, 3.7)
        >>> hump = 0.075 * np.sin(np.pi * u / 3.7) ** 2
        >>> plot_profile_to_scale({"sinusoidal 75 mm x 3.7 m": (x, hump)}, "profile.png").name
        'profile.png'
    """
    return _save(_profile_figure(profiles)[0], path)
