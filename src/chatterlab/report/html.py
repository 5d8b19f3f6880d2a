"""The self-contained HTML report of the paper reproduction.

:func:`write_report` writes one file that opens anywhere without network or side files: Table V,
Figs. 6–9, b_lim,min with and without drives beside the paper's 18.9 mm, the δ and stroke studies,
the calibration (which assumed parameters were fitted to what), the list of assumptions and the
model summary.  The figures are interactive (:mod:`chatterlab.report.interactive`, Plotly.js
embedded once in the file, about 5 MB) when plotly is installed, static PNG (base64) otherwise.
"""

from __future__ import annotations

import base64
import html
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from chatterlab.models.paper import (
    DIRECTIONS,
    SWEEP_AMPLITUDE_N,
    SWEEP_MAX_FREQ_HZ,
    SWEEP_RATE_HZ_PER_S,
    PaperResults,
    assumptions,
)
from chatterlab.report import interactive
from chatterlab.report.figures import png_bytes

__all__ = ["write_report", "render_report", "png_bytes"]

_STYLE = """
body { font-family: sans-serif; max-width: 1000px; margin: 2em auto; color: #222; line-height: 1.4; }
table { border-collapse: collapse; margin: 0.8em 0; font-size: 0.92em; }
th, td { border: 1px solid #bbb; padding: 0.25em 0.6em; text-align: right; }
th { background: #eee; } td.text { text-align: left; }
img { max-width: 100%; } figure { margin: 1em 0; } h2 { border-bottom: 1px solid #ccc; margin-top: 1.6em; }
.note { color: #555; font-size: 0.9em; }
"""


def _esc(x) -> str:
    return html.escape(str(x))


def _table(header: list[str], rows: list[list], *, text_columns: tuple[int, ...] = (0,)) -> str:
    head = "".join(f"<th>{_esc(h)}</th>" for h in header)
    body = []
    for row in rows:
        cells = "".join(
            f'<td class="text">{_esc(c)}</td>' if i in text_columns else f"<td>{_esc(c)}</td>"
            for i, c in enumerate(row)
        )
        body.append(f"<tr>{cells}</tr>")
    return f"<table><tr>{head}</tr>{''.join(body)}</table>"


def _mm(x: float) -> str:
    return f"{1e3 * x:.2f}" if np.isfinite(x) else "∞"


def _figure_html(name: str, png: bytes, caption: str) -> str:
    data = base64.b64encode(png).decode("ascii")
    return f'<figure><img alt="{_esc(name)}" src="data:image/png;base64,{data}"><figcaption>{_esc(caption)}</figcaption></figure>'


def _interactive_html(name: str, figure, caption: str) -> str:
    return f"<figure>{interactive.figure_html(name, figure)}<figcaption>{_esc(caption)}</figcaption></figure>"


_CAPTIONS = {
    "table_v": "Table V side by side.",
    "inertance_u": "Inertance at the tool in u (paper Fig. 6); dotted: swept-sine estimate (eq. 26).",
    "inertance_v": "Inertance at the tool in v (paper Fig. 7); dotted: swept-sine estimate (eq. 26).",
    "inertance_w": "Inertance at the tool in w (paper Fig. 8); dotted: swept-sine estimate (eq. 26).",
    "lobes_grooving": "Lobe diagram of grooving (paper Fig. 9); dashed: envelope with the rotors held.",
    "lobes_turning": "Lobe diagram of longitudinal turning; dashed: envelope with the rotors held.",
    "delta_sensitivity": "Sensitivity to the dovetail specific damping coefficient δ.",
    "stroke": "b_lim,min as the nuts travel along their strokes.",
}


def _near_bound(p: Mapping) -> str:
    """ "lower"/"upper" when the fitted value is within 5 % of its range (in the fit's own scaling) of a bound."""
    lo, hi, x = float(p["lower"]), float(p["upper"]), float(p["value"])
    if p.get("log") and lo > 0 and x > 0:
        lo, hi, x = np.log(lo), np.log(hi), np.log(x)
    if x - lo <= 0.05 * (hi - lo):
        return "lower"
    if hi - x <= 0.05 * (hi - lo):
        return "upper"
    return ""


