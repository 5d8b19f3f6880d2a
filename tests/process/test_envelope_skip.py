"""The envelope skips the lobes that cannot reach it, and is then bit for bit the envelope over all lobes."""

import importlib

import numpy as np
import pytest
from numpy.testing import assert_array_equal

from chatterlab.dynamics import Structure
from chatterlab.process import OrthogonalCut, _envelope, lobes
from chatterlab.process._envelope import LobeCurves

lobes_module = importlib.import_module("chatterlab.process.lobes")
CUT = OrthogonalCut(2.0e9, np.array([1.0, 0.0]), np.array([0.8, 0.6]), ("x", "y"))
FIELDS = ("b_lim_m", "row", "seg", "piece_first", "piece_last")


def _structure() -> Structure:
    # A flexible mode at 300 Hz and a stiff one at 1.5 kHz: down to 300 rpm the second needs ~300 lobes,
    # most of them far above the envelope of the first.
    return Structure.from_modal(
        [300.0, 1500.0], [0.03, 0.02], k=[4e7, 3e8], mode_directions=[[1.0, 0.3], [0.4, 1.0]], directions=("x", "y")
    )


def _no_skip(monkeypatch) -> None:
    monkeypatch.setattr(_envelope, "_row_floors", lambda curves, lo, hi: np.full(curves.numbers.size, -np.inf))


@pytest.fixture(scope="module")
def captured():
    calls = []
    plain = lobes_module.envelope

    def envelope(curves, grid):
        calls.append((curves, grid))
        return plain(curves, grid)

    lobes_module.envelope = envelope
    try:
        diagram = lobes(_structure(), CUT, speed_rpm=(300.0, 3000.0), n_speeds=120)
    finally:
        lobes_module.envelope = plain
    return diagram, calls


def test_skipping_changes_nothing(captured, monkeypatch):
    diagram, calls = captured
    fast = [_envelope.envelope(c, g) for c, g in calls]
    floors = _envelope._row_floors(calls[-1][0], calls[-1][1][0], calls[-1][1][-1])
    _no_skip(monkeypatch)
    plain = [_envelope.envelope(c, g) for c, g in calls]
    for a, b in zip(fast, plain):
        for name in FIELDS:
            assert_array_equal(getattr(a, name), getattr(b, name))
    # Most lobes are skipped: their lowest segment in range lies above the whole envelope.
    assert np.count_nonzero(floors > plain[-1].b_lim_m.max()) > 0.5 * floors.size
    again = lobes(_structure(), CUT, speed_rpm=(300.0, 3000.0), n_speeds=120)
    for name in ("speed_rpm", "b_lim_envelope_m", "chatter_freq_hz_envelope", "lobe_envelope"):
        assert_array_equal(getattr(again, name), getattr(diagram, name))
    assert again.speed_rpm_at_min == diagram.speed_rpm_at_min


def test_row_floors_bound_what_each_lobe_gives(captured):
    curves, grid = captured[1][-1]
    floors = _envelope._row_floors(curves, grid[0], grid[-1])
    for row in range(0, curves.numbers.size, 7):
        alone = LobeCurves(
            curves.numbers[row : row + 1],
            curves.speed_rpm[row : row + 1],
            curves.b_lim_m,
            curves.freq_hz,
            curves.joined,
        )
        own = _envelope.envelope(alone, grid).b_lim_m
        reached = np.isfinite(own)
        assert np.all(own[reached] >= floors[row] * (1 - 1e-12))
        assert reached.any() or np.isinf(floors[row]) or floors[row] > 0


def test_row_floors_of_hand_made_lobes():
    # Two lobes over three points: row 0 in range 100–300 rpm, row 1 entirely above (400–600 rpm).
    b = np.array([3.0, 1.0, 2.0])
    speed = np.array([[100.0, 200.0, 300.0], [400.0, 500.0, 600.0]])
    curves = LobeCurves(np.array([0, 1]), speed, b, np.array([10.0, 11.0, 12.0]), np.array([True, True]))
    assert_array_equal(_envelope._row_floors(curves, 150.0, 350.0), [1.0, np.inf])
    # A segment spanning the whole range with both ends outside counts; an unjoined one does not.
    spanning = LobeCurves(np.array([0]), np.array([[100.0, 900.0, 950.0]]), b, b, np.array([True, False]))
    assert_array_equal(_envelope._row_floors(spanning, 400.0, 500.0), [1.0])
    spanning = LobeCurves(np.array([0]), np.array([[100.0, 900.0, 950.0]]), b, b, np.array([False, True]))
    assert_array_equal(_envelope._row_floors(spanning, 400.0, 500.0), [np.inf])
