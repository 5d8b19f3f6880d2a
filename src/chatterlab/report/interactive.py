"""Interactive figures of the paper report, as Plotly.js figures of a :class:`~chatterlab.models.paper.PaperResults`.

The same eight figures as :mod:`chatterlab.report.figures`, by the same names, drawn by Plotly.js in
the browser: zoom, pan, curves toggled from the legend, and hover labels that read the numbers of the
API — on the lobe diagram speed (rpm), limit width (mm), chatter frequency (Hz) and lobe number N.
:func:`lobe_figure` draws any :class:`~chatterlab.process.LobeDiagram` that way, not only the paper's.

A figure is a plain Plotly.js figure, ``{"data": [traces], "layout": {...}}``, JSON-ready: arrays
travel as typed binary arrays (``{"dtype": "f8", "bdata": base64}``, Plotly.js ≥ 2.28), so a hover
label shows the float64 value the API computed and the file stays compact.  :func:`figure_html`
gives a figure's ``<div>`` and script, :func:`plotly_js` the Plotly.js bundle shipped inside the
plotly package, embedded once in ``report.html``, so the report needs no network.  Only that bundle
comes from plotly (the extra ``web``: ``pip install chatterlab[web]``), imported when it is asked
for; :func:`available` says whether it is installed.  The figures are built here rather than with
``plotly.graph_objects``, whose validation of every property cost about 1 s for these eight.
"""

from __future__ import annotations

import base64
import importlib.util
import json
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

from chatterlab.models.paper import DIRECTIONS, OPERATIONS, PaperResults
from chatterlab.report._drawn import drawn_diagram

if TYPE_CHECKING:
    from chatterlab.process import LobeDiagram

__all__ = [
    "available",
    "plotly_js",
    "table_v",
    "inertance",
    "lobe_figure",
    "lobe_diagram",
    "delta_sensitivity",
    "stroke",
    "all_figures",
    "figure_html",
    "LOBE_HOVER",
]

_PAPER_FIG = {"u": 6, "v": 7, "w": 8}
#: matplotlib's tab10, so that the curves have the colours of the PNG figures.
_COLORS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf")
_GREY_LINE = {"color": "rgba(120,120,120,0.45)", "width": 1}
_GRID = "#EBF0F8"
#: Hover label of every lobe-diagram curve; customdata holds (chatter frequency Hz, lobe number N).
LOBE_HOVER = (
    "speed %{x:.1f} rpm<br>b<sub>lim</sub> %{y:.3f} mm<br>chatter %{customdata[0]:.1f} Hz"
    "<br>lobe N = %{customdata[1]:.0f}<extra>%{fullData.name}</extra>"
)


def available() -> bool:
    """Whether plotly (the extra ``web``, the source of Plotly.js) is installed, without importing it."""
    return importlib.util.find_spec("plotly") is not None


def plotly_js() -> str:
    """The minified Plotly.js bundle shipped inside the plotly package (about 5 MB of text)."""
    from plotly.offline import get_plotlyjs

    return get_plotlyjs()


def _array(values) -> dict:
    """A Plotly.js typed array: float64, little-endian, base64; a 2-D array keeps its shape."""
    a = np.ascontiguousarray(values, dtype="<f8")
    spec = {"dtype": "f8", "bdata": base64.b64encode(a.tobytes()).decode("ascii")}
    if a.ndim > 1:
        spec["shape"] = ", ".join(str(n) for n in a.shape)
    return spec


def _line(x, y, name: str, *, hover: str | None, axes: tuple[str, str] = ("x", "y"), **props) -> dict:
    """A Plotly.js scatter trace of lines; ``hover`` its hovertemplate (None: no hover label)."""
    trace = {"type": "scatter", "mode": "lines", "name": name, "x": _array(x), "y": _array(y)}
    trace["xaxis"], trace["yaxis"] = axes
    if hover is None:
        trace["hoverinfo"] = "skip"
    else:
        trace["hovertemplate"] = hover
    trace.update(props)
    return trace


def _axis(title: str, **props) -> dict:
    axis = {"title": {"text": title}, "gridcolor": _GRID, "linecolor": "#BBBBBB", "zeroline": False, "ticks": "outside"}
    axis.update(props)
    return axis


