"""Sweep grids: the swept parameters, their values, the sweep's settings, its TOML file.

A sweep maps ride metrics (from the registry, `jaxhump.comfort.metrics.METRICS`) over a grid of
speeds and layouts, on one of two kinds of road:

- the seed's periodic hump road (`Street.seed`): speed (km/h) x hump period length `width` s
  (m) x duty ratio `duty` delta x hump height `height` h (m), and optionally the roughness
  amplitude `A` (m) and frequency ratio `sigma`;
- a street of equally spaced standard humps (`Street` of `RoundTop`, `Sinusoidal`, `FlatTop`,
  `Trapezoid` or `RumbleBars`): speed x any of the profile's fields, named as the profile
  names them (`h`, `length`, `ramp`, `plateau`, `s1`, `width`, `pitch`, `bevel`), and the
  start-to-start `spacing` (m). The street's other fields stay as the street gives them.

Each axis is given as a number, a list, a range or a string (`"45:70:0.2"`), checked and
sorted here. The grid is cut into rectangular blocks of a fixed number of points
(`block_shape`); the store and the driver address a block by its index along each axis.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Mapping, Sequence

import numpy as np

from ..comfort.metrics import METRICS
from ..core.files import read_toml
from ..core.schema import Key, ListOf, Number, OneOf, Table, Text, fields_table, load
from ..core.validation import (
    ATOL_MAX,
    DT_MAX,
    RTOL_MAX,
    check_int,
    check_real,
    check_solver_options,
)
from ..model.vehicle import Vehicle
from ..road.seed import SeedRoadFields
from ..road.street import Street

__all__ = ["SweepGrid", "SweepSettings", "load_sweep_config", "sweep_schema", "block_shape",
           "AXES", "STREET_AXES", "PROFILES", "SWEEP_METRICS", "MAX_GRID_POINTS",
           "street_layout"]

#: Most points a grid may hold. The store's bookkeeping (the `done` record, the list of
#: blocks) is held in memory, and at about 100 points/s per core a grid of this size is
#: already a day on a 100-core cluster; a larger one is almost surely a typing error
#: (`--speed 40:60:1e-9`).
MAX_GRID_POINTS = 10_000_000

#: Swept parameters of the seed's hump road: (unit, long name, lo, hi, lo_open, hi_open), in
#: the store's axis order.
AXES = {
    "speed": ("km/h", "forward speed", 0.0, None, True, False),
    "width": ("m", "hump period length s = s1 + s2", 0.0, None, True, False),
    "duty": ("1", "duty ratio delta = s1 / s", 0.0, 1.0, True, True),
    "height": ("m", "hump height h", 0.0, None, False, False),
    "A": ("m", "roughness amplitude", 0.0, None, False, False),
    "sigma": ("1", "roughness frequency ratio f2 / f1", 0.0, None, True, False),
}
_REQUIRED_AXES = ("speed", "width", "duty", "height")

#: Swept parameters of a street, beside speed: the profiles' fields and the spacing, all in
#: metres; (unit, long name, lo, hi, lo_open, hi_open). The profile's constructor checks each
#: combination of values in full (`SweepGrid`).
STREET_AXES = {
    "h": ("m", "hump height h", 0.0, None, True, False),
    "length": ("m", "hump length along the road", 0.0, None, True, False),
    "ramp": ("m", "ramp length along the road", 0.0, None, True, False),
    "plateau": ("m", "plateau length along the road", 0.0, None, False, False),
    "s1": ("m", "hump width s1 along the road", 0.0, None, True, False),
    "width": ("m", "bar width along the road", 0.0, None, True, False),
    "pitch": ("m", "bar pitch, start to start", 0.0, None, True, False),
    "bevel": ("m", "length of each bevelled bar edge", 0.0, None, True, False),
    "spacing": ("m", "hump spacing, start to start", 0.0, None, True, False),
}

#: Metrics a sweep can store: every metric of the registry (`jaxhump.comfort.metrics.METRICS`).
SWEEP_METRICS = tuple(METRICS)

#: Names sweep stores of version 2 used, and the registry's name of the same quantity.
LEGACY_METRICS = {"rms_acc": "rms_body_acc"}

#: Metrics taken over the window alone; the others read the record from t = 0, because their
#: filters or running windows have memory (ISO weightings, VA, VS, MTVV).
WINDOW_ONLY_METRICS = ("rms_body_acc", "rms_seat_acc", "p2p_disp", "peak_body_acc")

#: Windows of a street sweep's metrics (as in `comfort_vs_speed`).
STREET_WINDOWS = ("passage", "passage+settle", "record")


def _profiles() -> dict:
    from ..road.profiles import FlatTop, RoundTop, RumbleBars, Sinusoidal, Trapezoid

    return {"round_top": RoundTop, "sinusoidal": Sinusoidal, "flat_top": FlatTop,
            "trapezoid": Trapezoid, "rumble_bars": RumbleBars}


#: The standard profiles a street sweep can use, by the name the store and the command line
#: give them.
PROFILES = _profiles()


def _spelt(name: str) -> str:
    return name.strip().lower().replace("-", "_")


def profile_name(name: str) -> str:
    """The profile's sweep name from `name` ("round_top", "round-top"), or a `ValueError`."""
    key = _spelt(str(name))
    if key not in PROFILES:
        raise ValueError(f"profile = {name!r} is not one of {list(PROFILES)}")
    return key