def _calibration_html(data: Mapping, summary: Mapping, exact_sensitivities=None) -> str:
    cal = data.get("calibration")
    if not cal:
        return "<p>The model file holds no [calibration] record.</p>"
    parts = [f"<p>{_esc(cal.get('note', ''))}</p>"]
    stored = cal.get("result", {})
    if stored.get("freq_hz") and stored.get("b_lim_min_grooving_mm"):
        now_f = np.asarray(summary["natural_frequencies_hz"])
        now_b = 1e3 * summary["b_lim_min_grooving_m"]
        if (
            np.asarray(stored["freq_hz"]).shape != now_f.shape
            or not np.allclose(stored["freq_hz"], now_f, rtol=1e-4)
            or not np.isclose(stored["b_lim_min_grooving_mm"], now_b, rtol=1e-3)
        ):
            parts.append(
                "<p><b>This model is not the one the calibration record describes</b> (edited since the fit): "
                f"the record says Table V {_esc(stored['freq_hz'])} Hz and b<sub>lim,min</sub> "
                f"{stored['b_lim_min_grooving_mm']:.2f} mm; this model gives "
                f"{', '.join(f'{f:.1f}' for f in now_f)} Hz and {now_b:.2f} mm.</p>"
            )
    rows = [
        [
            p["path"],
            f"{p['initial']:.5g}",
            f"{p['value']:.5g}",
            f"{p['lower']:.5g}",
            f"{p['upper']:.5g}",
            p.get("active_bound", "") or "",
            _near_bound(p),
        ]
        for p in cal.get("parameters", [])
    ]
    parts.append(
        _table(["fitted parameter", "start", "fitted", "lower", "upper", "bound active", "within 5 % of"], rows)
    )
    names, residuals = cal.get("residual_names", []), cal.get("residuals", [])
    if names and len(names) == len(residuals):
        parts.append(
            "<p>Weighted residuals at the optimum (frequencies ×5 relative, damping ratios and "
            "b<sub>lim,min</sub> relative):</p>"
        )
        parts.append(_table(["residual", "value"], [[n, f"{r:+.2e}"] for n, r in zip(names, residuals)]))
    sens = cal.get("sensitivity", [])
    if sens:

        def unit(kind: str) -> str:
            return "∂ln b/∂ln p" if kind == "relative" else "Δln b per +10 mm"

        top = [row for row in sens if max(abs(row["grooving"]), abs(row["turning"])) >= 0.1][:8]
        exact = exact_sensitivities(tuple(row["path"] for row in top)) if exact_sensitivities else {}

        def shown(row, op: str) -> str:
            # The exact derivative (chatterlab.why) where the stored ×/÷1.1 difference agrees with it;
            # where not, the difference spans a switch of the limiting mode and is kept, marked.
            if row["path"] not in exact:
                return f"{row[op]:+.2f}"
            log_p, per_unit = exact[row["path"]][op]
            e = log_p if row["kind"] == "relative" else 0.01 * per_unit
            return f"{e:+.2f}" if abs(e - row[op]) <= max(0.05, 0.1 * abs(row[op])) else f"{row[op]:+.2f}†"

        parts.append(
            "<h3>The assumptions that matter most</h3><p>"
            + "; ".join(
                f"<code>{_esc(row['path'])}</code> ({shown(row, 'grooving')} grooving, {shown(row, 'turning')} turning)"
                for row in top
            )
            + ".</p>"
            + (
                "<p>Exact derivatives at the limiting lobe minimum (<code>chatterlab.why</code>); † the stored "
                "central difference (×/÷ 1.1), where it differs from the exact value: the change hands "
                "b<sub>lim,min</sub> to another mode.</p>"
                if exact
                else ""
            )
        )
        srows = [[row["path"], unit(row["kind"]), f"{row['grooving']:+.2f}", f"{row['turning']:+.2f}"] for row in sens]
        parts.append(
            "<p>How b<sub>lim,min</sub> (drives coupled) responds to each assumed value of the model, "
            "largest first (central differences at the stored model: values ×/÷ 1.1, positions ± 5 mm; "
            "+1.0 means a 1 % larger value gives a 1 % larger b<sub>lim,min</sub>):</p>"
        )
        parts.append(_table(["assumed value", "measure", "grooving", "turning"], srows))
    parts.append(
        f"<p class='note'>{_esc(cal.get('evaluations', ''))} model evaluations; {_esc(cal.get('message', ''))}</p>"
    )
    return "".join(parts)


