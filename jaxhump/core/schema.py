"""Schemas of the TOML files the package reads, and the one loader that checks them.

A schema describes a file key by key. A `Key` pairs a TOML key with the kind of value it
takes:

- `Bool`: `true` or `false`;
- `Number`: an integer or a real number, in an accepted range, in a unit;
- `Text`: a string, free or one of some choices;
- `ListOf`: an array of values of one kind, of an accepted length;
- `Table`: a nested table of keys (or of any keys, all of one kind);
- `OneOf`: any of several kinds, told apart by the TOML type of the value.

`load(schema, data, where)` checks a parsed document (`tomllib`'s dicts) and returns plain
Python values: dicts for tables, tuples for arrays, and the numbers, strings and booleans as
given. A value that does not fit is refused with a `ValueError` of one line that names the
file, the key, the value given and what the key accepts, e.g.

    parameter file 'car.toml': [street] spacing = -1.0 is out of range (accepted: a finite
    number > 0 m)

TOML's types are taken strictly, so that a slip is refused instead of read as something
else: a boolean only from `true` or `false` (never from a string or a number), a number
never from a boolean, an array where an array is expected (a single value only where the key
says that it stands for an array of one), a string only where a string is expected, and no
NaN or infinity unless the key allows them. What relates several keys (the ends of a range,
a hump that must fit its spacing) is checked by the object built from the values, which
names its fields.

Example:
    >>> from jaxhump.core.schema import Key, Number, Table, load
    >>> street = Table((Key("spacing", Number(lo=0.0, lo_open=True, unit="m")),))
    >>> params = Table((Key("street", street, default={}),), noun="table")
    >>> load(params, {"street": {"spacing": 60}}, "parameter file 'p.toml'")
    {'street': {'spacing': 60}}
    >>> load(params, {}, "parameter file 'p.toml'")
    {'street': {}}
    >>> load(params, {"street": {"spacing": "60"}}, "parameter file 'p.toml'")
    Traceback (most recent call last):
    ValueError: parameter file 'p.toml': [street] spacing = '60' is a string (accepted: ...)
"""

from __future__ import annotations

import ast
import dataclasses
import math
import numbers
import typing
from collections.abc import Callable, Mapping
from typing import Any

__all__ = ["Kind", "Bool", "Number", "Text", "ListOf", "Table", "OneOf", "Key", "MISSING",
           "load", "key_path", "fields_table"]

# A refused value is shown by its repr, cut to this many characters.
_MAX_SHOWN = 60

# A table with more keys than this is named by its first and last key in messages.
_MAX_LISTED = 12


class _Missing:
    def __repr__(self) -> str:
        return "MISSING"


#: The default of a `Key` without one: an absent key is left out of the result.
MISSING = _Missing()


class _Refused(Exception):
    """A value that its kind refuses: the message, less the name of the file."""


def _shown(value) -> str:
    text = repr(value)
    return text if len(text) <= _MAX_SHOWN else text[: _MAX_SHOWN - 3] + "..."


def _toml_type(value) -> str:
    """The TOML type of `value`, with its article: "a string", "an integer", ..."""
    if isinstance(value, bool):
        return "a boolean"
    if isinstance(value, numbers.Integral):
        return "an integer"
    if isinstance(value, numbers.Real):
        return "a float"
    if isinstance(value, str):
        return "a string"
    if isinstance(value, (list, tuple)):
        return "a list"
    if isinstance(value, Mapping):
        return "a table"
    return f"a {type(value).__name__}"


def _dotted(parts) -> str:
    text = ""
    for part in parts:
        text += f"[{part}]" if isinstance(part, int) else (f".{part}" if text else str(part))
    return text


def key_path(at: tuple) -> str:
    """A key's place in its document as a person reads it: `[street.bounds] height`.

    `at` is the path from the top of the document, an array index as an int:
    `("street", "spacing")` is `[street] spacing`, `("fleet", 0, "role")` is
    `[fleet[0]] role`, `("grid", "speed", 1)` is `[grid] speed[1]`, and `("vehicle",)`, a
    key of the top level, is `vehicle`.

    Example:
        >>> from jaxhump.core.schema import key_path
        >>> key_path(("street", "bounds", "height")), key_path(("fleet", 0, "role"))
        ('[street.bounds] height', '[fleet[0]] role')
    """
    last = max((i for i, part in enumerate(at) if not isinstance(part, int)), default=0)
    table, key = _dotted(at[:last]), _dotted(at[last:])
    return f"[{table}] {key}" if table else key


def _refuse(at: tuple, value, problem: str, accepted: str):
    subject = key_path(at) or "the document"
    raise _Refused(f"{subject} = {_shown(value)} {problem} (accepted: {accepted})")


class Kind:
    """What a key's value may be.

    A kind says in words what it accepts (`accepted`), whether a value is of a TOML type it
    takes (`takes`), and checks the rest of a value of that type (`check`: range, choices,
    elements, keys), returning it as plain Python values.
    """

    def accepted(self) -> str:
        raise NotImplementedError

    def takes(self, value) -> bool:
        raise NotImplementedError

    def check(self, value, at: tuple):
        return value

    def parse(self, value, at: tuple):
        """`value`, checked, as plain Python values; raises the loader's refusal naming `at`."""
        if not self.takes(value):
            _refuse(at, value, f"is {_toml_type(value)}", self.accepted())
        return self.check(value, at)


