"""A library of real vehicles as half-vehicle parameter sets, and their linearised modes.

`preset(name)` builds a `jaxhump.Vehicle`; `PRESETS` maps every name to a one-line
description and `vehicle_preset_names()` lists them. `Vehicle()` itself stays the seed's
Table 1 (also available as `preset("seed")`).

**Conversion to the half-vehicle.** The half-vehicle has one spring, damper and tyre per
axle, and its bounce/pitch motion moves the left and right wheels together, so every
per-side value of a source is doubled (springs, dampers, tyres, stops) and a per-axle
unsprung mass is taken as it is. Where a spring or damper is inclined at angle `a` to the
vertical, its vertical rate is `k cos(a)**2` (a linear damper likewise; a degressive damper
`c v / (1 + d |v|)` along its axis becomes `c cos(a)**2 v / (1 + d cos(a) |v|)` in the
vertical); solid axles move their springs one for one with the wheel in bounce. Springs
are linear (`n = 1`, the seed's `F = k sgn(D) |D|**n`) except the truck's, which the source
gives as progressive (see `truck`). Tyre damping is zero: none of the sources gives one.

**Presets** (sources checked against the cited files; what could not be checked is said
per preset):

- `seed`: the seed paper's Table 1 (`Vehicle()`): tyres deflect 0.57 m, wheel hop 4.9 Hz,
  body bounce damping ratio 0.011; no real vehicle.
- `small_car`, `mid_size_car`, `van`: CommonRoad vehicle models (repository
  `dawsonc/commonroad-vehicle-models`, `PYTHON/vehiclemodels/parameters_vehicle{1,2,3}.py`,
  values from Allen et al. 1992, a US DOT vehicle-dynamics report): a 1989 Ford Escort, a
  1981 BMW 320i and a 1984 VW Vanagon. US units converted with that repository's own
  `utils/unitConversion.py` factors (its spring-rate factor uses g = 9.81). Its multi-body
  model (`vehicle_dynamics_mb.py`) applies `K_sf`, `K_sdf` per side at the wheel, `K_zt`
  per tyre and `m_uf`, `m_ur` per axle; checked there. Its dampers are symmetric (rebound
  = compression) and it has no stops ("bump stop neglected"): the stops given here are a
  stated typical value, not the source's (`_CAR_STOPS`).
- `suv`: Jeep Cherokee 1997 from Project Chrono (`projectchrono/chrono`,
  `src/chrono_models/vehicle/jeep/`, citing SAE 1999-01-0121): body, degressive dampers
  (rebound about 2.1 times compression), springs, stops and hard points from
  `Cherokee_Chassis.cpp`, `Cherokee_SolidAxleFront.cpp`, `Cherokee_SolidAxleRear.cpp`;
  unsprung masses summed from those files, `Cherokee_Wheel.cpp` and
  `Cherokee_TMeasyTire.cpp`; the tyre stiffness is Chrono's TMeasy heuristic for that
  tyre (the source says its tyre data are estimated).
- `truck`: MAN KAT1 5 t 4x4 from Project Chrono (`src/chrono_models/vehicle/man/`),
  unladen chassis; partial: its tyre stiffness is Chrono's TMeasy heuristic, and its
  progressive springs are replaced by the seed's power law matched at ride height.

No sourced bus set was found (Chrono's CityBus is a scaled generic model with an
implausible pitch inertia), so there is none.

Example:
    >>> from jaxhump import vehicles
    >>> car = vehicles.preset("mid_size_car")
    >>> round(vehicles.linear_modes(car)["bounce"].frequency_hz, 2)
    1.46
"""

from __future__ import annotations

import dataclasses
import math

from .modes import MODE_NAMES as MODE_NAMES
from .modes import ModalAnalysis as ModalAnalysis
from .modes import Mode as Mode
from .modes import StaticDeflectionsMM as StaticDeflectionsMM
from .modes import linear_matrices as linear_matrices
from .modes import linear_modes as linear_modes
from .modes import static_deflections as static_deflections
from .suspension import AirborneTime as AirborneTime
from .suspension import airborne_time as airborne_time
from .vehicle import Vehicle

__all__ = [
    "PRESETS", "preset", "vehicle_preset_names", "modal_table", "linear_modes",
    "linear_matrices", "static_deflections", "airborne_time", "AirborneTime", "Mode",
    "ModalAnalysis", "StaticDeflectionsMM", "MODE_NAMES", "REALISTIC_RANGES",
]

