"""A street of standard humps for a fleet: design variables, bounds, requirements.

`StreetProblem` is the traffic engineer's problem: one standard hump profile (round-top,
sinusoidal, flat-top or the seed's trapezoid) repeated along a street at a spacing, and a
fleet of vehicles from `jaxhump.vehicles`, each with a role and a threshold. It is plain,
validated data: every field is checked here, once, before anything is compiled, and a bad
value is refused with its name, its value and the accepted range.

Default bounds, from national practice (sources in `jaxhump.RoundTop` and friends and in
docs/design.md):

- height 25-100 mm: the UK Highways (Road Humps) Regulations 1999;
- hump length at least 0.9 m (the same Regulations); round-top up to 8 m and sinusoidal
  ramps up to 4.8 m (the CROW 50 km/h hump of 12 cm has 4.8 m ramps) are judgements that
  cover the ITE 22 ft (6.7 m) table;
- flat-top ramp gradients 1:15 to 1:10 (TRL report 186), plateau 0-10 m (UK flat tops have
  7 m or more, the "Seminole" table 3 m, CROW plateaus 2.4 m: the upper 10 m is a judgement);
- spacing 20-150 m (UK local-authority guides).
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from collections.abc import Sequence
from typing import ClassVar

import jax.numpy as jnp
import numpy as np

import jaxhump
from jaxhump import check_int, check_real

from .pipeline import AbstractDesignProblem

__all__ = ["PROFILE_KINDS", "ROLES", "STREET_FILES", "STREET_METRICS", "Requirement",
           "StreetProblem", "default_fleet", "fleet_for", "iso_threshold"]

#: The files of a street design, written together into its folder.
STREET_FILES = ("design.json", "history.npz", "metric_vs_speed.png", "profile.png",
                "search_history.png", "report.html")

#: Standard gravity, m/s^2 (peak accelerations in g).
G = jaxhump.STANDARD_GRAVITY

#: ISO 2631-1 Annex C comfort reactions (label, low, high) in m/s^2, as printed (the ranges
#: overlap). A comfort requirement "at most LABEL" reads the label's high end, a deterrent
#: "at least LABEL" its low end.
ISO_LABELS = jaxhump.COMFORT_SCALE

#: Metrics a requirement can be written in: name -> (unit, description). `peak_g` is the
#: peak unweighted vertical acceleration at the seat in g; `vdv` the Wk-weighted vibration
#: dose value over the crossing (m/s^1.75); `mtvv` the largest Wk-weighted 1 s running
#: r.m.s. (m/s^2), the quantity the ISO 2631-1 labels are read against.
STREET_METRICS = {
    "peak_g": ("g", "peak vertical seat acceleration, unweighted"),
    "vdv": ("m/s^1.75", "Wk-weighted vibration dose value of the crossing"),
    "mtvv": ("m/s^2", "Wk-weighted maximum transient vibration value (1 s)"),
}

ROLES = ("comfort", "deterrent", "pass")

#: The profiles, their design variables (name -> unit), default bounds and initial values.
PROFILE_KINDS = {
    "round-top": {
        "variables": {"height": "m", "length": "m"},
        "bounds": {"height": (0.025, 0.1), "length": (0.9, 8.0)},
        "initial": {"height": 0.075, "length": 3.7},
    },
    "sinusoidal": {
        "variables": {"height": "m", "ramp": "m", "plateau": "m"},
        "bounds": {"height": (0.025, 0.1), "ramp": (0.45, 4.8), "plateau": (0.0, 10.0)},
        "initial": {"height": 0.08, "ramp": 1.75, "plateau": 0.0},
    },
    "flat-top": {
        "variables": {"height": "m", "gradient": "", "plateau": "m"},
        "bounds": {"height": (0.025, 0.1), "gradient": (1.0 / 15.0, 1.0 / 10.0),
                   "plateau": (0.0, 10.0)},
        "initial": {"height": 0.075, "gradient": 1.0 / 13.0, "plateau": 7.0},
    },
    "trapezoid": {
        "variables": {"height": "m", "width": "m"},
        "bounds": {"height": (0.025, 0.1), "width": (0.9, 10.0)},
        "initial": {"height": 0.075, "width": 3.7},
    },
}
SPACING_BOUNDS = (20.0, 150.0)
SPACING_INITIAL = 60.0


def iso_threshold(label: str, role: str) -> float:
    """The MTVV threshold (m/s^2) of an ISO 2631-1 label for a role.

    A `comfort` or `pass` requirement "at most LABEL" takes the high end of the label's
    printed range; a `deterrent` "at least LABEL" its low end.

    Example:
        >>> from jaxhump import design
        >>> design.iso_threshold("a little uncomfortable", "comfort")
        0.63
    """
    for name, lo, hi in ISO_LABELS:
        if name == label:
            value = lo if role == "deterrent" else hi
            if not math.isfinite(value) or value <= 0.0:
                raise ValueError(f"threshold = {label!r} gives no finite bound for role "
                                 f"{role!r}; choose another label")
            return value
    raise ValueError(f"threshold = {label!r} is not a number nor one of the ISO 2631-1 labels "
                     f"{[n for n, _, _ in ISO_LABELS]}")


def _pair(name, value, lo, hi, unit, *, lo_open=False):
    try:
        a, b = (float(v) for v in value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a pair (LO, HI) in {unit}, got {value!r}") from None
    check_real(f"{name} LO", a, lo=lo, hi=hi, lo_open=lo_open, unit=unit)
    check_real(f"{name} HI", b, lo=lo, hi=hi, lo_open=lo_open, unit=unit)
    if not a <= b:
        raise ValueError(f"{name} = ({a:g}, {b:g}) {unit} is the wrong way round: LO must not "
                         f"exceed HI")
    return a, b


@dataclasses.dataclass(frozen=True)
class Requirement:
    """One vehicle's role on the street and the threshold it must meet.

    - `comfort`: at every speed in `speeds_kmh` (up to the target speed) the metric stays
      at or below `threshold`.
    - `deterrent`: at every speed in `speeds_kmh` (above the target) the metric is at least
      `threshold`: the hump must hurt a speeder.
    - `pass` (a bus, an emergency vehicle): at every speed up to `speeds_kmh[1]` (the floor
      of its crossing speed) the metric stays at or below `threshold`; with `maximise` the
      objective also rewards a higher crossing speed up to `search_kmh`.

    Attributes:
        vehicle: a preset name of `jaxhump.vehicles` (e.g. "small_car"), or a name given
            in `StreetProblem.vehicles`.
        role: "comfort", "deterrent" or "pass".
        metric: "peak_g" (g), "vdv" (m/s^1.75) or "mtvv" (m/s^2).
        threshold: in the metric's unit, > 0; or an ISO 2631-1 label (then `metric` must be
            "mtvv", and the label is read by `iso_threshold`).
        speeds_kmh: `(lo, hi)`, km/h, 0 < lo <= hi <= 200.
        n_speeds: speeds sampled in `speeds_kmh` by the objective (ends included), >= 1.
        maximise: for `pass` only: reward crossing speeds above the floor.
        search_kmh: for `maximise`: the top of the crossing speeds rewarded, km/h.
        weight: weight of this requirement's margin in the objective, >= 0.

    Example:
        >>> from jaxhump import design
        >>> r = design.Requirement("van", "pass", "mtvv", "uncomfortable", (10.0, 25.0))
        >>> r.threshold_value
        1.6
    """

    vehicle: str
    role: str
    metric: str = "peak_g"
    threshold: float | str = 0.3
    speeds_kmh: tuple[float, float] = (15.0, 30.0)
    n_speeds: int = 3
    maximise: bool = False
    search_kmh: float | None = None
    weight: float = 1.0

    def __post_init__(self):
        if not isinstance(self.vehicle, str) or not self.vehicle:
            raise ValueError(f"fleet vehicle = {self.vehicle!r} must be a preset name of "
                             f"jaxhump.vehicles (or a name of StreetProblem.vehicles)")
        if self.role not in ROLES:
            raise ValueError(f"fleet role = {self.role!r} (vehicle {self.vehicle}) is not one "
                             f"of {list(ROLES)}")
        if self.metric not in STREET_METRICS:
            raise ValueError(f"fleet metric = {self.metric!r} (vehicle {self.vehicle}) is not "
                             f"one of {list(STREET_METRICS)}")
        if isinstance(self.threshold, str):
            if self.metric != "mtvv":
                raise ValueError(
                    f"fleet threshold = {self.threshold!r} (vehicle {self.vehicle}) is an ISO "
                    f"2631-1 label, which is read against the MTVV: set metric = 'mtvv' "
                    f"(now {self.metric!r})")
            iso_threshold(self.threshold, self.role)
        else:
            check_real(f"fleet threshold ({self.vehicle}, {self.role})", self.threshold,
                       lo=0.0, lo_open=True, unit=STREET_METRICS[self.metric][0])
        sp = _pair(f"fleet speeds_kmh ({self.vehicle}, {self.role})", self.speeds_kmh, 0.0,
                   200.0, "km/h", lo_open=True)
        object.__setattr__(self, "speeds_kmh", sp)
        check_int(f"fleet n_speeds ({self.vehicle})", self.n_speeds, 1)
        check_real(f"fleet weight ({self.vehicle})", self.weight, lo=0.0)
        if self.maximise and self.role != "pass":
            raise ValueError(f"fleet maximise = True is for role 'pass' only (vehicle "
                             f"{self.vehicle} has role {self.role!r})")
        if self.maximise:
            top = 2.0 * sp[1] if self.search_kmh is None else self.search_kmh
            check_real(f"fleet search_kmh ({self.vehicle})", top, lo=sp[1], hi=200.0,
                       lo_open=True, unit="km/h")
            object.__setattr__(self, "search_kmh", float(top))

    @property
    def unit(self) -> str:
        return STREET_METRICS[self.metric][0]

    @property
    def threshold_value(self) -> float:
        """The threshold in the metric's unit (an ISO label read by `iso_threshold`)."""
        if isinstance(self.threshold, str):
            return iso_threshold(self.threshold, self.role)
        return float(self.threshold)

    @property
    def upper(self) -> bool:
        """True when the metric must stay at or below the threshold (comfort, pass)."""
        return self.role != "deterrent"

    @property
    def speeds(self) -> np.ndarray:
        """The objective's speeds of this requirement, km/h, shape (n,)."""
        lo, hi = self.speeds_kmh
        if self.role == "pass" and self.maximise:
            hi = self.search_kmh
        return np.linspace(lo, hi, self.n_speeds) if self.n_speeds > 1 else np.array([hi])

    def to_json(self) -> dict:
        return {"vehicle": self.vehicle, "role": self.role, "metric": self.metric,
                "unit": self.unit, "threshold": self.threshold_value,
                "threshold_label": self.threshold if isinstance(self.threshold, str) else None,
                "speeds_kmh": [float(v) for v in self.speeds_kmh],
                "maximise": bool(self.maximise), "weight": float(self.weight)}


