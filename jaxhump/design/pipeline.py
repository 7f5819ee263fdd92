"""One design pipeline: a problem, one search, its exact verification, `design.json`, a report.

A design problem (`AbstractDesignProblem`) maps a vector of design variables, with bounds and
units, to a road, and says what makes a design good: the objective and constraints the
search minimises (`jaxhump.design.search`, an augmented Lagrangian around optax; a problem
without constraints is plain Adam) and the exact verification of a design through the public
simulation and comfort functions. `run_design` runs any of them the same way: checks first,
then the search, the verification of the initial and the optimised design, `design.json`
(one schema, below), the figures and the report page, all written together into one folder.

The seed-layout design (`DesignProblem`) and the street design (`StreetProblem`) are two
problems of it.

`design.json` holds, for every problem (keys may be added, none removed or renamed):

```
{"schema_version": int, "kind": "seed_layout" | "street",
 "problem": {"street": {...}, "target_kmh": float, "fleet": [{"vehicle", "role", "metric",
             "unit", "threshold", "speeds_kmh": [lo, hi]}], ...the problem's settings},
 "initial": {"layout": {name: value}, "units": {name: unit}, ...},
 "optimised": {"layout": {...}, "units": {...}, ...},
 "requirements": [{"vehicle", "role", "metric", "unit", "threshold", "initial", "optimised",
                   "at_kmh", "met", "met_initial", ...}],
 "verdict": {"all_met": bool, "all_met_initial": bool, "summary": str},
 "search": {"steps", "wall_s", "converged", "best_start", "best_step", "interrupted",
            "rejected_steps", "starts", ...},
 "verification": {"speeds_kmh": [...], "wall_s": float, "model": str, ...},
 "jaxhump_version": str}
```

and each problem adds its own keys (`street_design.STREET_SUMMARY_DOC` and
`seed_design.summarise` list them).
"""

from __future__ import annotations

import abc
import dataclasses
import importlib
import json
import time
from typing import TYPE_CHECKING, ClassVar

import numpy as np

import jaxhump
from jaxhump.core.interrupt import deferred

if TYPE_CHECKING:  # the search imports the problems, which import this module
    from .multistart import SearchResult

__all__ = ["AbstractDesignProblem", "Design", "SCHEMA_VERSION", "run_design"]

#: Version of the layout of `design.json`; raised when a key changes meaning or goes.
SCHEMA_VERSION = 2


