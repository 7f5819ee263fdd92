"""The TOML files of `jaxhump optimize`: a design file (`--config`) and a street spec (`--spec`).

A design file has one `[design]` table: the `DesignProblem` fields that a file can give and
the search settings (`starts`, `steps`, `learning_rate`, `seed`, `step_kmh`, `lyapunov`). A
street spec has `[street]` (the `StreetProblem` fields, with `[street.initial]` and
`[street.bounds]` and `enveloping_m` for the tyre's contact length), `[[fleet]]` (one table
per `Requirement`) and `[search]` (`starts`, `screen`, `seed`, `steps`, `inner`,
`learning_rate`, `step_kmh`).

The schemas give each key's type, unit and the range that holds whatever the other keys are;
`DesignProblem`, `StreetProblem` and `Requirement` check what relates several keys (a range's
ends, a variable of the chosen profile, a speed below the target), naming their fields.
"""

from __future__ import annotations

import jaxhump
from jaxhump.core.schema import Bool, Key, ListOf, Number, OneOf, Table, Text

from .seed_problem import _AGGREGATES, METRICS, VARIABLES
from .street import ISO_LABELS, PROFILE_KINDS, ROLES, STREET_METRICS

__all__ = ["DESIGN_FILE", "DESIGN_TABLE", "REQUIREMENT_TABLE", "SEARCH_KEYS", "STREET_SEARCH_TABLE",
           "STREET_SPEC", "STREET_TABLE"]


def _positive(unit: str = "", hi: float | None = None) -> Number:
    return Number(lo=0.0, hi=hi, lo_open=True, unit=unit)


def _pair(item: Number) -> ListOf:
    return ListOf(item, min_len=2, max_len=2)


def _integer(lo: int, hi: int | None = None) -> Number:
    return Number(lo=lo, hi=hi, integer=True)


#: Keys of a `[design]` table that set the search, not the `DesignProblem`.
SEARCH_KEYS = ("starts", "screen", "steps", "learning_rate", "seed", "step_kmh", "lyapunov")

#: The `[design]` table of a design file.
DESIGN_TABLE = Table((
    Key("v_min", _positive("km/h"), help="lowest legal speed"),
    Key("v_limit", _positive("km/h"), help="speed limit (above v_min)"),
    Key("width_bounds", _pair(_positive("m")), help="bounds (LO, HI) of the hump period s"),
    Key("duty_bounds", _pair(Number(lo=0.0, hi=1.0, lo_open=True, hi_open=True)),
        help="bounds (LO, HI) of the duty ratio delta"),
    Key("height_bounds", _pair(_positive("m")),
        help="bounds (LO, HI) of the hump height h, which then is a design variable"),
    Key("initial", Table(tuple(Key(name, Number(unit=unit)) for name, unit in VARIABLES.items())),
        help="initial layout, inside the bounds"),
    Key("metric", Text(METRICS), help="comfort metric"),
    Key("aggregate", Text(_AGGREGATES), help="aggregate over the legal speeds"),
    Key("softmax_scale", _positive("m/s^2"), help="temperature of the soft maximum"),
    Key("above_weight", Number(lo=0.0), help="weight of the discomfort just above the limit"),
    Key("above_span", _positive("km/h"), help="width of the speed band above the limit"),
    Key("n_speeds", _integer(1), help="speeds in the legal range"),
    Key("n_above", _integer(0), help="speeds in the band above the limit"),
    Key("n_phases", _integer(1), help="start phases per speed"),
    Key("t_on", Number(lo=0.0, unit="s"), help="time the front wheel enters the zone"),
    Key("window", _pair(Number(lo=0.0, unit="s")), help="(t_start, t_end) of the metric's window"),
    Key("dt", _positive("s", hi=0.01), help="fixed RK4 step of the objective"),
    Key("smoothing", _positive("m/s"), help="smoothing width of the damper switch"),
    Key("corner_width", _positive("m"), help="rounding of the trapezoid's corners"),
    Key("band_threshold", _positive("m/s^2"), help="metric level of bad vibration"),
    Key("gradient", Text(("forward", "reverse")), help="mode of the derivatives"),
    Key("starts", _integer(1), help="search starts"),
    Key("screen", _integer(0), help="designs screened over the whole box before the starts"),
    Key("steps", _integer(0), help="Adam steps per start"),
    Key("learning_rate", _positive(), help="Adam step size"),
    Key("seed", _integer(0), help="seed of the extra start points"),
    Key("step_kmh", _positive("km/h"), help="speed spacing of the verification scan"),
    Key("lyapunov", Bool(), help="compute the Lyapunov exponents of the report"),
))