def _grid(rows: int, cols: int, *, gap_x: float = 0.08, gap_y: float = 0.08) -> list[tuple[str, str, dict, dict]]:
    """Cells of a ``rows`` × ``cols`` grid, row by row: (x axis id, y axis id, x axis, y axis) layout pieces.

    The gaps are fractions of the plotting area.  Cell k (from 0) has axes ``x{k+1}``/``y{k+1}``
    (``x``/``y`` for the first), each anchored to the other.
    """
    cells = []
    width, height = (1 - gap_x * (cols - 1)) / cols, (1 - gap_y * (rows - 1)) / rows
    for k in range(rows * cols):
        r, c = divmod(k, cols)
        suffix = "" if k == 0 else str(k + 1)
        x0, y1 = c * (width + gap_x), 1 - r * (height + gap_y)
        x_axis = {"domain": [x0, x0 + width], "anchor": f"y{suffix}"}
        y_axis = {"domain": [y1 - height, y1], "anchor": f"x{suffix}"}
        cells.append((f"x{suffix}", f"y{suffix}", x_axis, y_axis))
    return cells


def _layout_key(axis_id: str) -> str:
    """Layout key of a trace's axis id: ``x2`` → ``xaxis2``."""
    return f"{axis_id[0]}axis{axis_id[1:]}"


def _figure(traces: list[dict], title: str, height_px: int, axes: dict[str, dict], **layout) -> dict:
    """A Plotly.js figure; ``axes`` maps layout keys (``xaxis``, ``yaxis2`` …) to axis layouts."""
    fig_layout = {
        "title": {"text": title, "x": 0.5, "xanchor": "center"},
        "height": height_px,
        "margin": {"l": 70, "r": 20, "t": 60, "b": 55},
        "legend": {"font": {"size": 11}},
        "hovermode": "closest",
        "plot_bgcolor": "white",
        "paper_bgcolor": "white",
        "font": {"color": "#2a3f5f"},
        "hoverlabel": {"align": "left"},
        **axes,
        **layout,
    }
    return {"data": traces, "layout": fig_layout}


def _vlines(xs, axes: tuple[str, str], line: dict) -> list[dict]:
    """Vertical lines at ``xs`` across the whole height of the subplot ``axes`` (x id, y id): layout shapes."""
    x_id, y_id = axes
    return [
        {"type": "line", "xref": x_id, "yref": f"{y_id} domain", "x0": float(x), "x1": float(x), "y0": 0, "y1": 1}
        | {"line": line, "layer": "below"}
        for x in xs
    ]


def table_v(results: PaperResults) -> dict:
    """Table V as grouped bars: measured, paper-calculated and chatterlab frequencies (Hz) and damping (%).

    Parameters
    ----------
    results : PaperResults
        The analyses of the paper.
    """
    t = results.table_v
    names = [f"mode {i + 1} ({d})" for i, d in enumerate(t["directions"])]
    (xf, yf, x_f, y_f), (xz, yz, x_z, y_z) = _grid(1, 2, gap_x=0.12)
    traces = []
    for color, (label, f, z) in zip(
        _COLORS,
        (
            ("measured", t["measured_freq_hz"], t["measured_damping"]),
            ("paper, calculated", t["paper_freq_hz"], t["paper_damping"]),
            ("chatterlab", t["freq_hz"], t["damping"]),
        ),
    ):
        common = {"type": "bar", "name": label, "legendgroup": label, "marker": {"color": color}, "x": names}
        traces.append(common | {"y": _array(f), "hovertemplate": "%{x}: %{y:.1f} Hz", "xaxis": xf, "yaxis": yf})
        traces.append(
            common
            | {"y": _array(100 * np.asarray(z, dtype=float)), "hovertemplate": "%{x}: ζ = %{y:.2f} %"}
            | {"xaxis": xz, "yaxis": yz, "showlegend": False}
        )
    axes = {
        "xaxis": _axis("") | x_f,
        "yaxis": _axis("natural frequency [Hz]") | y_f,
        "xaxis2": _axis("") | x_z,
        "yaxis2": _axis("modal damping [%]") | y_z,
    }
    return _figure(traces, "Table V: natural frequencies and modal damping", 380, axes, barmode="group")


