"""Sweeps over speed x layout grids: the driver, its chunk function and Dask scheduling.

The grid (`SweepGrid`, `_sweep_grid.py`) is cut into rectangular blocks of a fixed number of
points (the last blocks along each axis are padded by repeating the edge value), and each
block is one jitted, vmapped call with the same static settings, run through the package's
one chunked map (`jaxhump.numerics.batch.map_chunked`: padding to the local devices, slicing back,
interrupts), so a worker compiles once for the whole sweep. Every point's metrics come from
the metric registry (`jaxhump.comfort.metrics.METRICS`) on a `Record` of its run.

Over the seed's hump road, the jump-time bound of the step-size controller (`max_humps`) is
fixed for the whole sweep from the fastest speed and the narrowest width, and each point runs
`t_end` seconds with its metrics over `t >= t_transient`. Over a street, each point drives
from rest onto the street (as `comfort_vs_speed` does) for one record length, that of the
slowest speed over the longest street of the grid plus `t_settle`, with its metrics over the
point's own passage window.

Each block is written to the store (`_sweep_store.py`) as it arrives: data, checksum record,
`done` flag. A run started again verifies the stored blocks and computes the others, so it
ends identical to an uninterrupted run; a store made for other inputs is refused.

Dask distributed schedules the blocks: a `LocalCluster` of worker processes started with
`spawn` by default, or any running cluster given its scheduler address (checked with a short
timeout before the store is touched). A worker that dies has its block redone by the
scheduler. Inside a worker, a block is split over the local JAX devices when there are
several.
"""

from __future__ import annotations

import dataclasses
import hashlib
import importlib
import itertools
import json
import math
import warnings
from collections.abc import Callable
from pathlib import Path

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jax.sharding import PartitionSpec as P

from .. import __version__
from ..comfort.comfort import record_times, window_mask
from ..comfort.metrics import METRICS, Record, settings_attrs
from ..core.validation import KMH_TO_MS, check_int
from ..model.interface import AbstractVehicleModel
from ..model.vehicle import Vehicle
from ..numerics.batch import map_chunked
from ..numerics.simulate import initial_state
from ..numerics.solve import SolverOptions, solve
from ..road.abstract import hump_count_bound
from ..road.street import Street
from .grid import (
    AXES,
    PROFILES,
    STREET_AXES,
    SWEEP_METRICS,
    WINDOW_ONLY_METRICS,
    SweepGrid,
    SweepSettings,
    block_counts,
    block_lanes,
    block_shape,
    block_slices,
    load_sweep_config,
    street_at,
)
from .store import (
    STORE_VERSION,
    SweepStoreBusyError,
    SweepStoreError,
    check_output,
    clean_leftovers,
    create_store,
    describe_bad,
    discard_store,
    open_for_resume,
    open_sweep,
    store_vars,
    write_block,
)

__all__ = [
    "SweepGrid",
    "SweepSettings",
    "SweepSummary",
    "SweepStoreError",
    "SweepStoreBusyError",
    "SweepEngineError",
    "load_sweep_config",
    "run_sweep",
    "open_sweep",
    "SWEEP_METRICS",
    "AXES",
    "STREET_AXES",
    "PROFILES",
    "block_shape",
]

# Names the benchmarks and older callers use.
_block_lanes = block_lanes
_block_slices = block_slices

#: Most blocks a sweep may have (the list of blocks to do is held in memory).
MAX_CHUNKS = 1_000_000

#: Seconds to wait for a Dask scheduler given by its address.
SCHEDULER_TIMEOUT = 5.0


class SweepEngineError(RuntimeError):
    """The Dask scheduler cannot be reached, or the cluster cannot be started."""


# --------------------------------------------------------------------------- hashing


