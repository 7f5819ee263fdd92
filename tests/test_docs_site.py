"""The documentation site builds in strict mode and documents what the code exports.

One strict `mkdocs build` into a temporary folder (any warning fails it: a broken link, an
unresolved API reference, a page left out of the navigation, a README section that moved),
then checks on the built HTML: every public name of `jaxhump` and `jaxhump.design` has an entry in
the API pages, every `docs/**/*.md` page is in the navigation, the home page carries the
README's introduction, and each notebook page shows the figures stored in the notebook.
"""

from __future__ import annotations

import ast
import html
import importlib
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

for _module in ("mkdocs", "material", "mkdocstrings_handlers.python", "mkdocs_gen_files",
                "mkdocs_literate_nav", "mkdocs_include_markdown_plugin", "mkdocs_jupyter"):
    pytest.importorskip(_module, reason=f"{_module} is not installed (pip install -e .[docs])")

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("jaxhump", "jaxhump.design")


@pytest.fixture(scope="module")
def site(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("site")
    env = dict(os.environ, DISABLE_MKDOCS_2_WARNING="true", NO_MKDOCS_2_WARNING="1")
    proc = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(out),
         "--config-file", str(ROOT / "mkdocs.yml")],
        cwd=ROOT, env=env, capture_output=True, text=True, timeout=600,
    )
    problems = [line for line in proc.stderr.splitlines() if "WARNING" in line or "ERROR" in line]
    assert proc.returncode == 0, "strict build failed:\n" + "\n".join(problems or [proc.stderr])
    return out


def _public_names(package: str) -> list[str]:
    """The package's `__all__` where it has one, else the public names its `__init__.py`
    binds at top level (not by `import x` of a dependency)."""
    module = importlib.import_module(package)
    if hasattr(module, "__all__"):
        return list(module.__all__)
    tree = ast.parse((ROOT.joinpath(*package.split(".")) / "__init__.py").read_text())
    names: list[str] = []
    for node in tree.body:
        if isinstance(node, ast.ImportFrom):
            if node.level == 0 and not (node.module or "").startswith(package):
                continue
            names += [a.asname or a.name for a in node.names]
        elif isinstance(node, (ast.FunctionDef, ast.ClassDef)):
            names.append(node.name)
        elif isinstance(node, ast.Assign):
            names += [t.id for t in node.targets if isinstance(t, ast.Name)]
    return [n for n in names if not n.startswith("_")]


def _text(path: Path) -> str:
    """The visible text of a built page, whitespace collapsed."""
    page = path.read_text()
    page = re.sub(r"<(script|style)\b.*?</\1>", " ", page, flags=re.S)
    return " ".join(html.unescape(re.sub(r"<[^>]+>", " ", page)).split())


def _url(page: str) -> str:
    """The directory URL MkDocs gives the source page `page` (relative to docs/)."""
    stem = page.rsplit(".", 1)[0]
    if stem == "index":
        return "."
    return (stem[: -len("/index")] if stem.endswith("/index") else stem) + "/"


@pytest.mark.parametrize("package", PACKAGES)
def test_every_public_name_has_an_api_entry(site, package):
    names = _public_names(package)
    assert names, f"no public names found in {package}"
    module = importlib.import_module(package)
    missing_at_runtime = [n for n in names if not hasattr(module, n)]
    assert not missing_at_runtime, f"{package} does not define {missing_at_runtime}"
    api_html = "".join(p.read_text() for p in (site / "api" / package).rglob("index.html"))
    undocumented = [n for n in names if f'id="{package}.{n}"' not in api_html]
    assert not undocumented, f"no API entry for {package}.{undocumented}"


def test_every_docs_page_is_in_the_navigation(site):
    home = (site / "index.html").read_text()
    nav_links = set(re.findall(r'href="([^"#]*)" class="md-nav__link', home))
    pages = sorted(p.relative_to(ROOT / "docs").as_posix() for p in (ROOT / "docs").rglob("*.md"))
    assert "index.md" in pages and "getting-started.md" in pages
    for page in pages:
        assert (site / _url(page) / "index.html").is_file(), f"{page} was not built"
    missing = [p for p in pages if _url(p) not in nav_links]
    assert not missing, f"pages missing from the navigation: {missing}"
    for extra in ("cli/", "api/", *(f"notebooks/{p.stem}/"
                                    for p in (ROOT / "notebooks").glob("*.ipynb"))):
        assert extra in nav_links, f"{extra} missing from the navigation"


def test_home_page_is_the_readme_introduction(site):
    readme = (ROOT / "README.md").read_text().split("## Ten lines of Python")[0]
    paragraphs = [p for p in readme.split("\n\n") if p and not p.startswith(("#", "```"))]
    first = " ".join(paragraphs[0].replace("`", "").split())
    assert first[:80] in _text(site / "index.html")


def test_cli_page_shows_every_command(site):
    text = (site / "cli" / "index.html").read_text()
    commands = re.findall(r"<h2 id=\"jaxhump-([\w-]+)\"", text)
    assert commands, "the command-line page lists no subcommand"
    for command in commands:
        assert f"usage: jaxhump {command}" in html.unescape(text), command


@pytest.mark.parametrize("notebook", sorted((ROOT / "notebooks").glob("*.ipynb")),
                         ids=lambda p: p.stem)
def test_notebook_pages_show_their_figures(site, notebook):
    stored = json.loads(notebook.read_text())
    n_images = sum("image/png" in out.get("data", {})
                   for cell in stored["cells"] if cell["cell_type"] == "code"
                   for out in cell.get("outputs", []))
    assert n_images > 0, f"{notebook.name} is stored without figures: execute it again"
    page = (site / "notebooks" / notebook.stem / "index.html").read_text()
    shown = len(re.findall(r'<img[^>]*src="data:image/png;base64,', page))
    assert shown == n_images
