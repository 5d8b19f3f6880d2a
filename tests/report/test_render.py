"""``png_and_svg``: a figure's PNG and SVG from one drawing, the PNG that of ``savefig``."""

import io
import re

import numpy as np
from matplotlib.figure import Figure
from numpy.testing import assert_allclose

from chatterlab.report import figures as paper_figures
from chatterlab.report._render import png_and_svg
from chatterlab.report.figures import png_bytes, save_figures

_NUMBER = re.compile(r"-?\d+(?:\.\d+)?(?:e[-+]?\d+)?")
# Names the SVG writer makes up (salted hashes) and its time stamp.
_MADE_UP = re.compile(r'(id="[^"]*"|url\(#[^)]*\)|href="#[^"]*"|<dc:date>[^<]*</dc:date>)')


def _skeleton(svg: str) -> tuple[str, np.ndarray]:
    """The SVG with every number replaced by ``#`` (and made-up names by ``ID``), and the numbers."""
    text = _MADE_UP.sub("ID", svg)
    return _NUMBER.sub("#", text), np.array([float(x) for x in _NUMBER.findall(text)])


def _savefig_svg(fig) -> str:
    out = io.StringIO()
    fig.savefig(out, format="svg")
    return out.getvalue()


def test_one_drawing_gives_savefigs_png_and_the_same_svg(paper_quick):
    # The lobe diagram (lines, a hatched fill, legend) and the stroke study (markers).
    for make in (lambda r: paper_figures.lobe_diagram(r, "grooving"), paper_figures.stroke):
        png, svg = png_and_svg(make(paper_quick), dpi=110)
        assert png == png_bytes(make(paper_quick), dpi=110)
        ours, reference = _skeleton(svg), _skeleton(_savefig_svg(make(paper_quick)))
        assert ours[0] == reference[0]  # the same elements, styles and text, in the same order
        # Coordinates in points: the same but where the layout follows text extents, which come
        # from the PNG's renderer (hinted at 110 dpi) instead of the SVG's: labels and legend
        # entries move by a few points.
        difference = np.abs(ours[1] - reference[1])
        assert difference.max() < 6.0
        assert np.mean(difference < 1e-4) > 0.95


def test_save_figures_draws_each_figure_once(paper_quick, tmp_path, monkeypatch):
    draws = []
    draw = Figure.draw
    monkeypatch.setattr(Figure, "draw", lambda self, renderer: (draws.append(self), draw(self, renderer))[1])
    figures = {"table_v": paper_figures.table_v(paper_quick), "stroke": paper_figures.stroke(paper_quick)}
    save_figures(figures, tmp_path, workers=1)
    assert draws == list(figures.values())
    assert (tmp_path / "stroke.svg").read_text(encoding="utf-8").lstrip().startswith("<?xml")


def test_a_figure_it_cannot_draw_for_both_is_drawn_once_per_file():
    # An image is a drawing call the one-drawing renderer does not pass on: savefig's two drawings.
    def make():
        fig = Figure(figsize=(3, 2))
        ax = fig.subplots()
        ax.imshow(np.arange(12.0).reshape(3, 4))
        ax.plot([0, 3], [0, 2], "r-")
        return fig

    png, svg = png_and_svg(make(), dpi=80)
    assert png == png_bytes(make(), dpi=80)
    ours, reference = _skeleton(svg), _skeleton(_savefig_svg(make()))
    assert ours[0] == reference[0]
    assert_allclose(ours[1], reference[1], rtol=0, atol=0)


def test_log_axis_labels_are_plain_text_powers_of_ten(paper_quick):
    # Drawn without mathtext (its parser cost as much as a figure): 10⁹ … 10¹¹ as Unicode superscripts.
    fig = paper_figures.delta_sensitivity(paper_quick)
    png_and_svg(fig, dpi=50)
    axis = fig.axes[0].xaxis
    labels = {t.get_text() for t, x in zip(axis.get_ticklabels(), axis.get_ticklocs()) if 1e9 <= x <= 1e11}
    assert labels == {"10⁹", "10¹⁰", "10¹¹"}