def inertance(results: PaperResults, direction: str) -> dict:
    """Real and imaginary inertance at the tool in ``direction`` (Figs. 6–8), m/(s²·N), against Hz.

    Drives coupled, rotors held, and the swept-sine estimate of eq. 26 over its band; grey lines at
    the paper's Table V frequencies.  A legend entry toggles a curve in both panels, which zoom together.

    Parameters
    ----------
    results : PaperResults
        The analyses of the paper.
    direction : {"u", "v", "w"}
        Direction at the tool.
    """
    (_, y_re_id, _, y_re), (_, y_im_id, x_im, y_im) = _grid(2, 1, gap_y=0.06)  # one x axis, at the bottom
    curves = [
        ("drives coupled", results.freq_hz, results.inertance[direction], {"color": _COLORS[0], "width": 1.8}),
        (
            "rotors held",
            results.freq_hz,
            results.inertance[f"{direction} (no drives)"],
            {"color": _COLORS[1], "width": 1.6, "dash": "dash"},
        ),
    ]
    est = results.swept_sine.get(direction)
    if est is not None:
        lo, hi = results.swept_sine_band_hz
        label = f"swept sine, eq. 26 ({lo:.0f}–{hi:.0f} Hz)"
        curves.append((label, est.freq_hz, est.values[0, 0], {"color": "black", "width": 1.0, "dash": "dot"}))
    traces = []
    for label, f, h, line in curves:
        for y_id, part, values in ((y_re_id, "Re", h.real), (y_im_id, "Im", h.imag)):
            traces.append(
                _line(
                    f,
                    values,
                    label,
                    hover=f"%{{x:.2f}} Hz<br>{part} %{{y:.4g}} m/(s²·N)<extra>{label}</extra>",
                    axes=("x", y_id),
                    legendgroup=label,
                    showlegend=y_id == y_re_id,
                    line=line,
                )
            )
    # one shared x axis for both panels: zooming one zooms the other
    axes = {
        "xaxis": _axis("frequency [Hz]  (grey: Table V, paper)") | x_im,
        "yaxis": _axis("Re [m/(s²·N)]") | y_re | {"anchor": "x"},
        "yaxis2": _axis("Im [m/(s²·N)]") | y_im | {"anchor": "x"},
    }
    paper_f = results.table_v["paper_freq_hz"]
    shapes = _vlines(paper_f, ("x", y_re_id), _GREY_LINE) + _vlines(paper_f, ("x", y_im_id), _GREY_LINE)
    title = f"Inertance at the tool, {direction} direction (cf. paper Fig. {_PAPER_FIG.get(direction, '')})"
    return _figure(traces, title, 520, axes, shapes=shapes)


