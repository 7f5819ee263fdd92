"""The seed paper's road as a street: consecutive trapezoids with a roughness sine (eqs. 1-5).

The road is described in space: a wheel at road position `p` (metres from the start of the
hump zone) sees `z(p) = trap(p) + A sin(2 pi sigma p / s)` inside the zone and a flat road
outside it. With `p = v (t - t_on)` this is exactly the seed's time signal, eqs. 1-4, with
`T = s / v`, `T1 = delta T`, `ta = T1 / 4` and `tb = T1 - T1 / 4`: each hump rises over
`s1 / 4`, stays at `h` over `s1 / 2` and falls over `s1 / 4`, followed by a gap `s2`.

`Street.seed` builds it: one `Trapezoid` repeated every `s = s1 + s2` metres, `n_humps`
times or without end, with a `Roughness` overlay. `HumpRoad` keeps the name the seed's
road had before it was a street: calling it builds the same `Street`.
"""

from __future__ import annotations

import dataclasses
from typing import Literal

import jax.numpy as jnp

from ..core.validation import check_real, is_traced, to_real, to_static_real
from .profiles import HEIGHT_RANGE, LENGTH_MAX, Trapezoid, check_rounding
from .roughness import Roughness
from .street import T_ON_DEFAULT, Street

__all__ = ["HumpRoad", "SeedRoadFields", "T_ON_DEFAULT", "seed_street",
           "seed_street_from_width_duty"]

# Accepted range of each real parameter: (lower bound, bound excluded, upper bound, unit).
_RANGES = {
    "h": (HEIGHT_RANGE[0], False, HEIGHT_RANGE[1], "m"),
    "s1": (0.0, True, LENGTH_MAX, "m"),
    "s2": (0.0, True, None, "m"),
    "A": (0.0, False, None, "m"),
    "sigma": (0.0, True, None, ""),
    "t_on": (None, False, None, "s"),
}

# Said when a value is an array: one constructor call is one road.
_BATCH_HINT = "; a batch of roads is stacked from single ones, see help(jaxhump.Street.seed)"


@dataclasses.dataclass(frozen=True)
class SeedRoadFields:
    """The parameters of the seed's road (`Street.seed`), with their defaults: what a
    `[road]` table of a file and `--road KEY=VALUE` may set."""

    h: float = 0.02
    s1: float = 0.5
    s2: float = 0.5
    A: float = 0.0015
    sigma: float = 10.0
    t_on: float = 0.0
    n_humps: float | None = None
    corner_width: float = 0.0
    rear_wheel: Literal["lag", "seed"] = "lag"


def _check(prefix: str, values: dict) -> None:
    for name, (lo, lo_open, hi, unit) in _RANGES.items():
        check_real(f"{prefix}{name}", values[name], lo=lo, lo_open=lo_open, hi=hi, unit=unit,
                   scalar=True, array_hint=_BATCH_HINT)
    if values["n_humps"] is not None:
        check_real(f"{prefix}n_humps", values["n_humps"], lo=1.0, scalar=True,
                   integer_valued=True, note=", or None for an endless zone",
                   array_hint=_BATCH_HINT)
    limit = None if is_traced(values["s1"], values["s2"]) else \
        min(float(values["s1"]) / 4.0, float(values["s2"]))
    check_rounding(f"{prefix}corner_width", values["corner_width"], limit, "min(s1/4, s2)")
    rear = values["rear_wheel"]
    if not isinstance(rear, str) or rear not in ("lag", "seed"):
        raise ValueError(f"{prefix}rear_wheel = {rear!r} is not one of 'lag', 'seed'")


def seed_street(prefix: str = "Street.seed ", *args, **kwargs) -> Street:
    """`Street.seed` with its errors naming the parameters `prefix + name`; positional
    `args` in the order of `SeedRoadFields`."""
    names = [f.name for f in dataclasses.fields(SeedRoadFields)]
    if len(args) > len(names):
        raise TypeError(f"{prefix.strip()}: at most {len(names)} positional arguments")
    values = dataclasses.asdict(SeedRoadFields()) | dict(zip(names, args)) | kwargs
    unknown = sorted(set(values) - set(names))
    if unknown:
        raise TypeError(f"{prefix.strip()}: unknown parameter(s) {unknown}")
    # One converter for every real value (NumPy first: no compilation before the checks).
    for name in _RANGES:
        values[name] = to_real(values[name])
    if values["n_humps"] is not None:
        values["n_humps"] = to_real(values["n_humps"])
    values["corner_width"] = to_static_real(values["corner_width"])
    _check(prefix, values)
    s1, s2 = jnp.asarray(values["s1"], dtype=float), jnp.asarray(values["s2"], dtype=float)
    w = values["corner_width"]
    return Street(
        humps=(Trapezoid(h=values["h"], s1=s1, corner_width=w),),
        positions=jnp.zeros((1,)),
        t_on=values["t_on"],
        period_length=s1 + s2,
        n_periods=values["n_humps"],
        roughness=Roughness(A=values["A"], sigma=values["sigma"], edge_width=w),
        rear_wheel=values["rear_wheel"],
    )


def seed_street_from_width_duty(prefix: str, width, duty, **kwargs) -> Street:
    """`Street.seed_from_width_duty`, its errors naming the parameters `prefix + name`."""
    check_real("width", width, lo=0.0, lo_open=True, unit="m", scalar=True)
    check_real("duty", duty, lo=0.0, hi=1.0, lo_open=True, hi_open=True, scalar=True)
    width = jnp.asarray(width, dtype=float)
    duty = jnp.asarray(duty, dtype=float)
    return seed_street(prefix, s1=duty * width, s2=(1.0 - duty) * width, **kwargs)


class _SeedRoadName(type):
    """`HumpRoad(...)` builds the seed's street; `isinstance(road, HumpRoad)` asks whether a
    street is of the seed's form."""

    def __call__(cls, *args, **kwargs) -> Street:
        return seed_street("HumpRoad.", *args, **kwargs)

    def __instancecheck__(cls, obj) -> bool:
        return isinstance(obj, Street) and obj.seed_layout() is not None


class HumpRoad(metaclass=_SeedRoadName):
    """The seed's road by its former name: `HumpRoad(**kw)` is `Street.seed(**kw)`.

    Example:
        >>> import jaxhump
        >>> road = jaxhump.HumpRoad.from_width_duty(1.0, 0.45, h=0.02)
        >>> type(road).__name__, round(float(road.humps[0].s1), 3)
        ('Street', 0.45)
    """

    @staticmethod
    def from_width_duty(width, duty, **kwargs) -> Street:
        """`Street.seed_from_width_duty`."""
        return seed_street_from_width_duty("HumpRoad.", width, duty, **kwargs)
