"""The `jaxhump` command line: one subcommand per job.

Each subcommand lives in its own module, which provides `register(subparsers)` and
imports nothing heavy at module level: the parsers are built without JAX, diffrax or
matplotlib, so `jaxhump --help` and `jaxhump COMMAND --help` answer at once, and a
command imports what it needs when it runs. Commands of other packages (the design
package's `jaxhump optimize`) are found through the `jaxhump.commands` entry-point group,
so jaxhump never imports them by name.

Helpers for such commands are public here: `add_param_arguments`, `params_from_args`
(vehicle and road from `--params`, `--vehicle-preset`, `--vehicle`, `--road`),
`add_road_arguments`, `road_from_args` (a street of standard humps from `--profile`,
`--hump`, `--humps`, `--spacing`, `--positions`, `--enveloping`, `--slow-to`), `read_toml`
(a TOML file, with the same missing-file and bad-TOML messages) and `OutputSet` (output
files checked before any work, written as one set).
"""

from __future__ import annotations

import argparse
import importlib
import importlib.metadata
import os
import re
import signal
import sys
import traceback
import warnings
from pathlib import Path

from ..core.files import read_toml as read_toml
from .outputs import OutputSet as OutputSet
from .params import add_param_arguments as add_param_arguments
from .params import add_road_arguments as add_road_arguments
from .params import params_from_args as params_from_args
from .params import road_from_args as road_from_args

__all__ = ["main", "build_parser", "command_parsers", "add_param_arguments", "params_from_args",
           "add_road_arguments", "road_from_args", "read_toml", "OutputSet", "EXIT_OK",
           "EXIT_FAILURE", "EXIT_BAD_INPUT", "EXIT_CODES"]

EXIT_OK, EXIT_FAILURE, EXIT_BAD_INPUT, EXIT_INTERRUPTED = 0, 1, 2, 130

EXIT_CODES = (
    "exit status: 0 success; 1 the computation failed (solver failure, diverging objective, "
    "unreachable scheduler, unwritable disk); 2 bad input (an option, parameter or file "
    "refused before any work); 130 interrupted."
)

# The subcommands of jaxhump itself, in --help order, by the module that registers them.
_BUILTIN = ("jaxhump.cli.simulate", "jaxhump.cli.scan", "jaxhump.cli.comfort",
            "jaxhump.cli.sweep", "jaxhump.cli.vehicles")
ENTRY_POINT_GROUP = "jaxhump.commands"


def _plugin_commands():
    """`register(subparsers)` functions of the commands other installed packages provide.

    A command registers its parser with `subparsers.add_parser` and `set_defaults(func=run)`;
    `-q/--quiet` and the exit-code epilog are added to every command here. A command that
    cannot be loaded (a broken installation) is left out with a warning, not a crash.
    """
    registers = []
    for ep in sorted(importlib.metadata.entry_points(group=ENTRY_POINT_GROUP),
                     key=lambda ep: ep.name):
        try:
            registers.append(ep.load())
        except Exception as err:  # noqa: BLE001  (any import error of another package)
            print(f"jaxhump: warning: command {ep.name!r} ({ep.value}) could not be loaded: "
                  f"{type(err).__name__}: {err}", file=sys.stderr)
    return registers


