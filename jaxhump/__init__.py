"""jaxhump: a differentiable simulator of a nonlinear half-vehicle over consecutive humps.

Computations run in float64: importing jaxhump switches on `jax_enable_x64` unless the
environment variable `JAX_ENABLE_X64` is set (set it to 0 to keep float32). Compiled
programs are cached on disk in `~/.cache/jaxhump/jax` (`JAXHUMP_NO_CACHE=1` switches that
off; see `jaxhump._cache`).

The public names are listed below as imports, as usual, but for readers and static tools
only: at run time each is loaded on first use (PEP 562), from the module the list names, so
`import jaxhump` and the command line's `--help` do not pay for JAX, diffrax and matplotlib.
"""

import ast
import importlib
import importlib.metadata
import importlib.util
import os
import sys
from typing import TYPE_CHECKING

if "JAX_ENABLE_X64" not in os.environ:
    if "jax" in sys.modules:  # JAX already read its configuration: switch it now
        sys.modules["jax"].config.update("jax_enable_x64", True)
    else:  # JAX reads the variable when it is first imported, by whichever module
        os.environ["JAX_ENABLE_X64"] = "True"

from ._cache import enable_compilation_cache as _enable_compilation_cache  # noqa: E402

_enable_compilation_cache()  # compiled programs kept on disk (jaxhump._cache; JAXHUMP_NO_CACHE=1)

if TYPE_CHECKING:  # the public names (read by __getattr__ below: add new ones here)
    from . import _presets as presets  # noqa: F401  (the layout presets, as a namespace)
    from . import vehicles as vehicles
    from ._analysis import poincare_points as poincare_points
    from ._analysis import poincare_times as poincare_times
    from ._analysis import power_spectrum as power_spectrum
    from ._batch import ChunkedMap as ChunkedMap
    from ._batch import map_chunked as map_chunked
    from ._batch import report_failures as report_failures
    from ._classify import MotionClass as MotionClass
    from ._classify import ScanClassification as ScanClassification
    from ._classify import classify_motion as classify_motion
    from ._classify import classify_scan as classify_scan
    from ._classify import motion_regions as motion_regions
    from ._comfort import Band as Band
    from ._comfort import Passage as Passage
    from ._comfort import comfort_vs_speed as comfort_vs_speed
    from ._comfort import passage as passage
    from ._comfort import relative_threshold as relative_threshold
    from ._comfort import seat_acceleration as seat_acceleration
    from ._comfort import vibration_amplitude as vibration_amplitude
    from ._comfort import vibration_bands as vibration_bands
    from ._comfort import vibration_strength as vibration_strength
    from ._crossing import STANDARD_GRAVITY as STANDARD_GRAVITY
    from ._crossing import CrossingMetrics as CrossingMetrics
    from ._crossing import crossing_metrics as crossing_metrics
    from ._crossing import crossing_windows as crossing_windows
    from ._crossing import peak_acceleration as peak_acceleration
    from ._enveloping import AbstractEnveloping as AbstractEnveloping
    from ._enveloping import MovingAverage as MovingAverage
    from ._enveloping import TandemCam as TandemCam
    from ._iso2631 import COMFORT_SCALE as COMFORT_SCALE
    from ._iso2631 import comfort_label as comfort_label
    from ._iso2631 import crest_factor as crest_factor
    from ._iso2631 import iso2631_response as iso2631_response
    from ._iso2631 import iso2631_weighting as iso2631_weighting
    from ._iso2631 import mtvv as mtvv
    from ._iso2631 import rms as rms
    from ._iso2631 import running_rms as running_rms
    from ._iso2631 import vdv as vdv
    from ._iso2631 import weighted_rms as weighted_rms
    from ._lyapunov import LyapunovResult as LyapunovResult
    from ._lyapunov import lyapunov_exponents as lyapunov_exponents
    from ._lyapunov import lyapunov_spectrum as lyapunov_spectrum
    from ._metrics import METRICS as METRICS
    from ._metrics import SPEED_ATTRS as SPEED_ATTRS
    from ._metrics import Metric as Metric
    from ._metrics import Record as Record
    from ._metrics import metric_attrs as metric_attrs
    from ._outputs import OutputSet as OutputSet
    from ._plot_comfort import plot_comfort_vs_speed as plot_comfort_vs_speed
    from ._plot_comfort import plot_vibration_histories as plot_vibration_histories
    from ._plot_comfort import plot_weightings as plot_weightings
    from ._plot_dynamics import plot_bifurcation as plot_bifurcation
    from ._plot_dynamics import plot_motion_panel as plot_motion_panel
    from ._plot_dynamics import plot_trajectory_panel as plot_trajectory_panel
    from ._plot_profiles import plot_profiles as plot_profiles
    from ._plot_sweep import plot_sweep_maps as plot_sweep_maps
    from ._profiles import AbstractProfile as AbstractProfile
    from ._profiles import FlatTop as FlatTop
    from ._profiles import RoundTop as RoundTop
    from ._profiles import RumbleBars as RumbleBars
    from ._profiles import Sinusoidal as Sinusoidal
    from ._profiles import Trapezoid as Trapezoid
    from ._profiles import standard_profiles as standard_profiles
    from ._progress import progress as progress
    from ._progress import set_quiet as set_quiet
    from ._road import AbstractRoad as AbstractRoad
    from ._road import HumpRoad as HumpRoad
    from ._scan import load_scan as load_scan
    from ._scan import save_scan as save_scan
    from ._scan import scan_params as scan_params
    from ._scan import scan_speeds as scan_speeds
    from ._simulate import SimulationResult as SimulationResult
    from ._simulate import SolverError as SolverError
    from ._simulate import initial_state as initial_state
    from ._simulate import simulate as simulate
    from ._solve import KinkTimes as KinkTimes
    from ._solve import RoadTangents as RoadTangents
    from ._solve import SolverOptions as SolverOptions
    from ._solve import default_max_steps as default_max_steps
    from ._solve import solve as solve
    from ._solve import solve_with_tangents as solve_with_tangents
    from ._solvers import RK4 as RK4
    from ._street import SpeedProfile as SpeedProfile
    from ._street import Street as Street
    from ._sweep import SweepEngineError as SweepEngineError
    from ._sweep import SweepGrid as SweepGrid
    from ._sweep import SweepSettings as SweepSettings
    from ._sweep import SweepStoreBusyError as SweepStoreBusyError
    from ._sweep import SweepStoreError as SweepStoreError
    from ._sweep import SweepSummary as SweepSummary
    from ._sweep import load_sweep_config as load_sweep_config
    from ._sweep import open_sweep as open_sweep
    from ._sweep import run_sweep as run_sweep
    from ._validation import KMH_TO_MS as KMH_TO_MS
    from ._validation import check_int as check_int
    from ._validation import check_real as check_real
    from ._validation import check_speeds as check_speeds
    from ._vector_field import STATE_NAMES as STATE_NAMES
    from ._vector_field import Forces as Forces
    from ._vector_field import ModelArgs as ModelArgs
    from ._vector_field import forces as forces
    from ._vector_field import power_forms as power_forms
    from ._vector_field import vector_field as vector_field
    from ._vehicle import StaticDeflections as StaticDeflections
    from ._vehicle import Vehicle as Vehicle