@dataclasses.dataclass(frozen=True)
class Bool(Kind):
    """A TOML boolean: `true` or `false`, never a string ("false") nor a number (0, 1)."""

    def accepted(self) -> str:
        return "true or false"

    def takes(self, value) -> bool:
        return isinstance(value, bool)


@dataclasses.dataclass(frozen=True)
class Number(Kind):
    """A TOML integer or float (never a boolean), in an accepted range and a unit.

    Attributes:
        lo, hi: the ends of the accepted range (None: unbounded on that side).
        lo_open, hi_open: whether the end itself is refused.
        unit: the value's unit, said in messages ("m", "km/h"; "" for a pure number).
        integer: take TOML integers only (2.0 is refused, as `check_int` refuses it).
        finite: refuse NaN and infinities.
    """

    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    unit: str = ""
    integer: bool = False
    finite: bool = True

    def accepted(self) -> str:
        text = "an integer" if self.integer else "a finite number" if self.finite else "a number"
        if self.lo is not None and self.hi is not None:
            text += (f" in {'(' if self.lo_open else '['}{self.lo:g}, "
                     f"{self.hi:g}{')' if self.hi_open else ']'}")
        elif self.lo is not None:
            text += f" {'>' if self.lo_open else '>='} {self.lo:g}"
        elif self.hi is not None:
            text += f" {'<' if self.hi_open else '<='} {self.hi:g}"
        return f"{text} {self.unit}" if self.unit else text

    def takes(self, value) -> bool:
        kind = numbers.Integral if self.integer else numbers.Real
        return isinstance(value, kind) and not isinstance(value, bool)

    def check(self, value, at: tuple):
        if self.finite and not self.integer and not math.isfinite(value):
            _refuse(at, value, "is not finite", self.accepted())
        below = self.lo is not None and (value <= self.lo if self.lo_open else value < self.lo)
        above = self.hi is not None and (value >= self.hi if self.hi_open else value > self.hi)
        if below or above:
            _refuse(at, value, "is out of range", self.accepted())
        return value


@dataclasses.dataclass(frozen=True)
class Text(Kind):
    """A TOML string, free or one of `choices`.

    Attributes:
        choices: the accepted strings (empty: any string).
        fold: the spelling a string is put in before it is compared with the choices and
            returned (`_` for `-`, say), or None to take it as written.
        note: said after the choices in messages (what `fold` forgives).
    """

    choices: tuple[str, ...] = ()
    fold: Callable[[str], str] | None = None
    note: str = ""

    def accepted(self) -> str:
        text = ("one of " + ", ".join(map(repr, self.choices))) if self.choices else "a string"
        return f"{text} ({self.note})" if self.note else text

    def takes(self, value) -> bool:
        return isinstance(value, str)

    def check(self, value, at: tuple):
        spelt = value if self.fold is None else self.fold(value)
        if self.choices and spelt not in self.choices:
            _refuse(at, value, "is not allowed", self.accepted())
        return spelt


@dataclasses.dataclass(frozen=True)
class ListOf(Kind):
    """A TOML array of values of one kind, returned as a tuple.

    Attributes:
        item: the kind of every element.
        min_len, max_len: the accepted number of elements (`max_len` None: no limit).
        wrap: a single value of `item`'s kind stands for an array of one; only for keys whose
            file format says so.
    """

    item: Kind
    min_len: int = 0
    max_len: int | None = None
    wrap: bool = False

    def accepted(self) -> str:
        if self.max_len == self.min_len:
            count = f"{self.min_len} "
        elif self.max_len is None:
            count = f"{self.min_len} or more " if self.min_len else ""
        else:
            count = f"{self.min_len} to {self.max_len} "
        noun = "item" if count == "1 " else "items"
        text = f"a list of {count}{noun}, each {self.item.accepted()}"
        return f"{text}, or one such value alone" if self.wrap else text

    def takes(self, value) -> bool:
        return isinstance(value, (list, tuple)) or (self.wrap and self.item.takes(value))

    def check(self, value, at: tuple):
        items = value if isinstance(value, (list, tuple)) else (value,)
        too_long = self.max_len is not None and len(items) > self.max_len
        if len(items) < self.min_len or too_long:
            _refuse(at, value, f"has {len(items)} item{'' if len(items) == 1 else 's'}",
                    self.accepted())
        return tuple(self.item.parse(v, at + (i,)) for i, v in enumerate(items))


@dataclasses.dataclass(frozen=True)
class Key:
    """One key of a table.

    Attributes:
        name: the TOML key.
        kind: what its value may be.
        required: refuse a table without it.
        default: the value taken when the key is absent (checked as a given one would be),
            or `MISSING` to leave the key out of the result, for the reader's own default.
        help: one line on what the key sets, with its unit.
    """

    name: str
    kind: Kind
    required: bool = False
    default: Any = MISSING
    help: str = ""