def profile_fields(cls) -> tuple[str, ...]:
    """The fields of a profile class that can be swept (its float fields, in order)."""
    return tuple(f.name for f in dataclasses.fields(cls) if not f.metadata.get("static", False))


def _kind_of(cls) -> str:
    return next(k for k, v in PROFILES.items() if v is cls)


@dataclasses.dataclass(frozen=True)
class StreetLayout:
    """A street as a sweep sees it: `n_humps` copies of one hump, equally spaced.

    Attributes:
        profile: the profile's sweep name ("round_top", ...).
        hump: the hump (its fields are the street's fixed values).
        n_humps: number of humps.
        spacing: start-to-start distance, m (None for one hump).
        first_at: start of the first hump, m.
        street: the street itself.
    """

    profile: str
    hump: object
    n_humps: int
    spacing: float | None
    first_at: float
    street: Street

    @property
    def axes(self) -> tuple[str, ...]:
        """The axes a grid over this street may have, beside speed."""
        return profile_fields(type(self.hump)) + (("spacing",) if self.n_humps > 1 else ())


def street_layout(street: Street) -> StreetLayout:
    """Check that `street` can be swept, and describe it.

    A swept street is `n` copies of one hump at equal spacing (as `Street.equally_spaced`
    builds it), driven at constant speed: a speed profile is written for one layout and
    would not follow the spacing.

    Raises:
        ValueError: the humps differ, are not equally spaced, or a speed profile is given.
    """
    import jax
    import numpy as np

    if street.speed_profile is not None:
        raise ValueError("road: a street sweep drives at constant speed; this street has a "
                         "speed_profile (accepted: speed_profile = None)")
    first = street.humps[0]
    leaves = jax.tree_util.tree_leaves(first)
    for i, hump in enumerate(street.humps[1:], 1):
        same = type(hump) is type(first) and all(
            np.array_equal(np.asarray(a), np.asarray(b))
            for a, b in zip(leaves, jax.tree_util.tree_leaves(hump), strict=True)
        ) and getattr(hump, "n_bars", None) == getattr(first, "n_bars", None)
        if not same:
            raise ValueError(f"road: a street sweep needs identical humps; Street.humps[{i}] = "
                             f"{hump!r} differs from Street.humps[0] = {first!r}")
    pos = np.asarray(street.positions, dtype=float)
    spacing = None
    if pos.size > 1:
        gaps = np.diff(pos)
        if not np.allclose(gaps, gaps[0], rtol=1e-12, atol=0.0):
            raise ValueError(f"road: a street sweep needs equally spaced humps; "
                             f"Street.positions = {pos.tolist()} m are not (use "
                             f"Street.equally_spaced)")
        spacing = float(gaps[0])
    return StreetLayout(profile=_kind_of(type(first)), hump=first, n_humps=int(pos.size),
                        spacing=spacing, first_at=float(pos[0]), street=street)