G = 9.81  # m/s^2, as the seed and the CommonRoad sources use

# CommonRoad's utils/unitConversion.py, factor by factor.
_LB_SEC2_PER_FT = 4.4482216152605 / 0.3048  # slug -> kg
_FT = 0.3048  # ft -> m
_LB_FT_SEC2 = 4.4482216152605 * 0.3048  # slug ft^2 -> kg m^2
_LBS_PER_FT = 0.45359237 * 9.81 / 0.3048  # lbf/ft -> N/m (with g = 9.81)
_LB_SEC_PER_FT = 4.4482216152605 / 0.3048  # lbf s/ft -> N s/m

#: Ranges a real passenger car falls in (issue "Real vehicles, real humps, real tyres"):
#: static tyre deflection (mm), wheel hop (Hz), body bounce (Hz) and its damping ratio.
REALISTIC_RANGES = {
    "tyre_deflection_mm": (12.0, 20.0),
    "wheel_hop_hz": (10.0, 15.0),
    "bounce_hz": (1.0, 1.7),
    "bounce_damping_ratio": (0.2, 0.4),
}

# Travel stops of the cars and the van, whose source has none. Stated typical values: 75 mm
# of free travel from ride height to the bump stop and 75 mm to the rebound stop; the
# progressive law per side is a cubic fit F = 93750 p + 6.25e7 p**3 (N, p in m) to the
# rubber bump-stop table that Chrono's MAN models take "From ADAMS/Car"
# (MAN_5t_Solid3LinkAxle.cpp: 0.2 kN at 2 mm ... 1 kN at 10 mm, 2.5 kN at 20 mm, 4.5 kN
# at 30 mm, 7.5 kN at 40 mm, 12.5 kN at 50 mm; the fit is exact at 10, 30 and 50 mm and
# within 0.25 kN at 20 and 40 mm), doubled per axle.
_CAR_STOPS = dict(bump_travel=0.075, rebound_travel=0.075, k=2 * 93750.0, k3=2 * 6.25e7)


def _with_stops(vehicle: Vehicle, *, bump_travel, rebound_travel, k, k3,
                bump_travel_r=None, rebound_travel_r=None, k_r=None, k3_r=None) -> Vehicle:
    """Place the stops at a free travel (m) from the ride height, switched on."""
    ds = vehicle.static_deflections()
    return dataclasses.replace(
        vehicle,
        bump_stop_f=float(ds.f2) + bump_travel,
        rebound_stop_f=float(ds.f2) - rebound_travel,
        bump_stop_r=float(ds.r2) + (bump_travel if bump_travel_r is None else bump_travel_r),
        rebound_stop_r=float(ds.r2) - (rebound_travel if rebound_travel_r is None
                                        else rebound_travel_r),
        k_stop_f=k, k3_stop_f=k3,
        k_stop_r=k if k_r is None else k_r, k3_stop_r=k3 if k3_r is None else k3_r,
        travel_stops=True,
    )


def _commonroad(m_s, m_uf, m_ur, a, b, I_y_s, K_sf, K_sdf, K_sr, K_sdr, K_zt) -> Vehicle:
    """A CommonRoad parameter set (US units, as in the source) as a half-vehicle."""
    c_f = 2 * K_sdf * _LB_SEC_PER_FT
    c_r = 2 * K_sdr * _LB_SEC_PER_FT
    veh = Vehicle(
        m_b=m_s * _LB_SEC2_PER_FT, m_f=m_uf * _LB_SEC2_PER_FT, m_r=m_ur * _LB_SEC2_PER_FT,
        J=I_y_s * _LB_FT_SEC2, g=G, l_f=a * _FT, l_r=b * _FT,
        k_f1=2 * K_zt * _LBS_PER_FT, k_r1=2 * K_zt * _LBS_PER_FT,
        k_f2=2 * K_sf * _LBS_PER_FT, k_r2=2 * K_sr * _LBS_PER_FT,
        n_f1=1.0, n_r1=1.0, n_f2=1.0, n_r2=1.0,
        c_f1u=0.0, c_f1d=0.0, c_r1u=0.0, c_r1d=0.0,
        c_f2u=c_f, c_f2d=c_f, c_r2u=c_r, c_r2d=c_r,
        unilateral_tyres=True,
    )
    return _with_stops(veh, **_CAR_STOPS)


