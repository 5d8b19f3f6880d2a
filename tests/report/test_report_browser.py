"""The interactive report in a real browser (headless Chromium): every figure drawn offline, hover = API.

Opens the ``report.html`` of the shared ``paper --quick`` run (``paper_quick_out``) from disk with
every request that is not a ``file:`` URL refused and recorded: the figures must draw from the file
alone.  A screenshot of the lobe diagram is kept in ``test-artifacts/``.
"""

import re

import numpy as np
from numpy.testing import assert_allclose

from browser_helpers import ARTIFACTS, chromium
from chatterlab.report import interactive

FIGURES = (
    "table_v",
    "inertance_u",
    "inertance_v",
    "inertance_w",
    "lobes_grooving",
    "lobes_turning",
    "delta_sensitivity",
    "stroke",
)
#: Traces of the interactive lobe diagram: lobes, stable region, envelope (drives), envelope (rotors held), …
_ENVELOPE_TRACE = 2

_DRAWN = """() => [...document.querySelectorAll('.plotly-graph-div')].map(gd => ({
    id: gd.id, traces: gd.data.length, drawn: gd.querySelectorAll('.trace').length,
    paths: gd.querySelectorAll('.scatterlayer .trace path.js-line, .barlayer .trace path').length}))"""


def _number(pattern: str, text: str) -> float:
    match = re.search(pattern, text)
    assert match, f"{pattern!r} not in hover label {text!r}"
    return float(match.group(1))


def test_report_figures_draw_offline_and_hover_the_apis_numbers(paper_quick, paper_quick_out):
    assert interactive.available(), "plotly (the extra web, in make's .[all,test]) writes the interactive report"
    report = (paper_quick_out.folder / "report.html").resolve()
    diagram = paper_quick.lobes[("grooving", True)]
    i = int(np.argmin(diagram.b_lim_envelope_m))  # the lowest point of the envelope
    refused = []

    def offline(route):
        if route.request.url.startswith("file:"):
            route.continue_()
        else:
            refused.append(route.request.url)
            route.abort()

    with chromium() as browser:
        page = browser.new_page(viewport={"width": 1100, "height": 900})
        page.route("**/*", offline)
        errors = []
        page.on("pageerror", lambda error: errors.append(str(error)))
        page.goto(report.as_uri())
        page.wait_for_function(
            "[...document.querySelectorAll('.plotly-graph-div')].filter(gd => gd._fullLayout).length == 8",
            timeout=8000,
        )
        drawn = page.evaluate(_DRAWN)
        page.evaluate(f"Plotly.Fx.hover('fig-lobes_grooving', [{{curveNumber: {_ENVELOPE_TRACE}, pointNumber: {i}}}])")
        label = page.locator("#fig-lobes_grooving .hoverlayer .hovertext").first.text_content().replace("\u200b", "")
        trace_name = page.evaluate(f"document.getElementById('fig-lobes_grooving').data[{_ENVELOPE_TRACE}].name")
        ARTIFACTS.mkdir(exist_ok=True)
        page.locator("#fig-lobes_grooving").screenshot(path=str(ARTIFACTS / "report_lobes_grooving.png"))

    assert refused == [] and errors == []
    assert [d["id"] for d in drawn] == [f"fig-{name}" for name in FIGURES]
    for d in drawn:  # every trace of every figure drawn, each with its line or bars
        assert d["traces"] > 0 and d["drawn"] == d["traces"], d
        assert d["paths"] >= d["traces"] - 1, d  # the stable region of a lobe diagram is a fill only
    # the hover label reads the API's numbers at that point (to the digits it shows)
    assert trace_name == "envelope, drives coupled"
    assert_allclose(_number(r"speed ([\d.]+) rpm", label), diagram.speed_rpm[i], rtol=0, atol=0.05)
    assert_allclose(_number(r"lim ([\d.]+) mm", label), 1e3 * diagram.b_lim_envelope_m[i], rtol=0, atol=5e-4)
    assert_allclose(_number(r"chatter ([\d.]+) Hz", label), diagram.chatter_freq_hz_envelope[i], rtol=0, atol=0.05)
    assert _number(r"lobe N = (\d+)", label) == diagram.lobe_envelope[i]
    assert_allclose(_number(r"lim ([\d.]+) mm", label), 1e3 * diagram.b_lim_min_m, rtol=1e-3)
