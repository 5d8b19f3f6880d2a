"""The figure path of ``chatterlab paper``: each figure laid out once, one PNG rendering for file and report."""

import numpy as np
from matplotlib.layout_engine import ConstrainedLayoutEngine
from numpy.testing import assert_allclose

from chatterlab.dynamics import Structure
from chatterlab.process import OrthogonalCut, lobes
from chatterlab.report import figures as paper_figures
from chatterlab.report.figures import png_bytes, save_figures, table_v


def test_save_figures_lays_out_once_and_returns_the_png_it_wrote(paper_quick, tmp_path, monkeypatch):
    layouts = []
    execute = ConstrainedLayoutEngine.execute
    monkeypatch.setattr(ConstrainedLayoutEngine, "execute", lambda self, fig: (layouts.append(fig), execute(self, fig)))
    figures = {"table_v": table_v(paper_quick), "stroke": paper_figures.stroke(paper_quick)}
    pngs = save_figures(figures, tmp_path, workers=1)
    assert len(layouts) == 2  # formerly one per savefig and one more for the report's PNG: 6
    for name in figures:
        assert (tmp_path / f"{name}.png").read_bytes() == pngs[name]
        assert (tmp_path / f"{name}.svg").read_text(encoding="utf-8").lstrip().startswith("<?xml")
    # the SVG is drawn where the constrained layout put the axes: the same as a fresh layout gives
    fresh = table_v(paper_quick)
    png_bytes(fresh, dpi=110)
    for ax, ref in zip(figures["table_v"].axes, fresh.axes):
        assert_allclose(ax.get_position().bounds, ref.get_position().bounds, rtol=1e-12, atol=1e-12)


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
