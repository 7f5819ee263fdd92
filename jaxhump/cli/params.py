"""Vehicle and road parameters from TOML files and command-line overrides."""

from __future__ import annotations

import dataclasses
import functools

from ..core.files import read_toml
from ..core.schema import Key, ListOf, Number, Table, Text, fields_table, load

__all__ = ["load_params", "params_schema", "add_param_arguments", "params_from_args",
           "add_road_arguments", "road_from_args", "PROFILE_NAMES", "ENVELOPING_NAMES"]

# The vehicle and road types (and JAX behind them) are imported only when parameters are
# built, so that adding the arguments to a parser costs nothing.


def load_params(path, *, street: bool = True) -> dict:
    """Read and check a TOML file with optional `[vehicle]`, `[road]` and `[street]` tables.

    Args:
        path: the file.
        street: whether a `[street]` table is accepted (by a command with the street
            options of `add_road_arguments`).

    Returns:
        `{"vehicle": {...}, "road": {...}}` (and `"street"`), absent tables empty; see
        `params_schema` for the keys.

    Raises:
        FileNotFoundError: the file does not exist.
        ValueError: the file is not valid TOML, or a table or key is unknown or of the wrong
            type (one line naming the file, the key, its value and what is accepted).
    """
    data = read_toml(path, "parameter file")
    return load(params_schema(street=street), data, f"parameter file {str(path)!r}")


@functools.cache
def params_schema(*, street: bool = True) -> Table:
    """The schema of a `--params` file: `[vehicle]`, `[road]` (and `[street]`) tables.

    `[vehicle]` holds `Vehicle` fields and `[road]` the seed road's (`Street.seed`), as they name
    them (numbers; the switches `true` or `false`; `rear_wheel` "lag" or "seed"); the
    classes check their ranges. `[street]` holds the options of a street of standard humps
    (`add_road_arguments`), with `_` for `-` and the profile's fields in `[street.hump]`.
    """
    from ..model.vehicle import Vehicle
    from ..road.seed import SeedRoadFields

    keys = (Key("vehicle", fields_table(Vehicle), default={},
                help="fields of jaxhump.Vehicle, over the --vehicle-preset"),
            Key("road", fields_table(SeedRoadFields), default={},
                help="parameters of the seed's road jaxhump.Street.seed"))
    if street:
        keys += (Key("street", STREET_TABLE, default={},
                     help="a street of standard humps, as the street options give it"),)
    return Table(keys, noun="table")


def add_param_arguments(parser) -> None:
    """Add `--params FILE`, `--vehicle-preset NAME`, `--vehicle KEY=VALUE ...`, `--road ...`."""
    parser.add_argument(
        "--params", metavar="FILE", help="TOML file with [vehicle] and [road] tables"
    )
    parser.add_argument(
        "--vehicle-preset", metavar="NAME", default=None,
        help="start from a vehicle of the library (`jaxhump vehicles` lists them; default: "
        "the seed's Table 1); --params and --vehicle KEY=VALUE override its fields",
    )
    parser.add_argument(
        "--vehicle", nargs="+", default=[], metavar="KEY=VALUE",
        help="vehicle parameters, names as in the paper (m_b=1180 k_f2=36952 ...)",
    )
    parser.add_argument(
        "--road", nargs="+", default=[], metavar="KEY=VALUE",
        help="road parameters (h=0.02 s1=0.5 s2=0.5 A=0.0015 sigma=10 t_on=0 n_humps=20 ...)",
    )


def _parse_pairs(pairs, where: str) -> dict:
    out = {}
    for pair in pairs:
        if "=" not in pair:
            raise ValueError(f"{where} expects KEY=VALUE, got {pair!r}")
        key, value = pair.split("=", 1)
        try:
            out[key] = float(value)
        except ValueError:
            out[key] = value
    return out


def _check_pairs(pairs: dict, cls, where: str) -> None:
    """Refuse command-line KEY=VALUE pairs that name no field of `cls`, or give no number."""
    accepted = [f.name for f in dataclasses.fields(cls)]
    unknown = sorted(set(pairs) - set(accepted))
    if unknown:
        raise ValueError(f"unknown key(s) {unknown} in {where} parameters; accepted: "
                         f"{sorted(accepted)}")
    # Named here: the fields' converters would only say "could not convert string to float".
    for key, value in pairs.items():
        if key != "rear_wheel" and not isinstance(value, (int, float)):
            raise ValueError(f"{where} parameter {key} = {value!r} is not a number")


