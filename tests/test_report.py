"""The design report: the page's content, escaping, atomic writing and errors, its figures,
and the page rendered in a real browser (headless Chromium).

The design dict here is made up (it follows `design.json`'s schema, it is no result); the
figures are drawn from it by the report's own plotting functions.
"""

import base64
import copy
import hashlib
import html.parser
import json
import os
import shutil
import struct
import subprocess
import sys

import numpy as np
import pytest

from jaxhump.design.plots import (
    _fleet_figure,
    _profile_figure,
    plot_fleet_metric,
    plot_profile_to_scale,
)
from jaxhump.design.report import CSP, write_report

G_UNIT = "g"
METRIC = "peak seat acceleration"


def _fake_metric(k, v, design):
    """Made-up metric of vehicle number `k` at speeds `v` (km/h), initial or optimised."""
    return (1.6 if design == "initial" else 1.0) * (0.2 + 0.05 * k) * (np.asarray(v) / 30.0) ** 2


def _fake_design():
    def req(k, vehicle, role, threshold, at):
        above = role == "deterrent"
        ok = (lambda v: v >= threshold) if above else (lambda v: v <= threshold)
        initial, optimised = (round(float(_fake_metric(k, at, d)), 3)
                              for d in ("initial", "optimised"))
        return {"vehicle": vehicle, "role": role, "metric": METRIC, "unit": G_UNIT,
                "threshold": threshold, "initial": initial, "optimised": optimised,
                "at_kmh": at, "met": ok(optimised), "met_initial": ok(initial)}

    return {
        "problem": {
            "street": {"profile": {"kind": "round-top", "height_m": 0.075, "length_m": 3.7},
                       "n_humps": 5, "spacing_m": 60.0},
            "target_kmh": 30.0,
            "fleet": [
                {"vehicle": "small_car", "role": "comfort", "metric": METRIC, "unit": G_UNIT,
                 "threshold": 0.3, "speeds_kmh": [10.0, 30.0]},
                {"vehicle": "mid_size_car", "role": "deterrent", "metric": METRIC,
                 "unit": G_UNIT, "threshold": 0.5, "speeds_kmh": [45.0, 45.0]},
                {"vehicle": "van", "role": "pass", "metric": METRIC, "unit": G_UNIT,
                 "threshold": 0.4, "speeds_kmh": [10.0, 40.0]},
            ],
        },
        "initial": {"layout": {"height": 0.075, "length": 3.7, "spacing": 60.0},
                    "units": {"height": "m", "length": "m", "spacing": "m"}},
        "optimised": {"layout": {"height": 0.082, "length": 4.1, "spacing": 48.5},
                      "units": {"height": "m", "length": "m", "spacing": "m"}},
        "requirements": [
            req(0, "small_car", "comfort", 0.3, 30.0),
            req(1, "mid_size_car", "deterrent", 0.5, 45.0),
            req(2, "van", "pass", 0.4, 35.0),
        ],
        "verdict": {"all_met": False,
                    "summary": "2 of 3 requirements met; the van exceeds 0.4 g at 35 km/h."},
        "search": {"steps": 40, "wall_s": 123.4, "converged": True},
        "jaxhump_version": "0.0.0",
        "schema_version": 2,
    }


def _fake_curves(design):
    v = np.linspace(10.0, 50.0, 41)
    curves = {}
    for k, member in enumerate(design["problem"]["fleet"]):
        curves[member["vehicle"]] = {"speeds_kmh": v, "initial": _fake_metric(k, v, "initial"),
                                     "optimised": _fake_metric(k, v, "optimised"),
                                     "metric": METRIC, "unit": G_UNIT}
    return curves


def _fake_profiles():
    x = np.linspace(-0.5, 4.6, 400)

    def round_top(h, length):
        r = (length**2 / 4 + h**2) / (2 * h)
        u = x - length / 2
        return np.where(np.abs(u) < length / 2, np.sqrt(np.maximum(r**2 - u**2, 0)) - (r - h), 0)

    return {"initial: round-top 75 mm x 3.7 m": (x, round_top(0.075, 3.7)),
            "optimised: round-top 82 mm x 4.1 m": (x, round_top(0.082, 4.1))}


