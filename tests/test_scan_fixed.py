"""Speed scans in fixed steps laid on the corners (`SolverOptions(loop="scan")`).

Checked against the independent SciPy reference of `test_core_reference` (DOP853 at rtol
1e-11, restarted at every corner), against the adaptive scan, and for its grid, its
convergence in `dt` and its failure reports.
"""

import json
import os
import subprocess
import sys
import textwrap

import jax.numpy as jnp
import numpy as np
import pytest
from test_core_reference import SEED_ROAD, TABLE1, reference_solution

import jaxhump
from jaxhump.numerics.scan_fixed import phase_grid

SPEEDS = [47.6, 63.0]
PROTOCOL = dict(t_end=2.0, t_transient=0.8, x0="seed", progress=False, classify=False)


def fixed(dt, **kw):
    return jaxhump.SolverOptions(loop="scan", dt=dt, **kw)


def test_matches_the_independent_reference():
    veh = jaxhump.Vehicle(**TABLE1)
    road = jaxhump.Street.seed(**SEED_ROAD)
    ds = jaxhump.scan_speeds(veh, road, SPEEDS, options=fixed(5e-4), **PROTOCOL)
    assert ds.attrs["loop"] == "scan" and ds.attrs["solver"] == "RK4"
    for i, v in enumerate(SPEEDS):
        n = int(ds.n_valid[i])
        ts = float(ds.t_first[i]) + float(ds.hump_period[i]) * np.arange(n)
        ref = reference_solution(TABLE1, SEED_ROAD, v, "seed", rear_lead=False,
                                 ts=np.concatenate([[0.0], ts]))[1:]  # from t = 0
        got = ds.poincare.values[i, :n]
        assert np.ptp(ref[:, 0]) > 1e-3  # the body really moves
        assert np.max(np.abs(got[:, 0] - ref[:, 0])) < 1e-7  # m
        assert np.max(np.abs(got[:, 2] - ref[:, 2])) < 1e-7  # rad


@pytest.mark.parametrize("road_kw", [
    dict(t_on=0.37),                      # the zone starts after t = 0
    dict(t_on=-0.2, n_humps=20),          # started before t = 0, and it ends
    dict(rear_wheel="seed"),              # eq. 5 as printed: the rear wheel leads
])
def test_agrees_with_the_adaptive_scan(road_kw):
    veh, road = jaxhump.Vehicle(), jaxhump.Street.seed(**road_kw)
    ref = jaxhump.scan_speeds(veh, road, SPEEDS, rtol=1e-11, atol=1e-13, **PROTOCOL)
    got = jaxhump.scan_speeds(veh, road, SPEEDS, options=fixed(5e-4), **PROTOCOL)
    np.testing.assert_array_equal(got.n_valid, ref.n_valid)
    np.testing.assert_array_equal(got.t_first, ref.t_first)
    scale = np.sqrt(np.nanmean(ref.poincare.values**2, axis=(0, 1)))
    err = np.nanmax(np.abs(got.poincare.values - ref.poincare.values), axis=(0, 1)) / scale
    assert np.all(err < 1e-5), err
    # The RMS samples the same times as the adaptive path's.
    np.testing.assert_allclose(got.rms_body_acc, ref.rms_body_acc, rtol=1e-7)
    np.testing.assert_allclose(got.rms_state, ref.rms_state, rtol=1e-6)


def test_converges_as_the_steps_shrink():
    veh, road = jaxhump.Vehicle(), jaxhump.Street.seed()
    ref = jaxhump.scan_speeds(veh, road, SPEEDS, rtol=1e-12, atol=1e-14, **PROTOCOL)

    def error(dt):
        got = jaxhump.scan_speeds(veh, road, SPEEDS, options=fixed(dt), **PROTOCOL)
        return np.nanmax(np.abs(got.poincare.values[..., 0] - ref.poincare.values[..., 0]))

    coarse, fine = error(4e-3), error(2.5e-4)
    # No step spans a corner, but the dampers' switch (c_u != c_d) falls inside steps: where
    # in its step it falls changes with dt, so the error falls unevenly (measured: 9.3e-8 m
    # at 4 ms, 2.9e-9 at 0.5 ms, 1.6e-9 at 0.25 ms, 1.2e-10 at 0.125 ms).
    assert fine < 5e-9 and fine < coarse / 16.0, (coarse, fine)


