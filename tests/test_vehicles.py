"""The vehicle library and its linearised modes.

The modes are checked against an independent reference: M, C, K written by hand from the
half-vehicle's equations (not from jaxhump's code) and solved with SciPy.
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib.util
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg

import jaxhump
from jaxhump.model import vehicles

REALISTIC = ("small_car", "mid_size_car", "van")
ROOT = Path(__file__).resolve().parents[1]


# ---------------------------------------------------------------- the library
def test_seed_preset_is_table1_bit_for_bit():
    seed, default = vehicles.preset("seed"), jaxhump.Vehicle()
    for f in dataclasses.fields(jaxhump.Vehicle):
        a, b = getattr(seed, f.name), getattr(default, f.name)
        assert np.array_equal(np.asarray(a), np.asarray(b)), f.name
    assert not default.unilateral_tyres and not default.travel_stops
    assert not default.degressive_dampers


def test_unknown_preset_is_refused_with_the_names():
    with pytest.raises(ValueError, match="small_car, mid_size_car, van, suv, truck"):
        vehicles.preset("bus")
    with pytest.raises(ValueError, match="unknown Vehicle field"):
        vehicles.preset("van", m_body=1.0)
    assert vehicles.vehicle_preset_names() == tuple(vehicles.PRESETS)
    assert set(vehicles.PRESETS) >= {"seed", "small_car", "mid_size_car", "van", "suv"}


def test_preset_changes_fields():
    car = vehicles.preset("small_car", unilateral_tyres=False, m_b=1200.0)
    assert not car.unilateral_tyres and float(car.m_b) == 1200.0


def test_commonroad_conversion_by_hand():
    # parameters_vehicle1.py (Ford Escort), converted here with the factors written out.
    slug, ft, lbf_ft = 4.4482216152605 / 0.3048, 0.3048, 0.45359237 * 9.81 / 0.3048
    car = vehicles.preset("small_car")
    assert float(car.m_b) == pytest.approx(75 * slug, rel=1e-14)
    assert float(car.m_f) == pytest.approx(4.5 * slug, rel=1e-14)
    assert float(car.l_f) == pytest.approx(2.9 * ft, rel=1e-14)
    assert float(car.J) == pytest.approx(990 * 4.4482216152605 * 0.3048, rel=1e-14)
    assert float(car.k_f2) == pytest.approx(2 * 1500 * lbf_ft, rel=1e-14)  # two sides
    assert float(car.k_f1) == pytest.approx(2 * 13000 * lbf_ft, rel=1e-14)  # two tyres
    assert float(car.c_f2u) == float(car.c_f2d) == pytest.approx(2 * 100 * slug, rel=1e-14)
    # the numbers REALISM.md quotes
    assert float(car.m_b) == pytest.approx(1095, abs=0.6)
    assert float(car.k_f1) / 1e3 == pytest.approx(379.6, abs=0.05)


def test_suv_spring_preload_is_its_static_load():
    # Chrono's Jeep springs carry preloads of 4527 N (front) and 3629 N (rear) per side at
    # their design length: the static loads of the body with the preset's axle positions.
    suv = vehicles.preset("suv")
    m_bf, m_br = (float(m) for m in suv.partial_masses)
    assert m_bf * 9.81 / 2 == pytest.approx(4527.0, rel=5e-4)
    assert m_br * 9.81 / 2 == pytest.approx(3629.0, rel=5e-4)
    # rebound about twice compression, as the source's dampers are
    assert float(suv.c_f2u / suv.c_f2d) == pytest.approx(9704.555729 / 4528.053701)


def test_truck_spring_matches_the_source_at_ride_height():
    # The power law through the static point is tangent to F = k1 x + k2 x|x| there.
    truck = vehicles.preset("truck")
    ds = truck.static_deflections()
    cos = 0.498 / np.sqrt(0.010**2 + 0.038**2 + 0.498**2)

    def source(D):  # vertical force of the two front springs at vertical compression D
        x = cos * D
        return 2 * cos * (85490.0 * x + 495208.0 * x * abs(x))

    def preset_law(D):
        return float(truck.k_f2) * D ** float(truck.n_f2)

    D0, h = float(ds.f2), 1e-6
    assert preset_law(D0) == pytest.approx(source(D0), rel=1e-12)
    slope_src = (source(D0 + h) - source(D0 - h)) / (2 * h)
    slope_pre = (preset_law(D0 + h) - preset_law(D0 - h)) / (2 * h)
    assert slope_pre == pytest.approx(slope_src, rel=1e-7)


# ---------------------------------------------------------------- modes
def hand_matrices(v):
    """M, C, K of the linear half-vehicle, from its equations (q = x_b, theta, x_f, x_r)."""
    m_b, J, m_f, m_r = (float(getattr(v, n)) for n in ("m_b", "J", "m_f", "m_r"))
    a, b = float(v.l_f), float(v.l_r)

    def mat(kf2, kr2, kf1, kr1):
        return np.array([
            [kf2 + kr2, -kf2 * a + kr2 * b, -kf2, -kr2],
            [-kf2 * a + kr2 * b, kf2 * a * a + kr2 * b * b, kf2 * a, -kr2 * b],
            [-kf2, kf2 * a, kf2 + kf1, 0.0],
            [-kr2, -kr2 * b, 0.0, kr2 + kr1],
        ])

    def mean(name):
        return 0.5 * (float(getattr(v, name + "u")) + float(getattr(v, name + "d")))

    K = mat(float(v.k_f2), float(v.k_r2), float(v.k_f1), float(v.k_r1))
    C = mat(mean("c_f2"), mean("c_r2"), mean("c_f1"), mean("c_r1"))
    return np.diag([m_b, J, m_f, m_r]), C, K


@pytest.mark.parametrize("name", ["small_car", "mid_size_car"])
def test_modes_against_hand_built_matrices(name):
    veh = vehicles.preset(name)
    M, C, K = hand_matrices(veh)
    modal = vehicles.linear_modes(veh)
    np.testing.assert_allclose(modal.K, K, rtol=1e-10, atol=1e-6)
    np.testing.assert_allclose(modal.C, C, rtol=1e-10, atol=1e-6)
    # the damped eigenvalues of the first-order system
    Minv = np.linalg.inv(M)
    A = np.block([[np.zeros((4, 4)), np.eye(4)], [-Minv @ K, -Minv @ C]])
    lam = scipy.linalg.eigvals(A)
    ours = np.sort_complex(np.asarray(modal.eigenvalues))
    np.testing.assert_allclose(ours, np.sort_complex(lam), rtol=1e-9)
    # undamped frequencies and damping ratios, mode by mode
    f0 = np.sqrt(scipy.linalg.eigh(K, M, eigvals_only=True)) / (2 * np.pi)
    got = sorted(m.undamped_frequency_hz for m in modal.modes)
    np.testing.assert_allclose(got, f0, rtol=1e-10)
    upper = lam[lam.imag > 0]
    for mode in modal.modes:
        i = np.argmin(np.abs(upper - (-mode.damping_ratio + 1j * np.sqrt(
            1 - mode.damping_ratio**2)) * 2 * np.pi * mode.frequency_hz))
        assert abs(upper[i]) / (2 * np.pi) == pytest.approx(mode.frequency_hz, rel=1e-9)
        assert -upper[i].real / abs(upper[i]) == pytest.approx(mode.damping_ratio, rel=1e-9)


def test_mode_names_follow_the_shapes():
    modal = vehicles.linear_modes(vehicles.preset("small_car"))
    bounce, pitch = modal["bounce"], modal["pitch"]
    a, b = 0.884, 1.509
    assert not -b < bounce.node_m < a  # bounce: node outside the wheelbase
    assert -b < pitch.node_m < a  # pitch: node between the axles
    front, rear = modal["front_hop"].shape, modal["rear_hop"].shape
    assert abs(front[2]) > 10 * abs(front[3]) and abs(rear[3]) > 10 * abs(rear[2])


def test_seed_modes_are_the_documented_ones():
    modal = vehicles.linear_modes(jaxhump.Vehicle())
    assert modal["bounce"].frequency_hz == pytest.approx(0.633, abs=0.002)
    assert modal["bounce"].damping_ratio == pytest.approx(0.011, abs=0.001)
    assert modal["pitch"].frequency_hz == pytest.approx(1.05, abs=0.005)
    assert 4.8 < modal["front_hop"].damped_frequency_hz < 5.0
    assert 4.7 < modal["rear_hop"].damped_frequency_hz < 5.0


def test_asymmetric_damper_convention_is_the_mean():
    car = vehicles.preset("small_car")
    c = float(car.c_f2u)
    skew = dataclasses.replace(car, c_f2u=1.5 * c, c_f2d=0.5 * c)
    np.testing.assert_allclose(vehicles.linear_modes(skew).eigenvalues,
                               vehicles.linear_modes(car).eigenvalues, rtol=1e-12)


def test_overdamped_mode_is_reported_as_such():
    # A damper 20 times the small car's makes the wheel hop overdamped: two real eigenvalues
    # l1, l2 with l1 l2 = w^2 and l1 + l2 = -2 zeta w, zeta > 1.
    car = vehicles.preset("small_car")
    stiff = dataclasses.replace(car, c_f2u=20 * car.c_f2u, c_f2d=20 * car.c_f2d)
    hop = vehicles.linear_modes(stiff)["front_hop"]
    assert hop.damping_ratio > 1.0 and hop.damped_frequency_hz == 0.0


def test_static_deflections_in_mm_by_hand():
    car = vehicles.preset("van")
    L = float(car.l_f + car.l_r)
    m_bf = float(car.m_b) * float(car.l_r) / L
    ds = vehicles.static_deflections(car)
    assert ds.tyre_front == pytest.approx((m_bf + float(car.m_f)) * 9.81 / float(car.k_f1)
                                          * 1e3, rel=1e-12)
    assert ds.suspension_front == pytest.approx(m_bf * 9.81 / float(car.k_f2) * 1e3,
                                                rel=1e-12)
    assert ds.bump_travel_front == pytest.approx(75.0, rel=1e-9)
    assert np.isnan(vehicles.static_deflections(jaxhump.Vehicle()).bump_travel_front)


# ---------------------------------------------------------------- realistic ranges
def _in_ranges(name):
    rng = vehicles.REALISTIC_RANGES
    modal = vehicles.linear_modes(vehicles.preset(name))
    ds = vehicles.static_deflections(vehicles.preset(name))
    checks = {
        "tyre front": (ds.tyre_front, rng["tyre_deflection_mm"]),
        "tyre rear": (ds.tyre_rear, rng["tyre_deflection_mm"]),
        "front hop": (modal["front_hop"].frequency_hz, rng["wheel_hop_hz"]),
        "rear hop": (modal["rear_hop"].frequency_hz, rng["wheel_hop_hz"]),
        "bounce": (modal["bounce"].frequency_hz, rng["bounce_hz"]),
        "bounce zeta": (modal["bounce"].damping_ratio, rng["bounce_damping_ratio"]),
    }
    return {k: lo <= v <= hi for k, (v, (lo, hi)) in checks.items()}


@pytest.mark.parametrize("name", REALISTIC)
def test_realistic_presets_fall_in_the_ranges_of_real_cars(name):
    inside = _in_ranges(name)
    assert all(inside.values()), inside


def test_seed_vehicle_is_outside_every_range():
    inside = _in_ranges("seed")
    assert not any(inside.values()), inside


def test_heavily_damped_presets_are_reported_honestly():
    # The SUV's and truck's dampers (Chrono) are much stiffer at small velocities than the
    # cars': their linearised bounce damping is above the car range (not tuned into it).
    assert not _in_ranges("suv")["bounce zeta"]
    assert vehicles.linear_modes(vehicles.preset("truck"))["front_hop"].damping_ratio > 1


# ---------------------------------------------------------------- docs and CLI
def test_docs_table_is_current():
    spec = importlib.util.spec_from_file_location("vehicles_figures",
                                                  ROOT / "docs" / "vehicles_figures.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    text = (ROOT / "docs" / "vehicles.md").read_text()
    table = text[text.index(mod.START) + len(mod.START):text.index(mod.END)]
    assert table.strip() == mod.table_markdown().strip()


def test_cli_listing(capsys):
    from jaxhump.cli import vehicles as _cli_vehicles

    parser = argparse.ArgumentParser()
    _cli_vehicles.register(parser.add_subparsers())
    args = parser.parse_args(["vehicles", "seed", "van"])
    assert args.func(args) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert len(lines) == 2 and lines[0].startswith("seed") and lines[1].startswith("van")
    assert "1.68 Hz" in lines[1]
    bad = parser.parse_args(["vehicles", "bus"])
    with pytest.raises(ValueError, match="presets are seed"):
        bad.func(bad)