def _vehicle_dict(vehicle: AbstractVehicleModel) -> dict:
    """The vehicle of a job: its fields, and for another model than the half-vehicle the
    class that rebuilds it (`module:name`); the half-vehicle's jobs keep the form, and so
    the hashes, of the stores made before there were other models."""
    fields = {f.name: float(getattr(vehicle, f.name)) for f in dataclasses.fields(vehicle)}
    if type(vehicle) is Vehicle:
        return fields
    return {"model": f"{type(vehicle).__module__}:{type(vehicle).__qualname__}", **fields}


def _vehicle_of(fields: dict) -> AbstractVehicleModel:
    """The vehicle a job's `_vehicle_dict` describes."""
    fields = dict(fields)
    path = fields.pop("model", None)
    if path is None:
        return Vehicle(**fields)
    module, name = path.split(":")
    return getattr(importlib.import_module(module), name)(**fields)


def _plain(value):
    """A field as a JSON value: a string, None, an int (static fields), a float or a list."""
    if value is None or isinstance(value, (str, bool, int)):
        return value
    arr = np.asarray(value, dtype=float)
    return float(arr) if arr.ndim == 0 else arr.tolist()


def _module_dict(module, skip=()) -> dict:
    return {f.name: _plain(getattr(module, f.name)) for f in dataclasses.fields(module)
            if f.name not in skip}


def _road_dict(road, grid: SweepGrid) -> dict:
    """The road's fields that a grid point does not override."""
    if grid.layout is None:
        swept = grid.names
        return {k: v for k, v in road.seed_layout().items()
                if k not in ("s1", "s2", "h") and k not in swept}
    layout = grid.layout
    env = layout.street.enveloping
    return {
        "kind": "street",
        "profile": layout.profile,
        "hump": _module_dict(layout.hump, skip=grid.names),
        "n_humps": layout.n_humps,
        "spacing": None if "spacing" in grid.names else layout.spacing,
        "first_at": layout.first_at,
        "t_on": float(layout.street.t_on),
        "enveloping": None if env is None else {"type": type(env).__name__,
                                                **_module_dict(env)},
    }


def _street_from_job(job: dict) -> Street:
    """The street of a job, its swept values at the grid's first values (checked there)."""
    from ..road import enveloping as _enveloping

    road = job["road"]
    first = {k: v[0] for k, v in job["grid"].items() if k not in ("speed", "spacing")}
    hump = PROFILES[road["profile"]](**road["hump"], **first)
    spacing = road["spacing"] if road["spacing"] is not None else job["grid"]["spacing"][0]
    env = road["enveloping"]
    if env is not None:
        env = dict(env)
        env = getattr(_enveloping, env.pop("type"))(**env)
    return Street.equally_spaced(hump, road["n_humps"],
                                 float(hump.length) if spacing is None else spacing,
                                 first_at=road["first_at"], enveloping=env, t_on=road["t_on"])


def _job(grid: SweepGrid, settings: SweepSettings, vehicle, road, block) -> dict:
    """Everything a block's computation depends on, as plain JSON-able values."""
    job = {
        "version": STORE_VERSION,
        # Another release may compute other numbers for the same inputs.
        "jaxhump_version": __version__,
        "grid": grid.to_json(),
        "axes": list(grid.names),
        "block": list(block),
        "settings": dataclasses.asdict(settings) | {"metrics": list(settings.metrics)},
        "vehicle": _vehicle_dict(vehicle),
        "road": _road_dict(road, grid),
    }
    if grid.layout is None:
        # One static bound for the whole sweep (fastest speed, narrowest width), so every
        # block shares one compiled call; fixed steps need no jump times at all.
        job["max_humps"] = 0 if settings.dt is not None else int(hump_count_bound(
            float(grid.axes["speed"].max()) * KMH_TO_MS, 0.0, float(settings.t_end),
            float(grid.axes["width"].min()), float(vehicle.wheelbase),
        ))
    else:
        # A street lists all its humps' corners; one record length for the whole grid: the
        # slowest speed over the longest street (longest hump, widest spacing).
        job["max_humps"] = grid.layout.n_humps
        spacing = (float(grid.axes["spacing"].max()) if "spacing" in grid.axes
                   else grid.layout.spacing)
        hump = grid.longest_hump
        longest = Street.equally_spaced(
            hump, grid.layout.n_humps, float(hump.length) if spacing is None else spacing,
            first_at=grid.layout.first_at, enveloping=grid.layout.street.enveloping,
            t_on=grid.layout.street.t_on)
        ts = record_times(longest, vehicle, float(grid.axes["speed"].min()) * KMH_TO_MS,
                           settings.t_settle, settings.dt_save, "a street sweep")
        job["n_save"] = int(ts.shape[0])
    text = json.dumps(job, sort_keys=True)
    job["hash"] = hashlib.sha256(text.encode()).hexdigest()
    return job


