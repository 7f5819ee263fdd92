"""The design objective, its gradient, the searches and `jaxhump optimize`.

Small settings throughout: short windows, few speeds and phases; each compiled function
is built once per module.
"""

import dataclasses
import json

import numpy as np
import pytest

import jaxhump
from jaxhump import design as optimize
from jaxhump.cli import main as cli_main


@pytest.fixture(scope="module")
def small():
    problem = optimize.DesignProblem(
        v_min=35.0, v_limit=50.0, width_bounds=(2.0, 3.5), duty_bounds=(0.15, 0.45),
        initial={"width": 2.6, "duty": 0.3}, n_speeds=2, n_above=1, n_phases=2,
        window=(0.3, 0.8), above_weight=0.5,
    )
    return problem, optimize.Objective(problem)


def test_gradient_matches_central_differences(small):
    # The fixed-step smoothed objective is a smooth function of the layout, so its
    # reverse-mode gradient must equal the central difference of the same objective.
    _, obj = small
    x = np.array([2.6, 0.3])
    g = obj.gradient(x)
    h = 1e-5
    for i in range(2):
        e = np.zeros(2)
        e[i] = h
        fd = (obj.evaluate(x + e)["objective"] - obj.evaluate(x - e)["objective"]) / (2 * h)
        assert fd == pytest.approx(g["grad"][i], rel=1e-3)
    assert np.isfinite(g["noise_ratio"])
    assert g["grad_spread"].shape == (3, 2)


def test_a_non_finite_gradient_is_reported_not_returned(small):
    problem, _ = small
    obj = optimize.Objective(problem)
    real = obj._value_and_grad_x_jit

    def poisoned(x):  # a finite value whose gradient is not
        J, dJ_dx, aux = real(x)
        return J, dJ_dx * np.nan, aux

    obj._value_and_grad_x_jit = poisoned
    with pytest.raises(jaxhump.SolverError, match="gradient became non-finite"):
        obj.gradient(np.array([2.6, 0.3]))


def test_reverse_mode_gradient_equals_forward_mode(small):
    # At this design, nested vmaps (vehicle, speed, phase) around the checkpointed adjoint
    # gave one sample's gradient about 4 % off; the objective now uses one flat vmap.
    problem, obj = small
    rev = optimize.Objective(dataclasses.replace(problem, gradient="reverse"))
    x = np.array([2.9, 0.2])
    np.testing.assert_allclose(rev.gradient(x)["grad"], obj.gradient(x)["grad"], rtol=1e-9)


def test_objective_parts_add_up(small):
    problem, obj = small
    out = obj.evaluate([2.6, 0.3])
    r = out["legal_metric"]
    tau = problem.softmax_scale
    comfort = tau * np.log(np.mean(np.exp(r / tau)))
    assert out["comfort"] == pytest.approx(comfort, rel=1e-12)
    assert out["objective"] == pytest.approx(comfort - 0.5 * np.mean(out["above_metric"]))
    # The soft maximum lies between the mean and the maximum.
    assert np.mean(r) <= out["comfort"] <= np.max(r)


def test_bounds_hold_with_huge_steps(small):
    problem, obj = small
    res = optimize.search(problem, starts=3, steps=4, learning_rate=5.0, objective=obj,
                          progress=False)
    lo, hi = problem.box
    x = res.history["x"]
    assert x.shape == (5, 3, 2)
    assert np.all(x >= lo) and np.all(x <= hi)
    assert np.all(np.isfinite(res.best_x))
    assert np.all(res.best_x >= lo) and np.all(res.best_x <= hi)
    # The best is the smallest objective of every evaluated design.
    assert res.best_objective == pytest.approx(np.min(res.history["objective"]))


def _linear_vehicle():
    # Exponents 1 and equal tension/compression damping: a linear suspension whose
    # wheel-hop frequency follows from the axle's two springs and its unsprung mass.
    return jaxhump.Vehicle(
        n_f1=1.0, n_r1=1.0, n_f2=1.0, n_r2=1.0, c_f2u=400.0, c_f2d=400.0,
        c_r2u=400.0, c_r2d=400.0, m_r=50.0, k_r1=14000.0, k_r2=36952.0, l_f=1.25, l_r=1.25,
        J=740.0,
    )


