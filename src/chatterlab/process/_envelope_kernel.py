"""The envelope's values in one compiled loop (numba, ``chatterlab[fast]``): :func:`._envelope.numpy_envelope_values` without its temporaries.

The numpy path enumerates every (segment, grid point) pair in arrays; here each joined segment of
each lobe row finds the grid points its speed span holds (walking from the last point's) and interpolates each one
with the same formula, ``b_t + (s − s_t)/(s_{t+1} − s_t) · (b_{t+1} − b_t)`` (0 on a segment of zero
length), in the same IEEE operations (no fastmath), so the minimum per grid point is the same
number, bit for bit (``tests/process/test_envelope_kernel.py``).  The numpy path's row skip only
leaves out rows that cannot lower the envelope, so running every row changes no value.  numba is
imported only when this module is (``cache=True`` keeps the compiled code on disk).
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def _at_or_above(grid, s, i):  # pragma: no cover - compiled
    """``searchsorted(grid, s, side="left")``, walking from index ``i`` (the last point's: lobes are smooth)."""
    while i > 0 and grid[i - 1] >= s:
        i -= 1
    while i < grid.size and grid[i] < s:
        i += 1
    return i


@njit(cache=True)
def _above(grid, s, i):  # pragma: no cover - compiled
    """``searchsorted(grid, s, side="right")``, from ``i = searchsorted(grid, s, side="left")``."""
    while i < grid.size and grid[i] == s:
        i += 1
    return i


@njit(cache=True)
def envelope_kernel(speed, b_lim, joined, grid, env):  # pragma: no cover - compiled
    """Lower ``env`` (n_grid,) to the lobes' values on ``grid``: every row of ``speed`` (n_rows, n_points);
    ``b_lim`` and ``joined`` have one row per lobe row or one row shared by all (shape (1, ...))."""
    n_rows, n_points = speed.shape
    for r in range(n_rows):
        rb = r if b_lim.shape[0] > 1 else 0
        rj = r if joined.shape[0] > 1 else 0
        # grid points at or above, and above, each lobe point (searchsorted left and right)
        first = _at_or_above(grid, speed[r, 0], 0)
        past = _above(grid, speed[r, 0], first)
        for t in range(n_points - 1):
            s0, s1 = speed[r, t], speed[r, t + 1]
            next_first = _at_or_above(grid, s1, first)
            next_past = _above(grid, s1, next_first)
            if joined[rj, t]:
                i0, i1 = (first, next_past) if s1 >= s0 else (next_first, past)
                b0, b1 = b_lim[rb, t], b_lim[rb, t + 1]
                span = s1 - s0
                for i in range(i0, i1):
                    fraction = (grid[i] - s0) / span if span != 0 else 0.0
                    value = b0 + fraction * (b1 - b0)
                    if value < env[i] or value != value:  # np.minimum: a NaN wins
                        env[i] = value
            first, past = next_first, next_past


def compiled_envelope_values(speed_rpm: np.ndarray, b_lim_m: np.ndarray, joined: np.ndarray, grid: np.ndarray):
    """The envelope on ``grid`` (rpm), m (inf where no lobe reaches): the arrays of a ``LobeCurves``."""
    env = np.full(grid.size, np.inf)
    envelope_kernel(
        np.ascontiguousarray(speed_rpm, dtype=float),
        np.ascontiguousarray(np.atleast_2d(b_lim_m), dtype=float),
        np.ascontiguousarray(np.atleast_2d(joined), dtype=np.bool_),
        np.ascontiguousarray(grid, dtype=float),
        env,
    )
    return env
