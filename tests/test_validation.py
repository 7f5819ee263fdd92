"""Every bad value is refused by name, before anything compiles; every good one works.

Property-based (hypothesis): `Vehicle`s and seed roads (`Street.seed`) built from random valid values
construct (and a few simulate a short fixed-step span); built from random invalid values of
every kind (strings, None, complex numbers, bools, arrays, NaN, infinities, values out of
range) they raise a `ValueError` that names the field, and no XLA compilation happens on
the way. The accepted ranges are written here from the paper's physics, not read from the
code under test. Also: speeds grids (`check_speeds` at every scan), the one integer rule,
empty comfort windows, batches of vehicles, and the command line's `KEY=VALUE` parsing.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import math
import re
import tempfile
import warnings
from pathlib import Path

import equinox as eqx
import hypothesis.extra.numpy as hnp
import hypothesis.strategies as st
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from _compiles import no_compilation
from hypothesis import HealthCheck, given, settings

import jaxhump
import jaxhump.design.seed_problem
from jaxhump import design as optimize
from jaxhump.cli import main as cli_main
from jaxhump.cli.params import params_from_args
from jaxhump.core.validation import check_int, check_real, check_speeds, to_real

VEH = jaxhump.Vehicle()
ROAD = jaxhump.Street.seed(n_humps=3)

FAST = settings(max_examples=60, deadline=None, database=None,
                suppress_health_check=[HealthCheck.too_slow])

# ---------------------------------------------------------------- accepted ranges
# Written from the paper's physics: masses, inertia, lengths, stiffnesses and exponents are
# positive; gravity and damping coefficients may be zero, not negative.
V_POSITIVE = ["m_b", "m_f", "m_r", "J", "l_f", "l_r", "k_f1", "k_r1", "k_f2", "k_r2",
              "n_f1", "n_r1", "n_f2", "n_r2"]
V_NONNEGATIVE = ["g", "c_f1u", "c_f1d", "c_r1u", "c_r1d", "c_f2u", "c_f2d", "c_r2u", "c_r2d"]
# Every real field of Vehicle: those above and any added later with the real converter
# (checked for type only).
V_REAL = V_POSITIVE + V_NONNEGATIVE + [
    f.name for f in dataclasses.fields(jaxhump.Vehicle)
    if f.metadata.get("converter") is to_real and f.name not in V_POSITIVE + V_NONNEGATIVE]
R_POSITIVE = ["s1", "s2", "sigma"]
R_NONNEGATIVE = ["h", "A"]
R_REAL = R_POSITIVE + R_NONNEGATIVE + ["t_on"]
# Upper bounds of the seed road's parameters (a hump of metres is no speed hump), m.
R_UPPER = {"h": 0.3, "s1": 50.0}


def test_the_field_lists_cover_the_seed_parameters():
    assert len(set(V_POSITIVE) | set(V_NONNEGATIVE)) == 23  # Table 1 plus g
    assert set(V_REAL) <= {f.name for f in dataclasses.fields(jaxhump.Vehicle)}


def test_the_compilation_counter_counts():
    with pytest.raises(AssertionError, match="compiled"), no_compilation():
        jax.jit(lambda x: x * 3.0 + 1.0)(jnp.arange(7.0))


# ---------------------------------------------------------------- strategies
def _real_kinds(x: float):
    """`x` as each of the real types a user may write: float, NumPy scalar, 0-d arrays."""
    kinds = [st.just(x), st.just(np.float64(x)), st.just(np.asarray(x)),
             st.just(jnp.asarray(x))]
    if float(x).is_integer() and abs(x) < 2**53:
        kinds += [st.just(int(x)), st.just(np.int64(int(x)))]
    return st.one_of(*kinds)


# No subnormals in `positive`: no field takes a realistic value that small.
positive = st.floats(min_value=0.0, exclude_min=True, max_value=1e12,
                     allow_subnormal=False).flatmap(_real_kinds)
nonnegative = st.floats(min_value=0.0, max_value=1e12).flatmap(_real_kinds)
finite = st.floats(min_value=-1e12, max_value=1e12).flatmap(_real_kinds)

# Invalid for every real field, whatever its range.
not_real = st.one_of(
    st.text(max_size=6),                                    # '1.5', '', 'heavy'
    st.binary(max_size=3),
    st.none(),
    st.complex_numbers(max_magnitude=1e3),                  # complex even with zero imag
    st.complex_numbers(max_magnitude=1e3).map(np.complex128),
    st.booleans(), st.booleans().map(np.bool_),
    st.lists(st.floats(0.5, 2.0), min_size=1, max_size=3),   # a list where one number goes
    hnp.arrays(np.float64, hnp.array_shapes(min_dims=1, max_dims=2, max_side=3),
               elements=st.floats(0.5, 2.0)),
    hnp.arrays(np.float64, st.just((2,)), elements=st.floats(0.5, 2.0)).map(jnp.asarray),
    hnp.arrays(np.bool_, st.just(())),                      # a 0-d bool array
    st.sampled_from([math.nan, math.inf, -math.inf, np.float64("nan"), np.inf]),
    st.builds(object),
    st.dictionaries(st.text(max_size=2), st.floats(), max_size=1),
)
# Strictly negative by its bound: with `.filter(lambda v: v < 0)` on floats up to 0.0 the
# strategy still drew -0.0 and 0.0 (12 draws in 3000), which non-negative fields accept.
negative = st.floats(max_value=-np.finfo(np.float64).tiny, allow_infinity=False).flatmap(
    _real_kinds)
non_positive = st.floats(max_value=0.0, allow_infinity=False).flatmap(_real_kinds)


def _vehicle_bad(name: str):
    if name in V_POSITIVE:
        return st.one_of(not_real, non_positive)
    if name in V_NONNEGATIVE:
        return st.one_of(not_real, negative)
    return not_real


def _road_valid(name: str):
    if name in R_UPPER:
        lo = 0.0 if name in R_NONNEGATIVE else np.finfo(np.float64).tiny
        return st.floats(min_value=lo, max_value=R_UPPER[name]).flatmap(_real_kinds)
    return positive if name in R_POSITIVE else nonnegative


def _above(name: str):
    if name not in R_UPPER:
        return st.nothing()
    return st.floats(min_value=R_UPPER[name], exclude_min=True, allow_infinity=False,
                     max_value=1e12).flatmap(_real_kinds)


def _road_bad(name: str):
    if name in R_POSITIVE:
        return st.one_of(not_real, non_positive, _above(name))
    if name in R_NONNEGATIVE:
        return st.one_of(not_real, negative, _above(name))
    if name == "t_on":
        return not_real
    if name == "n_humps":  # None is valid (an endless zone)
        return st.one_of(not_real.filter(lambda v: v is not None),
                         st.floats(max_value=1.0, exclude_max=True, allow_infinity=False),
                         st.integers(max_value=0),
                         st.integers(1, 100).map(lambda k: k + 0.5))
    if name == "corner_width":  # with s1 = s2 = 0.5 m: [0, 0.125] m
        return st.one_of(not_real, negative,
                         st.floats(min_value=0.125, exclude_min=True, max_value=1e6))
    if name == "rear_wheel":
        return st.one_of(st.text(max_size=6).filter(lambda s: s not in ("lag", "seed")),
                         st.none(), st.integers(), st.floats())
    raise AssertionError(name)


def _assert_names(err: pytest.ExceptionInfo, qualified: str) -> None:
    msg = str(err.value)
    assert msg.startswith(f"{qualified} = "), msg
    assert re.search(r"accepted|not one of", msg), msg
    assert "\n" not in msg, msg


# ---------------------------------------------------------------- valid values
@FAST
@given(data=st.data())
def test_vehicle_from_random_valid_values(data):
    kw = {n: data.draw(positive, label=n) for n in V_POSITIVE}
    kw |= {n: data.draw(nonnegative, label=n) for n in V_NONNEGATIVE}
    car = jaxhump.Vehicle(**kw)
    for name, value in kw.items():
        got = getattr(car, name)
        assert isinstance(got, jax.Array) and got.shape == () and got.dtype == jnp.float64
        assert float(got) == float(np.asarray(value, dtype=np.float64))


@FAST
@given(data=st.data())
def test_road_from_random_valid_values(data):
    kw = {n: data.draw(_road_valid(n), label=n) for n in R_POSITIVE + R_NONNEGATIVE}
    kw["t_on"] = data.draw(finite, label="t_on")
    kw["n_humps"] = data.draw(st.one_of(st.none(), st.integers(1, 10**6),
                                        st.integers(1, 10**6).map(float)), label="n_humps")
    limit = min(float(kw["s1"]) / 4.0, float(kw["s2"]))
    kw["corner_width"] = data.draw(st.floats(0.0, limit), label="corner_width")
    kw["rear_wheel"] = data.draw(st.sampled_from(["lag", "seed"]), label="rear_wheel")
    road = jaxhump.Street.seed(**kw)
    assert type(road.humps[0].corner_width) is float
    layout = road.seed_layout()
    for name in R_REAL:
        if name != "s2":  # held as the period s1 + s2: s2 comes back to within rounding
            assert layout[name] == float(np.asarray(kw[name], dtype=np.float64))
    assert layout["s2"] == pytest.approx(float(np.asarray(kw["s2"], dtype=np.float64)),
                                         rel=1e-15, abs=4e-16 * layout["s1"])
    assert (road.n_periods is None) == (kw["n_humps"] is None)


def _around(default: float, lo: float, hi: float):
    return st.floats(lo * default, hi * default)


@settings(max_examples=10, deadline=None, database=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_random_valid_vehicles_and_roads_simulate(data):
    # Realistic spread around the seed's Table 1 (the whole accepted range holds vehicles
    # no fixed step can integrate); one short fixed-step RK4 run each, two compilations in
    # all (an endless and a finite zone are two pytree structures).
    kw = {}
    for name in V_POSITIVE + V_NONNEGATIVE:
        d = float(getattr(VEH, name))
        if name.startswith("n_"):
            kw[name] = data.draw(st.floats(1.0, 2.0), label=name)
        elif name == "g":
            kw[name] = data.draw(st.floats(9.0, 10.5), label=name)
        elif name in V_NONNEGATIVE:
            kw[name] = data.draw(_around(d, 0.0, 2.0), label=name)
        else:
            kw[name] = data.draw(_around(d, 0.7, 1.4), label=name)
    car = jaxhump.Vehicle(**kw)
    road = jaxhump.Street.seed(
        h=data.draw(st.floats(0.0, 0.05)), s1=data.draw(st.floats(0.2, 2.0)),
        s2=data.draw(st.floats(0.2, 2.0)), A=data.draw(st.floats(0.0, 0.003)),
        sigma=data.draw(st.floats(1.0, 20.0)), t_on=data.draw(st.floats(0.0, 0.1)),
        n_humps=data.draw(st.one_of(st.none(), st.integers(1, 5))),
    )
    speed = data.draw(st.floats(10.0, 90.0), label="speed_kmh")
    res = jaxhump.simulate(car, road, speed, 0.2, dt=1e-3, dt_save=1e-2, max_humps=0)
    assert res.ys.shape == (21, 8)
    assert np.all(np.isfinite(np.asarray(res.ys)))
    assert np.all(np.isfinite(np.asarray(res.body_acc)))


# ---------------------------------------------------------------- invalid values
@FAST
@given(data=st.data())
def test_vehicle_refuses_every_kind_of_bad_value_by_name(data):
    name = data.draw(st.sampled_from(V_REAL), label="field")
    bad = data.draw(_vehicle_bad(name), label="value")
    with no_compilation(), pytest.raises(ValueError) as err:
        jaxhump.Vehicle(**{name: bad})
    _assert_names(err, f"Vehicle.{name}")


@FAST
@given(data=st.data())
def test_road_refuses_every_kind_of_bad_value_by_name(data):
    name = data.draw(st.sampled_from(R_REAL + ["n_humps", "corner_width", "rear_wheel"]),
                     label="field")
    bad = data.draw(_road_bad(name), label="value")
    with no_compilation(), pytest.raises(ValueError) as err:
        jaxhump.Street.seed(**{name: bad})
    _assert_names(err, f"Street.seed {name}")


@pytest.mark.parametrize("value", [jnp.asarray(-1.5e308), jnp.asarray(-5e-324),
                                   jnp.asarray(-2, dtype=jnp.int32)])
def test_a_bad_jax_scalar_is_refused_before_any_compilation(value):
    # A concrete JAX scalar goes through NumPy: converting it on the device would compile
    # a program first (cleared caches make that visible whatever ran before), and XLA's
    # CPU conversion would flush the negative subnormal to zero.
    jax.clear_caches()
    with no_compilation(), pytest.raises(ValueError) as err:
        jaxhump.Street.seed(h=value)
    _assert_names(err, "Street.seed h")


@pytest.mark.parametrize("value", [np.complex128(1j), np.bool_(True), np.asarray(1j)])
def test_a_bad_numpy_scalar_in_a_static_field_is_refused_without_a_warning(value):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(ValueError) as err:
            jaxhump.Street.seed(corner_width=value)
    _assert_names(err, "Street.seed corner_width")


@pytest.mark.filterwarnings("ignore:A JAX array is being set as static")
def test_a_number_in_an_object_array_is_refused_in_a_static_field_as_elsewhere():
    for name in ("corner_width", "h"):
        with pytest.raises(ValueError) as err:
            jaxhump.Street.seed(**{name: np.array(0.01, dtype=object)})
        _assert_names(err, f"Street.seed {name}")


@pytest.mark.parametrize("make, message", [
    (lambda: jaxhump.Vehicle(m_b="heavy"),
     "Vehicle.m_b = 'heavy' is not a real number (accepted: a finite float > 0 kg)"),
    (lambda: jaxhump.Vehicle(c_f2u=None),
     "Vehicle.c_f2u = None is not a real number (accepted: a finite float >= 0 N*s/m)"),
    (lambda: jaxhump.Vehicle(J=2 + 1j),
     "Vehicle.J = (2+1j) is complex, not a real number (accepted: a finite float > 0 kg*m^2)"),
    (lambda: jaxhump.Vehicle(l_f=True),
     "Vehicle.l_f = True is a bool, not a real number (accepted: a finite float > 0 m)"),
    (lambda: jaxhump.Vehicle(m_b=np.array([1000.0, 1200.0])),
     "Vehicle.m_b = array of shape (2,) and dtype float64 is not a scalar (accepted: one "
     "number, a finite float > 0 kg); a batch of vehicles is stacked from single ones, "
     "see help(jaxhump.Vehicle)"),
    (lambda: jaxhump.Vehicle(n_f1=0.0),
     "Vehicle.n_f1 = 0 is outside the accepted range (0, inf)"),
    (lambda: jaxhump.Street.seed(t_on="2 s"),
     "Street.seed t_on = '2 s' is not a real number (accepted: a finite float in s)"),
    (lambda: jaxhump.Street.seed(n_humps=True),
     "Street.seed n_humps = True is a bool, not a real number (accepted: a finite whole number "
     ">= 1, or None for an endless zone)"),
    (lambda: jaxhump.Street.seed(n_humps=0),
     "Street.seed n_humps = 0 is outside the accepted range [1, inf), or None for an endless zone"),
    (lambda: jaxhump.Street.seed(corner_width=None),
     "Street.seed corner_width = None is not a real number (accepted: a finite float >= 0 m)"),
    (lambda: jaxhump.Street.seed_from_width_duty([1.0, 2.0], 0.5),
     "width = [1.0, 2.0] is not a scalar (accepted: one number, a finite float > 0 m)"),
    (lambda: jaxhump.presets.rumble_bars(width="wide"),
     "rumble_bars width = 'wide' is not a real number (accepted: a finite float > 0 m)"),
    (lambda: jaxhump.presets.rumble_bars(n_bars=2.5),
     "rumble_bars n_bars = 2.5 is not a whole number (accepted: a finite whole number >= 1)"),
    (lambda: jaxhump.presets.round_top_humps(spacing=3.0),
     "round_top_humps spacing = 3 m is outside the accepted range (3.7, inf) m (more than "
     "round_top_humps length)"),
])
def test_messages_read_as_documented(make, message):
    with no_compilation(), pytest.raises(ValueError) as err:
        make()
    assert str(err.value) == message


def test_simulate_refuses_a_string_speed_before_compiling():
    with no_compilation(), pytest.raises(ValueError, match="speed_kmh = '54' is not a real"):
        jaxhump.simulate(VEH, ROAD, "54", 1.0)


# ---------------------------------------------------------------- batches
def _stack(*trees):
    return jax.tree.map(lambda *xs: jnp.stack(xs), *trees)


def test_batches_are_stacked_from_checked_single_vehicles():
    cars = [jaxhump.Vehicle(), jaxhump.Vehicle(m_b=1000.0, k_f1=15000.0)]
    fleet = _stack(*cars)
    assert fleet.m_b.shape == (2,)
    f1 = jax.vmap(lambda v: v.static_deflections().f1)(fleet)
    np.testing.assert_array_equal(f1, [c.static_deflections().f1 for c in cars])
    # optimize's fleet is the same stack.
    same = jaxhump.design.seed_problem.stack_vehicles(cars)
    np.testing.assert_array_equal(same.k_f1, fleet.k_f1)
    # A field of a batch is changed with tree_at; dataclasses.replace would call the
    # constructor, which describes one vehicle.
    heavier = eqx.tree_at(lambda v: v.m_b, fleet, fleet.m_b + 100.0)
    np.testing.assert_array_equal(heavier.m_b, [1280.0, 1100.0])
    with pytest.raises(ValueError, match="Vehicle.m_b = array of shape .* is not a scalar"):
        dataclasses.replace(fleet, m_b=fleet.m_b + 100.0)


def test_traced_fields_pass_the_constructor():
    # Under vmap (as the sweep builds its roads), jit and grad the values cannot be
    # inspected: the constructor takes them as they are.
    widths = jax.vmap(lambda s1: ROAD.with_seed_layout(s1=s1).period_length)(jnp.array([0.4, 0.6]))
    np.testing.assert_allclose(widths, [0.9, 1.1], rtol=0, atol=1e-15)
    m_bf = jax.jit(lambda m: jaxhump.Vehicle(m_b=m).partial_masses[0])(1000.0)
    np.testing.assert_allclose(m_bf, 1000.0 * 1.377 / 2.5, rtol=1e-15)
    dm = jax.grad(lambda m: jaxhump.Vehicle(m_b=m).partial_masses[0])(1000.0)
    np.testing.assert_allclose(dm, 1.377 / 2.5, rtol=1e-15)
    batch = jax.vmap(lambda k: jaxhump.Vehicle(k_f2=k))(jnp.array([30000.0, 40000.0]))
    np.testing.assert_array_equal(batch.k_f2, [30000.0, 40000.0])


# ---------------------------------------------------------------- speeds
increasing_speeds = st.lists(st.floats(1.0, 200.0), min_size=2, max_size=12, unique=True).map(
    sorted)


@FAST
@given(speeds=increasing_speeds, data=st.data())
def test_check_speeds_names_the_first_bad_entry(speeds, data):
    np.testing.assert_array_equal(check_speeds("speeds_kmh", speeds), speeds)
    i = data.draw(st.integers(1, len(speeds) - 1), label="index")
    kind = data.draw(st.sampled_from(["nan", "inf", "negative", "zero", "duplicate",
                                      "decrease"]), label="defect")
    bad = list(speeds)
    bad[i] = {"nan": math.nan, "inf": math.inf, "negative": -speeds[i], "zero": 0.0,
              "duplicate": speeds[i - 1], "decrease": speeds[i - 1] / 2.0}[kind]
    with pytest.raises(ValueError) as err:
        check_speeds("speeds_kmh", np.asarray(bad))
    msg = str(err.value)
    assert msg.startswith(f"speeds_kmh = {bad[i]:g} km/h at index {i} "), msg
    if kind in ("duplicate", "decrease"):
        assert "sorted and unique" in msg


@pytest.mark.parametrize("speeds, words", [
    (50.0, "must be a 1-D array of finite speeds in (0, 500] km/h, strictly increasing; got the "
           "scalar 50"),
    ([[40.0, 50.0]], "got shape (1, 2)"),
    ([], "is empty"),
    (["40", "50"], "is not a real number"),
    ([True, False], "holds bools"),
    ([40.0, 50.0 + 1j], "holds complex numbers"),
    ([40.0, None], "is not a real number"),
])
def test_check_speeds_refuses_shapes_and_types(speeds, words):
    with pytest.raises(ValueError) as err:
        check_speeds("speeds_kmh", speeds)
    assert str(err.value).startswith("speeds_kmh ") and words in str(err.value)


@pytest.fixture(scope="module")
def design_problem():
    return optimize.DesignProblem(n_phases=1)


@pytest.mark.parametrize("speeds, words", [
    ([50.0, 40.0], "speeds_kmh = 40 km/h at index 1 does not increase"),
    ([40.0, 50.0, 50.0], "speeds_kmh = 50 km/h at index 2 does not increase"),
    ([40.0, -50.0], "speeds_kmh = -50 km/h at index 1 is outside"),
    (50.0, "got the scalar 50"),
])
def test_every_speed_scan_applies_the_same_rule(design_problem, speeds, words):
    calls = [
        lambda: jaxhump.scan_speeds(VEH, jaxhump.Street.seed(), speeds, t_end=1.0,
                                    t_transient=0.5, progress=False),
        lambda: jaxhump.comfort_vs_speed(VEH, jaxhump.Street.seed(), speeds, n_humps=3,
                                         progress=False),
        lambda: jaxhump.vibration_bands(speeds, np.zeros(np.shape(speeds)), 0.5),
        lambda: optimize.scan_metric(design_problem, [2.5, 0.3], speeds, progress=False),
    ]
    for call in calls:
        with no_compilation(), pytest.raises(ValueError, match=re.escape(words)):
            call()


# ---------------------------------------------------------------- integers
@FAST
@given(value=st.one_of(st.integers(0, 10**6), st.integers(0, 10**6).map(np.int64),
                       st.integers(0, 255).map(np.uint8)))
def test_check_int_accepts_python_and_numpy_integers(value):
    assert check_int("n", value, 0) == int(value)
    assert type(check_int("n", value, 0)) is int


@FAST
@given(value=st.one_of(st.booleans(), st.booleans().map(np.bool_), st.floats(),
                       st.integers(0, 9).map(float), st.text(max_size=3), st.none(),
                       st.complex_numbers(), hnp.arrays(np.int64, st.just(())),
                       st.lists(st.integers(), max_size=2)))
def test_check_int_refuses_everything_else(value):
    with pytest.raises(ValueError) as err:
        check_int("chunk_size", value, 0)
    msg = str(err.value)
    assert msg.startswith("chunk_size = ") and "an integer >= 0" in msg, msg
    assert f"(got a {type(value).__name__})" in msg


@pytest.mark.parametrize("value, lo, hi, words", [
    (-1, 0, None, "chunk_size = -1 is outside the accepted range: an integer >= 0"),
    (11, 1, 10, "chunk_size = 11 is outside the accepted range: an integer in [1, 10]"),
    (2.0, 1, None, "chunk_size = 2.0 is outside the accepted range: an integer >= 1 (got a "
                   "float)"),
])
def test_check_int_messages(value, lo, hi, words):
    with pytest.raises(ValueError) as err:
        check_int("chunk_size", value, lo, hi)
    assert str(err.value) == words


def test_check_real_type_and_range_messages():
    with pytest.raises(ValueError, match=r"^x = 'a' is not a real number \(accepted: a finite "
                                         r"float in \(0, 1\)\)$"):
        check_real("x", "a", lo=0.0, hi=1.0, lo_open=True, hi_open=True)
    with pytest.raises(ValueError, match=r"^x = 3 \(in an array of shape \(2,\)\) m is outside "
                                         r"the accepted range \[0, 2\] m$"):
        check_real("x", [1.0, 3.0], lo=0.0, hi=2.0, unit="m")
    check_real("x", [1.0, 2.0], lo=0.0, hi=2.0)  # arrays are fine unless scalar=True
    check_real("x", np.int32(3), lo=0.0, scalar=True)


# ---------------------------------------------------------------- empty comfort windows
def _metrics(x, dt, where):
    return {
        "rms": lambda: jaxhump.rms(x, where=where),
        "weighted_rms": lambda: jaxhump.weighted_rms(x, dt, "Wk", where=where),
        "vdv": lambda: jaxhump.vdv(x, dt, where=where),
        "mtvv": lambda: jaxhump.mtvv(x, dt, where=where),
        "crest_factor": lambda: jaxhump.crest_factor(x, dt, where=where),
    }


@pytest.mark.parametrize("name", ["rms", "weighted_rms", "vdv", "mtvv", "crest_factor"])
def test_an_empty_window_is_refused_when_concrete(name):
    x = np.sin(np.linspace(0.0, 20.0, 400))
    for where in (np.zeros(400, bool), np.zeros(400), jnp.zeros(400, bool)):
        with pytest.raises(ValueError, match=r"^where selects no sample \(all 400 entries"):
            _metrics(x, 1e-2, where)[name]()
    # One empty row of a batch is named by its index.
    rows = np.ones((2, 3, 400), bool)
    rows[1, 2] = False
    with pytest.raises(ValueError, match=r"where selects no sample at batch index \(1, 2\)"):
        _metrics(np.broadcast_to(x, rows.shape), 1e-2, rows)[name]()
    # A window of one sample is not empty.
    one = np.zeros(400, bool)
    one[200] = True
    assert np.isfinite(float(_metrics(x, 1e-2, one)[name]()))


def test_bad_window_weights_are_refused():
    with pytest.raises(ValueError, match=r"where = -1 \(in an array of shape \(3,\)\)"):
        jaxhump.rms(np.ones(3), where=np.array([1.0, -1.0, 1.0]))
    with pytest.raises(ValueError, match=r"where = nan"):
        jaxhump.rms(np.ones(3), where=np.array([1.0, np.nan, 1.0]))


def test_under_jit_an_empty_window_and_a_nan_signal_stay_nan():
    x = jnp.ones(100)
    assert np.isnan(float(jax.jit(lambda w: jaxhump.rms(x, where=w))(jnp.zeros(100))))
    assert np.isnan(float(jax.jit(jaxhump.rms)(x.at[3].set(jnp.nan))))
    assert np.isnan(float(jax.jit(lambda w: jaxhump.weighted_rms(x, 1e-2, where=w))(
        jnp.zeros(100))))


# ---------------------------------------------------------------- the command line's KEY=VALUE
def _args(vehicle=(), road=(), params=None):
    return argparse.Namespace(vehicle=list(vehicle), road=list(road), params=params)


def _parses_as_float(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


@FAST
@given(name=st.sampled_from(V_POSITIVE + V_NONNEGATIVE + R_POSITIVE + R_NONNEGATIVE + ["t_on"]),
       value=st.floats(min_value=0.0, exclude_min=True, max_value=1e9))
def test_cli_key_value_accepts_valid_numbers(name, value):
    where = "vehicle" if name in V_POSITIVE + V_NONNEGATIVE else "road"
    value = min(value, R_UPPER.get(name, value)) if where == "road" else value
    car, road = params_from_args(_args(**{where: [f"{name}={value!r}"]}))
    got = getattr(car, name) if where == "vehicle" else road.seed_layout()[name]
    if name == "s2":
        assert got == pytest.approx(value, rel=1e-15, abs=4e-16 * road.seed_layout()["s1"])
    else:
        assert float(got) == value


@FAST
@given(name=st.sampled_from(V_POSITIVE + V_NONNEGATIVE), text=st.text(max_size=8))
def test_cli_vehicle_key_value_refuses_by_name(name, text):
    if _parses_as_float(text):
        value = float(text)
        ok = math.isfinite(value) and (value > 0 if name in V_POSITIVE else value >= 0)
        if ok:
            assert float(getattr(params_from_args(_args([f"{name}={text}"]))[0], name)) == value
            return
    with no_compilation(), pytest.raises(ValueError) as err:
        params_from_args(_args([f"{name}={text}"]))
    msg = str(err.value)
    assert (msg.startswith(f"Vehicle.{name} = ")
            or msg.startswith(f"vehicle parameter {name} = ")), msg


@FAST
@given(text=st.one_of(st.text(max_size=6), st.integers(-3, 30).map(str),
                      st.floats(-3, 30).map(repr), st.sampled_from(["inf", "nan", "None"])))
def test_cli_road_n_humps_and_rear_wheel(text):
    value = float(text) if _parses_as_float(text) else None
    if value is not None and math.isfinite(value) and value >= 1 and value.is_integer():
        assert float(params_from_args(_args(road=[f"n_humps={text}"]))[1].n_periods) == value
    else:
        with pytest.raises(ValueError) as err:
            params_from_args(_args(road=[f"n_humps={text}"]))
        assert re.match(r"(road n_humps|road parameter n_humps) = ", str(err.value))
    if text in ("lag", "seed"):
        assert params_from_args(_args(road=[f"rear_wheel={text}"]))[1].rear_wheel == text
    else:
        with pytest.raises(ValueError, match=r"^road rear_wheel = .* is not one of"):
            params_from_args(_args(road=[f"rear_wheel={text}"]))


@pytest.mark.parametrize("toml, words", [
    ("[vehicle]\nm_b = true\n", "[vehicle] m_b = True is a boolean (accepted: a finite number)"),
    ("[vehicle]\nm_b = [1000.0, 1200.0]\n",
     "[vehicle] m_b = [1000.0, 1200.0] is a list (accepted: a finite number)"),
    ("[vehicle]\nm_b = 'heavy'\n", "[vehicle] m_b = 'heavy' is a string (accepted: a finite number)"),
    ("[vehicle]\nJ = nan\n", "[vehicle] J = nan is not finite (accepted: a finite number)"),
    ("[road]\nn_humps = 2.5\n", "road n_humps = 2.5 is not a whole number"),
    ("[road]\ncorner_width = true\n",
     "[road] corner_width = True is a boolean (accepted: a finite number)"),
    ("[road]\nrear_wheel = 1\n", "[road] rear_wheel = 1 is an integer (accepted: one of 'lag', 'seed')"),
])
def test_toml_parameters_are_refused_by_name(toml, words):
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "p.toml"
        path.write_text(toml)
        with no_compilation(), pytest.raises(ValueError) as err:
            params_from_args(_args(params=str(path)))
    assert words in str(err.value)


@pytest.mark.parametrize("extra, words", [
    (["--vehicle", "m_b=-1"], "Vehicle.m_b = -1 kg is outside the accepted range"),
    (["--vehicle", "m_b=heavy"], "vehicle parameter m_b = 'heavy' is not a number"),
    (["--road", "s1=nan"], "road s1 = nan m is outside"),
    (["--road", "corner_width=0.5"], "road corner_width = 0.5 m is outside"),
    (["--dt", "10"], "--dt = 10 s is outside the accepted range (0, 0.01] s"),
    (["--rtol", "5"], "--rtol = 5 is outside the accepted range (0, 0.1]"),
    (["--speed", "1e9"], "--speed = 1e+09 km/h is outside the accepted range (0, 500] km/h"),
])
def test_cli_reports_one_line_and_exit_2(capsys, extra, words):
    with tempfile.TemporaryDirectory() as tmp:
        with no_compilation():
            rc = cli_main(["simulate", "--speed", "54", "--t-end", "0.1", "--out", tmp, *extra])
        assert rc == 2 and not any(Path(tmp).iterdir())
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and words in err and "Traceback" not in err


@pytest.mark.parametrize("call, words", [
    (lambda: jaxhump.simulate(VEH, ROAD, 30.0, 1e7),
     "simulate would record 1e+10 samples"),
    (lambda: jaxhump.simulate(VEH, ROAD, 30.0, 1.0, dt_save=1e-12),
     "simulate would record 1e+12 samples"),
    (lambda: jaxhump.simulate(VEH, ROAD, 1e9, 1.0),
     "speed_kmh = 1e+09 km/h is outside the accepted range (0, 500] km/h"),
    (lambda: jaxhump.scan_speeds(VEH, ROAD, [30.0, 40.0], t_end=1e10),
     "scan_speeds would record 2.22e+11 samples"),
    (lambda: jaxhump.comfort_vs_speed(VEH, ROAD, [30.0], n_humps=3,
                                      dt_save=1e-12), "comfort_vs_speed would record"),
    (lambda: jaxhump.Street.equally_spaced(jaxhump.RoundTop(), 10**6, 20.0),
     "n_humps = 1000000 humps is outside the accepted range [1, 1000]"),
    (lambda: jaxhump.Street.seed(h=5.0), "Street.seed h = 5 m is outside the accepted range"),
    (lambda: jaxhump.simulate(VEH, ROAD, 30.0, 0.5, rtol=5.0),
     "rtol = 5 is outside the accepted range (0, 0.1]"),
    (lambda: jaxhump.simulate(VEH, ROAD, 30.0, 0.5, dt=10.0),
     "dt = 10 s is outside the accepted range (0, 0.01] s"),
    (lambda: jaxhump.scan_speeds(VEH, ROAD, [30.0], t_end=2.0, atol=1.0),
     "atol = 1 is outside the accepted range (0, 0.01]"),
])
def test_work_that_cannot_fit_is_refused_with_its_estimate_before_any_work(call, words):
    # Before any compilation, but for the passage's estimate: it needs the road's exit time.
    guard = contextlib.nullcontext() if "comfort" in words else no_compilation()
    with guard, pytest.raises(ValueError) as err:
        call()
    assert words in str(err.value) and "\n" not in str(err.value)
