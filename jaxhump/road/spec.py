"""A road as plain JSON values, and back: what stored results keep to rebuild their road.

`road_to_dict` writes every field of a road and of the modules it holds (profiles,
enveloping, speed profile, roughness) as `{"type": name, "fields": {...}}`, arrays as
lists; `road_from_dict` rebuilds it through the classes' constructors, so that their checks
run on what a file holds.
"""

from __future__ import annotations

import dataclasses

import equinox as eqx
import numpy as np

__all__ = ["road_from_dict", "road_to_dict"]


def _classes() -> dict:
    from . import enveloping, profiles, roughness, street

    out = {}
    for module in (enveloping, profiles, roughness, street):
        for name in module.__all__:
            obj = getattr(module, name)
            if isinstance(obj, type) and issubclass(obj, eqx.Module):
                out[name] = obj
    return out


def _value(x):
    if isinstance(x, eqx.Module):
        return road_to_dict(x)
    if isinstance(x, tuple):
        return [_value(v) for v in x]
    if x is None or isinstance(x, (str, bool, int)):
        return x
    arr = np.asarray(x, dtype=float)
    return float(arr) if arr.ndim == 0 else arr.tolist()


def road_to_dict(module) -> dict:
    """`{"type": class name, "fields": {name: JSON value}}` of a road or one of its parts.

    Example:
        >>> import jaxhump
        >>> from jaxhump.road.spec import road_to_dict, road_from_dict
        >>> d = road_to_dict(jaxhump.Street.seed(n_humps=3))
        >>> d["type"], d["fields"]["humps"][0]["type"], d["fields"]["n_periods"]
        ('Street', 'Trapezoid', 3.0)
        >>> road_from_dict(d).seed_layout()["n_humps"]
        3.0
    """
    return {"type": type(module).__name__,
            "fields": {f.name: _value(getattr(module, f.name))
                       for f in dataclasses.fields(module) if f.init}}


def _build(value, classes):
    if isinstance(value, dict) and set(value) == {"type", "fields"}:
        return road_from_dict(value, classes)
    if isinstance(value, list) and value and all(isinstance(v, dict) for v in value):
        return tuple(_build(v, classes) for v in value)
    return value


def road_from_dict(data: dict, classes: dict | None = None):
    """The road (or part) that `road_to_dict` described.

    Raises:
        ValueError: an unknown type, or a value its class refuses (the class's message).
    """
    classes = _classes() if classes is None else classes
    name = data.get("type")
    if name not in classes:
        raise ValueError(f"road type {name!r} is not one of {sorted(classes)}")
    fields = {k: _build(v, classes) for k, v in data["fields"].items()}
    return classes[name](**fields)
