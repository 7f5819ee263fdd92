"""The one solve of the package: solver options, the `diffeqsolve` call and its result.

Every integrating entry point (`simulate`, `scan_speeds`, `comfort_vs_speed`, `passage`,
the design objective and its verification, the sweeps) describes its numerics with one
`SolverOptions` and integrates the half-vehicle with `solve`, which returns one
`SimulationResult`. `solve` steps with diffrax's loop, or, for fixed steps of an explicit
Runge-Kutta method, optionally with a plain `lax.scan` (`SolverOptions.loop`);
`solve_with_tangents` steps that loop's forward sensitivities with respect to the road's
parameters beside the state (the design objective's gradient). The default step limit
(`default_max_steps`) and the bound on the humps whose corners the step-size controller is
told (`AbstractRoad.humps_bound`) are computed here and in the road, nowhere else. The
Lyapunov routine integrates another system (the tangent dynamics) and takes its controller
settings from the same `SolverOptions`.
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
from typing import Literal

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Bool, Float, Int

from ..core.trig import computed_once
from ..core.validation import KMH_TO_MS, check_int, check_solver_options
from ..model.interface import STATE_BOUND, AbstractVehicleModel
from ..model.vector_field import (
    ModelArgs,
    accelerations,
    deformations,
    element_forces,
    vector_field,
)
from ..model.vehicle import Vehicle
from ..road.abstract import AbstractRoad
from .solvers import default_solver

__all__ = [
    "STATE_BOUND",
    "KinkTimes",
    "SimulationResult",
    "SolverError",
    "SolverOptions",
    "default_max_steps",
    "describe_failure",
    "humps_bound",
    "RoadTangents",
    "solve",
    "solve_with_tangents",
]

#: Step limit per simulated second of the default (`default_max_steps`).
STEPS_PER_SECOND = 20000


class SolverError(RuntimeError):
    """The integration failed: step limit reached, step size collapsed, or state non-finite."""


def default_max_steps(span: float) -> int:
    """The step limit used when none is given: about 20000 steps per simulated second.

    Args:
        span: simulated time of one solve, s.

    Returns:
        `int(20000 * max(span, 0.2)) + 4096`.

    Example:
        >>> import jaxhump
        >>> jaxhump.default_max_steps(1.0)
        24096
    """
    return int(STEPS_PER_SECOND * max(float(span), 0.2)) + 4096


class SolverOptions(eqx.Module):
    """How the half-vehicle (or any ODE) is integrated: one validated, immutable object.

    Every field is static (it fixes the compiled computation), so two equal options share
    one compilation. Invalid values are refused at construction, with the field, the value
    and the accepted range.

    Attributes:
        solver: a diffrax solver; None (default): `Dopri8`, or `jaxhump.RK4` with `dt`.
        rtol: relative tolerance of the adaptive step-size controller, > 0.
        atol: absolute tolerance of the adaptive step-size controller, > 0.
        dt: a fixed step, s, > 0; None (default) for adaptive steps.
        max_steps: step limit of one solve; None (default): `default_max_steps` of its span.
        smoothing: smoothing width eps of the spring sign and damper switch (m, m/s), >= 0;
            0 (default) is the exact model.
        adjoint: diffrax adjoint for gradients; None: the entry point's default
            (`RecursiveCheckpointAdjoint`, `ForwardMode` in scans).
        jump_times: "road" (default): with adaptive steps, the step-size controller is told
            the times where the road input's slope jumps (`AbstractRoad.kink_times`);
            "none": it is told nothing (the steps find the kinks by rejection).
        max_humps: bound on the humps whose kink times are listed per solve (an array
            size); None (default): from the road, speed and span (`AbstractRoad.humps_bound`).
        loop: "diffrax" (default): diffrax's stepping loop. "scan": fixed steps `dt` of an
            explicit Runge-Kutta solver (`RK4`, `diffrax.Dopri5`, ...) run as one
            `jax.lax.scan`, with the road input evaluated at every stage time before the
            loop (it depends on time only, so this is exact): the same method as
            diffrax's fixed steps, equal to rounding, with far fewer operations per step
            under forward-mode differentiation. Derivatives are JAX's own through the
            scan (`adjoint` is not used). It needs concrete `t0`, `t1` and saves every
            step (`ts=None`).
        locate_switches: with fixed steps in `scan_speeds` (`loop="scan"`, exact model):
            where a suspension damper's relative velocity changes sign inside a step (its
            switch from `c_u` to `c_d`, a kink of the vector field), find the switch time on
            the cubic Hermite interpolant of that velocity over the step and take the step
            again as two, to the switch and from it. It restores the tableau's order, at
            some extra cost per step (both measured by `benchmarks/bench_accuracy.py`, see
            benchmarks/README.md). False (default): the steps ignore the switches.
        power_forms: how the springs' powers are taken (`jaxhump.power_forms`), set by
            `resolved(vehicle=...)` from the vehicle's exponents before tracing, so that
            the integration loop has no `lax.cond` on them; None (default): the program
            decides by each exponent's value. The powers are the same to the bit; a
            batched (vmapped) solve's results were too, an unbatched one's fused code may
            differ in the last bits.

    Example:
        >>> import jaxhump
        >>> opts = jaxhump.SolverOptions(rtol=1e-6, atol=1e-9)
        >>> jaxhump.simulate(jaxhump.Vehicle(), jaxhump.Street.seed(), 54.0, 1.0,
        ...                  options=opts).ys.shape
        (1001, 8)
    """

    solver: diffrax.AbstractSolver | None = eqx.field(default=None, static=True)
    rtol: float = eqx.field(default=1e-8, static=True)
    atol: float = eqx.field(default=1e-10, static=True)
    dt: float | None = eqx.field(default=None, static=True)
    max_steps: int | None = eqx.field(default=None, static=True)
    smoothing: float = eqx.field(default=0.0, static=True)
    adjoint: diffrax.AbstractAdjoint | None = eqx.field(default=None, static=True)
    jump_times: Literal["road", "none"] = eqx.field(default="road", static=True)
    max_humps: int | None = eqx.field(default=None, static=True)
    loop: Literal["diffrax", "scan"] = eqx.field(default="diffrax", static=True)
    locate_switches: bool = eqx.field(default=False, static=True)
    power_forms: tuple[bool, bool, bool, bool] | None = eqx.field(default=None, static=True)

    def __check_init__(self):
        check_solver_options(rtol=self.rtol, atol=self.atol, smoothing=self.smoothing,
                             dt=self.dt)
        if self.max_steps is not None:
            check_int("max_steps", self.max_steps, 1)
        if self.max_humps is not None:
            check_int("max_humps", self.max_humps, 0)
        if self.solver is not None and not isinstance(self.solver, diffrax.AbstractSolver):
            raise TypeError(
                f"solver must be a diffrax solver (e.g. diffrax.Dopri8() or jaxhump.RK4()), "
                f"got {type(self.solver).__name__}"
            )
        if self.adjoint is not None and not isinstance(self.adjoint, diffrax.AbstractAdjoint):
            raise TypeError(
                f"adjoint must be a diffrax adjoint, got {type(self.adjoint).__name__}"
            )
        if self.jump_times not in ("road", "none"):
            raise ValueError(f"jump_times = {self.jump_times!r} is not one of 'road', 'none'")
        if self.loop not in ("diffrax", "scan"):
            raise ValueError(f"loop = {self.loop!r} is not one of 'diffrax', 'scan'")
        if self.power_forms is not None and not (
                isinstance(self.power_forms, tuple) and len(self.power_forms) == 4
                and all(isinstance(f, bool) for f in self.power_forms)):
            raise TypeError(f"power_forms must be None or 4 booleans (springs f1, f2, r1, "
                            f"r2), got {self.power_forms!r}")
        if not isinstance(self.locate_switches, bool):
            raise TypeError(f"locate_switches must be True or False, got "
                            f"{self.locate_switches!r}")
        if self.locate_switches and (self.loop != "scan" or self.smoothing != 0.0):
            raise ValueError(
                f"locate_switches = True needs fixed steps of the exact model "
                f"(loop = 'scan', smoothing = 0), got loop = {self.loop!r}, smoothing = "
                f"{self.smoothing!r}")
        if (self.locate_switches and isinstance(self.solver, diffrax.AbstractERK)
                and float(self.solver.tableau.c[-1]) != 1.0):
            raise ValueError(
                f"locate_switches = True needs a tableau whose last stage is at the step's "
                f"end (RK4, Tsit5, Dopri5, Dopri8, ...), got {type(self.solver).__name__}")
        if self.loop == "scan":
            if self.dt is None:
                raise ValueError("loop = 'scan' needs a fixed step: give dt (s, > 0)")
            if self.solver is not None and not isinstance(self.solver, diffrax.AbstractERK):
                raise TypeError(
                    f"loop = 'scan' needs an explicit Runge-Kutta solver (jaxhump.RK4, "
                    f"diffrax.Dopri5, ...), got {type(self.solver).__name__}"
                )

    @classmethod
    def from_keywords(cls, options: SolverOptions | None = None, **keywords) -> SolverOptions:
        """`options` (default `SolverOptions()`) with the keywords that are not None applied.

        The entry points' solver keywords (`rtol=...`, `dt=...`) are sugar for this: a
        keyword left at None keeps the value of `options`. Keywords that equal the defaults
        are applied too, so `rtol=1e-8` always means 1e-8.

        Example:
            >>> import jaxhump
            >>> jaxhump.SolverOptions.from_keywords(None, rtol=1e-6, dt=None).rtol
            1e-06
        """
        base = cls() if options is None else options
        if not isinstance(base, SolverOptions):
            raise TypeError(f"options must be a jaxhump.SolverOptions, got {type(base).__name__}")
        given = {k: v for k, v in keywords.items() if v is not None}
        return dataclasses.replace(base, **given) if given else base

    def resolved(self, *, span: float, max_humps: int,
                 adjoint: diffrax.AbstractAdjoint | None = None,
                 vehicle: AbstractVehicleModel | None = None) -> SolverOptions:
        """These options with every default made concrete for one solve.

        Args:
            span: simulated time of one solve, s (for the default step limit).
            max_humps: the humps bound to use when `self.max_humps` is None.
            adjoint: the entry point's default adjoint when `self.adjoint` is None
                (default `RecursiveCheckpointAdjoint`).
            vehicle: the vehicle (or stacked fleet) every solve with these options
                integrates: its `power_forms` when `self.power_forms` is None. None:
                left to the program.
        """
        forms = self.power_forms
        if forms is None and vehicle is not None:
            forms = vehicle.power_forms(self.smoothing)
        return dataclasses.replace(
            self, power_forms=forms,
            solver=default_solver(self.dt) if self.solver is None else self.solver,
            max_steps=default_max_steps(span) if self.max_steps is None else self.max_steps,
            max_humps=int(max_humps) if self.max_humps is None else self.max_humps,
            adjoint=(adjoint or diffrax.RecursiveCheckpointAdjoint()) if self.adjoint is None
            else self.adjoint,
        )

    def attrs(self) -> dict:
        """The options as dataset attributes (solver name, tolerances, step, smoothing, loop,
        whether the dampers' switches are located: 0 or 1)."""
        solver = self.solver if self.solver is not None else default_solver(self.dt)
        return {"solver": type(solver).__name__, "rtol": float(self.rtol),
                "atol": float(self.atol), "dt": "adaptive" if self.dt is None else float(self.dt),
                "smoothing": float(self.smoothing), "loop": self.loop,
                "locate_switches": int(self.locate_switches)}


#: Humps listed to the step controller when the speed or the layout is traced (no bound
#: can be computed from abstract values).
TRACED_MAX_HUMPS = 512


def next_power_of_two(n: int) -> int:
    """0, else the next power of two at or above `n`: the static size a count is padded to,
    so that programs for nearby counts are one compiled program."""
    n = int(n)
    return 0 if n <= 0 else 1 << (n - 1).bit_length()


@contextlib.contextmanager
def save_time_checks_left_out():
    """Trace with equinox's run-time checks left out (for programs whose save times the
    package built or checked on the host).

    diffrax checks that `SaveAt(ts=...)` is increasing and inside `[t0, t1]` with
    `equinox.error_if`; with traced save times that is a host callback, and JAX does not
    write programs with host callbacks to its persistent cache. The scan builds its save
    times increasing, the last one equal to the segment's end, and `simulate` checks a
    user's on the host, so the checks cannot fire. Only the tracing of those programs runs
    inside this block (its body runs at trace time only), so every other program keeps the
    user's `EQX_ON_ERROR`. The tests check that the lowered programs hold no host callback.
    """
    try:
        import equinox._errors as eqx_errors

        previous = eqx_errors.EQX_ON_ERROR
    except (ImportError, AttributeError):  # another equinox: checks kept, program not cached
        yield
        return
    eqx_errors.EQX_ON_ERROR = "off"
    try:
        yield
    finally:
        eqx_errors.EQX_ON_ERROR = previous


def without_save_time_checks(fn):
    """`fn` (a jitted function whose solves save at times the caller built increasing and
    ending at the solve's end) traced inside `save_time_checks_left_out`, so that its
    program can go to the persistent compilation cache."""

    @functools.wraps(fn)
    def call(*args, **kwargs):
        with save_time_checks_left_out():
            return fn(*args, **kwargs)

    return call


def humps_bound(road: AbstractRoad, vehicle: AbstractVehicleModel, speed_ms, t0, t1,
                traced: int = TRACED_MAX_HUMPS) -> int:
    """The road's `humps_bound` over `[t0, t1]` (s), rounded up to a power of two, or
    `traced` where it depends on tracers.

    The bound sizes an array of the compiled solve, so each new value compiles it again:
    rounded up, runs at other speeds or over other spans reuse one compilation (the kinks
    listed past the span's end change nothing).
    """
    try:
        bound = road.humps_bound(speed_ms, vehicle.wheelbase, t0, t1)
    except (jax.errors.ConcretizationTypeError, jax.errors.TracerArrayConversionError):
        return traced
    return next_power_of_two(bound)


class KinkTimes(eqx.Module):
    """The jump times of the half-vehicle's road input, for a generic integrator.

    A callable `(t0, t1, args) -> times` for `args` a `jaxhump.ModelArgs`: the road's
    `kink_times` over `[t0, t1]`, at most `max_humps` humps per wheel. Pass it as
    `jump_times` to `jaxhump.lyapunov_spectrum`.

    Example:
        >>> import jax.numpy as jnp, jaxhump
        >>> args = jaxhump.ModelArgs(vehicle=jaxhump.Vehicle(), road=jaxhump.Street.seed(),
        ...                          speed=jnp.asarray(15.0))
        >>> jaxhump.KinkTimes(max_humps=4)(0.0, 0.1, args).shape  # 4 corners per hump, 2 edges
        (36,)
    """

    max_humps: int = eqx.field(static=True)

    @classmethod
    def for_model(cls, args: ModelArgs, span: float) -> KinkTimes | None:
        """The kink times of `args.road` for solves of at most `span` seconds, or None
        where the road has no kinks.

        The bound is the road's `humps_bound` at `args.speed` (64 humps when the speed
        or the layout is traced).
        """
        if not args.road.has_kinks:
            return None
        return cls(max_humps=humps_bound(args.road, args.vehicle, args.speed, 0.0, span,
                                         traced=64))

    def __call__(self, t0, t1, args: ModelArgs):
        return args.road.kink_times(args.speed, args.vehicle.wheelbase, t0, t1, self.max_humps)


class SimulationResult(eqx.Module):
    """A trajectory of a vehicle model, as `solve` and `jaxhump.simulate` return it.

    Attributes:
        ts: save times, s, shape (n,). Saved at every step (`ts=None` in `solve`), entries
            past the last step are `inf`.
        ys: states at `ts`, shape (n, n_states), in the order of the model's `state_names`
            (0 past the last step).
        body_acc: body vertical acceleration `d xdot_b / dt` from the vector field, m/s^2, (n,).
        pitch_acc: body pitch acceleration, rad/s^2, (n,).
        hump_period: `T = s / v` of a periodic road, s (NaN for a road that does not repeat).
        speed_kmh: forward speed, km/h.
        num_steps: accepted solver steps.
        result: diffrax's result code (`diffrax.RESULTS`).
        ok: True when the solver succeeded, every state is finite and within the model's
            `state_bounds` and every acceleration is finite.
        has_pitch: whether the model's body pitches (states 2 and 3 are its angle and
            rate; `AbstractVehicleModel.has_pitch`), static.
    """

    ts: Float[Array, " n"]
    ys: Float[Array, "n n_states"]
    body_acc: Float[Array, " n"]
    pitch_acc: Float[Array, " n"]
    hump_period: Float[Array, ""]
    speed_kmh: Float[Array, ""]
    num_steps: Int[Array, ""]
    result: diffrax.RESULTS = eqx.field(default=None)
    ok: Bool[Array, ""] = eqx.field(default=None)
    has_pitch: bool = eqx.field(default=True, static=True)


def _hump_period(road: AbstractRoad, speed_ms):
    if road.is_periodic:
        return jnp.asarray(road.hump_period(speed_ms), dtype=float)
    return jnp.full(jnp.shape(speed_ms), jnp.nan)


def solve(vehicle: AbstractVehicleModel, road: AbstractRoad, speed_ms, y0, t0, t1, ts,
          options: SolverOptions) -> SimulationResult:
    """Integrate a vehicle model from `(t0, y0)` to `t1`: the package's one `diffeqsolve`.

    No checks (traceable, vmappable); `options` must be `resolved` (concrete solver, step
    limit, humps bound, adjoint). The body accelerations are the vector field's at the
    saved states. A failure is never raised here: it is reported by `result` and `ok`.

    Args:
        vehicle: the vehicle model (`jaxhump.Vehicle`, any `jaxhump.AbstractVehicleModel`).
        road: any `jaxhump.AbstractRoad`.
        speed_ms: forward speed, m/s.
        y0: initial state, shape (n_states,).
        t0, t1: start and end times, s.
        ts: save times, s, shape (n,), in `[t0, t1]`; None saves every solver step
            (`max_steps` entries, the unused ones `inf`).
        options: resolved `SolverOptions`.

    Returns:
        `SimulationResult`.
    """
    _refuse_located_switches(options, "solve")
    if options.loop == "scan":
        return _solve_scan(vehicle, road, speed_ms, y0, t0, t1, ts, options)
    args = ModelArgs(vehicle=vehicle, road=road, speed=speed_ms, smoothing=options.smoothing,
                     power_forms=options.power_forms)
    if options.dt is None:
        controller = diffrax.PIDController(rtol=options.rtol, atol=options.atol)
        if options.jump_times == "road" and road.has_kinks and options.max_humps > 0:
            jumps = road.kink_times(speed_ms, vehicle.wheelbase, t0, t1, options.max_humps)
            controller = diffrax.ClipStepSizeController(controller, jump_ts=jumps)
        dt0 = None
    else:
        controller = diffrax.ConstantStepSize()
        dt0 = options.dt
    saveat = diffrax.SaveAt(steps=True) if ts is None else diffrax.SaveAt(ts=ts)
    sol = diffrax.diffeqsolve(
        diffrax.ODETerm(vector_field), options.solver, t0, t1, dt0, y0, args,
        saveat=saveat, stepsize_controller=controller, adjoint=options.adjoint,
        max_steps=options.max_steps, throw=False,
    )
    ts_out, ys = sol.ts, sol.ys
    if ts is None:
        # Every step is kept (no interpolation to save times, which would cost a search
        # per step); the unused tail is zeroed so that it stays finite under gradients.
        filled = jnp.isfinite(ts_out)
        ys = jnp.where(filled[:, None], ys, 0.0)
        dys = jax.vmap(vector_field, in_axes=(0, 0, None))(jnp.where(filled, ts_out, 0.0),
                                                            ys, args)
        dys = jnp.where(filled[:, None], dys, 0.0)
    else:
        dys = jax.vmap(vector_field, in_axes=(0, 0, None))(ts_out, ys, args)
    return _result(vehicle, road, speed_ms, ts_out, ys, dys, sol.result,
                   sol.stats["num_accepted_steps"], sol.result == diffrax.RESULTS.successful)




def _result(vehicle, road, speed_ms, ts, ys, dys, result, num_steps,
            solved) -> SimulationResult:
    """The `SimulationResult` of a solve: `dys` the vector field at the saved states, `ok`
    where `solved`, every state is finite and within the model's `state_bounds` and every
    acceleration is finite."""
    body_acc, pitch_acc = vehicle.body_accelerations(dys)
    ok = (
        solved
        & jnp.all(jnp.abs(ys) <= jnp.asarray(vehicle.state_bounds))
        & jnp.all(jnp.isfinite(body_acc))
        & jnp.all(jnp.isfinite(pitch_acc))
    )
    return SimulationResult(
        ts=ts, ys=ys, body_acc=body_acc, pitch_acc=pitch_acc,
        hump_period=_hump_period(road, speed_ms),
        speed_kmh=jnp.asarray(speed_ms, dtype=float) / KMH_TO_MS,
        num_steps=num_steps, result=result, ok=ok, has_pitch=bool(vehicle.has_pitch),
    )


def _refuse_located_switches(options: SolverOptions, name: str) -> None:
    if options.locate_switches:
        raise ValueError(f"locate_switches = True is used by scan_speeds' fixed steps; "
                         f"{name} takes its steps as they come (locate_switches = False)")


def erk_coefficients(solver: diffrax.AbstractERK):
    """`(c, a, b)` of an explicit Runge-Kutta solver's tableau, as NumPy arrays.

    `c` has the first stage's 0 in front (shape (stages,)), `a[j - 1]` is the row of stage
    `j` (shape (j,)) and `b` the weights of the solution (shape (stages,)).
    """
    tableau = solver.tableau
    c = np.concatenate([[0.0], np.asarray(tableau.c, dtype=float)])
    a = [np.asarray(row, dtype=float) for row in tableau.a_lower]
    b = np.asarray(tableau.b_sol, dtype=float)
    return c, a, b


def erk_step(coefficients, y, t, h, stage_inputs, field, *, stages: bool = False,
             last: bool = False, k1=None):
    """One explicit Runge-Kutta step, from `t` (s) over `h` (s).

    Args:
        coefficients: `(c, a, b)` from `erk_coefficients`.
        y: state, shape (8,) (or any shape `field` takes, with `t`, `h` broadcasting).
        t, h: start and length of the step, s.
        stage_inputs: what `field` needs at each stage besides the time and state: a
            pytree whose leaves have a leading axis of one entry per stage (the road input
            of each stage, `_Inputs`, in the solves).
        field: `field(t, y, u)`, the vector field at time `t` and state `y` with one
            stage's input `u`; with `stages=True`, `field(t, y, u) -> (dy/dt, aux)`.
        stages: also return every stage's state and `aux`.
        last: also return the last stage's vector field (`(y_next, k1, k_last)`).
        k1: the vector field at the step's start, if known (not with `stages`).

    Returns:
        `(y_next, k1)`: the state after the step and the vector field at its start; with
        `stages=True`, `(y_next, stage_ys, stage_aux)`, each stacked over the stages.
    """
    c, a, b = coefficients
    k, ys, aux = [], [], []
    for j in range(c.size):
        yj = y
        for l_, coeff in enumerate(a[j - 1] if j > 0 else ()):
            if coeff != 0.0:
                yj = yj + (h * coeff) * k[l_]
        if j == 0 and k1 is not None:
            k.append(k1)
            continue
        uj = jax.tree.map(lambda v, j=j: v[j], stage_inputs)
        out = field(t + c[j] * h, yj, uj)
        if stages:
            out, aux_j = out
            ys.append(yj)
            aux.append(aux_j)
        k.append(out)
    y_next = y
    for j, coeff in enumerate(b):
        if coeff != 0.0:
            y_next = y_next + (h * coeff) * k[j]
    if stages:
        return y_next, jnp.stack(ys), jax.tree.map(lambda *v: jnp.stack(v), *aux)
    if last:
        return y_next, k[0], k[-1]
    return y_next, k[0]


class _Inputs(AbstractRoad):
    """The road input of one instant, already evaluated: what `solve`'s scan loop hands the
    vector field at each stage (`wheel_inputs` returns it whatever `t`)."""

    x_fd: Float[Array, "..."]
    xdot_fd: Float[Array, "..."]
    x_rd: Float[Array, "..."]
    xdot_rd: Float[Array, "..."]

    def height(self, p):
        raise TypeError("an evaluated road input has no profile")

    def wheel_inputs(self, t, speed, wheelbase):
        del t, speed, wheelbase
        return self.x_fd, self.xdot_fd, self.x_rd, self.xdot_rd

    def kink_times(self, speed, wheelbase, t0, t1, max_humps: int):
        return jnp.zeros((0,))

    @property
    def has_kinks(self) -> bool:
        return False


@dataclasses.dataclass(frozen=True)
class _ScanSteps:
    """The fixed steps of `solve`'s scan loop and the stage times of each (NumPy)."""

    t_start: np.ndarray  # (n,), s
    h: np.ndarray  # (n,), s
    t_end: np.ndarray  # (n,), s
    complete: bool  # False: max_steps stopped short of t1
    max_steps: int  # length of the saved arrays (the unused tail padded)
    coefficients: tuple  # (c, a, b) of the tableau
    offsets: np.ndarray  # distinct stage offsets and 1, in [0, 1]
    stage_of: np.ndarray  # stage -> offset index; the last entry: the step's end

    @classmethod
    def of(cls, t0, t1, options: SolverOptions) -> _ScanSteps:
        try:
            t0, t1 = float(t0), float(t1)
        except (TypeError, jax.errors.ConcretizationTypeError) as err:
            raise ValueError("loop = 'scan' needs concrete t0 and t1 (Python floats)") from err
        dt = float(options.dt)
        # diffrax's ConstantStepSize: ceil(span / dt) equal steps, the first ending at
        # t0 + dt, the k-th at t0 + span * k / n, the last at t1.
        n_need = max(int(np.ceil((t1 - t0) / np.nextafter(dt, np.inf))), 1)
        n = min(n_need, options.max_steps)
        k = np.arange(1, n + 1, dtype=float)
        t_end = t0 + (t1 - t0) * (k / float(n_need))
        t_end[0] = min(t0 + dt, t1)
        if n == n_need:
            t_end[-1] = t1
        t_start = np.concatenate([[t0], t_end[:-1]])
        c, a, b = erk_coefficients(options.solver)
        # The road input is needed at each distinct stage offset of every step (RK4: 0,
        # 1/2, 1); the offset 1 is also the saved state's time.
        offsets, stage_of = np.unique(np.append(c, 1.0), return_inverse=True)
        return cls(t_start, t_end - t_start, t_end, n == n_need, int(options.max_steps),
                   (c, a, b), offsets, stage_of)

    def inputs(self, road: AbstractRoad, speed_ms, wheelbase):
        """The road input at every stage, `_Inputs` with fields (n, stages), and at every
        step's end, fields (n,)."""
        t = self.t_start[:, None] + self.offsets[None, :] * self.h[:, None]
        grid = _Inputs(*road.wheel_inputs(jnp.asarray(t), speed_ms, wheelbase))
        return (jax.tree.map(lambda v: v[:, self.stage_of[:-1]], grid),
                jax.tree.map(lambda v: v[:, self.stage_of[-1]], grid))

    def march(self, field, z0, stage_inputs):
        """The states after every step, (n, *z0.shape), of `z' = field(t, z, u)`."""
        def step(z, xs):
            t_i, h_i, u = xs
            # Stored once for the stages' kernels (the identity to the bit; see the same
            # in `jaxhump.numerics.scan_fixed`), not read from the scanned array inside each.
            z_next, _ = erk_step(self.coefficients, z, t_i, computed_once(h_i), u, field)
            return z_next, z_next

        return jax.lax.scan(step, z0, (jnp.asarray(self.t_start), jnp.asarray(self.h),
                                       stage_inputs))[1]

    def padded(self, x, fill=0.0):
        """`x` (n, ...) padded along its first axis to `max_steps` entries with `fill`."""
        pad = self.max_steps - x.shape[0]
        return jnp.concatenate([x, jnp.full((pad,) + x.shape[1:], fill, dtype=x.dtype)])

    def simulation_result(self, vehicle, road, speed_ms, ys, dys) -> SimulationResult:
        """The `SimulationResult` of states `ys` and vector field `dys` after every step,
        (n, 8) each, padded to `max_steps`."""
        result = (diffrax.RESULTS.successful if self.complete
                  else diffrax.RESULTS.max_steps_reached)
        return _result(vehicle, road, speed_ms, self.padded(jnp.asarray(self.t_end), jnp.inf),
                       self.padded(ys), self.padded(dys), result,
                       jnp.asarray(self.t_end.size), self.complete)


def _field_of(vehicle: AbstractVehicleModel, speed_ms, options: SolverOptions):
    """The vector field `field(t, y, u)` with one stage's evaluated road input `u`."""
    def field(t, y, u):
        return vector_field(t, y, ModelArgs(vehicle=vehicle, road=u, speed=speed_ms,
                                            smoothing=options.smoothing,
                                            power_forms=options.power_forms))

    return field


def _solve_scan(vehicle: AbstractVehicleModel, road: AbstractRoad, speed_ms, y0, t0, t1, ts,
                options: SolverOptions) -> SimulationResult:
    """`solve` with fixed steps of an explicit Runge-Kutta tableau in one `lax.scan`.

    The steps are those of diffrax's `ConstantStepSize` (`n = ceil((t1 - t0) / dt)` steps
    on the same times); at most `max_steps` are taken, and a span that needs more is
    reported as `max_steps_reached`. The road input of every stage is evaluated first, in
    one vectorised call, and the loop carries only the state.
    """
    if ts is not None:
        raise ValueError("loop = 'scan' saves every step: pass ts=None")
    steps = _ScanSteps.of(t0, t1, options)
    stage_inputs, saved_inputs = steps.inputs(road, speed_ms, vehicle.wheelbase)

    # Jitted: traced once for every stage and the saved times, not each time.
    field = jax.jit(_field_of(vehicle, speed_ms, options))
    ys = steps.march(field, jnp.asarray(y0, dtype=float), stage_inputs)
    dys = jax.vmap(field)(jnp.asarray(steps.t_end), ys, saved_inputs)
    return steps.simulation_result(vehicle, road, speed_ms, ys, dys)


class RoadTangents(eqx.Module):
    """Forward derivatives of a `solve` with respect to `k` directions of the road's
    parameters, from `solve_with_tangents`: `d/dp` of each output times a direction.

    Attributes:
        ys: states, shape (k, n, n_states), zero past the last step.
        body_acc: body vertical acceleration, m/s^2 per unit of the direction, (k, n).
        pitch_acc: body pitch acceleration, (k, n).
    """

    ys: Float[Array, "k n n_states"]
    body_acc: Float[Array, "k n"]
    pitch_acc: Float[Array, "k n"]


def solve_with_tangents(vehicle: Vehicle, road_of, p, directions, speed_ms, y0, t0, t1,
                        options: SolverOptions) -> tuple[SimulationResult, RoadTangents]:
    """`solve(vehicle, road_of(p), ...)` and its derivatives along `directions` of `p`.

    Forward sensitivities of the scan loop (`options.loop == "scan"`): every step of the
    state is followed by the same tableau's step of its derivative along each direction
    (the variational equations), which is exactly the forward-mode derivative of the
    discrete solution (what `jax.jvp` of `solve` gives, to rounding). Each stage evaluates
    the element laws for every direction together: the elements' total forces and their
    derivatives with respect to their own deformation and rate (each element's force
    depends on those alone, see `element_forces`), from which the tangents follow through
    the deformations and the accelerations, both linear but for the pitch's sine and
    cosine. Only the road depends on `p`; the vehicle, speed and initial state are fixed.

    Any other vehicle model than the half-vehicle gets `jax.jvp` through the same loop.

    Args:
        vehicle: the vehicle model.
        road_of: `road_of(p) -> AbstractRoad`, traceable.
        p: the road's parameters (an array).
        directions: `k` directions of `p`, shape `(k, *p.shape)`.
        speed_ms, y0, t0, t1, options: as in `solve` (`ts=None`, the scan loop).

    Returns:
        `(SimulationResult, RoadTangents)`.
    """
    if options.loop != "scan":
        raise ValueError("solve_with_tangents needs SolverOptions(loop='scan')")
    _refuse_located_switches(options, "solve_with_tangents")
    p_shape, d_shape = jnp.shape(p), jnp.shape(directions)
    if len(d_shape) != len(p_shape) + 1 or tuple(d_shape[1:]) != tuple(p_shape):
        accepted = "(k" + "".join(f", {n}" for n in p_shape) + ("," if not p_shape else "") + ")"
        raise ValueError(f"directions has shape {tuple(d_shape)}; the accepted shape is "
                         f"{accepted}: k directions of p, whose shape is {tuple(p_shape)}")
    if not isinstance(vehicle, Vehicle):
        # The structured derivative below is written for the half-vehicle's elements; any
        # other model gets JAX's forward mode through the same loop (the same derivative of
        # the discrete solution, to rounding).
        return _tangents_by_jvp(vehicle, road_of, p, directions, speed_ms, y0, t0, t1,
                                options)
    steps = _ScanSteps.of(t0, t1, options)
    road = road_of(p)

    def inputs(q):
        return steps.inputs(road_of(q), speed_ms, vehicle.wheelbase)

    (stage_inputs, saved_inputs), (stage_dot, saved_dot) = jax.vmap(
        lambda e: jax.jvp(inputs, (p,), (e,)), out_axes=(None, 0))(directions)
    # Directions last, so that a step's and a stage's slices keep them together.
    stage_dot = jax.tree.map(lambda v: jnp.moveaxis(v, 0, -1), stage_dot)  # (n, stages, k)
    saved_dot = jax.tree.map(lambda v: jnp.moveaxis(v, 0, -1), saved_dot)  # (n, k)

    # The vector field in three parts: the deformations and their rates, the elements'
    # total forces (front and rear suspension, front and rear tyre) and the accelerations.
    eps = options.smoothing
    keys = ("f2", "r2", "f1", "r1")

    def strain(t, y, u):  # (2, 4): deformations (m) and rates (m/s) in the order of keys
        D, Ddot, _ = deformations(t, y, ModelArgs(vehicle=vehicle, road=u, speed=speed_ms,
                                                  smoothing=eps))
        return jnp.stack([jnp.stack([D[q] for q in keys]), jnp.stack([Ddot[q] for q in keys])])

    def totals(S):  # (4,): front, rear suspension, front, rear tyre, N
        fr = element_forces(vehicle, dict(zip(keys, S[0])), dict(zip(keys, S[1])), eps,
                            forms=options.power_forms)
        return jnp.stack([fr.suspension("f"), fr.suspension("r"), fr.tyre("f"),
                          fr.tyre("r")])

    # The optimisation barriers keep the strains and the forces each one array in memory:
    # without them XLA's CPU fusion cuts a stage into many more, small kernels.
    def value(t, y, u):
        # dy/dt (8,) and the forces with their derivatives, (3, 4): G, dG/dD, dG/dDdot.
        S = jax.lax.optimization_barrier(strain(t, y, u))
        ones, zeros = jnp.ones_like(S[0]), jnp.zeros_like(S[0])
        G, dG_dD = jax.jvp(totals, (S,), (jnp.stack([ones, zeros]),))
        dG_dDdot = jax.jvp(totals, (S,), (jnp.stack([zeros, ones]),))[1]
        forces = jax.lax.optimization_barrier(jnp.stack([G, dG_dD, dG_dDdot]))
        return accelerations(vehicle, y, *forces[0]), forces

    def tangent(t, dz, primal):
        # The variational equations along every direction, dz (k, 8) -> (k, 8), from the
        # stage's state, road input (and its derivative along each direction) and forces.
        y, u, forces, u_dot = primal

        def along(dy, du):
            dS = jax.jvp(lambda y, u: strain(t, y, u), (y, u), (dy, du))[1]
            dG = forces[1] * dS[0] + forces[2] * dS[1]
            return jax.jvp(lambda y, G: accelerations(vehicle, y, *G), (y, forces[0]),
                           (dy, dG))[1]

        return jax.vmap(along)(dz, u_dot)

    # Jitted: traced once for every stage and the saved times, not each time.
    value, tangent = jax.jit(value), jax.jit(tangent)

    def step(carry, xs):
        # One step of the state, then of its tangents from the step's stages.
        y, dz = carry
        t_i, h_i, u, u_dot = xs
        y_next, stage_ys, forces = erk_step(steps.coefficients, y, t_i, h_i, u, value,
                                            stages=True)
        dz_next, _ = erk_step(steps.coefficients, dz, t_i, h_i, (stage_ys, u, forces, u_dot),
                              tangent)
        return (y_next, dz_next), (y_next, dz_next)

    t_start, h, t_end = (jnp.asarray(v) for v in (steps.t_start, steps.h, steps.t_end))
    z0 = (jnp.asarray(y0, dtype=float), jnp.zeros((directions.shape[0], 8)))
    ys, dzs = jax.lax.scan(step, z0, (t_start, h, stage_inputs, stage_dot))[1]
    dys, saved_forces = jax.vmap(value)(t_end, ys, saved_inputs)
    result = steps.simulation_result(vehicle, road, speed_ms, ys, dys)
    ddys = jax.vmap(tangent)(t_end, dzs, (ys, saved_inputs, saved_forces, saved_dot))
    tangent_ys = jnp.moveaxis(steps.padded(dzs), 1, 0)  # (k, max_steps, 8)
    tangent_dys = jnp.moveaxis(steps.padded(ddys), 1, 0)
    return result, RoadTangents(tangent_ys, tangent_dys[..., 1], tangent_dys[..., 3])


def _tangents_by_jvp(vehicle, road_of, p, directions, speed_ms, y0, t0, t1, options):
    """`solve_with_tangents` of any vehicle model: `jax.jvp` of the scan loop along each
    direction."""
    def run(q):  # the differentiated outputs, and the whole result as aux
        res = _solve_scan(vehicle, road_of(q), speed_ms, y0, t0, t1, None, options)
        return (res.ys, res.body_acc, res.pitch_acc), res

    def along(e):  # under vmap over e alone, the primal solve stays unbatched: once
        _, tangents, res = jax.jvp(run, (p,), (e,), has_aux=True)
        return tangents, res

    (ys, body_acc, pitch_acc), result = jax.vmap(along, out_axes=(0, None))(directions)
    return result, RoadTangents(ys, body_acc, pitch_acc)


def describe_failure(result, speed_kmh: float, max_steps: int) -> str:
    """A one-line account of a failed solve at one speed (km/h)."""
    if result == diffrax.RESULTS.max_steps_reached:
        return (
            f"the solver reached max_steps = {max_steps} before the end time at "
            f"{speed_kmh:g} km/h; raise max_steps or loosen rtol/atol"
        )
    return f"the solver failed at {speed_kmh:g} km/h: {diffrax.RESULTS[result]}"
