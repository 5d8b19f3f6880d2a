"""The interactive figures as data: every plotted number decodes to the API's float64 value."""

import base64
import json

import numpy as np
from numpy.testing import assert_allclose

from chatterlab.report import interactive
from chatterlab.report._drawn import drawn_diagram


def _decoded(spec: dict) -> np.ndarray:
    values = np.frombuffer(base64.b64decode(spec["bdata"]), dtype="<f8")
    return values.reshape([int(n) for n in spec["shape"].split(",")]) if "shape" in spec else values


def test_lobe_diagram_carries_the_apis_numbers(paper_quick):
    figure = interactive.lobe_diagram(paper_quick, "grooving")
    json.dumps(figure, allow_nan=False)  # JSON as it stands: NaN gaps live inside the typed arrays
    traces = {trace["name"]: trace for trace in figure["data"]}
    for name, key in (("envelope, drives coupled", True), ("envelope, rotors held", False)):
        diagram, trace = paper_quick.lobes[("grooving", key)], traces[name]
        env_mm = np.where(np.isfinite(diagram.b_lim_envelope_m), 1e3 * diagram.b_lim_envelope_m, np.nan)
        assert_allclose(_decoded(trace["x"]), diagram.speed_rpm, rtol=0, atol=0)
        assert_allclose(_decoded(trace["y"]), env_mm, rtol=1e-15, atol=0)
        custom = _decoded(trace["customdata"])
        assert_allclose(custom[:, 0], diagram.chatter_freq_hz_envelope, rtol=0, atol=0)
        assert_allclose(custom[:, 1], diagram.lobe_envelope, rtol=0, atol=0)
        assert trace["hovertemplate"] == interactive.LOBE_HOVER
    # the lobes: every drawn branch, in order, NaN after each
    drawn = drawn_diagram(paper_quick.lobes[("grooving", True)]).lobes
    x, y = _decoded(traces["lobes"]["x"]), _decoded(traces["lobes"]["y"])
    custom = _decoded(traces["lobes"]["customdata"])
    gaps = np.flatnonzero(np.isnan(x))
    assert gaps.size == len(drawn) and gaps[-1] == x.size - 1
    assert_allclose(x[~np.isnan(x)], np.concatenate([lobe.speed_rpm for lobe in drawn]), rtol=0, atol=0)
    assert_allclose(y[~np.isnan(x)], np.concatenate([1e3 * lobe.b_lim_m for lobe in drawn]), rtol=1e-15, atol=0)
    assert_allclose(custom[~np.isnan(x), 1], np.concatenate([[lobe.N] * lobe.speed_rpm.size for lobe in drawn]))
    level = traces[f"b_lim,min = {1e3 * paper_quick.b_lim_min_m('grooving'):.3g} mm"]
    assert_allclose(_decoded(level["y"]), 1e3 * paper_quick.b_lim_min_m("grooving"), rtol=1e-15)


def test_inertance_panels_share_one_frequency_axis(paper_quick):
    figure = interactive.inertance(paper_quick, "w")
    h = paper_quick.inertance["w"]
    re, im = (t for t in figure["data"] if t["name"] == "drives coupled")
    assert (re["xaxis"], re["yaxis"], im["xaxis"], im["yaxis"]) == ("x", "y", "x", "y2")
    assert_allclose(_decoded(re["y"]) + 1j * _decoded(im["y"]), h, rtol=0, atol=0)
    assert_allclose(_decoded(im["x"]), paper_quick.freq_hz, rtol=0, atol=0)
    layout = figure["layout"]
    assert layout["yaxis"]["anchor"] == layout["yaxis2"]["anchor"] == "x"
    shapes_x = sorted(shape["x0"] for shape in layout["shapes"])
    assert_allclose(shapes_x, sorted(2 * list(paper_quick.table_v["paper_freq_hz"])), rtol=0, atol=0)


def test_figure_html_cannot_close_its_script_early():
    figure = {"data": [{"type": "scatter", "name": "</script><b>x"}], "layout": {"height": 300}}
    html = interactive.figure_html("t", figure)
    assert html.count("</script>") == 1 and html.endswith("</script>")
    assert '<div id="fig-t" class="plotly-graph-div" style="height:300px; width:100%;">' in html
