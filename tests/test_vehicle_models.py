"""The vehicle-model interface: a second model (the quarter car) through every entry point.

`jaxhump.QuarterCar` is checked against an independent SciPy integration of its equations
and then run through `simulate`, `comfort_vs_speed`, `scan_speeds` (adaptive, fixed steps,
located switches), a sweep and a street design, the paths the half-vehicle takes.
"""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.integrate import solve_ivp

import jaxhump
from jaxhump import design

CAR = jaxhump.QuarterCar(c_su=2400.0, c_sd=1200.0)  # asymmetric: the damper switches
STREET = jaxhump.Street.equally_spaced(jaxhump.Sinusoidal(), 2, 25.0, first_at=5.0)


def _reference(car, street, speed_ms, ts):
    """The quarter car's equations in NumPy and SciPy's DOP853, the road from its profile."""
    height = jax.jit(lambda p: street.height(p))  # the road is jaxhump's, the model is not

    def rhs(t, y):
        z, dz = (float(a) for a in height(speed_ms * t))
        rate = y[1] - y[3]
        c = float(car.c_su) if rate >= 0.0 else float(car.c_sd)
        f_s = float(car.k_s) * (y[0] - y[2]) + c * rate
        f_t = float(car.k_t) * (y[2] - z) + float(car.c_t) * (y[3] - speed_ms * dz)
        return [y[1], -f_s / float(car.m_b), y[3], (f_s - f_t) / float(car.m_w)]

    sol = solve_ivp(rhs, (ts[0], ts[-1]), np.zeros(4), method="DOP853", t_eval=ts,
                    rtol=1e-11, atol=1e-13, max_step=1e-3)
    return sol.y.T


def test_the_quarter_car_matches_an_independent_integration():
    ts = np.linspace(0.0, 3.0, 301)
    res = jaxhump.simulate(CAR, STREET, 36.0, 3.0, ts=ts, rtol=1e-10, atol=1e-12)
    assert res.ys.shape == (301, 4) and bool(res.ok)
    ref = _reference(CAR, STREET, 10.0, ts)
    np.testing.assert_allclose(np.asarray(res.ys), ref, atol=2e-7 * np.abs(ref).max())
    # The body acceleration is the vector field's; a model without pitch reports none.
    assert float(jnp.max(jnp.abs(res.pitch_acc))) == 0.0
    assert float(jnp.max(jnp.abs(res.body_acc))) > 1.0


def test_its_defaults_are_the_mid_size_cars_front_corner():
    corner = jaxhump.QuarterCar.from_vehicle(jaxhump.vehicles.mid_size_car(), "front")
    for f in dataclasses.fields(jaxhump.QuarterCar):
        want = float(getattr(corner, f.name))
        assert float(getattr(jaxhump.QuarterCar(), f.name)) == pytest.approx(want, rel=5e-3,
                                                                               abs=1e-9), f.name
    with pytest.raises(ValueError, match=r"Vehicle.n_f1 = 1.25 is outside the accepted range \[1, 1\]"):
        jaxhump.QuarterCar.from_vehicle(jaxhump.Vehicle(), "front")
    with pytest.raises(ValueError, match=r"QuarterCar.m_b = -1 kg is outside"):
        jaxhump.QuarterCar(m_b=-1.0)


def test_comfort_against_speed_takes_any_model():
    ds = jaxhump.comfort_vs_speed(CAR, STREET, [20.0, 30.0], progress=False)
    assert ds.attrs["vehicle_model"] == "QuarterCar"
    np.testing.assert_array_equal(ds.rms_seat_acc.values, ds.rms_body_acc.values)
    assert np.all(ds.we_rms_pitch.values == 0.0) and np.all(ds.wk_rms.values > 0.0)
    with pytest.raises(ValueError, match=r"seat = 0.5 m is outside the accepted range \[0, 0\]"):
        jaxhump.comfort_vs_speed(CAR, STREET, [20.0], seat=0.5, progress=False)