def _store_settings_attrs(grid: SweepGrid, vehicle, road) -> dict:
    """`settings_attrs` of the vehicle and the road, without the road's swept fields."""
    attrs = settings_attrs(vehicle, road)
    # The base road's description would name values the grid replaces.
    attrs.pop("road_spec", None)
    if grid.layout is None:
        swept = {"s1", "s2", "h", "humps", "positions", "period_length", "roughness"} \
            | set(grid.names)
        attrs["road_kind"] = "hump_road"
    else:
        swept = {"humps"} | ({"positions"} if "spacing" in grid.names else set())
        attrs["road_kind"] = "street"
        attrs["road_profile"] = grid.layout.profile
        attrs["road_hump"] = json.dumps(_module_dict(grid.layout.hump, skip=grid.names))
        attrs["road_n_humps"] = grid.layout.n_humps
        if "spacing" not in grid.names and grid.layout.spacing is not None:
            attrs["road_spacing"] = grid.layout.spacing
    attrs = {k: v for k, v in attrs.items() if k.removeprefix("road_") not in swept}
    attrs["road_swept"] = [n for n in grid.names if n != "speed"]
    # zarr keeps attributes as JSON: arrays become lists.
    return {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in attrs.items()}


# --------------------------------------------------------------------------- worker side

# Traces of the block function in this process; a sweep traces it once per worker.
TRACE_COUNT = 0
_PREPARED: dict = {}


def _block_metrics(vehicle, road, y0, ts, window, lanes, options, metrics, dt_save, seat):
    """Metrics of every lane (vmapped over the lane axis of `lanes`).

    `road` is the seed's periodic road (the grid overrides s1, s2, h and A, sigma where
    swept; `window` is the mask of the samples after the transient) or a finite street (the
    grid's profile fields and spacing put in; `window` names the passage window).
    """
    def one(p):
        speed_ms = p["speed"] * KMH_TO_MS
        if road.is_periodic:
            road_p = road.with_seed_layout(
                s1=p["duty"] * p["width"], s2=(1.0 - p["duty"]) * p["width"], h=p["height"],
                A=p.get("A"), sigma=p.get("sigma"))
            mask = window
        else:
            road_p = street_at(road, {k: v for k, v in p.items() if k != "speed"})
            t_in, t_out = road_p.crossing_times(speed_ms, vehicle.wheelbase)
            mask = window_mask(ts, jnp.maximum(t_in, 0.0), t_out, window)
        res = solve(vehicle, road_p, speed_ms, y0, jnp.zeros(()), ts[-1], ts, options)
        # Over the hump road the weighting filters run over the whole record when a metric
        # needs them, so the transient's history feeds the window as in a measurement.
        record = Record(res.ys, res.body_acc, res.pitch_acc, mask, dt_save, seat)
        out = {m: jnp.where(res.ok, METRICS[m].fn(record), jnp.nan) for m in metrics}
        return out, res.ok, res.result._value, res.num_steps

    return jax.vmap(one)(lanes)