def small_car() -> Vehicle:
    """1989 Ford Escort (small car): CommonRoad `parameters_vehicle1.py`.

    Source values (US units): SMASS 75, UMASSF = UMASSR 4.5 slug; LENA 2.9, LENB 4.95 ft;
    IYS 990 slug ft^2; KSF = KSR 1500 lbf/ft, KSDF = KSDR 100 lbf s/ft per side; TSPRINGR
    13000 lbf/ft per tyre. Half-vehicle: m_b 1094.5 kg, J 1342.3 kg m^2, l_f 0.884 m,
    l_r 1.509 m, m_f = m_r 65.7 kg, k_2 43.8 kN/m, c_2 2919 N s/m (symmetric), k_1
    379.6 kN/m per axle. Unilateral tyres; stops at the stated typical 75 mm (module doc).
    """
    return _commonroad(75.0, 4.5, 4.5, 2.9, 4.95, 990.0, 1500.0, 100.0, 1500.0, 100.0,
                       13000.0)


def mid_size_car() -> Vehicle:
    """1981 BMW 320i (mid-size car): CommonRoad `parameters_vehicle2.py`.

    Source values (US units): SMASS 66.17221, UMASSF = UMASSR 4.371153 slug; LENA 3.793293,
    LENB 4.667707 ft; IYS 1154.888 slug ft^2; KSF 1675, KSR 1345 lbf/ft and KSDF 122.3966,
    KSDR 112.9981 lbf s/ft per side; TSPRINGR 10842.89 lbf/ft per tyre. Half-vehicle: m_b
    965.7 kg, J 1565.8 kg m^2, l_f 1.156 m, l_r 1.423 m, m_f = m_r 63.8 kg, k_f2 48.9, k_r2
    39.3 kN/m, c_f2 3572, c_r2 3298 N s/m (symmetric), k_1 316.6 kN/m per axle.
    """
    return _commonroad(66.17221, 4.371153, 4.371153, 3.793293, 4.667707, 1154.888,
                       1675.0, 122.3966, 1345.0, 112.9981, 10842.89)


def van() -> Vehicle:
    """1984 VW Vanagon (van): CommonRoad `parameters_vehicle3.py`.

    Source values (US units): SMASS 90.21635, UMASSF = UMASSR 5.56015 slug; LENA 3.775563,
    LENB 4.334437 ft; IYS 1625.825 slug ft^2; KSF 2300, KSR 2680 lbf/ft and KSDF 164.8335,
    KSDR 189.7866 lbf s/ft per side; TSPRINGR 14565.6 lbf/ft per tyre. Half-vehicle: m_b
    1316.6 kg, J 2204.3 kg m^2, l_f 1.151 m, l_r 1.321 m, m_f = m_r 81.1 kg, k_f2 67.2, k_r2
    78.3 kN/m, c_f2 4811, c_r2 5539 N s/m (symmetric), k_1 425.3 kN/m per axle.
    """
    return _commonroad(90.21635, 5.56015, 5.56015, 3.775563, 4.334437, 1625.825,
                       2300.0, 164.8335, 2680.0, 189.7866, 14565.6)


def _cos_to_vertical(a, c) -> float:
    """Cosine between the line from hard point a to c (x, y, z in m) and the vertical."""
    d = [ci - ai for ai, ci in zip(a, c)]
    return abs(d[2]) / math.sqrt(sum(x * x for x in d))