def test_speed_scans_take_any_model_on_every_path():
    road = jaxhump.Street.seed(h=0.02, A=0.0)
    speeds = [30.0, 40.0]
    adaptive = jaxhump.scan_speeds(CAR, road, speeds, t_end=2.0, rtol=1e-10, atol=1e-12,
                                   progress=False)
    assert adaptive.poincare.shape[-1] == 4
    assert list(adaptive.state.values) == ["x_b", "xdot_b", "x_w", "xdot_w"]
    ref = adaptive.poincare.values
    errors = {}
    for located in (False, True):
        opts = jaxhump.SolverOptions(loop="scan", dt=5e-4, locate_switches=located)
        fixed = jaxhump.scan_speeds(CAR, road, speeds, t_end=2.0, options=opts, progress=False)
        errors[located] = float(np.nanmax(np.abs(fixed.poincare.values - ref)))
    scale = float(np.nanmax(np.abs(ref)))
    assert errors[False] < 1e-4 * scale
    # The damper's switch (the model's switch_velocities) located inside the steps restores
    # RK4's order: two orders of magnitude at 0.5 ms.
    assert errors[True] < 1e-7 * scale and errors[True] < errors[False] / 100.0


def test_a_sweep_takes_any_model():
    import tempfile

    grid = jaxhump.SweepGrid(speed=[30.0, 40.0], width=[1.0, 2.0], duty=0.5, height=0.02)
    settings = jaxhump.SweepSettings(t_end=0.6, t_transient=0.3, dt_save=2e-3, dt=1e-3,
                                     metrics=("rms_body_acc",))
    with tempfile.TemporaryDirectory() as tmp:
        summary = jaxhump.run_sweep(grid, f"{tmp}/q.zarr", settings=settings, workers=0,
                                    vehicle=CAR, progress=False)
        ds = summary.open()
        values = ds.rms_body_acc.values.squeeze()
        model = ds.attrs["vehicle_model"]
    assert model == "QuarterCar"
    assert values.shape == (2, 2) and np.all(np.isfinite(values)) and np.all(values > 0.0)
    assert len(np.unique(values)) == 4  # every speed and width a run of its own


def test_a_street_design_takes_any_model():
    fleet = (design.Requirement("q", "comfort", "peak_g", 0.5, (20.0, 20.0), n_speeds=1),
             design.Requirement("q", "deterrent", "peak_g", 0.3, (40.0, 40.0), n_speeds=1))
    p = design.StreetProblem("round-top", 30.0, fleet=fleet, vehicles={"q": CAR}, settle=0.3,
                             bounds={"length": (0.9, 2.0)},
                             initial={"height": 0.06, "length": 1.5, "spacing": 40.0})
    obj = design.StreetObjective(p)
    x = p.vector(p.initial)
    g = obj.gradient(x)
    for i, step in enumerate((1e-6, 1e-5)):  # height and length, through the crossings
        e = np.zeros(len(x))
        e[i] = step
        fd = (obj.evaluate(x + e)["objective"] - obj.evaluate(x - e)["objective"]) / (2 * step)
        assert g["grad"][i] == pytest.approx(fd, rel=1e-5, abs=1e-8)
    res = design.search(p, starts=2, screen=2, steps=2, inner=1, objective=obj,
                        progress=False)
    assert res.history["x"].shape == (3, 2, 3)


def test_the_seed_layout_design_takes_any_model(tmp_path):
    # The whole pipeline: search, exact verification, design.json and the report, on the
    # seed's periodic road with a quarter car for a fleet.
    p = design.DesignProblem(vehicles=(CAR,), n_speeds=2, n_above=1, n_phases=1,
                             window=(0.5, 1.0))
    obj = design.Objective(p)
    x = np.array([2.5, 0.3])
    g = obj.gradient(x)
    e = np.array([1e-6, 0.0])
    fd = (obj.evaluate(x + e)["objective"] - obj.evaluate(x - e)["objective"]) / 2e-6
    assert g["grad"][0] == pytest.approx(fd, rel=1e-4, abs=1e-8)
    rep = design.design(p, tmp_path / "d", starts=1, steps=1, map_size=(2, 2), step_kmh=20.0,
                        lyapunov=False, progress=False)
    assert rep.summary["kind"] == "seed_layout" and "fleet mean" in \
        rep.summary["requirements"][0]["vehicle"]
    assert (tmp_path / "d" / "report.html").stat().st_size > 0
    with pytest.raises(TypeError, match="all be of one model"):
        design.DesignProblem(vehicles=(CAR, jaxhump.Vehicle()))


