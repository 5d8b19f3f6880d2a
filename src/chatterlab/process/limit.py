"""Limit width of cut (eq. 7) and the speed equation (eq. 8) with a quadrant-correct phase.

At the stability limit the characteristic equation of the regenerative cut,
``1 + C0·b·G_y(jω)·(1 - e^{-jωT}) = 0`` (denominator of eq. 6), splits into

* a magnitude condition — the limit width ``b_lim(ω) = -1 / (2·C0·Re G_y(jω))``, real and positive
  only where ``Re G_y < 0`` (eq. 7);
* a phase condition — with ``φ = atan2(Im G_y, Re G_y)`` the phase lag between the inner and the
  outer modulation is ``ε = (2φ - π) mod 2π`` in (0, 2π), and the number of waves left on the
  surface per revolution is ``f·T = N + ε/2π`` (N = 0, 1, 2, … whole waves), so the spindle speed
  is ``n = f / (N + ε/2π)`` rev/s (eq. 8).

Where ``Re G_y < 0`` and ``Im G_y < 0`` this is the paper's ``f = n (N + 1 - atan(Re/Im)/π)``;
where ``Im G_y > 0`` the paper's bare ``atan`` is one lobe off, ``atan2`` is not.
"""

from __future__ import annotations

import numpy as np

from chatterlab import _validation as v

__all__ = ["b_lim", "phase_shift", "lobe_speed_rpm"]


def b_lim(gy, c0: float) -> np.ndarray:
    """Limit width of cut (eq. 7), m; ``inf`` where ``Re G_y >= 0`` (no chatter possible there).

    Parameters
    ----------
    gy : array_like, complex
        Oriented receptance G_y(jω), m/N, any shape.
    c0 : float
        Cutting force constant C0, N/m² (> 0).
    """
    c0 = v.positive_scalar(c0, "c0", "N/m²")
    re = np.real(np.asarray(gy, dtype=complex))
    out = np.full(re.shape, np.inf)
    neg = re < 0
    out[neg] = -1.0 / (2.0 * c0 * re[neg])
    return out


def phase_shift(gy) -> np.ndarray:
    """Inner–outer modulation phase ``ε = (2·atan2(Im, Re) - π) mod 2π``, rad, in [0, 2π).

    Where ``Re G_y < 0`` the value lies strictly inside (0, 2π): (0, π) for ``Im > 0`` and
    (π, 2π) for ``Im < 0``.

    Parameters
    ----------
    gy : array_like, complex
        Oriented receptance G_y(jω), m/N, any shape.
    """
    g = np.asarray(gy, dtype=complex)
    return np.mod(2.0 * np.arctan2(g.imag, g.real) - np.pi, 2.0 * np.pi)


def lobe_speed_rpm(freq_hz, gy, lobe) -> np.ndarray:
    """Spindle speed of lobe ``N`` at the chatter frequency (eq. 8), rpm.

    ``speed_rpm = 60·f / (N + ε/2π)``; broadcasts ``freq_hz`` and ``gy`` (same shape) against
    ``lobe`` (integers ≥ 0), e.g. ``lobe[:, None]`` for an (n_lobes, n_freq) table.

    Parameters
    ----------
    freq_hz : array_like
        Chatter frequencies, Hz.
    gy : array_like, complex
        Oriented receptance G_y at ``freq_hz``, m/N, same shape.
    lobe : int or array_like of int
        Lobe numbers N ≥ 0.
    """
    f = np.asarray(freq_hz, dtype=float)
    waves = np.asarray(lobe, dtype=float) + phase_shift(gy) / (2.0 * np.pi)
    # In place where the shapes allow: a lobe table is then one (n_lobes, n_freq) array, not two.
    in_place = isinstance(waves, np.ndarray) and waves.shape == np.broadcast_shapes(f.shape, waves.shape)
    with np.errstate(divide="ignore"):
        return np.divide(60.0 * f, waves, out=waves if in_place else None)
