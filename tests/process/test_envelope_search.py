"""The envelope's values from the segments that may span a grid point only (issue 17, item 2).

``numpy_envelope_values`` searches in the grid only the ends of the segments that an evenly spaced grid's cells
cannot rule out; its values are checked against a brute force over every (segment, grid point) pair, the
diagram's envelope (``numpy_envelope``, every lobe point searched) and the compiled loop.
"""

import importlib

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from chatterlab.dynamics import Structure
from chatterlab.process import OrthogonalCut
from chatterlab.process import _envelope as envelope_module
from chatterlab.process._envelope import LobeCurves, numpy_envelope, numpy_envelope_values

lobes_module = importlib.import_module("chatterlab.process.lobes")


def brute_force(curves: LobeCurves, grid: np.ndarray) -> np.ndarray:
    """Every joined segment at every grid point its speed span holds: the envelope by its definition."""
    s0, s1 = curves.speed_rpm[:, :-1, None], curves.speed_rpm[:, 1:, None]
    b = np.broadcast_to(curves.b_lim_m, curves.speed_rpm.shape)
    b0, b1 = b[:, :-1, None], b[:, 1:, None]
    g = grid[None, None, :]
    inside = (np.minimum(s0, s1) <= g) & (g <= np.maximum(s0, s1))
    inside &= np.broadcast_to(curves.joined, s0.shape[:2])[..., None]
    with np.errstate(divide="ignore", invalid="ignore"):
        fraction = np.where(s1 != s0, (g - s0) / (s1 - s0), 0.0)
    values = np.where(inside, b0 + fraction * (b1 - b0), np.inf)
    return values.min(axis=(0, 1))


def _real_lobes(speed_rpm=(500.0, 5000.0), n_speeds=60) -> tuple[LobeCurves, np.ndarray]:
    """The benchmark's 2-mode model (two coupled directions): ~30 lobes over ~600 frequencies."""
    structure = Structure.from_modal(
        [118.0, 260.0], [0.028, 0.026], k=[4e7, 6e7], mode_directions=[[1.0, 0.3], [0.8, -0.6]], directions=("u", "w")
    )
    cut = OrthogonalCut.from_beta(2e9, 22.5, normal="u", tangent="w", directions=("u", "w"))
    points = lobes_module._lobe_points(structure, cut, speed_rpm, n_speeds, None, "tool", None, None)
    return points.curves, points.grid


@pytest.fixture(scope="module")
def real_lobes():
    return _real_lobes()


def _check(curves: LobeCurves, grid: np.ndarray) -> np.ndarray:
    values = numpy_envelope_values(curves, grid)
    assert_allclose(values, brute_force(curves, grid), rtol=1e-12, atol=0)
    assert_array_equal(values, numpy_envelope(curves, grid).b_lim_m)  # the diagram's values, bit for bit
    return values


def test_real_lobes_on_the_study_grid(real_lobes):
    curves, grid = real_lobes
    values = _check(curves, grid)
    assert np.isfinite(values).all() and curves.speed_rpm.size > 15_000


def test_a_range_edge_inside_a_lobe_and_a_range_no_lobe_reaches(real_lobes):
    curves, _ = real_lobes
    # Both ends of the range strictly inside lobe segments (the segments bracketing it span its first and last speeds).
    s = np.sort(curves.speed_rpm[3])
    inside = np.linspace(0.5 * (s[100] + s[101]), 0.5 * (s[400] + s[401]), 17)
    values = _check(curves, inside)
    assert np.isfinite(values).all()
    # Above the fastest lobe (N = 0 reaches ~2e6 rpm at its highest frequency): nothing reaches.
    beyond = np.linspace(1.01, 1.5, 9) * curves.speed_rpm.max()
    assert_array_equal(numpy_envelope_values(curves, beyond), np.inf)
    assert_array_equal(brute_force(curves, beyond), np.inf)


