"""Lower envelope of the lobes on a speed grid, in O(n log n) of the data (paper Fig. 9).

Lobe N is the polyline through the points ``(speed_N(f_t), b_lim(f_t))`` of the frequencies
``f_t`` where ``Re G_y < 0``; consecutive points are joined where they are neighbours on the
frequency grid (same band).  The envelope at a grid speed s is the lowest value, over all
segments whose speed span holds s, of the segment's linear interpolation.

All segments of a lobe are handled at once: ``searchsorted`` gives the grid points each one spans,
the (segment, grid point) pairs are enumerated with ``repeat``, and ``minimum.at`` reduces them per
grid point.  The cost is one pass over the lobe's points plus one per grid point a segment spans
(a lobe spans the speed range about once or twice), so a noisy FRF, whose lobes zig-zag into
millions of tiny monotonic *pieces*, costs no more than a clean one — the former loop over pieces,
with two ``searchsorted`` calls each, took 14–100 s for large noisy FRFs.

Most lobes of a wide frequency grid never reach the envelope (the high lobes of the high modes: 509
of the cross slide's 592 grooving lobes): a lobe whose lowest segment inside the speed range lies
above the envelope of the lobes before it cannot lower it anywhere, and is skipped
(:func:`_row_floors`, one vectorised pass for all lobes) — the envelope is the same, bit for bit.

A *piece* is a maximal run of segments of one lobe, joined and monotonic in speed (turning points
belong to both pieces they separate); on a piece ``b_lim`` is a function of speed.  Where the piece
forming the envelope changes between two grid points, the crossing of the two pieces (the
envelope's peak) is located exactly on their polylines.

The envelope's value at a speed is the exact minimum; the lobe reported with it is the lowest lobe
(then the lowest frequency) whose value lies within :data:`TIE_RTOL` of that minimum.  At a crossing
inserted into the grid two lobes meet to rounding, so the exact minimum alone would pick the lobe,
and its chatter frequency, by the last bit of b_lim — which any rounding change (BLAS threads, the
order of a sum) flips.
"""

from __future__ import annotations

import bisect
import functools
import importlib.util
import math
import operator
import sys
from dataclasses import dataclass

import numpy as np

__all__ = [
    "TIE_RTOL",
    "LobeCurves",
    "Envelope",
    "envelope",
    "numpy_envelope",
    "envelope_values",
    "numpy_envelope_values",
    "crossings",
]

#: Lobes within this fraction of the envelope's minimum at a speed are tied there (the lowest lobe is
#: reported).  At a crossing inserted into the grid the two lobes' values differ by their difference in
#: relative slope ``d ln b / d ln s`` (up to ~100 for steep lobes) times the rounding of the crossing
#: speed and of the interpolation (a few ε): up to a few hundred ulp of b; 1e-12 (≈ 4500 ε) covers
#: that with margin.  Two lobes that differ in slope by δ tie only within 1e-12/δ (relative) of their
#: crossing speed — 1e-9 rpm at 1000 rpm for δ = 1 — so away from crossings the lowest lobe is the
#: exact minimum's, and the value reported is the exact minimum always.
TIE_RTOL = 1e-12


@dataclass(frozen=True)
class LobeCurves:
    """Lobes N = ``numbers`` as polylines over shared frequency points.

    numbers : (n_lobes,) lobe numbers; speed_rpm : (n_lobes, n_points); freq_hz : (n_points,);
    b_lim_m : (n_points,), shared by the lobes (turning, ZOA), or (n_lobes, n_points), one row per
    lobe (the multi-frequency method, whose depth depends on the speed); joined : (n_points − 1,)
    or (n_lobes, n_points − 1) bool, points t and t+1 are neighbours on the frequency grid.
    """

    numbers: np.ndarray
    speed_rpm: np.ndarray
    b_lim_m: np.ndarray
    freq_hz: np.ndarray
    joined: np.ndarray

    def b_row(self, row: int) -> np.ndarray:
        """The limit of lobe row ``row`` at every point, m, shape (n_points,)."""
        return self.b_lim_m if self.b_lim_m.ndim == 1 else self.b_lim_m[row]

    def joined_row(self, row: int) -> np.ndarray:
        """Which neighbouring points lobe row ``row`` joins, shape (n_points − 1,)."""
        return self.joined if self.joined.ndim == 1 else self.joined[row]