def params_from_args(args, road_defaults: dict | None = None, tables: dict | None = None):
    """Build the vehicle and road from a preset, a TOML file and KEY=VALUE overrides.

    The vehicle starts from `--vehicle-preset` (default the seed's Table 1); the TOML
    file's fields (checked by `load_params`) override it, then `tables` (`{"vehicle": {...},
    "road": {...}}`, fields another file's schema checked, e.g. a sweep configuration's),
    and the KEY=VALUE pairs win over all.

    Returns:
        `(Vehicle, Street)`: the vehicle and the seed's road (`Street.seed`).
    """
    from ..model.vehicle import Vehicle
    from ..road.seed import SeedRoadFields, seed_street

    vehicle_kw, road_kw = {}, dict(road_defaults or {})
    if getattr(args, "params", None):
        # A [street] table only where the command has the street options to read it.
        data = load_params(args.params, street=hasattr(args, "profile"))
        vehicle_kw.update(data["vehicle"])
        road_kw.update(data["road"])
    vehicle_kw.update((tables or {}).get("vehicle", {}))
    road_kw.update((tables or {}).get("road", {}))
    for where, option, cls, kw in (("vehicle", "--vehicle", Vehicle, vehicle_kw),
                                   ("road", "--road", SeedRoadFields, road_kw)):
        pairs = _parse_pairs(getattr(args, where), option)
        _check_pairs(pairs, cls, where)
        kw.update(pairs)
    name = getattr(args, "vehicle_preset", None)
    if name is None:
        return Vehicle(**vehicle_kw), seed_street("road ", **road_kw)
    from ..model.vehicles import preset

    return preset(name, **vehicle_kw), seed_street("road ", **road_kw)


# -- the road as a street of standard humps: --profile and its options ---------------------

#: `--profile` names: the seed's periodic trapezoids (`--road`), or a standard profile of
#: `jaxhump.standard_profiles()` (written with hyphens there; underscores are accepted).
PROFILE_NAMES = ("seed", "round-top", "sinusoidal", "flat-top", "trapezoid", "rumble-bars")
#: The profile classes by `--profile` name (`jaxhump.road.profiles`), imported when used.
_PROFILE_CLASSES = {"round-top": "RoundTop", "sinusoidal": "Sinusoidal", "flat-top": "FlatTop",
                    "trapezoid": "Trapezoid", "rumble-bars": "RumbleBars"}
ENVELOPING_NAMES = ("none", "moving_average", "tandem_cam")
#: `--hump` names that stand for a profile's field (`height=0.075` is `h=0.075`).
_HUMP_ALIASES = {"height": "h"}


def _positive(unit: str) -> Number:
    return Number(lo=0.0, lo_open=True, unit=unit)


def _hyphens(name: str) -> str:
    """A profile's name as `--profile` spells it (`_` may stand for `-`)."""
    return name.replace("_", "-")


#: A `[street]` table of a `--params` file: the street options, `_` for `-`. The command
#: line's options win over the table, and the table over `_STREET_DEFAULTS`.
STREET_TABLE = Table((
    Key("profile", Text(PROFILE_NAMES, fold=_hyphens, note="_ may stand for -"),
        help="hump profile (seed: the seed's trapezoids of [road])"),
    Key("hump", Table(extra=Number(), noun="field"),
        help="the profile's fields, m (n_bars a count; height stands for h), checked for "
        "the profile"),
    Key("humps", Number(lo=1, integer=True), help="number of equally spaced humps (1)"),
    Key("spacing", _positive("m"), help="start-to-start distance of the humps, m"),
    Key("positions", ListOf(Number(unit="m"), min_len=1),
        help="where each hump starts, m (instead of humps and spacing)"),
    Key("first_at", Number(unit="m"), help="where the first hump starts, m (20)"),
    Key("enveloping", Text(ENVELOPING_NAMES), help="tyre enveloping (none)"),
    Key("contact_length", _positive("m"), help="tyre contact length, m (0.2)"),
    Key("tyre_radius", _positive("m"), help="unloaded tyre radius of the tandem cams, m (0.3)"),
    Key("slow_to", _positive("km/h"), help="speed the driver brakes to for every hump, km/h"),
    Key("slow_from", _positive("km/h"), help="cruising speed of the slow_to profile, km/h (50)"),
    Key("braking", _positive("m/s^2"), help="deceleration before each hump, m/s^2 (1.5)"),
    Key("acceleration", _positive("m/s^2"), help="acceleration after each hump, m/s^2 (1.0)"),
))
_STREET_KEYS = STREET_TABLE.names
_STREET_DEFAULTS = {"humps": 1, "first_at": 20.0, "enveloping": "none", "contact_length": 0.2,
                    "tyre_radius": 0.3, "slow_from": 50.0, "braking": 1.5,
                    "acceleration": 1.0}


