"""Verification of a street design with the exact model, for every vehicle of the fleet.

The search differentiates a fixed-step, smoothed surrogate at a few speeds. The verdict
comes from another computation: the exact model (no smoothing), adaptive Dopri8 (rtol
1e-8, atol 1e-10) with the profile's kinks given to the step controller where the input has
any, the street's tyre enveloping on, over `verify_humps` humps at the design's spacing (two
by default, so that the first hump's ring at the second is in the record), on a dense grid
of speeds covering every requirement's speeds, with the exact peak, VDV and MTVV of each
crossing (the largest over the crossings counts). The scan is `jaxhump.map_chunked`: one
compiled, vmapped solve per chunk of speeds, with a progress bar and Ctrl-C handling.
"""

from __future__ import annotations

import dataclasses

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

import jaxhump
from jaxhump.numerics.solve import without_save_time_checks

from .seed_problem import fleet_power_forms
from .street import G, StreetProblem

__all__ = ["StreetVerification", "record_length", "verify_street", "verification_speeds"]


@dataclasses.dataclass
class StreetVerification:
    """The exact scans of one design, per vehicle, and what they say of each requirement.

    Attributes:
        speeds_kmh: the scanned speeds, km/h, shape (n,).
        metrics: `{vehicle: {"peak_g": (n,), "vdv": (n,), "mtvv": (n,)}}`, the largest over
            the crossings at each speed.
        requirements: one dict per requirement: `value` (the worst metric over its speeds:
            the largest for comfort and pass, the smallest for deterrent), `at_kmh` (where),
            `met`, and for pass `pass_speed_kmh` (the highest scanned speed up to which
            every speed is within the threshold). A requirement none of whose speeds was
            scanned has `value` NaN and is not met.
        between_kmh: the speed between humps of the driver model, km/h.
        between_met: `between_kmh <= problem.between_kmh`.
    """

    speeds_kmh: np.ndarray
    metrics: dict
    requirements: list
    between_kmh: float
    between_met: bool

    @property
    def all_met(self) -> bool:
        return bool(all(r["met"] for r in self.requirements) and self.between_met)


def verification_speeds(problem: StreetProblem, step_kmh: float = 1.0) -> np.ndarray:
    """The dense grid: from the lowest requirement speed to the highest, every `step_kmh`,
    ends and every requirement's own ends included (km/h, increasing)."""
    jaxhump.check_real("step_kmh", step_kmh, lo=0.0, lo_open=True, unit="km/h")
    ends = []
    for r in problem.fleet:
        ends.extend(r.speeds_kmh)
        if r.maximise:
            ends.append(r.search_kmh)
    lo, hi = min(ends), max(ends)
    grid = np.arange(lo, hi + 1e-9, float(step_kmh))
    return np.unique(np.round(np.concatenate([grid, ends]), 9))


_SCANS: dict = {}


def _scan_fn(problem: StreetProblem, t_end: float, dt: float):
    key = (problem, t_end, dt)
    if key in _SCANS:
        return _SCANS[key]
    n = int(round(t_end / dt)) + 1
    ts = jnp.asarray(dt * np.arange(n))
    nh = problem.verify_humps

    def one(x, vehicle, speed_ms, options):
        street = problem.street(x, nh)
        res = jaxhump.solve(vehicle, street, speed_ms, vehicle.rest_state(), 0.0, ts[-1], ts,
                            options)
        a = jaxhump.seat_acceleration(res, problem.x_seat)
        wk = jaxhump.iso2631_weighting(a, dt, "Wk")
        # Crossing windows, split halfway between the rear wheel leaving one hump and the
        # front wheel reaching the next.
        ext = street.hump_extents()
        leave = ext[:, 1] + vehicle.wheelbase
        split = 0.5 * (leave[:-1] + ext[1:, 0]) / speed_ms
        edges = jnp.concatenate([jnp.array([-1.0]), split, jnp.array([jnp.inf])])
        masks = (ts[None, :] >= edges[:-1, None]) & (ts[None, :] < edges[1:, None])
        peak = jnp.max(jaxhump.peak_acceleration(jnp.broadcast_to(a, masks.shape),
                                                 where=masks)) / G
        vdv = jnp.max(jaxhump.vdv(jnp.broadcast_to(wk, masks.shape), dt, weighting=None,
                                  where=masks))
        mtvv = jnp.max(jaxhump.mtvv(jnp.broadcast_to(wk, masks.shape), dt, weighting=None,
                                    where=masks))
        out = jnp.stack([peak, vdv, mtvv])
        return out, res.ok & jnp.all(jnp.isfinite(out))

    fn = without_save_time_checks(eqx.filter_jit(jax.vmap(one,
                                                           in_axes=(None, None, 0, None))))
    _SCANS[key] = (fn, ts)
    return fn, ts