def _public_names() -> dict[str, tuple[str, str | None]]:
    """name -> (module, attribute or None for a module), from the TYPE_CHECKING block."""
    tree = ast.parse(open(__file__, encoding="utf-8").read())
    block = next(node for node in tree.body if isinstance(node, ast.If)
                 and getattr(node.test, "id", None) == "TYPE_CHECKING")
    names = {}
    for node in block.body:
        for alias in node.names:
            if node.module is None:  # from . import _module as name
                names[alias.asname] = ("." + alias.name, None)
            else:
                names[alias.asname or alias.name] = ("." + node.module, alias.name)
    return names


_WHERE = _public_names()

__all__ = sorted(_WHERE)


def __getattr__(name: str):
    if name in _WHERE:
        module, attribute = _WHERE[name]
        value = importlib.import_module(module, __name__)
        if attribute is not None:
            value = getattr(value, attribute)
    elif not name.startswith("__") and importlib.util.find_spec(f"{__name__}.{name}"):
        value = importlib.import_module(f".{name}", __name__)  # a submodule, as eager imports had
    else:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    globals()[name] = value  # later look-ups are plain attribute reads
    return value


def __dir__():
    return sorted({*globals(), *__all__})


try:
    __version__ = importlib.metadata.version("jaxhump")
except importlib.metadata.PackageNotFoundError:  # running from a source tree
    __version__ = "0.0.0"