def _profile_name(text: str) -> str:
    name = _hyphens(str(text))
    if name not in PROFILE_NAMES:
        raise ValueError(f"--profile = {text!r} is not one of {', '.join(PROFILE_NAMES)}")
    return name


def add_road_arguments(parser) -> None:
    """Add the options of a street of standard humps to a command's parser.

    `--profile NAME` (default `seed`: the seed's periodic trapezoids, set by `--road`),
    `--hump KEY=VALUE ...` (the profile's fields, `height` for `h`), `--humps N`,
    `--spacing M` or `--positions P,P,...`, `--first-at M`, `--enveloping
    {none,moving_average,tandem_cam}` with `--contact-length M` (and `--tyre-radius M` for
    the cams), and a driver slowing for every hump, `--slow-to KMH` (from `--slow-from KMH`,
    with `--braking` and `--acceleration` in m/s^2). `road_from_args` builds the road.
    Nothing is imported: the parser costs nothing.

    Example:
        >>> import argparse
        >>> from jaxhump.cli import add_road_arguments
        >>> p = argparse.ArgumentParser()
        >>> add_road_arguments(p)
        >>> p.parse_args(["--profile", "round_top", "--humps", "3"]).humps
        3
    """
    g = parser.add_argument_group(
        "street of standard humps (instead of the seed's periodic road)",
        "a --params file may hold the same in a [street] table (keys as the options, with _ "
        "for -); the options win over it",
    )
    g.add_argument("--profile", default=None, metavar="NAME",
                   help=f"hump profile: {', '.join(PROFILE_NAMES)} (default seed: the seed's "
                   "trapezoids, --road KEY=VALUE); _ may stand for -")
    g.add_argument("--hump", nargs="+", default=[], metavar="KEY=VALUE",
                   help="the profile's fields in m (round-top: h length; sinusoidal: h ramp "
                   "plateau; flat-top: h ramp plateau; trapezoid: h s1; rumble-bars: n_bars h "
                   "width pitch bevel); height= stands for h=")
    g.add_argument("--humps", type=int, default=None, metavar="N",
                   help="number of equally spaced humps (default 1)")
    g.add_argument("--spacing", type=float, default=None, metavar="M",
                   help="start-to-start distance of the humps, m (needed for --humps > 1)")
    g.add_argument("--positions", default=None, metavar="P,P,...",
                   help="where each hump starts, m, comma-separated (instead of --humps and "
                   "--spacing)")
    g.add_argument("--first-at", type=float, default=None, metavar="M",
                   help="where the first hump starts, m (default 20; with --humps)")
    g.add_argument("--enveloping", default=None, choices=ENVELOPING_NAMES,
                   help="tyre enveloping: none (point contact, default), moving_average "
                   "(over --contact-length), tandem_cam (Schmeitz's cams)")
    g.add_argument("--contact-length", type=float, default=None, metavar="M",
                   help="tyre contact length, m (default 0.2): the moving average's base, "
                   "or twice the cams' half contact length")
    g.add_argument("--tyre-radius", type=float, default=None, metavar="M",
                   help="unloaded tyre radius of the tandem cams, m (default 0.3)")
    g.add_argument("--slow-to", type=float, default=None, metavar="KMH",
                   help="the driver brakes to this speed for every hump, km/h (relative to "
                   "--slow-from: a scan scales the whole profile)")
    g.add_argument("--slow-from", type=float, default=None, metavar="KMH",
                   help="cruising speed the --slow-to profile is written for, km/h (default 50)")
    g.add_argument("--braking", type=float, default=None, metavar="M/S2",
                   help="deceleration before each hump with --slow-to, m/s^2 (default 1.5)")
    g.add_argument("--acceleration", type=float, default=None, metavar="M/S2",
                   help="acceleration after each hump with --slow-to, m/s^2 (default 1.0)")


def _hump_table(name: str) -> Table:
    """The `[street.hump]` table of profile `name`: its fields, and `height` for `h`."""
    from ..road import profiles

    fields = [f.name for f in dataclasses.fields(getattr(profiles, _PROFILE_CLASSES[name]))]
    aliases = [alias for alias, field in _HUMP_ALIASES.items() if field in fields]
    return Table(tuple(Key(field, Number()) for field in fields + aliases),
                 noun=f"field of a {name} hump")