def render_report(
    results: PaperResults, pngs: Mapping[str, bytes], *, plotly_figures: Mapping[str, dict[str, Any]] | None = None
) -> str:
    """The report as an HTML string: each figure interactive when in ``plotly_figures``, else its PNG.

    With any interactive figure, the page embeds Plotly.js (:func:`~chatterlab.report.interactive.plotly_js`)
    once, in its head: it loads nothing from the network.

    Parameters
    ----------
    results : PaperResults
        The analyses of the paper (:func:`~chatterlab.report.paper_results`).
    pngs : mapping of str to bytes
        PNG bytes per figure name.
    plotly_figures : mapping of str to dict, optional
        Interactive figures by name, Plotly.js JSON (:func:`~chatterlab.report.interactive.all_figures`);
        each takes the place of the PNG of the same name.
    """
    plots = dict(plotly_figures or {})
    s = results.summary()
    t = results.table_v
    lo, hi = s["swept_sine_band_hz"]
    model = results.model
    script = f"<script>{interactive.plotly_js()}</script>" if plots else ""
    out = [
        "<!DOCTYPE html><html><head><meta charset='utf-8'><title>chatterlab — cross slide</title>"
        f"<style>{_STYLE}</style>{script}</head><body>"
    ]
    out.append("<h1>The cross slide of Ondrášek, reproduced with chatterlab</h1>")
    out.append(
        "<p>J. Ondrášek, <i>Cross slide mathematical model for solving chatter</i>: Table V, Figs. 6–9 and "
        "b<sub>lim,min</sub> computed on chatterlab's built-in model "
        f"(<code>{_esc(model.source)}</code>), with the paper's numbers beside ours.</p>"
    )
    out.append("<h2>Summary</h2>")
    rows = [
        [
            "grooving b_lim,min [mm] (drives coupled)",
            _mm(s["b_lim_min_grooving_m"]),
            _mm(s["paper_b_lim_min_grooving_m"]),
        ],
        ["grooving chatter frequency at b_lim,min [Hz]", f"{s['chatter_freq_hz_grooving']:.1f}", "–"],
        ["grooving b_lim,min [mm] (rotors held)", _mm(s["b_lim_min_grooving_no_drives_m"]), "–"],
        ["turning b_lim,min [mm] (drives coupled)", _mm(s["b_lim_min_turning_m"]), "–"],
        ["turning chatter frequency at b_lim,min [Hz]", f"{s['chatter_freq_hz_turning']:.1f}", "–"],
        ["turning b_lim,min [mm] (rotors held)", _mm(s["b_lim_min_turning_no_drives_m"]), "–"],
        *[
            [
                f"{op}: rightmost root of the delay equation at {s['exact_check'][op]['speed_rpm']:.0f} rpm, "
                f"b = 0.95 / 1.05 × b_lim,min [1/s] (beyond the paper; < 0 stable)",
                " / ".join(f"{x:+.3f}" for x in s["exact_check"][op]["real_per_s"]),
                "–",
            ]
            for op in ("grooving", "turning")
        ],
        ["degrees of freedom (mechanics)", s["dof_count"], s["paper_dof_count"]],
        [
            f"swept sine vs. direct inertance, largest |H| difference {lo:.1f}–{hi:.1f} Hz (u, v, w) [%]",
            ", ".join(f"{100 * s['swept_sine_max_rel_diff'][d]:.2f}" for d in DIRECTIONS),
            "–",
        ],
    ]
    out.append(_table(["quantity", "chatterlab", "paper"], rows))
    out.append("<h2>Table V — natural frequencies and modal damping</h2>")
    rows = [
        [
            f"{i + 1} ({t['directions'][i]})",
            f"{t['measured_freq_hz'][i]:.1f}",
            f"{100 * t['measured_damping'][i]:.1f}",
            f"{t['paper_freq_hz'][i]:.1f}",
            f"{100 * t['paper_damping'][i]:.1f}",
            f"{t['freq_hz'][i]:.1f}",
            f"{100 * t['damping'][i]:.2f}",
        ]
        for i in range(len(t["freq_hz"]))
    ]
    out.append(
        _table(
            [
                "mode (direction)",
                "measured f [Hz]",
                "measured ζ [%]",
                "paper f [Hz]",
                "paper ζ [%]",
                "chatterlab f [Hz]",
                "chatterlab ζ [%]",
            ],
            rows,
        )
    )
    swept = (
        f"<p>The dotted curve in Figs. 6–8 is the paper's swept-sine estimate (eq. 26): the force "
        f"{SWEEP_AMPLITUDE_N:g}·sin(π·{SWEEP_RATE_HZ_PER_S:g}·t²) N, sweeping 0–{SWEEP_MAX_FREQ_HZ:g} Hz at the tool, "
        f"simulated in time on the linear model with the drives coupled, and the FFT of the tool displacement divided by "
        f"that of the force, times −ω²; it covers {lo:.1f}–{hi:.1f} Hz well, where it matches the direct inertance within "
        f"{100 * max(s['swept_sine_max_rel_diff'].values()):.2f} % in magnitude.</p>"
    )
    for name in dict.fromkeys([*plots, *pngs]):
        if swept and name.startswith("inertance_"):
            out.append(swept)  # just before the first inertance figure
            swept = ""
        caption = _CAPTIONS.get(name, name)
        if name in plots:
            out.append(_interactive_html(name, plots[name], caption))
        else:
            out.append(_figure_html(name, pngs[name], caption))
    if swept:
        out.append(swept)
    out.append("<h2>Sensitivity to δ and to the nut positions</h2>")
    change = {d: results.delta_change(d) for d in DIRECTIONS}
    rows = [
        [f"{d:.2e}", _mm(bg), _mm(bt), *(f"{100 * change[k][i]:.0f}" for k in DIRECTIONS)]
        for i, (d, bg, bt) in enumerate(
            zip(results.delta, results.delta_b_lim_m["grooving"], results.delta_b_lim_m["turning"])
        )
    ]
    out.append(
        f"<p>The paper (Ch. VII) finds the transfer functions not very sensitive to δ. Change of the inertance "
        f"from that at the paper's δ = {results.delta_paper:.1e} N·s/m³, max<sub>f</sub> |A<sub>δ</sub> − "
        "A<sub>paper</sub>| / max<sub>f</sub> |A<sub>paper</sub>| over the band of Figs. 6–8:</p>"
    )
    out.append(
        _table(
            [
                "δ [N·s/m³]",
                "grooving b_lim,min [mm]",
                "turning b_lim,min [mm]",
                "change of A_u [%]",
                "change of A_v [%]",
                "change of A_w [%]",
            ],
            rows,
        )
    )
    rows = [[f"{l:.0f}", _mm(b)] for l, b in zip(results.stroke_mm["U"], results.stroke_b_lim_m["U"])]
    out.append(_table(["U nut distance [mm]", "grooving b_lim,min [mm]"], rows))
    rows = [[f"{l:.0f}", _mm(b)] for l, b in zip(results.stroke_mm["W"], results.stroke_b_lim_m["W"])]
    out.append(_table(["W nut distance [mm]", "turning b_lim,min [mm]"], rows))
    out.append("<h2>Calibration</h2>")
    out.append(_calibration_html(model.data, s, results.exact_sensitivities))
    out.append("<h2>Model summary</h2>")
    counts = ", ".join(f"{k}: {n}" for k, n in s["body_counts"].items())
    out.append(
        f"<p>{s['dof_count']} DOF with free rotors (paper: {s['paper_dof_count']}). Bodies — {_esc(counts)} "
        "(fe: flexible FE bodies; rigid: the tool holder; axial: ball-screw sections; rotor: motor rotors; "
        "nut: ball-screw nuts). "
        "The paper has 24 rigid and 4 flexible bodies; the four flexible bodies are the paper's (W console, "
        "W slide, U console, U slide; the U console is bolted rigidly on the W slide, and Table II gives the two "
        "one damping ratio, 25 %).</p>"
    )
    out.append(
        "<h2>Assumptions</h2><p>Every number the paper does not give (source <i>assumed</i>) or that "
        "was fitted (source <i>calibrated</i>):</p>"
    )
    rows = [[a["path"], _esc_value(a["value"]), a["unit"], a["source"], a["note"]] for a in assumptions(model.data)]
    out.append(_table(["entry", "value", "unit", "source", "why"], rows, text_columns=(0, 1, 2, 3, 4)))
    out.append("</body></html>")
    return "\n".join(out)