#: A design file (`jaxhump optimize --config FILE`).
DESIGN_FILE = Table((Key("design", DESIGN_TABLE, default={}, help="the problem and the search"),),
                    noun="table")

#: Every design variable of a street, of any profile, and its unit.
_VARIABLES = {name: unit for kind in PROFILE_KINDS.values()
              for name, unit in kind["variables"].items()} | {"spacing": "m"}

#: One `[[fleet]]` table: a `Requirement`.
REQUIREMENT_TABLE = Table((
    Key("vehicle", Text(tuple(jaxhump.model.vehicles.vehicle_preset_names())), required=True,
        help="a vehicle preset"),
    Key("role", Text(ROLES), required=True, help="what the vehicle's requirement is"),
    Key("metric", Text(tuple(STREET_METRICS)), help="the metric of the threshold"),
    Key("threshold", OneOf(_positive(), Text(tuple(name for name, _, _ in ISO_LABELS))),
        help="in the metric's unit, or an ISO 2631-1 label (with metric mtvv)"),
    Key("speeds_kmh", _pair(_positive("km/h", hi=200.0)), help="(lo, hi) of the speeds"),
    Key("n_speeds", _integer(1), help="speeds sampled by the objective"),
    Key("maximise", Bool(), help="for role pass: reward crossing speeds above the floor"),
    Key("search_kmh", _positive("km/h", hi=200.0), help="with maximise: the top speed rewarded"),
    Key("weight", Number(lo=0.0), help="weight of the requirement's margin"),
))

#: The `[street]` table of a street spec: `StreetProblem` fields and `enveloping_m`.
STREET_TABLE = Table((
    Key("profile", Text(tuple(PROFILE_KINDS)), help="the standard hump profile"),
    Key("target_kmh", _positive("km/h", hi=130.0), help="the street's target speed"),
    Key("n_humps", _integer(1), help="humps on the street"),
    Key("verify_humps", _integer(1, 2), help="humps the verification drives over"),
    Key("initial", Table(tuple(Key(name, Number(lo=0.0, unit=unit))
                               for name, unit in _VARIABLES.items())),
        help="starting values of the profile's variables and the spacing"),
    Key("bounds", Table(tuple(Key(name, _pair(Number(lo=0.0, unit=unit)))
                              for name, unit in _VARIABLES.items())),
        help="(lo, hi) of the profile's variables and the spacing"),
    Key("design", ListOf(Text(tuple(_VARIABLES)), min_len=1), help="the variables that move"),
    Key("crossing_kmh", _positive("km/h", hi=130.0), help="speed drivers cross the humps at"),
    Key("between_kmh", _positive("km/h", hi=200.0), help="largest speed between humps"),
    Key("acceleration", _positive("m/s^2", hi=5.0), help="the driver between humps"),
    Key("braking", _positive("m/s^2", hi=5.0), help="the driver between humps"),
    Key("spacing_weight", Number(lo=0.0), help="weight of the humps per 100 m"),
    Key("x_seat", Number(lo=-5.0, hi=5.0, unit="m"), help="seat ahead of the centre of mass"),
    Key("approach", Number(lo=0.0, hi=100.0, unit="m"), help="road before the hump"),
    Key("settle", Number(lo=0.0, hi=30.0, unit="s"), help="record kept after the hump"),
    Key("dt", _positive("s", hi=0.005), help="fixed RK4 step of the objective"),
    Key("smoothing", Number(lo=0.0, unit="m/s"), help="smoothing of the model's switches"),
    Key("softness", _positive(hi=1.0), help="temperature of the soft maxima"),
    Key("enveloping_m", Number(lo=0.0, hi=1.0, unit="m"),
        help="contact length of the tyre's moving average (0: point contact)"),
))

#: The `[search]` table of a street spec: the settings of `design_street`.
STREET_SEARCH_TABLE = Table((
    Key("starts", _integer(1), help="search starts, run together"),
    Key("screen", _integer(0), help="designs screened over the whole box before the starts"),
    Key("seed", _integer(0), help="seed of the screen and the extra starts"),
    Key("steps", _integer(0), help="Adam steps"),
    Key("inner", _integer(1), help="Adam steps per multiplier update"),
    Key("learning_rate", _positive(), help="Adam step size"),
    Key("step_kmh", _positive("km/h"), help="speed spacing of the verification scans"),
))

#: A street spec (`jaxhump optimize --spec FILE`).
STREET_SPEC = Table((
    Key("street", STREET_TABLE, default={}, help="the street and its hump"),
    Key("fleet", ListOf(REQUIREMENT_TABLE, min_len=1), help="one table per requirement"),
    Key("search", STREET_SEARCH_TABLE, default={}, help="the search's settings"),
), noun="table")