def street_at(street: Street, values: Mapping) -> Street:
    """`street` (equally spaced copies of one hump) with the swept `values` put in.

    Args:
        street: the street swept.
        values: profile fields and "spacing" (m), by name.

    Traceable: under `vmap` the values are tracers and the constructors' checks are skipped
    (every combination was checked concretely when the grid was made).
    """
    import jax.numpy as jnp

    n = len(street.humps)
    kw = {k: v for k, v in values.items() if k != "spacing"}
    hump = dataclasses.replace(street.humps[0], **kw) if kw else street.humps[0]
    positions = street.positions
    if "spacing" in values:
        positions = street.positions[0] + values["spacing"] * jnp.arange(n, dtype=float)
    return dataclasses.replace(street, humps=(hump,) * n, positions=positions)


# --------------------------------------------------------------------------- schema


@functools.cache
def _range_table(unit: str) -> Table:
    """A range of an axis's values: `{start, stop, step}` or `{start, stop, num}`."""
    unit = "" if unit == "1" else unit
    return Table((Key("start", Number(unit=unit), required=True, help="first value"),
                  Key("stop", Number(unit=unit), required=True,
                      help="last value (included when it lies on the step's grid)"),
                  Key("step", Number(lo=0.0, lo_open=True, unit=unit), help="spacing"),
                  Key("num", Number(lo=1, hi=MAX_GRID_POINTS, integer=True),
                      help="number of values, ends included")),
                 exactly_one=("step", "num"))


def _axis(unit: str, lo=None, hi=None, lo_open=False, hi_open=False) -> OneOf:
    """What a grid axis takes: a number, a list of numbers, a range table or a string."""
    value = Number(lo, hi, lo_open, hi_open, "" if unit == "1" else unit)
    return OneOf(value, ListOf(value, min_len=1), _range_table(unit),
                 Text(note="'45,50,55', 'START:STOP:STEP' or 'START:STOP:num=N'"))


def _grid_table(axes: Mapping, extra=None) -> Table:
    """A `[grid]` table of the axes `axes` (name -> (unit, long name, lo, hi, lo_open,
    hi_open)), each in its unit and range, and of any other axis of kind `extra`."""
    return Table(tuple(Key(name, _axis(unit, lo, hi, lo_open, hi_open), help=long_name)
                       for name, (unit, long_name, lo, hi, lo_open, hi_open) in axes.items()),
                 extra=extra, noun="grid axis")


#: The `[grid]` of a sweep over a street whose profile is known when the grid is built: any
#: axis name is taken here, and `SweepGrid` refuses those the street does not have.
_STREET_GRID = _grid_table({"speed": AXES["speed"]}, extra=_axis(""))


def _street_road_table(fields) -> Table:
    """The `[road]` of a sweep over a street: the street's layout and the fixed fields
    `fields` of its profile (the profile checks their ranges)."""
    return Table((
        Key("profile", Text(tuple(PROFILES), fold=_spelt, note="- may stand for _"),
            help="the hump profile of the street"),
        Key("n_humps", Number(lo=1, integer=True), help="number of humps (1)"),
        Key("spacing", Number(lo=0.0, lo_open=True, unit="m"),
            help="start-to-start distance of the humps, m"),
        Key("first_at", Number(unit="m"), help="where the first hump starts, m (20)"),
        Key("enveloping", Text(("none", "moving_average", "tandem_cam")),
            help="tyre enveloping (none)"),
        Key("contact_length", Number(lo=0.0, lo_open=True, unit="m"),
            help="contact length of the moving_average enveloping, m"),
    ) + tuple(Key(name, Number(), help="a fixed field of the profile") for name in fields))