def _street_settings(args) -> dict:
    """The street options: the command line over a `[street]` TOML table over the defaults."""
    table = {}
    if getattr(args, "params", None):
        table = dict(load_params(args.params)["street"])
        if "hump" in table:
            # The fields are those of the profile that the command line or the table names.
            name = _hyphens(str(getattr(args, "profile", None) or table.get("profile")))
            hump = table["hump"]
            if name in _PROFILE_CLASSES:
                hump = load(_hump_table(name), hump, f"parameter file {str(args.params)!r}",
                            at=("street", "hump"))
            table["hump"] = {_HUMP_ALIASES.get(k, k): v for k, v in hump.items()}
    given = {k: getattr(args, k, None) for k in _STREET_KEYS if k != "hump"}
    settings = dict(_STREET_DEFAULTS) | table | {k: v for k, v in given.items() if v is not None}
    pairs = _parse_pairs(getattr(args, "hump", []), "--hump")
    settings["hump"] = dict(table.get("hump", {})) | {_HUMP_ALIASES.get(k, k): v
                                                       for k, v in pairs.items()}
    if isinstance(settings.get("positions"), str):
        text = settings["positions"]
        try:
            settings["positions"] = [float(p) for p in text.split(",") if p.strip()]
        except ValueError:
            raise ValueError(f"--positions = {text!r} is not a comma-separated list of "
                             f"positions in m (e.g. 0,60,120)") from None
    for key in ("humps", "spacing", "positions", "first_at"):
        settings.setdefault(key, None)
    settings["explicit"] = {k for k, v in given.items() if v is not None} | set(table) | (
        {"hump"} if pairs else set())
    return settings


def _build_hump(name: str, fields: dict):
    import dataclasses as dc

    from ..road import profiles as _profiles

    cls = getattr(_profiles, _PROFILE_CLASSES[name])
    accepted = [f.name for f in dc.fields(cls)]
    unknown = sorted(set(fields) - set(accepted))
    if unknown:
        raise ValueError(f"--hump: unknown field(s) {unknown} of profile {name!r}; accepted: "
                         f"{accepted} (height= stands for h=)")
    for key, value in fields.items():
        if not isinstance(value, (int, float)) or isinstance(value, bool):
            raise ValueError(f"--hump {key} = {value!r} is not a number")
    if "n_bars" in fields:
        n = fields["n_bars"]
        if float(n) != int(n) or n < 1:
            raise ValueError(f"--hump n_bars = {n!r} is outside the accepted range: an "
                             f"integer >= 1")
        fields = fields | {"n_bars": int(n)}
    try:
        return cls(**fields)
    except (ValueError, TypeError) as err:
        raise ValueError(f"--hump: {err}") from None