def _block_call(vehicle, road, y0, ts, window, lanes, cfg, metrics, dt_save, seat, mesh):
    global TRACE_COUNT
    TRACE_COUNT += 1
    if mesh is None:
        return _block_metrics(vehicle, road, y0, ts, window, lanes, cfg, metrics, dt_save,
                              seat)
    # Each device runs its own solver loop over its share of the lanes.
    body = jax.shard_map(
        lambda v, r, y, t, ln: _block_metrics(v, r, y, t, window, ln, cfg, metrics, dt_save,
                                              seat),
        mesh=mesh, in_specs=(P(), P(), P(), P(), P("batch")), out_specs=P("batch"),
        check_vma=False,
    )
    return body(vehicle, road, y0, ts, lanes)


_block_jit = eqx.filter_jit(_block_call)


def _prepare(job: dict, n_lanes: int, shard: bool):
    """Build (once per process and job) the compiled block function's arguments."""
    key = (job["hash"], n_lanes, shard)
    if key in _PREPARED:
        return _PREPARED[key]
    if not jax.config.jax_enable_x64:
        raise RuntimeError("jaxhump sweeps need float64: the worker runs with jax_enable_x64 off")
    st = job["settings"]
    vehicle = _vehicle_of(job["vehicle"])
    settings = SweepSettings(**(st | {"metrics": tuple(st["metrics"])}))
    if job["road"].get("kind") == "street":
        road = _street_from_job(job)
        ts = jnp.arange(job["n_save"], dtype=float) * settings.dt_save
        dt_save = settings.dt_save
        window = settings.window
    else:
        road = Street.seed(**job["road"])
        if any(m not in WINDOW_ONLY_METRICS for m in settings.metrics):
            # Filters with memory need the record from the start.
            n = int(round(settings.t_end / settings.dt_save)) + 1
            ts = jnp.linspace(0.0, settings.t_end, n)
            dt_save = settings.t_end / (n - 1)
        else:
            ts = jnp.linspace(settings.t_transient, settings.t_end, settings.n_save)
            dt_save = (settings.t_end - settings.t_transient) / (settings.n_save - 1)
        window = (ts >= settings.t_transient - 1e-9 * settings.dt_save).astype(float)
    span = float(ts[-1])
    cfg = SolverOptions(
        rtol=float(st["rtol"]), atol=float(st["atol"]),
        dt=None if st["dt"] is None else float(st["dt"]),
        max_steps=None if st["max_steps"] is None else int(st["max_steps"]),
    ).resolved(span=span, max_humps=int(job["max_humps"]), vehicle=vehicle)
    devices = jax.local_devices()
    mesh = None
    if shard and len(devices) > 1 and n_lanes % len(devices) == 0:
        mesh = jax.sharding.Mesh(np.array(devices), ("batch",))
    prepared = (vehicle, road, initial_state(vehicle, st["x0"]), ts, window, cfg,
                tuple(st["metrics"]), float(dt_save), float(settings.seat), mesh)
    _PREPARED[key] = prepared
    return prepared


def trace_count() -> int:
    """Traces of the block function in this process (a sweep needs one per worker)."""
    return TRACE_COUNT


def local_device_count() -> int:
    """Number of local JAX devices of this process (used to pad blocks)."""
    return len(jax.local_devices())