def test_located_switches_restore_the_order():
    # With the suspension dampers' switches located inside the steps, RK4 at 1 ms comes
    # within 6e-10 m of the independent reference, against 2e-8 m without (measured).
    veh = jaxhump.Vehicle(**TABLE1)
    road = jaxhump.Street.seed(**SEED_ROAD)
    plain = jaxhump.scan_speeds(veh, road, SPEEDS, options=fixed(1e-3), **PROTOCOL)
    located = jaxhump.scan_speeds(veh, road, SPEEDS, options=fixed(1e-3, locate_switches=True),
                                  **PROTOCOL)
    errors = []
    for ds in (plain, located):
        e = 0.0
        for i, v in enumerate(SPEEDS):
            n = int(ds.n_valid[i])
            ts = float(ds.t_first[i]) + float(ds.hump_period[i]) * np.arange(n)
            ref = reference_solution(TABLE1, SEED_ROAD, v, "seed", rear_lead=False,
                                     ts=np.concatenate([[0.0], ts]))[1:]
            e = max(e, np.max(np.abs(ds.poincare.values[i, :n, 0] - ref[:, 0])))
        errors.append(e)
    assert errors[1] < 2e-9 and errors[1] < errors[0] / 10.0, errors
    # Every step taken again at a switch counts as one more step.
    assert np.all(located.num_steps.values > plain.num_steps.values)
    assert located.attrs["locate_switches"] == 1 and plain.attrs["locate_switches"] == 0


def test_located_switches_in_many_lanes_at_once():
    # Six speeds 1e-6 km/h apart switch in the same steps: more lanes than one gathered
    # batch holds, so those steps are taken again in two batches (four lanes, then two);
    # a speed alone is gathered with three unused lanes. Both split the same steps and are
    # as accurate (they differ in the last bits, the chunks' widths differing, which may
    # decide whether a switch just at a step's end falls inside it).
    kw = dict(PROTOCOL, options=fixed(1e-3, locate_switches=True))
    speeds = 52.0 + 1e-6 * np.arange(6)
    many = jaxhump.scan_speeds(jaxhump.Vehicle(), jaxhump.Street.seed(), speeds, **kw)
    alone = jaxhump.scan_speeds(jaxhump.Vehicle(), jaxhump.Street.seed(), speeds, chunk_size=1,
                                **kw)
    ref = jaxhump.scan_speeds(jaxhump.Vehicle(), jaxhump.Street.seed(), speeds, rtol=1e-12,
                              atol=1e-14, **PROTOCOL)
    np.testing.assert_array_equal(many.num_steps.values, alone.num_steps.values)
    for ds in (many, alone):
        assert np.nanmax(np.abs(ds.poincare.values[..., 0] - ref.poincare.values[..., 0])) < 2e-9
    np.testing.assert_allclose(many.poincare.values, alone.poincare.values, rtol=0, atol=5e-9)


def test_located_switches_refuse_what_they_cannot_do():
    with pytest.raises(TypeError, match="locate_switches must be True or False, got 1"):
        jaxhump.SolverOptions(loop="scan", dt=1e-3, locate_switches=1)
    with pytest.raises(ValueError, match="locate_switches = True needs fixed steps of the "
                                         "exact model .*loop = 'diffrax'"):
        jaxhump.SolverOptions(locate_switches=True)
    with pytest.raises(ValueError, match="smoothing = 0.001"):
        jaxhump.SolverOptions(loop="scan", dt=1e-3, smoothing=1e-3, locate_switches=True)
    with pytest.raises(ValueError, match="last stage is at the step's end.*Ralston"):
        import diffrax

        jaxhump.SolverOptions(loop="scan", dt=1e-3, solver=diffrax.Ralston(),
                              locate_switches=True)
    with pytest.raises(ValueError, match="locate_switches = True is used by scan_speeds"):
        jaxhump.solve(jaxhump.Vehicle(), jaxhump.Street.seed(), 15.0, jnp.zeros(8), 0.0, 0.1,
                      None, fixed(1e-3, locate_switches=True))