class _NoField(jaxhump.AbstractVehicleModel):
    m: float = 1.0

    @property
    def state_names(self):
        return ("x_b", "xdot_b")

    @property
    def wheelbase(self):
        return 0.0


def test_a_model_must_give_its_vector_field_and_a_non_model_is_refused():
    with pytest.raises(TypeError):
        _NoField()
    with pytest.raises(TypeError, match="vehicle must be a vehicle model"):
        jaxhump.simulate(object(), STREET, 20.0, 0.1)


def test_a_seat_off_the_centre_of_a_body_that_does_not_pitch_is_refused_everywhere():
    res = jaxhump.simulate(CAR, STREET, 20.0, 0.2)
    np.testing.assert_array_equal(np.asarray(jaxhump.seat_acceleration(res, 0.0)),
                                  np.asarray(res.body_acc))
    with pytest.raises(ValueError, match=r"x_seat = 1 m is outside the accepted range \[0, 0\]"):
        jaxhump.seat_acceleration(res, 1.0)
    fleet = (design.Requirement("q", "comfort", "peak_g", 0.5, (20.0, 20.0), n_speeds=1),)
    with pytest.raises(ValueError, match=r"x_seat = 1 m is outside the accepted range \[0, 0\] "
                                         r"m of fleet vehicle 'q'"):
        design.StreetProblem("round-top", 30.0, fleet=fleet, vehicles={"q": CAR}, x_seat=1.0)
    grid = jaxhump.SweepGrid(speed=[30.0], width=[1.0], duty=0.5, height=0.02)
    with pytest.raises(ValueError, match=r"seat = 1 m is outside the accepted range \[0, 0\]"):
        jaxhump.run_sweep(grid, "never-written.zarr", settings=jaxhump.SweepSettings(seat=1.0),
                          vehicle=CAR, workers=0, progress=False)


def test_scan_params_names_a_model_it_cannot_rebuild():
    import xarray as xr

    with pytest.raises(ValueError, match="this scan was of a Tricycle"):
        jaxhump.scan_params(xr.Dataset(attrs={"vehicle_model": "Tricycle"}))


class _Runaway(_NoField):
    """A body whose heave grows tenfold in a quarter of a second: a diverged run (the
    two-state model above, given a vector field)."""

    rate: float = 9.2

    def vector_field(self, t, y, args):
        return self.rate * y


def test_a_run_that_leaves_any_physical_bound_is_reported_failed_not_returned():
    # From 0.1 m the state grows past 1 km (1e5 m) and stays finite: as a run with a fixed
    # step too long for its model does.
    for opts in ({}, {"dt": 1e-3}):  # adaptive steps and fixed ones
        with pytest.raises(jaxhump.SolverError, match="left its physical bound"):
            jaxhump.simulate(_Runaway(), jaxhump.Street.seed(), 36.0, 1.5, x0=[0.1, 0.0],
                             **opts)
    # Below the bound the same model runs and is returned.
    res = jaxhump.simulate(_Runaway(), jaxhump.Street.seed(), 36.0, 0.3, x0=[0.1, 0.0])
    assert bool(res.ok) and float(res.ys[-1, 0]) == pytest.approx(0.1 * np.exp(9.2 * 0.3),
                                                                  rel=1e-6)


def test_every_model_bounds_every_state():
    for model in (jaxhump.Vehicle(), jaxhump.QuarterCar(), _Runaway()):
        bounds = model.state_bounds
        assert len(bounds) == model.n_states and all(b > 0 for b in bounds)
    # Displacements and the pitch angle have tighter bounds than the rates.
    assert dict(zip(jaxhump.STATE_NAMES, jaxhump.Vehicle().state_bounds)) == {
        "x_b": 10.0, "xdot_b": 1000.0, "theta": 1.5, "thetadot": 1000.0,
        "x_f": 10.0, "xdot_f": 1000.0, "x_r": 10.0, "xdot_r": 1000.0}
