"""The paper report: analyses on a reduced grid, figures headless, HTML that parses, the CLI."""

import base64
import json
from html.parser import HTMLParser

import numpy as np
import pytest
from numpy.testing import assert_allclose

from chatterlab.cli import main
from chatterlab.report import interactive, render_report, write_report
from chatterlab.report.figures import all_figures


@pytest.fixture
def results(paper_quick):
    return paper_quick


class _Collector(HTMLParser):
    def __init__(self):
        super().__init__()
        self.tags, self.images, self.open, self.plots, self.script_sources = [], [], [], [], []

    def handle_starttag(self, tag, attrs):
        self.tags.append(tag)
        attrs = dict(attrs)
        if tag == "img":
            self.images.append(attrs["src"])
        if tag == "div" and "plotly-graph-div" in attrs.get("class", ""):
            self.plots.append(attrs["id"])
        if tag == "script" and "src" in attrs:
            self.script_sources.append(attrs["src"])
        if tag not in ("img", "meta", "br"):
            self.open.append(tag)

    def handle_endtag(self, tag):
        assert self.open and self.open[-1] == tag, f"</{tag}> closes <{self.open[-1] if self.open else None}>"
        self.open.pop()


def test_summary_holds_the_required_numbers(results):
    s = results.summary()
    for key in ("natural_frequencies_hz", "damping_ratios", "b_lim_min_grooving_m", "b_lim_min_turning_m", "dof_count"):
        assert key in s
    assert len(s["natural_frequencies_hz"]) == 3 and all(0 < z < 1 for z in s["damping_ratios"])
    assert s["dof_count"] == results.model.dof_count
    # The inertance is -ω² times the receptance: at a frequency far below every mode it is ~0.
    assert abs(results.inertance["u"][0]) < abs(results.inertance["u"]).max()
    assert_allclose(s["paper_b_lim_min_grooving_m"], 18.9e-3, rtol=1e-12)


def test_exact_roots_bracket_the_lobe_minimum(results):
    # The delay equation's rightmost root crosses the imaginary axis between 0.95 and 1.05 × b_lim,min
    # at the speed of the minimum, and the crossing frequency is the chatter frequency of eq. 8.
    s = results.summary()
    for op in ("grooving", "turning"):
        check = s["exact_check"][op]
        below, above = check["real_per_s"]
        assert below < 0 < above
        assert_allclose(check["width_m"], [0.95 * s[f"b_lim_min_{op}_m"], 1.05 * s[f"b_lim_min_{op}_m"]], rtol=1e-12)
        assert_allclose(check["freq_hz"], s[f"chatter_freq_hz_{op}"], rtol=0.02)


def test_delta_study_is_referred_to_the_papers_delta(results):
    # The paper's δ is one of the sweep's values, where the change measure is zero by construction;
    # elsewhere it is the largest inertance difference relative to the paper's peak.
    i = int(np.argmin(np.abs(results.delta - results.delta_paper)))
    assert_allclose(results.delta[i], 5e10, rtol=1e-12)
    for d in ("u", "v", "w"):
        change = results.delta_change(d)
        assert change[i] == 0.0
        h, ref = results.delta_inertance[d], results.delta_inertance[d][i]
        assert_allclose(change[0], np.abs(h[0] - ref).max() / np.abs(ref).max(), rtol=1e-12)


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


