"""``chatterlab serve`` in headless Chromium: upload, hover, pockets, operating point, bad input, export, latency.

The server is the real command (a subprocess on a free port); the browser is the system Chromium
(tests/browser_helpers.py).  Every number read from the page is compared with the library's own
result for the same input.  The latencies are measured in the page, from the changed input to the
redrawn lobes (``pytest -s`` prints them).
"""

import json
import os
import re
import signal
import statistics
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose
from web_helpers import TOOL_FRF, TWO_MODE_MODEL

import chatterlab
from browser_helpers import ARTIFACTS, chromium
from chatterlab.cli import main

#: Targets of issue 15 (ms): a 10 000-point FRF or a 2-mode model, and the cross slide's slider.
FAST_MS, CROSS_SLIDE_MS = 300.0, 2000.0
#: The test machine is shared with other work (its load changes the times by up to 3×): the best of
#: several changes is asserted (as timeit takes the minimum) against MARGIN × the target; the page's
#: own share of it (all but the computation on the server) against half the fast target.
MARGIN = 2.0

# Changes the input, then waits for the lobes it causes to be drawn; returns the time in between, ms.
CHANGE_AND_TIME = """async ([selector, value, plot]) => {
  const input = document.querySelector(selector);
  const drawn = new Promise((resolve) =>
    document.getElementById(plot).addEventListener("lobes-drawn", resolve, { once: true }));
  const t0 = performance.now();
  input.value = value;
  input.dispatchEvent(new Event("input", { bubbles: true }));
  input.dispatchEvent(new Event("change", { bubbles: true }));
  const event = await drawn;
  return [performance.now() - t0, event.detail.answeredMs, event.detail.computeMs];
}"""

# The page coordinates of a data point (speed rpm, depth mm) on a lobe plot.
PIXEL = """([plot, x, y]) => {
  const gd = document.getElementById(plot), xa = gd._fullLayout.xaxis, ya = gd._fullLayout.yaxis;
  const box = gd.getBoundingClientRect();
  return [box.left + xa._offset + xa.l2p(x), box.top + ya._offset + ya.l2p(y)];
}"""


