"""Growth rate and frequency of a vibration: is the cut stable, and at which frequency does it chatter?

A linear run near a characteristic root ``λ = σ + jω`` (the rightmost one dominates once the
others have decayed) vibrates as ``y(t) ≈ a·e^{σt}·cos(ωt + φ)``.  Its envelope is sampled at the
extrema of ``y`` (each refined by the parabola through three samples), and ``σ`` is the slope of
the least-squares line through ``ln |extremum|`` over the later part of the run, where the
start-up has died out.  Extrema are local: unlike a Hilbert envelope (FFT-based), a run that
grows or decays by decades does not leak its large end into its small one.  The frequency is the
peak of the Hann-windowed, zero-padded spectrum of the same window, refined by a parabola
through the three top bins.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from chatterlab import _validation as v
from chatterlab.errors import ModelError

__all__ = ["GrowthFit", "fit_growth", "dominant_frequency"]

_MIN_SAMPLES = 16
_MIN_EXTREMA = 6


@dataclass(frozen=True)
class GrowthFit:
    """Result of :func:`fit_growth`.

    Attributes
    ----------
    growth_rate_per_s : float
        σ of the envelope ``e^{σt}``, 1/s (> 0: growing).
    freq_hz : float
        Dominant vibration frequency in the window, Hz.
    window_s : tuple of float
        Start and end of the fitted window, s.
    envelope_start_m, envelope_end_m : float
        The fitted envelope at the window's ends (unit of the signal).
    """

    growth_rate_per_s: float
    freq_hz: float
    window_s: tuple[float, float]
    envelope_start_m: float
    envelope_end_m: float

    def to_dict(self) -> dict:
        return {
            "growth_rate_per_s": self.growth_rate_per_s,
            "freq_hz": self.freq_hz,
            "window_s": list(self.window_s),
            "envelope_start_m": self.envelope_start_m,
            "envelope_end_m": self.envelope_end_m,
        }


def _window(t, y, start_fraction: float, trim_fraction: float = 0.0):
    t = v.increasing_grid(t, "t")
    y = v.finite_array(y, "y", ndim=1)
    if y.size != t.size:
        raise ModelError(f"y: expected {t.size} samples (one per time), got {y.size}")
    if not 0.0 <= start_fraction < 1.0:
        raise ModelError(f"start_fraction: expected 0 <= value < 1, got {start_fraction!r}")
    span = t[-1] - t[0]
    sel = t >= t[0] + start_fraction * span
    if np.count_nonzero(sel) < _MIN_SAMPLES:
        raise ModelError(f"t: the fitted window holds fewer than {_MIN_SAMPLES} samples")
    return t, y, sel


def _extrema(t: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Times and values of the local extrema of ``y``, refined by the parabola through 3 samples."""
    a = np.abs(y)
    i = np.flatnonzero((a[1:-1] >= a[:-2]) & (a[1:-1] > a[2:])) + 1
    y0, y1, y2 = y[i - 1], y[i], y[i + 1]
    curv = y0 - 2.0 * y1 + y2
    safe = np.where(curv == 0, 1.0, curv)
    shift = np.where(curv == 0, 0.0, 0.5 * (y0 - y2) / safe)  # vertex offset in samples, |shift| ≤ 1/2
    value = y1 - 0.25 * (y0 - y2) * shift
    dt = t[1] - t[0]
    return t[i] + shift * dt, value


def dominant_frequency(t, y, *, start_fraction: float = 0.5) -> float:
    """Peak frequency (Hz) of ``y`` over the later part ``t ≥ t₀ + start_fraction·span``.

    Parameters
    ----------
    t : array_like, shape (n_t,)
        Sample times, s (uniform).
    y : array_like, shape (n_t,)
        The signal, any unit.
    start_fraction : float
        Fraction of the span before the analysed window (dimensionless, 0…1).
    """
    t, y, sel = _window(t, y, start_fraction)
    seg = y[sel] - np.mean(y[sel])
    dt = float(np.mean(np.diff(t[sel])))
    n_fft = 8 * int(2 ** np.ceil(np.log2(seg.size)))
    spec = np.abs(np.fft.rfft(seg * np.hanning(seg.size), n_fft))
    k = int(np.argmax(spec[1:])) + 1
    if 1 <= k < spec.size - 1:
        a, b, c = np.log(spec[k - 1 : k + 2] + np.finfo(float).tiny)
        denom = a - 2 * b + c
        peak = k + (0.5 * (a - c) / denom if denom != 0 else 0.0)  # parabolic interpolation, bins
        return float(peak / (n_fft * dt))
    return float(k / (n_fft * dt))


def fit_growth(t, y, *, start_fraction: float = 0.5, trim_fraction: float = 0.0, floor: float = 0.0) -> GrowthFit:
    """Fit ``|y| ≈ a·e^{σt}`` over the later part of a vibration (see module doc).

    Parameters
    ----------
    t : array_like, shape (n_t,)
        Uniform times, s.
    y : array_like, shape (n_t,)
        The vibration about its equilibrium, any unit (m for a displacement).
    start_fraction : float
        The fit starts after this fraction of the run.
    trim_fraction : float
        Fraction of the extrema dropped at each end of the window.
    floor : float
        Extrema with ``|y| ≤ floor`` (rounding noise of a vibration that has died out) are ignored;
        in the unit of ``y``.
    """
    if not 0.0 <= trim_fraction < 0.5:
        raise ModelError(f"trim_fraction: expected 0 <= value < 0.5, got {trim_fraction!r}")
    t, y, sel = _window(t, y, start_fraction)
    t_peak, y_peak = _extrema(t[sel], y[sel])
    n_trim = int(trim_fraction * t_peak.size)
    ts, env = t_peak[n_trim : t_peak.size - n_trim], np.abs(y_peak[n_trim : t_peak.size - n_trim])
    above = env > max(float(floor), 0.0)
    ts, env = ts[above], env[above]
    if ts.size < _MIN_EXTREMA:
        raise ModelError(f"y: fewer than {_MIN_EXTREMA} extrema above {floor:g} in the fitted window; lengthen the run")
    slope, intercept = np.polyfit(ts - ts[0], np.log(env), 1)
    return GrowthFit(
        growth_rate_per_s=float(slope),
        freq_hz=dominant_frequency(t, y, start_fraction=start_fraction),
        window_s=(float(ts[0]), float(ts[-1])),
        envelope_start_m=float(np.exp(intercept)),
        envelope_end_m=float(np.exp(intercept + slope * (ts[-1] - ts[0]))),
    )
