"""jaxhump.design: gradient-based design of speed-control hump layouts.

Built on jaxhump's public names, two problems: a street of standard humps (round-top, sinusoidal,
flat-top, trapezoid: height, length, ramps, plateau, spacing) for a fleet of real vehicles
with comfort, deterrent and pass requirements (`StreetProblem`, `design_street`), and the
seed's periodic trapezoid (hump period width, duty ratio, optionally height) tuned so that
the band of bad vibration leaves the legal speed range (`DesignProblem`, `design`). Both
are searched with optax through gradients of the simulation and verified by dense scans of
the exact model, both through one pipeline (`run_design`). Its command, `jaxhump optimize`,
is registered through the `jaxhump.commands` entry point (`jaxhump.design.cli:register`).

The public names are loaded on first use (PEP 562), so the command's `--help` needs no JAX.
"""

import importlib

import jaxhump  # noqa: F401  (switches on float64 before anything is traced)
from jaxhump.core.lazy import submodules

# Every public name, by the module that defines it.
_EXPORTS = {
    ".seed_design": ("DesignReport", "design", "objective_map"),
    ".seed_objective": ("Objective",),
    ".seed_problem": ("VARIABLES", "DesignProblem", "from_box", "to_box"),
    ".multistart": ("SearchResult", "search", "start_points", "screen_designs", "rank",
                    "street_search", "StreetSearch"),
    ".seed_verify": ("Verification", "largest_lyapunov", "scan_metric", "verify"),
    ".street": ("PROFILE_KINDS", "STREET_METRICS", "Requirement", "StreetProblem",
                 "default_fleet", "fleet_for", "iso_threshold"),
    ".street_objective": ("StreetObjective",),
    ".street_verify": ("StreetVerification", "verification_speeds", "verify_street"),
    ".street_design": ("StreetDesign", "design_street"),
    ".pipeline": ("AbstractDesignProblem", "Design", "run_design"),
}
_WHERE = {name: module for module, names in _EXPORTS.items() for name in names}

__all__ = sorted(_WHERE)


_submodule = submodules(__name__)


def __getattr__(name: str):
    if name not in _WHERE:
        return _submodule(name)  # a module of the package, as eager imports had bound it
    value = getattr(importlib.import_module(_WHERE[name], __name__), name)
    globals()[name] = value  # later look-ups are plain attribute reads
    return value


def __dir__():
    return sorted({*globals(), *__all__})