@pytest.fixture(scope="module")
def sample(tmp_path_factory):
    """A report written from the fake design and figures drawn by the plotting functions."""
    folder = tmp_path_factory.mktemp("report")
    design = _fake_design()
    figures = {
        "metric_vs_speed": plot_fleet_metric(_fake_curves(design), design["requirements"],
                                             design["problem"]["target_kmh"],
                                             folder / "metric_vs_speed.png"),
        "profile": plot_profile_to_scale(_fake_profiles(), folder / "profile.png"),
    }
    page = write_report(folder / "report.html", design, figures)
    return folder, design, figures, page


class _Page(html.parser.HTMLParser):
    """The parts of a page the tests look at: tags with their attributes, the requirements
    table's rows (cells' text and classes) and all text."""

    def __init__(self):
        super().__init__()
        self.tags, self.text, self.rows = [], [], []
        self._table, self._in_body, self._cell = None, False, None

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        self.tags.append((tag, attrs))
        if tag == "table":
            self._table = attrs.get("id")
        elif tag == "tbody":
            self._in_body = True
        elif tag == "tr" and self._table == "requirements" and self._in_body:
            self.rows.append({"class": attrs.get("class"), "cells": []})
        elif tag == "td" and self.rows and self._table == "requirements" and self._in_body:
            self._cell = {"class": attrs.get("class"), "text": ""}
            self.rows[-1]["cells"].append(self._cell)

    def handle_endtag(self, tag):
        if tag == "table":
            self._table, self._in_body = None, False
        elif tag == "td":
            self._cell = None

    def handle_data(self, data):
        self.text.append(data)
        if self._cell is not None:
            self._cell["text"] += data


def _parse(path):
    page = _Page()
    page.feed(path.read_text(encoding="utf-8"))
    page.close()
    return page


def _png_size(path):
    data = path.read_bytes()
    return struct.unpack(">II", data[16:24])


# -- the page -----------------------------------------------------------------------------------

def test_page_structure(sample):
    folder, design, figures, path = sample
    page = _parse(path)
    names = [t for t, _ in page.tags]
    # self-contained: no scripts, links, frames, and every image an embedded copy of its file
    assert not {"script", "link", "iframe", "object", "embed"} & set(names)
    meta = [a for t, a in page.tags if t == "meta" and a.get("http-equiv")]
    assert meta == [{"http-equiv": "Content-Security-Policy", "content": CSP}]
    imgs = [a for t, a in page.tags if t == "img"]
    assert len(imgs) == len(figures)
    for attrs, file in zip(imgs, figures.values()):
        prefix = "data:image/png;base64,"
        assert attrs["src"].startswith(prefix)
        assert base64.b64decode(attrs["src"][len(prefix):]) == file.read_bytes()
        assert (int(attrs["width"]), int(attrs["height"])) == _png_size(file)
    assert all("href" not in a and a.get("src", "data:").startswith("data:")
               for _, a in page.tags)
    assert names.count("figcaption") == len(figures)
    # the requirements table: one row per requirement, met / not met in class and words
    assert len(page.rows) == len(design["requirements"])
    for row, req in zip(page.rows, design["requirements"]):
        texts = [c["text"] for c in row["cells"]]
        assert texts[0] == req["vehicle"] and texts[1] == req["role"]
        marks = [c for c in row["cells"] if c["class"] in ("met", "not-met")]
        assert [m["class"] for m in marks] == [
            "met" if req["met_initial"] else "not-met", "met" if req["met"] else "not-met"]
        assert [m["text"] for m in marks] == [
            "\u2713 met" if ok else "\u2717 not met" for ok in (req["met_initial"], req["met"])]
        assert f"{req['threshold']:g}\xa0{req['unit']}" in " ".join(texts)
        assert f"{req['optimised']:g}\xa0{req['unit']}" in texts
    text = "".join(page.text)
    assert design["verdict"]["summary"] in text
    assert [r["met"] for r in design["requirements"]] == [True, True, False]
    assert [r["met_initial"] for r in design["requirements"]] == [False, True, False]
    assert "not all requirements met" in text and "2 of 3 requirements met" in text
    assert "jaxhump 0.0.0" in text and "spacing" in text and "round-top" in text
    assert '"schema_version": 2' in text  # extra keys are shown, not dropped
    # the layout before and after, with units
    assert "0.075\xa0m" in text and "0.082\xa0m" in text and "-11.5\xa0m" in text