def _lobe_points(diagram: LobeDiagram) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The drawn lobes as one NaN-separated polyline: speed (rpm), b (mm), customdata (f Hz, N)."""
    lobes = diagram.lobes
    ends = np.cumsum([lobe.speed_rpm.size for lobe in lobes], dtype=int)

    def joined(parts) -> np.ndarray:  # NaN after each lobe: a gap in the line
        return np.insert(np.concatenate([np.asarray(p, dtype=float) for p in parts] or [np.empty(0)]), ends, np.nan)

    x = joined(lobe.speed_rpm for lobe in lobes)
    y = 1e3 * joined(lobe.b_lim_m for lobe in lobes)
    n = joined(np.full(lobe.speed_rpm.size, float(lobe.N)) for lobe in lobes)
    return x, y, np.c_[joined(lobe.chatter_freq_hz for lobe in lobes), n]


def _envelope_mm(diagram: LobeDiagram) -> np.ndarray:
    """The envelope in mm, NaN (a gap in the curve) where no lobe reaches a speed."""
    env = 1e3 * np.asarray(diagram.b_lim_envelope_m, dtype=float)
    return np.where(np.isfinite(env), env, np.nan)


def lobe_figure(
    diagram: LobeDiagram,
    *,
    title: str = "Lobe diagram",
    envelope_name: str = "envelope",
    compare: Mapping[str, LobeDiagram] | None = None,
    levels_m: Mapping[str, float] | None = None,
) -> dict:
    """An interactive lobe diagram of any :class:`~chatterlab.process.LobeDiagram`, b in mm against rpm.

    Every curve hovers with speed (rpm), limit width (mm), chatter frequency (Hz) and lobe number N
    (:data:`LOBE_HOVER`): the lobes as :meth:`~chatterlab.process.LobeDiagram.drawn_lobes` gives them,
    the envelope on the diagram's whole speed grid over the stable region, the envelopes of
    ``compare`` dashed; b_lim,min and ``levels_m`` as horizontal lines.  Traces in that order.

    Parameters
    ----------
    diagram : LobeDiagram
        The lobes drawn (their envelope, b_lim,min and plot range too).
    title : str
        Figure title.
    envelope_name : str
        Legend name of the diagram's envelope.
    compare : mapping of str to LobeDiagram, optional
        Further envelopes by legend name (e.g. the rotors held), dashed.
    levels_m : mapping of str to float, optional
        Further horizontal lines by legend name, limit widths in m (e.g. a published b_lim,min).
    """
    drawn = drawn_diagram(diagram)
    top_mm = 1e3 * drawn.plot_top_m()
    span = [float(drawn.speed_rpm[0]), float(drawn.speed_rpm[-1])]
    x, y, custom = _lobe_points(drawn)
    traces = [_line(x, y, "lobes", hover=LOBE_HOVER, customdata=_array(custom), line=_GREY_LINE)]
    envelope = _envelope_mm(drawn)
    shown = np.where(np.isfinite(envelope), np.minimum(envelope, top_mm), top_mm)
    traces.append(
        _line(
            drawn.speed_rpm,
            shown,
            "stable",
            hover=None,
            fill="tozeroy",
            fillcolor="rgba(44,160,44,0.12)",
            line={"width": 0},
        )
    )
    envelopes = [(envelope_name, drawn, {"color": _COLORS[0], "width": 2.2})]
    envelopes += [(name, d, {"color": _COLORS[3], "width": 1.4, "dash": "dash"}) for name, d in (compare or {}).items()]
    for name, d, line in envelopes:
        custom = np.c_[d.chatter_freq_hz_envelope, d.lobe_envelope.astype(float)]
        traces.append(_line(d.speed_rpm, _envelope_mm(d), name, hover=LOBE_HOVER, customdata=_array(custom), line=line))
    b_min_mm = 1e3 * drawn.b_lim_min_m
    levels = [(f"b_lim,min = {b_min_mm:.3g} mm", b_min_mm, {"color": _COLORS[3], "width": 1, "dash": "dot"})]
    for name, level_m in (levels_m or {}).items():
        levels.append((name, 1e3 * level_m, {"color": _COLORS[2], "width": 1, "dash": "dashdot"}))
        top_mm = max(top_mm, 1.2e3 * level_m)
    for name, level, line in levels:  # horizontal lines as traces, so that the legend names them
        traces.append(_line(span, [level, level], name, hover=None, line=line))
    axes = {
        "xaxis": _axis("spindle speed [rpm]", range=span),
        "yaxis": _axis("limit width of cut b_lim [mm]", range=[0.0, top_mm]),
    }
    return _figure(traces, title, 480, axes)


def lobe_diagram(results: PaperResults, operation: str) -> dict:
    """The lobe diagram (Fig. 9) of ``operation`` (:func:`lobe_figure`): drives coupled, rotors held dashed.

    Traces: lobes, stable region, envelope with the drives, envelope with the rotors held, then the
    b_lim,min line and, for grooving, the paper's.

    Parameters
    ----------
    results : PaperResults
        The analyses of the paper.
    operation : {"grooving", "turning"}
        The cut.
    """
    levels = {}
    if operation == "grooving":
        paper_m = results.summary()["paper_b_lim_min_grooving_m"]
        levels[f"paper: b_lim,min = {1e3 * paper_m:.1f} mm"] = paper_m
    return lobe_figure(
        results.lobes[(operation, True)],
        title=f"Lobe diagram, {operation} ({'u' if operation == 'grooving' else 'w'} direction), drives coupled",
        envelope_name="envelope, drives coupled",
        compare={"envelope, rotors held": results.lobes[(operation, False)]},
        levels_m=levels,
    )


def delta_sensitivity(results: PaperResults) -> dict:
    """b_lim,min (mm) against δ (N·s/m³), and |inertance| in u and w (m/(s²·N)) at each δ.

    Parameters
    ----------
    results : PaperResults
        The analyses of the paper.
    """
    cells = _grid(1, 3, gap_x=0.08)
    (xb, yb, x_b, y_b) = cells[0]
    traces = [
        _line(
            results.delta,
            1e3 * results.delta_b_lim_m[op],
            op,
            hover="δ = %{x:.3e} N·s/m³<br>b_lim,min %{y:.3f} mm<extra>" + op + "</extra>",
            mode="lines+markers",
            line={"color": color},
        )
        for op, color in zip(OPERATIONS, _COLORS)
    ]
    axes = {
        "xaxis": _axis("δ [N·s/m³] (dotted: paper)", type="log", exponentformat="power") | x_b,
        "yaxis": _axis("b_lim,min [mm]") | y_b,
    }
    for (x_id, y_id, x_axis, y_axis), d in zip(cells[1:], ("u", "w")):
        for k, (dv, h) in enumerate(zip(results.delta, results.delta_inertance[d])):
            paper = bool(np.isclose(dv, results.delta_paper))
            label = f"δ = {dv:.1e}" + (" (paper)" if paper else "")
            line = {"color": "black", "width": 2} if paper else {"color": _COLORS[(k + 2) % len(_COLORS)], "width": 1}
            traces.append(
                _line(
                    results.freq_hz,
                    np.abs(h),
                    label,
                    hover=f"%{{x:.2f}} Hz<br>|A<sub>{d}</sub>| %{{y:.4g}} m/(s²·N)<extra>{label}</extra>",
                    axes=(x_id, y_id),
                    legendgroup=label,
                    showlegend=d == "u",
                    line=line,
                )
            )
        axes[_layout_key(x_id)] = _axis("frequency [Hz]") | x_axis
        axes[_layout_key(y_id)] = _axis(f"|inertance {d}| [m/(s²·N)]") | y_axis
    shapes = _vlines([results.delta_paper], (xb, yb), {"color": "black", "width": 1, "dash": "dot"})
    return _figure(traces, "Sensitivity to the dovetail oil-film damping δ", 430, axes, shapes=shapes)


def stroke(results: PaperResults) -> dict:
    """b_lim,min (mm) against the nut distance from the screw support (mm) along both strokes.

    Parameters
    ----------
    results : PaperResults
        The analyses of the paper.
    """
    traces = []
    for (axis, op), color in zip((("U", "grooving"), ("W", "turning")), _COLORS):
        label = f"{op} vs. {axis}-nut distance"
        traces.append(
            _line(
                results.stroke_mm[axis],
                1e3 * results.stroke_b_lim_m[axis],
                label,
                hover="l = %{x:.1f} mm<br>b_lim,min %{y:.3f} mm<extra>" + label + "</extra>",
                mode="lines+markers",
                line={"color": color},
            )
        )
    axes = {"xaxis": _axis("nut distance from the screw support l [mm]"), "yaxis": _axis("b_lim,min [mm]")}
    return _figure(traces, "b_lim,min along the strokes (screw stiffness ∝ 1/l)", 380, axes)


def all_figures(results: PaperResults) -> dict[str, dict]:
    """All interactive figures by the file stems of :func:`chatterlab.report.figures.all_figures`.

    Parameters
    ----------
    results : PaperResults
        The analyses of the paper.
    """
    out = {"table_v": table_v(results)}
    for d in DIRECTIONS:
        out[f"inertance_{d}"] = inertance(results, d)
    for op in OPERATIONS:
        out[f"lobes_{op}"] = lobe_diagram(results, op)
    out["delta_sensitivity"] = delta_sensitivity(results)
    out["stroke"] = stroke(results)
    return out


def figure_html(name: str, figure: dict[str, Any]) -> str:
    """The ``<div id="fig-<name>">`` and the script that draws ``figure`` in it; Plotly.js must be on the page.

    Parameters
    ----------
    name : str
        The figure's name (its file stem); the div's id is ``fig-<name>``.
    figure : dict
        A figure of this module (``data``, ``layout``).
    """
    div_id = f"fig-{name}"
    config = {"displaylogo": False, "responsive": True}
    # "</" never closes the script early: JSON allows the escaped slash
    args = ", ".join(
        json.dumps(part, allow_nan=False).replace("</", "<\\/") for part in (figure["data"], figure["layout"], config)
    )
    height = int(figure["layout"].get("height", 450))
    return (
        f'<div id="{div_id}" class="plotly-graph-div" style="height:{height}px; width:100%;"></div>'
        f'<script>Plotly.newPlot("{div_id}", {args});</script>'
    )
