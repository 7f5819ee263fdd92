"""The seed's road is a `Street`: bit for bit the road it was as a class of its own.

`tests/reference_seed_road.py` keeps that class; every quantity the solvers and the comfort
functions ask of a road is compared with `==` over the seed's layouts and options.
"""

import jax.numpy as jnp
import numpy as np
import pytest
from reference_seed_road import ReferenceHumpRoad

import jaxhump

LAYOUTS = [
    {},
    {"h": 0.03, "s1": 0.45, "s2": 0.55, "A": 0.001, "sigma": 7.0},
    {"s1": 0.4, "s2": 0.8, "n_humps": 5, "t_on": 0.3},
    {"s1": 0.05, "s2": 0.95, "rear_wheel": "seed", "n_humps": 3},
    {"corner_width": 0.02, "n_humps": 4, "t_on": 2.0},
    {"corner_width": 0.01, "s1": 0.6, "s2": 0.6, "sigma": 2.5},
    {"h": 0.0, "A": 0.0},
]


def _pair(kw):
    return jaxhump.Street.seed(**kw), ReferenceHumpRoad(**kw)


def _same(a, b):
    a, b = np.asarray(a), np.asarray(b)
    assert a.shape == b.shape and np.array_equal(a, b), np.max(np.abs(a - b))


@pytest.mark.parametrize("kw", LAYOUTS)
def test_the_seed_street_gives_the_reference_road_bit_for_bit(kw):
    new, old = _pair(kw)
    p = np.concatenate([np.linspace(-2.0, 8.0, 4001), [0.0, 0.1, 0.125, 0.5, 1.0, 4.8]])
    for a, b in zip(new.height(p), old.height(p)):
        _same(a, b)
    t = np.linspace(0.0, 3.0, 2001)
    for speed in (3.0, 13.2, 25.0):
        for a, b in zip(new.wheel_inputs(t, speed, 2.5), old.wheel_inputs(t, speed, 2.5)):
            _same(a, b)
        for a, b in zip(new.crossing_times(speed, 2.5)
                        if kw.get("n_humps") else (), old.crossing_times(speed, 2.5)
                        if kw.get("n_humps") else ()):
            _same(a, b)
        assert new.humps_bound(speed, 2.5, 0.0, 3.0) == old.humps_bound(speed, 2.5, 0.0, 3.0)
        _same(new.hump_period(speed), old.hump_period(speed))
        if old.has_kinks:
            m = old.humps_bound(speed, 2.5, 0.0, 3.0)
            _same(new.kink_times(speed, 2.5, 0.4, 3.0, m), old.kink_times(speed, 2.5, 0.4, 3.0, m))
    assert new.has_kinks == old.has_kinks and new.is_periodic == old.is_periodic
    assert new.steady_periods(2.5) == old.steady_periods(2.5)
    _same(new.phase_origin, old.phase_origin)


@pytest.mark.parametrize("kw", [{}, {"n_humps": 3, "s1": 0.45, "s2": 0.55},
                                {"corner_width": 0.02}])
def test_simulations_over_the_seed_street_and_the_reference_road_are_the_same(kw):
    new, old = _pair(kw)
    veh = jaxhump.Vehicle()
    for opts in ({}, {"dt": 1e-3}):
        a = jaxhump.simulate(veh, new, 45.0, 1.0, **opts)
        b = jaxhump.simulate(veh, old, 45.0, 1.0, **opts)
        _same(a.ys, b.ys)
        _same(a.body_acc, b.body_acc)


def test_a_passage_over_the_seed_street_is_the_reference_passage():
    new, old = _pair({"A": 0.0})
    a, b = new.for_passage(n_humps=4), old.for_passage(n_humps=4)
    _same(a.n_periods, b.n_humps)
    _same(a.t_on, b.t_on)
    for x, y in zip(a.crossing_times(8.0, 2.5), b.crossing_times(8.0, 2.5)):
        _same(x, y)
    z = new.for_passage(zone_length=3.2)
    assert float(z.n_periods) == old.zone_humps(zone_length=3.2)
    assert a.passage_attrs() == {"road_type": "Street", **b.passage_attrs()}


