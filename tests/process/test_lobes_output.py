"""Bounded lobe outputs and the segment envelope on noisy FRFs (issue 11, item 13).

References: the envelope by brute force (every segment of every lobe at every speed), the
decimation's tolerance checked point by point against the full lobes.
"""

import json
from dataclasses import replace

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from chatterlab.dynamics import FRF
from chatterlab.process import LobeDiagram, OrthogonalCut, lobes
from chatterlab.process.diagram import DRAWN_TOLERANCE

C0 = 1.0e9
MODES_HZ, ZETA, K = np.array([500.0, 820.0]), np.array([0.03, 0.04]), np.array([2.0e7, 6.0e7])


def noisy_frf(n_freq, seed=3, noise=0.01):
    f = np.linspace(1.0, 2000.0, n_freq)
    r = f[:, None] / MODES_HZ
    g = np.sum(1.0 / (K * (1 - r**2 + 2j * ZETA * r)), axis=1)
    rng = np.random.default_rng(seed)
    g = g * (1 + noise * (rng.normal(size=n_freq) + 1j * rng.normal(size=n_freq)) / np.sqrt(2))
    return FRF(f, g[None, None, :])


def diagram(frf, speed_rpm=(3000.0, 12000.0), n_speeds=2000, n_lobes=None):
    return lobes(frf, OrthogonalCut.single(C0), speed_rpm=speed_rpm, n_speeds=n_speeds, n_lobes=n_lobes, point=None)


@pytest.fixture(scope="module")
def large():
    """A 100,000-point noisy FRF: 1.3 million lobe points, 80 MB of JSON in full."""
    return diagram(noisy_frf(100_000))


def brute_force_envelope(d: LobeDiagram, speeds: np.ndarray) -> np.ndarray:
    """Lowest b over every segment of every full lobe branch that spans each speed."""
    out = np.full(speeds.size, np.inf)
    for lobe in d.lobes:
        s0, s1 = lobe.speed_rpm[:-1], lobe.speed_rpm[1:]
        b0, b1 = lobe.b_lim_m[:-1], lobe.b_lim_m[1:]
        for k, s in enumerate(speeds):
            on = (np.minimum(s0, s1) <= s) & (s <= np.maximum(s0, s1))
            if on.any():
                span = np.where(s1[on] != s0[on], s1[on] - s0[on], 1.0)
                vals = b0[on] + (s - s0[on]) / span * (b1[on] - b0[on])
                out[k] = min(out[k], float(np.min(vals)))
    return out


def test_noisy_envelope_is_the_minimum_over_all_lobe_segments():
    d = diagram(noisy_frf(3000), n_speeds=150)
    inner = (d.speed_rpm > 3000.0) & (d.speed_rpm < 12000.0)  # branches end at the range's edges
    assert_allclose(d.b_lim_envelope_m[inner], brute_force_envelope(d, d.speed_rpm[inner]), rtol=1e-12)
    # The envelope touches the absolute minimum at the speed it reports.
    assert_allclose(float(d.envelope_at(d.speed_rpm_at_min)), d.b_lim_min_m, rtol=1e-12)


def test_json_of_a_large_noisy_frf_is_bounded_and_agrees_with_the_full_data(large):
    data = large.to_dict()
    text = json.dumps(data, allow_nan=False)
    assert len(text) < 1_000_000
    # The envelope and the minimum are stored in full.
    assert_allclose(np.array(data["b_lim_envelope_m"], dtype=float), large.b_lim_envelope_m, rtol=0)
    assert data["b_lim_min_m"] == large.b_lim_min_m
    assert data["lobes_drawn"] == {"tolerance": DRAWN_TOLERANCE, "b_lim_top_m": large.plot_top_m()}
    drawn = [LobeDiagram.from_dict(data).lobes[k] for k in range(len(large.lobes))]
    assert sum(lobe.speed_rpm.size for lobe in large.lobes) > 1_000_000
    top, x0, width = large.plot_top_m(), large.speed_rpm[0], large.speed_rpm[-1] - large.speed_rpm[0]
    for full, kept in zip(large.lobes, drawn):
        assert kept.N == full.N
        assert float(np.min(kept.b_lim_m)) == float(np.min(full.b_lim_m))  # minima kept exactly
        # Every point of the full lobe is within the tolerance of the drawn polyline's chord that
        # spans it, in plot coordinates (speed / range, min(b, top) / top).
        assert np.all(np.diff(full.chatter_freq_hz) > 0)  # a branch runs up in frequency
        at = np.searchsorted(full.chatter_freq_hz, kept.chatter_freq_hz)  # the kept points' indices
        assert_array_equal(full.chatter_freq_hz[at], kept.chatter_freq_hz)
        assert_array_equal(full.b_lim_m[at], kept.b_lim_m)
        x, y = (full.speed_rpm - x0) / width, np.minimum(full.b_lim_m, top) / top
        chord = np.searchsorted(at, np.arange(full.speed_rpm.size), side="right") - 1
        a, b = at[np.minimum(chord, at.size - 2)], at[np.minimum(chord + 1, at.size - 1)]
        dx, dy = x[b] - x[a], y[b] - y[a]
        dist = np.abs(dx * (y - y[a]) - dy * (x - x[a])) / np.maximum(np.hypot(dx, dy), 1e-300)
        assert np.max(dist) <= DRAWN_TOLERANCE * (1 + 1e-9)


def test_full_dict_round_trips_every_value(tmp_path):
    # Lobes N = 0, 1 start at 60·500/2 = 15,000 rpm: the envelope is inf below (None in JSON).
    d = diagram(noisy_frf(4000), speed_rpm=(3000.0, 40000.0), n_speeds=300, n_lobes=1)
    assert not np.isfinite(d.b_lim_envelope_m).all()
    back = LobeDiagram.from_dict(json.loads(json.dumps(d.to_dict(full=True), allow_nan=False)))
    for name in ("speed_rpm", "b_lim_envelope_m", "chatter_freq_hz_envelope", "lobe_envelope"):
        assert_array_equal(getattr(back, name), getattr(d, name))
    for name in ("b_lim_min_m", "chatter_freq_hz_at_min", "speed_rpm_at_min", "c0"):
        assert getattr(back, name) == getattr(d, name)
    assert len(back.lobes) == len(d.lobes)
    for a, b in zip(back.lobes, d.lobes):
        assert a.N == b.N
        for name in ("speed_rpm", "b_lim_m", "chatter_freq_hz"):
            assert_array_equal(getattr(a, name), getattr(b, name))
    assert d.to_dict(full=True)["lobes_drawn"] is None
    assert back.axial_depth is False
    # a milling diagram (b_lim the axial depth a_lim) says so after the round trip; a file without the key is turning
    milling = LobeDiagram.from_dict(json.loads(json.dumps(replace(d, axial_depth=True).to_dict())))
    assert milling.axial_depth is True
    assert_array_equal(milling.b_lim_envelope_m, d.b_lim_envelope_m)
    assert LobeDiagram.from_dict({k: v for k, v in d.to_dict().items() if k != "axial_depth"}).axial_depth is False
    drawn_points = sum(len(lobe["speed_rpm"]) for lobe in d.to_dict()["lobes"])
    assert drawn_points < sum(lobe.speed_rpm.size for lobe in d.lobes) / 2
