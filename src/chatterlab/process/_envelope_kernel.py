"""The envelope's values and the lobes forming it in compiled loops (numba, ``chatterlab[fast]``): :func:`._envelope.numpy_envelope_values` and :func:`._envelope.numpy_envelope` without their temporaries.

The numpy path enumerates every (segment, grid point) pair in arrays; here each joined segment of
each lobe row finds the grid points its speed span holds (walking from the last point's) and interpolates each one
with the same formula, ``b_t + (s − s_t)/(s_{t+1} − s_t) · (b_{t+1} − b_t)`` (0 on a segment of zero
length), in the same IEEE operations (no fastmath), so the minimum per grid point is the same
number, bit for bit (``tests/process/test_envelope_kernel.py``).  The numpy paths leave out only
segments that cannot give a grid point a lower value (rows above the envelope, segments spanning no
grid point), so running every segment changes no value.  numba is
imported only when this module is (``cache=True`` keeps the compiled code on disk), and the
kernels are loaded at import (:func:`_load`).
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, inline="always")
def _grid_bounds(speed, r, grid, first, past):  # pragma: no cover - compiled
    """``first[t]``, ``past[t]`` = ``searchsorted(grid, speed[r, t], side="left" / "right")``, found by
    walking from the last point's (a lobe is smooth: a step or two; the grid strictly increasing)."""
    n = grid.size
    i = 0
    for t in range(speed.shape[1]):
        s = speed[r, t]
        while i > 0 and grid[i - 1] >= s:
            i -= 1
        while i < n and grid[i] < s:
            i += 1
        first[t] = i
        past[t] = i + 1 if i < n and grid[i] == s else i


@njit(cache=True)
def envelope_kernel(speed, b_lim, joined, grid, env):  # pragma: no cover - compiled
    """Lower ``env`` (n_grid,) to the lobes' values on ``grid``: every row of ``speed`` (n_rows, n_points);
    ``b_lim`` and ``joined`` have one row per lobe row or one row shared by all (shape (1, ...)).

    ``first[t]``, ``past[t]``: where each point's speed falls on ``grid`` (:func:`_grid_bounds`,
    inlined: loading the kernel from numba's cache stays one load).
    """
    n_rows, n_points = speed.shape
    first = np.empty(n_points, dtype=np.int64)
    past = np.empty(n_points, dtype=np.int64)
    for r in range(n_rows):
        rb = r if b_lim.shape[0] > 1 else 0
        rj = r if joined.shape[0] > 1 else 0
        _grid_bounds(speed, r, grid, first, past)
        for t in range(n_points - 1):
            if not joined[rj, t]:
                continue
            s0, s1 = speed[r, t], speed[r, t + 1]
            i0, i1 = (first[t], past[t + 1]) if s1 >= s0 else (first[t + 1], past[t])
            b0, b1 = b_lim[rb, t], b_lim[rb, t + 1]
            span = s1 - s0
            for k in range(i0, i1):
                fraction = (grid[k] - s0) / span if span != 0 else 0.0
                value = b0 + fraction * (b1 - b0)
                if value < env[k] or value != value:  # np.minimum: a NaN wins
                    env[k] = value


@njit(cache=True)
def winners_kernel(speed, b_lim, joined, grid, limit, row_of, seg_of):  # pragma: no cover - compiled
    """Per grid point, the first (row, segment t) in row-major order whose value is at most ``limit``
    (n_grid,): ``row_of`` (-1 where none yet) and ``seg_of`` are set there — the rule of
    :func:`._envelope.numpy_envelope` (the lowest lobe, then the lowest frequency, of the
    ties), with the value of :func:`envelope_kernel`, and the grid searches of it.
    """
    n_rows, n_points = speed.shape
    first = np.empty(n_points, dtype=np.int64)
    past = np.empty(n_points, dtype=np.int64)
    for r in range(n_rows):
        rb = r if b_lim.shape[0] > 1 else 0
        rj = r if joined.shape[0] > 1 else 0
        _grid_bounds(speed, r, grid, first, past)
        for t in range(n_points - 1):
            if not joined[rj, t]:
                continue
            s0, s1 = speed[r, t], speed[r, t + 1]
            i0, i1 = (first[t], past[t + 1]) if s1 >= s0 else (first[t + 1], past[t])
            b0, b1 = b_lim[rb, t], b_lim[rb, t + 1]
            span = s1 - s0
            for k in range(i0, i1):
                if row_of[k] >= 0:
                    continue
                fraction = (grid[k] - s0) / span if span != 0 else 0.0
                if b0 + fraction * (b1 - b0) <= limit[k]:
                    row_of[k] = r
                    seg_of[k] = t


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


def compiled_envelope_winners(
    speed_rpm: np.ndarray, b_lim_m: np.ndarray, joined: np.ndarray, grid: np.ndarray, limit: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Per speed of ``grid`` (rpm), the lobe row (-1: none) and segment of the first lobe within ``limit`` (m)."""
    row_of = np.full(grid.size, -1, dtype=np.int64)
    seg_of = np.zeros(grid.size, dtype=np.int64)
    winners_kernel(
        np.ascontiguousarray(speed_rpm, dtype=float),
        np.ascontiguousarray(np.atleast_2d(b_lim_m), dtype=float),
        np.ascontiguousarray(np.atleast_2d(joined), dtype=np.bool_),
        np.ascontiguousarray(grid, dtype=float),
        np.ascontiguousarray(limit, dtype=float),
        row_of,
        seg_of,
    )
    return row_of, seg_of


def _load() -> None:
    """Load the compiled kernel now (from numba's cache, else compile it): its first call costs ~0.3 s of CPU.

    A process imports this module only to call the kernel, so loading it at import costs nothing more;
    a study's forkserver of a long run (``studies._workers``, from ``COMPILED_PRELOAD_POINTS`` points)
    loads it once for all its workers.
    """
    one_lobe = (np.array([[0.0, 1.0]]), np.zeros(2), np.ones(1, dtype=bool), np.array([0.5]))
    compiled_envelope_values(*one_lobe)
    compiled_envelope_winners(*one_lobe, np.zeros(1))


_load()
