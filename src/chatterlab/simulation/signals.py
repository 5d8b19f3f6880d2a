"""Excitation signals: the swept sine of the paper (eqs. 20 and 26)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from chatterlab import _validation as v

__all__ = ["Chirp", "chirp"]


@dataclass(frozen=True)
class Chirp:
    """Linear swept sine ``u(t) = A·sin(π·f₀·t²)`` for ``0 ≤ t ≤ duration_s`` (zero after).

    Its instantaneous frequency ``f(t) = f₀·t`` (Hz) sweeps from 0 to ``f₀·duration_s``.  The paper's
    excitation (eq. 26): ``A = 50 N``, ``f₀ = 400 Hz/s``.  Call it with a time array (s) to get the
    samples; it can be passed directly as an input of :func:`~chatterlab.simulation.simulate`.

    Attributes
    ----------
    amplitude_n : float
        A, N (the force of the sweep).
    rate_hz_per_s : float
        Sweep rate f₀, Hz/s.
    duration_s : float
        Sweep length, s.
    """

    amplitude_n: float
    rate_hz_per_s: float
    duration_s: float

    @property
    def end_freq_hz(self) -> float:
        """Frequency reached at the end of the sweep, Hz."""
        return self.rate_hz_per_s * self.duration_s

    def freq_hz(self, t) -> np.ndarray:
        """Instantaneous frequency f₀·t, Hz, at times ``t`` (s).

        Parameters
        ----------
        t : array_like
            Times, s.
        """
        return self.rate_hz_per_s * np.asarray(t, dtype=float)

    def __call__(self, t) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        u = self.amplitude_n * np.sin(np.pi * self.rate_hz_per_s * t**2)
        return np.where((t >= 0) & (t <= self.duration_s), u, 0.0)


def chirp(amplitude_n: float, rate_hz_per_s: float, duration_s: float) -> Chirp:
    """The swept sine ``A·sin(π·f₀·t²)`` (eq. 20); e.g. ``chirp(50.0, 400.0, 2.5)`` sweeps 0–1000 Hz.

    Parameters
    ----------
    amplitude_n : float
        Force amplitude A, N (> 0).
    rate_hz_per_s : float
        Sweep rate f₀, Hz/s (> 0): the frequency at time t is f₀·t.
    duration_s : float
        Length of the sweep, s (> 0).
    """
    return Chirp(
        v.positive_scalar(amplitude_n, "amplitude_n", "N"),
        v.positive_scalar(rate_hz_per_s, "rate_hz_per_s", "Hz/s"),
        v.positive_scalar(duration_s, "duration_s", "s"),
    )
