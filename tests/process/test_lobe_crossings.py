"""At a crossing of two lobes the envelope reports the lower lobe, whatever the last bit of b_lim says.

A two-mode tool: where the envelope hands over from one lobe to the next, the crossing speed is
inserted into the grid and the two lobes give the same b_lim there to rounding.  The speed moved by
one ulp either way must report the same lobe and chatter frequency (the exact minimum alone flips
between the two), and the compiled envelope (numba) must pick the same lobes as the numpy one.
"""

import importlib

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from chatterlab.dynamics import Structure
from chatterlab.process import OrthogonalCut, _envelope, lobes

lobes_module = importlib.import_module("chatterlab.process.lobes")
TOOL = Structure.from_modal([300.0, 520.0], [0.03, 0.02], k=[4e7, 6e7])
CUT = OrthogonalCut.single(2e9)
SPEEDS_RPM = (1000.0, 1500.0)
FIELDS = ("b_lim_m", "row", "seg", "piece_first", "piece_last")


@pytest.fixture(scope="module")
def diagram():
    return lobes(TOOL, CUT, speed_rpm=SPEEDS_RPM, n_speeds=100)


def _handover_speeds(diagram) -> np.ndarray:
    """The speeds on either side of each change of the lobe forming the envelope (crossings among them), rpm."""
    change = np.flatnonzero(np.diff(diagram.lobe_envelope) != 0)
    return diagram.speed_rpm[np.union1d(change, change + 1)]


def test_a_speed_at_a_crossing_moved_by_one_ulp_reports_the_same_lobe_and_frequency(diagram):
    speeds = _handover_speeds(diagram)
    assert speeds.size >= 10  # lobes 22…31 of the 520 Hz mode and 12…15 of the 300 Hz one
    for speed in speeds:
        moved = np.array([np.nextafter(speed, 0.0), speed, np.nextafter(speed, np.inf)])
        near = lobes(TOOL, CUT, speed_rpm=moved)
        at = np.searchsorted(near.speed_rpm, moved)
        assert_array_equal(near.speed_rpm[at], moved)
        at_speed = np.searchsorted(diagram.speed_rpm, speed)
        assert_array_equal(near.lobe_envelope[at], diagram.lobe_envelope[at_speed], err_msg=f"{speed!r} rpm")
        assert_allclose(near.chatter_freq_hz_envelope[at], diagram.chatter_freq_hz_envelope[at_speed], rtol=1e-9)
        # the value stays the exact minimum: the diagram's, to the slope times one ulp of speed
        assert_allclose(near.b_lim_envelope_m[at], diagram.b_lim_envelope_m[at_speed], rtol=1e-13)


@pytest.mark.parametrize("compiled", [False, True], ids=["numpy", "numba"])
def test_of_two_lobes_within_the_tie_tolerance_the_lower_is_reported_with_the_exact_minimum(compiled, monkeypatch):
    """Lobes N = 7 and 8 over one b_lim row (1 → 3 mm from 10 to 20 Hz); lobe 7 spans 0…2 rpm, lobe 8
    0…s_end rpm.  At 1 rpm lobe 7 gives 2 mm, lobe 8 1 + 2/s_end mm: 1 ulp below 2 for s_end one ulp
    above 2 (a tie: lobe 7, the exact minimum), clearly below for s_end = 2.1 (lobe 8, at 1 + 1/2.1 · 10 Hz)."""
    if compiled:
        pytest.importorskip("numba")
        importlib.import_module("chatterlab.process._envelope_kernel")
    else:
        monkeypatch.setattr(_envelope, "_numba_available", lambda: False)
    grid = np.array([1.0])
    for s_end, lobe, freq_hz in (
        (np.nextafter(2.0, 3.0), 7, 15.0),
        (np.nextafter(2.0, 0.0), 7, 15.0),
        (2.1, 8, 10 + 10 / 2.1),
    ):
        speeds = np.array([[0.0, 2.0], [0.0, s_end]])
        curves = _envelope.LobeCurves(
            np.array([7, 8]), speeds, np.array([1.0, 3.0]), np.array([10.0, 20.0]), np.ones(1, bool)
        )
        result = _envelope.envelope(curves, grid)
        assert_array_equal(result.lobe(curves), [lobe], err_msg=f"s_end {s_end!r}")
        assert_allclose(result.chatter_freq_hz(curves, grid), [freq_hz], rtol=1e-15)
        assert_array_equal(result.b_lim_m, [min(2.0, 1.0 + 2.0 / s_end)])  # the exact minimum


def test_the_compiled_envelope_picks_the_numpy_envelopes_lobes(diagram, monkeypatch):
    pytest.importorskip("numba")
    from chatterlab.process import _envelope_kernel  # noqa: F401 - numba loaded: envelope() compiles

    points = lobes_module._lobe_points(TOOL, CUT, SPEEDS_RPM, 100, None, "tool", None, None)
    speeds = _handover_speeds(diagram)
    grid = np.unique(np.concatenate([diagram.speed_rpm, np.nextafter(speeds, 0.0), np.nextafter(speeds, np.inf)]))
    compiled = _envelope.envelope(points.curves, grid)
    monkeypatch.setattr(_envelope, "_numba_available", lambda: False)
    reference = _envelope.envelope(points.curves, grid)
    for name in FIELDS:
        assert_array_equal(getattr(compiled, name), getattr(reference, name), err_msg=name)
    assert_array_equal(compiled.lobe(points.curves)[np.isin(grid, diagram.speed_rpm)], diagram.lobe_envelope)