@pytest.fixture(scope="module")
def server():
    """``chatterlab serve --port 0`` in a subprocess: ``(url, process)``."""
    src = str(Path(chatterlab.__file__).resolve().parents[1])
    env = dict(os.environ, PYTHONPATH=src, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1")
    process = subprocess.Popen(
        [sys.executable, "-m", "chatterlab.cli", "serve", "--port", "0"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )
    line = process.stdout.readline()
    match = re.search(r"http://127\.0\.0\.1:\d+/", line)
    if match is None:
        process.kill()
        pytest.fail(f"chatterlab serve did not say its address: {line!r} {process.stderr.read()!r}")
    yield match.group(0), process
    if process.poll() is None:
        process.kill()
        process.communicate()


@pytest.fixture(scope="module")
def page(server):
    with chromium() as browser:
        context = browser.new_context(viewport={"width": 1400, "height": 1000}, accept_downloads=True)
        tab = context.new_page()
        errors, elsewhere = [], []
        tab.on("pageerror", lambda exc: errors.append(str(exc)))
        # every asset from the local server: no CDN, the page works offline
        tab.on(
            "request", lambda r: None if r.url.startswith((server[0], "data:", "blob:")) else elsewhere.append(r.url)
        )
        tab.goto(server[0])
        assert tab.evaluate("typeof Plotly.react") == "function"
        yield tab
        assert not errors, f"errors in the page's script: {errors}"
        assert not elsewhere, f"requests off the local server: {elsewhere}"


def _wait_drawn(page, source: str, name: str) -> None:
    page.wait_for_function(
        "([s, n]) => window.chatterlab.lobes[s] && !window.chatterlab.busy[s] && "
        "document.querySelector(`#${s}-page .note`).textContent.startsWith(n)",
        arg=[source, name],
        timeout=20_000,
    )


def _cli_error(args) -> str:
    import contextlib
    import io

    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        assert main(["lobes", *args]) == 2
    return err.getvalue().strip().splitlines()[-1].removeprefix("chatterlab lobes: error: ").removeprefix("argument ")


def test_frf_to_lobes_in_the_browser(page, tool_lobes, tmp_path, monkeypatch):
    from chatterlab.process import LobeDiagram, is_stable

    frf, cut, diagram = tool_lobes
    page.set_input_files("#frf-file", str(TOOL_FRF))
    _wait_drawn(page, "frf", TOOL_FRF.name)

    # the pocket table: the peaks of the library's envelope, the deepest first
    rows = page.eval_on_selector_all(
        "#frf-pockets tbody tr", "rows => rows.map(r => [+r.dataset.speedRpm, +r.dataset.bLimMm, +r.dataset.n])"
    )
    assert len(rows) == 6
    speeds, depths, numbers = np.array(rows).T
    assert_allclose(depths[0], 1e3 * np.max(diagram.b_lim_envelope_m), rtol=1e-9)
    assert_allclose(depths, 1e3 * diagram.envelope_at(speeds), rtol=1e-9)
    assert page.inner_text("#frf-pockets tbody tr td:nth-child(2)") == f"{depths[0]:.3f}"
    assert page.inner_text("#frf-statement").startswith(f"No stable speed above {depths[0]:.3f} mm")

    # hover the envelope near 3000 rpm: speed, limit depth, chatter frequency and lobe number
    i = int(np.argmin(np.abs(diagram.speed_rpm - 3000.0)))
    x, y = page.evaluate(PIXEL, ["frf-lobes", diagram.speed_rpm[i], 1e3 * diagram.b_lim_envelope_m[i]])
    page.mouse.move(x - 3, y)
    page.mouse.move(x, y)
    page.wait_for_function("document.getElementById('frf-readout').dataset.speedRpm !== undefined")
    shown = page.evaluate("({...document.getElementById('frf-readout').dataset})")
    s, b, f, n = (float(shown[k]) for k in ("speedRpm", "bLimMm", "chatterFreqHz", "n"))
    assert abs(s - 3000.0) < 30.0
    if shown["trace"] == "envelope":
        j = int(np.argmin(np.abs(diagram.speed_rpm - s)))
        expected = diagram.speed_rpm[j], 1e3 * diagram.b_lim_envelope_m[j], diagram.chatter_freq_hz_envelope[j]
        assert n == diagram.lobe_envelope[j]
    else:  # a vertex of the lobe under the pointer: a sample of the library's lobe N
        lobe = next(lobe for lobe in diagram.lobes if lobe.N == n)
        j = int(np.argmin(np.abs(lobe.speed_rpm - s) / s + np.abs(1e3 * lobe.b_lim_m - b) / b))
        expected = lobe.speed_rpm[j], 1e3 * lobe.b_lim_m[j], lobe.chatter_freq_hz[j]
    assert_allclose([s, b, f], expected, rtol=1e-9)
    print(f"\nhover: {page.inner_text('#frf-readout')}")

    # click an operating point at half the deepest pocket: stable, with the envelope's margin
    x, y = page.evaluate(PIXEL, ["frf-lobes", speeds[0], 0.5 * depths[0]])
    page.mouse.click(x, y)
    page.wait_for_function("document.getElementById('frf-verdict').dataset.stable !== undefined")
    speed = float(page.input_value("#frf-page [name='--speed']"))
    width = float(page.input_value("#frf-page [name='--width']")) * 1e-3
    verdict = page.evaluate("({...document.getElementById('frf-verdict').dataset})")
    assert abs(speed - speeds[0]) < 0.01 * speeds[0] and abs(width - 0.5e-3 * depths[0]) < 0.05e-3 * depths[0]
    assert verdict["stable"] == "true" and is_stable(frf, cut, speed_rpm=speed, width_m=width, point=None)
    assert_allclose(float(verdict["marginMm"]), 1e3 * (diagram.envelope_at(speed) - width), rtol=1e-6)
    # typed: above the envelope → chatter
    page.fill("#frf-page [name='--width']", f"{1.2 * depths[0]:.4f}")
    page.click("#frf-page .check")
    page.wait_for_function("document.getElementById('frf-verdict').dataset.stable === 'false'")
    assert page.inner_text("#frf-verdict").startswith("chatter at")

    # exports: the diagram as JSON, the figure as PNG
    with page.expect_download() as download:
        page.click("#frf-page a[data-export='frf_lobes'][data-format='json']")
    assert download.value.suggested_filename == "frf-lobes.json"
    data = json.loads(Path(download.value.path()).read_text())
    assert_allclose(LobeDiagram.from_dict(data).b_lim_envelope_m, diagram.b_lim_envelope_m, rtol=1e-12)
    with page.expect_download() as download:
        page.click("#frf-page button[data-image='frf-lobes'][data-format='png']")
    assert Path(download.value.path()).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"

    # the modal fit: the two modes the file was made from (examples/turning_tool.toml), and its diagram
    page.fill("#frf-page [name='--band']", "100:1500")
    page.click("#frf-page .fit")
    page.wait_for_function("document.querySelectorAll('#fit-modes tbody tr').length > 0")
    freq = page.eval_on_selector_all("#fit-modes tbody tr td:nth-child(2)", "cells => cells.map(c => +c.textContent)")
    assert_allclose(freq, [612.0, 845.0], rtol=1e-4)
    assert page.evaluate("document.getElementById('fit-stab').data.length") == 5

    ARTIFACTS.mkdir(exist_ok=True)
    page.screenshot(path=str(ARTIFACTS / "web-frf-page.png"), full_page=True)

    # bad input: a unit of another dimension, then a corrupt file; the CLI's message next to the field
    page.fill("#frf-page [name='--c0']", "2kg")
    page.dispatch_event("#frf-page [name='--c0']", "change")
    page.wait_for_function("document.querySelector('#frf-page .msg[data-field=\"--c0\"]').textContent !== ''")
    expected = _cli_error(["--frf", str(TOOL_FRF), "--c0", "2kg", "--speed-rpm", "1000:8000"])
    assert page.inner_text("#frf-page .msg[data-field='--c0']") == expected
    page.fill("#frf-page [name='--c0']", "2000N/mm^2")
    corrupt = b"freq_hz,re,im\n1,2\n3,4,5\n"
    (tmp_path / "corrupt.csv").write_bytes(corrupt)
    monkeypatch.chdir(tmp_path)
    expected = _cli_error(["--frf", "corrupt.csv", "--c0", "2e9", "--speed-rpm", "1000:8000"])
    page.set_input_files("#frf-file", files=[{"name": "corrupt.csv", "mimeType": "text/csv", "buffer": corrupt}])
    page.wait_for_function("document.querySelector('#frf-page .msg[data-field=\"file\"]').textContent !== ''")
    assert page.inner_text("#frf-page .msg[data-field='file']") == expected


def _drop(page, zone: str, path: Path) -> None:
    """Drop ``path`` on the drop zone ``zone`` as a user drags a file onto it."""
    page.evaluate(
        """([zone, name, text]) => {
          const data = new DataTransfer();
          data.items.add(new File([text], name, { type: "text/plain" }));
          document.querySelector(zone).dispatchEvent(new DragEvent("drop", { dataTransfer: data, bubbles: true }));
        }""",
        [zone, path.name, path.read_text()],
    )


def _latencies(page, selector: str, values, plot: str, *, page_limit_ms: float = 0.5 * FAST_MS) -> list[float]:
    """Milliseconds from each change to its redrawn lobes (printed with the server's and the request's share).

    The page's own share — the request, the JSON and the drawing, all but the library's computation
    on the server — is asserted here against ``page_limit_ms`` (default half the fast target).
    """
    times = [page.evaluate(CHANGE_AND_TIME, [selector, value, plot]) for value in values]
    print("\n  (ms of each: computed on the server / answered / drawn: ", end="")
    print(", ".join(f"{c:.0f}/{a:.0f}/{t:.0f}" for t, a, c in times) + ")", end="")
    page_share = min(total - computed for total, _, computed in times)
    assert page_share <= page_limit_ms, f"the page adds {page_share:.0f} ms to the computation"
    return [total for total, _, _ in times]


def test_latency_of_a_10000_point_frf(page, frf_10k):
    _drop(page, "#frf-drop", frf_10k)
    _wait_drawn(page, "frf", frf_10k.name)
    ms = _latencies(page, "#frf-page [name='--c0']", [f"{2000 + 50 * k}N/mm^2" for k in range(1, 6)], "frf-lobes")
    print(
        f"\nlatency, 10 000-point FRF, C0 changed → lobes redrawn: best {min(ms):.0f} ms, "
        f"median {statistics.median(ms):.0f} ms (target {FAST_MS:.0f} ms)"
    )
    assert page.evaluate("window.chatterlab.lobes.frf.envelope.speed_rpm.length") >= 2000
    assert min(ms) <= MARGIN * FAST_MS


def test_model_page_two_modes_and_the_cross_slide(page):
    page.click("button.tab[data-page='model-page']")
    page.set_input_files("#model-file", str(TWO_MODE_MODEL))
    _wait_drawn(page, "model", TWO_MODE_MODEL.name)
    first = "#model-parameters input[type=range]"
    ms = _latencies(page, first, ["480", "500", "520", "540", "560"], "model-lobes")
    print(
        f"\nlatency, 2-mode model, slider → lobes redrawn: best {min(ms):.0f} ms, "
        f"median {statistics.median(ms):.0f} ms (target {FAST_MS:.0f} ms)"
    )
    assert min(ms) <= MARGIN * FAST_MS
    # the mode table follows the slider: mode 1 at the slider's frequency
    p = page.evaluate("window.chatterlab.modelParameters[0]")
    assert_allclose(p["value"], p["min"] * (p["max"] / p["min"]) ** 0.56, rtol=1e-12)
    table_freq = float(page.inner_text("#model-table tbody tr td:nth-child(2)"))
    assert_allclose(table_freq, p["value"], rtol=0.02)  # the damped mode of the model, 4 digits shown

    page.click("#model-page button.builtin")
    page.wait_for_function(
        "document.getElementById('model-table-title').textContent.startsWith('Table V') && !window.chatterlab.busy.model",
        timeout=30_000,
    )
    delta = "#model-parameters input[type=range][data-path='dovetail.U.delta.value']"
    ms = _latencies(page, delta, ["700"], "model-lobes", page_limit_ms=0.25 * CROSS_SLIDE_MS)  # 744 lobes drawn
    print(
        f"latency, cross slide, δ slider → lobes and Table V redrawn: {ms[0]:.0f} ms (target {CROSS_SLIDE_MS:.0f} ms)"
    )
    assert ms[0] <= MARGIN * CROSS_SLIDE_MS
    assert len(page.query_selector_all("#model-table tbody tr")) == 3
    page.screenshot(path=str(ARTIFACTS / "web-model-page.png"), full_page=True)


def test_the_study_viewer_draws_the_stores_tornado(page, tmp_path):
    from chatterlab.studies import Sweep, read_store, run_sweep
    from chatterlab.studies.figures import tornado

    study = tmp_path / "study.toml"
    study.write_text(
        f'[study]\nmodel = "{TWO_MODE_MODEL.as_posix()}"\ncombination = "one_at_a_time"\n'
        '[[parameters]]\npath = "structure.modes[0].zeta"\nvalues = [0.01, 0.04]\n'
        '[record]\noutputs = ["b_lim_min"]\nspeed_rpm = [2000, 9000, 3]\n'
    )
    run_sweep(Sweep.from_toml(study), tmp_path / "out", workers=0, progress=False)
    page.click("button.tab[data-page='study-page']")
    page.click("#study-page a[data-export='study']")  # nothing to export yet: said, not downloaded
    page.wait_for_function("document.querySelector('#study-page .msg[data-field=\"\"]').textContent !== ''")
    assert page.inner_text("#study-page .msg[data-field='']").startswith("export: nothing to export as 'study'")
    page.set_input_files("#study-file", str(tmp_path / "out" / "study.h5"))
    page.wait_for_function("document.getElementById('study-tornado').data !== undefined")
    (bar,) = tornado(read_store(tmp_path / "out"))
    drawn = page.evaluate("document.getElementById('study-tornado').data.map(t => t.x[0])")
    assert_allclose(drawn, [1e3 * bar.output_low, 1e3 * bar.output_high], rtol=1e-12)
    assert page.inner_text("#study-info").endswith("2 of 2 points finished, 0 failed")


def test_milling_on_a_measured_tool_tip_in_the_browser(page, milling_tool_tip):
    from chatterlab.process.milling import MillingCut, MillingTool, zoa_lobes

    path, tip = milling_tool_tip
    page.click("button.tab[data-page='frf-page']")
    page.select_option("#frf-page select[name='operation']", "milling")
    assert page.is_visible("#frf-page [name='--kt']") and not page.is_visible("#frf-page [name='--c0']")
    page.fill("#frf-page [name='--speed-rpm']", "5000:30000")
    page.fill("#frf-page [name='--speed-points']", "400")
    page.set_input_files("#frf-file", str(path))
    _wait_drawn(page, "frf", path.name)
    shown = page.evaluate("window.chatterlab.lobes.frf.envelope")
    cut = MillingCut(MillingTool(3, 0.02), kt=6e8, kr=2e8, radial_depth=0.01, mode="down")  # the page's defaults
    expected = zoa_lobes(tip, cut, speed_rpm=(5000.0, 30000.0), n_speeds=400, point=None)
    assert_allclose(shown["speed_rpm"], expected.speed_rpm, rtol=1e-12)
    assert_allclose(shown["b_lim_mm"], 1e3 * expected.b_lim_envelope_m, rtol=1e-12)

    # everything the page says of this diagram names the axial depth a_lim, never b_lim
    assert page.inner_text("#frf-readout").startswith("hover the lobes")  # not what it read on the lobes before
    layout = page.evaluate(
        "(({layout}) => [layout.yaxis.title.text, layout.title.text])(document.getElementById('frf-lobes'))"
    )
    assert layout[0] == "limit axial depth a_lim (mm)" and layout[1].startswith("a_lim,min = ")
    assert page.inner_text("#frf-pockets th.limit-column") == "a_lim mm"
    assert page.inner_text("#frf-page .point-depth") == "axial depth a_p (mm)"
    deepest = page.evaluate("window.chatterlab.lobes.frf.pockets[0].b_lim_mm")
    assert_allclose(deepest, 1e3 * np.max(expected.b_lim_envelope_m), rtol=1e-12)
    statement = page.inner_text("#frf-statement")
    assert statement.startswith(f"No stable speed above {deepest:.3f} mm of axial depth a_p in 5000–30000 rpm")
    assert "(a_lim,min)" in statement
    i = int(np.argmin(np.abs(expected.speed_rpm - 12000.0)))
    x, y = page.evaluate(PIXEL, ["frf-lobes", expected.speed_rpm[i], 1e3 * expected.b_lim_envelope_m[i]])
    page.mouse.move(x - 3, y)
    page.mouse.move(x, y)
    page.wait_for_function("document.getElementById('frf-readout').textContent.includes(' rpm · ')")
    hover = page.evaluate("document.querySelector('#frf-lobes .hoverlayer').textContent")  # Plotly's label
    readout = page.inner_text("#frf-readout")
    assert " · a_lim " in readout and "a_lim" in hover
    x, y = page.evaluate(PIXEL, ["frf-lobes", 12000.0, 0.5e3 * float(expected.envelope_at(12000.0))])
    page.mouse.click(x, y)
    page.wait_for_function("document.getElementById('frf-verdict').dataset.stable === 'true'")
    verdict = page.inner_text("#frf-verdict")
    assert ", axial depth a_p " in verdict and "the limit a_lim = " in verdict
    assert "b_lim" not in " ".join([*layout, statement, readout, hover, verdict])
    page.screenshot(path=str(ARTIFACTS / "web_frf_milling.png"))

    # turning on the same tool tip: the width of cut b_lim again
    page.select_option("#frf-page select[name='operation']", "turning")
    assert page.is_visible("#frf-page [name='--c0']")
    page.wait_for_function(
        "!window.chatterlab.busy.frf && window.chatterlab.lobes.frf.limit.symbol === 'b_lim'", timeout=20_000
    )
    assert (
        page.evaluate("document.getElementById('frf-lobes').layout.yaxis.title.text") == "limit width of cut b_lim (mm)"
    )
    assert page.inner_text("#frf-pockets th.limit-column") == "b_lim mm"


# The verdict the API gives, in this page's session, on the operating point typed in the FRF page.
API_VERDICT = """async () => {
  const page = document.getElementById("frf-page");
  const body = { source: "frf", "--speed": page.querySelector("[name='--speed']").value,
                 "--width": page.querySelector("[name='--width']").value };
  const response = await fetch("/api/check", { method: "POST", body: JSON.stringify(body),
                                               headers: { "Content-Type": "application/json" } });
  return response.json();
}"""
SHOWN_VERDICT = (
    "({...document.getElementById('frf-verdict').dataset, text: document.getElementById('frf-verdict').textContent})"
)


def _form(page, values: dict) -> None:
    """Type the FRF page's fields (no change event: nothing is computed yet)."""
    for name, value in values.items():
        page.fill(f"#frf-page [name='{name}']", value)


def _redrawn(page, condition: str) -> None:
    """Wait until the FRF page's lobes are drawn, nothing is being computed, and ``condition`` (JS) holds."""
    page.wait_for_function(
        f"!window.chatterlab.busy.frf && window.chatterlab.lobes.frf && ({condition})", timeout=20_000
    )


def _assert_shown_is_the_apis(page) -> dict:
    shown, api = page.evaluate(SHOWN_VERDICT), page.evaluate(API_VERDICT)
    assert shown["stable"] == str(api["stable"]).lower() and shown["text"] == api["text"]
    assert_allclose(float(shown["marginMm"]), api["margin_mm"], rtol=1e-12)
    return api


def test_the_verdict_follows_the_cut_and_the_file(page, tool_lobes, frf_10k):
    from chatterlab.io import read_frf
    from chatterlab.process import OrthogonalCut, is_stable

    frf, cut, diagram = tool_lobes
    page.click("button.tab[data-page='frf-page']")
    page.select_option("#frf-page select[name='operation']", "turning")
    _form(page, {"--speed-rpm": "1000:8000", "--speed-points": "2000", "--c0": "2000N/mm^2", "--beta": "22.5"})
    page.set_input_files("#frf-file", str(TOOL_FRF))
    _wait_drawn(page, "frf", TOOL_FRF.name)
    speed = float(diagram.speed_rpm[np.argmax(diagram.b_lim_envelope_m)])
    width_mm = 0.5e3 * float(diagram.envelope_at(speed))  # half the deepest pocket
    _form(page, {"--speed": f"{speed:.0f}", "--width": f"{width_mm:.4f}"})
    page.click("#frf-page .check")
    page.wait_for_function("document.getElementById('frf-verdict').dataset.stable === 'true'")
    # three times C0: the same point chatters on the new lobes
    page.fill("#frf-page [name='--c0']", "6000N/mm^2")
    page.dispatch_event("#frf-page [name='--c0']", "change")
    _redrawn(page, "window.chatterlab.lobes.frf.summary.c0_n_per_m2 === 6e9")
    api = _assert_shown_is_the_apis(page)
    width = float(page.input_value("#frf-page [name='--width']")) * 1e-3
    harder = OrthogonalCut.single(6e9, factor=cut.factor)
    assert api["stable"] is is_stable(frf, harder, speed_rpm=round(speed), width_m=width, point=None) is False
    assert page.evaluate("document.getElementById('frf-lobes').data.at(-1).marker.color") == "#b00020"  # red ×
    # another file: judged on its lobes; the modal fit of the file before is gone
    page.fill("#frf-page [name='--band']", "100:1500")
    page.click("#frf-page .fit")
    page.wait_for_function("document.querySelectorAll('#fit-modes tbody tr').length === 2")
    _drop(page, "#frf-drop", frf_10k)
    _redrawn(page, f"document.getElementById('frf-info').textContent.startsWith('{frf_10k.name}')")
    assert page.evaluate(
        "[document.querySelectorAll('#fit-modes tbody tr').length, document.getElementById('fit-stab').data]"
    ) == [0, None]
    api = _assert_shown_is_the_apis(page)
    other = read_frf(frf_10k)
    assert api["stable"] is is_stable(other, harder, speed_rpm=round(speed), width_m=width, point=None)
    # a point outside the new speed range: no verdict, and why next to the speed
    page.fill("#frf-page [name='--speed-rpm']", "1000:2000")
    page.dispatch_event("#frf-page [name='--speed-rpm']", "change")
    _redrawn(page, "window.chatterlab.lobes.frf.speed_range_rpm[1] === 2000")
    assert page.inner_text("#frf-verdict") == "" and page.evaluate(SHOWN_VERDICT).get("stable") is None
    assert page.inner_text("#frf-page .msg[data-field='--speed']").endswith("is outside the lobes' range 1000–2000 rpm")
    page.fill("#frf-page [name='--speed-rpm']", "1000:8000")


def test_milling_with_one_file_per_channel_in_the_browser(page, milling_channel_files, monkeypatch):
    from chatterlab.dynamics import FRF
    from chatterlab.process.milling import MillingCut, MillingTool, zoa_lobes

    folder, tip = milling_channel_files
    monkeypatch.chdir(folder)
    page.click("button.tab[data-page='frf-page']")
    page.select_option("#frf-page select[name='operation']", "milling")
    _form(page, {"--speed-rpm": "5000:30000", "--speed-points": "400", "--speed": "", "--width": ""})
    assert "reciprocity of a driving-point FRF" in page.inner_text("#frf-page .channel-files")
    # the xx FRF alone: the command line's message at the yy file
    page.set_input_files("#frf-file", str(folder / "xx.csv"))
    yy_message = "#frf-page .msg[data-field='--frf-yy']"
    page.wait_for_function(f"document.querySelector(\"{yy_message}\").textContent !== ''")
    flags = ["--kt", "600N/mm^2", "--kr", "200N/mm^2", "--teeth", "3", "--diameter", "20mm", "--radial-depth", "10mm"]
    expected = _cli_error(["--frf", "xx.csv", *flags, "--speed-rpm", "5000:30000"])
    assert page.inner_text(yy_message) == expected
    # the yy file: the lobes of the tool tip without cross terms, and the command line's warning
    page.set_input_files("#frf-page .channel[data-channel='yy'] input[type=file]", str(folder / "yy.csv"))
    _redrawn(page, "document.querySelector(\"#frf-page .msg[data-field='--frf-xy']\").textContent !== ''")
    assert page.inner_text("#frf-page .channel[data-channel='yy'] .channel-file").startswith("yy.csv: 1×1")
    cut = MillingCut(MillingTool(3, 0.02), kt=6e8, kr=2e8, radial_depth=0.01, mode="down")
    uncoupled = FRF(tip.freq_hz, tip.values * np.eye(2)[:, :, None], "receptance", ("x", "y"), ("x", "y"))
    expected = zoa_lobes(uncoupled, cut, speed_rpm=(5000.0, 30000.0), n_speeds=400, point=None)
    shown = page.evaluate("window.chatterlab.lobes.frf.envelope.b_lim_mm")
    assert_allclose(shown, 1e3 * expected.b_lim_envelope_m, rtol=1e-12)
    assert page.inner_text("#frf-page .msg[data-field='--frf-xy']") == (
        "no cross FRF given (--frf-xy/--frf-yx): taking G_xy = G_yx = 0"
    )
    assert page.inner_text("#frf-statement").startswith("No stable speed above")
    page.screenshot(path=str(ARTIFACTS / "web_frf_milling_channels.png"), full_page=True)
    # removed again: the message of the missing channel
    page.click("#frf-page .channel[data-channel='yy'] .remove-channel")
    page.wait_for_function(f"document.querySelector(\"{yy_message}\").textContent.startsWith('--frf-yy: missing')")
    page.select_option("#frf-page select[name='operation']", "turning")


def test_the_channel_selectors_of_a_2x2_frf_in_the_browser(page, tmp_path):
    from chatterlab.dynamics import frf
    from chatterlab.io import load_model, write_frf
    from chatterlab.process import OrthogonalCut, lobes

    model = load_model(TWO_MODE_MODEL)
    channels = ["tool.u", "tool.v"]
    g = frf(model.system(), np.linspace(0.0, 2000.0, 2001), outputs=channels, inputs=channels)
    path = tmp_path / "tool_uv.uff"
    write_frf(path, g)
    page.click("button.tab[data-page='frf-page']")
    page.select_option("#frf-page select[name='operation']", "turning")
    _form(page, {"--speed-rpm": "1000:8000", "--speed-points": "2000", "--c0": "2000N/mm^2", "--beta": "22.5"})
    page.set_input_files("#frf-file", str(path))
    _wait_drawn(page, "frf", path.name)
    assert page.is_visible("#frf-page select[name='--normal']")
    options = page.eval_on_selector_all("#frf-page select[name='--normal'] option", "o => o.map(x => x.value)")
    assert options == channels and page.input_value("#frf-page select[name='--tangent']") == "tool.v"

    def library(normal, tangent):
        cut = OrthogonalCut.from_beta(2e9, 22.5, normal=normal, tangent=tangent, directions=(normal, tangent))
        return 1e3 * lobes(g, cut, speed_rpm=(1000, 8000), n_speeds=2000, point=None).b_lim_envelope_m

    shown = page.evaluate("window.chatterlab.lobes.frf.envelope.b_lim_mm")
    assert_allclose(shown, library("tool.u", "tool.v"), rtol=1e-9)
    # the normal along v: with the tangent still v, the message next to the tangent; then u
    page.select_option("#frf-page select[name='--normal']", "tool.v")
    tangent_message = "#frf-page .msg[data-field='--tangent']"
    page.wait_for_function(f"document.querySelector(\"{tangent_message}\").textContent !== ''")
    assert page.inner_text(tangent_message) == (
        "--tangent: expected the cutting-speed channel, one of ['tool.u'], got 'tool.v'"
    )
    page.select_option("#frf-page select[name='--tangent']", "tool.u")
    _redrawn(page, f"document.querySelector(\"{tangent_message}\").textContent === ''")
    shown = page.evaluate("window.chatterlab.lobes.frf.envelope.b_lim_mm")
    assert_allclose(shown, library("tool.v", "tool.u"), rtol=1e-9)
    assert not np.allclose(library("tool.v", "tool.u"), library("tool.u", "tool.v"), rtol=1e-3)


def test_ctrl_c_stops_the_server_cleanly(server):
    _, process = server
    process.send_signal(signal.SIGINT)
    out, err = process.communicate(timeout=20)
    assert process.returncode == 0, err
    assert out.strip().endswith("chatterlab serve: stopped") and "Traceback" not in err