@dataclass(frozen=True)
class Envelope:
    """The envelope on a speed grid and, per grid point, the segment forming it.

    b_lim_m (inf where no lobe reaches); row (-1 where none): lobe row; seg: first point t of the
    segment (t, t+1); piece_first, piece_last: first and last point of its piece.
    """

    b_lim_m: np.ndarray
    row: np.ndarray
    seg: np.ndarray
    piece_first: np.ndarray
    piece_last: np.ndarray

    def chatter_freq_hz(self, curves: LobeCurves, grid: np.ndarray) -> np.ndarray:
        """Chatter frequency of the segment forming the envelope, Hz (NaN where none)."""
        out = np.full(grid.size, np.nan)
        at = self.row >= 0
        r, t = self.row[at], self.seg[at]
        s0, s1 = curves.speed_rpm[r, t], curves.speed_rpm[r, t + 1]
        f0, f1 = curves.freq_hz[t], curves.freq_hz[t + 1]
        out[at] = f0 + _fraction(grid[at], s0, s1) * (f1 - f0)
        return out

    def lobe(self, curves: LobeCurves) -> np.ndarray:
        """Lobe number N forming the envelope (-1 where none)."""
        return np.where(self.row >= 0, curves.numbers[np.maximum(self.row, 0)], -1)


def _fraction(s: np.ndarray, s0: np.ndarray, s1: np.ndarray) -> np.ndarray:
    """Position of s on the segments (s0, s1), 0…1; 0 on a segment of zero length."""
    span = s1 - s0
    return np.divide(s - s0, span, out=np.zeros_like(s), where=span != 0)