def compute_block(job: dict, lanes: dict[str, np.ndarray], shard: bool = True) -> dict:
    """Compute the metrics of one block's lanes (runs on a worker).

    The block is one call of the compiled block function through `map_chunked`, its lanes
    padded to a whole number per local device when `shard` splits it over several.

    Args:
        job: the sweep's description from `_job`.
        lanes: parameter values per lane, each shape (L,).
        shard: split the lanes over the local JAX devices when there are several.

    Returns:
        Dict of numpy arrays, shape (L,): each metric, "solver_ok", "solver_result",
        "num_steps".
    """
    names = list(lanes)
    n = lanes[names[0]].size
    multiple = local_device_count() if shard else 1
    n_lanes = -(-n // multiple) * multiple
    vehicle, road, y0, ts, window, cfg, metrics, dt_save, seat, mesh = _prepare(
        job, n_lanes, shard)

    def block(*columns):
        lanes_j = {k: jnp.asarray(v, dtype=float) for k, v in zip(names, columns)}
        if mesh is not None:
            sharding = jax.sharding.NamedSharding(mesh, jax.sharding.PartitionSpec("batch"))
            lanes_j = jax.device_put(lanes_j, sharding)
        return _block_jit(vehicle, road, y0, ts, window, lanes_j, cfg, metrics, dt_save, seat,
                          mesh)

    out = map_chunked(block, [lanes[k] for k in names], chunk_size=n, multiple=multiple,
                      progress=False, unit="point", name="sweep block").outputs
    values, ok, result, num_steps = out
    res = {k: np.asarray(v) for k, v in values.items()}
    res["solver_ok"] = np.asarray(ok)
    res["solver_result"] = np.asarray(result).astype(np.int16)
    res["num_steps"] = np.asarray(num_steps).astype(np.int64)
    return res


# --------------------------------------------------------------------------- driver


@dataclasses.dataclass
class SweepSummary:
    """What a call of `run_sweep` did.

    Attributes:
        store: path of the store.
        n_points: grid points.
        n_chunks: blocks of the whole grid.
        computed: block indices (tuples) computed by this call, in completion order.
        skipped: blocks found already stored (and verified against their checksums).
        complete: every block is stored.
        n_failed: points of the computed blocks whose run failed (metrics NaN).
        failed_points: up to 10 failed points, each a dict of parameter values.
        block_shape: points per block along each axis.
        repaired: blocks that were flagged as stored but failed their checksum check (or
            could not be read), recomputed by this call (when it got to them): {index: why}.
    """

    store: Path
    n_points: int
    n_chunks: int
    computed: list
    skipped: int
    complete: bool
    n_failed: int
    failed_points: list
    block_shape: tuple
    repaired: dict = dataclasses.field(default_factory=dict)

    def open(self):
        """The stored results, `open_sweep(self.store)`."""
        return open_sweep(self.store)


def _scheduler_address(address: str) -> tuple[str, int] | None:
    """(host, port) of a tcp scheduler address, None for other protocols."""
    rest = address
    if "://" in address:
        proto, rest = address.split("://", 1)
        if proto != "tcp":
            return None
    host, sep, port = rest.rpartition(":")
    if not sep or not port.isdigit():
        raise ValueError(f"scheduler = {address!r} is not an address like tcp://HOST:PORT")
    return host.strip("[]") or "localhost", int(port)


def _connect(scheduler: str, timeout: float = SCHEDULER_TIMEOUT):
    """A Client of the running scheduler at `scheduler`, or `SweepEngineError` in seconds."""
    import socket

    from distributed import Client

    hostport = _scheduler_address(scheduler)
    if hostport is not None:
        # A plain connection first: an unreachable address fails at once or within the
        # timeout, rather than after distributed's retries.
        try:
            socket.create_connection(hostport, timeout=timeout).close()
        except OSError as err:
            raise SweepEngineError(
                f"cannot reach the Dask scheduler at {scheduler!r} ({err.strerror or err}); "
                f"start it (dask scheduler) or correct the address"
            ) from None
    try:
        return Client(scheduler, timeout=f"{timeout}s")
    except Exception as err:  # noqa: BLE001 - timeouts, refusals, a server that is not Dask
        raise SweepEngineError(
            f"cannot connect to a Dask scheduler at {scheduler!r} within {timeout:g} s "
            f"({type(err).__name__}: {str(err)[:200]}); check that a Dask scheduler listens "
            f"there"
        ) from None


def _start_local(workers: int):
    """Return (client, closer) of a local cluster of `workers` spawned processes."""
    import dask
    from distributed import Client, LocalCluster

    with dask.config.set({"distributed.worker.multiprocessing-method": "spawn"}):
        cluster = LocalCluster(n_workers=workers, processes=True, threads_per_worker=1,
                               dashboard_address=None)
    c = Client(cluster)

    def close():
        c.close()
        cluster.close()

    return c, close


def _check_arguments(grid, vehicle, road, settings, chunk_size, workers, retries, max_chunks,
                     scheduler):
    if not isinstance(grid, SweepGrid):
        raise TypeError(f"grid must be a jaxhump.SweepGrid, got {type(grid).__name__}")
    if not isinstance(vehicle, AbstractVehicleModel):
        raise TypeError(f"vehicle must be a vehicle model (jaxhump.Vehicle, jaxhump.QuarterCar, "
                        f"...), got {type(vehicle).__name__}")
    seed = road.seed_layout() if isinstance(road, Street) else None
    if grid.layout is None and seed is None:
        raise TypeError(f"road must be the seed's road (jaxhump.Street.seed) for a grid over "
                        f"it, got {road!r:.80} (a street is swept by a grid made with "
                        f"SweepGrid(..., road=street))")
    if grid.layout is not None and road is not grid.road:
        raise ValueError("road: a street sweep drives the street its grid was made with "
                         "(SweepGrid(..., road=street)); leave road out")
    if not isinstance(settings, SweepSettings):
        raise TypeError(f"settings must be a jaxhump.SweepSettings, got "
                        f"{type(settings).__name__}")
    vehicle.check_seat(settings.seat)
    check_int("chunk_size", chunk_size, 1)
    check_int("workers", workers, 0)
    check_int("retries", retries, 0)
    if max_chunks is not None:
        check_int("max_chunks", max_chunks, 1)
    if scheduler is not None:
        if not isinstance(scheduler, str):
            raise TypeError(f"scheduler must be an address string, got "
                            f"{type(scheduler).__name__}")
        _scheduler_address(scheduler)
    if grid.layout is None and seed["corner_width"] > 0.0:
        limit = min(float(grid.axes["duty"].min() * grid.axes["width"].min()) / 4.0,
                    float(((1.0 - grid.axes["duty"]).min()) * grid.axes["width"].min()))
        if seed["corner_width"] > limit:
            raise ValueError(f"road corner_width = {seed['corner_width']:g} m is outside the "
                             f"accepted range [0, min(s1/4, s2)] = [0, {limit:g}] m over the grid")


def run_sweep(
    grid: SweepGrid,
    store,
    *,
    vehicle: AbstractVehicleModel | None = None,
    road: Street | None = None,
    settings: SweepSettings | None = None,
    chunk_size: int = 64,
    workers: int = 2,
    scheduler: str | None = None,
    client=None,
    overwrite: bool = False,
    progress: bool = True,
    max_chunks: int | None = None,
    shard: bool = True,
    retries: int = 2,
    _block_fn: Callable | None = None,
) -> SweepSummary:
    """Run (or resume) a sweep over `grid`, writing each block to `store` as it arrives.

    Args:
        grid: the swept parameters.
        store: folder of the zarr store; created if absent (or an empty folder), resumed if
            it holds this sweep.
        vehicle: the vehicle model (default the half-vehicle `Vehicle()`; any
            `jaxhump.AbstractVehicleModel` whose class can be imported by its module).
        road: over the hump road, its fixed fields (default `Street.seed()`); the grid
            overrides s1, s2, h (and A, sigma when swept). Over a street, leave it out: the
            grid holds the street (`SweepGrid(..., road=street)`).
        settings: numerical settings and metrics (default `SweepSettings()`).
        chunk_size: points per block (one compiled call); the block shape takes whole
            trailing axes first, so a block may hold fewer points than this.
        workers: local worker processes; 0 computes in this process without Dask.
        scheduler: address of a running Dask scheduler ("tcp://host:8786") to use instead
            of a local cluster; checked (5 s) before the store is touched.
        client: a `distributed.Client` to use instead (not closed at the end).
        overwrite: discard the sweep store at `store` instead of resuming it. Only a folder
            that holds a jaxhump sweep store (and nothing else) is deleted; any other folder,
            the working folder and the folders above it are refused.
        progress: show a progress bar over blocks.
        max_chunks: stop after this many newly computed blocks (the rest stays to resume).
        shard: split each block over the local JAX devices where there are several.
        retries: re-runs of a block whose task raised (a block on a worker that died is
            redone by the scheduler regardless).

    Returns:
        `SweepSummary`. Failed points (solver failure or non-finite state) are stored with
        `solver_ok = False` and NaN metrics, counted in the summary and warned about.
        Blocks that fail their checksum check are recomputed and listed in `repaired`.

    Raises:
        ValueError: bad input, before anything is compiled or written (a grid of more
            than `MAX_CHUNKS` blocks included).
        SweepStoreError: `store` cannot be written, is not a sweep store, is corrupt or
            holds another sweep.
        SweepStoreBusyError: another run is writing `store` (its lock is held).
        SweepEngineError: the scheduler at `scheduler` cannot be reached.

    Example:
        >>> import jaxhump
        >>> grid = jaxhump.SweepGrid(speed=[50.0, 54.0], width=[0.9, 1.0])
        >>> s = jaxhump.SweepSettings(t_end=1.0, t_transient=0.5, dt=1e-3)
        >>> summary = jaxhump.run_sweep(grid, "sweep.zarr", settings=s, workers=0)  # doctest: +SKIP
        >>> summary.open().rms_body_acc.shape  # doctest: +SKIP
        (2, 2, 1, 1)
        >>> street = jaxhump.Street.equally_spaced(jaxhump.RoundTop(), 2, 40.0)
        >>> grid = jaxhump.SweepGrid(speed=[20.0, 30.0], h=[0.05, 0.075], road=street)
        >>> s = jaxhump.SweepSettings(metrics=("wk_rms", "vdv"), t_settle=1.0, dt=1e-3)
        >>> jaxhump.run_sweep(grid, "street.zarr", settings=s, workers=0)  # doctest: +SKIP
    """
    from ..core.progress import tqdm

    vehicle = Vehicle() if vehicle is None else vehicle
    if road is None:
        road = Street.seed() if getattr(grid, "layout", None) is None else grid.road
    settings = SweepSettings() if settings is None else settings
    _check_arguments(grid, vehicle, road, settings, chunk_size, workers, retries, max_chunks,
                     scheduler)
    block = block_shape(grid.shape, int(chunk_size))
    counts = block_counts(grid.shape, block)
    n_chunks = math.prod(counts)
    if n_chunks > MAX_CHUNKS:
        raise ValueError(f"chunk_size = {chunk_size} cuts the grid of {grid.size} points into "
                         f"{n_chunks} chunks, more than {MAX_CHUNKS}; use a larger chunk_size")
    path = Path(store)
    job = _job(grid, settings, vehicle, road, block)
    state = check_output(path, overwrite)

    close = None
    if client is None and scheduler is not None:
        client = _connect(scheduler)
        close = client.close
    lock = None
    try:
        clean_leftovers(path)
        if state == "overwrite":
            discard_store(path)
            state = "new"
        if state == "new":
            lock = create_store(path, grid, job, block,
                                _store_settings_attrs(grid, vehicle, road))
        good, bad = None, {}
        if lock is None:  # an existing store (or one another run created just now)
            lock, good, bad = open_for_resume(path, job)
        if good is None:
            good = np.zeros(counts, dtype=bool)
        summary = _run(path, grid, job, block, good, bad, settings.metrics, n_chunks,
                       progress, max_chunks, workers, scheduler, client, shard, retries,
                       _block_fn, tqdm)
    finally:
        if lock is not None:
            lock.release()
        if close is not None:
            close()
    if summary.n_failed:
        warnings.warn(
            f"{summary.n_failed} sweep point(s) failed (solver error or non-finite state; "
            f"stored with solver_ok = False and NaN metrics), e.g. {summary.failed_points[:3]}",
            RuntimeWarning, stacklevel=2,
        )
    if bad:
        warnings.warn(f"{len(bad)} stored chunk(s) of {str(path)!r} failed their checksum "
                      f"check and were recomputed: {describe_bad(bad)}", RuntimeWarning,
                      stacklevel=2)
    return summary


def _run(path, grid, job, block, good, bad, metrics, n_chunks, progress, max_chunks, workers,
         scheduler, client, shard, retries, block_fn, tqdm) -> SweepSummary:
    """Compute the blocks not stored yet, writing each as it arrives."""
    import zarr

    counts = good.shape
    todo = [index for index in itertools.product(*(range(n) for n in counts))
            if not good[index]]
    skipped = n_chunks - len(todo)
    todo_run = todo[: int(max_chunks)] if max_chunks is not None else todo

    group = zarr.open_group(path, mode="r+", zarr_format=3)
    arrays = {name: group[name] for name in store_vars(metrics)}
    computed, failed, n_failed = [], [], 0
    bar = tqdm(total=n_chunks, initial=skipped, unit="chunk", disable=not progress,
               desc="sweep")

    def handle(index, res):
        nonlocal n_failed
        write_block(path, grid, block, index, res, metrics, arrays, redo=index in bad)
        computed.append(tuple(int(i) for i in index))
        keep = tuple(slice(0, s.stop - s.start) for s in block_slices(grid.shape, block, index))
        bad_points = ~res["solver_ok"].reshape(block)[keep]
        if bad_points.any():
            n_failed += int(bad_points.sum())
            lanes = block_lanes(grid, block, index)
            for j in np.flatnonzero(~res["solver_ok"]):
                point = {k: float(v[j]) for k, v in lanes.items()}
                if len(failed) < 10 and point not in failed:
                    failed.append(point)
        bar.update(1)

    fn = compute_block if block_fn is None else block_fn
    try:
        if todo_run and workers == 0 and scheduler is None and client is None:
            # One block at a time, each written before the next starts (the block itself is
            # one call of `map_chunked`, in `compute_block`).
            for index in todo_run:
                handle(index, fn(job, block_lanes(grid, block, index), shard))
        elif todo_run:
            _run_distributed(job, grid, block, todo_run, fn, handle, workers, client, shard,
                             retries)
    finally:
        bar.close()
    done = set(computed)
    return SweepSummary(
        store=path, n_points=grid.size, n_chunks=n_chunks, computed=computed, skipped=skipped,
        complete=skipped + len(computed) == n_chunks, n_failed=n_failed, failed_points=failed,
        block_shape=block, repaired={k: v for k, v in bad.items() if k in done},
    )


def _run_distributed(job, grid, block, todo, fn, handle, workers, client, shard, retries):
    from distributed import as_completed

    close = lambda: None  # noqa: E731
    if client is None:
        client, close = _start_local(workers)
    try:
        n_workers = max(1, len(client.scheduler_info(n_workers=-1)["workers"]))
        # Keep a bounded number of blocks in flight, so that huge grids do not flood the
        # scheduler; twice the workers keeps every worker busy between round trips.
        window = 2 * n_workers + 2
        pending = iter(todo)
        futures = {}

        def submit_next():
            index = next(pending, None)
            if index is None:
                return None
            lanes = block_lanes(grid, block, index)
            fut = client.submit(fn, job, lanes, shard, pure=False, retries=retries,
                                key=f"jaxhump-sweep-{job['hash'][:12]}-{'-'.join(map(str, index))}")
            futures[fut.key] = index
            return fut

        queue = as_completed([f for f in (submit_next() for _ in range(window)) if f is not None])
        try:
            for fut in queue:
                index = futures.pop(fut.key)
                handle(index, fut.result())
                nxt = submit_next()
                if nxt is not None:
                    queue.add(nxt)
        except BaseException:
            for f in list(queue.futures):
                f.cancel()
            raise
    finally:
        close()