def test_text_is_escaped(tmp_path):
    design = _fake_design()
    nasty = '<script>alert("x")</script> & <b>co</b>'
    design["requirements"][0]["vehicle"] = nasty
    design["verdict"]["summary"] = nasty
    design["problem"]["street"]["profile"]["kind"] = nasty
    design["requirements"][0]["unit"] = "m/s^1.75 <i>"
    path = write_report(tmp_path / "r.html", design, {})
    raw = path.read_text(encoding="utf-8")
    assert "<script" not in raw and "<b>" not in raw and "<i>" not in raw
    page = _parse(path)
    assert not {"script", "b", "i"} & {t for t, _ in page.tags}
    assert page.rows[0]["cells"][0]["text"] == nasty  # shown as written, as text
    assert nasty in "".join(page.text)
    assert "m/s<sup>1.75</sup>" in raw  # powers become superscripts, after escaping


def test_extra_keys_are_shown(tmp_path):
    design = _fake_design()
    design["problem"]["street"]["speed_profile"] = {"braking_ms2": 1.5, "notes": ["a", "b"]}
    design["problem"]["street"]["envelope_length_m"] = float("nan")
    design["requirements"][0]["label"] = "a little uncomfortable"
    design["search"]["starts"] = 3
    text = "".join(_parse(write_report(tmp_path / "r.html", design, {})).text)
    for shown in ("speed_profile braking_ms2", "1.5", "envelope_length", "nan\xa0m",
                  "label: a little uncomfortable", "starts", '"schema_version": 2'):
        assert shown in text, shown


def test_write_is_atomic(tmp_path, sample):
    _, design, figures, _ = sample
    target = tmp_path / "report.html"
    target.write_text("the previous report")
    bad = tmp_path / "profile.png"
    bad.write_text("not a picture")
    with pytest.raises(ValueError, match=r"figures\['profile'\].*profile\.png.*not a PNG"):
        write_report(target, design, {**figures, "profile": bad})
    assert target.read_text() == "the previous report"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["profile.png", "report.html"]
    # a successful write replaces it whole and leaves no temporary file behind
    write_report(target, design, figures)
    assert target.read_text(encoding="utf-8").startswith("<!DOCTYPE html>")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["profile.png", "report.html"]
    assert target.stat().st_mode & 0o777 == 0o644


def test_bad_input_is_refused_by_name(tmp_path, sample):
    _, design, figures, _ = sample

    def refused(match, design=design, figures=figures, path=tmp_path / "r.html"):
        with pytest.raises(ValueError, match=match):
            write_report(path, design, figures)
        assert not (tmp_path / "r.html").exists()

    refused(r"figures\['profile'\]: the file '.*nowhere\.png' does not exist",
            figures={"profile": tmp_path / "nowhere.png"})
    refused(r"the folder '.*missing' does not exist", path=tmp_path / "missing" / "r.html")
    for mutate, match in [
        (lambda d: d.pop("verdict"), r"missing key 'verdict'"),
        (lambda d: d["requirements"][1].pop("threshold"),
         r"missing key 'requirements\[1\]\.threshold'"),
        (lambda d: d["requirements"][0].update(met="yes"),
         r"requirements\[0\]\.met must be true or false, got 'yes'"),
        (lambda d: d["requirements"][2].update(role="bus"),
         r"requirements\[2\]\.role = 'bus' is not one of comfort, deterrent, pass"),
        (lambda d: d["requirements"][0].update(optimised=float("nan")),
         r"requirements\[0\]\.optimised = nan must be a finite number"),
        (lambda d: d["problem"]["fleet"][0].update(speeds_kmh=[10.0]),
         r"problem\.fleet\[0\]\.speeds_kmh must be \[lo, hi\]"),
        (lambda d: d["optimised"]["layout"].update(spacing="far"),
         r"optimised\.layout\.spacing must be a number, got 'far'"),
        (lambda d: d["search"].update(steps=2.5), r"search\.steps = 2\.5 must be a whole"),
    ]:
        bad = copy.deepcopy(design)
        mutate(bad)
        refused(match, design=bad)


