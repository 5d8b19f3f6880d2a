"""Lobes of a measured (tabulated) FRF with noise, on uniform, log and merged grids (issue 11, item 1).

Ground truth: a two-mode receptance whose limit-width minimum is found by a bounded minimisation of
the exact function.  The measured FRF is the truth sampled on a grid, times (1 + 1 % complex noise).
"""

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.optimize import minimize_scalar

from chatterlab.dynamics import FRF
from chatterlab.process import OrthogonalCut, lobes

C0 = 1.0e9
MODES_HZ, ZETA, K = np.array([500.0, 820.0]), np.array([0.03, 0.04]), np.array([2.0e7, 6.0e7])
NOISE = 0.01  # relative complex noise, per sample


def receptance(f):
    r = np.asarray(f, dtype=float)[..., None] / MODES_HZ
    return np.sum(1.0 / (K * (1 - r**2 + 2j * ZETA * r)), axis=-1)


def _truth():
    res = minimize_scalar(
        lambda f: receptance(f).real, bounds=(500.0, 560.0), method="bounded", options={"xatol": 1e-9}
    )
    return float(res.x), -1.0 / (2 * C0 * float(receptance(res.x).real))


F_TRUE, B_TRUE = _truth()


def grid(kind):
    log = np.geomspace(10.0, 2000.0, 800)
    if kind == "uniform":
        return np.arange(1.0, 1500.0, 0.5)
    if kind == "log":
        return log
    fine_band = np.arange(F_TRUE - 10.0, F_TRUE + 10.0, 0.005)  # a zoom measurement around the minimum
    return np.unique(np.concatenate([log, fine_band]))


def noisy(f, seed):
    rng = np.random.default_rng(seed)
    noise = NOISE * (rng.normal(size=f.size) + 1j * rng.normal(size=f.size)) / np.sqrt(2)
    return receptance(f) * (1 + noise)


def diagram(f, g):
    return lobes(
        FRF(f, g[None, None, :]), OrthogonalCut.single(C0), speed_rpm=(3000.0, 12000.0), n_speeds=400, point=None
    )


@pytest.mark.parametrize("kind", ["uniform", "log", "merged"])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_noisy_frf_minimum_is_supported_by_the_samples(kind, seed):
    f = grid(kind)
    g = noisy(f, seed)
    d = diagram(f, g)
    re = g.real
    b_samples = np.where(re < 0, -1 / (2 * C0 * np.where(re < 0, re, -1.0)), np.inf)
    lowest_sample = float(np.min(b_samples))
    # Never below what the data show: not the minimum, not the envelope, not a point of a drawn lobe.
    assert d.b_lim_min_m >= lowest_sample * (1 - 1e-12)
    assert np.min(d.b_lim_envelope_m) >= lowest_sample * (1 - 1e-12)
    assert min(float(np.min(lobe.b_lim_m)) for lobe in d.lobes) >= lowest_sample * (1 - 1e-12)
    # No spikes: at 1 % noise no three-point refinement is confirmed by its neighbours, so every
    # point of every lobe is a measured sample (the former code added one per noisy local minimum).
    for lobe in d.lobes:
        assert np.isin(lobe.chatter_freq_hz, f).all()
    # Within the noise of the truth: b has about 1 % noise near the minimum (phase −135°), and the
    # lowest of n samples in the dip lies about √(2 ln n) standard deviations low.
    n_dip = int(np.count_nonzero(-1 / (2 * C0 * np.minimum(receptance(f).real, -1e-300)) <= 1.02 * B_TRUE))
    rtol = NOISE * (np.sqrt(2 * np.log(max(n_dip, 2))) + 2.0)
    assert_allclose(d.b_lim_min_m, B_TRUE, rtol=rtol)
    assert_allclose(d.chatter_freq_hz_at_min, F_TRUE, rtol=0.01)


@pytest.mark.parametrize("kind", ["uniform", "log", "merged"])
def test_noise_free_frf_is_still_refined_exactly(kind):
    f = grid(kind)
    d = diagram(f, receptance(f))
    # 1e-5: the three-point quadratic of 1/G_y is exact for one mode; the second mode leaves 5e-6
    # on the log grid's 3.4 Hz steps.
    assert_allclose(d.b_lim_min_m, B_TRUE, rtol=1e-5)
    assert_allclose(d.chatter_freq_hz_at_min, F_TRUE, rtol=1e-4)


def test_log_grid_sample_alone_would_miss_the_minimum():
    # The refinement still matters where the data are clean: the log grid's best sample is well
    # above the truth, the refined minimum is not (so the test above can fail).
    f = grid("log")
    re = receptance(f).real
    assert np.min(-1 / (2 * C0 * re[re < 0])) > B_TRUE * (1 + 1e-3)