def test_all_figures_render_headless(results, paper_quick_out):
    # Drawn once, by the command (the shared run): each figure as PNG and SVG.
    assert set(all_figures(results)) == set(FIGURES)
    assert {p.stem for p in paper_quick_out.folder.glob("*.png")} == set(FIGURES)
    for name in FIGURES:
        assert (paper_quick_out.folder / f"{name}.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert "<svg" in (paper_quick_out.folder / f"{name}.svg").read_text(encoding="utf-8")[:1000]


def test_report_html_parses_and_draws_the_figures(results, paper_quick_out, tmp_path):
    # plotly is installed here: the command's report draws every figure interactively, Plotly.js inline
    text = (paper_quick_out.folder / "report.html").read_text(encoding="utf-8")
    parser = _Collector()
    parser.feed(text)
    assert parser.open == []
    assert parser.images == []
    assert parser.plots == [f"fig-{name}" for name in FIGURES]
    assert parser.script_sources == [] and "<link" not in text  # nothing loaded from anywhere
    assert text.count(interactive.plotly_js()) == 1
    for needle in (
        "Table V",
        "Assumptions",
        "Calibration",
        "calibrated",
        "The assumptions that matter most",
        f"{1e3 * results.b_lim_min_m('grooving'):.2f}",
        f"{1e3 * results.b_lim_min_m('turning'):.2f}",
    ):
        assert needle in text
    assert "not the one the calibration record describes" not in text
    assert render_report(results, {}).count("<img") == 0
    # the API writes the same report
    path = write_report(tmp_path / "report.html", results, interactive_figures=True)
    assert path.read_text(encoding="utf-8") == text


def test_static_report_embeds_the_png_files(results, paper_quick_out, tmp_path):
    pngs = {n: (paper_quick_out.folder / f"{n}.png").read_bytes() for n in FIGURES}
    text = write_report(tmp_path / "report.html", results, pngs=pngs, interactive_figures=False).read_text("utf-8")
    parser = _Collector()
    parser.feed(text)
    assert parser.open == [] and parser.plots == [] and "Plotly" not in text
    # the very PNG files the command wrote (one rendering per figure)
    assert parser.images == [
        "data:image/png;base64," + base64.b64encode(pngs[name]).decode("ascii") for name in FIGURES
    ]


@pytest.fixture
def quick_paper(results, monkeypatch):
    """``chatterlab paper`` with the shared analyses and no figures: only the command's files are under test."""
    import chatterlab.models.paper
    import chatterlab.report.figures

    monkeypatch.setattr(chatterlab.models.paper, "paper_results", lambda model, **sizes: results)
    monkeypatch.setattr(chatterlab.report.figures, "all_figures", lambda results: {})


def test_cli_paper_writes_everything(paper_quick_out):
    out = paper_quick_out.folder
    summary = json.loads((out / "summary.json").read_text())
    assert summary["dof_count"] > 0 and len(summary["damping_ratios"]) == 3
    for name in (
        "report.html",
        "lobes_grooving.png",
        "lobes_grooving.svg",
        "table_v.csv",
        "inertance_u.csv",
        "stroke_U.csv",
    ):
        assert (out / name).stat().st_size > 0
    assert "b_lim,min" in paper_quick_out.stdout


def test_cli_paper_creates_and_replaces_its_own_folder(quick_paper, tmp_path):
    out = tmp_path / "missing" / "results"  # missing folders are created
    assert main(["paper", "--out", str(out), "--quick"]) == 0
    assert (out / "summary.json").stat().st_size > 0 and (out / "report.html").stat().st_size > 0
    # A second run replaces its own earlier output, stale files included.
    (out / "stale.txt").write_text("from an earlier run")
    assert main(["paper", "--out", str(out), "--quick"]) == 0
    assert not (out / "stale.txt").exists() and (out / "report.html").is_file()
    assert not [p for p in out.parent.iterdir() if p.name.startswith(".")]  # no temporary folder left


def test_cli_paper_never_replaces_a_folder_of_the_users(quick_paper, tmp_path, capsys, monkeypatch):
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("keep me")
    assert main(["paper", "--out", str(mine), "--quick"]) == 2
    assert "is not a chatterlab output folder" in capsys.readouterr().err
    assert [p.name for p in mine.iterdir()] == ["notes.txt"]
    monkeypatch.chdir(mine)
    for here in (".", str(mine), str(tmp_path)):  # the current folder and its ancestors
        assert main(["paper", "--out", here, "--quick"]) == 2
        assert "refusing to replace the current, home or root folder" in capsys.readouterr().err
    assert [p.name for p in mine.iterdir()] == ["notes.txt"]


@pytest.mark.parametrize(
    ("flags", "plotly_installed", "said"),
    [
        ((), True, "(interactive figures)"),
        (("--static-report",), True, "(static figures)"),
        ((), False, "(static figures: plotly is not installed; pip install 'chatterlab[web]' for interactive ones)"),
    ],
)
def test_cli_paper_says_which_report_it_wrote(
    quick_paper, tmp_path, capsys, monkeypatch, flags, plotly_installed, said
):
    monkeypatch.setattr(interactive, "available", lambda: plotly_installed)
    monkeypatch.setattr(interactive, "all_figures", lambda results: {"stroke": interactive.stroke(results)})
    out = tmp_path / "results"
    assert main(["paper", "--out", str(out), "--quick", *flags]) == 0
    assert capsys.readouterr().out.splitlines()[-1] == f"report: {out / 'report.html'} {said}"
    text = (out / "report.html").read_text(encoding="utf-8")
    assert ('<div id="fig-stroke" class="plotly-graph-div"' in text) == (said == "(interactive figures)")
    assert ("Plotly.newPlot" in text) == (said == "(interactive figures)")
