"""The street design's part of the one pipeline (`jaxhump.design.pipeline`): its run options,
verification, `design.json` entries and figures, and `design_street`, which runs it."""

from __future__ import annotations

from jaxhump import check_real

from .multistart import SearchResult
from .pipeline import Design, run_design
from .street import STREET_FILES, StreetProblem, describe_enveloping
from .street_verify import record_length, verification_speeds, verify_street

__all__ = ["STREET_FILES", "StreetDesign", "design_street"]

#: A street design's result: the pipeline's `Design` (its former name).
StreetDesign = Design

STREET_SUMMARY_DOC = """The street design's `design.json` (keys may be added, none removed or
renamed):

    ```
    {"problem": {"street": {"profile", "n_humps", "spacing_m", "params", ...},
                 "target_kmh": float,
                 "fleet": [{"vehicle", "role", "metric", "unit", "threshold",
                            "speeds_kmh": [lo, hi], ...}],
                 "between_humps": {...}},
     "initial":   {"layout": {name: value}, "units": {name: unit}},
     "optimised": {"layout": {...}, "units": {...}},
     "requirements": [{"vehicle", "role", "metric", "unit", "threshold", "threshold_label",
                       "speeds_kmh", "initial", "optimised", "at_kmh", "met", "met_initial",
                       "at_kmh_initial", "objective_initial", "objective_optimised",
                       "multiplier", ["pass_speed_kmh", "pass_speed_kmh_initial"]}],
     "street_constraints": [{"name": "between humps", "unit": "km/h", "limit", "initial",
                             "optimised", "met", "met_initial", "multiplier"}],
     "terms": {"names": [...], "initial": [...], "optimised": [...],
               "objective_initial", "objective_optimised"},
     "verdict": {"all_met": bool, "all_met_initial": bool, "summary": str},
     "search": {"steps", "wall_s", "converged", "best_step", "rho", "interrupted",
                "rejected_steps" (over every start), "method", "starts", "best_start",
                "screened", "per_variable", "feasible_starts",
                "best_constraints": {constraint: c}, "fronts": [{"between": [a, b],
                "points": [[c_a, c_b], ...]}]},
     "verification": {"speeds_kmh": [...], "wall_s", "model": str,
                      "metrics": {vehicle: {metric: {"initial": [...],
                                                      "optimised": [...]}}}},
     "jaxhump_version": str}
    ```

    In `requirements`, `initial` and `optimised` are the verified (exact model) worst
    values over the requirement's speeds (largest for comfort and pass, smallest for
    deterrent) at `at_kmh`; `objective_*` the objective's smoothed normalised constraint
    `c` (<= 0 is met) at the same designs.
"""


def _requirements(problem, before, after, c0, c1, lam) -> list:
    rows = []
    for j, req in enumerate(problem.fleet):
        b, a = before.requirements[j], after.requirements[j]
        row = {"vehicle": req.vehicle, "role": req.role, "metric": req.metric,
               "unit": req.unit, "threshold": req.threshold_value,
               "threshold_label": req.threshold if isinstance(req.threshold, str) else None,
               "speeds_kmh": [float(v) for v in req.speeds_kmh],
               "initial": b["value"], "optimised": a["value"], "at_kmh": a["at_kmh"],
               "at_kmh_initial": b["at_kmh"], "met": a["met"], "met_initial": b["met"],
               "objective_initial": float(c0[j]), "objective_optimised": float(c1[j]),
               "multiplier": float(lam[j])}
        if req.role == "pass":
            row["pass_speed_kmh"] = a["pass_speed_kmh"]
            row["pass_speed_kmh_initial"] = b["pass_speed_kmh"]
        rows.append(row)
    return rows


def _evidence(result: SearchResult, names: list[str]) -> tuple[dict, str]:
    """The search's evidence for `design.json` and a sentence for an unmet verdict."""
    ev = result.evidence
    best = dict(zip(names, ev["best_constraints"]))
    failed = [j for j, c in enumerate(ev["best_constraints"]) if c > result.tol]
    # A requirement met somewhere but not at the chosen design conflicts with the others:
    # its front against each of them says how far meeting it leaves that one.
    chosen = result.path["constraints"][result.best_step]
    unmet = [j for j in range(len(names)) if j not in failed and chosen[j] > result.tol]
    fronts = [{"between": [names[j], names[i]],
               "points": result.front(j, i).round(6).tolist()}
              for j in unmet for i in range(len(names)) if i != j]
    out = {"starts": ev["starts"], "best_start": int(result.best_start),
           "screened": ev["screened"], "per_variable": ev["per_variable"],
           "feasible_starts": ev["feasible_starts"], "best_constraints": best,
           "fronts": fronts}
    looked = (f"the search ran {ev['starts']} start(s) of {ev['steps']} steps"
              + (f", the initial design and the best of {ev['screened']} designs screened over "
                 f"the whole box (about {ev['per_variable']:.1f} per variable)"
                 if ev["screened"] else " from the initial design only")
              + f"; {ev['feasible_starts']} reached a design meeting every requirement in the "
                f"search's model")
    if failed:
        looked += ("; never met anywhere it looked: " + ", ".join(
            f"{names[j]} (least miss {100 * best[names[j]]:.1f} %)" for j in failed))
    if unmet:
        looked += ("; met elsewhere but not together with the others: "
                   + ", ".join(names[j] for j in unmet)
                   + " (its fronts against each other requirement are in design.json)")
    return out, looked


