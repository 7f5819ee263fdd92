"""Hump layouts: the seed's and realistic ones, as streets of the seed's form (`Street.seed`).

The road model is the seed's trapezoid (ramps of a quarter of the hump width each, a
plateau of half of it), so a round-top hump is represented by the trapezoid of the same
length and height: same rise and fall over the same distance, a flatter top and steeper
flanks than the circular arc. Realistic layouts have no roughness sine (`A = 0`): the
seed's sine is tied to the hump period (`sigma` waves per period), which for humps tens of
metres apart would be a wavy road, not roughness.

Typical values (see `shared/SPEC.md`): round-top (Watts) humps about 3.7 m long and
75-100 mm high, crossed at 25-30 km/h, spaced 60-150 m in a series; flat-top tables about
6.7 m; transverse rumble bars 20-40 cm wide, 18-25 mm high, at 0.25-7 m pitch.
"""

from __future__ import annotations

from ..core.validation import check_real
from .street import Street

__all__ = ["PRESETS", "flat_top_tables", "round_top_humps", "rumble_bars", "seed_humps"]


def seed_humps(width: float = 1.0, duty: float = 0.5, n_humps: int | None = None,
               **kwargs) -> Street:
    """The seed's consecutive humps (Table 1): h = 20 mm, roughness 1.5 mm, sigma = 10.

    Args:
        width: hump period `s = s1 + s2`, m (the seed: 1 m; Table 2: 0.8, 1.0, 1.2).
        duty: duty ratio `delta = s1 / s` (the seed: 0.5; Table 2: 0.45, 0.5, 0.55).
        n_humps: humps in the zone (None: endless).
        **kwargs: other `Street.seed` arguments.

    Example:
        >>> import jaxhump
        >>> float(jaxhump.presets.seed_humps(0.8).humps[0].s1)
        0.4
    """
    kw = {"h": 0.02, "A": 0.0015, "sigma": 10.0, "n_humps": n_humps}
    kw.update(kwargs)
    return Street.seed_from_width_duty(width, duty, **kw)


def _series(length, height, spacing, n_humps, what, names=("length", "spacing", "n_humps"),
            **kwargs) -> Street:
    """A series of `n_humps` humps; `names` are the caller's words for length, spacing, count."""
    length_name, spacing_name, count_name = (f"{what} {n}" for n in names)
    check_real(length_name, length, lo=0.0, lo_open=True, unit="m", scalar=True)
    check_real(f"{what} height", height, lo=0.0, unit="m", scalar=True)
    check_real(spacing_name, spacing, lo=float(length), lo_open=True, unit="m", scalar=True,
               note=f" (more than {length_name})")
    if n_humps is not None:
        check_real(count_name, n_humps, lo=1.0, scalar=True, integer_valued=True)
    kw = {"h": height, "s1": length, "s2": spacing - length, "A": 0.0, "n_humps": n_humps}
    kw.update(kwargs)
    return Street.seed(**kw)


def round_top_humps(spacing: float = 60.0, n_humps: int = 3, length: float = 3.7,
                    height: float = 0.075, **kwargs) -> Street:
    """A series of round-top (Watts) road humps, as trapezoids of the same length.

    Args:
        spacing: distance from one hump's start to the next's, m (typically 60-150).
        n_humps: humps in the series.
        length: hump length along the road, m (3.7 m standard).
        height: hump height, m (75-100 mm).
        **kwargs: other `Street.seed` arguments.

    Example:
        >>> import jaxhump
        >>> jaxhump.presets.round_top_humps().seed_layout()["s2"]
        56.3
    """
    return _series(length, height, spacing, n_humps, "round_top_humps", **kwargs)


def flat_top_tables(spacing: float = 80.0, n_humps: int = 3, length: float = 6.7,
                    height: float = 0.075, **kwargs) -> Street:
    """A series of flat-top speed tables (trapezoids: quarter-length ramps).

    Args:
        spacing: distance from one table's start to the next's, m.
        n_humps: tables in the series.
        length: table length, ramps included, m (about 6.7 m).
        height: table height, m.
        **kwargs: other `Street.seed` arguments.

    Example:
        >>> import jaxhump
        >>> float(jaxhump.presets.flat_top_tables().humps[0].s1)
        6.7
    """
    return _series(length, height, spacing, n_humps, "flat_top_tables", **kwargs)


def rumble_bars(pitch: float = 2.0, n_bars: int = 20, width: float = 0.3,
                height: float = 0.02, **kwargs) -> Street:
    """A group of transverse rumble bars.

    Their passing frequency `v / pitch` reaches the wheel-hop mode (about 4.85 Hz for the
    seed's vehicle) at `v = 17.5 pitch` km/h: 35 km/h at 2 m pitch.

    Args:
        pitch: distance between bar starts, m (0.25-7 m).
        n_bars: bars in the group.
        width: bar width along the road, m (0.2-0.4).
        height: bar height, m (18-25 mm).
        **kwargs: other `Street.seed` arguments.

    Example:
        >>> import jaxhump
        >>> road = jaxhump.presets.rumble_bars(1.5)
        >>> round(float(road.humps[0].s1 / road.period_length), 3)
        0.2
    """
    return _series(width, height, pitch, n_bars, "rumble_bars", ("width", "pitch", "n_bars"),
                   **kwargs)


#: Name -> constructor, for the command line's `--layout`.
PRESETS = {
    "seed": seed_humps,
    "round-top": round_top_humps,
    "flat-top": flat_top_tables,
    "rumble-bars": rumble_bars,
}