def suv() -> Vehicle:
    """1997 Jeep Cherokee (SUV): Project Chrono's model (SAE 1999-01-0121), solid axles.

    From `Cherokee_Chassis.cpp`: body 1663 kg, pitch inertia 2498 kg m^2, centre of mass
    1.147 m behind the front axle. Rear axle: l_r = 1.431 m (wheelbase 2.578 m), not read
    from the vehicle file but checked: the springs' preloads (4527 N front, 3629 N rear per
    side, `Cherokee_SolidAxle{Front,Rear}.cpp`) are the static axle loads of this body with
    these lengths to 0.05 %, so the spring design length is the ride height.

    Springs 25 kN/m per side (front spring axis 4 degrees off vertical: rate times
    cos**2 = 0.995; rear vertical). Degressive dampers per side along their axis (Chrono's
    `DegressiveDamperForce`, `F = c v / (1 + d |v|)`): front compression c = 4528.05,
    d = 3, rebound c = 9704.56, d = 1; rear compression c = 3821.14, d = 3, rebound
    c = 8189.49, d = 1 (rebound 2.14 times compression); their axes are inclined
    (cos = 0.952 front, 0.868 rear, from the SHOCK_A/SHOCK_C hard points), converted as the
    module docstring says. Stops: the springs' min/max lengths are the design length
    -/+ 40 mm, with stop stiffness 2 k = 50 kN/m per side (linear), used as they are.

    Unsprung mass: axle tube + 2 spindles + (front) 2 knuckles + 2 wheels (11.38 kg) + 2
    tyres (13.78 kg): 207.1 kg front, 160.4 kg rear; the steering linkage, track bar and
    control links (about 30 kg, partly sprung) are left out. Tyre stiffness: the tyre file
    calls Chrono's `GuessPassCar70Par` (load index 102, 225 mm wide, ratio 0.75, 15 in rim),
    whose vertical stiffness is max load / (0.16 section height) = 8338.5 N / 27 mm =
    308.8 kN/m per tyre; Chrono's comment says the tyre data are estimated.
    """
    l_f, l_r = 1.147, 1.431
    cos_sf = _cos_to_vertical((0.036322, 0.45466, 0.085852), (0.01651, 0.47879, 0.372872))
    cos_df = _cos_to_vertical((-0.087376, 0.45212, 0.029972), (-0.1143, 0.58801, 0.464312))
    cos_dr = _cos_to_vertical((-0.09906, 0.507238, -0.093218), (-0.0889, 0.29337, 0.280162))
    k_tyre = 850.0 * G / (0.16 * 0.225 * 0.75)  # N/m per tyre
    veh = Vehicle(
        m_b=1663.0, J=2498.0, l_f=l_f, l_r=l_r, g=G,
        m_f=96.79661176 + 2 * 20.0 + 2 * 10.0 + 2 * 11.38 + 2 * 13.78,
        m_r=70.03466193 + 2 * 20.0 + 2 * 11.38 + 2 * 13.78,
        k_f1=2 * k_tyre, k_r1=2 * k_tyre,
        k_f2=2 * 25000.0 * cos_sf**2, k_r2=2 * 25000.0,
        n_f1=1.0, n_r1=1.0, n_f2=1.0, n_r2=1.0,
        c_f1u=0.0, c_f1d=0.0, c_r1u=0.0, c_r1d=0.0,
        c_f2u=2 * 9704.555729 * cos_df**2, d_f2u=1.0 * cos_df,
        c_f2d=2 * 4528.053701 * cos_df**2, d_f2d=3.0 * cos_df,
        c_r2u=2 * 8189.490177 * cos_dr**2, d_r2u=1.0 * cos_dr,
        c_r2d=2 * 3821.138478 * cos_dr**2, d_r2d=3.0 * cos_dr,
        degressive_dampers=True, unilateral_tyres=True,
    )
    return _with_stops(veh, bump_travel=0.04 / cos_sf, rebound_travel=0.04 / cos_sf,
                       k=2 * 50000.0 * cos_sf**2, k3=0.0, bump_travel_r=0.04,
                       rebound_travel_r=0.04, k_r=2 * 50000.0, k3_r=0.0)


def _power_law_at(load, k1, k2, cos_a):
    """Seed-form spring `k D**n` (vertical) matching a progressive spring at a static load.

    The source's spring along its axis is `F = k1 x + k2 x |x|` (x its compression); at an
    angle `a` the vertical force is `cos(a) F(cos(a) D)`. Returns `(k, n, D)` with the
    power law through the static point `(D, load)` and tangent to the spring there.
    """
    f_axis = load / cos_a
    x = (-k1 + math.sqrt(k1 * k1 + 4.0 * k2 * f_axis)) / (2.0 * k2)
    D = x / cos_a
    k_tan = cos_a**2 * (k1 + 2.0 * k2 * x)
    n = D * k_tan / load
    return load / D**n, n, D


