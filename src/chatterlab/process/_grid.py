"""Frequency grid that resolves every mode of a system, for the lobes of a computed FRF.

The limit width (eq. 7) is smallest just above a resonance (at ``f_n·√(1 + 2ζ)`` for one mode),
within a half-power bandwidth ``Δf = 2ζ f_n`` of the peak, so a uniform grid coarse enough to
span the whole band misses lightly damped modes.  The grid here is a uniform base grid plus,
around each mode of :func:`chatterlab.dynamics.modes`, ``points_per_bandwidth`` points per
bandwidth within ±4 bandwidths and a sparser skirt out to ±40 bandwidths.
"""

from __future__ import annotations

import functools

import numpy as np

from chatterlab import _validation as v
from chatterlab.dynamics import StateSpace, Structure, modes
from chatterlab.errors import ModelError

__all__ = ["frequency_grid", "grid_around"]

_CORE_HALF_WIDTH = 4.0  # bandwidths each side of a mode sampled densely
_SKIRT_HALF_WIDTH = 40.0  # bandwidths each side sampled at a quarter of the density
_MIN_RELATIVE_BANDWIDTH = 1e-5  # floor of Δf/f_n, for undamped modes


def frequency_grid(
    system: Structure | StateSpace,
    *,
    freq_max_hz: float | None = None,
    points_per_bandwidth: int = 16,
    n_base: int = 2000,
) -> np.ndarray:
    """Strictly increasing frequencies, Hz, in (0, freq_max_hz], dense around every mode.

    Parameters
    ----------
    system : Structure or StateSpace
    freq_max_hz : float, optional
        Upper end of the grid, Hz; default 2.5 × the highest undamped natural frequency.
    points_per_bandwidth : int
        Points per half-power bandwidth ``2ζ f_n`` near each mode (≥ 2).
    n_base : int
        Points of the uniform base grid (≥ 2).
    """
    m = modes(system)
    return grid_around(
        m.freq_hz, m.zeta, freq_max_hz=freq_max_hz, points_per_bandwidth=points_per_bandwidth, n_base=n_base
    )


def grid_around(
    freq_hz: np.ndarray,
    zeta: np.ndarray,
    *,
    freq_max_hz: float | None = None,
    points_per_bandwidth: int = 16,
    n_base: int = 2000,
) -> np.ndarray:
    """The grid of :func:`frequency_grid` for modes given by ``freq_hz`` (Hz) and ``zeta``."""
    if int(points_per_bandwidth) < 2 or int(n_base) < 2:
        raise ModelError(
            f"points_per_bandwidth and n_base: expected integers >= 2, got {points_per_bandwidth} and {n_base}"
        )
    if freq_max_hz is None:
        if len(freq_hz) == 0:
            raise ModelError(
                "system: has no oscillating modes to place a frequency grid around; give freq_hz "
                "(the frequencies, Hz) to lobes(), or freq_max_hz here"
            )
        top = 2.5 * float(np.max(freq_hz))
    else:
        top = v.positive_scalar(freq_max_hz, "freq_max_hz", "Hz")
    core, skirt = _offsets(int(points_per_bandwidth))
    fn = np.asarray(freq_hz, dtype=float)
    z = np.asarray(zeta, dtype=float)
    below = fn <= top
    fn, z = fn[below, None], z[below, None]
    bw = np.maximum(2.0 * z, _MIN_RELATIVE_BANDWIDTH) * fn  # half-power bandwidths, Hz
    around = [(fn + bw * offsets).ravel() for offsets in (core, skirt)]
    # Sorted runs (the base grid, each mode's core and skirt): the stable sort merges them.
    grid = np.sort(np.concatenate([np.linspace(top / n_base, top, int(n_base)), *around]), kind="stable")
    grid = grid[(grid > 0) & (grid <= top)]
    # Points closer than 1e-12 of f to the one before are one point (equal ones too).
    keep = np.ones(grid.size, dtype=bool)
    keep[1:] = grid[1:] - grid[:-1] > 1e-12 * grid[1:]
    return grid[keep]


@functools.cache
def _offsets(points_per_bandwidth: int) -> tuple[np.ndarray, np.ndarray]:
    """Offsets of the dense core and of the skirt around a mode, in bandwidths (read-only, shared)."""
    n_core = int(np.ceil(2 * _CORE_HALF_WIDTH * points_per_bandwidth))
    n_skirt = int(np.ceil(2 * _SKIRT_HALF_WIDTH * points_per_bandwidth / 4))
    core = np.linspace(-_CORE_HALF_WIDTH, _CORE_HALF_WIDTH, n_core + 1)
    skirt = np.linspace(-_SKIRT_HALF_WIDTH, _SKIRT_HALF_WIDTH, n_skirt + 1)
    core.setflags(write=False)
    skirt.setflags(write=False)
    return core, skirt
