"""The multi-frequency method: ZOA with no harmonics, ZOA where the harmonics vanish, and the harmonic-balance
equation ``det[I − a (1 − e^{−iωτ}) C Ĝ] = 0`` at its lobe points, with C by quadrature."""

import math
import warnings

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.integrate import quad_vec

from chatterlab.dynamics import Structure, frf
from chatterlab.errors import ModelError
from chatterlab.process.milling import MillingCut, MillingTool, multi_frequency_lobes, zoa_lobes

KT, KR = 6e8, 2e8  # N/m²
SPEEDS = (5000.0, 30000.0)
CHANNELS = ["tool.x", "tool.y"]
FREQ_HZ = np.linspace(300.0, 900.0, 241)  # chatter frequencies of the system, Hz


@pytest.fixture(scope="module")
def system():
    return Structure.from_modal(
        [500.0, 650.0], [0.02, 0.03], k=[1e7, 1.5e7], mode_directions=[[1.0, 0.0], [0.0, 1.0]], directions=("x", "y")
    )


def milling(teeth, immersion, mode="down"):
    return MillingCut(MillingTool(teeth, 0.02), KT, KR, immersion * 0.02, mode)


def assert_same_diagram(a, b, rtol):
    assert_allclose(a.speed_rpm, b.speed_rpm, rtol=rtol)
    assert_allclose(a.b_lim_envelope_m, b.b_lim_envelope_m, rtol=rtol)
    assert_allclose(a.b_lim_min_m, b.b_lim_min_m, rtol=rtol)
    assert [lobe.N for lobe in a.lobes] == [lobe.N for lobe in b.lobes]


def test_no_harmonics_is_zoa_on_a_system_and_on_a_measured_frf(system):
    cut = milling(3, 0.5)
    zoa = zoa_lobes(system, cut, speed_rpm=SPEEDS, n_speeds=200, freq_hz=FREQ_HZ)
    mf = multi_frequency_lobes(system, cut, speed_rpm=SPEEDS, n_speeds=200, harmonics=0, freq_hz=FREQ_HZ)
    assert_same_diagram(mf, zoa, rtol=1e-9)
    # A measured FRF: the same lobe points at every sample (ZOA adds its refined minima between them).
    measured = frf(system, np.linspace(1.0, 1500.0, 3000), outputs=CHANNELS, inputs=CHANNELS)
    zoa = zoa_lobes(measured, cut, speed_rpm=SPEEDS, n_speeds=200)
    mf = multi_frequency_lobes(measured, cut, speed_rpm=SPEEDS, n_speeds=200, harmonics=0)
    points = 0
    for a, b in zip(mf.lobes, zoa.lobes, strict=True):
        assert a.N == b.N
        common, ia, ib = np.intersect1d(a.chatter_freq_hz, b.chatter_freq_hz, return_indices=True)
        assert_allclose(a.b_lim_m[ia], b.b_lim_m[ib], rtol=1e-9)
        assert_allclose(a.speed_rpm[ia], b.speed_rpm[ib], rtol=1e-9)
        points += common.size
    assert points > 1000
    assert_allclose(mf.b_lim_min_m, zoa.b_lim_min_m, rtol=2e-3)


def test_slotting_with_four_teeth_has_no_harmonics_so_it_is_zoa(system):
    # Σ_j H(φ_j) over four teeth 90° apart in a slot is constant: the cos 2φ, sin 2φ parts cancel.
    cut = milling(4, 1.0, "slot")
    c = cut.fourier_coefficients(4)
    assert_allclose(np.delete(c, 4, axis=0), 0.0, atol=1e-9 * np.abs(c[4]).max())
    zoa = zoa_lobes(system, cut, speed_rpm=SPEEDS, n_speeds=200, freq_hz=FREQ_HZ)
    mf = multi_frequency_lobes(system, cut, speed_rpm=SPEEDS, n_speeds=200, harmonics=2, freq_hz=FREQ_HZ)
    assert_same_diagram(mf, zoa, rtol=1e-8)