#: The `[sweep]` table of a sweep configuration: `SweepSettings` fields and `chunk_size`.
SETTINGS_TABLE = Table((
    Key("t_end", Number(lo=0.0, lo_open=True, unit="s"), help="simulated time of each point"),
    Key("t_transient", Number(lo=0.0, unit="s"), help="start of the metrics' window"),
    Key("dt_save", Number(lo=0.0, lo_open=True, unit="s"), help="spacing of the saved states"),
    Key("dt", Number(lo=0.0, lo_open=True, hi=DT_MAX, unit="s"),
        help="fixed RK4 step (else adaptive)"),
    Key("rtol", Number(lo=0.0, lo_open=True, hi=RTOL_MAX),
        help="relative tolerance of the solver"),
    Key("atol", Number(lo=0.0, lo_open=True, hi=ATOL_MAX),
        help="absolute tolerance of the solver"),
    Key("max_steps", Number(lo=1, integer=True), help="solver step limit"),
    Key("x0", Text(("equilibrium", "seed")), help="initial state"),
    Key("metrics", ListOf(Text(SWEEP_METRICS, note=", ".join(
        f"{old!r} is called {new!r} now" for old, new in LEGACY_METRICS.items())), min_len=1),
        help="the metrics stored"),
    Key("seat", Number(unit="m"), help="seat position ahead of the centre of mass"),
    Key("t_settle", Number(lo=0.0, unit="s"), help="record kept after a street's passage"),
    Key("window", Text(STREET_WINDOWS), help="window of a street's metrics"),
    Key("chunk_size", Number(lo=1, integer=True), help="points per block"),
))


def sweep_schema(profile: str | None = None) -> Table:
    """The schema of a sweep configuration: `[grid]`, `[sweep]`, `[vehicle]` and `[road]`.

    Over the seed's hump road (`profile` None) `[road]` holds `Street.seed`'s arguments and `[grid]`
    the axes of `AXES`. With `profile`, the `[road] profile` of the file, the sweep is over
    a street of that profile: `[road]` holds its layout and fixed fields, and `[grid]` the
    speed and the profile's axes of `STREET_AXES` (all of them, for a name that is not a
    profile: the `profile` key refuses it).
    """
    if profile is None:
        grid, road = _grid_table(AXES), fields_table(SeedRoadFields)
    else:
        key = _spelt(profile) if isinstance(profile, str) else None
        if key in PROFILES:
            axes = [*profile_fields(PROFILES[key]), "spacing"]
            fields = [f.name for f in dataclasses.fields(PROFILES[key])]
        else:
            axes = list(STREET_AXES)
            fields = sorted({f.name for cls in PROFILES.values() for f in dataclasses.fields(cls)})
        grid = _grid_table({"speed": AXES["speed"]} | {name: STREET_AXES[name] for name in axes})
        road = _street_road_table(fields)
    return Table((Key("grid", grid, default={}, help="the swept axes and their values"),
                  Key("sweep", SETTINGS_TABLE, default={}, help="numerical settings"),
                  Key("vehicle", fields_table(Vehicle), default={},
                      help="fields of jaxhump.Vehicle"),
                  Key("road", road, default={}, help="the road's fixed values")),
                 noun="table")


# --------------------------------------------------------------------------- grid


