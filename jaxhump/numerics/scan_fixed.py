"""Speed scans in fixed steps laid on the road's corners (`SolverOptions(loop="scan")`).

The exact road's input is smooth between the corners of the humps under either wheel and
its slope jumps at them, so a Runge-Kutta step that spans a corner loses its order (seed
road: fixed-step RK4 converges at order 0.74 when its steps ignore the corners). In hump
periods the corners are at the same phases at every speed (positions along the road, divided
by the spacing), so one grid of step nodes over a period, in fractions of it, serves every
speed of a scan: the nodes are every corner of both wheels, the zone's edges and the body
acceleration's sample times, and each piece between two of them is cut into equal steps of
at most `dt` seconds at the scan's slowest speed (faster speeds take proportionally shorter
steps). Every step then lies inside one smooth piece of the road.

The steps run as a `lax.scan` of an explicit Runge-Kutta tableau (RK4 by default) over the
steps of a period, inside a `lax.scan` over the periods, for all the speeds of a chunk at
once: no step-size controller, no rejected steps, no clipping and no save-time
interpolation. The road input of every stage of a period is evaluated in one vectorised call
before its steps, and in the road's steady periods (`AbstractRoad.steady_periods`: both
wheels inside an endless zone, the roughness sine repeating with the humps) the input of one
period, evaluated once, serves them all. A stage on a node takes the input of the step's own
piece (it is evaluated a `1e-9` fraction of the step inside it), so the input's jump at a
corner is never read from the wrong side. The one kink no grid can know is the suspension
dampers' switch (`c_u != c_d`, at zero relative velocity): it limits the order where it falls
inside a step. With `SolverOptions(locate_switches=True)` a step over which a suspension
damper's relative velocity changes sign is taken again as two steps, to the switch and from
it, the switch time found on the cubic Hermite interpolant of that velocity over the step
(its values at both ends, its rates from the first and last stages; a few Newton iterations
from the secant's root). A step is one lane of a chunk: where any lane switches, up to
`_SPLIT_LANES` such lanes are gathered and stepped again together (batch after batch
where more switch at once), under a `lax.cond` that skips the rest. Other kinks (the travel
stops, a tyre leaving the road) are not located.

Accuracy is set by `dt`, not by a tolerance: there is no error estimate. Check a result by
halving `dt` (the benchmark `benchmarks/bench_accuracy.py` gives the error against `dt` on
the seed's protocol). A state that becomes non-finite is reported as a failed speed.

Protocol (the same as `scan_speeds`'s adaptive path): each speed starts from its `x0` at
`t = 0`, and its periods are `[t_on + k T, t_on + (k + 1) T]`, the first one cut at `t = 0`;
Poincare point `i` is the state at `t_on + (m_first + i) T`. The body acceleration and the
states for the RMS are sampled at the fractions `j / samples_per_period`, `j = 1 ... n`, of
each recorded period, as in the adaptive path.
"""

from __future__ import annotations

import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jax.sharding import PartitionSpec as P

from ..core.trig import computed_once
from ..model.vector_field import ModelArgs, vector_field
from ..model.vehicle import Vehicle
from ..road.abstract import AbstractRoad
from .solve import SolverOptions, _Inputs, erk_coefficients, erk_step
from .traces import stored_jit

__all__ = ["FixedProtocol", "device_mesh", "phase_grid", "scan_chunk_fixed",
           "start_periods"]

#: Phases (fractions of a period) closer than this are one node.
_MERGE = 1e-9
#: A stage on a step's end is evaluated this fraction of the step inside it.
_INSIDE = 1e-9
#: Steps taken again at a damper's switch are gathered into batches of this many lanes.
_SPLIT_LANES = 4


class FixedProtocol(eqx.Module):
    """Static shape of a fixed-step scan: the same for every chunk, so it compiles once."""

    n_periods: int  # bucket of the periods per speed (a power of two)
    n_record: int  # bucket of the recorded periods per speed (Poincare points - 1)
    options: SolverOptions
    steady: bool = False  # the road has steady periods (`AbstractRoad.steady_periods`)