@dataclasses.dataclass(frozen=True)
class Table(Kind):
    """A TOML table of the keys `keys` and, with `extra`, of any other key of one kind.

    Attributes:
        keys: the table's keys, in the order that messages list them.
        extra: the kind of a key not in `keys`, or None to refuse such keys.
        noun: what the table's keys are, in messages ("key", "table", "grid axis").
        exactly_one: names of which exactly one must be given (a range's step or num).
    """

    keys: tuple[Key, ...] = ()
    extra: Kind | None = None
    noun: str = "key"
    exactly_one: tuple[str, ...] = ()

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(key.name for key in self.keys)

    def accepted(self) -> str:
        names = self.names
        if not names:
            return "a table" + (f", each value {self.extra.accepted()}" if self.extra else "")
        if len(names) > _MAX_LISTED:
            return f"a table of {len(names)} keys ({names[0]}, ..., {names[-1]})"
        return f"a table with keys {', '.join(names)}"

    def takes(self, value) -> bool:
        return isinstance(value, Mapping)

    def check(self, value, at: tuple):
        by_name = {key.name: key for key in self.keys}
        out = {}
        for name, item in value.items():
            if name in by_name:
                out[name] = by_name[name].kind.parse(item, at + (name,))
            elif self.extra is not None:
                out[name] = self.extra.parse(item, at + (name,))
            else:
                _refuse(at + (name,), item, f"is an unknown {self.noun}", ", ".join(self.names))
        for key in self.keys:
            if key.name in value:
                continue
            if key.required:
                raise _Refused(f"{key_path(at + (key.name,))} is missing (required: "
                               f"{key.kind.accepted()})")
            if key.default is not MISSING:
                out[key.name] = key.kind.parse(key.default, at + (key.name,))
        if self.exactly_one:
            given = [name for name in self.exactly_one if name in value]
            if len(given) != 1:
                names = " or ".join(map(repr, self.exactly_one))
                _refuse(at, value, f"needs exactly one of {names}",
                        f"{self.accepted()}; given: {', '.join(given) or 'none'}")
        return out


@dataclasses.dataclass(frozen=True, init=False)
class OneOf(Kind):
    """A value of any of `kinds`, told apart by its TOML type: the first kind that takes the
    value's type checks the rest (so a number out of range is refused as a number)."""

    kinds: tuple[Kind, ...]

    def __init__(self, *kinds: Kind):
        object.__setattr__(self, "kinds", kinds)

    def accepted(self) -> str:
        return " or ".join(kind.accepted() for kind in self.kinds)

    def takes(self, value) -> bool:
        return any(kind.takes(value) for kind in self.kinds)

    def check(self, value, at: tuple):
        return next(kind for kind in self.kinds if kind.takes(value)).check(value, at)


def load(schema: Kind, data, where: str = "", *, at: tuple = ()):
    """Check `data` against `schema` and return it as plain Python values.

    Args:
        schema: the kind of the whole of `data`, usually a `Table`.
        data: a parsed document (`tomllib.loads`), or the part of one found at `at`.
        where: the file, or whatever else `data` came from, leading every message
            ("parameter file 'car.toml'"); "" for none.
        at: the path of `data` in its document (`("grid",)`), so that messages name the
            keys as the document does.

    Returns:
        Dicts for tables, tuples for arrays, numbers, strings and booleans as given (a
        folded `Text` as folded), with the defaults of absent keys filled in.

    Raises:
        ValueError: one line naming `where`, the key, the value given and what is accepted.
    """
    try:
        return schema.parse(data, tuple(at))
    except _Refused as refused:
        raise ValueError(f"{where}: {refused}" if where else str(refused)) from None


def _kind_of(annotation) -> Kind:
    # Postponed annotations are strings: "bool", "Literal['lag', 'seed']", "Float[Array, '']".
    if isinstance(annotation, str):
        if annotation == "bool":
            return Bool()
        if annotation.startswith("Literal[") and annotation.endswith("]"):
            return Text(tuple(ast.literal_eval(f"({annotation[len('Literal['):-1]},)")))
        return Number()
    if annotation is bool:
        return Bool()
    if typing.get_origin(annotation) is typing.Literal:
        return Text(typing.get_args(annotation))
    return Number()


def fields_table(cls) -> Table:
    """A table with one key per field of the dataclass `cls`, of the kind its type says.

    A `bool` field takes `Bool`, a `Literal` of strings takes `Text` of those, and any other
    field a finite `Number`; the class checks ranges and units itself, naming the field. A
    file's table so follows the class's fields.

    Example:
        >>> import dataclasses
        >>> from typing import Literal
        >>> from jaxhump.core.schema import fields_table
        >>> @dataclasses.dataclass
        ... class Tyre:
        ...     radius: float = 0.3
        ...     side: Literal["left", "right"] = "left"
        >>> [key.kind.accepted() for key in fields_table(Tyre).keys]
        ['a finite number', "one of 'left', 'right'"]
    """
    return Table(tuple(Key(field.name, _kind_of(field.type)) for field in dataclasses.fields(cls)))
