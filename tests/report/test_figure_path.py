"""The figure path of ``chatterlab paper``: fixed layouts, one drawing per file, one decimation of the lobes."""

import numpy as np
from matplotlib.layout_engine import ConstrainedLayoutEngine
from numpy.testing import assert_allclose

from chatterlab.dynamics import Structure
from chatterlab.process import OrthogonalCut, lobes
from chatterlab.report import figures as paper_figures
from chatterlab.report.figures import png_bytes, save_figures, table_v


def test_save_figures_lays_out_nothing_and_returns_the_png_it_wrote(paper_quick, tmp_path, monkeypatch):
    # The report's figures have a fixed layout: no constrained layout runs at any draw (formerly one
    # per figure and file, then one per figure).  A figure that has a layout engine is laid out by
    # its PNG draw only, and its SVG drawn where that layout put the axes.
    layouts = []
    execute = ConstrainedLayoutEngine.execute
    monkeypatch.setattr(ConstrainedLayoutEngine, "execute", lambda self, fig: (layouts.append(fig), execute(self, fig)))
    figures = {"table_v": table_v(paper_quick), "stroke": paper_figures.stroke(paper_quick)}
    pngs = save_figures(figures, tmp_path, workers=1)
    assert layouts == []
    for name in figures:
        assert (tmp_path / f"{name}.png").read_bytes() == pngs[name]
        assert (tmp_path / f"{name}.svg").read_text(encoding="utf-8").lstrip().startswith("<?xml")
    laid_out, fresh = table_v(paper_quick), table_v(paper_quick)
    for fig in (laid_out, fresh):
        fig.set_layout_engine("constrained")
    save_figures({"constrained": laid_out}, tmp_path, workers=1)
    assert layouts == [laid_out]
    png_bytes(fresh, dpi=110)
    for ax, ref in zip(laid_out.axes, fresh.axes):
        assert_allclose(ax.get_position().bounds, ref.get_position().bounds, rtol=1e-12, atol=1e-12)


def test_fixed_layouts_keep_every_label_inside_and_apart(paper_quick):
    # Each axes with its tick labels, axis labels, title and legend (its tight box) lies inside its
    # figure and overlaps no other axes' box: the fixed margins and gaps are wide enough.
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    for name, fig in paper_figures.all_figures(paper_quick).items():
        renderer = FigureCanvasAgg(fig).get_renderer()
        boxes = [ax.get_tightbbox(renderer) for ax in fig.axes]
        for k, box in enumerate(boxes):
            assert fig.bbox.x0 <= box.x0 and box.x1 <= fig.bbox.x1, f"{name}: axes {k} sticks out sideways"
            assert fig.bbox.y0 <= box.y0 and box.y1 <= fig.bbox.y1, f"{name}: axes {k} sticks out vertically"
            for other in boxes[k + 1 :]:
                assert not box.overlaps(other), f"{name}: axes {k} runs into another"


def test_report_lobes_are_decimated_once_to_the_same_lines(paper_quick):
    # The PNG and the interactive lobe diagram share one decimation; decimating the drawn lobes again
    # (as LobeDiagram.plot does) keeps every point, so both draw what diagram.drawn_lobes() gives.
    from chatterlab.report._drawn import drawn_diagram

    diagram = paper_quick.lobes[("grooving", True)]
    drawn = drawn_diagram(diagram)
    assert drawn_diagram(diagram) is drawn
    once, twice = diagram.drawn_lobes(), drawn.drawn_lobes()
    assert len(once) == len(twice) == len(drawn.lobes) == len(diagram.lobes)
    for a, b in zip(once, twice):
        assert a.N == b.N
        assert_allclose(b.speed_rpm, a.speed_rpm, rtol=0, atol=0)
        assert_allclose(b.b_lim_m, a.b_lim_m, rtol=0, atol=0)
        assert_allclose(b.chatter_freq_hz, a.chatter_freq_hz, rtol=0, atol=0)
    assert_allclose(drawn.b_lim_envelope_m, diagram.b_lim_envelope_m, rtol=0, atol=0)


def test_two_processes_write_the_same_files(paper_quick, tmp_path):
    one, two = tmp_path / "one", tmp_path / "two"
    one.mkdir(), two.mkdir()
    make = {"table_v": table_v, "stroke": paper_figures.stroke}  # the two cheapest: one here, one forked
    serial = save_figures({name: f(paper_quick) for name, f in make.items()}, one, workers=1)
    forked = save_figures({name: f(paper_quick) for name, f in make.items()}, two, workers=2)
    assert list(forked) == list(serial) == list(make)
    for name in make:
        assert forked[name] == serial[name] == (two / f"{name}.png").read_bytes()
        assert (two / f"{name}.svg").stat().st_size > 0


def test_lobes_are_drawn_as_one_line_through_every_lobe():
    # every lobe as drawn (decimated for the plot, LobeDiagram.drawn_lobes) in one NaN-separated line
    s = Structure.from_modal([500.0], [0.03], k=[2e7], directions=("u",))
    diagram = lobes(s, OrthogonalCut(1e9, [1.0], [1.0], ("u",)), speed_rpm=(3000.0, 12000.0), n_speeds=50)
    assert len(diagram.lobes) > 2
    ax = diagram.plot()
    grey = [line for line in ax.lines if line.get_color() == "0.6"]
    assert len(grey) == 1
    x, y = (np.asarray(a, dtype=float) for a in grey[0].get_data())
    breaks = np.flatnonzero(np.isnan(x))
    drawn = diagram.drawn_lobes()
    assert breaks.size == len(drawn) == len(diagram.lobes)
    assert_allclose(x[~np.isnan(x)], np.concatenate([lobe.speed_rpm for lobe in drawn]), rtol=1e-15)
    assert_allclose(y[~np.isnan(x)], np.concatenate([1e3 * lobe.b_lim_m for lobe in drawn]), rtol=1e-15)
