"""The design report: one self-contained HTML page that a person can open and send.

The page holds the street and the fleet, the design before and after, the requirements with
met / not met, the verdict and the figures. It needs nothing beside itself: the PNG figures are
embedded as `data:` URIs, the style sheet is inline, and its Content-Security-Policy forbids
every other resource (no scripts, no fonts, no links to fetch), so what a colleague sees is what
was written.
"""

from __future__ import annotations

import base64
import datetime as _dt
import html
import json
import math
import numbers
import os
import pathlib
import re
import struct
import tempfile
from collections.abc import Mapping, Sequence

import numpy as np

__all__ = ["write_report", "CSP", "REQUIRED_KEYS"]

#: The page's Content-Security-Policy: embedded images and the inline style sheet, nothing else.
CSP = "default-src 'none'; img-src data:; style-src 'unsafe-inline'"

#: The keys of the design dict the page needs (extra keys are shown at the end of the page).
REQUIRED_KEYS = ("problem", "initial", "optimised", "requirements", "verdict", "search",
                 "jaxhump_version")

_ROLES = {
    "comfort": ("\u2264", "at or below the target speed the ride stays under the threshold"),
    "deterrent": ("\u2265", "above the target speed the hump is felt at least this much"),
    "pass": ("\u2264", "the vehicle still crosses within the threshold at this speed"),
}
_PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
_CAPTIONS = {
    "metric_vs_speed": (
        "Each vehicle's metric against speed (exact model, dense speed grid) for the initial "
        "(dashed) and optimised (solid) designs. Horizontal lines: the thresholds; vertical "
        "line: the target speed; markers: each requirement at its speed, filled circle met, "
        "cross not met (open marker: the initial design)."),
    "profile": (
        "The hump profile of the initial and optimised designs, drawn to scale (equal axes) "
        "and, below, with the vertical scale exaggerated by the stated factor."),
    "search_history": "The design search: the objective and its terms against the step.",
}
_SUFFIX_UNITS = {"_mm": "mm", "_m": "m", "_kmh": "km/h", "_s": "s", "_g": "g", "_deg": "deg",
                 "_hz": "Hz", "_pct": "%"}
_STYLE = """
body { font-family: "DejaVu Sans", Arial, Helvetica, sans-serif; color: #1d1d1d;
       max-width: 62rem; margin: 1.5rem auto; padding: 0 1rem; line-height: 1.4; }
h1 { font-size: 1.6rem; margin-bottom: 0.2rem; }
h2 { font-size: 1.2rem; border-bottom: 1px solid #bbb; margin-top: 1.8rem; }
.meta { color: #555; margin-top: 0; }
table { border-collapse: collapse; margin: 0.6rem 0; }
th, td { border: 1px solid #bbb; padding: 0.25rem 0.55rem; text-align: left;
         vertical-align: top; }
th { background: #eee; }
ul.notes { font-size: 0.85em; color: #444; }
td.num { text-align: right; font-variant-numeric: tabular-nums; white-space: nowrap; }
td.met { background: #d9f2d9; color: #0b5d0b; font-weight: bold; white-space: nowrap; }
td.not-met { background: #f9d6d5; color: #8b0d08; font-weight: bold; white-space: nowrap; }
.verdict { padding: 0.7rem 1rem; border-radius: 4px; font-size: 1.05rem; }
.verdict.met { background: #d9f2d9; border: 2px solid #2e7d32; }
.verdict.not-met { background: #f9d6d5; border: 2px solid #c62828; }
figure { margin: 1.2rem 0; }
figure img { max-width: 100%; height: auto; border: 1px solid #ddd; }
figcaption { color: #333; font-size: 0.92rem; margin-top: 0.3rem; }
pre { background: #f4f4f4; padding: 0.6rem; overflow-x: auto; font-size: 0.85rem; }
"""