class _Parser(argparse.ArgumentParser):
    """An argument parser whose usage errors are one line, as every other error is."""

    def error(self, message: str):
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of every command, built without importing JAX."""
    from .. import __version__

    parser = _Parser(
        prog="jaxhump",
        description="Simulate, scan, rate and design consecutive speed-control humps. "
        "Speeds are in km/h, lengths in m, times in s.",
        epilog=EXIT_CODES,
    )
    parser.add_argument("--version", action="version", version=f"jaxhump {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    registers = [importlib.import_module(m).register for m in _BUILTIN] + _plugin_commands()
    for register in registers:
        register(sub)
    for command in sub.choices.values():
        command.add_argument("-q", "--quiet", action="store_true",
                             help="no progress bars and no messages besides the results "
                             "and errors")
        if command.epilog is None:
            command.epilog = EXIT_CODES
    return parser


def command_parsers(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    """The parser of each command of `build_parser()`, by command name."""
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(sub.choices)


# Python keywords that library messages name, and that commands offer as options.
_KEYWORDS = {"rtol", "atol", "dt"}


def _in_option_names(message: str, parser: argparse.ArgumentParser | None) -> str:
    """A library message with the keywords it names spelled as the command's options.

    `raise max_steps or pass on_failure='nan'` becomes `raise --max-steps or pass
    --on-failure nan` where the command has those options; other words are left alone.
    """
    if parser is None:
        return message
    for action in parser._actions:
        long = [s for s in action.option_strings if s.startswith("--")]
        if not long or not ("_" in action.dest or action.dest in _KEYWORDS):
            continue
        flag = long[0]
        message = re.sub(rf"\b{action.dest}\s*=\s*'([^']*)'", rf"{flag} \1", message)
        message = re.sub(rf"(?<![\w-]){action.dest}\b", flag, message)
    return message


def _raised_by_us(err: BaseException) -> bool:
    """Whether the innermost frame of the exception is jaxhump's or a command package's.

    A `ValueError` or `TypeError` that our checks raise is bad input; one raised deep
    inside a library is a bug, shown with its traceback.
    """
    frames = traceback.extract_tb(err.__traceback__)
    if not frames:
        return True
    packages = {"jaxhump"} | {ep.value.split(":")[0].split(".")[0]
                              for ep in importlib.metadata.entry_points(group=ENTRY_POINT_GROUP)}
    dirs = [str(Path(sys.modules[p].__file__).resolve().parent) for p in packages
            if getattr(sys.modules.get(p), "__file__", None)]
    last = str(Path(frames[-1].filename).resolve())
    return any(last.startswith(d + "/") for d in dirs)


def _loaded(name: str):
    """jaxhump's public class `name` if its module is already imported, else None.

    An exception of a module that was never imported cannot be the one raised, so the
    handler classifies errors without importing JAX for it.
    """
    from .. import _WHERE

    if name not in _WHERE:
        return None
    module, attribute = _WHERE[name]
    return getattr(sys.modules.get(f"jaxhump{module}"), attribute, None)


def _classify(err: BaseException) -> int | None:
    """Exit status of an expected failure, or None for an unexpected exception."""
    # A store another run holds, or a scheduler out of reach, is a failure; a store made for
    # other inputs (any other SweepStoreError) is bad input. Subclasses come first.
    for name, status in (("SolverError", EXIT_FAILURE), ("SweepEngineError", EXIT_FAILURE),
                         ("SweepStoreBusyError", EXIT_FAILURE),
                         ("SweepStoreError", EXIT_BAD_INPUT)):
        cls = _loaded(name)
        if cls is not None and isinstance(err, cls):
            return status
    if isinstance(err, FileNotFoundError):
        return EXIT_BAD_INPUT
    if isinstance(err, (FloatingPointError, MemoryError, OSError)):
        return EXIT_FAILURE
    if isinstance(err, (ValueError, TypeError)) and _raised_by_us(err):
        return EXIT_BAD_INPUT
    return None


def _one_line(err: BaseException) -> str:
    text = str(err) or type(err).__name__
    if isinstance(err, OSError) and err.filename and str(err.filename) not in text:
        text = f"{text}: {err.filename}"
    return "; ".join(line.strip() for line in text.splitlines() if line.strip())


def _install_sigint_handler(command: str):
    """The first Ctrl-C stops the work and keeps what finished; a second one ends at once.

    Returns the handler it replaced (None when it could not install one: not the main
    thread, or a non-default handler already there) and the list the signals heard are
    appended to.
    """
    import threading

    from ..core import interrupt

    heard: list = []
    if threading.current_thread() is not threading.main_thread():
        return None, heard
    previous = signal.getsignal(signal.SIGINT)
    if previous is not signal.default_int_handler:
        return None, heard

    def on_sigint(signum, frame):
        if heard:  # the run is writing what it finished: stop without it
            print(f"jaxhump {command}: interrupted again: stopped at once (a later run in "
                  f"the same folder tidies up)", file=sys.stderr, flush=True)
            os._exit(EXIT_INTERRUPTED)
        heard.append(signum)
        interrupt.request()
        if not interrupt.deferring():  # else the results being written are finished first
            raise KeyboardInterrupt

    signal.signal(signal.SIGINT, on_sigint)
    return previous, heard


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns the exit status (see `EXIT_CODES`).

    Example:
        >>> from jaxhump.cli import main
        >>> main(["simulate", "--speed", "-5"])  # doctest: +SKIP
        jaxhump simulate: error: --speed = -5 km/h is outside the accepted range (0, inf)
        2
    """
    parser = build_parser()
    args = parser.parse_args(argv)
    command = command_parsers(parser).get(args.command)
    from ..core import interrupt
    from ..core.progress import set_quiet

    set_quiet(args.quiet)
    interrupt.set_responsive(True)  # Ctrl-C heard while a computation runs
    handler, heard = _install_sigint_handler(args.command)
    try:
        with warnings.catch_warnings():
            # An interrupted command says what it kept in its own words.
            warnings.filterwarnings("ignore", message=r".* interrupted: returning the")
            status = int(args.func(args) or 0)
    except KeyboardInterrupt:
        print(f"jaxhump {args.command}: interrupted before any result was finished; "
              f"nothing was written", file=sys.stderr)
        status = EXIT_INTERRUPTED
    except Exception as err:  # noqa: BLE001  (sorted below: expected, or a bug to report)
        status = _classify(err)
        if status is None:
            traceback.print_exc()
            print(f"jaxhump {args.command}: unexpected {type(err).__name__} (a bug in jaxhump, "
                  f"not in your input): please report it with the command line above",
                  file=sys.stderr)
            status = EXIT_FAILURE
        else:
            print(f"jaxhump {args.command}: error: "
                  f"{_in_option_names(_one_line(err), command)}", file=sys.stderr)
    finally:
        interrupt.set_responsive(False)
        if handler is not None:
            signal.signal(signal.SIGINT, handler)
    if status == EXIT_OK and heard:
        print(f"jaxhump {args.command}: Ctrl-C came too late to stop the run; its results "
              f"are complete", file=sys.stderr)
    if status == EXIT_INTERRUPTED and (heard or interrupt.abandoned()):
        # A computation left running in the background, or XLA interrupted inside one of
        # its callbacks, can hold or crash the interpreter's shutdown: what finished is
        # written, so the process ends here.
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(status)
    return status