#: Presets that take the `pass` role when a fleet is given by names (a van stands in for a
#: bus: no sourced bus parameter set exists); every other preset is a car.
PASS_PRESETS = ("van", "truck")


def fleet_for(names, target_kmh: float = 30.0) -> tuple[Requirement, ...]:
    """Default requirements for vehicles given by preset name.

    A car (every preset but `PASS_PRESETS`) gets `comfort`: peak seat acceleration at
    most 0.35 g from half the target speed up to it; and `deterrent`: at least 0.5 g at 20
    km/h above the target. A van or truck gets `pass`: MTVV within ISO 2631-1
    "uncomfortable" (at most 1.6 m/s^2) at 2/3 of the target speed. All three thresholds
    are judgements (docs/design.md says why).

    Args:
        names: preset names of `jaxhump.vehicles`, each at most once.
        target_kmh: the street's target speed, km/h.

    Example:
        >>> from jaxhump import design
        >>> [(r.vehicle, r.role) for r in design.fleet_for(["small_car", "van"])]
        [('small_car', 'comfort'), ('small_car', 'deterrent'), ('van', 'pass')]
    """
    names = list(names)
    if len(set(names)) != len(names):
        raise ValueError(f"--vehicle-preset names {names} repeat a vehicle; name each once")
    check_real("target_kmh", target_kmh, lo=0.0, hi=130.0, lo_open=True, unit="km/h")
    t = float(target_kmh)
    out = []
    for name in names:
        if name in PASS_PRESETS:
            out.append(Requirement(name, "pass", "mtvv", "uncomfortable",
                                   (2.0 * t / 3.0, 2.0 * t / 3.0), n_speeds=1))
        else:
            out.append(Requirement(name, "comfort", "peak_g", 0.35, (0.5 * t, t)))
            out.append(Requirement(name, "deterrent", "peak_g", 0.5, (t + 20.0, t + 20.0),
                                   n_speeds=1))
    return tuple(out)