def write_report(path: str | os.PathLike, design: Mapping, figures: Mapping[str, str | os.PathLike],
                 *, created: _dt.datetime | None = None) -> pathlib.Path:
    """Write the design report: one self-contained HTML page.

    Everything is checked before anything is written; the page is written to a temporary file in
    the same folder and moved into place with `os.replace`, so `path` holds either the previous
    file or the whole new page, never a part.

    Args:
        path: the HTML file to write (its folder must exist).
        design: the design, as `design.json` holds it: `problem` (`street`, `target_kmh`,
            `fleet`), `initial` and `optimised` (`layout`, `units`), `requirements` (one dict per
            requirement: `vehicle, role, metric, unit, threshold, initial, optimised, at_kmh,
            met, met_initial`), `verdict` (`all_met`, `summary`), `search` (`steps`, `wall_s`,
            `converged`) and `jaxhump_version`. Other keys are listed at the end of the page.
        figures: `{name: PNG file}`, shown in this order. The names `metric_vs_speed`,
            `profile` and `search_history` get their own captions; other names are captioned
            by the name.
        created: the date printed on the page (default: now, UTC).

    Returns:
        The path of the page.

    Raises:
        ValueError: a key of `design` is missing or has a wrong type or value (the message
            names it), a figure file does not exist or is not a PNG, or the folder is missing.

    Example:
        >>> from jaxhump.design.report import write_report
        >>> req = {"vehicle": "van", "role": "comfort", "metric": "peak_g", "unit": "g",
        ...        "threshold": 0.3, "initial": 0.34, "optimised": 0.27, "at_kmh": 30.0,
        ...        "met": True, "met_initial": False}
        >>> design = {"problem": {"street": {"kind": "round-top", "spacing_m": 60.0},
        ...                       "target_kmh": 30.0, "fleet": []},
        ...           "initial": {"layout": {"spacing": 60.0}, "units": {"spacing": "m"}},
        ...           "optimised": {"layout": {"spacing": 45.0}, "units": {"spacing": "m"}},
        ...           "requirements": [req], "verdict": {"all_met": True, "summary": "Met."},
        ...           "search": {"steps": 10, "wall_s": 2.0, "converged": True},
        ...           "jaxhump_version": "0.1.0"}
        >>> write_report("report.html", design, {}).name
        'report.html'
    """
    path = pathlib.Path(os.fspath(path))
    if not path.parent.is_dir():
        raise ValueError(f"report path: the folder {str(path.parent)!r} does not exist")
    if path.is_dir():
        raise ValueError(f"report path: {str(path)!r} is a folder, expected an HTML file name")
    _check_design(design)
    images = _read_figures(figures)
    created = created or _dt.datetime.now(_dt.UTC)
    page = _page(design, images, created)
    _write_atomic(path, page)
    return path


# -- checks -----------------------------------------------------------------------------------

def _get(mapping, key, where):
    if not isinstance(mapping, Mapping):
        raise ValueError(f"design: {where or 'design'} must be a mapping (dict), "
                         f"got {type(mapping).__name__}")
    if key not in mapping:
        raise ValueError(f"design: missing key {_join(where, key)!r}")
    return mapping[key]


def _join(where, key):
    if isinstance(key, int):
        return f"{where}[{key}]"
    return f"{where}.{key}" if where else key


def _number(value, where, *, finite=True):
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValueError(f"design: {where} must be a number, got {value!r}")
    if finite and not math.isfinite(float(value)):
        raise ValueError(f"design: {where} = {value!r} must be a finite number")
    return float(value)


def _flag(value, where):
    if not isinstance(value, (bool, np.bool_)):
        raise ValueError(f"design: {where} must be true or false, got {value!r}")
    return value


def _text(value, where):
    if not isinstance(value, str):
        raise ValueError(f"design: {where} must be a string, got {value!r}")
    return value


def _role(value, where):
    if value not in _ROLES:
        raise ValueError(f"design: {where} = {value!r} is not one of {', '.join(_ROLES)}")
    return value


def _list(value, where):
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if isinstance(value, (str, bytes)) or not isinstance(value, Sequence):
        raise ValueError(f"design: {where} must be a list, got {type(value).__name__}")
    return value