def parse_axis(name: str, spec, table=None) -> np.ndarray:
    """Values of one axis from a list, a number, a range dict or a 'a:b:step' string."""
    if isinstance(spec, str):
        spec = spec.strip()
        if ":" in spec:
            parts = spec.split(":")
            if len(parts) != 3:
                raise ValueError(
                    f"{name} = {spec!r}: a range is START:STOP:STEP or START:STOP:num=N"
                )
            try:
                start, stop = float(parts[0]), float(parts[1])
                if parts[2].startswith("num="):
                    spec = {"start": start, "stop": stop, "num": int(parts[2][4:])}
                else:
                    spec = {"start": start, "stop": stop, "step": float(parts[2])}
            except ValueError:
                raise ValueError(
                    f"{name} = {spec!r}: a range is START:STOP:STEP or START:STOP:num=N "
                    f"with numbers"
                ) from None
        else:
            try:
                spec = [float(v) for v in spec.split(",") if v.strip()]
            except ValueError:
                raise ValueError(
                    f"{name} = {spec!r} is not a number or a list of numbers"
                ) from None
    unit, _, lo, hi, lo_open, hi_open = (AXES if table is None else table)[name]
    if isinstance(spec, Mapping):
        spec = load(_range_table(unit), spec, at=(name,))
        start, stop = float(spec["start"]), float(spec["stop"])
        if stop < start:
            raise ValueError(f"{name}: range bounds reversed, start = {start:g} > stop = {stop:g}")
        if "step" in spec:
            step = float(spec["step"])
            # Counted before any array is made: a tiny step would ask for terabytes.
            n_est = (stop - start) / step + 1.0
            if not n_est <= MAX_GRID_POINTS:
                raise ValueError(
                    f"{name}: the range {start:g}:{stop:g}:{step:g} holds {n_est:.3g} values, "
                    f"more than a sweep grid may hold ({MAX_GRID_POINTS:.0e} points); "
                    f"use a larger step"
                )
            # The relative slack keeps STOP in the range when it lies on the step's grid.
            n = int(math.floor((stop - start) / step * (1 + 1e-12) + 1e-9)) + 1
            values = start + step * np.arange(n)
        else:
            num = spec["num"]
            if num > 1 and stop == start:
                raise ValueError(
                    f"{name}: num = {num} points in the empty range [{start:g}, {stop:g}]"
                )
            values = np.linspace(start, stop, int(num))
    else:
        try:
            values = np.atleast_1d(np.asarray(spec, dtype=float))
        except (TypeError, ValueError):
            raise ValueError(
                f"{name} = {spec!r} is not a number, a list of numbers or a range"
            ) from None
    if values.ndim != 1 or values.size == 0:
        raise ValueError(f"{name}: empty list of values (accepted: one or more numbers)")
    check_real(name, values, lo=lo, hi=hi, lo_open=lo_open, hi_open=hi_open,
               unit="" if unit == "1" else unit)
    values = np.sort(values)
    if np.any(np.diff(values) == 0.0):
        dup = values[:-1][np.diff(values) == 0.0][0]
        raise ValueError(f"{name}: the value {dup:g} is given twice")
    return values