def verify_street(problem: StreetProblem, x, *, speeds_kmh=None, step_kmh: float = 1.0,
                  dt_save: float = 1e-3, options: jaxhump.SolverOptions | None = None,
                  record_s: float | None = None, chunk: int = 8, progress: bool = True,
                  desc: str = "verification") -> StreetVerification:
    """Scan design `x` with the exact model for every vehicle and judge every requirement.

    Args:
        problem: the street problem.
        x: design vector, shape (n_vars,), inside the bounds.
        speeds_kmh: speeds to scan, km/h (default `verification_speeds(problem, step_kmh)`).
        step_kmh: spacing of the default speeds, km/h.
        dt_save: sample spacing of the records, s.
        options: the solve's numerics (default adaptive Dopri8, rtol 1e-8, atol 1e-10,
            exact model); its smoothing must be 0.
        record_s: length of every record, s (default: enough for the slowest speed over
            this design's humps); give the same value to scans that should share one
            compiled program.
        chunk: speeds per compiled batch.
        progress: show a progress bar (on a terminal).
        desc: the bar's text.

    Returns:
        `StreetVerification`.

    Raises:
        jaxhump.SolverError: naming the vehicle and the speeds where the solve failed.
        KeyboardInterrupt: when interrupted (a partial verification is no verdict).

    Example:
        >>> from jaxhump import design
        >>> p = design.StreetProblem("round-top", 30.0)
        >>> ver = design.verify_street(p, p.vector(p.initial), speeds_kmh=[20.0, 30.0],
        ...                              progress=False)                 # doctest: +SKIP
        >>> ver.metrics["van"]["peak_g"].shape                            # doctest: +SKIP
        (2,)
    """
    if speeds_kmh is None:
        speeds_kmh = verification_speeds(problem, step_kmh)
    speeds_kmh = jaxhump.check_speeds("speeds_kmh", speeds_kmh)
    jaxhump.check_real("dt_save", dt_save, lo=0.0, hi=0.01, lo_open=True, unit="s")
    jaxhump.check_int("chunk", chunk, 1)
    options = jaxhump.SolverOptions() if options is None else options
    if options.smoothing != 0.0:
        raise ValueError(f"options.smoothing = {options.smoothing:g} is outside the accepted "
                         f"range [0, 0]: the verification runs the exact model")
    x = jnp.asarray(problem.vector(problem.layout(x)))
    # One record length for every speed: the slowest speed's.
    need = record_length(problem, [x], float(speeds_kmh.min()))
    if record_s is None:
        record_s = need
    jaxhump.check_real("record_s", record_s, lo=need, unit="s")
    t_end = float(np.ceil(record_s / dt_save) * dt_save)
    # One program for the fleet: the springs' power forms right for every vehicle.
    options = dataclasses.replace(options.resolved(span=t_end, max_humps=problem.verify_humps),
                                  power_forms=options.power_forms or fleet_power_forms(
                                      [problem.vehicle(n) for n in problem.vehicle_names]))
    fn, _ = _scan_fn(problem, t_end, float(dt_save))
    metrics = {}
    for name in problem.vehicle_names:
        veh = problem.vehicle(name)
        out = jaxhump.map_chunked(
            lambda v, veh=veh: fn(x, veh, jnp.asarray(v), options),
            [speeds_kmh * jaxhump.KMH_TO_MS], chunk_size=chunk, progress=progress,
            desc=f"{desc}: {name}", unit="speed", name=f"{desc} ({name})",
        )
        if not out.complete:
            raise KeyboardInterrupt(f"{desc} interrupted after {out.n_done} of "
                                    f"{out.n_total} speeds ({name})")
        vals, ok = out.outputs
        jaxhump.report_failures(speeds_kmh, np.asarray(ok),
                                what=f"the verification solve failed for {name}",
                                hint="raise max_steps or loosen rtol/atol in options")
        vals = np.asarray(vals)
        metrics[name] = {"peak_g": vals[:, 0], "vdv": vals[:, 1], "mtvv": vals[:, 2]}
    reqs = [_judge(r, speeds_kmh, metrics[r.vehicle][r.metric]) for r in problem.fleet]
    between = float(problem.between_speed_kmh(x))
    return StreetVerification(speeds_kmh=speeds_kmh, metrics=metrics, requirements=reqs,
                              between_kmh=between,
                              between_met=between <= problem.between_kmh + 1e-9)


def record_length(problem: StreetProblem, designs, v_min_kmh: float) -> float:
    """Record (s) that holds every crossing of the designs' streets at `v_min_kmh`."""
    spacing = max(float(problem.layout(np.asarray(x))["spacing"]) for x in designs)
    return (problem.record_time(v_min_kmh)
            + (problem.verify_humps - 1) * spacing / (v_min_kmh / 3.6))


def _judge(req, speeds, m) -> dict:
    thr = req.threshold_value
    lo, hi = req.speeds_kmh
    inside = (speeds >= lo - 1e-9) & (speeds <= hi + 1e-9)
    idx = np.flatnonzero(inside)
    if idx.size == 0:  # no scanned speed in its range: nothing verified, so not met
        out = {"value": float("nan"), "at_kmh": float("nan"), "met": False,
               "scanned": False}
        if req.role == "pass":
            out["pass_speed_kmh"] = float("nan")
        return out
    if req.role == "deterrent":
        k = idx[np.argmin(m[idx])]
        met = bool(m[k] >= thr)
    else:
        k = idx[np.argmax(m[idx])]
        met = bool(m[k] <= thr)
    out = {"value": float(m[k]), "at_kmh": float(speeds[k]), "met": met}
    if req.role == "pass":
        # The highest speed up to which every scanned speed (from the requirement's lowest)
        # is within the threshold.
        above = speeds >= lo - 1e-9
        within = m[above] <= thr
        if within.all():
            v_pass = float(speeds[above][-1])
        else:
            first_bad = int(np.argmin(within))
            v_pass = float(speeds[above][first_bad - 1]) if first_bad > 0 else float("nan")
        out["pass_speed_kmh"] = v_pass
    return out