def _check_design(design):
    if not isinstance(design, Mapping):
        raise ValueError(f"design: expected a mapping (dict), got {type(design).__name__}")
    for key in REQUIRED_KEYS:
        _get(design, key, "")
    problem = design["problem"]
    _get(problem, "street", "problem")
    if not isinstance(problem["street"], Mapping):
        raise ValueError("design: problem.street must be a mapping (dict)")
    _number(_get(problem, "target_kmh", "problem"), "problem.target_kmh")
    for i, member in enumerate(_list(_get(problem, "fleet", "problem"), "problem.fleet")):
        where = f"problem.fleet[{i}]"
        _text(_get(member, "vehicle", where), where + ".vehicle")
        _role(_get(member, "role", where), where + ".role")
        _text(_get(member, "metric", where), where + ".metric")
        _text(_get(member, "unit", where), where + ".unit")
        _number(_get(member, "threshold", where), where + ".threshold")
        speeds = _list(_get(member, "speeds_kmh", where), where + ".speeds_kmh")
        if len(speeds) != 2:
            raise ValueError(f"design: {where}.speeds_kmh must be [lo, hi], got {speeds!r}")
        for j, v in enumerate(speeds):
            _number(v, f"{where}.speeds_kmh[{j}]")
    for name in ("initial", "optimised"):
        for part in ("layout", "units"):
            table = _get(design[name], part, name)
            if not isinstance(table, Mapping):
                raise ValueError(f"design: {name}.{part} must be a mapping (dict)")
        for key, value in design[name]["layout"].items():
            _number(value, f"{name}.layout.{key}")
    for i, req in enumerate(_list(design["requirements"], "requirements")):
        where = f"requirements[{i}]"
        _text(_get(req, "vehicle", where), where + ".vehicle")
        _role(_get(req, "role", where), where + ".role")
        _text(_get(req, "metric", where), where + ".metric")
        _text(_get(req, "unit", where), where + ".unit")
        for key in ("threshold", "initial", "optimised", "at_kmh"):
            _number(_get(req, key, where), f"{where}.{key}")
        for key in ("met", "met_initial"):
            _flag(_get(req, key, where), f"{where}.{key}")
    verdict = design["verdict"]
    _flag(_get(verdict, "all_met", "verdict"), "verdict.all_met")
    _text(_get(verdict, "summary", "verdict"), "verdict.summary")
    search = design["search"]
    steps = _number(_get(search, "steps", "search"), "search.steps")
    if steps < 0 or steps != int(steps):
        raise ValueError(f"design: search.steps = {search['steps']!r} must be a whole number >= 0")
    _number(_get(search, "wall_s", "search"), "search.wall_s")
    _flag(_get(search, "converged", "search"), "search.converged")
    _text(design["jaxhump_version"], "jaxhump_version")


def _read_figures(figures):
    if not isinstance(figures, Mapping):
        raise ValueError(f"figures: expected a mapping {{name: PNG file}}, "
                         f"got {type(figures).__name__}")
    images = []
    for name, file in figures.items():
        if not isinstance(name, str) or not name:
            raise ValueError(f"figures: every name must be a non-empty string, got {name!r}")
        try:
            file = pathlib.Path(os.fspath(file))
        except TypeError:
            raise ValueError(f"figures[{name!r}]: expected a file path, got {file!r}") from None
        if not file.is_file():
            raise ValueError(f"figures[{name!r}]: the file {str(file)!r} does not exist")
        data = file.read_bytes()
        if not data.startswith(_PNG_SIGNATURE) or data[12:16] != b"IHDR":
            raise ValueError(f"figures[{name!r}]: the file {str(file)!r} is not a PNG image")
        width, height = struct.unpack(">II", data[16:24])
        images.append((name, data, width, height))
    return images


# -- the page ---------------------------------------------------------------------------------

def _e(value) -> str:
    return html.escape(str(value), quote=True)