class SweepGrid:
    """The swept parameters and their values, over the seed's hump road or over a street.

    Over the seed's hump road (the default): speed x width x duty x height (x A x sigma).
    Over a `Street` (`road=` a street of one hump profile, equally spaced): speed x the
    profile's fields given as keywords by the profile's names (`h=...`, `length=...`) x
    `spacing`; the street's other values stay fixed.

    Args:
        speed: speeds, km/h, > 0.
        width: hump period lengths s = s1 + s2, m, > 0; default the road's. (Over a street
            of `RumbleBars`: the bar width.)
        duty: duty ratios delta = s1 / s, in (0, 1); default the road's.
        height: hump heights h, m, >= 0; default the road's.
        A: roughness amplitudes, m (optional axis).
        sigma: roughness frequency ratios (optional axis).
        road: the seed's road (`Street.seed`) whose values fill the axes not given, or
            the `Street` swept.
        **street_axes: over a street, the profile's fields and `spacing` (m) to sweep.

    Each axis is a number, a list of numbers, a range `{"start", "stop", "step"}` (stop
    included when on the step grid) or `{"start", "stop", "num"}`, or a string
    `"45,50,55"`, `"45:70:0.2"` or `"45:70:num=126"`. Values are sorted; duplicates,
    empty or reversed ranges, values outside an axis's range, axes the road does not have
    and grids of more than `MAX_GRID_POINTS` points (counted before any array is made) raise
    `ValueError`. Over a street, every combination of the profile's values is built once
    here, so its constructor refuses what it refuses (a round-top hump taller than half its
    length, humps that overlap at the smallest spacing, ...).

    Example:
        >>> import jaxhump
        >>> grid = jaxhump.SweepGrid(speed="45:55:5", width=[0.8, 1.0], duty=0.5, height=0.02)
        >>> grid.shape
        (3, 2, 1, 1)
        >>> street = jaxhump.Street.equally_spaced(jaxhump.RoundTop(), 3, 60.0)
        >>> jaxhump.SweepGrid(speed=[20.0, 30.0], h=[0.05, 0.075], road=street).names
        ('speed', 'h')
    """

    def __init__(self, speed, width=None, duty=None, height=None, A=None, sigma=None,
                 *, road: Street | None = None, **street_axes):
        road = Street.seed() if road is None else road
        given = {"speed": speed, "width": width, "duty": duty, "height": height, "A": A,
                 "sigma": sigma}
        self.road = road
        self.axes: dict[str, np.ndarray] = {}
        if not isinstance(road, Street):
            raise TypeError(f"road must be a jaxhump.Street (Street.seed for the seed's road), "
                            f"got {type(road).__name__}")
        seed = road.seed_layout()
        if seed is None:
            self.layout = street_layout(road)
            self._street_axes(given, street_axes)
        else:
            self.layout = None
            if street_axes:
                raise ValueError(f"unknown grid axis/axes {sorted(street_axes)}; accepted: "
                                 f"{list(AXES)}")
            self._hump_road_axes(given, seed)
        if self.size > MAX_GRID_POINTS:
            raise ValueError(
                f"the grid {'x'.join(map(str, self.shape))} holds {self.size:.3g} points, more "
                f"than a sweep grid may hold ({MAX_GRID_POINTS:.0e}); use fewer values"
            )
        if self.layout is not None:
            self.longest_hump = _check_street_grid(self)

    def _hump_road_axes(self, given, seed):
        width = seed["s1"] + seed["s2"]
        defaults = {"width": width, "duty": seed["s1"] / width, "height": seed["h"]}
        for name in AXES:
            spec = given[name]
            if spec is None:
                if name in _REQUIRED_AXES:
                    if name == "speed":
                        raise ValueError("speed: the grid needs speeds, km/h (none given)")
                    spec = defaults[name]
                else:
                    continue
            self.axes[name] = parse_axis(name, spec)

    def _street_axes(self, given, street_axes):
        if given["speed"] is None:
            raise ValueError("speed: the grid needs speeds, km/h (none given)")
        named = {k: v for k, v in given.items() if k != "speed" and v is not None}
        named.update(street_axes)
        accepted = self.layout.axes
        unknown = sorted(set(named) - set(accepted))
        if unknown:
            raise ValueError(
                f"unknown grid axis/axes {unknown} for a street of {self.layout.profile} humps; "
                f"accepted: {list(accepted)}"
                + ("" if self.layout.n_humps > 1 else " (one hump: no spacing)")
            )
        self.axes["speed"] = parse_axis("speed", given["speed"])
        for name in accepted:
            if named.get(name) is not None:
                self.axes[name] = parse_axis(name, named[name], STREET_AXES)

    @classmethod
    def from_dict(cls, spec: Mapping, *, road: Street | None = None) -> "SweepGrid":
        """A grid from a mapping of axis names to specs, checked as a TOML `[grid]` table.

        Over a street, the axes its profile has are checked when the grid is built.
        """
        over_street = isinstance(road, Street) and road.seed_layout() is None
        spec = load(_STREET_GRID if over_street else _grid_table(AXES), spec,
                    at=("grid",))
        if spec.get("speed") is None:
            raise ValueError("speed: the grid needs speeds, km/h (none given: give --speed or "
                             "'speed' in the [grid] table)")
        return cls(**spec, road=road)

    @property
    def road_kind(self) -> str:
        """"hump_road" (the seed's periodic road) or "street"."""
        return "hump_road" if self.layout is None else "street"

    def axis_attrs(self, name: str) -> dict:
        """CF attributes (`units`, `long_name`) of axis `name`."""
        table = AXES if self.layout is None or name == "speed" else STREET_AXES
        unit, long_name = table[name][:2]
        if self.layout is not None and name != "spacing" and name != "speed":
            long_name = f"{long_name} ({type(self.layout.hump).__name__}.{name})"
        return {"units": unit, "long_name": long_name}

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(self.axes)

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(v.size for v in self.axes.values())

    @property
    def size(self) -> int:
        return math.prod(self.shape)

    def to_json(self) -> dict:
        return {k: [float(x) for x in v] for k, v in self.axes.items()}

    def __repr__(self) -> str:
        inner = ", ".join(f"{k}={v.size}" for k, v in self.axes.items())
        return f"SweepGrid({inner}; {self.size} points)"


