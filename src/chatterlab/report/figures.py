"""Figures of the paper report, each from a :class:`~chatterlab.models.paper.PaperResults`.

Every function returns a new matplotlib ``Figure`` with a fixed layout (never shown; works headless
with ``MPLBACKEND=Agg``); :func:`all_figures` returns them by file name and :func:`save_figures` writes
them as PNG and SVG, both from one drawing of each figure.  The interactive figures of ``report.html`` are
:mod:`chatterlab.report.interactive`'s.
"""

from __future__ import annotations

import io
import multiprocessing
import os
import sys
from collections.abc import Mapping
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from chatterlab.models.paper import DIRECTIONS, OPERATIONS, PaperResults
from chatterlab.report._drawn import drawn_diagram
from chatterlab.report._render import png_and_svg

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = [
    "table_v",
    "inertance",
    "lobe_diagram",
    "delta_sensitivity",
    "stroke",
    "all_figures",
    "save_figures",
    "png_bytes",
]

_PAPER_FIG = {"u": 6, "v": 7, "w": 8}


def _figure(
    size_in: tuple[float, float],
    nrows: int = 1,
    ncols: int = 1,
    *,
    margins_in: tuple[float, float, float, float] = (0.8, 0.15, 0.55, 0.45),
    gaps_in: tuple[float, float] = (0.0, 0.0),
    sharex: bool = False,
):
    """A figure of ``size_in`` (width, height, inches) and its ``nrows`` × ``ncols`` axes, laid out fixed.

    ``margins_in`` — left, right, bottom, top — and ``gaps_in`` — between columns, between rows —
    are in inches, sized for this module's labels at the default font size.  A fixed layout instead
    of the constrained one: the constrained layout measured every label of a figure before each draw,
    a third of the report's drawing time.  ``tests/report/test_figure_path.py`` checks that no label
    leaves its figure or runs into the next axes.  Returns ``(figure, axes)`` as ``Figure.subplots``.
    """
    from matplotlib.figure import Figure

    width, height = size_in
    left, right, bottom, top = margins_in
    gap_w, gap_h = gaps_in
    axes_w = (width - left - right - (ncols - 1) * gap_w) / ncols
    axes_h = (height - bottom - top - (nrows - 1) * gap_h) / nrows
    grid = {
        "left": left / width,
        "right": 1 - right / width,
        "bottom": bottom / height,
        "top": 1 - top / height,
        "wspace": gap_w / axes_w,  # matplotlib's gaps are fractions of the mean axes size
        "hspace": gap_h / axes_h,
    }
    fig = Figure(figsize=size_in)
    return fig, fig.subplots(nrows, ncols, sharex=sharex, gridspec_kw=grid)


_SUPERSCRIPTS = str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹")


def _power_of_ten(value: float, _position=None) -> str:
    """A log axis' decade label as plain text, ``10¹⁰``: matplotlib's own is mathtext, whose parser
    costs as much to set up and run as drawing a figure."""
    exponent = round(float(np.log10(value))) if value > 0 else 0
    return f"10{str(exponent).translate(_SUPERSCRIPTS)}" if value > 0 and np.isclose(value, 10.0**exponent) else ""


def table_v(results: PaperResults) -> Figure:
    """Table V side by side: measured, paper-calculated and chatterlab frequencies and damping."""
    t = results.table_v
    fig, (ax_f, ax_z) = _figure((8, 3.4), 1, 2, margins_in=(0.6, 0.1, 0.35, 0.4), gaps_in=(0.7, 0.0))
    x = np.arange(len(t["freq_hz"]))
    for k, (label, f, z) in enumerate(
        (
            ("measured", t["measured_freq_hz"], t["measured_damping"]),
            ("paper, calculated", t["paper_freq_hz"], t["paper_damping"]),
            ("chatterlab", t["freq_hz"], t["damping"]),
        )
    ):
        ax_f.bar(x + (k - 1) * 0.27, f, width=0.27, label=label)
        ax_z.bar(x + (k - 1) * 0.27, 100 * np.asarray(z), width=0.27, label=label)
    names = [f"mode {i + 1} ({d})" for i, d in enumerate(t["directions"])]
    for ax, ylabel in ((ax_f, "natural frequency [Hz]"), (ax_z, "modal damping [%]")):
        ax.set_xticks(x, names)
        ax.set_ylabel(ylabel)
        ax.grid(True, axis="y", alpha=0.3)
    ax_f.legend(fontsize="small")
    fig.suptitle("Table V: natural frequencies and modal damping")
    return fig