def _fmt(value) -> str:
    """A number as people read it: 4 significant digits, no exponent between 1e-3 and 1e5."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        return str(value)
    x = float(value)
    if not math.isfinite(x):
        return str(x)
    if x == int(x) and abs(x) < 1e5:
        return str(int(x))
    if 1e-3 <= abs(x) < 1e5:
        return f"{x:.4g}"
    return f"{x:.3e}"


def _unit(unit: str) -> str:
    """The unit, escaped, with powers as superscripts (`m/s^1.75` -> m/s<sup>1.75</sup>)."""
    return re.sub(r"\^(-?[0-9.]+)", r"<sup>\1</sup>", _e(unit))


def _with_unit(value, unit) -> str:
    text = _e(_fmt(value))
    return f"{text}&nbsp;{_unit(unit)}" if unit else text


def _split_unit(key: str):
    """`spacing_m` -> ("spacing", "m"): the unit a key's suffix names, if any."""
    for suffix, unit in _SUFFIX_UNITS.items():
        if key.endswith(suffix) and len(key) > len(suffix):
            return key[: -len(suffix)], unit
    return key, ""


def _flatten(mapping, prefix=""):
    for key, value in mapping.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            yield from _flatten(value, name + ".")
        else:
            yield name, value


def _value_cell(value, unit="") -> str:
    if isinstance(value, numbers.Real) and not isinstance(value, bool):
        return f'<td class="num">{_with_unit(value, unit)}</td>'
    if isinstance(value, (list, tuple)):
        text = _e(", ".join(_fmt(v) for v in value))
        return f"<td>{text}&nbsp;{_unit(unit)}</td>" if unit else f"<td>{text}</td>"
    return f"<td>{_e(value)}</td>"


def _mark(met: bool) -> str:
    return ('<td class="met">\u2713 met</td>' if met
            else '<td class="not-met">\u2717 not met</td>')


def _street_section(problem) -> list[str]:
    street = problem["street"]
    rows = []
    for name, value in _flatten(street):
        label, unit = _split_unit(name)
        rows.append(f"<tr><th>{_e(label.replace('.', ' '))}</th>{_value_cell(value, unit)}</tr>")
    rows.append(f"<tr><th>target speed</th>{_value_cell(problem['target_kmh'], 'km/h')}</tr>")
    extra = {k: v for k, v in problem.items() if k not in ("street", "target_kmh", "fleet")}
    # A list of records (a fleet's vehicles with every field) stays in design.json.
    extra = {k: (f"{len(v)} (their fields in design.json)" if isinstance(v, list) and v
                 and all(isinstance(e, Mapping) for e in v) else v) for k, v in extra.items()}
    for name, value in _flatten(extra):
        label, unit = _split_unit(name)
        rows.append(f"<tr><th>{_e(label)}</th>{_value_cell(value, unit)}</tr>")
    out = ["<h2>The street</h2>", '<table id="street">', *rows, "</table>"]
    out += ["<h2>The fleet</h2>", '<table id="fleet">',
            "<thead><tr><th>vehicle</th><th>role</th><th>requirement</th><th>metric</th>"
            "<th>speeds</th></tr></thead>", "<tbody>"]
    for member in problem["fleet"]:
        sign, meaning = _ROLES[member["role"]]
        lo, hi = member["speeds_kmh"]
        out.append(
            f"<tr><td>{_e(member['vehicle'])}</td><td>{_e(member['role'])}</td>"
            f"<td>{_e(meaning)}: {_e(sign)} {_with_unit(member['threshold'], member['unit'])}</td>"
            f"<td>{_e(member['metric'])}</td>"
            f'<td class="num">{_e(_fmt(lo))}&ndash;{_e(_fmt(hi))}&nbsp;km/h</td></tr>')
    out += ["</tbody>", "</table>"]
    return out