def _piece_bounds(seg: np.ndarray, rising: np.ndarray, k: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """First and last point of the pieces of the segments ``k`` of a block of lobes.

    ``rising``: (n_block, n_seg), per lobe row and segment ``seg``; ``k``: flat (row, segment)
    indices into it, row-major.  A piece never spans two rows (each row begins a new one).
    """
    new = np.ones(rising.shape, dtype=bool)
    new[:, 1:] = (seg[1:] != seg[:-1] + 1) | (rising[:, 1:] != rising[:, :-1])
    starts = np.flatnonzero(new)
    piece = np.searchsorted(starts, k, side="right") - 1
    ends = np.append(starts[1:], rising.size) - 1
    return seg[starts[piece] % seg.size], seg[ends[piece] % seg.size] + 1


_BLOCK_POINTS = 1 << 16  # lobe points handled at once: bounds the temporaries (~15 arrays of this size)


def _row_floors(curves: LobeCurves, lo: float, hi: float) -> np.ndarray:
    """Per lobe row, the lowest ``min(b_t, b_t+1)`` over its joined segments that reach into [lo, hi] rpm
    (inf for none; NaN where a b is NaN): a lower bound of every value the row gives the envelope on a
    grid inside [lo, hi].  Rows in blocks of about 2²⁰ points, so the temporaries stay small."""
    speed = curves.speed_rpm
    out = np.full(speed.shape[0], np.inf)
    if speed.shape[1] < 2:
        return out
    b = curves.b_lim_m
    floor = np.minimum(b[..., :-1], b[..., 1:])  # (n_points − 1,) shared, or one row per lobe
    step = max(1, (1 << 20) // speed.shape[1])
    for start in range(0, speed.shape[0], step):
        block = speed[start : start + step]
        below, above = block < lo, block > hi  # NaN speeds are neither: their segments count (conservative)
        outside = (below[:, :-1] & below[:, 1:]) | (above[:, :-1] & above[:, 1:])
        joined = curves.joined if curves.joined.ndim == 1 else curves.joined[start : start + step]
        low = floor if floor.ndim == 1 else floor[start : start + step]
        out[start : start + step] = np.where(~outside & joined, low, np.inf).min(axis=1)
    return out


def envelope(curves: LobeCurves, grid: np.ndarray) -> Envelope:
    """Minimum over all lobes on the speed grid ``grid`` (rpm, increasing), with the segment forming it:
    of the segments within :data:`TIE_RTOL` of the minimum, the lowest lobe row, then the lowest frequency.

    By :func:`numpy_envelope`, or in compiled loops (:mod:`._envelope_kernel`, the same rule on the
    same values) in a process that has numba loaded already: a diagram does not pay its import.
    """
    if grid.size == 0 or curves.freq_hz.size < 2 or "numba" not in sys.modules or not _numba_available():
        return numpy_envelope(curves, grid)
    from chatterlab.process._envelope_kernel import compiled_envelope_values, compiled_envelope_winners

    values = compiled_envelope_values(curves.speed_rpm, curves.b_lim_m, curves.joined, grid)
    row_of, seg_of = compiled_envelope_winners(
        curves.speed_rpm, curves.b_lim_m, curves.joined, grid, _tie_limit(values)
    )
    return Envelope(values, row_of, seg_of, *_pieces_of(curves, row_of, seg_of))


def _tie_limit(values: np.ndarray) -> np.ndarray:
    """The largest value, m, that ties with the envelope's minimum ``values`` (m) at each speed."""
    return values + TIE_RTOL * np.abs(values)


def numpy_envelope(curves: LobeCurves, grid: np.ndarray) -> Envelope:
    """:func:`envelope` in numpy (the reference of the compiled loops, and their fallback).

    The lobes are handled in blocks of rows, each block in one vectorised pass (its (row, segment)
    pairs enumerated in row-major order), so that a model with a few thousand points per lobe
    costs a handful of numpy calls, not a few per lobe, while a huge noisy FRF stays bounded in memory.
    The running minimum only falls, so a pair above its tie limit never ties the final one: each
    block keeps the few pairs within it, and the first of those still tied at the end wins.
    """
    n = grid.size
    env = np.full(n, np.inf)
    n_rows, n_points = curves.numbers.size, curves.freq_hz.size
    # Lobes of one shared depth row and join mask go in blocks of rows; per-lobe depths (the
    # multi-frequency method) have their own segments per row, so each row is a block of its own.
    per_row = curves.b_lim_m.ndim == 2 or curves.joined.ndim == 2
    rows_per_block = 1 if per_row else max(1, _BLOCK_POINTS // max(n_points, 1))
    shared_seg = None if per_row else np.flatnonzero(curves.joined)
    floors = _row_floors(curves, grid[0], grid[-1]) if n else np.full(n_rows, -np.inf)
    tied: list[tuple[np.ndarray, ...]] = []  # (grid point, value, row, segment, piece first, piece last)
    for start in range(0, n_rows, rows_per_block):
        rows = np.arange(start, min(start + rows_per_block, n_rows))
        # A row that cannot come within the ties of the envelope changes nothing; the margin covers the
        # rounding of the interpolation within a segment.
        rows = rows[~(floors[rows] > env.max() * (1.0 + 1e-9))] if n else rows
        if rows.size == 0:
            continue
        b = curves.b_row(int(rows[0]))
        seg = np.flatnonzero(curves.joined_row(int(rows[0]))) if shared_seg is None else shared_seg
        n_seg = seg.size
        if n_seg == 0:
            continue
        speed = curves.speed_rpm[rows]  # (n_block, n_points)
        # Grid points at or above each lobe point (one search per point, shared by its segments).
        at_or_above = np.searchsorted(grid, speed, side="left")
        above = at_or_above + (grid[np.minimum(at_or_above, n - 1)] == speed)
        s0, s1 = speed[:, seg], speed[:, seg + 1]  # (n_block, n_seg)
        rising = s1 >= s0
        i0 = np.where(rising, at_or_above[:, seg], at_or_above[:, seg + 1]).ravel()
        i1 = np.where(rising, above[:, seg + 1], above[:, seg]).ravel()
        counts = np.maximum(i1 - i0, 0)
        spans = np.flatnonzero(counts)  # flat (row, segment) indices, row-major
        if spans.size == 0:
            continue
        counts = counts[spans]
        pair = np.repeat(spans, counts)
        offset = np.arange(pair.size) - np.repeat(np.cumsum(counts) - counts, counts)
        pair_grid = i0[pair] + offset
        t = seg[pair % n_seg]
        vals = b[t] + _fraction(grid[pair_grid], s0.ravel()[pair], s1.ravel()[pair]) * (b[t + 1] - b[t])
        np.minimum.at(env, pair_grid, vals)
        keep = np.flatnonzero(vals <= _tie_limit(env[pair_grid]))
        k = pair[keep]
        tied.append((pair_grid[keep], vals[keep], rows[k // n_seg], seg[k % n_seg], *_piece_bounds(seg, rising, k)))
    row_of, seg_of, first_of, last_of = np.full(n, -1), *(np.zeros(n, dtype=int) for _ in range(3))
    if tied:
        g, vals, row, segment, first, last = (np.concatenate(column) for column in zip(*tied))
        final = np.flatnonzero(vals <= _tie_limit(env[g]))  # row-major order per grid point
        g_win, first_pair = np.unique(g[final], return_index=True)
        win = final[first_pair]
        row_of[g_win], seg_of[g_win], first_of[g_win], last_of[g_win] = row[win], segment[win], first[win], last[win]
    return Envelope(env, row_of, seg_of, first_of, last_of)


def _pieces_of(curves: LobeCurves, row_of: np.ndarray, seg_of: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """First and last points of the pieces of the segments ``seg_of`` of lobe rows ``row_of`` (0 where a row is -1)."""
    first_of, last_of = np.zeros(row_of.size, dtype=int), np.zeros(row_of.size, dtype=int)
    for row in np.unique(row_of[row_of >= 0]).tolist():  # the few lobes that form the envelope
        at = np.flatnonzero(row_of == row)
        seg = np.flatnonzero(curves.joined_row(row))
        speed = curves.speed_rpm[row]
        rising = (speed[seg + 1] >= speed[seg])[None, :]
        first_of[at], last_of[at] = _piece_bounds(seg, rising, np.searchsorted(seg, seg_of[at]))
    return first_of, last_of


@functools.cache
def _numba_available() -> bool:
    """Whether numba can be imported (without importing it)."""
    return importlib.util.find_spec("numba") is not None


# numba's import costs a process about 0.5–0.8 s of CPU, the numpy path about 9 ns a lobe point more
# than the compiled loop (~0.2 ms of a 2-mode point's ~22,000): a process that has numba loaded uses it at
# once; one that has not (a study worker) imports it once its numpy envelopes have spent about as much,
# ~70 million lobe points (~3,000 such points).
_COMPILE_AFTER_POINTS = 70_000_000
_numpy_points = 0  # lobe points this process has enveloped in numpy (a race only delays the switch)


def envelope_values(curves: LobeCurves, grid: np.ndarray) -> np.ndarray:
    """``envelope(curves, grid).b_lim_m`` alone, m (inf where no lobe reaches): bit for bit the same values.

    In one compiled loop when numba is installed (``chatterlab[fast]``, :mod:`._envelope_kernel`) and
    already loaded, or once this process has enveloped ``_COMPILE_AFTER_POINTS`` lobe points in numpy
    (its import then pays); else by :func:`numpy_envelope_values` — the same numbers.
    """
    global _numpy_points
    if not _numba_available() or grid.size == 0 or curves.freq_hz.size < 2:
        return numpy_envelope_values(curves, grid)
    if "numba" not in sys.modules and _numpy_points < _COMPILE_AFTER_POINTS:
        _numpy_points += curves.speed_rpm.size
        return numpy_envelope_values(curves, grid)
    from chatterlab.process._envelope_kernel import compiled_envelope_values

    return compiled_envelope_values(curves.speed_rpm, curves.b_lim_m, curves.joined, np.asarray(grid, dtype=float))


def numpy_envelope_values(curves: LobeCurves, grid: np.ndarray) -> np.ndarray:
    """:func:`envelope_values` in numpy (the reference of the compiled loop, and its fallback).

    A parameter study records the envelope's values only, so none of what :func:`envelope` keeps
    for the diagram (lobe, segment and piece of each minimum, the tie rules that choose them) is
    needed — and a segment that spans no grid point gives none a value.  Of a 2-mode model's ~20,000
    lobe points, ~300 segments span one of 60 speeds: a cheap test (:class:`_GridSearch`) keeps the
    segments that may span one, only their ends are searched in ``grid``, and only the (segment,
    grid point) pairs left are interpolated, with the formula of :func:`envelope` — so the values are
    its values, bit for bit.  Lobe speeds are finite (eq. 8 where Re G_y < 0: the phase ε lies
    inside (0, 2π)).
    """
    env = np.full(grid.size, np.inf)
    if grid.size and curves.numbers.size and curves.freq_hz.size >= 2:
        search = _GridSearch(np.asarray(grid, dtype=float))
        _lower_envelope(env, curves.speed_rpm, curves.b_lim_m, curves.joined, search)
    return env


#: Lobe points per block of rows in :func:`_lower_envelope`: its temporaries (64 KiB each) stay below
#: glibc's default mmap threshold (128 KiB); larger ones are mapped and zero-filled afresh at every call
#: (blocks of 2¹⁵ points: ~110 page faults a 2-mode point, ~0.4 ms).
_VALUES_BLOCK_POINTS = 1 << 13


class _GridSearch:
    """Where speeds fall on an increasing grid: exactly, and a cheap test of which segments span no grid point.

    ``codes``: the grid with each point followed by the next float above it, so that one
    ``searchsorted(codes, s, side="right")`` gives, for a speed s, ``2k`` when s lies strictly between
    grid points k − 1 and k and ``2k + 1`` when s equals grid point k: ``code >> 1`` is
    ``searchsorted(grid, s, "left")``, ``(code + 1) >> 1`` is ``searchsorted(grid, s, "right")``.

    On a grid close to evenly spaced (a study's ``linspace``) the cell of a speed is
    ``u = (s − grid[0]) · (n − 1)/(grid[−1] − grid[0])`` rounded down: the rounded operations are
    monotonic, so where ``u`` lies farther than ``deviation`` (the largest ``|u(grid[k]) − k|``) from
    every integer, the grid points below s are exactly those below ``u``, and a segment whose two ends
    fall in the same cell spans none.  Only the other segments are searched exactly.
    """

    def __init__(self, grid: np.ndarray) -> None:
        self.grid = grid
        self.codes = np.column_stack([grid, np.nextafter(grid, np.inf)]).ravel()
        self.evenly = False
        if grid.size >= 2 and grid[-1] > grid[0]:
            self.start, self.per_rpm = grid[0], (grid.size - 1) / (grid[-1] - grid[0])
            deviation = float(np.max(np.abs((grid - self.start) * self.per_rpm - np.arange(grid.size))))
            self.evenly, self.margin = deviation < 0.25, deviation + 1e-9

    def may_span(self, speed: np.ndarray) -> np.ndarray | None:
        """Per segment of each row of ``speed`` (n_rows, m): False where it surely spans no grid point
        (n_rows, m − 1); None on an uneven grid (every segment may)."""
        if not self.evenly:
            return None
        u = speed - self.start
        u *= self.per_rpm
        cell = np.floor(u)
        u -= cell  # the fraction, 0 ≤ u < 1 (to rounding, which the margin covers)
        near = (u <= self.margin) | (u >= 1.0 - self.margin)
        np.clip(cell, -1.0, self.grid.size - 1.0, out=cell)  # below and above the grid: one cell each
        return (cell[:, :-1] != cell[:, 1:]) | near[:, :-1] | near[:, 1:]


def _lower_envelope(env: np.ndarray, speed: np.ndarray, b: np.ndarray, joined: np.ndarray, search: _GridSearch) -> None:
    """Lower ``env`` (n_grid,) to the values of the joined segments of lobes ``speed`` (n_rows, m) on
    ``search.grid``: ``b`` (m,) or (n_rows, m), ``joined`` (m − 1,) or (n_rows, m − 1).

    The segments that may span a grid point are found in blocks of :data:`_VALUES_BLOCK_POINTS` points,
    then interpolated all at once."""
    n_rows, m = speed.shape
    if m < 2:
        return
    grid, step = search.grid, max(1, _VALUES_BLOCK_POINTS // m)
    found = []
    for start in range(0, n_rows, step):
        block = speed[start : start + step]
        block_joined = joined if joined.ndim == 1 else joined[start : start + step]
        may_span = search.may_span(block)
        if may_span is None:
            may_span = np.broadcast_to(block_joined, (block.shape[0], m - 1))
        else:
            may_span &= block_joined
        found.append(np.flatnonzero(may_span) + start * (m - 1))
    row, t = np.divmod(np.concatenate(found) if len(found) > 1 else found[0], m - 1)
    code0 = np.searchsorted(search.codes, speed[row, t], side="right")
    code1 = np.searchsorted(search.codes, speed[row, t + 1], side="right")
    # A segment spans grid points when its ends fall in different places, or on one grid point.
    keep = np.flatnonzero((code0 != code1) | (code0 & 1).astype(bool))
    if keep.size == 0:
        return
    row, t, code0, code1 = row[keep], t[keep], code0[keep], code1[keep]
    first = np.minimum(code0, code1) >> 1  # the first grid point at or above the lower end
    counts = ((np.maximum(code0, code1) + 1) >> 1) - first
    pair = np.repeat(np.arange(keep.size), counts)  # (segment, grid point) pairs
    pair_grid = np.repeat(first - np.cumsum(counts) + counts, counts) + np.arange(pair.size)
    row, t = row[pair], t[pair]
    b0, b1 = (b[t], b[t + 1]) if b.ndim == 1 else (b[row, t], b[row, t + 1])
    vals = b0 + _fraction(grid[pair_grid], speed[row, t], speed[row, t + 1]) * (b1 - b0)
    np.minimum.at(env, pair_grid, vals)


def _piece_window(curves: LobeCurves, piece: tuple[int, int, int], lo: float, hi: float):
    """A piece's points with speeds in (lo, hi) and one more on each side, speeds ascending.

    A piece is monotonic in speed, so the window is found by bisection: long pieces cost log n.
    """
    row, first, last = piece
    speed = curves.speed_rpm[row]
    key = None if speed[last] >= speed[first] else operator.neg
    a, z = (lo, hi) if key is None else (-hi, -lo)
    i0 = max(bisect.bisect_right(speed, a, first, last + 1, key=key) - 1, first)
    i1 = min(bisect.bisect_left(speed, z, first, last + 1, key=key) + 1, last + 1)
    s, b = speed[i0:i1], curves.b_row(row)[i0:i1]
    return (s, b) if key is None else (s[::-1], b[::-1])


def crossings(curves: LobeCurves, grid: np.ndarray, env: Envelope) -> np.ndarray:
    """Speeds where the piece forming the envelope hands over to the next, between grid points."""
    piece_key = np.where(env.row >= 0, env.row * curves.freq_hz.size + env.piece_first, -1)
    handover = np.flatnonzero((piece_key[:-1] != piece_key[1:]) & (env.row[:-1] >= 0) & (env.row[1:] >= 0))
    out = []
    for i in handover:
        lo, hi = grid[i], grid[i + 1]
        a, b = (
            _piece_window(curves, (int(env.row[k]), int(env.piece_first[k]), int(env.piece_last[k])), lo, hi)
            for k in (i, i + 1)
        )
        s = np.unique(np.concatenate([[lo, hi], a[0], b[0]]))
        s = s[(s >= lo) & (s <= hi)]
        at = [np.interp(s, w[0], w[1], left=np.inf, right=np.inf) for w in (a, b)]
        diff = at[0] - at[1]  # <= 0 while a is lower
        j = int(np.argmax(diff > 0))
        if j == 0:
            continue
        d0, d1 = diff[j - 1], diff[j]
        if math.isfinite(d0) and math.isfinite(d1):
            out.append(s[j - 1] + (s[j] - s[j - 1]) * (-d0) / (d1 - d0))
        else:
            out.append(s[j] if not math.isfinite(d0) else s[j - 1])
    return np.asarray(out, dtype=float)
