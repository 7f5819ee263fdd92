"""jaxhump: a differentiable simulator of a nonlinear half-vehicle over consecutive humps.

Computations run in float64: importing jaxhump switches on `jax_enable_x64` unless the
environment variable `JAX_ENABLE_X64` is set (set it to 0 to keep float32). Compiled
programs are cached on disk in `~/.cache/jaxhump/jax` (`JAXHUMP_NO_CACHE=1` switches that
off; see `jaxhump.core.cache`).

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

from .core.cache import enable_compilation_cache as _enable_compilation_cache  # noqa: E402

_enable_compilation_cache()  # programs kept on disk (jaxhump.core.cache; JAXHUMP_NO_CACHE=1)

if TYPE_CHECKING:  # the public names (read by __getattr__ below: add new ones here)
    from .analysis.classify import MotionClass as MotionClass
    from .analysis.classify import ScanClassification as ScanClassification
    from .analysis.classify import classify_motion as classify_motion
    from .analysis.classify import classify_scan as classify_scan
    from .analysis.classify import motion_regions as motion_regions
    from .analysis.lyapunov import LyapunovResult as LyapunovResult
    from .analysis.lyapunov import lyapunov_exponents as lyapunov_exponents
    from .analysis.lyapunov import lyapunov_spectrum as lyapunov_spectrum
    from .analysis.poincare import poincare_points as poincare_points
    from .analysis.poincare import poincare_times as poincare_times
    from .analysis.poincare import power_spectrum as power_spectrum
    from .analysis.scan import load_scan as load_scan
    from .analysis.scan import save_scan as save_scan
    from .analysis.scan import scan_params as scan_params
    from .analysis.scan import scan_speeds as scan_speeds
    from .cli.outputs import OutputSet as OutputSet
    from .comfort.comfort import Band as Band
    from .comfort.comfort import Passage as Passage
    from .comfort.comfort import comfort_vs_speed as comfort_vs_speed
    from .comfort.comfort import passage as passage
    from .comfort.comfort import relative_threshold as relative_threshold
    from .comfort.comfort import seat_acceleration as seat_acceleration
    from .comfort.comfort import vibration_amplitude as vibration_amplitude
    from .comfort.comfort import vibration_bands as vibration_bands
    from .comfort.comfort import vibration_strength as vibration_strength
    from .comfort.crossing import STANDARD_GRAVITY as STANDARD_GRAVITY
    from .comfort.crossing import CrossingMetrics as CrossingMetrics
    from .comfort.crossing import crossing_metrics as crossing_metrics
    from .comfort.crossing import crossing_windows as crossing_windows
    from .comfort.crossing import peak_acceleration as peak_acceleration
    from .comfort.iso2631 import COMFORT_SCALE as COMFORT_SCALE
    from .comfort.iso2631 import comfort_label as comfort_label
    from .comfort.iso2631 import crest_factor as crest_factor
    from .comfort.iso2631 import iso2631_response as iso2631_response
    from .comfort.iso2631 import iso2631_weighting as iso2631_weighting
    from .comfort.iso2631 import mtvv as mtvv
    from .comfort.iso2631 import rms as rms
    from .comfort.iso2631 import running_rms as running_rms
    from .comfort.iso2631 import vdv as vdv
    from .comfort.iso2631 import weighted_rms as weighted_rms
    from .comfort.metrics import METRICS as METRICS
    from .comfort.metrics import SPEED_ATTRS as SPEED_ATTRS
    from .comfort.metrics import Metric as Metric
    from .comfort.metrics import Record as Record
    from .comfort.metrics import metric_attrs as metric_attrs
    from .core.progress import progress as progress
    from .core.progress import set_quiet as set_quiet
    from .core.validation import KMH_TO_MS as KMH_TO_MS
    from .core.validation import check_int as check_int
    from .core.validation import check_real as check_real
    from .core.validation import check_speeds as check_speeds
    from .model import vehicles as vehicles  # the sourced vehicle presets, a namespace
    from .model.interface import AbstractVehicleModel as AbstractVehicleModel
    from .model.quarter_car import QuarterCar as QuarterCar
    from .model.vector_field import STATE_NAMES as STATE_NAMES
    from .model.vector_field import Forces as Forces
    from .model.vector_field import ModelArgs as ModelArgs
    from .model.vector_field import forces as forces
    from .model.vector_field import power_forms as power_forms
    from .model.vector_field import vector_field as vector_field
    from .model.vehicle import StaticDeflections as StaticDeflections
    from .model.vehicle import Vehicle as Vehicle
    from .numerics.batch import ChunkedMap as ChunkedMap
    from .numerics.batch import map_chunked as map_chunked
    from .numerics.batch import report_failures as report_failures
    from .numerics.simulate import SimulationResult as SimulationResult
    from .numerics.simulate import SolverError as SolverError
    from .numerics.simulate import initial_state as initial_state
    from .numerics.simulate import simulate as simulate
    from .numerics.solve import KinkTimes as KinkTimes
    from .numerics.solve import RoadTangents as RoadTangents
    from .numerics.solve import SolverOptions as SolverOptions
    from .numerics.solve import default_max_steps as default_max_steps
    from .numerics.solve import solve as solve
    from .numerics.solve import solve_with_tangents as solve_with_tangents
    from .numerics.solvers import RK4 as RK4
    from .plots.comfort import plot_comfort_vs_speed as plot_comfort_vs_speed
    from .plots.comfort import plot_vibration_histories as plot_vibration_histories
    from .plots.comfort import plot_weightings as plot_weightings
    from .plots.dynamics import plot_bifurcation as plot_bifurcation
    from .plots.dynamics import plot_motion_panel as plot_motion_panel
    from .plots.dynamics import plot_trajectory_panel as plot_trajectory_panel
    from .plots.profiles import plot_profiles as plot_profiles
    from .plots.sweep import plot_sweep_maps as plot_sweep_maps
    from .road import presets as presets  # the layout presets, a namespace
    from .road.abstract import AbstractRoad as AbstractRoad
    from .road.enveloping import AbstractEnveloping as AbstractEnveloping
    from .road.enveloping import MovingAverage as MovingAverage
    from .road.enveloping import TandemCam as TandemCam
    from .road.profiles import AbstractProfile as AbstractProfile
    from .road.profiles import FlatTop as FlatTop
    from .road.profiles import RoundTop as RoundTop
    from .road.profiles import RumbleBars as RumbleBars
    from .road.profiles import Sinusoidal as Sinusoidal
    from .road.profiles import Trapezoid as Trapezoid
    from .road.profiles import standard_profiles as standard_profiles
    from .road.roughness import Roughness as Roughness
    from .road.seed import HumpRoad as HumpRoad
    from .road.street import SpeedProfile as SpeedProfile
    from .road.street import Street as Street
    from .sweep.engine import SweepEngineError as SweepEngineError
    from .sweep.engine import SweepGrid as SweepGrid
    from .sweep.engine import SweepSettings as SweepSettings
    from .sweep.engine import SweepStoreBusyError as SweepStoreBusyError
    from .sweep.engine import SweepStoreError as SweepStoreError
    from .sweep.engine import SweepSummary as SweepSummary
    from .sweep.engine import load_sweep_config as load_sweep_config
    from .sweep.engine import open_sweep as open_sweep
    from .sweep.engine import run_sweep as run_sweep


def _public_names() -> dict[str, tuple[str, str]]:
    """name -> (module or subpackage, attribute or submodule), from the TYPE_CHECKING block."""
    tree = ast.parse(open(__file__, encoding="utf-8").read())
    block = next(node for node in tree.body if isinstance(node, ast.If)
                 and getattr(node.test, "id", None) == "TYPE_CHECKING")
    return {alias.asname or alias.name: ("." + node.module, alias.name)
            for node in block.body for alias in node.names}


_WHERE = _public_names()

__all__ = sorted(_WHERE)


def __getattr__(name: str):
    if name in _WHERE:
        module, attribute = _WHERE[name]
        value = importlib.import_module(module, __name__)
        if not hasattr(value, attribute):  # a submodule (`presets`, `vehicles`)
            importlib.import_module(f"{module}.{attribute}", __name__)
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
