"""ZOA milling lobes against closed forms derived in chatterlab's sign convention (docs/milling.md).

F = a·A0·(q(t) − q(t − τ)), q = G F: ``a_lim = 1/(2 Re μ)`` with μ an eigenvalue of A0·G,
``ε = π + 2 arg μ`` and ``speed = 60 f / (N (k + ε/2π))``.
"""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from chatterlab.dynamics import FRF, Structure, frf
from chatterlab.errors import ModelError
from chatterlab.process.milling import MillingCut, MillingTool, zoa_eigenvalues, zoa_lobes

KT, KR = 6e8, 2e8  # N/m²
FN, ZETA, K = 500.0, 0.02, 1e7  # Hz, -, N/m


def y_only():
    """A tool flexible along the normal y only (one mode)."""
    return Structure.from_modal([FN], [ZETA], k=[K], mode_directions=[[0.0, 1.0]], directions=("x", "y"))


def symmetric():
    """The same mode along x and along y, uncoupled: G = g·I."""
    return Structure.from_modal(
        [FN, FN], [ZETA, ZETA], k=[K, K], mode_directions=[[1.0, 0.0], [0.0, 1.0]], directions=("x", "y")
    )


def a0_yy(teeth, start, exit_):
    """(N/2π) ∫ (−K_r cos²φ + K_t sin φ cos φ) dφ: the yy entry of A0, integrated by hand."""

    def antiderivative(p):
        return -KR * (p / 2 + math.sin(2 * p) / 4) + KT * math.sin(p) ** 2 / 2

    return teeth / (2 * math.pi) * (antiderivative(exit_) - antiderivative(start))


def sdof(f):
    r = np.asarray(f) / FN
    return 1.0 / (K * (1 - r**2 + 2j * ZETA * r))


def test_one_direction_limit_is_the_closed_form_of_the_mean_yy_coefficient():
    # Down milling at half immersion: φ from π/2 to π, A0_yy = (N/2π)(−K_r π/4 − K_t/2) < 0, and
    # a_lim = 1/(2 A0_yy Re G_yy) is lowest where Re G_yy = −1/(4kζ(1 + ζ)), at f_n √(1 + 2ζ).
    cut = MillingCut(MillingTool(3, 0.02), KT, KR, 0.01, "down")
    a0 = a0_yy(3, math.pi / 2, math.pi)
    assert_allclose(a0, 3 / (2 * math.pi) * (-KR * math.pi / 4 - KT / 2), rtol=1e-12)
    assert_allclose(cut.mean_directional_matrix()[1, 1], a0, rtol=1e-12)
    d = zoa_lobes(y_only(), cut, speed_rpm=(3000.0, 30000.0), n_speeds=300)
    assert_allclose(d.b_lim_min_m, -2 * K * ZETA * (1 + ZETA) / a0, rtol=1e-7)
    assert_allclose(d.chatter_freq_hz_at_min, FN * math.sqrt(1 + 2 * ZETA), rtol=1e-4)
    # Every lobe point: the depth and the speed of the closed form at its chatter frequency.
    for lobe in d.lobes:
        mu = a0 * sdof(lobe.chatter_freq_hz)
        assert_allclose(lobe.b_lim_m, 1 / (2 * mu.real), rtol=1e-9)
        eps = np.mod(np.pi + 2 * np.angle(mu), 2 * np.pi)
        assert_allclose(lobe.speed_rpm, 60 * lobe.chatter_freq_hz / (3 * (lobe.N + eps / (2 * np.pi))), rtol=1e-9)
    assert {lobe.N for lobe in d.lobes} >= {0, 1, 2}