def phase_grid(road: AbstractRoad, wheelbase: float, period_max: float, dt: float,
               samples_per_period: int) -> tuple[np.ndarray, np.ndarray]:
    """Step nodes over one hump period, shared by every speed.

    Args:
        road: a periodic road.
        wheelbase: `l_f + l_r`, m.
        period_max: the longest hump period of the scan (its slowest speed), s.
        dt: the largest step at that speed, s.
        samples_per_period: sample times of the RMS per period (nodes too).

    Returns:
        `(phases, is_sample)`: the nodes as fractions of a period, increasing from 0 to 1,
        shape (M + 1,), and for each of the M steps 1.0 where it starts on one of the
        sample times `j / samples_per_period`, `j = 1 ... n - 1` (else 0.0), shape (M,);
        the sample `j = n` is the period's end.
    """
    # The corners at 1 m/s over the zone's first periods, until both wheels are inside:
    # taken modulo the period, they are the corners of every later period too.
    period = float(road.hump_period(1.0))
    origin = float(road.phase_origin)
    n_span = math.ceil(abs(wheelbase) / period) + 2
    t0, t1 = origin - period, origin + n_span * period
    max_humps = road.humps_bound(1.0, wheelbase, t0, t1)
    times = np.asarray(_unit_speed_kinks(road, *(np.float64(v) for v in (wheelbase, t0, t1)),
                                         max_humps), dtype=float)
    times = times[np.isfinite(times)]
    samples = np.arange(samples_per_period) / samples_per_period
    phases = np.concatenate([np.mod((times - origin) / period, 1.0), samples])
    inner_samples = samples[1:]  # the last sample, at the period's end, is taken apart
    phases = np.where(phases > 1.0 - _MERGE, 0.0, phases)
    phases = np.unique(np.concatenate([phases, [0.0, 1.0]]))
    phases = phases[np.concatenate([[True], np.diff(phases) > _MERGE])]
    phases[-1] = 1.0
    nodes, sample = [0.0], []
    for lo, hi in zip(phases[:-1], phases[1:]):
        n = max(1, math.ceil((hi - lo) * period_max / dt - 1e-9))
        nodes.extend(lo + (hi - lo) * np.arange(1, n + 1) / n)
        starts_on_sample = bool(np.any(np.abs(inner_samples - lo) <= _MERGE))
        sample.extend([1.0 if starts_on_sample else 0.0] + [0.0] * (n - 1))
    nodes = np.asarray(nodes)
    nodes[-1] = 1.0
    return nodes, np.asarray(sample)


@stored_jit
def _unit_speed_kinks(road, wheelbase, t0, t1, max_humps: int):
    # One program (compiled once per road type and bound, then loaded from the persistent
    # cache, its trace from the store) instead of some thirty one-operation programs run
    # eagerly, each looked up in the cache on a new process's first call.
    return road.kink_times(1.0, wheelbase, t0, t1, max_humps)


def start_periods(road: AbstractRoad, period: np.ndarray, m_first: np.ndarray) -> np.ndarray:
    """Index `k` of the period `[t_on + k T, t_on + (k + 1) T]` that holds `t = 0`, per speed
    (at most `m_first`, so the first Poincare point is never before the start)."""
    origin = float(road.phase_origin)
    return np.minimum(np.floor(-origin / period + 1e-9), m_first)


def _hermite_root(g0, d0, g1, d1, iterations: int = 4):
    """A root in [0, 1] of the cubic Hermite interpolant with values `g0`, `g1` and
    derivatives `d0`, `d1` (per unit of the interval) at 0 and 1, where `g0 g1 < 0`:
    Newton's iterations from the secant's root, each kept inside the bracket."""
    s = g0 / (g0 - g1)
    lo, hi = jnp.zeros_like(s), jnp.ones_like(s)
    positive = g0 > 0.0
    for _ in range(iterations):
        s2, s3 = s * s, s * s * s
        value = ((2.0 * s3 - 3.0 * s2 + 1.0) * g0 + (s3 - 2.0 * s2 + s) * d0
                 + (3.0 * s2 - 2.0 * s3) * g1 + (s3 - s2) * d1)
        slope = ((6.0 * s2 - 6.0 * s) * (g0 - g1) + (3.0 * s2 - 4.0 * s + 1.0) * d0
                 + (3.0 * s2 - 2.0 * s) * d1)
        below = (value > 0.0) == positive
        lo, hi = jnp.where(below, s, lo), jnp.where(below, hi, s)
        newton = s - value / jnp.where(slope != 0.0, slope, 1.0)
        inside = (newton > lo) & (newton < hi) & (slope != 0.0)
        s = jnp.where(inside, newton, 0.5 * (lo + hi))
    return s


