"""Generate the site's pages that follow the code: API reference, command line, notebooks, nav.

Run by the `gen-files` plugin at every `mkdocs build` (see mkdocs.yml); nothing it writes is
stored in the repository. So a public name added to `jaxhump/__init__.py` or
`jaxhump/design/__init__.py`, a new subcommand, a new notebook or a new `docs/*.md` page appears in
the site without editing the docs.

- API: the public names of each package are its `__all__` where it has one, else those its
  `__init__.py` re-exports (`from ._x import y as y`, `from . import _x as x`). They are
  grouped into one page per defining module, titled by that module's docstring.
- Command line: the `--help` text of `jaxhump` and of each of its subcommands, as printed.
- Notebooks: `notebooks/*.ipynb` as stored (with their outputs), rendered by mkdocs-jupyter.
- Navigation: `SUMMARY.md` for the literate-nav plugin: home, getting started, command line,
  every other `docs/**/*.md` page, the notebooks, the API reference.
"""

from __future__ import annotations

import argparse
import ast
import contextlib
import functools
import importlib
import importlib.metadata
import io
import os
import sys
from dataclasses import dataclass, field
from pathlib import Path

import mkdocs_gen_files
from mkdocs.structure.files import InclusionLevel

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
PACKAGES = ("jaxhump", "jaxhump.design")
# Hand-written pages with a fixed place at the top of the navigation.
FIXED_PAGES = {"index.md": "Home", "getting-started.md": "Getting started",
               "guide.md": "User guide"}
NOTEBOOKS_PAGE = "notebooks.md"


# ----------------------------------------------------------------------- public names


@dataclass
class ApiPage:
    """One API page: the public names of one package defined in one of its modules."""

    package: str
    # dotted, e.g. "jaxhump.numerics.simulate"; the package itself for names defined there
    module: str
    slug: str
    title: str
    names: list[str] = field(default_factory=list)


def _module_file(package: str, module: str) -> Path | None:
    parts = module.split(".")
    base = ROOT.joinpath(*parts)
    for candidate in (base.with_suffix(".py"), base / "__init__.py"):
        if candidate.is_file():
            return candidate
    return None


def _docstring_title(path: Path | None, fallback: str) -> str:
    doc = ast.get_docstring(ast.parse(path.read_text())) if path else None
    if not doc:
        return fallback
    first = doc.strip().split("\n\n")[0].replace("\n", " ").strip()
    return first[:-1] if first.endswith(".") else first


@functools.cache
def _griffe_package(package: str):
    """The package as mkdocstrings sees it (same griffe extensions as in mkdocs.yml)."""
    import griffe

    sys.path.insert(0, str(DOCS))
    from griffe_extensions import ExampleSection, PublicNames

    extensions = griffe.load_extensions(ExampleSection(), PublicNames([package]))
    return griffe.load(package, search_paths=[str(ROOT)], extensions=extensions)


def public_names(package: str) -> list[tuple[str, str]]:
    """The public names of a package, each with the path of the object it is.

    The names are the package's `__all__` where it has one, else the names its `__init__.py`
    defines or imports from its own modules (`from ._x import y as y`).

    Args:
        package: "jaxhump" or "jaxhump.design".

    Returns:
        `(name, path)` pairs; `path` is the dotted path of the defining object, e.g.
        `("simulate", "jaxhump.numerics.simulate.simulate")` or
        `("presets", "jaxhump.road.presets")`.
    """
    loaded = _griffe_package(package)
    module = importlib.import_module(package)
    if hasattr(module, "__all__"):
        names = list(module.__all__)
    else:
        names = [
            name for name, member in loaded.members.items()
            if not name.startswith("_")
            and (member.target_path.startswith(package + ".") if member.is_alias
                 else not member.is_module)  # submodules are not re-exports
        ]
    out = []
    for name in names:
        member = loaded.members.get(name)
        if member is None:
            raise RuntimeError(f"{package}.{name} is public but griffe cannot find it")
        out.append((name, member.target_path if member.is_alias else member.path))
    return out


def api_pages(package: str) -> list[ApiPage]:
    """The API pages of one package, one per defining module, sorted by slug."""
    pages: dict[str, ApiPage] = {}
    for name, path in public_names(package):
        module = path if _module_file(package, path) else path.rsplit(".", 1)[0]
        leaf = module.rsplit(".", 1)[-1].lstrip("_") if module != package else "package"
        if leaf not in pages:
            title = _docstring_title(_module_file(package, module), f"{package}.{leaf}")
            pages[leaf] = ApiPage(package, module, leaf, title)
        pages[leaf].names.append(name)
    return [pages[k] for k in sorted(pages)]


def _summaries(package: str) -> dict[str, str]:
    """The first sentence of each public name's docstring, as mkdocstrings reads it."""
    import griffe

    loaded = _griffe_package(package)
    out = {}
    for name, _ in public_names(package):
        try:
            doc = loaded[name].docstring
        except (KeyError, griffe.AliasResolutionError):
            doc = None
        text = doc.value.strip().split("\n\n")[0].replace("\n", " ") if doc else ""
        out[name] = text.replace("|", "\\|")
    return out


