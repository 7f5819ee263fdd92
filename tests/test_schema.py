"""The schemas of the TOML files and their one loader (`jaxhump.core.schema`).

Each rule of the loader, with the exact one-line message that names the file, the key, the
value and what is accepted; for every key of the three file formats (`--params`, a sweep
configuration, the design files), values of the wrong TOML type drawn by hypothesis and
refused naming that key; and each reader refusing a wrong-typed value of a real file with the
schema's message, before anything is built or compiled.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import math

import hypothesis.strategies as st
import pytest
from _compiles import no_compilation
from hypothesis import HealthCheck, given, settings

import jaxhump
from jaxhump.cli import add_param_arguments, add_road_arguments, build_parser, road_from_args
from jaxhump.cli.params import STREET_TABLE as PARAMS_STREET
from jaxhump.cli.params import load_params, params_from_args, params_schema
from jaxhump.core.schema import (
    Bool,
    Key,
    ListOf,
    Number,
    OneOf,
    Table,
    Text,
    fields_table,
    key_path,
    load,
)
from jaxhump.design import schema as design_schema
from jaxhump.road.seed import SeedRoadFields
from jaxhump.sweep.grid import PROFILES, SETTINGS_TABLE, SweepGrid, SweepSettings, sweep_schema


def _refusal(schema, data, where="spec 's.toml'") -> str:
    with pytest.raises(ValueError) as err:
        load(schema, data, where)
    text = str(err.value)
    assert "\n" not in text, text
    return text


# ---------------------------------------------------------------- the loader's rules

FLEET = Table((Key("fleet", ListOf(Table((
    Key("vehicle", Text(), required=True),
    Key("role", Text(("comfort", "deterrent", "pass")), required=True),
    Key("maximise", Bool()),
    Key("speeds_kmh", ListOf(Number(lo=0.0, hi=200.0, lo_open=True, unit="km/h"), 2, 2)),
)), min_len=1)),), noun="table")
STREET = Table((Key("street", Table((
    Key("spacing", Number(lo=0.0, lo_open=True, unit="m")),
    Key("humps", Number(lo=1, integer=True)),
    Key("duty", Number(lo=0.0, hi=1.0, lo_open=True, hi_open=True)),
    Key("design", ListOf(Text(("height", "spacing")), min_len=1)),
    Key("positions", ListOf(Number(unit="m"), wrap=True)),
    Key("bounds", Table((Key("height", ListOf(Number(lo=0.0, unit="m"), 2, 2)),))),
)), default={}),), noun="table")


def _car(**entry):
    return {"fleet": [{"vehicle": "van", "role": "pass", **entry}]}


def test_booleans_only_from_toml_booleans():
    assert load(FLEET, _car(maximise=True))["fleet"][0]["maximise"] is True
    assert _refusal(FLEET, _car(maximise="false")) == (
        "spec 's.toml': [fleet[0]] maximise = 'false' is a string (accepted: true or false)")
    for number, shown in ((0, "0 is an integer"), (1.0, "1.0 is a float")):
        assert _refusal(FLEET, _car(maximise=number)) == (
            f"spec 's.toml': [fleet[0]] maximise = {shown} (accepted: true or false)")


def test_numbers_never_from_booleans_and_as_given():
    out = load(STREET, {"street": {"spacing": 60, "humps": 3}})["street"]
    assert out == {"spacing": 60, "humps": 3} and type(out["spacing"]) is int
    assert _refusal(STREET, {"street": {"spacing": True}}) == (
        "spec 's.toml': [street] spacing = True is a boolean (accepted: a finite number > 0 m)")
    assert _refusal(STREET, {"street": {"humps": False}}).endswith(
        "[street] humps = False is a boolean (accepted: an integer >= 1)")
    assert _refusal(STREET, {"street": {"humps": 2.0}}).endswith(
        "[street] humps = 2.0 is a float (accepted: an integer >= 1)")


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_nan_and_infinities_are_refused_unless_the_key_allows_them(value):
    assert _refusal(STREET, {"street": {"spacing": value}}) == (
        f"spec 's.toml': [street] spacing = {value!r} is not finite (accepted: a finite number "
        f"> 0 m)")
    assert load(Number(finite=False), value) is value
    assert Number(finite=False).accepted() == "a number"


@pytest.mark.parametrize("key, value, accepted", [
    ("spacing", 0.0, "a finite number > 0 m"),
    ("spacing", -1, "a finite number > 0 m"),
    ("humps", 0, "an integer >= 1"),
    ("duty", 1.0, "a finite number in (0, 1)"),
    ("duty", 0, "a finite number in (0, 1)"),
])
def test_out_of_range_names_key_value_and_range(key, value, accepted):
    assert _refusal(STREET, {"street": {key: value}}) == (
        f"spec 's.toml': [street] {key} = {value!r} is out of range (accepted: {accepted})")


def test_a_list_where_a_list_is_expected():
    assert load(FLEET, _car(speeds_kmh=[10, 15]))["fleet"][0]["speeds_kmh"] == (10, 15)
    accepted = "a list of 2 items, each a finite number in (0, 200] km/h"
    assert _refusal(FLEET, _car(speeds_kmh=30)) == (
        f"spec 's.toml': [fleet[0]] speeds_kmh = 30 is an integer (accepted: {accepted})")
    assert _refusal(FLEET, _car(speeds_kmh=[10, 15, 20])) == (
        f"spec 's.toml': [fleet[0]] speeds_kmh = [10, 15, 20] has 3 items (accepted: "
        f"{accepted})")
    assert _refusal(FLEET, _car(speeds_kmh=[10, "15"])) == (
        "spec 's.toml': [fleet[0]] speeds_kmh[1] = '15' is a string (accepted: a finite "
        "number in (0, 200] km/h)")
    assert _refusal(FLEET, {"fleet": []}) == (
        "spec 's.toml': fleet = [] has 0 items (accepted: a list of 1 or more items, each a "
        "table with keys vehicle, role, maximise, speeds_kmh)")
    # Only a key that says so takes one value for a list of one.
    assert load(STREET, {"street": {"positions": 20.0}})["street"]["positions"] == (20.0,)
    assert "or one such value alone" in STREET.keys[0].kind.keys[4].kind.accepted()


def test_strings_only_where_strings_are_expected():
    assert _refusal(STREET, {"street": {"design": "height"}}) == (
        "spec 's.toml': [street] design = 'height' is a string (accepted: a list of 1 or more "
        "items, each one of 'height', 'spacing')")
    assert _refusal(STREET, {"street": {"design": ["height", 3]}}).endswith(
        "[street] design[1] = 3 is an integer (accepted: one of 'height', 'spacing')")
    assert _refusal(Table((Key("name", Text()),)), {"name": 3}, "") == (
        "name = 3 is an integer (accepted: a string)")


def test_enumerations_and_spellings():
    assert _refusal(FLEET, _car(role="bus")) == (
        "spec 's.toml': [fleet[0]] role = 'bus' is not allowed (accepted: one of 'comfort', "
        "'deterrent', 'pass')")
    profile = Text(("round-top", "flat-top"), fold=lambda s: s.replace("_", "-"),
                   note="_ may stand for -")
    assert load(profile, "round_top") == "round-top"
    assert _refusal(profile, "round") == (
        "spec 's.toml': the document = 'round' is not allowed (accepted: one of 'round-top', "
        "'flat-top' (_ may stand for -))")


def test_tables_unknown_and_missing_keys():
    assert _refusal(STREET, {"street": {"gap": 3}}) == (
        "spec 's.toml': [street] gap = 3 is an unknown key (accepted: spacing, humps, duty, "
        "design, positions, bounds)")
    assert _refusal(STREET, {"solver": {}}) == (
        "spec 's.toml': solver = {} is an unknown table (accepted: street)")
    assert _refusal(STREET, {"street": {"bounds": "x"}}) == (
        "spec 's.toml': [street] bounds = 'x' is a string (accepted: a table with keys height)")
    assert _refusal(STREET, {"street": {"bounds": {"height": [0.1]}}}).startswith(
        "spec 's.toml': [street.bounds] height = [0.1] has 1 item (accepted: a list of 2 items")
    assert _refusal(FLEET, {"fleet": [{"vehicle": "van"}]}) == (
        "spec 's.toml': [fleet[0]] role is missing (required: one of 'comfort', 'deterrent', "
        "'pass')")
    assert load(STREET, {}) == {"street": {}}  # a default is filled in, checked
    assert load(Table(extra=Number()), {"a": 1, "b": 2.5}) == {"a": 1, "b": 2.5}


def test_exactly_one_of_and_one_of_kinds():
    span = Table((Key("start", Number(), required=True), Key("step", Number(lo=0.0)),
                  Key("num", Number(lo=1, integer=True))), exactly_one=("step", "num"))
    assert load(span, {"start": 1, "num": 3}) == {"start": 1, "num": 3}
    assert _refusal(span, {"start": 1}, "") == (
        "the document = {'start': 1} needs exactly one of 'step' or 'num' (accepted: a table "
        "with keys start, step, num; given: none)")
    threshold = Table((Key("threshold", OneOf(Number(lo=0.0, lo_open=True),
                                              Text(("uncomfortable",)))),))
    assert load(threshold, {"threshold": "uncomfortable"}) == {"threshold": "uncomfortable"}
    assert _refusal(threshold, {"threshold": -1.0}, "") == (  # refused as a number
        "threshold = -1.0 is out of range (accepted: a finite number > 0)")
    assert _refusal(threshold, {"threshold": [1.0]}, "") == (
        "threshold = [1.0] is a list (accepted: a finite number > 0 or one of 'uncomfortable')")


def test_key_paths_and_long_values():
    assert key_path(("street", "spacing")) == "[street] spacing"
    assert key_path(("street", "bounds", "height")) == "[street.bounds] height"
    assert key_path(("fleet", 0, "role")) == "[fleet[0]] role"
    assert key_path(("grid", "speed", 1)) == "[grid] speed[1]"
    assert key_path(("vehicle",)) == "vehicle"
    text = _refusal(STREET, {"street": {"spacing": "x" * 200}})
    assert "'xxx" in text and "..." in text and len(text) < 200


def test_fields_tables_follow_the_classes():
    vehicle = fields_table(jaxhump.Vehicle)
    assert vehicle.names == tuple(f.name for f in dataclasses.fields(jaxhump.Vehicle))
    kinds = {key.name: key.kind for key in vehicle.keys}
    assert kinds["degressive_dampers"] == Bool() and kinds["m_b"] == Number()
    road = {key.name: key.kind for key in fields_table(SeedRoadFields).keys}
    assert road["rear_wheel"] == Text(("lag", "seed")) and road["n_humps"] == Number()


def test_the_schemas_name_the_fields_of_the_objects_they_build():
    from jaxhump.design.seed_problem import DesignProblem
    from jaxhump.design.street import Requirement, StreetProblem

    def fields(cls):
        return {f.name for f in dataclasses.fields(cls)}

    assert set(SETTINGS_TABLE.names) == fields(SweepSettings) | {"chunk_size"}
    assert set(design_schema.DESIGN_TABLE.names) == (
        fields(DesignProblem) - {"vehicles", "road"} | set(design_schema.SEARCH_KEYS))
    assert set(design_schema.STREET_TABLE.names) == (
        fields(StreetProblem) - {"fleet", "vehicles", "enveloping"} | {"enveloping_m"})
    assert set(design_schema.REQUIREMENT_TABLE.names) == fields(Requirement)
    parser = argparse.ArgumentParser()
    add_road_arguments(parser)
    assert set(PARAMS_STREET.names) == {a.dest for a in parser._actions} - {"help"}


# ---------------------------------------------------------------- every key of every schema

SCHEMAS = {
    "params": params_schema(street=True),
    "sweep": sweep_schema(),
    **{f"sweep-{name}": sweep_schema(name) for name in PROFILES},
    "sweep-unknown-profile": sweep_schema("speed_cushion"),
    "design": design_schema.DESIGN_FILE,
    "spec": design_schema.STREET_SPEC,
}


def _keys(kind, at=()):
    """`(path, kind)` of every key under `kind`, through lists and the kinds of a `OneOf`."""
    if isinstance(kind, Table):
        named = [(key.name, key.kind) for key in kind.keys]
        for name, sub in named + ([("any_key", kind.extra)] if kind.extra else []):
            yield at + (name,), sub
            yield from _keys(sub, at + (name,))
    elif isinstance(kind, ListOf):
        yield from _keys(kind.item, at + (0,))
    elif isinstance(kind, OneOf):
        for sub in kind.kinds:
            yield from _keys(sub, at)


def _unique_keys():
    seen, out = set(), []
    for name, schema in SCHEMAS.items():
        for path, kind in _keys(schema):
            if (path, repr(kind)) not in seen:
                seen.add((path, repr(kind)))
                out.append(pytest.param(name, path, kind, id=f"{name}:{key_path(path)}"))
    return out


KEYS = _unique_keys()


def _example(kind):
    """A value that `kind` accepts."""
    if isinstance(kind, Bool):
        return True
    if isinstance(kind, Number):
        ends = [e for e in (kind.lo, kind.hi) if e is not None]
        middle = [0.5 * (kind.lo + kind.hi)] if len(ends) == 2 else []
        for x in middle + [e + d for e in ends for d in (0, 1, -1)] + [0, 1, -1]:
            x = round(x) if kind.integer else float(x)
            with contextlib.suppress(ValueError):
                return load(kind, x)
        raise AssertionError(f"no example of {kind}")
    if isinstance(kind, Text):
        return kind.choices[0] if kind.choices else "x"
    if isinstance(kind, ListOf):
        return [_example(kind.item)] * max(kind.min_len, 1)
    if isinstance(kind, Table):
        out = {key.name: _example(key.kind) for key in kind.keys if key.required}
        for key in kind.keys:
            if key.name in kind.exactly_one[:1]:
                out[key.name] = _example(key.kind)
        return out
    if isinstance(kind, OneOf):
        return _example(kind.kinds[0])
    raise TypeError(kind)


def _place(kind, path, value):
    """A value that `kind` accepts, but with `value` at `path`."""
    if not path:
        return value
    head, rest = path[0], path[1:]
    if isinstance(kind, OneOf):
        wanted = ListOf if isinstance(head, int) else Table
        kind = next(k for k in kind.kinds if isinstance(k, wanted))
    if isinstance(kind, ListOf):
        return [_place(kind.item, rest, value)] * max(kind.min_len, 1)
    doc = _example(kind)
    if head in kind.exactly_one:
        doc = {k: v for k, v in doc.items() if k not in kind.exactly_one}
    sub = next((key.kind for key in kind.keys if key.name == head), kind.extra)
    doc[head] = _place(sub, rest, value)
    return doc


#: Values of each TOML type, as `tomllib` gives them.
TYPES = {
    "string": st.text(max_size=8),
    "boolean": st.booleans(),
    "integer": st.integers(-10**6, 10**6),
    "float": st.floats(-1e6, 1e6),
    "non-finite": st.sampled_from([math.nan, math.inf, -math.inf]),
    "list": st.lists(st.one_of(st.text(max_size=3), st.booleans()), min_size=1, max_size=3),
    "table": st.dictionaries(st.text(max_size=3), st.integers(), min_size=1, max_size=2),
}


def _takes(kind) -> set:
    """The TOML types that `kind` takes."""
    if isinstance(kind, Bool):
        return {"boolean"}
    if isinstance(kind, Number):
        return {"integer"} if kind.integer else {"integer", "float"} | (
            set() if kind.finite else {"non-finite"})
    if isinstance(kind, Text):
        return {"string"}
    if isinstance(kind, ListOf):
        return {"list"} | (_takes(kind.item) if kind.wrap else set())
    if isinstance(kind, Table):
        return {"table"}
    return set().union(*(_takes(k) for k in kind.kinds))


def _wrong_type(kind):
    return st.one_of(*(TYPES[name] for name in sorted(set(TYPES) - _takes(kind))))


def _wrong(kind):
    """Values of a TOML type `kind` does not take, and lists of them where it takes a list."""
    lists = [k for k in (kind.kinds if isinstance(kind, OneOf) else (kind,))
             if isinstance(k, ListOf)]
    items = [st.lists(_wrong_type(k.item), min_size=max(k.min_len, 1),
                      max_size=k.max_len or max(k.min_len, 3)) for k in lists]
    return st.one_of(_wrong_type(kind), *items)


def test_every_key_of_every_schema_is_covered():
    names = {key_path(p.values[1]) for p in KEYS}
    for expected in ("[vehicle] m_b", "[road] rear_wheel", "[street] positions",
                     "[street.hump] any_key", "[grid] speed", "[grid.speed] num",
                     "[sweep] metrics", "[road] n_humps", "[design] lyapunov",
                     "[street.bounds] spacing", "[fleet[0]] maximise", "[search] inner"):
        assert expected in names, expected
    assert len(KEYS) > 200


@pytest.mark.parametrize("name, path, kind", KEYS)
def test_every_key_takes_a_value_of_its_kind(name, path, kind):
    load(SCHEMAS[name], _place(SCHEMAS[name], path, _example(kind)), "f.toml")


@pytest.mark.parametrize("name, path, kind", KEYS)
@settings(max_examples=8, deadline=None, database=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_every_key_refuses_values_of_the_wrong_type(name, path, kind, data):
    value = data.draw(_wrong(kind))
    text = _refusal(SCHEMAS[name], _place(SCHEMAS[name], path, value), "file 'f.toml'")
    assert text.startswith(f"file 'f.toml': {key_path(path)}"), text
    assert "--" not in text.rsplit("(accepted: ", 1)[1], text  # TOML keys, not options
    if not isinstance(value, (list, tuple)) or "list" not in _takes(kind):
        assert f"{key_path(path)} = {repr(value)[:50]}" in text, text


# ---------------------------------------------------------------- the readers use the loader


def _road_args(argv):
    p = argparse.ArgumentParser()
    add_param_arguments(p)
    add_road_arguments(p)
    return p.parse_args(argv)


def test_the_params_reader_refuses_by_the_schema(tmp_path):
    path = tmp_path / "p.toml"
    where = f"parameter file {str(path)!r}"
    cases = [
        ('[street]\nprofile = "round_top"\nhumps = "3"\n',
         "[street] humps = '3' is a string (accepted: an integer >= 1)"),
        ('[street]\nprofile = "round_top"\npositions = 20.0\n',
         "[street] positions = 20.0 is a float (accepted: a list of 1 or more items, each a "
         "finite number m)"),
        ('[street]\nprofile = "round_top"\n[street.hump]\nplateau = 3.0\n',
         "[street.hump] plateau = 3.0 is an unknown field of a round-top hump (accepted: h, "
         "length, height)"),
        ('[street]\nprofile = "speed_cushion"\n',
         "[street] profile = 'speed_cushion' is not allowed (accepted: one of 'seed', "),
        ("[vehicle]\ndegressive_dampers = 1\n",
         "[vehicle] degressive_dampers = 1 is an integer (accepted: true or false)"),
    ]
    for text, words in cases:
        path.write_text(text)
        with no_compilation(), pytest.raises(ValueError) as err:
            road_from_args(_road_args(["--params", str(path)]),
                           params_from_args(_road_args(["--params", str(path)]))[1])
        assert str(err.value).startswith(f"{where}: {words}"), str(err.value)
    path.write_text('[vehicle]\nm_b = 1200\n[street]\nprofile = "round_top"\n')
    assert load_params(path) == {"vehicle": {"m_b": 1200}, "road": {},
                                 "street": {"profile": "round-top"}}
    with pytest.raises(ValueError, match=r"street = \{'profile': 'round_top'\} is an unknown "
                                         r"table \(accepted: vehicle, road\)"):
        load_params(path, street=False)


def test_the_sweep_reader_refuses_by_the_schema(tmp_path):
    path = tmp_path / "sweep.toml"
    where = f"sweep configuration {str(path)!r}"
    cases = [
        ('[grid]\nspeed = 50\n[sweep]\nmetrics = "wk_rms"\n',
         "[sweep] metrics = 'wk_rms' is a string (accepted: a list of 1 or more items, each "
         "one of 'rms_body_acc'"),
        ("[grid]\nspeed = [40, true]\n",
         "[grid] speed[1] = True is a boolean (accepted: a finite number > 0 km/h)"),
        ("[grid]\nspeed = {start = 40, stop = 50, num = 2.5}\n",
         "[grid.speed] num = 2.5 is a float (accepted: an integer in [1, 1e+07])"),
        ('[grid]\nspeed = 50\nramp = [1.0]\n[road]\nprofile = "round-top"\n',
         "[grid] ramp = [1.0] is an unknown grid axis (accepted: speed, h, length, spacing)"),
        ('[road]\nprofile = "round_top"\nn_humps = 2.0\n',
         "[road] n_humps = 2.0 is a float (accepted: an integer >= 1)"),
        ("[vehicle]\nm_b = '1200'\n", "[vehicle] m_b = '1200' is a string"),
    ]
    for text, words in cases:
        path.write_text(text)
        with no_compilation(), pytest.raises(ValueError) as err:
            jaxhump.load_sweep_config(path)
        assert str(err.value).startswith(f"{where}: {words}"), str(err.value)
    with pytest.raises(ValueError, match=r"^\[grid\] speed = True is a boolean"):
        SweepGrid.from_dict({"speed": True})
    with pytest.raises(ValueError, match=r"^\[grid\] mass = 1 is an unknown grid axis"):
        SweepGrid.from_dict({"speed": 50, "mass": 1})


def _optimize_args(*argv):
    return build_parser().parse_args(["optimize", *argv])


def test_the_design_readers_refuse_by_the_schema(tmp_path):
    from jaxhump.design.cli import problem_from_args, street_problem_from_args

    spec = tmp_path / "street.toml"
    where = f"street spec {str(spec)!r}"
    fleet = '[[fleet]]\nvehicle = "van"\nrole = "pass"\n'
    # Four values the hand-written readers once read as something else.
    cases = [
        (fleet + 'maximise = "false"\n',
         "[fleet[0]] maximise = 'false' is a string (accepted: true or false)"),
        ('[street]\ndesign = "height"\n',
         "[street] design = 'height' is a string (accepted: a list of 1 or more items"),
        (fleet + "speeds_kmh = 30\n",
         "[fleet[0]] speeds_kmh = 30 is an integer (accepted: a list of 2 items, each a finite "
         "number in (0, 200] km/h)"),
        ('[street]\nbounds = "x"\n',
         "[street] bounds = 'x' is a string (accepted: a table with keys height, length, "),
        ('[street]\nprofile = "round-top"\n[street.bounds]\nheight = [0.1, "0.02"]\n',
         "[street.bounds] height[1] = '0.02' is a string (accepted: a finite number >= 0 m)"),
        ("[fleet]\nvehicle = 'van'\n", "fleet = {'vehicle': 'van'} is a table (accepted: a list"),
    ]
    for text, words in cases:
        spec.write_text(text)
        with no_compilation(), pytest.raises(ValueError) as err:
            street_problem_from_args(_optimize_args("--spec", str(spec)))
        assert str(err.value).startswith(f"{where}: {words}"), str(err.value)
    config = tmp_path / "design.toml"
    config.write_text('[design]\nlyapunov = "false"\n')
    with no_compilation(), pytest.raises(ValueError) as err:
        problem_from_args(_optimize_args("--config", str(config)))
    assert str(err.value) == (f"design file {str(config)!r}: [design] lyapunov = 'false' is a "
                              f"string (accepted: true or false)")
    config.write_text("[design]\nsteps = 2\nwindow = [0.3, 0.6]\n[vehicle]\nm_b = 1\n")
    with pytest.raises(ValueError, match=r"vehicle = \{'m_b': 1\} is an unknown table "
                                         r"\(accepted: design\)"):
        problem_from_args(_optimize_args("--config", str(config)))


def test_accepted_design_files_build_the_same_objects(tmp_path):
    from jaxhump.design.cli import street_problem_from_args

    spec = tmp_path / "street.toml"
    spec.write_text(
        '[street]\nprofile = "round-top"\ntarget_kmh = 25\ndesign = ["height", "spacing"]\n'
        "[street.bounds]\nheight = [0.03, 0.09]\n"
        '[[fleet]]\nvehicle = "van"\nrole = "pass"\nmetric = "mtvv"\n'
        'threshold = "uncomfortable"\nspeeds_kmh = [10, 15]\nmaximise = true\n'
        "[search]\nsteps = 3\n")
    problem, search = street_problem_from_args(_optimize_args("--spec", str(spec)))
    assert problem.design == ("height", "spacing") and problem.bounds["height"] == (0.03, 0.09)
    assert problem.fleet[0].speeds_kmh == (10.0, 15.0) and problem.fleet[0].maximise is True
    assert problem.target_kmh == 25 and search == {"steps": 3}
