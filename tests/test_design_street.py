"""The street design: requirements, objective gradients, constraints, verification, CLI.

Small settings throughout: one or two speeds per requirement, short records (settle 0.3 s,
short humps by their bounds), fixed RK4 steps of 2 ms in the objective.
"""

import json

import jax.numpy as jnp
import numpy as np
import pytest

import jaxhump
from jaxhump import design as optimize
from jaxhump.cli import main as cli_main


def _linear_car():
    # The small car without its switches (bilateral tyres, no travel stops): linear springs
    # and symmetric dampers, so its response is proportional to the hump height.
    return jaxhump.vehicles.preset("small_car", unilateral_tyres=False, travel_stops=False)


def _small(profile="sinusoidal", **kw):
    fleet = kw.pop("fleet", (optimize.Requirement("car", "comfort", "peak_g", 0.3, (25.0, 25.0),
                                                  n_speeds=1),
                             optimize.Requirement("car", "deterrent", "peak_g", 0.2,
                                                  (40.0, 40.0), n_speeds=1)))
    defaults = {
        "sinusoidal": dict(bounds={"ramp": (0.45, 1.2), "plateau": (0.0, 1.0)},
                           initial={"height": 0.06, "ramp": 0.8, "plateau": 0.4,
                                    "spacing": 40.0}),
        "flat-top": dict(bounds={"plateau": (0.0, 1.0), "height": (0.025, 0.06)},
                         initial={"height": 0.05, "gradient": 0.08, "plateau": 0.5,
                                  "spacing": 40.0}),
        "round-top": dict(bounds={"length": (0.9, 2.0)},
                          initial={"height": 0.06, "length": 1.5, "spacing": 40.0}),
    }[profile]
    defaults.update(kw)
    return optimize.StreetProblem(profile, 30.0, fleet=fleet, vehicles={"car": _linear_car()},
                                  settle=0.3, **defaults)


@pytest.fixture(scope="module")
def sinus():
    p = _small("sinusoidal")
    return p, optimize.StreetObjective(p)


def test_gradients_match_central_differences_for_every_variable(sinus):
    # height, ramp, plateau and spacing: the objective and every constraint.
    p, obj = sinus
    assert p.names == ("height", "ramp", "plateau", "spacing")
    x = p.vector(p.initial)
    g = obj.gradient(x)
    for i, step in enumerate((1e-6, 1e-5, 1e-5, 1e-4)):
        e = np.zeros(len(x))
        e[i] = step
        hi, lo = obj.evaluate(x + e), obj.evaluate(x - e)
        fd = (hi["objective"] - lo["objective"]) / (2 * step)
        assert fd == pytest.approx(g["grad"][i], rel=1e-4, abs=1e-7), p.names[i]
        fd_c = (hi["constraints"] - lo["constraints"]) / (2 * step)
        np.testing.assert_allclose(fd_c, g["jac"][:, i], rtol=1e-4, atol=1e-7,
                                   err_msg=p.names[i])
    # Each geometric variable moves the crossing, and spacing moves only the street's own
    # terms (speed between humps, humps per 100 m), not the single-hump crossings.
    assert np.all(np.abs(g["jac"][:2, :3]) > 1e-4)
    assert np.all(g["jac"][:2, 3] == 0.0) and g["jac"][2, 3] > 0.0


def test_flat_top_gradient_variable_matches_central_differences():
    p = _small("flat-top", design=("gradient",))
    obj = optimize.StreetObjective(p)
    x = p.vector(p.initial)
    g = obj.gradient(x)
    step = 1e-6
    hi, lo = obj.evaluate(x + step), obj.evaluate(x - step)
    assert (hi["objective"] - lo["objective"]) / (2 * step) == pytest.approx(g["grad"][0],
                                                                             rel=1e-4)
    np.testing.assert_allclose((hi["constraints"] - lo["constraints"]) / (2 * step),
                               g["jac"][:, 0], rtol=1e-4, atol=1e-7)


def test_between_hump_speed_is_the_drivers_kinematics(sinus):
    # v_mid^2 = v_x^2 + 2 gap a b / (a + b), by hand.
    p, _ = sinus
    x = p.vector(p.initial)
    gap = 40.0 - (2 * 0.8 + 0.4)
    v_x = 21.0 / 3.6
    hand = 3.6 * np.sqrt(v_x**2 + 2 * gap * 1.0 * 1.5 / 2.5)
    assert float(p.between_speed_kmh(x)) == pytest.approx(hand, rel=1e-12)