# -- the figures --------------------------------------------------------------------------------

def test_profile_is_drawn_to_scale():
    fig, exaggeration = _profile_figure(_fake_profiles())
    fig.draw_without_rendering()  # the positions as written to the PNG
    to_scale, exaggerated = fig.axes
    w, h = fig.get_size_inches()

    def metres_per_inch(ax):
        pos = ax.get_position()
        (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
        return (x1 - x0) / (pos.width * w), (y1 - y0) / (pos.height * h)

    mx, my = metres_per_inch(to_scale)
    assert my == pytest.approx(mx, rel=1e-3)  # a metre up is a metre across
    ex, ey_mm = metres_per_inch(exaggerated)
    factor = ex / (ey_mm / 1e3)
    assert factor == pytest.approx(exaggeration, rel=1e-3) and factor > 5
    assert f"\u00d7{exaggeration:.0f}" in exaggerated.get_title(loc="left")


def test_fleet_figure_marks_thresholds_target_and_verdicts():
    design = _fake_design()
    curves, reqs = _fake_curves(design), design["requirements"]
    pyplot = sys.modules.get("matplotlib.pyplot")
    figures_before = pyplot.get_fignums() if pyplot else None
    fig = _fleet_figure(curves, reqs, 30.0)
    assert len(fig.axes) == len(curves)  # one panel per vehicle
    for ax, (vehicle, curve), req in zip(fig.axes, curves.items(), reqs):
        lines = ax.get_lines()
        drawn = [np.asarray(line.get_ydata(), float) for line in lines]
        assert any(np.array_equal(y, curve["initial"]) for y in drawn)
        assert any(np.array_equal(y, curve["optimised"]) for y in drawn)
        assert any(np.array_equal(line.get_xdata(), [30.0, 30.0]) for line in lines)
        assert any(np.all(y == req["threshold"]) and y.size == 2 for y in drawn)
        marker = [line for line in lines
                  if list(line.get_xdata()) == [req["at_kmh"]]
                  and list(line.get_ydata()) == [req["optimised"]]]
        assert [m.get_marker() for m in marker] == ["o" if req["met"] else "X"]
        assert ax.get_title(loc="left").startswith(vehicle)
        assert ("NOT MET" in ax.get_title(loc="left")) == (not req["met"])
    assert pyplot is sys.modules.get("matplotlib.pyplot")  # pyplot neither loaded nor used
    assert pyplot is None or pyplot.get_fignums() == figures_before


def test_figures_are_pngs(sample):
    folder, design, figures, _ = sample
    for file in figures.values():
        assert file.read_bytes().startswith(b"\x89PNG\r\n\x1a\n")
    w, h = _png_size(figures["metric_vs_speed"])
    assert (w, h) == (850, round(100 * (2.9 * 3 + 0.5)))  # one panel per vehicle, at 100 dpi


def test_figure_inputs_are_checked(tmp_path):
    design = _fake_design()
    curves = _fake_curves(design)
    reqs = design["requirements"]
    bad = copy.deepcopy(curves)
    bad["van"]["optimised"] = bad["van"]["optimised"][:-1]
    with pytest.raises(ValueError, match=r"curves\['van'\]\['optimised'\]: has 40 values"):
        plot_fleet_metric(bad, reqs, 30.0, tmp_path / "f.png")
    bad = copy.deepcopy(curves)
    bad["van"]["initial"][3] = np.nan
    with pytest.raises(ValueError, match=r"curves\['van'\]\['initial'\]: holds non-finite"):
        plot_fleet_metric(bad, reqs, 30.0, tmp_path / "f.png")
    with pytest.raises(ValueError, match=r"requirements\[2\]: vehicle 'van' has no curve"):
        plot_fleet_metric({k: curves[k] for k in ("small_car", "mid_size_car")}, reqs, 30.0,
                          tmp_path / "f.png")
    bad = copy.deepcopy(reqs)
    bad[0]["optimised"] = None
    with pytest.raises(ValueError, match=r"requirements\[0\]\['optimised'\] = None must be"):
        plot_fleet_metric(curves, bad, 30.0, tmp_path / "f.png")
    with pytest.raises(ValueError, match=r"target_kmh = -5"):
        plot_fleet_metric(curves, reqs, -5, tmp_path / "f.png")
    x = np.linspace(0, 1, 5)
    with pytest.raises(ValueError, match=r"profiles\['a'\]: x_m must increase"):
        plot_profile_to_scale({"a": (x[::-1], x)}, tmp_path / "p.png")
    with pytest.raises(ValueError, match=r"every profile is flat"):
        plot_profile_to_scale({"a": (x, 0 * x)}, tmp_path / "p.png")
    assert not list(tmp_path.iterdir())


# -- in a real browser --------------------------------------------------------------------------

# Runs when the page has loaded (so after every image has loaded or failed) and writes what
# the browser made of the page into a marker element that --dump-dom prints.
_PROBE = """addEventListener("load", function () {
  var imgs = Array.prototype.slice.call(document.images);
  var m = document.createElement("pre");
  m.id = "probe";
  m.textContent = JSON.stringify({
    images: imgs.length,
    loaded: imgs.filter(function (i) { return i.complete && i.naturalWidth > 0; }).length,
    widths: imgs.map(function (i) { return i.naturalWidth; }),
    rows: document.querySelectorAll("#requirements tbody tr").length,
    cells: document.querySelectorAll("#requirements tbody tr:first-child td").length});
  document.body.appendChild(m);
});"""


@pytest.mark.skipif(shutil.which("chromium") is None,
                    reason="chromium is not installed (Debian package 'chromium'; `make test` "
                           "installs it when run as root with apt-get)")
def test_report_renders_in_chromium(sample, tmp_path):
    """The page as written plus one probe script, which its policy allows by hash alone (the
    images stay under the page's own policy): every figure decodes, the table is there."""
    _, design, figures, path = sample
    page = path.read_text(encoding="utf-8")
    digest = base64.b64encode(hashlib.sha256(_PROBE.encode()).digest()).decode()
    policy = f'content="{CSP}"'
    assert page.count(policy) == 1
    page = page.replace(policy, f"content=\"{CSP}; script-src 'sha256-{digest}'\"")
    page = page.replace("</body>", f"<script>{_PROBE}</script>\n</body>")
    probed = tmp_path / "probed.html"
    probed.write_text(page, encoding="utf-8")
    cmd = ["chromium", "--headless", "--disable-gpu", "--no-sandbox", "--no-first-run",
           "--disable-dev-shm-usage", f"--user-data-dir={tmp_path / 'profile'}",
           "--dump-dom", probed.as_uri()]
    env = {**os.environ, "HOME": str(tmp_path)}
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=300, env=env)
    assert done.returncode == 0, done.stderr[-2000:]
    dom = _Probe()
    dom.feed(done.stdout)
    assert dom.found, f"the probe did not run; chromium said: {done.stderr[-2000:]}"
    seen = json.loads(dom.found)
    widths = [_png_size(f)[0] for f in figures.values()]
    assert seen == {"images": len(figures), "loaded": len(figures), "widths": widths,
                    "rows": len(design["requirements"]),
                    "cells": len(_parse(path).rows[0]["cells"])}


class _Probe(html.parser.HTMLParser):
    def __init__(self):
        super().__init__()
        self.found, self._in = "", False

    def handle_starttag(self, tag, attrs):
        self._in = tag == "pre" and ("id", "probe") in attrs

    def handle_endtag(self, tag):
        self._in = False

    def handle_data(self, data):
        if self._in:
            self.found += data
