"""`simulate`'s compiled program: free of host callbacks (so the persistent cache keeps
it), and one compilation for runs at other speeds and durations, with unchanged answers."""

import equinox._errors as eqx_errors
import jax.numpy as jnp
import numpy as np
import pytest
from _compiles import Compiles

import jaxhump
import jaxhump.numerics.simulate as simulate_module
from jaxhump.numerics.solve import humps_bound, save_time_checks_left_out

VEH, ROAD = jaxhump.Vehicle(), jaxhump.Street.seed()


def test_the_program_holds_no_host_callback():
    user_setting = eqx_errors.EQX_ON_ERROR
    opts = jaxhump.SolverOptions().resolved(span=1.0, max_humps=8)
    ts = jnp.linspace(0.0, 1.0, 64)
    args = (VEH, ROAD, jnp.asarray(10.0), VEH.rest_state(), jnp.asarray(0.0), ts[-1], ts, opts)
    with save_time_checks_left_out():
        text = simulate_module._simulate_core.lower(*args).as_text()
    assert "stablehlo.while" in text and "callback" not in text
    assert eqx_errors.EQX_ON_ERROR == user_setting


def test_runs_at_other_speeds_and_durations_share_one_compilation():
    first = jaxhump.simulate(VEH, ROAD, 31.0, 1.9)
    with Compiles() as compiles:
        others = [jaxhump.simulate(VEH, ROAD, v, t) for v, t in ((37.0, 1.9), (44.0, 1.95))]
    assert [n for n in compiles.names if n == "solve"] == []
    # The padded save times are cut off: the samples asked for, ending at t_end.
    assert [r.ts.shape[0] for r in (first, *others)] == [1901, 1901, 1951]
    assert float(others[1].ts[-1]) == pytest.approx(1.95, abs=1e-12)
    # The same answer as an unpadded solve of the same save times with the same options.
    ts = jnp.linspace(0.0, 1.95, 1951)
    speed = jnp.asarray(44.0 * jaxhump.KMH_TO_MS)
    opts = jaxhump.SolverOptions().resolved(
        span=1.95, max_humps=humps_bound(ROAD, VEH, speed, 0.0, 1.95))
    ref = simulate_module._simulate_core(VEH, ROAD, speed, VEH.rest_state(), jnp.asarray(0.0),
                                         ts[-1], ts, opts)
    np.testing.assert_array_equal(np.asarray(others[1].ys), np.asarray(ref.ys))