def write_api() -> list[tuple[str, str]]:
    """Write api/index.md and one page per module; return their (label, path) for the nav."""
    nav: list[tuple[str, str]] = []
    index = ["# API reference", ""]
    index.append(
        "Every public name of the two packages, generated from their docstrings at each "
        "build. Speeds are km/h at this API, everything else SI; arrays are float64."
    )
    for package in PACKAGES:
        pages = api_pages(package)
        summaries = _summaries(package)
        pkg_title = _docstring_title(ROOT.joinpath(*package.split(".")) / "__init__.py", package)
        index += ["", f"## `{package}`", "", pkg_title + "."]
        for page in pages:
            path = f"api/{package}/{page.slug}.md"
            nav.append((f"{package}: {page.slug}", path))
            lines = [f"# `{package}`: {page.title}", ""]
            if page.module != package:
                lines += [f"Defined in `{page.module}`, imported from `{package}`.", ""]
            index += ["", f"### [{page.title}]({package}/{page.slug}.md)", ""]
            index += ["| name | summary |", "|---|---|"]
            for name in page.names:
                lines += [f"::: {package}.{name}", ""]
                index.append(f"| [`{package}.{name}`][{package}.{name}] | {summaries[name]} |")
            with mkdocs_gen_files.open(path, "w") as f:
                f.write("\n".join(lines))
    with mkdocs_gen_files.open("api/index.md", "w") as f:
        f.write("\n".join(index) + "\n")
    return nav


# ----------------------------------------------------------------------- command line


class _ParserFound(BaseException):
    """Raised from inside argparse to hand the entry point's parser out without running."""


def _entry_point():
    for ep in importlib.metadata.entry_points(group="console_scripts"):
        if ep.name == "jaxhump":
            return ep.load()
    return importlib.import_module("jaxhump.cli").main


def _run_help(main, argv: list[str]) -> str:
    out = io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(io.StringIO()):
        try:
            main(argv)
        except SystemExit:
            pass
    return out.getvalue().rstrip()


def _top_parser(main) -> argparse.ArgumentParser:
    """The parser that `main` builds, caught when it starts parsing."""
    original = argparse.ArgumentParser.parse_known_args

    def catch(self, *args, **kwargs):
        raise _ParserFound(self)

    argparse.ArgumentParser.parse_known_args = catch
    try:
        main(["--help"])
    except _ParserFound as found:
        return found.args[0]
    finally:
        argparse.ArgumentParser.parse_known_args = original
    raise RuntimeError("the jaxhump entry point did not parse its arguments with argparse")


def write_cli() -> None:
    os.environ["COLUMNS"] = "96"  # argparse wraps to the terminal width; fix it for the page
    main = _entry_point()
    parser = _top_parser(main)
    commands: list[str] = []
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            commands += list(action.choices)
    lines = [
        "# Command line",
        "",
        "The `jaxhump` command is installed with the package. Speeds are km/h, lengths m and "
        "times s. The help texts below are generated from the command itself at each build "
        "of this site, so they are those of the installed version.",
        "",
        "```text",
        "$ jaxhump --help",
        _run_help(main, ["--help"]),
        "```",
    ]
    for command in commands:
        lines += [
            "",
            f"## `jaxhump {command}`",
            "",
            "```text",
            f"$ jaxhump {command} --help",
            _run_help(main, [command, "--help"]),
            "```",
        ]
    with mkdocs_gen_files.open("cli.md", "w") as f:
        f.write("\n".join(lines) + "\n")


# ----------------------------------------------------------------------- notebooks, nav


def _notebook_title(path: Path) -> str:
    import nbformat

    nb = nbformat.read(path, as_version=4)
    for cell in nb.cells:
        if cell.cell_type == "markdown":
            for line in cell.source.splitlines():
                if line.startswith("# "):
                    return line[2:].strip()
    return path.stem


def write_notebooks() -> list[tuple[str, str]]:
    nav = []
    for path in sorted((ROOT / "notebooks").glob("*.ipynb")):
        target = f"notebooks/{path.name}"
        with mkdocs_gen_files.open(target, "wb") as f:
            f.write(path.read_bytes())
        mkdocs_gen_files.set_edit_path(target, f"../notebooks/{path.name}")
        nav.append((_notebook_title(path).split(":")[0], target))
    return nav


def _page_title(path: Path) -> str:
    for line in path.read_text().splitlines():
        if line.startswith("# "):
            return line[2:].strip().split(" (")[0]
    return path.stem.replace("-", " ").capitalize()


def _link(label: str, path: str) -> str:
    return f"[{label.replace('[', '(').replace(']', ')')}]({path})"


def write_nav(api_nav, notebook_nav) -> None:
    other = sorted(
        p.relative_to(DOCS).as_posix()
        for p in DOCS.rglob("*.md")
        if p.relative_to(DOCS).as_posix() not in {*FIXED_PAGES, NOTEBOOKS_PAGE}
        and not p.relative_to(DOCS).as_posix().startswith("api/")
    )
    lines = [f"* {_link(label, path)}" for path, label in FIXED_PAGES.items()]
    lines.append(f"* {_link('Command line', 'cli.md')}")
    lines.append("* Topics and reports")
    lines += [f"    * {_link(_page_title(DOCS / p), p)}" for p in other]
    lines.append("* Notebooks")
    lines.append(f"    * {_link('About the notebooks', NOTEBOOKS_PAGE)}")
    lines += [f"    * {_link(label, path)}" for label, path in notebook_nav]
    lines.append("* API reference")
    lines.append(f"    * {_link('All public names', 'api/index.md')}")
    lines += [f"    * {_link(label, path)}" for label, path in api_nav]
    with mkdocs_gen_files.open("SUMMARY.md", "w") as f:
        f.write("\n".join(lines) + "\n")
    # The nav file feeds literate-nav only; it is not a page of the site.
    summary = mkdocs_gen_files.FilesEditor.current().files.get_file_from_path("SUMMARY.md")
    summary.inclusion = InclusionLevel.EXCLUDED


write_nav(write_api(), write_notebooks())
write_cli()