def _chunk(vehicle: Vehicle, road: AbstractRoad, speeds_ms, y0s, m_first, counts, k_start,
           phases, is_sample, steady, proto: FixedProtocol):
    """Integrate the speeds of a chunk together (per-speed arrays of shape (n,)).

    `steady` is `(k_lo, k_hi)` of `road.steady_periods` (used where `proto.steady`): in
    those periods the road input of the period `k_lo`, evaluated once, serves every period.

    The states are carried as `(8, n)`, one row per state variable, so that XLA reads each
    variable of all the speeds as one contiguous row (the layout a `vmap` of one speed
    gives is `(n, 8)`).

    Returns:
        Poincare points `(n, n_record + 1, 8)`, sums of squares of the body acceleration
        `(n,)` and of the states `(n, 8)`, `ok (n,)` and steps taken `(n,)`.
    """
    options = proto.options
    eps = options.smoothing
    coefficients = erk_coefficients(options.solver)
    offsets, stage_of = np.unique(coefficients[0], return_inverse=True)
    inside = np.clip(offsets, _INSIDE, 1.0 - _INSIDE)
    n_steps = phases.shape[0] - 1
    n_lanes = speeds_ms.shape[0]
    period = road.hump_period(speeds_ms)
    origin = road.phase_origin
    wheelbase = vehicle.wheelbase
    bounds = jnp.asarray(vehicle.state_bounds)[:, None]  # states are rows below
    n_periods = m_first + counts - 1.0 - k_start
    j_chunk = jnp.max(n_periods)
    last_recorded = m_first + counts - 2.0

    def field(t, y, v, road_):  # one speed; states are columns of (8, n) below
        return vector_field(t, y, ModelArgs(vehicle=vehicle, road=road_, speed=v,
                                            smoothing=eps, power_forms=options.power_forms))

    # Each function of the lanes is traced once for each width of lanes (a chunk's, and a
    # gathered batch's of split steps), not once per call: traced at every call, a located
    # chunk traced the vector field at every stage of every split step
    # (`benchmarks/bench_compile.py` measures the trace).
    lanes_field = jax.jit(jax.vmap(field, in_axes=(0, 1, 0, 0), out_axes=1))  # (t, y, v, u)

    def stage_field(t, y, u):
        return lanes_field(t, y, speeds_ms, u)

    def switching(t, y, v, road_):  # one speed
        # The model's switching velocities, m/s (the half-vehicle's suspension dampers'
        # relative velocities): where they change sign, a damper switches from c_u to c_d.
        return vehicle.switch_velocities(t, y, ModelArgs(vehicle=vehicle, road=road_, speed=v))

    def switching_rate(t, y, dy, v, road_):  # one speed: the velocities' rates along dy
        return jax.jvp(lambda y_: switching(t, y_, v, road_), (y,), (dy,))[1]

    switching_lanes = jax.jit(jax.vmap(switching, in_axes=(0, 1, 0, 0), out_axes=1))
    switching_rates = jax.jit(jax.vmap(switching_rate, in_axes=(0, 1, 1, 0, 0), out_axes=1))

    def split_at_switches(y, g0, y_next, k1, k_last, t, h, u_i):
        # Where a suspension damper switches inside the step, take it again as two steps,
        # to the switch and from it (`SolverOptions.locate_switches`). The velocity's rate
        # at the end is the last stage's (its time is the step's end, c = 1). `g0`: the
        # velocities at the step's start (the previous step's end). Returns the state and
        # the velocities at the step's end, and the lanes taken again.
        u_first, u_last = (jax.tree.map(lambda v, i=i: v[i], u_i) for i in (0, -1))
        g1 = switching_lanes(t + h, y_next, speeds_ms, u_last)
        crossed = g0 * g1 < 0.0  # (2 dampers, speeds)
        lanes = jnp.any(crossed, axis=0)

        @jax.jit  # traced once for both branches below
        def split(lane):
            # The steps of the lanes `lane` (indices into the chunk) taken again as two.
            g0_, g1_, crossed_ = g0[:, lane], g1[:, lane], crossed[:, lane]
            y_, yn_, k1_, kl_ = y[:, lane], y_next[:, lane], k1[:, lane], k_last[:, lane]
            t_, h_, v_ = t[lane], h[lane], speeds_ms[lane]
            uf_, ul_ = (jax.tree.map(lambda a: a[lane], u) for u in (u_first, u_last))
            rate0 = switching_rates(t_, y_, k1_, v_, uf_)
            rate1 = switching_rates(t_ + h_, yn_, kl_, v_, ul_)
            s = _hermite_root(g0_, h_ * rate0, g1_, h_ * rate1)
            tau = h_ * jnp.min(jnp.where(crossed_, s, 1.0), axis=0)
            # The road input at the stages of both steps, in one evaluation.
            u_split = road_input(jnp.stack([t_, t_ + tau]), jnp.stack([tau, h_ - tau]), v_)

            def gathered_field(t, y, u):
                return lanes_field(t, y, v_, u)

            first, second = (jax.tree.map(lambda a, i=i: a[i], u_split) for i in (0, 1))
            y_mid, _ = erk_step(coefficients, y_, t_, tau, first, gathered_field, k1=k1_)
            y_split, _ = erk_step(coefficients, y_mid, t_ + tau, h_ - tau, second,
                                  gathered_field)
            g_split = switching_lanes(t_ + h_, y_split, v_, ul_)
            return jnp.concatenate([y_split, g_split])

        def split_some(carry):
            # The first `_SPLIT_LANES` of the lanes left, gathered and taken again.
            y_g, left = carry
            lane = jnp.nonzero(left, size=_SPLIT_LANES, fill_value=0)[0]
            used = jnp.arange(_SPLIT_LANES) < jnp.sum(left)
            lane_or_none = jnp.where(used, lane, n_lanes)  # out of bounds: dropped
            y_g = y_g.at[:, lane_or_none].set(split(lane), mode="drop")
            return y_g, left.at[lane_or_none].set(False, mode="drop")

        def split_all(carry):  # batch after batch until no lane is left
            return jax.lax.while_loop(lambda c: jnp.any(c[1]), split_some, carry)

        # The state and switching velocities (n_states + k, speeds). One width of gathered
        # lanes is traced, and the program holds one copy of the split: a branch of its own
        # for a single batch would be a second copy, longer to load and to compile.
        n_states = y_next.shape[0]
        y_g = jnp.concatenate([y_next, g1])
        y_g, _ = jax.lax.cond(jnp.any(lanes), split_all, lambda c: c, (y_g, lanes))
        return y_g[:n_states], y_g[n_states:], lanes

    inputs = jax.vmap(lambda t, v: road.wheel_inputs(t, v, wheelbase), in_axes=(2, 0),
                      out_axes=2)

    @jax.jit  # traced once for each shape, as `lanes_field`
    def road_input(t_i, h, speeds):
        grid = inputs(t_i[:, None, :] + inside[None, :, None] * h[:, None, :], speeds)
        return _Inputs(*(x[:, stage_of, :] for x in grid))  # fields (steps, stages, speeds)

    if proto.steady:
        t_steady = origin + (steady[0] + phases[:, None]) * period[None, :]
        u_steady = road_input(t_steady[:-1], jnp.diff(t_steady, axis=0), speeds_ms)

    def run(carry, j):
        y, ok, steps, sumsq, sumsq_y, points = carry
        k = k_start + j
        active = j < n_periods
        t_nodes = jnp.maximum(origin + (k[None, :] + phases[:, None]) * period[None, :], 0.0)
        t_nodes = t_nodes.at[0].set(jnp.where(j == 0, 0.0, t_nodes[0]))
        t_i, h = t_nodes[:-1], jnp.diff(t_nodes, axis=0)  # (steps, speeds)
        if proto.steady:
            in_steady = (j > 0) & jnp.all(((k >= steady[0]) & (k <= steady[1])) | ~active)
            u = jax.lax.cond(in_steady, lambda: u_steady, lambda: road_input(t_i, h, speeds_ms))
        else:
            u = road_input(t_i, h, speeds_ms)

        # A step's length is stored once (`computed_once`: the same bits) for the kernels of
        # its stages: read from the scanned array inside each of them, XLA recomputes the
        # read in every kernel.
        def step(y, xs):
            t, dt, u_i = xs
            y_next, k1 = erk_step(coefficients, y, t, computed_once(dt), u_i, stage_field)
            return y_next, (y, k1[1])

        def located_step(carry, xs):
            # The dampers' velocities at a step's end are carried to the next step's start.
            y, g = carry
            t, dt, u_i = xs
            dt = computed_once(dt)
            y_next, k1, k_last = erk_step(coefficients, y, t, dt, u_i, stage_field,
                                          last=True)
            y_next, g_next, split = split_at_switches(y, g, y_next, k1, k_last, t, dt, u_i)
            return (y_next, g_next), (y, k1[1], split)

        if options.locate_switches:
            g = switching_lanes(t_i[0], y, speeds_ms, jax.tree.map(lambda v: v[0, 0], u))
            (y_new, _), (y_nodes, acc, split) = jax.lax.scan(located_step, (y, g),
                                                            (t_i, h, u))
            # Every step taken again at a switch counts as one more.
            n_taken = n_steps + jnp.sum(split, axis=0)
        else:
            y_new, (y_nodes, acc) = jax.lax.scan(step, y, (t_i, h, u))
            n_taken = n_steps
        good = jnp.all(jnp.abs(y_new) <= bounds, axis=0)  # NaN compares False too
        recorded = active & good & (k >= m_first) & (k <= last_recorded)
        w = jnp.where(recorded[None, :], is_sample[:, None], 0.0)
        # The last sample is the period's end. The body's acceleration does not depend on
        # the road input, so the last stage's (read just inside the last step) serves.
        acc_end = stage_field(t_nodes[-1], y_new, jax.tree.map(lambda v: v[-1, -1], u))[1]
        w_end = jnp.where(recorded, 1.0, 0.0)
        sumsq = sumsq + jnp.sum(w * acc**2, axis=0) + w_end * acc_end**2
        sumsq_y = sumsq_y + jnp.sum(w[:, None, :] * y_nodes**2, axis=0) + w_end * y_new**2
        ok = ok & (good | ~active)
        # After a failure, carry on from the last good state and remember the failure.
        y = jnp.where((active & good)[None, :], y_new, y)
        index = k + 1.0 - m_first
        row = jnp.where(active & (index >= 0), index, points.shape[1]).astype(jnp.int32)
        points = points.at[jnp.arange(n_lanes), row].set(y.T, mode="drop")
        steps = steps + jnp.where(active, n_taken, 0)
        return y, ok, steps, sumsq, sumsq_y, points

    def period_step(carry, j):
        # Periods past the chunk's longest speed are skipped.
        return jax.lax.cond(j < j_chunk, lambda c: run(c, j), lambda c: c, carry), None

    y0s = jnp.asarray(y0s, dtype=float)
    points = jnp.zeros((n_lanes, proto.n_record + 1, y0s.shape[1]))
    points = points.at[:, 0].set(jnp.where((m_first == k_start)[:, None], y0s, 0.0))
    init = (y0s.T, jnp.ones(n_lanes, dtype=bool), jnp.zeros(n_lanes, dtype=jnp.int64),
            jnp.zeros(n_lanes), jnp.zeros_like(y0s.T), points)
    (y, ok, steps, sumsq, sumsq_y, points), _ = jax.lax.scan(
        period_step, init, jnp.arange(proto.n_periods, dtype=float)
    )
    return points, sumsq, sumsq_y.T, ok, steps