def truck() -> Vehicle:
    """MAN KAT1 5 t 4x4 truck, unladen: Project Chrono's model; partial, see below.

    From `MAN_5t_Chassis.cpp`: chassis 7085 kg, pitch inertia 28485 kg m^2, centre of mass
    1.748 m behind the front axle; rear axle 4.5 m behind it (`MAN_5t_Vehicle.cpp`), so
    l_r = 2.752 m. Springs per side along their axis (`MAN_5t_BellcrankSolid3LinkAxle.cpp`
    front, `MAN_5t_Solid3LinkAxle.cpp` rear): `F = k1 x + k2 x |x|`, front k1 = 85490 N/m,
    k2 = 495208 N/m^2, rest length 0.667 m, bump stop at 0.335 m; rear k1 = 178892,
    k2 = 621618, rest 0.633 m, bump stop at 0.380 m; rebound stops at the design length
    + 0.15 m (0.631 m front, 0.650 m rear). Both stops use the ADAMS/Car table of those
    files (fitted as for the cars, `_CAR_STOPS`). Degressive dampers per side: rebound
    c = 98727.9, d = 4.77954, compression c = 52526.6, d = 3.0 (both axles).

    Assumed, because the source is partial for this use:
    - The design lengths (0.481 m front, 0.500 m rear) carry about 33 and 35 kN per side,
      far more than the unladen chassis puts on them (21.3 and 13.5 kN): they belong to a
      laden truck. The preset is the unladen chassis in its own static equilibrium.
    - The progressive springs are replaced by the seed's power law `k D**n`, through the
      static point and tangent there (`n` about 1.4-1.6); they agree to first order about
      ride height and differ at large travel.
    - Tyres 14.00R20: no stiffness in the source; Chrono's `GuessTruck80Par` (as the tyre
      file calls it: 49050 N at 0.16 section height of 0.375 m) gives 817.5 kN/m per tyre.
    - Unsprung mass: axle + 2 spindles (60.3 kg) + (front) 2 knuckles (145.6 kg) + 2
      wheels (30 kg) + 2 tyres (104 kg): 1084.8 kg front, 1097.6 kg rear; links omitted.
    """
    m_b, l_f, l_r = 7085.0, 1.748, 2.752
    L = l_f + l_r
    load_f = m_b * G * l_r / L / 2.0  # N per side
    load_r = m_b * G * l_f / L / 2.0
    cos_sf = _cos_to_vertical((0.0, 0.590, 0.090), (0.010, 0.552, 0.588))
    cos_sr = _cos_to_vertical((0.0, 0.655, 0.090), (0.0, 0.585, 0.585))
    cos_df = _cos_to_vertical((0.246, 0.523, -0.125), (0.235, 0.562, 0.570))
    cos_dr = _cos_to_vertical((-0.246, 0.688, -0.125), (-0.250, 0.562, 0.570))
    k_f, n_f, D_f = _power_law_at(load_f, 85490.0, 495208.0, cos_sf)
    k_r, n_r, D_r = _power_law_at(load_r, 178892.0, 621618.0, cos_sr)
    k_tyre = 49050.0 / (0.16 * 0.375)
    spindle = 14.705 * 4.1
    veh = Vehicle(
        m_b=m_b, J=28485.0, l_f=l_f, l_r=l_r, g=G,
        m_f=405.0 + 2 * spindle + 2 * 145.6 + 2 * 30.0 + 2 * 104.0,
        m_r=709.0 + 2 * spindle + 2 * 30.0 + 2 * 104.0,
        k_f1=2 * k_tyre, k_r1=2 * k_tyre,
        # 2 sides: the force doubles at the same deflection, so k doubles, n stays.
        k_f2=2 * k_f, k_r2=2 * k_r, n_f1=1.0, n_r1=1.0, n_f2=n_f, n_r2=n_r,
        c_f1u=0.0, c_f1d=0.0, c_r1u=0.0, c_r1d=0.0,
        c_f2u=2 * 98727.9 * cos_df**2, d_f2u=4.77954 * cos_df,
        c_f2d=2 * 52526.6 * cos_df**2, d_f2d=3.0 * cos_df,
        c_r2u=2 * 98727.9 * cos_dr**2, d_r2u=4.77954 * cos_dr,
        c_r2d=2 * 52526.6 * cos_dr**2, d_r2d=3.0 * cos_dr,
        degressive_dampers=True, unilateral_tyres=True,
    )
    # Stops along the spring axis, as vertical travel from the unladen ride height.
    x_f, x_r = D_f * cos_sf, D_r * cos_sr  # spring compressions at ride height
    return _with_stops(
        veh,
        bump_travel=((0.667 - 0.335) - x_f) / cos_sf,
        rebound_travel=(x_f - (0.667 - (0.480919952 + 0.15))) / cos_sf,
        bump_travel_r=((0.633 - 0.380) - x_r) / cos_sr,
        rebound_travel_r=(x_r - (0.633 - (0.499924994 + 0.15))) / cos_sr,
        k=2 * 93750.0 * cos_sf**2, k3=2 * 6.25e7 * cos_sf**4,
        k_r=2 * 93750.0 * cos_sr**2, k3_r=2 * 6.25e7 * cos_sr**4,
    )