def test_search_finds_the_wheel_hop_resonance_of_a_linear_vehicle():
    # With the speeder term alone (one speed v_a just above the limit, large weight) the
    # optimum puts the wheel-hop resonance at v_a: passing frequency v_a / s = f_hop, so
    # s* = v_a / f_hop. Hand value: f_hop = sqrt((k1 + k2) / m_w) / (2 pi) for the wheel on
    # its tire and suspension springs with the body held (the body is 25 times heavier).
    veh = _linear_vehicle()
    f_hop = np.sqrt((14000.0 + 36952.0) / 50.0) / (2 * np.pi)  # 5.08 Hz
    v_a = 60.0
    s_hand = v_a / 3.6 / f_hop
    problem = optimize.DesignProblem(
        v_min=30.0, v_limit=50.0, width_bounds=(0.75 * s_hand, 1.4 * s_hand),
        duty_bounds=(0.2, 0.3), initial={"width": 0.8 * s_hand, "duty": 0.25},
        vehicles=(veh,), n_speeds=2, n_above=1, above_span=v_a - 50.0, n_phases=2,
        window=(0.6, 1.4), above_weight=20.0,
    )
    res = optimize.search(problem, starts=2, steps=20, learning_rate=0.3, progress=False)
    s_opt = res.best_x[0]
    # Independent reference: the exact model (adaptive Dopri8, sharp corners) at v_a on a
    # grid of widths at the optimised duty; its argmax, refined by a parabola.
    widths = np.linspace(0.85 * s_hand, 1.2 * s_hand, 11)
    m = np.array([optimize.scan_metric(problem, [w, res.best_x[1]], [v_a], progress=False)[0]
                  for w in widths])
    k = int(np.argmax(m))
    assert 0 < k < len(widths) - 1, "the exact model's peak must lie inside the grid"
    a, b, _ = np.polyfit(widths[k - 1:k + 2], m[k - 1:k + 2], 2)
    s_exact = -b / (2 * a)
    assert s_opt == pytest.approx(s_exact, rel=0.02)
    # Damping, the body's motion and the finite window shift the peak from the undamped
    # wheel-hop frequency only a little.
    assert s_opt == pytest.approx(s_hand, rel=0.08)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"v_min": 50.0, "v_limit": 30.0}, "v_limit"),
        ({"v_min": 40.0, "v_limit": 40.0}, "empty"),
        ({"width_bounds": (3.0, 2.0)}, "wrong way round"),
        ({"duty_bounds": (0.2, 1.2)}, "duty_bounds HI"),
        ({"duty_bounds": (-0.1, 0.4)}, "duty_bounds LO"),
        ({"v_min": -5.0}, "v_min"),
        ({"initial": {"width": 9.0, "duty": 0.3}}, "initial width"),
        ({"window": (1.0, 0.5)}, "window"),
        ({"metric": "vdv"}, "metric"),
        ({"n_speeds": 0}, "n_speeds"),
    ],
)
def test_bad_specifications_are_refused(kwargs, match):
    with pytest.raises(ValueError, match=match):
        optimize.DesignProblem(**kwargs)


def test_cli_refuses_bad_bounds(capsys):
    rc = cli_main(["optimize", "--duty-bounds", "0.5", "0.2", "--out", "/nonexistent"])
    assert rc == 2
    assert "--duty-bounds" in capsys.readouterr().err  # named as the option


def test_cli_end_to_end(tmp_path):
    cfg = tmp_path / "design.toml"
    cfg.write_text("[design]\nwindow = [0.3, 0.6]\nn_above = 1\nstep_kmh = 15.0\n")
    out = tmp_path / "out"
    rc = cli_main([
        "optimize", "--config", str(cfg), "--v-min", "35", "--v-limit", "50",
        "--width-bounds", "2.0", "3.5", "--duty-bounds", "0.15", "0.45", "--n-speeds", "2",
        "--n-phases", "1", "--starts", "2", "--steps", "2", "--no-lyapunov", "--out", str(out),
    ])
    assert rc == 0
    data = json.loads((out / "design.json").read_text())
    for name in ("initial", "optimised"):
        lay = data[name]["layout"]
        assert 2.0 <= lay["width_m"] <= 3.5 and 0.15 <= lay["duty"] <= 0.45
        assert {"objective", "comfort_legal", "discomfort_above_limit"} <= set(data[name])
        assert "legal_range_free" in data[name]["verification"]
    assert isinstance(data["legal_range_free_after"], bool)
    assert (out / "metric_vs_speed.png").stat().st_size > 0
    assert (out / "search_path.png").stat().st_size > 0
    hist = np.load(out / "history.npz")
    assert hist["x"].shape == (3, 2, 2)