def _check_street_grid(grid: SweepGrid):
    """Build every combination of the swept profile values (refused as the constructor
    refuses them) and the street at the smallest spacing; return the longest hump."""
    import itertools

    layout = grid.layout
    names = [n for n in grid.names if n not in ("speed", "spacing")]
    spacing = float(grid.axes["spacing"][0]) if "spacing" in grid.axes else layout.spacing
    longest, length = layout.hump, -1.0
    for values in itertools.product(*(grid.axes[n] for n in names)):
        hump = dataclasses.replace(layout.hump, **{n: float(v) for n, v in zip(names, values)})
        if float(hump.length) > length:
            longest, length = hump, float(hump.length)
        if layout.n_humps > 1:
            Street.equally_spaced(hump, layout.n_humps, spacing, first_at=layout.first_at,
                                  enveloping=layout.street.enveloping, t_on=layout.street.t_on)
    return longest


# --------------------------------------------------------------------------- settings


@dataclasses.dataclass(frozen=True)
class SweepSettings:
    """Numerical settings of every grid point of a sweep.

    Attributes:
        t_end: simulated time of each point over the hump road, s.
        t_transient: start of the window the metrics use over the hump road, s, in
            [0, t_end).
        dt_save: spacing of the saved states, s.
        dt: fixed RK4 step, s; None (default) for adaptive Dopri8 with `rtol`, `atol`.
        rtol, atol: tolerances of the adaptive controller.
        max_steps: solver step limit; default about 20000 per simulated second.
        x0: initial state, "equilibrium" (default) or "seed" (eq. 14).
        metrics: names of the stored metrics, from the registry (`SWEEP_METRICS`:
            "rms_body_acc", "p2p_disp", "wk_rms", "vdv", "mtvv", ...; each stored with its
            unit and description).
        seat: seat position ahead of the centre of mass, m, for the seat metrics ("wk_rms",
            "rms_seat_acc", "vdv", ...); 0 (default) is the centre of mass.
        t_settle: over a street, the record kept after the slowest, longest passage's last
            wheel leaves the last hump, s (as in `comfort_vs_speed`).
        window: over a street, the window of the metrics: "passage" (default: first wheel
            on the first hump to last wheel off the last), "passage+settle" or "record".

    Over a street every point drives from rest at t = 0 (its static equilibrium) onto the
    street, as `comfort_vs_speed` does; `t_end` and `t_transient` are not used there.

    Example:
        >>> import jaxhump
        >>> jaxhump.SweepSettings(t_end=4.0, t_transient=2.0).metrics
        ('rms_body_acc', 'p2p_disp')
    """

    t_end: float = 20.0
    t_transient: float = 10.0
    dt_save: float = 1e-3
    dt: float | None = None
    rtol: float = 1e-8
    atol: float = 1e-10
    max_steps: int | None = None
    x0: str = "equilibrium"
    metrics: tuple[str, ...] = ("rms_body_acc", "p2p_disp")
    seat: float = 0.0
    t_settle: float = 3.0
    window: str = "passage"

    def __post_init__(self):
        check_real("t_end", self.t_end, lo=0.0, lo_open=True, unit="s")
        check_real("t_transient", self.t_transient, lo=0.0, hi=float(self.t_end), hi_open=True,
                   unit="s")
        window = float(self.t_end) - float(self.t_transient)
        check_real("dt_save", self.dt_save, lo=0.0, hi=window, lo_open=True, unit="s")
        check_solver_options(rtol=self.rtol, atol=self.atol, dt=self.dt)
        if self.max_steps is not None:
            check_int("max_steps", self.max_steps, 1)
        if self.x0 not in ("equilibrium", "seed"):
            raise ValueError(f"x0 = {self.x0!r} is not one of 'equilibrium', 'seed'")
        check_real("seat", self.seat, unit="m")
        check_real("t_settle", self.t_settle, lo=0.0, unit="s")
        if self.window not in STREET_WINDOWS:
            raise ValueError(f"window = {self.window!r} is not one of {list(STREET_WINDOWS)}")
        metrics = (self.metrics,) if isinstance(self.metrics, str) else tuple(self.metrics)
        object.__setattr__(self, "metrics", metrics)
        if not metrics:
            raise ValueError(f"metrics: empty; accepted: {list(SWEEP_METRICS)}")
        for m in metrics:
            if m in LEGACY_METRICS:
                raise ValueError(f"metric {m!r} is called {LEGACY_METRICS[m]!r} now (the "
                                 f"metric registry's name); accepted: {list(SWEEP_METRICS)}")
            if m not in SWEEP_METRICS:
                raise ValueError(f"metric {m!r} is not one of {list(SWEEP_METRICS)}")
        if len(set(metrics)) != len(metrics):
            raise ValueError(f"metrics {list(metrics)} name one metric twice")

    @property
    def n_save(self) -> int:
        return int(round((self.t_end - self.t_transient) / self.dt_save)) + 1