def test_search_finds_the_height_that_meets_the_comfort_threshold():
    # Known answer. The linear car's response is proportional to the hump height (up to the
    # exact trigonometry of the body's pitch, sin(theta): 1e-3 here), so the exact peak at
    # height h is h / h0 times the peak at h0: the height whose peak equals the comfort
    # threshold is h* = h0 thr / peak(h0). The objective rewards deterrence (it
    # grows with height faster than discomfort does, here), so the constrained optimum is
    # h*, where the comfort constraint binds.
    p = _small("round-top", design=("height",),
               fleet=(optimize.Requirement("car", "comfort", "peak_g", 0.3, (20.0, 20.0),
                                           n_speeds=1),
                      optimize.Requirement("car", "deterrent", "peak_g", 0.2, (40.0, 40.0),
                                           n_speeds=1)))
    h0 = 0.06
    ver0 = optimize.verify_street(p, [h0], speeds_kmh=[20.0], progress=False)
    peak0 = ver0.metrics["car"]["peak_g"][0]
    h_star = h0 * 0.3 / peak0
    assert 0.03 < h_star < 0.09
    res = optimize.street_search(p, steps=30, inner=5, learning_rate=0.2, progress=False)
    h_opt = float(res.best_x[0])
    # The soft maximum over the record sits a little above the peak (at most tau log 2n,
    # tau = 0.3 % of the threshold), so the search stops a little below h*.
    assert h_opt == pytest.approx(h_star, rel=0.03)
    assert h_opt <= h_star * (1 + 1e-3)
    assert res.path["constraints"][res.best_step].max() <= 1e-3
    ver = optimize.verify_street(p, res.best_x, speeds_kmh=[20.0], progress=False)
    assert ver.metrics["car"]["peak_g"][0] == pytest.approx(peak0 * h_opt / h0, rel=2e-3)
    assert ver.metrics["car"]["peak_g"][0] == pytest.approx(0.3, rel=0.03)


def test_infeasible_requirements_are_reported_not_met(tmp_path):
    # No hump in the bounds gives 0.01 g at 25 km/h and 0.9 g at 40 km/h for this car: the
    # search cannot meet both, and the report must say so for each.
    p = _small("round-top", design=("height",),
               fleet=(optimize.Requirement("car", "comfort", "peak_g", 0.01, (25.0, 25.0),
                                           n_speeds=1),
                      optimize.Requirement("car", "deterrent", "peak_g", 0.9, (40.0, 40.0),
                                           n_speeds=1)))
    rep = optimize.design_street(p, tmp_path / "out", steps=4, inner=2, step_kmh=15.0,
                                 progress=False)
    s = json.loads((tmp_path / "out" / "design.json").read_text())
    assert s == json.loads(json.dumps(rep.summary))
    met = {r["role"]: r["met"] for r in s["requirements"]}
    assert met == {"comfort": False, "deterrent": False}
    assert s["verdict"]["all_met"] is False
    assert "NOT met" in s["verdict"]["summary"] and "car comfort" in s["verdict"]["summary"]
    # The search's own view agrees: the best design still violates a constraint.
    assert np.max(rep.result.path["constraints"][rep.result.best_step][:2]) > 0.0
    for key in ("problem", "initial", "optimised", "requirements", "verdict", "search",
                "jaxhump_version"):
        assert key in s
    for name in ("metric_vs_speed.png", "profile.png", "search_history.png", "report.html"):
        assert (tmp_path / "out" / name).stat().st_size > 0


def test_a_non_finite_gradient_is_reported_not_returned(sinus):
    p, _ = sinus
    obj = optimize.StreetObjective(p)
    real = obj._grad

    def poisoned(x):  # a finite value whose Jacobian is not
        f, c, df, dc, t, ok, m = real(x)
        return f, c, df.at[0].set(jnp.nan), dc, t, ok, m

    obj._grad = poisoned
    with pytest.raises(jaxhump.SolverError, match="gradient became non-finite"):
        obj.gradient(p.vector(p.initial))


def test_bounds_hold_under_huge_steps(sinus):
    p, obj = sinus
    res = optimize.street_search(p, steps=3, inner=1, learning_rate=50.0, objective=obj,
                                 progress=False)
    lo, hi = p.box
    assert np.all(res.history["x"] >= lo) and np.all(res.history["x"] <= hi)