def road_from_args(args, seed_road=None, *, periodic: bool = False):
    """The road of `add_road_arguments`' options: a `Street`, or `seed_road` for `seed`.

    Every value is checked by the constructor that takes it (`RoundTop`, `Street`,
    `MovingAverage`, `SpeedProfile.slowing_for`, ...), and its message is given with the
    option's name: `--hump: RoundTop.h = -0.01 m is outside the accepted range (0, 0.3] m`.
    Street options with `--profile seed`, and `--road` with another profile, are refused.

    Args:
        args: the parsed arguments (`argparse.Namespace`) of a parser that has
            `add_road_arguments` (and `add_param_arguments`, for `--params` and `--road`).
        seed_road: the road to return for `--profile seed` (e.g. from `params_from_args`).
        periodic: build the endless street `Street.periodic(hump, --spacing)` that speed
            scans need; `--humps`, `--positions` and `--slow-to` are refused then.

    Returns:
        `jaxhump.Street` (humps, positions, enveloping, speed profile) or `seed_road`.

    Raises:
        ValueError: a bad option, naming it, its value and the accepted range.

    Example:
        >>> import argparse
        >>> from jaxhump.cli import add_road_arguments, road_from_args
        >>> p = argparse.ArgumentParser()
        >>> add_road_arguments(p)
        >>> args = p.parse_args("--profile round_top --hump height=0.075 length=3.7 "
        ...                     "--humps 3 --spacing 60".split())
        >>> [float(x) for x in road_from_args(args).positions]
        [20.0, 80.0, 140.0]
    """
    s = _street_settings(args)
    name = _profile_name(s.get("profile") or "seed")
    if name == "seed":
        extra = sorted(k for k in s["explicit"] if k != "profile")
        if extra:
            flags = ", ".join("--" + k.replace("_", "-") for k in extra)
            raise ValueError(f"{flags}: options of a street of standard humps; give --profile "
                             f"({', '.join(PROFILE_NAMES[1:])}); the seed road takes --road "
                             f"KEY=VALUE")
        return seed_road
    if getattr(args, "road", None):
        raise ValueError(f"--road sets the seed road's fields; with --profile {name} give the "
                         f"hump's fields with --hump KEY=VALUE")
    from ..core.validation import check_int, check_real

    hump = _build_hump(name, s["hump"])
    if s["positions"] is not None and s["explicit"] & {"humps", "spacing", "first_at"}:
        raise ValueError("give --positions, or --humps with --spacing (and --first-at), not both")
    kwargs = {}
    env = s["enveloping"]
    if env not in ENVELOPING_NAMES:
        raise ValueError(f"--enveloping = {env!r} is not one of {', '.join(ENVELOPING_NAMES)}")
    # An option that the street would not use is refused, never ignored.
    unused = {"none": {"contact_length", "tyre_radius"}, "moving_average": {"tyre_radius"},
              "tandem_cam": set()}[env] & s["explicit"]
    if unused:
        flags = ", ".join("--" + k.replace("_", "-") for k in sorted(unused))
        raise ValueError(f"{flags}: not used with --enveloping {env}")
    unused = {"slow_from", "braking", "acceleration"} & s["explicit"]
    if unused and s.get("slow_to") is None:
        flags = ", ".join("--" + k.replace("_", "-") for k in sorted(unused))
        raise ValueError(f"{flags}: used only with --slow-to KMH")
    check_real("--contact-length", s["contact_length"], lo=0.0, lo_open=True, unit="m")
    if env == "moving_average":
        from ..road.enveloping import MovingAverage

        try:
            kwargs["enveloping"] = MovingAverage(s["contact_length"])
        except ValueError as err:
            raise ValueError(f"--contact-length: {err}") from None
    elif env == "tandem_cam":
        from ..road.enveloping import TandemCam

        try:
            kwargs["enveloping"] = TandemCam.from_tir(s["tyre_radius"],
                                                      0.5 * s["contact_length"])
        except ValueError as err:
            raise ValueError(f"--contact-length / --tyre-radius: {err}") from None
    from ..road.street import Street

    if periodic:
        given = {"humps", "positions", "slow_to"} & s["explicit"]
        if given:
            flags = ", ".join("--" + k.replace("_", "-") for k in sorted(given))
            raise ValueError(f"{flags}: a scan drives an endless street of one hump every "
                             f"--spacing M (it must repeat); give --spacing only")
        if s["spacing"] is None:
            raise ValueError("--spacing: a scan over standard humps needs the start-to-start "
                             "distance of its endless street, m")
        try:
            return Street.periodic(hump, s["spacing"], first_at=s["first_at"], **kwargs)
        except ValueError as err:
            text = str(err)
            raise ValueError(text if text.startswith("--") else f"--spacing: {text}") from None
    try:
        if s["positions"] is not None:
            import numpy as np

            positions = np.asarray(s["positions"], dtype=float)
            if positions.ndim != 1 or positions.size == 0:
                raise ValueError(f"--positions = {s['positions']!r}: give at least one "
                                 f"position in m")
            street = Street(humps=(hump,) * positions.size, positions=positions, **kwargs)
        else:
            check_int("--humps", s["humps"], 1)
            if s["humps"] > 1 and s["spacing"] is None:
                raise ValueError(f"--humps = {s['humps']} needs --spacing M (start-to-start "
                                 f"distance) or --positions")
            spacing = float(hump.length) if s["spacing"] is None else s["spacing"]
            check_real("--spacing", spacing, lo=float(hump.length), unit="m")
            check_real("--first-at", s["first_at"], unit="m")
            street = Street.equally_spaced(hump, int(s["humps"]), spacing,
                                           first_at=s["first_at"], **kwargs)
    except ValueError as err:
        text = str(err)
        if not text.startswith("--"):
            option = ("--contact-length" if "reach" in text
                      else "--positions" if s["positions"] is not None else "--spacing")
            text = f"{option}: {text}"
        raise ValueError(text) from None
    if s.get("slow_to") is not None:
        import dataclasses as dc

        from ..road.street import SpeedProfile

        try:
            profile = SpeedProfile.slowing_for(street, s["slow_from"], s["slow_to"],
                                               braking=s["braking"],
                                               acceleration=s["acceleration"])
        except ValueError as err:
            text = str(err)
            for key, option in (("cruise_kmh", "--slow-from"), ("crossing_kmh", "--slow-to"),
                                ("braking", "--braking"), ("acceleration", "--acceleration")):
                if text.startswith(key + " "):
                    text = option + text[len(key):]
            raise ValueError(text) from None
        street = dc.replace(street, speed_profile=profile)
    return street