def default_fleet(target_kmh: float = 30.0) -> tuple[Requirement, ...]:
    """The fleet of `make run`: a small and a mid-size car and a van standing in for a bus
    (`fleet_for(["small_car", "mid_size_car", "van"])`).

    Example:
        >>> from jaxhump import design
        >>> [r.role for r in design.default_fleet()]
        ['comfort', 'deterrent', 'comfort', 'deterrent', 'pass']
    """
    return fleet_for(("small_car", "mid_size_car", "van"), target_kmh)


def describe_enveloping(enveloping) -> str | None:
    """A tyre-enveloping model as a person reads it: its kind and its numeric fields with
    their values (`MovingAverage(length=0.2)`), None for point contact."""
    if enveloping is None:
        return None
    fields = []
    for f in dataclasses.fields(enveloping):
        value = getattr(enveloping, f.name)
        if np.ndim(value) == 0 and isinstance(np.asarray(value).item(), numbers.Real):
            fields.append(f"{f.name}={float(value):g}")
    return f"{type(enveloping).__name__}({', '.join(fields)})"


# eq=False: problems compare (and hash) by identity, so compiled functions are cached per
# problem.
@dataclasses.dataclass(frozen=True, eq=False)
class StreetProblem(AbstractDesignProblem):
    """Humps of one standard profile along a street, designed for a fleet.

    The design vector holds the profile's variables (see `PROFILE_KINDS`) and the spacing
    `spacing` (m, start to start); `design` picks which of them move (the others stay at
    `initial`). Every requirement of `fleet` is a constraint (see `jaxhump.design.street_search`
    for how they are handled); the street's own constraint is the speed between humps: a
    driver who crosses at `crossing_kmh`, accelerates at `acceleration` and brakes at
    `braking` to cross the next hump at the same speed peaks midway at
    `v_mid^2 = v_x^2 + 2 L a b / (a + b)` (`L` the clear gap), which must stay at or
    below `between_kmh`. More humps cost more, so the objective rewards a wider spacing
    (`spacing_weight`), and the optimum spacing is where the speed between humps meets its
    limit.

    Attributes:
        profile: "round-top", "sinusoidal", "flat-top" or "trapezoid".
        target_kmh: the street's target (legal) speed, km/h, in (0, 130].
        fleet: the requirements (`Requirement`), at least one.
        initial: starting values `{name: value}` (default `PROFILE_KINDS[profile]["initial"]`
            and 60 m spacing); missing names take their defaults.
        bounds: `{name: (lo, hi)}` overriding the default bounds.
        design: the names that move (default all of the profile's and "spacing").
        n_humps: humps on the street (reported; the verification drives `verify_humps`).
        verify_humps: humps the verification drives over (1 or 2: two include the ring of
            the first at the second at the design spacing).
        crossing_kmh: speed drivers cross the humps at, km/h (default 0.7 target_kmh).
        between_kmh: largest speed allowed between humps, km/h (default target + 5).
        acceleration, braking: the driver between humps, m/s^2, in (0, 5].
        spacing_weight: weight of `100 m / spacing` (the humps per 100 m) in the objective.
        enveloping: tyre model of every solve, a `jaxhump.MovingAverage` or `TandemCam`
            (default `MovingAverage(0.2)`, a car tyre's contact length), or None.
        vehicles: `{name: vehicle model}` (a `jaxhump.Vehicle`, `jaxhump.QuarterCar`, any
            `jaxhump.AbstractVehicleModel`) for fleet names that are not presets (or to
            replace a preset), default none.
        x_seat: seat position ahead of the centre of mass, m.
        approach: road before the hump at the start of a record, m (>= the enveloping reach).
        settle: record kept after the rear wheel leaves the hump, s.
        dt: fixed RK4 step of the objective, s.
        smoothing: smoothing width of the objective's model switches (m, m/s).
        softness: temperature of the soft maxima, as a fraction of each threshold.

    Example:
        >>> from jaxhump import design
        >>> p = design.StreetProblem("round-top", 30.0)
        >>> p.names, p.initial["height"]
        (('height', 'length', 'spacing'), 0.075)
    """

    profile: str = "round-top"
    target_kmh: float = 30.0
    fleet: Sequence[Requirement] | None = None
    initial: dict | None = None
    bounds: dict | None = None
    design: Sequence[str] | None = None
    n_humps: int = 3
    verify_humps: int = 2
    crossing_kmh: float | None = None
    between_kmh: float | None = None
    acceleration: float = 1.0
    braking: float = 1.5
    spacing_weight: float = 0.05
    enveloping: object = dataclasses.field(default_factory=lambda: jaxhump.MovingAverage(0.2))
    vehicles: dict | None = None
    x_seat: float = 0.0
    approach: float = 1.0
    settle: float = 1.0
    dt: float = 2e-3
    smoothing: float = 1e-3
    softness: float = 0.003

    def __post_init__(self):
        if self.profile not in PROFILE_KINDS:
            raise ValueError(f"street profile = {self.profile!r} is not one of "
                             f"{list(PROFILE_KINDS)}")
        check_real("target_kmh", self.target_kmh, lo=0.0, hi=130.0, lo_open=True,
                   unit="km/h")
        fleet = default_fleet(self.target_kmh) if self.fleet is None else tuple(self.fleet)
        if not fleet or not all(isinstance(r, Requirement) for r in fleet):
            raise TypeError("fleet must be a non-empty sequence of jaxhump.design.Requirement")
        object.__setattr__(self, "fleet", fleet)
        kind = PROFILE_KINDS[self.profile]
        all_names = (*kind["variables"], "spacing")
        bounds = {**kind["bounds"], "spacing": SPACING_BOUNDS}
        for name, value in (self.bounds or {}).items():
            if name not in all_names:
                raise ValueError(f"bounds key {name!r} is not a variable of a {self.profile} "
                                 f"street; accepted: {list(all_names)}")
            b = _pair(f"bounds {name}", value, 0.0, None, self.unit(name) or "1",
                      lo_open=name != "plateau")
            if not b[0] < b[1]:
                raise ValueError(f"bounds {name} = ({b[0]:g}, {b[1]:g}) is empty: LO must be "
                                 f"smaller than HI")
            bounds[name] = b
        if bounds["height"][1] > 0.3:
            raise ValueError(f"bounds height HI = {bounds['height'][1]:g} m is outside the "
                             f"accepted range (0, 0.3] m")
        if "gradient" in bounds and bounds["gradient"][1] > 1.0:
            raise ValueError(f"bounds gradient HI = {bounds['gradient'][1]:g} is outside the "
                             f"accepted range (0, 1] (a ramp steeper than 1:1 is a step)")
        object.__setattr__(self, "bounds", bounds)
        design = all_names if self.design is None else tuple(self.design)
        unknown = [n for n in design if n not in all_names]
        if unknown or not design or len(set(design)) != len(design):
            raise ValueError(f"design = {list(design)} must name distinct variables of a "
                             f"{self.profile} street: {list(all_names)}")
        object.__setattr__(self, "design", tuple(n for n in all_names if n in design))
        initial = {**kind["initial"], "spacing": SPACING_INITIAL, **(self.initial or {})}
        extra = sorted(set(initial) - set(all_names))
        if extra:
            raise ValueError(f"initial keys {extra} are not variables of a {self.profile} "
                             f"street; accepted: {list(all_names)}")
        for name in all_names:
            lo, hi = bounds[name]
            if name in self.design:
                check_real(f"initial {name}", initial[name], lo=lo, hi=hi,
                           unit=self.unit(name) or None)
            else:
                check_real(f"initial {name}", initial[name], lo=0.0, unit=self.unit(name) or None)
        object.__setattr__(self, "initial", {k: float(initial[k]) for k in all_names})
        check_int("n_humps", self.n_humps, 1)
        check_int("verify_humps", self.verify_humps, 1)
        if self.verify_humps > 2:
            raise ValueError(f"verify_humps = {self.verify_humps} is outside the accepted "
                             f"range [1, 2]")
        t = float(self.target_kmh)
        cross = 0.7 * t if self.crossing_kmh is None else self.crossing_kmh
        check_real("crossing_kmh", cross, lo=0.0, hi=t, lo_open=True, unit="km/h")
        between = t + 5.0 if self.between_kmh is None else self.between_kmh
        check_real("between_kmh", between, lo=float(cross), lo_open=True, hi=200.0,
                   unit="km/h")
        object.__setattr__(self, "crossing_kmh", float(cross))
        object.__setattr__(self, "between_kmh", float(between))
        check_real("acceleration", self.acceleration, lo=0.0, hi=5.0, lo_open=True,
                   unit="m/s^2")
        check_real("braking", self.braking, lo=0.0, hi=5.0, lo_open=True, unit="m/s^2")
        check_real("spacing_weight", self.spacing_weight, lo=0.0)
        if self.enveloping is not None and not isinstance(self.enveloping,
                                                          jaxhump.AbstractEnveloping):
            raise TypeError(f"enveloping must be jaxhump.MovingAverage, TandemCam or None, "
                            f"got {type(self.enveloping).__name__}")
        check_real("x_seat", self.x_seat, lo=-5.0, hi=5.0, unit="m")
        reach = 0.0 if self.enveloping is None else float(self.enveloping.reach)
        check_real("approach", self.approach, lo=0.5 * reach, hi=100.0, unit="m")
        check_real("settle", self.settle, lo=0.0, hi=30.0, unit="s")
        check_real("dt", self.dt, lo=0.0, hi=0.005, lo_open=True, unit="s")
        check_real("smoothing", self.smoothing, lo=0.0, unit="m/s")
        check_real("softness", self.softness, lo=0.0, hi=1.0, lo_open=True)
        # The longest hump the bounds allow must fit between humps at the smallest spacing.
        longest = float(self.hump_length(self.vector_all({n: bounds[n][1 if n != "gradient"
                                                                      else 0]
                                                          for n in all_names})))
        if bounds["spacing"][0] < longest + reach:
            raise ValueError(
                f"bounds spacing LO = {bounds['spacing'][0]:g} m is outside the accepted range "
                f"[{longest + reach:g}, inf) m: the longest hump the bounds allow "
                f"({longest:g} m, plus the tyre's reach {reach:g} m) must fit between humps")
        # Every vehicle is built now, so that a bad preset fails before compilation.
        custom = dict(self.vehicles or {})
        for name, veh in custom.items():
            if not isinstance(veh, jaxhump.AbstractVehicleModel):
                raise TypeError(f"vehicles[{name!r}] must be a vehicle model (jaxhump.Vehicle, "
                                f"jaxhump.QuarterCar, ...), got "
                                f"{type(veh).__name__}")
        presets = jaxhump.vehicles.vehicle_preset_names()
        built = {}
        for r in fleet:
            if r.vehicle in custom:
                built[r.vehicle] = custom[r.vehicle]
            elif r.vehicle in presets:
                built[r.vehicle] = jaxhump.vehicles.preset(r.vehicle)
            else:
                raise ValueError(f"fleet vehicle = {r.vehicle!r} is not one of the presets "
                                 f"{list(presets)} nor of vehicles {sorted(custom)}")
        for name, veh in built.items():
            veh.check_seat(self.x_seat, "x_seat",
                           f"fleet vehicle {name!r} ({type(veh).__name__})")
        object.__setattr__(self, "_vehicles", built)

    # -- the design vector ------------------------------------------------------------------
    @property
    def all_names(self) -> tuple[str, ...]:
        return (*PROFILE_KINDS[self.profile]["variables"], "spacing")

    @property
    def names(self) -> tuple[str, ...]:
        """The design variables that move, in order."""
        return self.design

    @staticmethod
    def unit(name: str) -> str:
        return "" if name == "gradient" else "m"

    @property
    def units(self) -> dict:
        return {n: self.unit(n) for n in self.all_names}

    @property
    def box(self) -> tuple[np.ndarray, np.ndarray]:
        lo = np.array([self.bounds[n][0] for n in self.names])
        hi = np.array([self.bounds[n][1] for n in self.names])
        return lo, hi

    def layout(self, x) -> dict:
        """Every variable (moving and fixed) of design vector `x`, as floats."""
        x = np.asarray(x, dtype=float)
        out = dict(self.initial)
        out.update({n: float(v) for n, v in zip(self.names, x)})
        return out

    def vector(self, layout: dict) -> np.ndarray:
        """The moving variables of `layout` as a design vector, checked against the bounds."""
        for name in self.names:
            lo, hi = self.bounds[name]
            check_real(f"layout {name}", layout[name], lo=lo, hi=hi, unit=self.unit(name) or None)
        return np.array([float(layout[n]) for n in self.names])

    def vector_all(self, layout: dict):
        return jnp.asarray([float(layout[n]) for n in self.all_names])

    def _full(self, x):
        """All variables (traceable) from the moving ones, in `all_names` order."""
        x = jnp.asarray(x, dtype=float)
        idx = {n: i for i, n in enumerate(self.names)}
        return jnp.stack([x[idx[n]] if n in idx else jnp.asarray(self.initial[n])
                          for n in self.all_names])

    # -- the geometry -----------------------------------------------------------------------
    def hump(self, full) -> jaxhump.AbstractProfile:
        """The hump profile of all variables `full` (shape (n_all,), traceable)."""
        v = dict(zip(self.all_names, full))
        if self.profile == "round-top":
            return jaxhump.RoundTop(h=v["height"], length=v["length"])
        if self.profile == "sinusoidal":
            return jaxhump.Sinusoidal(h=v["height"], ramp=v["ramp"], plateau=v["plateau"])
        if self.profile == "flat-top":
            return jaxhump.FlatTop(h=v["height"], ramp=v["height"] / v["gradient"],
                                   plateau=v["plateau"])
        return jaxhump.Trapezoid(h=v["height"], s1=v["width"])

    def hump_length(self, full):
        return self.hump(full).length

    def street(self, x, n_humps: int = 1, *, enveloping=True) -> jaxhump.Street:
        """The street of design vector `x` (traceable): `n_humps` humps at the spacing, the
        first `approach` m from the origin (the front wheel's position at t = 0)."""
        full = self._full(x)
        spacing = full[-1]
        positions = self.approach + spacing * jnp.arange(n_humps, dtype=float)
        return jaxhump.Street(humps=(self.hump(full),) * n_humps, positions=positions,
                              enveloping=self.enveloping if enveloping else None)

    def between_speed_kmh(self, x):
        """Peak speed between humps (km/h, traceable) of the driver model, at design `x`."""
        full = self._full(x)
        gap = full[-1] - self.hump_length(full)
        a, b = float(self.acceleration), float(self.braking)
        v_x = self.crossing_kmh / 3.6
        return 3.6 * jnp.sqrt(v_x**2 + 2.0 * gap * a * b / (a + b))

    def profile_samples(self, x, n: int = 400):
        """The hump's height along the road: `(x_m (n,), height_m (n,))`, for drawing."""
        full = self._full(x)
        hump = self.hump(full)
        length = float(hump.length)
        xs = np.linspace(-0.1 * length, 1.1 * length, n)
        z, _ = hump.height(jnp.asarray(xs))
        return xs, np.asarray(z)

    # -- the fleet --------------------------------------------------------------------------
    def vehicle(self, name: str) -> jaxhump.AbstractVehicleModel:
        return self._vehicles[name]

    @property
    def vehicle_names(self) -> tuple[str, ...]:
        return tuple(self._vehicles)

    def record_time(self, speed_kmh: float) -> float:
        """Length of one crossing's record at `speed_kmh` (s): the approach, the hump (at its
        longest), the wheelbase and `settle`."""
        longest = float(self.hump_length(self.vector_all(
            {n: self.bounds[n][1 if n != "gradient" else 0] for n in self.all_names})))
        reach = 0.0 if self.enveloping is None else float(self.enveloping.reach)
        wheelbase = max(float(v.wheelbase) for v in self._vehicles.values())
        dist = self.approach + longest + reach + wheelbase
        return dist / (speed_kmh / 3.6) + self.settle

    # -- the pipeline's run (`jaxhump.design.pipeline`) -------------------------------------
    kind: ClassVar[str] = "street"
    files: ClassVar[tuple[str, ...]] = STREET_FILES
    output_kind: ClassVar[str] = "optimize street"

    def road_for(self, x, n_humps: int = 1, *, enveloping=True) -> jaxhump.Street:
        """`street`: the road of design vector `x`."""
        return self.street(x, n_humps, enveloping=enveloping)

    run_module: ClassVar[str] = "street_design"

    def objective(self):
        from .street_objective import StreetObjective

        return StreetObjective(self)

    def history_arrays(self, objective) -> dict:
        return {"names": np.array(self.names),
                "constraint_names": np.array(objective.constraint_names)}

    def to_json(self) -> dict:
        """The `problem` entry of `design.json` (see `street_design.STREET_SUMMARY_DOC`)."""
        street = {"profile": self.profile, "n_humps": int(self.n_humps),
                  "spacing_m": self.initial["spacing"],
                  "params": {k: v for k, v in self.initial.items() if k != "spacing"},
                  "design_variables": list(self.names),
                  "bounds": {k: list(v) for k, v in self.bounds.items()},
                  "enveloping": describe_enveloping(self.enveloping)}
        return {"street": street, "target_kmh": float(self.target_kmh),
                "fleet": [r.to_json() for r in self.fleet],
                "between_humps": {"crossing_kmh": self.crossing_kmh,
                                  "limit_kmh": self.between_kmh,
                                  "acceleration_ms2": float(self.acceleration),
                                  "braking_ms2": float(self.braking)}}