def inertance(results: PaperResults, direction: str) -> Figure:
    """Real and imaginary inertance at the tool in ``direction`` (the paper's Figs. 6–8).

    Direct FRF with the drives coupled and with the rotors held, and the swept-sine estimate of eq. 26
    (drives coupled) over the band the chirp covers well, drawn thin and dotted over the first.
    """
    fig, (ax_re, ax_im) = _figure((8, 5), 2, 1, margins_in=(0.75, 0.1, 0.5, 0.35), gaps_in=(0.0, 0.12), sharex=True)
    f = results.freq_hz
    for key, label, style in ((direction, "drives coupled", "-"), (f"{direction} (no drives)", "rotors held", "--")):
        h = results.inertance[key]
        ax_re.plot(f, h.real, style, label=label)
        ax_im.plot(f, h.imag, style, label=label)
    est = results.swept_sine.get(direction)
    if est is not None:
        lo, hi = results.swept_sine_band_hz
        label = f"swept sine, eq. 26 ({lo:.0f}–{hi:.0f} Hz)"
        h = est.values[0, 0]
        ax_re.plot(est.freq_hz, h.real, ":", color="k", lw=1.0, label=label)
        ax_im.plot(est.freq_hz, h.imag, ":", color="k", lw=1.0, label=label)
    for fi in results.table_v["paper_freq_hz"]:
        for ax in (ax_re, ax_im):
            ax.axvline(fi, color="0.7", lw=0.8, zorder=0)
    ax_re.set_ylabel("Re [m/(s²·N)]")
    ax_im.set_ylabel("Im [m/(s²·N)]")
    ax_im.set_xlabel("frequency [Hz]  (grey: Table V, paper)")
    for ax in (ax_re, ax_im):
        ax.grid(True, alpha=0.3)
    ax_re.legend(fontsize="small")
    fig.suptitle(f"Inertance at the tool, {direction} direction (cf. paper Fig. {_PAPER_FIG.get(direction, '')})")
    return fig


def lobe_diagram(results: PaperResults, operation: str) -> Figure:
    """Lobe diagram (Fig. 9) of ``operation`` with the drives coupled, and the envelope without them."""
    fig, ax = _figure((8, 4.5), margins_in=(0.65, 0.25, 0.5, 0.3))
    with_drive = drawn_diagram(results.lobes[(operation, True)])
    without = results.lobes[(operation, False)]
    with_drive.plot(ax=ax)
    ax.plot(
        without.speed_rpm, 1e3 * without.b_lim_envelope_m, "--", color="tab:red", lw=1.2, label="envelope, rotors held"
    )
    if operation == "grooving":
        paper = 1e3 * results.summary()["paper_b_lim_min_grooving_m"]
        ax.axhline(paper, color="tab:green", lw=1.0, ls="-.", label=f"paper: b_lim,min = {paper:.1f} mm")
        ax.set_ylim(top=max(ax.get_ylim()[1], 1.2 * paper))
    ax.legend(fontsize="small", loc="upper right")
    ax.set_title(f"Lobe diagram, {operation} ({'u' if operation == 'grooving' else 'w'} direction), drives coupled")
    return fig


def delta_sensitivity(results: PaperResults) -> Figure:
    """b_lim,min and the inertances for δ = 10⁹ … 10¹¹ N·s/m³ (the paper's Ch. VII conclusion)."""
    fig, (ax_b, ax_u, ax_w) = _figure((12, 4), 1, 3, margins_in=(0.6, 0.1, 0.5, 0.35), gaps_in=(0.85, 0.0))
    for op in OPERATIONS:
        ax_b.semilogx(results.delta, 1e3 * results.delta_b_lim_m[op], "o-", label=op)
    ax_b.axvline(results.delta_paper, color="k", lw=0.8, ls=":", label="paper")
    ax_b.xaxis.set_major_formatter(_power_of_ten)
    ax_b.set_xlabel("specific damping coefficient δ [N·s/m³]")
    ax_b.set_ylabel("b_lim,min [mm]")
    ax_b.grid(True, which="both", alpha=0.3)
    ax_b.legend(fontsize="small")
    for ax, d in ((ax_u, "u"), (ax_w, "w")):
        for dv, h in zip(results.delta, results.delta_inertance[d]):
            paper = np.isclose(dv, results.delta_paper)
            ax.plot(
                results.freq_hz,
                np.abs(h),
                "k" if paper else "-",
                lw=1.6 if paper else 0.9,
                label=f"δ = {dv:.1e}" + (" (paper)" if paper else ""),
            )
        ax.set_xlabel("frequency [Hz]")
        ax.set_ylabel(f"|inertance {d}| [m/(s²·N)]")
        ax.grid(True, alpha=0.3)
    ax_u.legend(fontsize="x-small")
    fig.suptitle("Sensitivity to the dovetail oil-film damping δ")
    return fig


