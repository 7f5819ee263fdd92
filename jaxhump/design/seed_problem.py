"""The hump layout design problem: design variables, bounds, speeds, metric and numerics.

A `DesignProblem` is plain, validated data. Everything is checked here, once, before any
compilation, so that a bad specification is refused with a message naming the field, its
value and the accepted range. The design variables live in a box; searches work in an
unconstrained space mapped onto the box by a sigmoid, so no iterate can leave it.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import ClassVar

import jax
import jax.numpy as jnp
import numpy as np

import jaxhump
from jaxhump import check_int, check_real

from .pipeline import AbstractDesignProblem

__all__ = ["DESIGN_FILES", "VARIABLES", "DesignProblem", "from_box", "to_box"]

#: The files of a seed-layout design, written together into its folder.
DESIGN_FILES = ("design.json", "history.npz", "metric_vs_speed.png", "search_path.png",
                "report.html")

#: Design variables and their units: the hump period length `s = s1 + s2` (m), the duty
#: ratio `delta = s1 / s` and the hump height `h` (m).
VARIABLES = {"width": "m", "duty": "", "height": "m"}

#: Keys of the layout in reports (`design.json`), in the order of `VARIABLES`.
REPORT_KEYS = {"width": "width_m", "duty": "duty", "height": "height_m"}

#: Rounding of the trapezoid's corners in the objective when the bounds leave room, m.
DEFAULT_CORNER_WIDTH = 0.03

#: The registry metrics (`jaxhump.METRICS`) a design can target.
METRICS = ("rms_body_acc", "wk_rms")
_AGGREGATES = ("softmax", "mean")


def _check_bounds(name: str, bounds, lo: float, hi: float, unit: str, *, open_: bool):
    try:
        b_lo, b_hi = (float(b) for b in bounds)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a pair (LO, HI), got {bounds!r}") from None
    check_real(f"{name} LO", b_lo, lo=lo, hi=hi, lo_open=open_, hi_open=open_, unit=unit)
    check_real(f"{name} HI", b_hi, lo=lo, hi=hi, lo_open=open_, hi_open=open_, unit=unit)
    if not b_lo < b_hi:
        raise ValueError(
            f"{name} = ({b_lo:g}, {b_hi:g}) is the wrong way round or empty: LO must be "
            f"smaller than HI"
        )
    return b_lo, b_hi


# eq=False: problems compare (and hash) by identity, so compiled functions can be cached
# per problem.
@dataclasses.dataclass(frozen=True, eq=False)
class DesignProblem(AbstractDesignProblem):
    """A hump layout to design for comfort inside the legal speeds.

    The objective (see `jaxhump.design.Objective`) is, for the design `x` (width, duty and
    optionally height):

        J(x) = agg_{v in legal speeds} m(v; x) - above_weight * mean_{v just above} m(v; x)

    where `m` is the comfort metric of the body acceleration over a finite time window,
    averaged over the fleet and over start phases, `agg` a soft maximum (or the mean) and
    the speeds "just above" lie in `(v_limit, v_limit + above_span]`.

    Attributes:
        v_min: lowest legal speed, km/h.
        v_limit: speed limit, km/h (> v_min).
        width_bounds: bounds of the hump period `s`, m.
        duty_bounds: bounds of the duty ratio `delta`, inside (0, 1).
        height_bounds: bounds of the hump height `h`, m, or None to keep `road.h` fixed.
        initial: initial layout `{"width": s, "duty": delta[, "height": h]}`, inside the bounds.
        vehicles: the fleet (one or more vehicle models of one class, e.g.
            `jaxhump.Vehicle`), equally weighted.
        road: template road: height, roughness `A`, `sigma`, `rear_wheel` come from it
            (its `s1`, `s2` are replaced by the design; `t_on` by the start phases).
        metric: "rms_body_acc" (r.m.s. body acceleration, default) or "wk_rms" (ISO 2631-1
            Wk-weighted r.m.s.), by their names in `jaxhump.METRICS`.
        aggregate: "softmax" (log-sum-exp soft maximum, default) or "mean" over legal speeds.
        softmax_scale: temperature of the soft maximum, m/s^2 (smaller: closer to the max).
        above_weight: weight of the discomfort just above the limit (0 ignores speeders).
        above_span: width of the speed band above the limit that is rewarded, km/h.
        n_speeds: speeds in the legal range (evenly spaced, ends included).
        n_above: speeds in the band above the limit.
        n_phases: start phases per speed (hump zone entry offsets, fractions of a period).
        t_on: time the front wheel enters the zone (before the phase offset), s.
        window: `(t_start, t_end)` of the metric's window, s, from rest at `t = 0`.
        dt: fixed RK4 step of the objective's solve, s.
        smoothing: smoothing width of the damper switch in the objective, m/s.
        corner_width: rounding of the trapezoid's corners in the objective, m; None (default)
            follows the layout: 0.03 m, or the narrowest ramp `s1/4` or gap `s2` that the
            bounds allow when that is smaller (a rounding wider than a ramp or a gap would
            overlap itself). The corner rounding is a static option, so the rounding is
            fixed per problem, by its bounds, not per iterate.
        band_threshold: level above which the metric counts as "bad vibration", m/s^2.
        gradient: "forward" (default: forward mode through the solve, one tangent per
            design variable; cheapest for the two or three variables here) or "reverse"
            (reverse mode; its cost does not grow with the variables). The solve's steps
            are `solve`'s scan loop (`SolverOptions(loop="scan")`), so both are JAX's own
            derivatives through it; they agree with each other and with central
            differences.
    """

    v_min: float = 30.0
    v_limit: float = 50.0
    width_bounds: tuple[float, float] = (1.5, 4.0)
    duty_bounds: tuple[float, float] = (0.08, 0.5)
    height_bounds: tuple[float, float] | None = None
    initial: dict | None = None
    vehicles: Sequence[jaxhump.AbstractVehicleModel] = dataclasses.field(
        default_factory=lambda: (jaxhump.Vehicle(),))
    road: jaxhump.Street = dataclasses.field(
        default_factory=lambda: jaxhump.Street.seed(h=0.03, A=0.0))
    metric: str = "rms_body_acc"
    aggregate: str = "softmax"
    softmax_scale: float = 0.02
    above_weight: float = 0.5
    above_span: float = 10.0
    n_speeds: int = 8
    n_above: int = 3
    n_phases: int = 2
    t_on: float = 0.1
    window: tuple[float, float] = (0.5, 1.5)
    dt: float = 1e-3
    smoothing: float = 0.05
    corner_width: float | None = None
    band_threshold: float = 0.315
    gradient: str = "forward"

    def __post_init__(self):
        check_real("v_min", self.v_min, lo=0.0, lo_open=True, unit="km/h")
        check_real("v_limit", self.v_limit, lo=0.0, lo_open=True, unit="km/h")
        if not self.v_limit > self.v_min:
            raise ValueError(
                f"v_limit = {self.v_limit:g} km/h must be above v_min = {self.v_min:g} km/h: "
                f"the legal speed range [v_min, v_limit] is empty"
            )
        w = _check_bounds("width_bounds", self.width_bounds, 0.0, None, "m", open_=True)
        d = _check_bounds("duty_bounds", self.duty_bounds, 0.0, 1.0, "", open_=True)
        object.__setattr__(self, "width_bounds", w)
        object.__setattr__(self, "duty_bounds", d)
        if self.height_bounds is not None:
            hb = _check_bounds("height_bounds", self.height_bounds, 0.0, None, "m", open_=True)
            object.__setattr__(self, "height_bounds", hb)
        if self.metric not in METRICS:
            raise ValueError(f"metric = {self.metric!r} is not one of {METRICS}")
        if self.gradient not in ("forward", "reverse"):
            raise ValueError(f"gradient = {self.gradient!r} is not one of ('forward', 'reverse')")
        if self.aggregate not in _AGGREGATES:
            raise ValueError(f"aggregate = {self.aggregate!r} is not one of {_AGGREGATES}")
        check_real("softmax_scale", self.softmax_scale, lo=0.0, lo_open=True, unit="m/s^2")
        check_real("above_weight", self.above_weight, lo=0.0)
        check_real("above_span", self.above_span, lo=0.0, lo_open=True, unit="km/h")
        for name in ("n_speeds", "n_above", "n_phases"):
            check_int(name, getattr(self, name), 0 if name == "n_above" else 1)
        check_real("t_on", self.t_on, lo=0.0, unit="s")
        try:
            t_a, t_b = (float(t) for t in self.window)
        except (TypeError, ValueError):
            raise ValueError(
                f"window must be a pair (t_start, t_end) in s, got {self.window!r}"
            ) from None
        check_real("window t_start", t_a, lo=0.0, unit="s")
        if not t_b > t_a:
            raise ValueError(
                f"window = ({t_a:g}, {t_b:g}) s is empty or the wrong way round: t_end must "
                f"be after t_start"
            )
        object.__setattr__(self, "window", (t_a, t_b))
        check_real("dt", self.dt, lo=0.0, hi=0.01, lo_open=True, unit="s")
        if (t_b - t_a) / self.dt < 8:
            raise ValueError(
                f"window = ({t_a:g}, {t_b:g}) s holds fewer than 8 steps of dt = {self.dt:g} s"
            )
        check_real("smoothing", self.smoothing, lo=0.0, lo_open=True, unit="m/s")
        check_real("band_threshold", self.band_threshold, lo=0.0, lo_open=True, unit="m/s^2")
        vehicles = tuple(self.vehicles)
        if not vehicles or not all(isinstance(v, jaxhump.AbstractVehicleModel)
                                   for v in vehicles):
            raise TypeError("vehicles must be a non-empty sequence of vehicle models "
                            "(jaxhump.Vehicle, jaxhump.QuarterCar, ...)")
        if len({type(v) for v in vehicles}) > 1:
            raise TypeError(f"vehicles must all be of one model (their solves are vmapped "
                            f"together), got {sorted({type(v).__name__ for v in vehicles})}")
        object.__setattr__(self, "vehicles", vehicles)
        if not (isinstance(self.road, jaxhump.Street) and self.road.seed_layout() is not None):
            raise TypeError(f"road must be the seed's road (jaxhump.Street.seed), got "
                            f"{type(self.road).__name__}")
        # The objective rounds corners over corner_width; it must fit in the narrowest hump
        # and gap the bounds allow, or the rounded trapezoid would overlap itself.
        narrowest = min(w[0] * d[0] / 4.0, w[0] * (1.0 - d[1]))
        if self.corner_width is None:
            object.__setattr__(self, "corner_width", min(DEFAULT_CORNER_WIDTH, narrowest))
        check_real("corner_width", self.corner_width, lo=0.0, hi=narrowest, lo_open=True,
                   unit="m")
        initial = dict(self.initial) if self.initial is not None else self.default_initial()
        unknown = sorted(set(initial) - set(self.names))
        missing = sorted(set(self.names) - set(initial))
        if unknown or missing:
            raise ValueError(
                f"initial layout keys {sorted(initial)} must be exactly {list(self.names)}"
            )
        for name in self.names:
            lo, hi = self.bounds[name]
            check_real(f"initial {name}", initial[name], lo=lo, hi=hi, unit=VARIABLES[name])
        object.__setattr__(self, "initial", {k: float(initial[k]) for k in self.names})

    @property
    def names(self) -> tuple[str, ...]:
        """The design variables, in order: width, duty[, height]."""
        return ("width", "duty") + (("height",) if self.height_bounds is not None else ())

    @property
    def bounds(self) -> dict[str, tuple[float, float]]:
        """Bounds `(lo, hi)` of each design variable."""
        out = {"width": self.width_bounds, "duty": self.duty_bounds}
        if self.height_bounds is not None:
            out["height"] = self.height_bounds
        return out

    def default_initial(self) -> dict:
        """The middle of the box, with the road's own height when it lies inside."""
        mid = {k: 0.5 * (lo + hi) for k, (lo, hi) in self.bounds.items()}
        if self.height_bounds is not None:
            h = self.road.seed_layout()["h"]
            if self.height_bounds[0] <= h <= self.height_bounds[1]:
                mid["height"] = h
        return mid

    @property
    def legal_speeds(self) -> np.ndarray:
        """Speeds of the comfort term, km/h, shape (n_speeds,)."""
        return np.linspace(self.v_min, self.v_limit, self.n_speeds)

    @property
    def above_speeds(self) -> np.ndarray:
        """Speeds of the speeder term, km/h, in (v_limit, v_limit + above_span]."""
        return self.v_limit + self.above_span * np.arange(1, self.n_above + 1) / self.n_above

    @property
    def box(self) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper bounds as arrays, shape (n_vars,)."""
        lo = np.array([self.bounds[k][0] for k in self.names])
        hi = np.array([self.bounds[k][1] for k in self.names])
        return lo, hi

    def layout(self, x) -> dict:
        """A design vector (n_vars,) as a dict `{name: value}` of floats."""
        x = np.asarray(x, dtype=float)
        return {k: float(v) for k, v in zip(self.names, x)}

    def vector(self, layout: dict) -> np.ndarray:
        """A layout dict as a design vector, shape (n_vars,), checked against the bounds."""
        for name in self.names:
            if name not in layout:
                raise ValueError(f"layout {layout!r} lacks {name!r}")
            lo, hi = self.bounds[name]
            check_real(f"layout {name}", layout[name], lo=lo, hi=hi, unit=VARIABLES[name])
        return np.array([float(layout[k]) for k in self.names])

    @property
    def rest_state(self):
        """The fleet's state at rest (its model's static equilibrium), shape (n_states,)."""
        return jnp.zeros(self.vehicles[0].n_states)

    @property
    def n_steps(self) -> int:
        """Fixed steps of the objective's solve, from rest to the window's end."""
        return round(self.window[1] / self.dt)

    def objective_options(self) -> jaxhump.SolverOptions:
        """The objective's numerics: smoothed model, fixed RK4 steps of `dt` in `solve`'s
        scan loop (forward and reverse derivatives are JAX's own through it)."""
        return jaxhump.SolverOptions(
            solver=jaxhump.RK4(), dt=float(self.dt), max_steps=self.n_steps + 2,
            smoothing=float(self.smoothing), max_humps=0, loop="scan",
        )

    def verification_options(self, speed_max_kmh: float,
                             options: jaxhump.SolverOptions | None = None,
                             ) -> jaxhump.SolverOptions:
        """The verification's numerics, resolved for scans up to `speed_max_kmh` (km/h).

        The exact model with adaptive Dopri8 (rtol 1e-8, atol 1e-10, unless `options` says
        otherwise), the corners of the narrowest layout the bounds allow listed to the step
        controller, and twice the default step limit.
        """
        t_end = self.window[1]
        options = jaxhump.SolverOptions() if options is None else options
        narrowest = self.road_for(np.array([self.width_bounds[0], 0.5]), exact=True)
        wheelbase = max(float(v.wheelbase) for v in self.vehicles)
        return options.resolved(
            span=2.0 * t_end,
            max_humps=narrowest.humps_bound(float(speed_max_kmh) * jaxhump.KMH_TO_MS,
                                            wheelbase, 0.0, t_end),
        )

    # -- the pipeline's run (`jaxhump.design.pipeline`) -------------------------------------
    kind: ClassVar[str] = "seed_layout"
    files: ClassVar[tuple[str, ...]] = DESIGN_FILES
    output_kind: ClassVar[str] = "optimize"

    @property
    def units(self) -> dict:
        """Unit of each design variable."""
        return {k: VARIABLES[k] for k in self.names}

    run_module: ClassVar[str] = "seed_design"

    def objective(self):
        from .seed_objective import Objective

        return Objective(self)

    def road_for(self, x, t_on=None, *, exact: bool = False) -> jaxhump.Street:
        """The road of design vector `x` (traceable): the template with the layout applied.

        Args:
            x: design vector, shape (n_vars,).
            t_on: zone entry time, s (default the problem's `t_on`).
            exact: the seed's exact trapezoid (sharp corners) instead of the rounded one.
        """
        width, duty = x[0], x[1]
        h = x[2] if self.height_bounds is not None else self.road.humps[0].h
        return jaxhump.Street.seed(
            h=h, s1=duty * width, s2=(1.0 - duty) * width, A=self.road.roughness.A,
            sigma=self.road.roughness.sigma, t_on=self.t_on if t_on is None else t_on,
            n_humps=None, corner_width=0.0 if exact else float(self.corner_width),
            rear_wheel=self.road.rear_wheel,
        )


def to_box(u, lo, hi):
    """Map unconstrained parameters onto the box: `lo + (hi - lo) * sigmoid(u)`."""
    return lo + (hi - lo) * jax.nn.sigmoid(u)


def from_box(x, lo, hi, margin: float = 1e-9):
    """Inverse of `to_box` (points on the boundary are pulled in by `margin`)."""
    p = (np.asarray(x, dtype=float) - lo) / (hi - lo)
    p = np.clip(p, margin, 1.0 - margin)
    return jnp.asarray(np.log(p) - np.log1p(-p))


def stack_vehicles(vehicles) -> jaxhump.AbstractVehicleModel:
    """The fleet (of one model) as one vehicle whose fields have a leading axis (for vmap)."""
    return jax.tree.map(lambda *leaves: jnp.stack(leaves), *vehicles)


def fleet_power_forms(vehicles, smoothing: float = 0.0) -> tuple[bool, ...] | None:
    """One set of `jaxhump.power_forms` right for every vehicle of `vehicles` (concrete):
    the square roots for a spring only where every vehicle's exponent allows them, so that
    the fleet's solves share one compiled program. Models without such springs (their
    `power_forms` is None) take no part; None where no vehicle has them."""
    forms = [f for f in (v.power_forms(smoothing) for v in vehicles) if f is not None]
    if not forms:
        return None
    return tuple(all(f[i] for f in forms) for i in range(len(forms[0])))