def quadrature_coefficients(cut, harmonics):
    """c_m = (N/2π) ∫ H(φ) e^{−i m N φ} dφ over the engagement, m = −2h … 2h, by adaptive quadrature."""
    start, exit_ = cut.engagement
    m = np.arange(-2 * harmonics, 2 * harmonics + 1)
    n = cut.tool.teeth

    def integrand(phi):
        return cut.directional_matrix(phi)[None] * np.exp(-1j * m * n * phi)[:, None, None]

    return n / (2 * math.pi) * quad_vec(integrand, start, exit_, epsabs=1e-3)[0]


def harmonic_balance_residual(system, cut, harmonics, speed_rpm, depth_m, freq_hz):
    """Smallest singular value of I − a (1 − e^{−iωτ}) C Ĝ (zero on the stability limit)."""
    c = quadrature_coefficients(cut, harmonics)
    f_tooth = cut.tool.teeth * speed_rpm / 60.0
    r = np.arange(-harmonics, harmonics + 1)
    f = freq_hz + r * f_tooth
    g = frf(system, np.abs(f[np.argsort(np.abs(f))]), outputs=CHANNELS, inputs=CHANNELS).values
    g = np.moveaxis(g, -1, 0)[np.argsort(np.argsort(np.abs(f)))]
    g = np.where((f < 0)[:, None, None], g.conj(), g)
    size = 2 * r.size
    big = np.zeros((size, size), dtype=complex)
    for p in range(r.size):
        for q in range(r.size):
            big[2 * p : 2 * p + 2, 2 * q : 2 * q + 2] = c[p - q + 2 * harmonics] @ g[q]
    regeneration = 1 - np.exp(-2j * math.pi * freq_hz / f_tooth)
    return np.linalg.svd(np.eye(size) - depth_m * regeneration * big, compute_uv=False)[-1]


def test_low_immersion_departs_from_zoa_and_solves_the_harmonic_balance(system):
    # a/D = 0.05 with two teeth: the force is a train of short pulses, and the harmonics lower
    # the limit far below ZOA's (here to 53 %).  Each lobe point solves the harmonic balance.
    cut = milling(2, 0.05)
    zoa = zoa_lobes(system, cut, speed_rpm=SPEEDS, n_speeds=200, freq_hz=FREQ_HZ)
    mf = multi_frequency_lobes(system, cut, speed_rpm=SPEEDS, n_speeds=200, harmonics=2, freq_hz=FREQ_HZ)
    assert mf.b_lim_min_m < 0.7 * zoa.b_lim_min_m
    lobe = max(mf.lobes, key=lambda lobe: lobe.speed_rpm.size)
    for i in np.linspace(0, lobe.speed_rpm.size - 1, 4).astype(int):
        args = (lobe.speed_rpm[i], lobe.b_lim_m[i], lobe.chatter_freq_hz[i])
        assert harmonic_balance_residual(system, cut, 2, *args) < 1e-6
        # … which the ZOA depth at that chatter frequency does not.
        assert harmonic_balance_residual(system, cut, 2, args[0], 1.05 * args[1], args[2]) > 1e-3


def test_high_immersion_stays_close_to_zoa(system):
    # a/D = 0.75, four teeth: the harmonics are small next to the mean; the limit moves by 6 %.
    cut = milling(4, 0.75)
    zoa = zoa_lobes(system, cut, speed_rpm=SPEEDS, n_speeds=200, freq_hz=FREQ_HZ)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # a few lobe-wall points may not settle
        mf = multi_frequency_lobes(system, cut, speed_rpm=SPEEDS, n_speeds=200, harmonics=1, freq_hz=FREQ_HZ)
    assert_allclose(mf.b_lim_min_m, zoa.b_lim_min_m, rtol=0.10)


def test_harmonics_outside_a_measured_band_are_left_out_and_said(system):
    measured = frf(system, np.linspace(400.0, 800.0, 801), outputs=CHANNELS, inputs=CHANNELS)
    with pytest.warns(UserWarning, match=r"outside the measured band 400–800 Hz"):
        multi_frequency_lobes(measured, milling(2, 0.05), speed_rpm=SPEEDS, n_speeds=50, harmonics=1)
    with pytest.raises(ModelError, match="harmonics: expected a whole number >= 0"):
        multi_frequency_lobes(system, milling(2, 0.05), speed_rpm=SPEEDS, n_speeds=50, harmonics=-1)