class AbstractDesignProblem(abc.ABC):
    """What `run_design` asks of a design problem.

    The variables: `names` (in the design vector's order), `units`, `box` (bounds), `layout`
    and `vector` (vector to named values and back) and `road_for` (the road a design vector
    builds). The run: `check_run` refuses bad run options before any work, `objective` gives
    the search's objective, `verify` the exact verification of one design, `summarise` the
    problem's part of `design.json` and `draw` its figures.
    """

    #: "seed_layout" or "street": `design.json`'s `kind`.
    kind: ClassVar[str]
    #: The files of a run, written together into its folder.
    files: ClassVar[tuple[str, ...]]
    #: The `jaxhump.OutputSet` kind of the folder (what a later run may replace).
    output_kind: ClassVar[str]

    @property
    @abc.abstractmethod
    def names(self) -> tuple[str, ...]:
        """The design variables, in order."""

    @property
    @abc.abstractmethod
    def units(self) -> dict:
        """Unit of each design variable, by name."""

    @property
    @abc.abstractmethod
    def box(self) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper bounds of the design vector, shape `(n_vars,)` each."""

    @abc.abstractmethod
    def layout(self, x) -> dict:
        """Design vector to named values (Python floats)."""

    @abc.abstractmethod
    def vector(self, layout: dict) -> np.ndarray:
        """Named values to the design vector."""

    @abc.abstractmethod
    def road_for(self, x, *args, **kwargs):
        """The road design vector `x` builds (traceable)."""

    #: The module of `jaxhump.design` that holds the problem's run: its functions
    #: `check_run`, `verify_pair`, `summarise` and `draw`, which the methods below call (kept
    #: beside the problem's other run code, and imported only when a run starts).
    run_module: ClassVar[str]

    def _run_function(self, name: str):
        return getattr(importlib.import_module(f".{self.run_module}", __package__), name)

    def check_run(self, **options) -> dict:
        """Refuse bad run options by name (before any work); return what the run needs
        (the verification's speeds, ...)."""
        return self._run_function("check_run")(self, **options)

    @abc.abstractmethod
    def objective(self):
        """The search's objective (`value_and_grad`, `to_u`, ...; see `search`)."""

    def verify_pair(self, x0, x1, run: dict, *, progress: bool) -> tuple:
        """The exact verification of the initial and the optimised design vectors,
        `(before, after)`."""
        return self._run_function("verify_pair")(self, x0, x1, run, progress)

    def summarise(self, result: SearchResult, objective, before, after, run: dict) -> dict:
        """The problem's part of `design.json`: every key of the schema but
        `schema_version`, `kind`, `jaxhump_version` and `verification.wall_s`."""
        return self._run_function("summarise")(self, result, objective, before, after, run)

    def draw(self, result: SearchResult, objective, before, after, run: dict,
             summary: dict, path) -> dict:
        """Write the figures, `path(name)` giving each file's path; returns `{name: path}`
        of those the report shows, in order."""
        return self._run_function("draw")(self, result, objective, before, after, run,
                                          summary, path)

    def history_arrays(self, objective) -> dict:
        """Arrays `history.npz` holds beside the search history (default: the names)."""
        return {"names": np.array(self.names)}


@dataclasses.dataclass
class Design:
    """Everything a design run produced; `summary` is what `design.json` holds.

    An interrupted run (`complete` False) stored only its search history, under the partial
    name `history.partial.npz`; it has no verification (`before`, `after` None) and no
    summary (`{}`).
    """

    problem: AbstractDesignProblem
    result: SearchResult
    before: object
    after: object
    summary: dict
    files: list
    complete: bool = True


def run_design(problem: AbstractDesignProblem, out_dir, *, search_options: dict,
               run_options: dict, progress: bool = True,
               out_option: str = "out_dir") -> Design:
    """Search, verify, plot and report one design problem into `out_dir`.

    Every setting and the folder are checked before the search (`ValueError` naming the
    setting, or the folder and what is in the way). The files are written into a staging
    folder inside `out_dir` and moved into place together once all exist, replacing the
    files of an earlier design there (never files jaxhump did not write): the folder never
    mixes two runs, and a run that fails leaves it as it was. A run interrupted (Ctrl-C)
    in the search or the verification keeps the search's history only, as
    `history.partial.npz`, and returns a `Design` whose `complete` is False.

    Args:
        problem: the design problem.
        out_dir: the output folder (created with its parents).
        search_options: `jaxhump.design.search`'s keywords (`starts`, `steps`, `inner`,
            `learning_rate`, `screen`, `seed`).
        run_options: the problem's own run options (`check_run`).
        progress: show progress bars (on a terminal).
        out_option: how errors name the output folder (the command line's `--out`).
    """
    if not isinstance(problem, AbstractDesignProblem):
        raise TypeError(f"problem must be a design problem (jaxhump.design.DesignProblem, "
                        f"jaxhump.design.StreetProblem), got {type(problem).__name__}")
    from .multistart import check_search_options

    check_search_options(**search_options)
    run = problem.check_run(**run_options)
    outs = jaxhump.OutputSet(out_dir, problem.files, kind=problem.output_kind,
                             option=out_option)
    with outs:
        design = _run(problem, outs, search_options, run, progress)
    design.files = list(outs.files)
    return design


def _run(problem, outs, search_options, run, progress) -> Design:
    from .multistart import search
    from .report import write_report

    obj = problem.objective()
    result = search(problem, objective=obj, progress=progress, **search_options)
    with deferred():
        np.savez(outs.path("history.npz"), **result.history, **problem.history_arrays(obj))
    x0, x1 = result.initial_x, result.best_x
    t0 = time.perf_counter()
    try:
        if result.interrupted:
            raise KeyboardInterrupt
        before, after = problem.verify_pair(x0, x1, run, progress=progress)
    except KeyboardInterrupt:  # keep the finished search, under a partial name
        outs.mark_partial()
        return Design(problem=problem, result=result, before=None, after=None, summary={},
                      files=[], complete=False)
    wall_verify = time.perf_counter() - t0
    with deferred():  # verified: written whole
        summary = {"schema_version": SCHEMA_VERSION, "kind": problem.kind,
                   **problem.summarise(result, obj, before, after, run)}
        summary["verification"]["wall_s"] = float(wall_verify)
        summary["jaxhump_version"] = jaxhump.__version__
        outs.path("design.json").write_text(json.dumps(summary, indent=2))
        figures = problem.draw(result, obj, before, after, run, summary, outs.path)
        write_report(outs.path("report.html"), summary, figures)
    return Design(problem=problem, result=result, before=before, after=after,
                  summary=summary, files=[])
