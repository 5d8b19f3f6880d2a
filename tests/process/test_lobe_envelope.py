"""The lean path ``lobe_envelope`` against the full ``lobes``, and the blocked envelope against brute force."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from chatterlab.dynamics import Structure, frf, modes
from chatterlab.errors import ModelError
from chatterlab.process import LobeEnvelope, OrthogonalCut, lobe_envelope, lobes
from chatterlab.process import _envelope as envelope_module

FN, ZETA, K, C0 = 500.0, 0.03, 2.0e7, 1.0e9
SPEEDS = np.linspace(2000.0, 20000.0, 241)


def two_mode():
    """Two modes at the tool point in two directions (4 states), cut at β = 22.5°."""
    structure = Structure.from_modal(
        [118.0, 260.0],
        [0.028, 0.026],
        k=[4.0e7, 6.0e7],
        mode_directions=np.array([[1.0, 0.3], [0.8, -0.6]]),
        directions=("u", "w"),
    )
    return structure, OrthogonalCut.from_beta(2.0e9, 22.5, normal="u", tangent="w", directions=("u", "w"))


def cases():
    sdof = Structure.from_modal([FN], [ZETA], k=[K])
    structure, cut = two_mode()
    measured = frf(structure, np.linspace(20.0, 700.0, 3001))
    return {
        "sdof": (sdof, OrthogonalCut.single(C0), SPEEDS),
        "two modes": (structure, cut, np.linspace(500.0, 5000.0, 60)),
        "measured FRF": (measured, cut, np.linspace(500.0, 5000.0, 60)),
    }


@pytest.mark.parametrize("name", ["sdof", "two modes", "measured FRF"])
def test_lean_path_equals_the_full_diagram(name):
    source, cut, speeds = cases()[name]
    full = lobes(source, cut, speed_rpm=speeds)
    lean = lobe_envelope(source, cut, speed_rpm=speeds)
    assert isinstance(lean, LobeEnvelope)
    assert_allclose(lean.speed_rpm, speeds, rtol=0, atol=0)
    assert_allclose(lean.b_lim_envelope_m, full.envelope_at(speeds), rtol=1e-12, atol=0)
    assert_allclose(lean.b_lim_min_m, full.b_lim_min_m, rtol=1e-12)
    assert_allclose(lean.chatter_freq_hz_at_min, full.chatter_freq_hz_at_min, rtol=1e-12)


def test_lean_sdof_matches_the_closed_form():
    """b_lim,min = 2kζ(1 + ζ)/C0, touched by the envelope only at the lobe minima (not on this grid)."""
    lean = lobe_envelope(Structure.from_modal([FN], [ZETA], k=[K]), OrthogonalCut.single(C0), speed_rpm=SPEEDS)
    b_min = 2 * K * ZETA * (1 + ZETA) / C0
    assert_allclose(lean.b_lim_min_m, b_min, rtol=1e-10)
    assert np.all(lean.b_lim_envelope_m >= b_min * (1 - 1e-12))
    assert_allclose(lean.b_lim_envelope_m.min(), b_min, rtol=2e-3)  # the grid passes close to a lobe minimum


def test_given_modes_replace_the_stability_check():
    structure, cut = two_mode()
    with_modes = lobe_envelope(structure, cut, speed_rpm=SPEEDS, system_modes=modes(structure))
    without = lobe_envelope(structure, cut, speed_rpm=SPEEDS)
    assert_allclose(with_modes.b_lim_envelope_m, without.b_lim_envelope_m, rtol=0, atol=0)
    # An undamped mode is refused through the given modes too.
    undamped = Structure.from_modal([FN], [0.0], k=[K])
    with pytest.raises(ModelError, match="not stable without cutting"):
        lobe_envelope(undamped, OrthogonalCut.single(C0), speed_rpm=SPEEDS, system_modes=modes(undamped))


def brute_force_envelope(curves, grid):
    """min over every joined segment of every lobe of its linear interpolation, at each grid speed."""
    out = np.full(grid.size, np.inf)
    b = curves.b_lim_m
    for speed in curves.speed_rpm:
        for t in np.flatnonzero(curves.joined):
            s0, s1 = speed[t], speed[t + 1]
            lo, hi = min(s0, s1), max(s0, s1)
            at = (grid >= lo) & (grid <= hi)
            frac = np.zeros(at.sum()) if s1 == s0 else (grid[at] - s0) / (s1 - s0)
            out[at] = np.minimum(out[at], b[t] + frac * (b[t + 1] - b[t]))
    return out


@pytest.mark.parametrize("block_points", [1, 37, 1 << 16])
def test_blocked_envelope_equals_brute_force(monkeypatch, block_points):
    """Lobe blocks of any size (1 point: one lobe per block) give the brute-force minimum and its lobe."""
    rng = np.random.default_rng(3)
    n_rows, n_points = 12, 40
    speeds = np.round(rng.uniform(0.0, 100.0, (n_rows, n_points)), 1)  # ties between lobes and segments
    curves = envelope_module.LobeCurves(
        np.arange(n_rows),
        speeds,
        rng.uniform(0.1, 1.0, n_points),
        np.arange(n_points, dtype=float),
        rng.uniform(size=n_points - 1) > 0.15,
    )
    grid = np.linspace(0.0, 100.0, 201)
    monkeypatch.setattr(envelope_module, "_BLOCK_POINTS", block_points)
    result = envelope_module.envelope(curves, grid)
    expected = brute_force_envelope(curves, grid)
    assert_allclose(result.b_lim_m, expected, rtol=1e-14, atol=0)
    # The recorded lobe and segment give the same value (ties: the lower lobe, then the lower segment).
    at = result.row >= 0
    r, t = result.row[at], result.seg[at]
    s0, s1 = speeds[r, t], speeds[r, t + 1]
    frac = np.divide(grid[at] - s0, s1 - s0, out=np.zeros(at.sum()), where=s1 != s0)
    b = curves.b_lim_m
    assert_allclose(b[t] + frac * (b[t + 1] - b[t]), expected[at], rtol=1e-14, atol=0)
    assert np.all(~at == ~np.isfinite(expected))
    monkeypatch.setattr(envelope_module, "_BLOCK_POINTS", 1)  # one lobe per block, as the former loop
    one_by_one = envelope_module.envelope(curves, grid)
    for name in ("row", "seg", "piece_first", "piece_last"):
        np.testing.assert_array_equal(getattr(result, name), getattr(one_by_one, name))


def test_lobe_envelope_to_dict_is_json_ready():
    import json

    structure, cut = two_mode()
    lean = lobe_envelope(structure, cut, speed_rpm=np.linspace(500.0, 5000.0, 60))
    data = json.loads(json.dumps(lean.to_dict()))
    assert_allclose(data["b_lim_envelope_m"], lean.b_lim_envelope_m, rtol=1e-15)
    assert_allclose(data["b_lim_min_m"], lean.b_lim_min_m, rtol=1e-15)
    assert data["c0"] == 2.0e9 and len(data["speed_rpm"]) == 60