def test_a_batch_of_seed_streets_is_stacked_and_vmapped_as_the_reference_roads():
    import jax

    layouts = [(0.4, 0.6, 0.02), (0.5, 0.5, 0.03), (0.45, 0.75, 0.025)]
    new = jax.tree.map(lambda *x: jnp.stack(x),
                       *[jaxhump.Street.seed(s1=a, s2=b, h=h) for a, b, h in layouts])
    old = jax.tree.map(lambda *x: jnp.stack(x),
                       *[ReferenceHumpRoad(s1=a, s2=b, h=h) for a, b, h in layouts])
    p = jnp.linspace(-0.5, 4.0, 301)
    za = jax.vmap(lambda r: r.height(p)[0])(new)
    zb = jax.vmap(lambda r: r.height(p)[0])(old)
    _same(za, zb)


def test_the_former_name_builds_the_seed_street_and_old_fields_name_their_new_spelling():
    road = jaxhump.HumpRoad(s1=0.45, s2=0.55, n_humps=3)
    assert type(road) is jaxhump.Street and isinstance(road, jaxhump.HumpRoad)
    assert not isinstance(jaxhump.Street.periodic(jaxhump.RoundTop(), 10.0), jaxhump.HumpRoad)
    with pytest.raises(AttributeError, match=r"its s1 is street\.humps\[0\]\.s1"):
        _ = road.s1
    with pytest.raises(AttributeError, match=r"its width is street\.period_length"):
        _ = road.width
    assert road.seed_layout() == {"h": 0.02, "s1": 0.45, "s2": 0.55, "A": 0.0015,
                                  "sigma": 10.0, "t_on": 0.0, "n_humps": 3.0,
                                  "corner_width": 0.0, "rear_wheel": "lag"}
    assert jaxhump.Street.periodic(jaxhump.RoundTop(), 10.0).seed_layout() is None


def test_the_seed_street_refuses_bad_values_naming_the_spelling_used():
    with pytest.raises(ValueError, match=r"Street\.seed h = 5 m is outside the accepted range"):
        jaxhump.Street.seed(h=5.0)
    with pytest.raises(ValueError, match=r"HumpRoad\.s2 = -1 m is outside"):
        jaxhump.HumpRoad(s2=-1.0)
    with pytest.raises(TypeError, match="unknown parameter"):
        jaxhump.HumpRoad(width=1.0)


@pytest.mark.parametrize("road", [
    jaxhump.Street.seed(n_humps=3, rear_wheel="seed"),
    jaxhump.Street.equally_spaced(jaxhump.RoundTop(), 2, 12.0, first_at=2.0,
                                  enveloping=jaxhump.MovingAverage(0.2)),
    jaxhump.Street(humps=(jaxhump.FlatTop(),), positions=jnp.array([3.0]),
                   speed_profile=jaxhump.SpeedProfile([0.0, 5.0, 20.0], [30.0, 15.0, 30.0])),
])
def test_inputs_under_any_wheels_are_the_two_wheels_inputs_to_the_bit(road):
    t = np.linspace(0.0, 4.0, 801)
    z, zd = road.inputs_at(t, 8.0, (0.0, 1.3, 2.6), (0.7, -0.7, 0.0))
    assert z.shape == zd.shape == (801, 3)
    for pair in (road.wheel_inputs(t, 8.0, 2.6), road.wheel_inputs(t, 8.0, 1.3)):
        _same(z[:, 0], pair[0])
        _same(zd[:, 0], pair[1])
    _same(z[:, 2], road.wheel_inputs(t, 8.0, 2.6)[2])
    _same(zd[:, 1], road.wheel_inputs(t, 8.0, 1.3)[3])
    assert np.ptp(z[:, 1]) > 0.0  # the middle wheel crosses the humps too


def test_a_road_of_two_wheels_refuses_a_third_by_name():
    from test_solve import FlatRoad  # the least a road must implement: two wheels

    assert FlatRoad().inputs_at(0.5, 3.0, (0.0,))[0].shape == (1,)
    with pytest.raises(TypeError, match="3 wheels need its inputs_at"):
        FlatRoad().inputs_at(0.5, 3.0, (0.0, 1.0, 2.0))


def test_replacing_a_field_of_the_former_class_names_the_new_spelling():
    import dataclasses

    road = jaxhump.Street.seed()
    with pytest.raises(TypeError, match=r"street\.with_seed_layout\(s1=\.\.\.\)"):
        dataclasses.replace(road, s1=0.4)
    with pytest.raises(TypeError, match="n_periods"):
        dataclasses.replace(road, n_humps=3)
    assert float(dataclasses.replace(road, t_on=1.5).t_on) == 1.5