_BUILDERS = {
    "seed": (Vehicle, "the seed paper's Table 1 (Vehicle()); no real vehicle"),
    "small_car": (small_car, "1989 Ford Escort, CommonRoad/US DOT (Allen et al. 1992)"),
    "mid_size_car": (mid_size_car, "1981 BMW 320i, CommonRoad/US DOT (Allen et al. 1992)"),
    "van": (van, "1984 VW Vanagon, CommonRoad/US DOT (Allen et al. 1992)"),
    "suv": (suv, "1997 Jeep Cherokee, Project Chrono (SAE 1999-01-0121)"),
    "truck": (truck, "MAN KAT1 5 t 4x4, unladen, Project Chrono (partial)"),
}

#: Every preset's name and a one-line description of its source.
PRESETS = {name: text for name, (_, text) in _BUILDERS.items()}


def vehicle_preset_names() -> tuple[str, ...]:
    """The names `preset` accepts, in library order.

    Example:
        >>> from jaxhump import vehicles
        >>> vehicles.vehicle_preset_names()[:3]
        ('seed', 'small_car', 'mid_size_car')
    """
    return tuple(_BUILDERS)


def preset(name: str, **changes) -> Vehicle:
    """A vehicle of the library by name, optionally with some fields changed.

    Args:
        name: one of `vehicle_preset_names()`.
        **changes: `Vehicle` fields to replace (e.g. `unilateral_tyres=False`,
            `travel_stops=False`), as `dataclasses.replace` takes them.

    Returns:
        `jaxhump.Vehicle`.

    Raises:
        ValueError: unknown name (the message lists the names) or unknown field.

    Example:
        >>> from jaxhump import vehicles
        >>> float(vehicles.preset("small_car").m_b)
        1094.54...
    """
    if not isinstance(name, str) or name not in _BUILDERS:
        raise ValueError(
            f"vehicle preset {name!r} is not known; the presets are "
            f"{', '.join(_BUILDERS)}"
        )
    vehicle = _BUILDERS[name][0]()
    if changes:
        fields = {f.name for f in dataclasses.fields(Vehicle)}
        unknown = sorted(set(changes) - fields)
        if unknown:
            raise ValueError(
                f"unknown Vehicle field(s) {unknown} for preset {name!r}; the fields are "
                f"{', '.join(f.name for f in dataclasses.fields(Vehicle))}"
            )
        vehicle = dataclasses.replace(vehicle, **changes)
    return vehicle


def modal_table(names=None) -> list[dict]:
    """One row per preset: its modes, damping ratios and static deflections.

    Args:
        names: preset names (default: all).

    Returns:
        A list of dicts with keys `name`, `<mode>_hz` and `<mode>_zeta` for every mode in
        `MODE_NAMES`, and `tyre_f_mm`, `tyre_r_mm`, `susp_f_mm`, `susp_r_mm`,
        `bump_f_mm`, `bump_r_mm` (free travel to the bump stops; NaN without stops).

    Example:
        >>> from jaxhump import vehicles
        >>> row = vehicles.modal_table(["van"])[0]
        >>> round(row["bounce_hz"], 2)
        1.68
    """
    rows = []
    for name in names or vehicle_preset_names():
        veh = preset(name)
        modes = linear_modes(veh)
        ds = static_deflections(veh)
        row = {"name": name}
        for mode in modes.modes:
            row[f"{mode.name}_hz"] = mode.frequency_hz
            row[f"{mode.name}_zeta"] = mode.damping_ratio
        row.update(tyre_f_mm=ds.tyre_front, tyre_r_mm=ds.tyre_rear,
                   susp_f_mm=ds.suspension_front, susp_r_mm=ds.suspension_rear,
                   bump_f_mm=ds.bump_travel_front, bump_r_mm=ds.bump_travel_rear)
        rows.append(row)
    return rows