def load_sweep_config(path) -> dict:
    """Read a sweep's TOML file: `[grid]`, `[sweep]` and optional `[vehicle]`, `[road]`.

    `[grid]` maps axis names to specs (see `SweepGrid`); `[sweep]` holds `SweepSettings`
    fields and `chunk_size`; `[vehicle]` and `[road]` hold the fixed parameters. A `[road]`
    with `profile = "round_top"` (or "sinusoidal", "flat_top", "trapezoid", "rumble_bars")
    sweeps a street of that profile: its other keys are the profile's fixed fields,
    `n_humps`, `spacing`, `first_at` (m), `enveloping` ("none", "moving_average",
    "tandem_cam") and `contact_length` (m, of the moving average); the `[grid]` axes are
    then the speed, the profile's fields and `spacing`. Every key is checked by the
    schema of `sweep_schema` before anything is built.

    Returns:
        A dict with keys "grid", "sweep", "vehicle", "road" (tables; missing ones empty;
        TOML arrays as tuples).

    Raises:
        FileNotFoundError: no such file.
        ValueError: bad TOML, or an unknown table or key, or a value of the wrong type or
            out of range: one line naming the file, the key, its value and what is accepted.

    Example:
        >>> cfg = load_sweep_config("sweep.toml")  # doctest: +SKIP
    """
    data = read_toml(path, "sweep configuration")
    road = data.get("road")
    profile = road.get("profile") if isinstance(road, Mapping) else None
    return load(sweep_schema(profile), data, f"sweep configuration {str(path)!r}")


# --------------------------------------------------------------------------- blocks


def block_shape(shape: Sequence[int], chunk_size: int) -> tuple[int, ...]:
    """Shape of the work blocks: whole trailing axes first, at most `chunk_size` points."""
    rem = int(chunk_size)
    out = []
    for n in reversed(shape):
        b = max(1, min(n, rem))
        out.append(b)
        rem = max(1, rem // b)
    return tuple(reversed(out))


def block_slices(shape, block, index) -> tuple[slice, ...]:
    """The grid region of block `index` (the last blocks along an axis may be short)."""
    return tuple(slice(i * b, min((i + 1) * b, n)) for i, b, n in zip(index, block, shape))


def block_lanes(grid: SweepGrid, block, index) -> dict[str, np.ndarray]:
    """The parameter values of one block's lanes, edge blocks padded with the edge value."""
    per_axis = []
    for values, i, b in zip(grid.axes.values(), index, block):
        idx = np.minimum(i * b + np.arange(b), values.size - 1)
        per_axis.append(values[idx])
    mesh = np.meshgrid(*per_axis, indexing="ij")
    return {name: m.reshape(-1) for name, m in zip(grid.names, mesh)}



def block_counts(shape: Sequence[int], block: Sequence[int]) -> tuple[int, ...]:
    """Number of blocks along each axis."""
    return tuple(math.ceil(n / b) for n, b in zip(shape, block))