def test_lobe_points_on_grid_points_and_a_tie(real_lobes):
    """Grid points placed exactly on lobe points (one at the end of a segment, both ends of a zero-length
    segment) and next to them by one ulp; two lobe rows tied (the same row twice)."""
    curves, grid = real_lobes
    speed = curves.speed_rpm.copy()
    speed[5, 200:240] = np.round(speed[5, 200:240] / (grid[1] - grid[0])) * (grid[1] - grid[0]) + grid[0]
    speed[6, 300] = speed[6, 301] = grid[20]  # a zero-length segment on a grid point
    speed[7, 250] = np.nextafter(grid[30], np.inf)
    speed[7, 251] = np.nextafter(grid[30], -np.inf)  # a falling segment around a grid point by two ulps
    speed[8] = speed[9]  # a tie over the whole lobe
    tied = LobeCurves(curves.numbers, speed, curves.b_lim_m, curves.freq_hz, curves.joined)
    _check(tied, grid)
    # A lobe whose only joined segment has zero length, on a grid point: it gives that point its depth.
    alone = LobeCurves(
        np.array([0]),
        np.array([[10.0, 20.0, 20.0, 30.0]]),
        np.array([1.0, 2.0, 3.0, 4.0]),
        np.arange(4.0),
        np.array([False, True, False]),
    )
    assert_array_equal(_check(alone, np.linspace(15.0, 25.0, 3)), [np.inf, 2.0, np.inf])


def test_random_lobes_on_even_uneven_and_nearly_even_grids():
    """Speeds rounded to 0.1 rpm (on grid points of a 0.5 rpm grid, ties), per-lobe depths, NaN depths."""
    rng = np.random.default_rng(17)
    linspace = np.linspace(0.0, 100.0, 201)
    nearly = linspace * (1 + 1e-9 * rng.standard_normal(linspace.size))  # even to 1e-7 of a cell
    grids = (linspace, nearly, np.geomspace(1.0, 100.0, 50), np.array([42.5]), np.linspace(20.0, 30.0, 7))
    for per_row in (False, True):
        for _ in range(6):
            speed = np.round(rng.uniform(0.0, 100.0, (12, 40)), 1)
            speed[:, 9] = speed[:, 8]
            b = rng.uniform(0.1, 1.0, (12, 40) if per_row else 40)
            joined = rng.uniform(size=(12, 39) if per_row else 39) > 0.15
            curves = LobeCurves(np.arange(12), speed, b, np.arange(40.0), joined)
            for grid in grids:
                _check(curves, np.sort(grid))
    b_nan = rng.uniform(0.1, 1.0, 40)
    b_nan[7] = np.nan
    curves = LobeCurves(np.arange(12), speed, b_nan, np.arange(40.0), np.ones(39, dtype=bool))
    with np.errstate(invalid="ignore"):
        assert_array_equal(numpy_envelope_values(curves, linspace), numpy_envelope(curves, linspace).b_lim_m)


def test_the_grid_codes_are_both_searches():
    """``code >> 1`` and ``(code + 1) >> 1`` are searchsorted left and right, on and one ulp beside grid points."""
    grid = np.array([0.5, 1.0, np.nextafter(1.0, 2.0), 3.0, 7.25])
    search = envelope_module._GridSearch(grid)
    s = np.concatenate([grid, np.nextafter(grid, -np.inf), np.nextafter(grid, np.inf), [-1.0, 2.0, 9.0]])
    code = np.searchsorted(search.codes, s, side="right")
    assert_array_equal(code >> 1, np.searchsorted(grid, s, side="left"))
    assert_array_equal((code + 1) >> 1, np.searchsorted(grid, s, side="right"))


def test_the_cells_never_rule_out_a_segment_that_spans_a_grid_point():
    """Segment ends on grid points, a few ulps beside them and anywhere: every segment that spans a grid point
    (by searchsorted) may span one; an uneven grid rules none out."""
    rng = np.random.default_rng(3)
    for grid in (np.linspace(500.0, 5000.0, 60), np.linspace(-3.0, 0.7, 38)):
        search = envelope_module._GridSearch(grid)
        assert search.evenly
        ulps = rng.integers(-3, 4, (50, 80))
        on = grid[rng.integers(0, grid.size, (50, 80))]
        anywhere = rng.uniform(2 * grid[0] - grid[2], 2 * grid[-1] - grid[-3], (50, 80))
        speed = np.where(rng.uniform(size=(50, 80)) < 0.5, on + ulps * np.spacing(on), anywhere)
        left = np.searchsorted(grid, speed, side="left")
        right = np.searchsorted(grid, speed, side="right")
        spans = np.maximum(right[:, :-1], right[:, 1:]) > np.minimum(left[:, :-1], left[:, 1:])
        may_span = search.may_span(speed)
        assert spans.sum() > 100 and np.all(may_span[spans])
        # A smooth lobe sampled finely: only the segments around the grid points remain.
        smooth = np.linspace(2 * grid[0] - grid[1], 2 * grid[-1] - grid[-2], 4000)[None, :]
        assert np.count_nonzero(search.may_span(smooth)) <= 2 * grid.size
    assert envelope_module._GridSearch(np.geomspace(1.0, 100.0, 50)).may_span(speed) is None