def stroke(results: PaperResults) -> Figure:
    """b_lim,min as the nuts travel: grooving against the U nut, turning against the W nut."""
    fig, ax = _figure((8, 3.6), margins_in=(0.65, 0.25, 0.5, 0.3))
    for axis, op in (("U", "grooving"), ("W", "turning")):
        ax.plot(
            results.stroke_mm[axis], 1e3 * results.stroke_b_lim_m[axis], "o-", label=f"{op} vs. {axis}-nut distance"
        )
    ax.set_xlabel("nut distance from the screw support l [mm]")
    ax.set_ylabel("b_lim,min [mm]")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize="small")
    ax.set_title("b_lim,min along the strokes (screw stiffness ∝ 1/l)")
    return fig


def all_figures(results: PaperResults) -> dict[str, Figure]:
    """All report figures by file stem."""
    out = {"table_v": table_v(results)}
    for d in DIRECTIONS:
        out[f"inertance_{d}"] = inertance(results, d)
    for op in OPERATIONS:
        out[f"lobes_{op}"] = lobe_diagram(results, op)
    out["delta_sensitivity"] = delta_sensitivity(results)
    out["stroke"] = stroke(results)
    return out


def png_bytes(figure: Figure, *, dpi: int = 110) -> bytes:
    """The figure as PNG bytes."""
    buf = io.BytesIO()
    figure.savefig(buf, format="png", dpi=dpi)
    return buf.getvalue()


#: The figures a forked worker of :func:`save_figures` draws from (inherited, never pickled).
_FORKED: Mapping[str, Figure] | None = None


def save_figures(
    figures: Mapping[str, Figure], folder: Path, *, dpi: int = 110, workers: int | None = None
) -> dict[str, bytes]:
    """Write each figure as ``<name>.png`` (``dpi``) and ``<name>.svg`` into ``folder``; returns the PNG bytes.

    Drawing dominates the figures' cost, so each figure is drawn once for both files
    (:func:`chatterlab.report._render.png_and_svg`; the PNG is the one ``savefig`` writes): this
    module's figures have a fixed layout; a figure with a layout engine (constrained, tight) is laid
    out once, by that drawing.  The PNG bytes are returned for a static report to embed instead of
    rendering the figure again.  With ``workers`` ≥ 2
    (default: 2 when the machine has two cores or more) a forked process draws about half of the
    figures meanwhile (on Linux, where forking a process with matplotlib loaded is safe; elsewhere
    they are drawn here one by one).
    """
    names = list(figures)
    n_workers = min(2, _cores()) if workers is None else int(workers)
    if n_workers < 2 or len(names) < 2 or not sys.platform.startswith("linux"):  # fork is safe on Linux
        return {name: _save_one(figures[name], folder, name, dpi) for name in names}
    global _FORKED
    _FORKED = figures
    try:
        # The worker is forked at the first submit and inherits the figures: nothing is pickled
        # but the name on the way there and the PNG bytes on the way back.
        here, there = _halves(figures)
        with ProcessPoolExecutor(max_workers=1, mp_context=multiprocessing.get_context("fork")) as pool:
            away = {name: pool.submit(_save_forked, name, folder, dpi) for name in there}
            pngs = {name: _save_one(figures[name], folder, name, dpi) for name in here}
            pngs.update({name: job.result() for name, job in away.items()})
    finally:
        _FORKED = None
    return {name: pngs[name] for name in names}


def _halves(figures: Mapping[str, Figure]) -> tuple[list[str], list[str]]:
    """Two lists of names with about the same drawing work, the number of axes taken as its measure."""
    sides: tuple[list[str], list[str]] = ([], [])
    load = [0, 0]
    for name in sorted(figures, key=lambda n: -len(figures[n].axes)):  # largest first, to the lighter side
        side = int(load[1] < load[0])
        sides[side].append(name)
        load[side] += len(figures[name].axes)
    return sides


def _save_forked(name: str, folder: Path, dpi: int) -> bytes:
    assert _FORKED is not None  # set by save_figures before it forks this worker
    return _save_one(_FORKED[name], folder, name, dpi)


def _save_one(fig: Figure, folder: Path, name: str, dpi: int) -> bytes:
    png, svg = png_and_svg(fig, dpi=dpi)
    (folder / f"{name}.png").write_bytes(png)
    (folder / f"{name}.svg").write_text(svg, encoding="utf-8")
    return png


def _cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1