def test_iso_labels_read_as_thresholds():
    assert optimize.iso_threshold("a little uncomfortable", "comfort") == 0.63
    assert optimize.iso_threshold("uncomfortable", "deterrent") == 0.8
    with pytest.raises(ValueError, match="deterrent"):
        optimize.iso_threshold("not uncomfortable", "deterrent")


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(role="driver"), "fleet role = 'driver'"),
        (dict(metric="rms"), "fleet metric = 'rms'"),
        (dict(threshold=-0.1), r"fleet threshold \(small_car, comfort\)"),
        (dict(threshold="quite bad", metric="mtvv"), "ISO 2631-1 labels"),
        (dict(threshold="uncomfortable"), "set metric = 'mtvv'"),
        (dict(speeds_kmh=(30.0, 10.0)), "wrong way round"),
        (dict(speeds_kmh=(-5.0, 10.0)), "speeds_kmh .* LO"),
        (dict(maximise=True), "for role 'pass' only"),
    ],
)
def test_bad_requirements_are_refused(kwargs, match):
    with pytest.raises(ValueError, match=match):
        optimize.Requirement(**{"vehicle": "small_car", "role": "comfort", **kwargs})


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(profile="pyramid"), "street profile = 'pyramid'"),
        (dict(target_kmh=-30.0), "target_kmh"),
        (dict(bounds={"height": (0.1, 0.05)}), "bounds height"),
        (dict(bounds={"width": (1.0, 2.0)}), "not a variable of a round-top"),
        (dict(initial={"height": 0.2}), "initial height"),
        (dict(bounds={"spacing": (5.0, 100.0)}), "bounds spacing LO"),
        (dict(design=("height", "tilt")), "design"),
        (dict(fleet=(optimize.Requirement("bus", "pass"),)), "fleet vehicle = 'bus'"),
        (dict(between_kmh=10.0), "between_kmh"),
    ],
)
def test_bad_street_specifications_are_refused(kwargs, match):
    with pytest.raises(ValueError, match=match):
        optimize.StreetProblem(**kwargs)


def test_cli_street_errors_are_one_line(tmp_path, capsys):
    spec = tmp_path / "street.toml"
    spec.write_text('[street]\nprofile = "round-top"\n[street.bounds]\nheight = [0.1, 0.02]\n')
    cases = [
        (["--spec", str(spec)], "bounds height"),
        (["--profile", "round-top", "--vehicle-preset", "bus"], "bus"),
        (["--profile", "round-top", "--width-bounds", "1", "2"], "--width-bounds"),
        (["--spec", str(tmp_path / "missing.toml")], "missing.toml"),
    ]
    for extra, match in cases:
        rc = cli_main(["optimize", *extra, "--out", str(tmp_path / "o")])
        err = capsys.readouterr().err
        assert rc == 2, err
        assert match in err and err.count("\n") == 1 and "Traceback" not in err


def test_cli_spec_builds_the_problem(tmp_path):
    from jaxhump.design.cli import street_problem_from_args

    spec = tmp_path / "street.toml"
    spec.write_text(
        '[street]\nprofile = "flat-top"\ntarget_kmh = 20\ndesign = ["height", "spacing"]\n'
        '[street.initial]\nheight = 0.05\n'
        '[[fleet]]\nvehicle = "van"\nrole = "pass"\nmetric = "mtvv"\n'
        'threshold = "uncomfortable"\nspeeds_kmh = [10, 15]\n'
        '[search]\nsteps = 7\n')
    args = _parse(["optimize", "--spec", str(spec), "--inner", "3"])
    problem, search = street_problem_from_args(args)
    assert problem.profile == "flat-top" and problem.names == ("height", "spacing")
    assert problem.fleet[0].threshold_value == 1.6 and problem.initial["height"] == 0.05
    assert search == {"steps": 7, "inner": 3}
    args = _parse(["optimize", "--profile", "round-top", "--vehicle-preset", "small_car",
                   "--vehicle-preset", "van"])
    problem, _ = street_problem_from_args(args)
    assert [(r.vehicle, r.role) for r in problem.fleet] == [
        ("small_car", "comfort"), ("small_car", "deterrent"), ("van", "pass")]


def _parse(argv):
    from jaxhump.cli import build_parser

    return build_parser().parse_args(argv)


def test_seed_width_duty_search_follows_narrow_layouts():
    # `jaxhump optimize --v-min 20 --v-limit 30 --width-bounds 0.5 3.0 --duty-bounds 0.2 0.8`
    # used to stop with "corner_width = 0.03 m is outside the accepted range": the rounding
    # now follows the narrowest ramp the bounds allow (0.5 m x 0.2 / 4 = 0.025 m). The same
    # problem, with a short window and few speeds, searched from its narrowest corner.
    problem = optimize.DesignProblem(v_min=20.0, v_limit=30.0, width_bounds=(0.5, 3.0),
                                     duty_bounds=(0.2, 0.8), window=(0.3, 0.6), n_speeds=2,
                                     n_above=1, n_phases=1,
                                     initial={"width": 0.5, "duty": 0.2})
    assert problem.corner_width == pytest.approx(0.025)
    assert optimize.DesignProblem().corner_width == 0.03  # the seed's problem is unchanged
    res = optimize.search(problem, starts=1, steps=2, progress=False)
    assert res.history["accepted"].all()
    lo, hi = problem.box
    assert np.all(res.history["x"] >= lo) and np.all(res.history["x"] <= hi)
    args = _parse(["optimize", "--v-min", "20", "--v-limit", "30", "--width-bounds", "0.5",
                   "3.0", "--duty-bounds", "0.2", "0.8"])
    from jaxhump.design.cli import problem_from_args

    assert problem_from_args(args)[0].corner_width == pytest.approx(0.025)