def _esc_value(x) -> str:
    if isinstance(x, list):
        return "[" + ", ".join(_esc_value(i) for i in x) + "]"
    return f"{x:.6g}" if isinstance(x, float) else str(x)


def write_report(
    path: str | os.PathLike,
    results: PaperResults,
    figures: Mapping | None = None,
    *,
    pngs: Mapping[str, bytes] | None = None,
    interactive_figures: bool | None = None,
) -> Path:
    """Write ``report.html`` at ``path``: interactive figures when plotly is installed, else static PNG.

    The static figures are ``figures`` (matplotlib, by name; default: all), or ``pngs``, their PNG
    bytes already rendered (as :func:`~chatterlab.report.figures.save_figures` returns them); an
    interactive report draws all figures of :func:`~chatterlab.report.interactive.all_figures`
    instead and renders no PNG.

    Parameters
    ----------
    path : str or os.PathLike
        The HTML file written.
    results : PaperResults
        The analyses of the paper (:func:`~chatterlab.report.paper_results`).
    figures : mapping of str to matplotlib Figure, optional
        Static figures by name; default: all of :func:`~chatterlab.report.figures.all_figures`.
    pngs : mapping of str to bytes, optional
        Static figures already rendered, PNG bytes by name (instead of ``figures``).
    interactive_figures : bool, optional
        Interactive (Plotly) figures or static PNG; default: interactive when plotly (the extra
        ``web``) is installed.
    """
    from chatterlab.report.figures import all_figures

    if interactive_figures is None:
        interactive_figures = interactive.available()
    if interactive_figures:
        text = render_report(results, {}, plotly_figures=interactive.all_figures(results))
    else:
        if pngs is None:
            figs = all_figures(results) if figures is None else figures
            pngs = {name: png_bytes(fig) for name, fig in figs.items()}
        text = render_report(results, pngs)
    target = Path(path)
    target.write_text(text, encoding="utf-8")
    return target