def _verdict(problem, rows, street_rows) -> str:
    unmet = [f"{r['vehicle']} {r['role']} ({r['metric']} {r['optimised']:.3g} "
             f"{'<' if r['role'] == 'deterrent' else '>'} {r['threshold']:.3g} {r['unit']} at "
             f"{r['at_kmh']:g} km/h)" for r in rows if not r["met"]]
    unmet += [f"{s['name']} ({s['optimised']:.1f} > {s['limit']:.1f} km/h)"
              for s in street_rows if not s["met"]]
    n = len(rows) + len(street_rows)
    if not unmet:
        return (f"all {n} requirements are met by the optimised design (exact model, dense "
                f"speed scan)")
    return (f"{n - len(unmet)} of {n} requirements are met; NOT met: " + "; ".join(unmet))


def check_run(problem: StreetProblem, *, step_kmh: float = 1.0) -> dict:
    """The verification's speeds for `step_kmh` (km/h), refused by name when too many."""
    speeds = verification_speeds(problem, step_kmh)
    if speeds.size > 2000:
        raise ValueError(f"step_kmh = {step_kmh:g} km/h gives {speeds.size} verification "
                         f"speeds; the accepted range is step_kmh >= "
                         f"{(speeds[-1] - speeds[0]) / 2000:.3g} km/h")
    return {"speeds": speeds}


def verify_pair(problem: StreetProblem, x0, x1, run: dict, progress: bool):
    """Both designs verified over one record length (the longer of the two crossings)."""
    speeds = run["speeds"]
    record = record_length(problem, [x0, x1], float(speeds.min()))
    before = verify_street(problem, x0, speeds_kmh=speeds, record_s=record,
                           progress=progress, desc="verify initial")
    after = verify_street(problem, x1, speeds_kmh=speeds, record_s=record,
                          progress=progress, desc="verify optimised")
    return before, after


def summarise(problem: StreetProblem, result: SearchResult, obj, before, after,
              run: dict) -> dict:
    """The street design's `design.json` entries (`STREET_SUMMARY_DOC`)."""
    speeds = run["speeds"]
    h = result.path  # the best start's history
    first = {key: value[0, 0] for key, value in result.history.items()}  # the initial design
    x0, x1 = result.initial_x, result.best_x
    c0, c1 = first["constraints"], h["constraints"][result.best_step]
    lam = h["multipliers"][-1]
    rows = _requirements(problem, before, after, c0, c1, lam)
    street_rows = [{"name": "between humps", "unit": "km/h", "limit": problem.between_kmh,
                    "initial": before.between_kmh, "optimised": after.between_kmh,
                    "met": after.between_met, "met_initial": before.between_met,
                    "multiplier": float(lam[-1])}]
    all_met = after.all_met
    evidence, looked = _evidence(result, obj.constraint_names)
    units = problem.units
    term_names = [f"{r.vehicle} {r.role}" for r in problem.fleet] + ["humps per 100 m"]
    return {
        "problem": problem.to_json(),
        "initial": {"layout": problem.layout(x0), "units": units},
        "optimised": {"layout": problem.layout(x1), "units": units},
        "requirements": rows,
        "street_constraints": street_rows,
        "terms": {"names": term_names,
                  "initial": [float(t) for t in first["terms"]],
                  "optimised": [float(t) for t in h["terms"][result.best_step]],
                  "objective_initial": float(first["objective"]),
                  "objective_optimised": float(h["objective"][result.best_step])},
        "verdict": {"all_met": bool(all_met), "all_met_initial": bool(before.all_met),
                    "summary": _verdict(problem, rows, street_rows)
                    + ("" if all_met else f" ({looked})")},
        "search": {"steps": int(h["objective"].shape[0] - 1), "wall_s": float(result.wall_s),
                   "converged": bool(result.converged), "best_step": int(result.best_step),
                   "rho": float(h["rho"][-1]), "interrupted": bool(result.interrupted),
                   "rejected_steps": int((~result.history["accepted"]).sum()),
                   **evidence,
                   "method": "augmented Lagrangian (PHR) around optax Adam, forward-mode "
                             "gradients through fixed-step RK4"
                             + (", from the starts of a Latin-hypercube screen of the box"
                                if result.screen is not None else "")},
        "verification": {
            "speeds_kmh": [float(v) for v in speeds],
            "model": f"exact (no smoothing), adaptive Dopri8 rtol 1e-8, "
                     f"{problem.verify_humps} hump(s) at the design spacing, enveloping "
                     f"{describe_enveloping(problem.enveloping)}",
            "metrics": {name: {m: {"initial": [float(v) for v in before.metrics[name][m]],
                                   "optimised": [float(v) for v in after.metrics[name][m]]}
                               for m in before.metrics[name]}
                        for name in problem.vehicle_names}},
    }