def test_grid_holds_every_corner_and_sample():
    veh, road = jaxhump.Vehicle(), jaxhump.Street.seed(s1=0.45, s2=0.75)
    wb = float(veh.wheelbase)
    T = float(road.hump_period(45.0 / 3.6))
    phases, is_sample = phase_grid(road, wb, T, 2e-3, 4)
    assert phases[0] == 0.0 and phases[-1] == 1.0 and np.all(np.diff(phases) > 0)
    assert np.max(np.diff(phases)) * T <= 2e-3 * (1 + 1e-12)
    s, a = float(road.period_length), 0.25 * float(road.humps[0].s1)
    corners = np.array([0.0, a, float(road.humps[0].s1) - a, float(road.humps[0].s1)]) / s
    for c in np.concatenate([corners, np.mod(corners + wb / s, 1.0), [0.25, 0.5, 0.75]]):
        assert np.min(np.abs(phases - c)) < 1e-12, c
    starts = phases[:-1][is_sample == 1.0]
    np.testing.assert_allclose(starts, [0.25, 0.5, 0.75], atol=1e-12)


def test_a_street_of_round_top_humps():
    veh = jaxhump.Vehicle()
    road = jaxhump.Street.periodic(jaxhump.RoundTop(h=0.05, length=3.7), 12.0, first_at=4.0)
    kw = dict(t_end=6.0, t_transient=2.0, progress=False, classify=False)
    ref = jaxhump.scan_speeds(veh, road, [25.0, 40.0], rtol=1e-10, atol=1e-12, **kw)
    got = jaxhump.scan_speeds(veh, road, [25.0, 40.0], options=fixed(1e-3), **kw)
    assert np.nanmax(np.abs(got.poincare.values[..., 0] - ref.poincare.values[..., 0])) < 1e-7
    np.testing.assert_allclose(got.rms_body_acc, ref.rms_body_acc, rtol=1e-6)


def test_a_diverging_integration_is_reported():
    # Tyres of 1e8 N/m: a wheel hop of some 1600 rad/s, and steps of 10 ms (the longest
    # accepted) far beyond RK4's stability limit for it (2.8 / 1600 s).
    veh = jaxhump.Vehicle(k_f1=1e8, k_r1=1e8)
    road = jaxhump.Street.periodic(jaxhump.RoundTop(), 60.0)
    kw = dict(t_end=25.0, samples_per_period=1, progress=False, classify=False)
    with pytest.raises(jaxhump.SolverError, match="non-finite or left any physical bound .fixed steps.*smaller dt"):
        jaxhump.scan_speeds(veh, road, [20.0, 30.0], options=fixed(0.01), **kw)
    with pytest.warns(UserWarning):
        ds = jaxhump.scan_speeds(veh, road, [20.0, 30.0], options=fixed(0.01),
                                 on_failure="nan", **kw)
    assert np.all(ds.failed.values == 1) and np.all(np.isnan(ds.poincare.values))


SHARDED = textwrap.dedent("""
    import json
    import numpy as np
    import jax, jaxhump
    import jaxhump.analysis.scan as scan_module

    kw = dict(t_end=1.2, t_transient=0.4, x0="seed", progress=False, classify=False,
              chunk_size=3, options=jaxhump.SolverOptions(loop="scan", dt=1e-3))
    speeds = [46.0, 52.0, 58.0, 64.0, 69.0]
    split = jaxhump.scan_speeds(jaxhump.Vehicle(), jaxhump.Street.seed(), speeds, **kw)
    scan_module.device_mesh = lambda: None
    one = jaxhump.scan_speeds(jaxhump.Vehicle(), jaxhump.Street.seed(), speeds, **kw)
    print(json.dumps({
        "devices": len(jax.local_devices()),
        "equal": all(np.array_equal(split[v].values, one[v].values, equal_nan=True)
                     for v in ("poincare", "rms_body_acc", "rms_state", "num_steps")),
    }))
""")


def test_speeds_split_over_two_host_devices_give_the_results_of_one():
    # The forced host devices must be set before JAX starts, hence a fresh interpreter.
    env = dict(os.environ, XLA_FLAGS="--xla_force_host_platform_device_count=2",
               JAX_PLATFORMS="cpu")
    proc = subprocess.run([sys.executable, "-c", SHARDED], env=env, capture_output=True,
                          text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    assert out == {"devices": 2, "equal": True}