def _design_section(design) -> list[str]:
    ini, opt = design["initial"], design["optimised"]
    names = list(dict.fromkeys([*ini["layout"], *opt["layout"]]))
    out = ["<h2>The design, before and after</h2>", '<table id="layout">',
           "<thead><tr><th>variable</th><th>initial</th><th>optimised</th><th>change</th>"
           "</tr></thead>", "<tbody>"]
    for name in names:
        unit = opt["units"].get(name) or ini["units"].get(name) or _split_unit(name)[1]
        a, b = ini["layout"].get(name), opt["layout"].get(name)
        cells = [f'<td class="num">{_with_unit(v, unit)}</td>' if v is not None
                 else "<td>&ndash;</td>" for v in (a, b)]
        change = (f'<td class="num">{_e(_signed(b - a))}&nbsp;{_unit(unit)}</td>'
                  if a is not None and b is not None else "<td>&ndash;</td>")
        out.append(f"<tr><th>{_e(name)}</th>{''.join(cells)}{change}</tr>")
    out += ["</tbody>", "</table>"]
    return out


def _signed(x: float) -> str:
    text = _fmt(x)
    return text if text.startswith("-") else "+" + text


_REQ_KEYS = {"vehicle", "role", "metric", "unit", "threshold", "initial", "optimised", "at_kmh",
             "met", "met_initial"}


def _requirements_section(design) -> list[str]:
    reqs = design["requirements"]
    notes = ["; ".join(f"{k}: {_fmt(v) if isinstance(v, numbers.Real) else v}"
                       for k, v in req.items() if k not in _REQ_KEYS) for req in reqs]
    street = design.get("street_constraints") or []
    n_met = sum(r["met"] for r in reqs)
    n_met_initial = sum(r["met_initial"] for r in reqs)
    counts = (f"Optimised design: {n_met} of {len(reqs)} fleet requirements met "
              f"(initial design: {n_met_initial} of {len(reqs)})")
    if street:
        counts += (f"; street constraints: {sum(bool(c['met']) for c in street)} of "
                   f"{len(street)} met (initial: "
                   f"{sum(bool(c['met_initial']) for c in street)} of {len(street)})")
    out = ["<h2>Requirements</h2>",
           f"<p>{_e(counts)}. Values from the exact model's verification.</p>",
           '<table id="requirements">',
           "<thead><tr><th>vehicle</th><th>role</th><th>metric</th><th>at speed</th>"
           '<th>requirement</th><th colspan="2">initial design</th>'
           '<th colspan="2">optimised design</th></tr></thead>', "<tbody>"]
    for req in reqs:
        sign, _ = _ROLES[req["role"]]
        unit = req["unit"]
        row_class = "met" if req["met"] else "not-met"
        out.append(
            f'<tr class="{row_class}"><td>{_e(req["vehicle"])}</td><td>{_e(req["role"])}</td>'
            f"<td>{_e(req['metric'])}</td>"
            f'<td class="num">{_with_unit(req["at_kmh"], "km/h")}</td>'
            f'<td class="num">{_e(sign)} {_with_unit(req["threshold"], unit)}</td>'
            f'<td class="num">{_with_unit(req["initial"], unit)}</td>{_mark(req["met_initial"])}'
            f'<td class="num">{_with_unit(req["optimised"], unit)}</td>{_mark(req["met"])}'
            "</tr>")
    out += ["</tbody>", "</table>"]
    if any(notes):
        # The search's own values (its constraint values, multipliers, ...) for each
        # requirement, out of the table so that it stays readable.
        out += ["<details><summary>more on each requirement (the search's values)</summary>",
                '<ul class="notes">',
                *(f"<li><strong>{_e(req['vehicle'])} {_e(req['role'])}</strong>: {_e(note)}</li>"
                  for req, note in zip(reqs, notes) if note),
                "</ul></details>"]
    if street:
        out += ['<table id="street-constraints">',
                "<thead><tr><th>street constraint</th><th>limit</th>"
                '<th colspan="2">initial design</th><th colspan="2">optimised design</th>'
                "</tr></thead>", "<tbody>"]
        for c in street:
            unit = c.get("unit", "")
            out.append(
                f'<tr class="{"met" if c["met"] else "not-met"}"><td>{_e(c["name"])}</td>'
                f'<td class="num">\u2264 {_with_unit(c["limit"], unit)}</td>'
                f'<td class="num">{_with_unit(c["initial"], unit)}</td>{_mark(c["met_initial"])}'
                f'<td class="num">{_with_unit(c["optimised"], unit)}</td>{_mark(c["met"])}</tr>')
        out += ["</tbody>", "</table>"]
    return out