def _chunk_call(vehicle, road, speeds_ms, y0s, m_first, counts, k_start, phases, is_sample,
                steady, proto: FixedProtocol, mesh):
    if mesh is None:
        return _chunk(vehicle, road, speeds_ms, y0s, m_first, counts, k_start, phases,
                      is_sample, steady, proto)
    # Each device runs the periods of its own share of the speeds.
    lanes, shared = P("speed"), P()
    body = jax.shard_map(
        lambda veh, rd, *a: _chunk(veh, rd, *a, proto),
        mesh=mesh, in_specs=(shared, shared) + (lanes,) * 5 + (shared,) * 3,
        out_specs=lanes, check_vma=False,
    )
    return body(vehicle, road, speeds_ms, y0s, m_first, counts, k_start, phases, is_sample,
                steady)


#: One chunk of a fixed-step scan: `(vehicle, road, speeds_ms, y0s, m_first, counts,
#: k_start, phases, is_sample, steady, proto, mesh)`; `mesh` (or None) splits the speeds
#: over the local devices (`device_mesh`).
scan_chunk_fixed = stored_jit(_chunk_call)


def device_mesh():
    """A mesh over the local devices when there are several (e.g. the CPU's cores as host
    devices, `XLA_FLAGS=--xla_force_host_platform_device_count=N`), else None."""
    devices = jax.local_devices()
    if len(devices) < 2:
        return None
    return jax.sharding.Mesh(np.array(devices), ("speed",))
