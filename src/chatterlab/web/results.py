"""What the page shows, as JSON: lobes, stable pockets, operating points, FRFs and modal fits.

Every number comes from the public API (:func:`chatterlab.process.lobes`,
:func:`chatterlab.process.is_stable`, :func:`chatterlab.identification.fit_modes`); this module only
arranges the results for the browser — lengths in mm, speeds in rpm, frequencies in Hz, as the
page labels them — and picks the stable pockets out of the lobe envelope.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "LIMITS",
    "limit_terms",
    "jsonable",
    "visible_lobes",
    "lobes_payload",
    "stable_pockets",
    "operating_point",
    "frf_payload",
    "fit_payload",
]

#: Pockets listed in the table (the deepest first).
N_POCKETS = 6

#: How the page names the limit of a diagram: turning's width of cut b (``b_lim``), milling's axial
#: depth of cut a_p (``a_lim``; a milling diagram keeps it in its ``b_lim_*`` fields, with
#: ``LobeDiagram.axial_depth`` set).  ``axis`` is the library's plot label (``LobeDiagram.plot``);
#: ``in_answer`` follows the depth in the plain answer (:func:`lobes_payload`'s ``statement``).
LIMITS = {
    "width": {
        "symbol": "b_lim",
        "quantity": "width of cut b",
        "axis": "limit width of cut b_lim (mm)",
        "unit": "mm",
        "in_answer": "",  # "No stable speed above 5.135 mm in …": a width, as turning reads it
    },
    "axial_depth": {
        "symbol": "a_lim",
        "quantity": "axial depth a_p",
        "axis": "limit axial depth a_lim (mm)",
        "unit": "mm",
        "in_answer": " of axial depth a_p",
    },
}


def limit_terms(diagram) -> dict:
    """The names of ``diagram``'s limit on the page (:data:`LIMITS`): a_lim for milling, else b_lim.

    Parameters
    ----------
    diagram : chatterlab.process.LobeDiagram
        The lobes (``axial_depth`` set for a milling cut).
    """
    return dict(LIMITS["axial_depth" if diagram.axial_depth else "width"])


def jsonable(obj):
    """numpy values → Python numbers and lists, recursively; non-finite floats → None (JSON null).

    Parameters
    ----------
    obj : object
        A mapping, sequence, array or number.
    """
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        if obj.ndim == 1 and obj.dtype.kind in "fc":  # the bulk of every payload: one tolist, then the holes
            values = obj.real.astype(float)
            out = values.tolist()
            for i in np.flatnonzero(~np.isfinite(values)):
                out[i] = None
            return out
        if obj.ndim == 1 and obj.dtype.kind in "iub":
            return obj.tolist()
        return [jsonable(row) for row in obj] if obj.ndim > 1 else jsonable(obj.tolist())
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        x = float(obj)
        return x if math.isfinite(x) else None
    return obj


def stable_pockets(diagram, speed_rpm: tuple[float, float], n: int = N_POCKETS) -> list[dict]:
    """The deepest stable pockets of ``diagram`` inside ``speed_rpm``: local maxima of its envelope.

    A pocket is a speed where the lower envelope of the lobes peaks (two lobes cross), or an end of
    the range where the envelope rises towards it; there any width below the envelope is stable.
    Returns up to ``n`` of them, deepest first: ``speed_rpm``, ``b_lim_mm``, the lobe ``N`` on
    the envelope there and whether it lies at an ``edge`` of the range.

    Parameters
    ----------
    diagram : chatterlab.process.LobeDiagram
        The lobes.
    speed_rpm : (float, float)
        The machine's speed range, rpm.
    n : int
        Largest number of pockets returned.
    """
    s, b, lobe = diagram.speed_rpm, diagram.b_lim_envelope_m, diagram.lobe_envelope
    inside = np.flatnonzero((s >= speed_rpm[0]) & (s <= speed_rpm[1]) & np.isfinite(b))
    if inside.size == 0:
        return []
    s, b, lobe = s[inside], b[inside], lobe[inside]
    if b.size == 1:
        peaks = np.array([0])
    else:
        left = np.concatenate([[-np.inf], b[:-1]])
        right = np.concatenate([b[1:], [-np.inf]])
        peaks = np.flatnonzero((b >= left) & (b > right) | (b > left) & (b >= right))
    best = peaks[np.argsort(-b[peaks], kind="stable")][:n]
    return [
        {
            "speed_rpm": float(s[i]),
            "b_lim_mm": 1e3 * float(b[i]),
            "N": int(lobe[i]),
            "edge": bool(i in (0, b.size - 1)),
        }
        for i in best
    ]


def _statement(diagram, pockets: list[dict], speed_rpm: tuple[float, float]) -> str:
    """The plain answer: the deepest stable cut in the range, and the depth stable at every speed."""
    lo, hi = speed_rpm
    terms = limit_terms(diagram)
    if not pockets:
        if np.isinf(diagram.b_lim_envelope_m).any():
            return f"No lobe reaches part of {lo:g}–{hi:g} rpm: there no chatter is predicted at any depth."
        return f"No lobe lies in {lo:g}–{hi:g} rpm."
    top = pockets[0]
    floor = 1e3 * float(diagram.b_lim_min_m)
    return (
        f"No stable speed above {top['b_lim_mm']:.3f} mm{terms['in_answer']} in {lo:g}–{hi:g} rpm "
        f"(the deepest pocket, at {top['speed_rpm']:.0f} rpm); "
        f"below {floor:.3f} mm ({terms['symbol']},min) every speed is stable."
    )


def visible_lobes(diagram) -> tuple:
    """The lobes as the page's plot shows them, each a vertex list of true lobe samples.

    Each branch is cut to where it lies below the plot's top (:meth:`LobeDiagram.plot_top_m`) and
    the sample on each side of every crossing of it, so the curve leaves the plot where it does;
    then simplified by :meth:`LobeDiagram.drawn_lobes`.  The parts above the top are out of sight
    (a chord between two samples above the top stays above it), and leaving them out makes the
    simplification several times faster — it is most of the time of a redraw.

    Parameters
    ----------
    diagram : chatterlab.process.LobeDiagram
        The lobes.
    """
    from dataclasses import replace

    from chatterlab.process import Lobe

    top = diagram.plot_top_m()
    cut = []
    for lobe in diagram.lobes:
        below = lobe.b_lim_m <= top
        keep = below.copy()
        keep[1:] |= below[:-1]
        keep[:-1] |= below[1:]
        if keep.any():
            cut.append(Lobe(lobe.N, lobe.speed_rpm[keep], lobe.b_lim_m[keep], lobe.chatter_freq_hz[keep]))
    return replace(diagram, lobes=tuple(cut)).drawn_lobes()


def lobes_payload(diagram, speed_rpm: tuple[float, float]) -> dict:
    """The lobe diagram for the page: envelope, visible lobes, summary, pockets, the answer and the
    names of its limit (``limit``: :func:`limit_terms`; the keys stay ``b_lim_*`` as in
    :meth:`LobeDiagram.to_dict`, for milling too).

    The lobes are concatenated into one polyline (``None`` between branches), each vertex with its
    chatter frequency (Hz) and lobe number, so the plot hovers them without a trace per lobe.

    Parameters
    ----------
    diagram : chatterlab.process.LobeDiagram
        The lobes.
    speed_rpm : (float, float)
        The speed range asked for, rpm.
    """
    drawn = visible_lobes(diagram)
    gap = [np.array([math.nan])]

    def joined(values) -> np.ndarray:  # the branches one after the other, NaN between them
        return np.concatenate([part for v in values for part in (np.asarray(v, dtype=float), *gap)] or gap)

    speed = joined(lobe.speed_rpm for lobe in drawn)
    b = 1e3 * joined(lobe.b_lim_m for lobe in drawn)
    freq = joined(lobe.chatter_freq_hz for lobe in drawn)
    number = joined(np.full(lobe.speed_rpm.size, lobe.N) for lobe in drawn)
    pockets = stable_pockets(diagram, speed_rpm)
    return jsonable(
        {
            "summary": {
                "b_lim_min_mm": 1e3 * diagram.b_lim_min_m,
                "speed_rpm_at_min": diagram.speed_rpm_at_min,
                "chatter_freq_hz_at_min": diagram.chatter_freq_hz_at_min,
                "n_lobes": len(diagram.lobes),
                "c0_n_per_m2": diagram.c0,
            },
            "speed_range_rpm": list(speed_rpm),
            "top_mm": 1e3 * diagram.plot_top_m(),
            "envelope": {
                "speed_rpm": diagram.speed_rpm,
                "b_lim_mm": 1e3 * diagram.b_lim_envelope_m,
                "chatter_freq_hz": diagram.chatter_freq_hz_envelope,
                "N": diagram.lobe_envelope,
            },
            "lobes": {"speed_rpm": speed, "b_lim_mm": b, "chatter_freq_hz": freq, "N": number},
            "pockets": pockets,
            "statement": _statement(diagram, pockets, speed_rpm),
            "limit": limit_terms(diagram),
        }
    )


def operating_point(source, cut, diagram, *, speed_rpm: float, width_m: float, point: str | None) -> dict:
    """Stable or not at (``speed_rpm``, ``width_m``) and by what margin to the envelope.

    The verdict is :func:`chatterlab.process.is_stable` (exact roots for a model, the envelope for
    a measured FRF); the margin is the envelope's limit there minus ``width_m``, in mm and as a
    fraction of the limit.  The text names the limit as the diagram does (:func:`limit_terms`).

    Parameters
    ----------
    source : FRF, Structure or StateSpace
        What the lobes were computed from.
    cut : chatterlab.process.OrthogonalCut or chatterlab.process.MillingCut
        The cut (a milling cut on a measured tool tip: stable below the envelope).
    diagram : chatterlab.process.LobeDiagram
        Its lobes.
    speed_rpm : float
        Spindle speed, rpm.
    width_m : float
        Width of cut b (turning) or axial depth a_p (milling), m.
    point : str or None
        Tool point of a model (None for a measured FRF).
    """
    from chatterlab.errors import ConfigError
    from chatterlab.process import MillingCut, is_stable

    lo, hi = float(diagram.speed_rpm[0]), float(diagram.speed_rpm[-1])
    if not lo <= speed_rpm <= hi:
        raise ConfigError(f"--speed: {speed_rpm:g} rpm is outside the lobes' range {lo:g}–{hi:g} rpm")
    limit = float(diagram.envelope_at(speed_rpm))
    if isinstance(cut, MillingCut):  # measured tool tip: the lobes' envelope is the verdict, as for a measured FRF
        stable = bool(width_m < limit)
    else:
        stable = bool(is_stable(source, cut, speed_rpm=speed_rpm, width_m=width_m, point=point))
    margin_mm = 1e3 * (limit - width_m)
    words = "stable" if stable else "chatter"
    terms = limit_terms(diagram)
    if math.isfinite(limit):
        detail = (
            f"{abs(margin_mm):.3f} mm {'below' if margin_mm >= 0 else 'above'} the limit "
            f"{terms['symbol']} = {1e3 * limit:.3f} mm ({100 * width_m / limit:.0f} % of it)"
        )
    else:
        detail = "no lobe reaches this speed"
    return jsonable(
        {
            "speed_rpm": speed_rpm,
            "width_mm": 1e3 * width_m,
            "stable": stable,
            "b_lim_mm": 1e3 * limit,
            "margin_mm": margin_mm,
            "text": f"{words} at {speed_rpm:.0f} rpm, {terms['quantity']} {1e3 * width_m:.3f} mm: {detail}",
        }
    )


def frf_payload(frf, name: str, notes: tuple[str, ...] = ()) -> dict:
    """An FRF's driving-point curves for the FRF panel: real, imaginary, magnitude and phase (m/N, deg).

    Parameters
    ----------
    frf : chatterlab.dynamics.FRF
        A receptance, shape (n_outputs, n_inputs, n_freq).
    name : str
        The file's name.
    notes : tuple of str
        How the file was read.
    """
    curves: list[dict] = []
    for i, out in enumerate(frf.outputs):
        for j, inp in enumerate(frf.inputs):
            if len(curves) < 4 and (out == inp or frf.values.shape[:2] == (1, 1)):
                g = frf.values[i, j]
                curves.append(
                    {
                        "name": f"{out}/{inp}",
                        "re": g.real,
                        "im": g.imag,
                        "mag": np.abs(g),
                        "phase_deg": np.degrees(np.angle(g)),
                    }
                )
    channels = [name for name in frf.outputs if name in frf.inputs]
    return jsonable(
        {
            "file": name,
            "shape": list(frf.values.shape),
            "channels": channels,
            "form": frf.form,
            "freq_hz": frf.freq_hz,
            "curves": curves,
            "notes": list(notes),
        }
    )


def fit_payload(fit) -> dict:
    """A modal fit for the page: the modes, the stabilisation diagram and the synthesized FRF.

    Parameters
    ----------
    fit : chatterlab.identification.ModalFit
        The fit.
    """
    o, i = fit.driving_point() if len(fit.outputs) * len(fit.inputs) > 1 else (0, 0)
    try:
        k = fit.modal_stiffness()
    except ValueError:  # not a driving point: no modal stiffness
        k = np.full(len(fit), np.nan)
    synth = fit.synthesize().values[o, i]
    stab = fit.stabilization
    measured = np.abs(fit.measured.values)
    rms = np.sqrt(np.mean(measured**2, axis=-1, keepdims=True))
    return jsonable(
        {
            "modes": [
                {"freq_hz": f, "zeta": z, "k_n_per_m": kk} for f, z, kk in zip(fit.freq_hz, fit.zeta, np.atleast_1d(k))
            ],
            "band_hz": list(fit.band_hz),
            "relative_error": np.atleast_1d(fit.relative_error),
            "stabilization": {
                "order": stab.order,
                "freq_hz": stab.freq_hz,
                "status": stab.status,
                "sum_freq_hz": fit.measured.freq_hz,
                "sum_mag": np.sum(measured / np.where(rms > 0, rms, 1.0), axis=(0, 1)),
            },
            "synthesized": {"freq_hz": fit.measured.freq_hz, "re": synth.real, "im": synth.imag, "mag": np.abs(synth)},
        }
    )