def _verdict(design) -> str:
    verdict = design["verdict"]
    state = "met" if verdict["all_met"] else "not-met"
    head = "all requirements met" if verdict["all_met"] else "not all requirements met"
    return (f'<p class="verdict {state}" id="verdict"><strong>Verdict: {head}.</strong> '
            f"{_e(verdict['summary'])}</p>")


def _search_section(search) -> list[str]:
    rows = [f"<tr><th>steps</th>{_value_cell(search['steps'])}</tr>",
            f"<tr><th>wall time</th>{_value_cell(search['wall_s'], 's')}</tr>",
            f"<tr><th>converged</th><td>{'yes' if search['converged'] else 'no'}</td></tr>"]
    for name, value in _flatten({k: v for k, v in search.items()
                                 if k not in ("steps", "wall_s", "converged", "fronts")}):
        label, unit = _split_unit(name)
        rows.append(f"<tr><th>{_e(label)}</th>{_value_cell(value, unit)}</tr>")
    for front in search.get("fronts", []):  # the points themselves stay in design.json
        rows.append(f"<tr><th>front {_e(' / '.join(front['between']))}</th>"
                    f"<td>{len(front['points'])} designs (design.json)</td></tr>")
    return ["<h2>The search</h2>", '<table id="search">', *rows, "</table>"]


def _figures_section(images) -> list[str]:
    if not images:
        return []
    out = ["<h2>Figures</h2>"]
    for i, (name, data, width, height) in enumerate(images, start=1):
        caption = _CAPTIONS.get(name, name.replace("_", " ").capitalize() + ".")
        src = "data:image/png;base64," + base64.b64encode(data).decode("ascii")
        out.append(f'<figure id="figure-{_e(name)}"><img src="{src}" width="{width}" '
                   f'height="{height}" alt="{_e(name)}">'
                   f"<figcaption>Figure {i}. {_e(caption)}</figcaption></figure>")
    return out


def _extra_section(design) -> list[str]:
    extra = {k: v for k, v in design.items() if k not in REQUIRED_KEYS}
    if not extra:
        return []
    text = json.dumps(extra, indent=2, sort_keys=True, default=str, allow_nan=True)
    return ["<h2>Other recorded values</h2>", f'<pre id="extra">{_e(text)}</pre>']


def _page(design, images, created) -> str:
    problem = design["problem"]
    street = problem["street"]
    kind = street.get("kind") or street.get("profile") or "hump"
    if isinstance(kind, Mapping):
        kind = kind.get("kind", "hump")
    title = f"Hump design report: {kind}, target {_fmt(problem['target_kmh'])} km/h"
    from jaxhump import __version__ as writer_version

    version = f"jaxhump {design['jaxhump_version']}"
    if writer_version != design["jaxhump_version"]:
        version += f" (page written by jaxhump {writer_version})"
    stamp = created.astimezone(_dt.UTC).strftime("%Y-%m-%d %H:%M UTC")
    body = [f"<h1>{_e(title)}</h1>",
            f'<p class="meta">{_e(stamp)} &middot; computed with {_e(version)}</p>',
            _verdict(design), *_street_section(problem), *_design_section(design),
            *_requirements_section(design), *_search_section(design["search"]),
            *_figures_section(images), *_extra_section(design)]
    head = ['<meta charset="utf-8">',
            f'<meta http-equiv="Content-Security-Policy" content="{CSP}">',
            '<meta name="viewport" content="width=device-width, initial-scale=1">',
            f"<title>{_e(title)}</title>", f"<style>{_STYLE}</style>"]
    return ("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n" + "\n".join(head) + "\n</head>\n"
            "<body>\n" + "\n".join(body) + "\n</body>\n</html>\n")


def _write_atomic(path: pathlib.Path, text: str) -> None:
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, 0o644)  # mkstemp's 0o600 would keep a page meant to be sent private
        os.replace(tmp, path)
    except BaseException:
        pathlib.Path(tmp).unlink(missing_ok=True)
        raise