def test_slotting_with_a_symmetric_tool_is_the_closed_form_of_both_eigenvalues():
    # Slotting: A0 = (N/4)[[−K_r, −K_t], [K_t, −K_r]], eigenvalues (N/4)(−K_r ± i K_t); with G = g·I
    # μ = (N/4)(−K_r ± i K_t)·g, so a_lim = 2/(N(−K_r Re g ∓ K_t Im g)) where that is positive.
    teeth = 4
    cut = MillingCut(MillingTool(teeth, 0.02), KT, KR, 0.02, "slot")
    assert_allclose(cut.mean_directional_matrix(), teeth / 4 * np.array([[-KR, -KT], [KT, -KR]]), rtol=1e-12)
    f = np.linspace(300.0, 800.0, 2_000_001)
    g = sdof(f)
    denominators = np.concatenate([-KR * g.real - KT * g.imag, -KR * g.real + KT * g.imag])
    expected = np.min(2 / (teeth * denominators[denominators > 0]))
    d = zoa_lobes(symmetric(), cut, speed_rpm=(5000.0, 30000.0), n_speeds=300)
    assert_allclose(d.b_lim_min_m, expected, rtol=1e-8)
    mu = zoa_eigenvalues(np.eye(2) * g[::1000, None, None], cut)
    both = np.sort_complex(
        np.stack([teeth / 4 * (-KR + 1j * KT) * g[::1000], teeth / 4 * (-KR - 1j * KT) * g[::1000]], 1)
    )
    assert_allclose(np.sort_complex(mu), both, rtol=1e-12)


def test_a_measured_frf_gives_the_lobes_of_its_model():
    s = Structure.from_modal(
        [500.0, 650.0], [0.02, 0.03], k=[1e7, 1.5e7], mode_directions=[[1.0, 0.3], [0.0, 1.0]], directions=("x", "y")
    )
    cut = MillingCut(MillingTool(3, 0.02), KT, KR, 0.008, "up")
    measured = frf(s, np.linspace(1.0, 2000.0, 10_000), outputs=["tool.x", "tool.y"], inputs=["tool.x", "tool.y"])
    exact = zoa_lobes(s, cut, speed_rpm=(4000.0, 25000.0), n_speeds=400)
    from_file = zoa_lobes(measured, cut, speed_rpm=(4000.0, 25000.0), n_speeds=400)
    assert_allclose(from_file.b_lim_min_m, exact.b_lim_min_m, rtol=1e-5)
    assert_allclose(
        from_file.envelope_at(np.linspace(4000, 25000, 50)), exact.envelope_at(np.linspace(4000, 25000, 50)), rtol=2e-3
    )


def test_refuses_a_variable_pitch_and_a_turning_cut():
    from chatterlab.process import OrthogonalCut

    cut = MillingCut(MillingTool(4, 0.02, pitch_deg=[80, 100, 80, 100]), KT, KR, 0.01)
    with pytest.raises(ModelError, match="uniform pitch"):
        zoa_lobes(symmetric(), cut, speed_rpm=(5000.0, 10000.0), n_speeds=10)
    with pytest.raises(ModelError, match="cut: expected a MillingCut"):
        zoa_lobes(symmetric(), OrthogonalCut.single(1e9), speed_rpm=(5000.0, 10000.0), n_speeds=10)
    g = FRF(np.array([1.0, 2.0]), np.zeros((2, 2, 2)), outputs=("x", "y"), inputs=("x", "y"))
    with pytest.raises(ModelError, match="no axial depth chatters"):
        zoa_lobes(
            g, cut.__class__(MillingTool(4, 0.02), KT, KR, 0.01), speed_rpm=(5000.0, 10000.0), n_speeds=10, point=None
        )


def test_noise_on_a_measured_frf_never_pulls_the_minimum_below_its_samples():
    # 1 % complex noise on 10,000 samples: the three-point refinement is not confirmed by the next
    # samples out (process/_minima.py), so the minimum is the lowest sample's depth.
    s = symmetric()
    cut = MillingCut(MillingTool(3, 0.02), KT, KR, 0.006, "down")
    clean = frf(s, np.linspace(1.0, 2000.0, 10_000), outputs=["tool.x", "tool.y"], inputs=["tool.x", "tool.y"])
    rng = np.random.default_rng(7)
    noise = 1 + 0.01 * (rng.normal(size=clean.values.shape) + 1j * rng.normal(size=clean.values.shape))
    noisy = FRF(clean.freq_hz, clean.values * noise, "receptance", ("x", "y"), ("x", "y"))
    mu = zoa_eigenvalues(np.moveaxis(noisy.values, -1, 0), cut)
    samples = 1 / (2 * mu.real[mu.real > 0])
    d = zoa_lobes(noisy, cut, speed_rpm=(4000.0, 30000.0), n_speeds=300, point=None)
    assert_allclose(d.b_lim_min_m, samples.min(), rtol=1e-12)
    exact = zoa_lobes(s, cut, speed_rpm=(4000.0, 30000.0), n_speeds=300)
    assert_allclose(d.b_lim_min_m, exact.b_lim_min_m, rtol=0.03)
