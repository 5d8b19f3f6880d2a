"""What the frequency-domain milling methods share: the 2×2 tool-tip receptance and the lobe diagram.

* :func:`tool_tip` turns a measured FRF or a system into the receptance ``G(f)`` of the cut's
  (x, y) directions on a frequency grid, shape (n_freq, 2, 2), with an evaluator at any frequency
  (negative ones by ``G(−f) = conj G(f)``): exact for a system, linear interpolation on the
  samples of a measured FRF (NaN outside its band, which the methods leave out and report).
* :func:`milling_diagram` turns lobe curves — per lobe row k, points (chatter frequency, speed,
  axial depth) — into the :class:`~chatterlab.process.LobeDiagram` of the turning lobes: the same
  envelope (:mod:`chatterlab.process._envelope`), crossings, branches and JSON keys, with
  ``b_lim`` standing for the axial depth ``a_lim``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from chatterlab import _validation as v
from chatterlab.dynamics import FRF, StateSpace, Structure, frf, modes
from chatterlab.errors import ModelError
from chatterlab.process._envelope import LobeCurves, crossings, envelope
from chatterlab.process._grid import frequency_grid
from chatterlab.process.diagram import Lobe, LobeDiagram
from chatterlab.process.lobes import _require_stable, _runs
from chatterlab.process.milling.cut import MillingCut

Evaluator = Callable[[np.ndarray], np.ndarray]

# Denser than turning's 16: the speed of lobe k is interpolated between chatter frequencies, and
# with N teeth the lobes of a milling diagram are N times as many at a speed.
_POINTS_PER_BANDWIDTH = 64


@dataclass(frozen=True)
class ToolTip:
    """The (x, y) receptance of the tool tip, m/N.

    freq_hz : (n_freq,) Hz; g : (n_freq, 2, 2); at(f) : G at any frequencies f (Hz, any shape,
    negative allowed), shape f.shape + (2, 2), NaN outside a measured band; measured : from samples.
    """

    freq_hz: np.ndarray
    g: np.ndarray
    at: Evaluator
    measured: bool


def _measured_evaluator(freq_hz: np.ndarray, g: np.ndarray) -> Evaluator:
    """Linear interpolation of the samples in |f|, conjugated for f < 0; NaN outside [f_0, f_end]."""
    flat = g.reshape(g.shape[0], 4)

    def at(f):
        f = np.asarray(f, dtype=float)
        x = np.abs(f).ravel()
        out = np.empty((x.size, 4), dtype=complex)
        for c in range(4):
            out[:, c] = np.interp(x, freq_hz, flat[:, c].real) + 1j * np.interp(x, freq_hz, flat[:, c].imag)
        outside = (x < freq_hz[0]) | (x > freq_hz[-1])
        out[outside] = np.nan
        out = np.where((f.ravel() < 0)[:, None], out.conj(), out)
        return out.reshape(f.shape + (2, 2))

    return at


def _system_evaluator(system: Structure | StateSpace, channels: tuple[str, str]) -> Evaluator:
    """The system's receptance at any frequencies (one FRF call on the distinct |f|)."""

    def at(f):
        f = np.asarray(f, dtype=float)
        distinct, back = np.unique(np.abs(f).ravel(), return_inverse=True)
        values = frf(system, distinct, outputs=channels, inputs=channels).values  # (2, 2, n)
        out = np.moveaxis(values, -1, 0)[back]
        out = np.where((f.ravel() < 0)[:, None, None], out.conj(), out)
        return out.reshape(f.shape + (2, 2))

    return at


def tool_tip(source, cut: MillingCut, *, point: str | None, freq_hz) -> ToolTip:
    """The :class:`ToolTip` of a measured FRF (its own grid) or of a system (``freq_hz`` or the modes' grid)."""
    if not isinstance(cut, MillingCut):
        raise ModelError(f"cut: expected a MillingCut, got {type(cut).__name__}")
    if isinstance(source, FRF):
        if freq_hz is not None:
            raise ModelError("freq_hz: applies to a Structure or StateSpace; a measured FRF keeps its own frequencies")
        g = cut.tool_frf(source, point=point)
        values = np.moveaxis(np.asarray(g.values), -1, 0)
        return ToolTip(g.freq_hz, values, _measured_evaluator(g.freq_hz, values), True)
    if isinstance(source, (Structure, StateSpace)):
        _require_stable(modes(source).max_real_part)
        if freq_hz is None:
            f = frequency_grid(source, points_per_bandwidth=_POINTS_PER_BANDWIDTH)
        else:
            f = v.increasing_grid(freq_hz, "freq_hz")
        f = f[f > 0]
        at = _system_evaluator(source, cut.channels(point))
        return ToolTip(f, at(f), at, False)
    raise ModelError(f"source: expected an FRF, Structure or StateSpace, got {type(source).__name__}")


def milling_diagram(
    curves: LobeCurves,
    grid: np.ndarray,
    *,
    extra_speeds: np.ndarray,
    b_min: float,
    freq_at_min: float,
    kt: float,
) -> LobeDiagram:
    """The lobe diagram of ``curves`` on the speed grid ``grid`` (rpm), as :func:`chatterlab.process.lobes` builds it.

    ``extra_speeds`` (rpm): speeds of lobe minima inserted into the grid; ``b_min`` (m) and
    ``freq_at_min`` (Hz): the absolute minimum of the depth and its chatter frequency; ``kt``
    (N/m²) is stored as the diagram's ``c0``.
    """
    inside = (extra_speeds > grid[0]) & (extra_speeds < grid[-1])
    refined = np.union1d(grid, extra_speeds[inside])
    refined = np.union1d(refined, crossings(curves, refined, envelope(curves, refined)))
    result = envelope(curves, refined)
    env = result.b_lim_m
    env_freq = result.chatter_freq_hz(curves, refined)
    if np.min(env) < b_min:  # a segment into the range from a point outside it (multi-frequency)
        lowest = int(np.argmin(env))
        b_min, freq_at_min = float(env[lowest]), float(env_freq[lowest])
    touching = np.flatnonzero(env <= b_min * (1 + 1e-9))
    if touching.size:
        speed_at_min = float(refined[touching[-1]])
    else:
        speed_at_min = float(refined[np.argmin(env)]) if np.isfinite(env).any() else math.nan
    branches = []
    for row, n in enumerate(curves.numbers):
        speeds = curves.speed_rpm[row]
        with np.errstate(invalid="ignore"):
            in_range = (speeds >= grid[0]) & (speeds <= grid[-1])
        b = curves.b_row(row)
        for run in _runs(in_range & np.isfinite(b), curves.joined_row(row)):
            if run.stop - run.start >= 2:
                branches.append(Lobe(int(n), speeds[run], b[run], curves.freq_hz[run]))
    return LobeDiagram(
        speed_rpm=refined,
        b_lim_envelope_m=env,
        chatter_freq_hz_envelope=env_freq,
        lobe_envelope=result.lobe(curves),
        lobes=tuple(branches),
        b_lim_min_m=b_min,
        chatter_freq_hz_at_min=freq_at_min,
        speed_rpm_at_min=speed_at_min,
        c0=kt,
        axial_depth=True,
    )