def draw(problem: StreetProblem, result: SearchResult, obj, before, after, run: dict,
         summary: dict, path) -> dict:
    """The street design's figures: each vehicle's metric against speed, the profile to
    scale and the search's history."""
    from .plots import plot_fleet_metric, plot_profile_to_scale
    from .street_plots import plot_street_history

    speeds = run["speeds"]
    curves = {}
    for req in problem.fleet:
        # One curve per vehicle, in the metric of its first requirement (a requirement in
        # another metric is in the report's table).
        if req.vehicle in curves:
            continue
        curves[req.vehicle] = {"speeds_kmh": speeds,
                               "initial": before.metrics[req.vehicle][req.metric],
                               "optimised": after.metrics[req.vehicle][req.metric],
                               "metric": req.metric, "unit": req.unit}
    figures = {"metric_vs_speed": path("metric_vs_speed.png"),
               "profile": path("profile.png"),
               "search_history": path("search_history.png")}
    plot_fleet_metric(curves, summary["requirements"], float(problem.target_kmh),
                      figures["metric_vs_speed"])
    x0, x1 = result.initial_x, result.best_x
    plot_profile_to_scale({"initial": problem.profile_samples(x0),
                           "optimised": problem.profile_samples(x1)}, figures["profile"])
    plot_street_history(result, obj.constraint_names).savefig(figures["search_history"],
                                                               dpi=110)
    return figures


def design_street(problem: StreetProblem, out_dir, *, steps: int = 40, inner: int = 8,
                  learning_rate: float = 0.1, starts: int = 8, screen: int = 48, seed: int = 0,
                  step_kmh: float = 1.0, progress: bool = True,
                  out_option: str = "out_dir") -> Design:
    """Search, verify, plot and report a street design into `out_dir` (`run_design`).

    Writes `design.json` (the pipeline's schema, with the street's entries of
    `STREET_SUMMARY_DOC`), `history.npz` (every search step of every start,
    `SearchResult.history`), `metric_vs_speed.png` (each vehicle's metric against speed,
    initial and optimised, thresholds and target marked), `profile.png` (both humps to
    scale), `search_history.png` and `report.html` (one self-contained page), all together
    once all exist (`jaxhump.OutputSet`).

    Args:
        problem: the street problem.
        out_dir: the output folder (created with its parents).
        steps, inner, learning_rate: the search (see `jaxhump.design.search`).
        starts, screen, seed: the global search: `screen` designs over the whole box are
            evaluated first and the `starts` local searches begin at the initial design
            and the best of them (`starts=1, screen=0` is a local search from the initial
            design alone).
        step_kmh: speed spacing of the verification scans, km/h.
        progress: show progress bars (on a terminal).
        out_option: how errors name the output folder (the command line's `--out`).

    Returns:
        `Design` (`StreetDesign`).

    Example:
        >>> import tempfile
        >>> from jaxhump import design
        >>> p = design.StreetProblem("round-top", 30.0, design=("spacing",))
        >>> rep = design.design_street(p, tempfile.mkdtemp(), steps=1, inner=1,
        ...                              step_kmh=10.0, progress=False)  # doctest: +SKIP
        >>> rep.summary["verdict"]["all_met"] in (True, False)           # doctest: +SKIP
        True
    """
    if not isinstance(problem, StreetProblem):
        raise TypeError(f"problem must be a jaxhump.design.StreetProblem, got "
                        f"{type(problem).__name__}")
    check_real("step_kmh", step_kmh, lo=0.0, lo_open=True, unit="km/h")
    return run_design(
        problem, out_dir,
        search_options={"steps": steps, "inner": inner, "learning_rate": learning_rate,
                        "starts": starts, "screen": screen, "seed": seed},
        run_options={"step_kmh": step_kmh}, progress=progress, out_option=out_option)
