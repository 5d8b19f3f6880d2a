"""The milling cutter and cut: engagement, directional matrices, their exact integrals and Fourier series."""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.integrate import quad_vec

from chatterlab.errors import ModelError
from chatterlab.process.milling import MillingCut, MillingTool

KT, KR = 6e8, 2e8  # N/m²


def cut(ae_over_d=0.5, mode="down", teeth=4, **tool):
    t = MillingTool(teeth, 0.02, **tool)
    return MillingCut(t, KT, KR, ae_over_d * 0.02, mode)


def altintas_alpha(start, exit_, ratio):
    """[α] of Altintas & Budak (1995), eq. 9, with the radial ratio K_r/K_t."""

    def at(p):
        return 0.5 * np.array(
            [
                [
                    math.cos(2 * p) - 2 * ratio * p + ratio * math.sin(2 * p),
                    -math.sin(2 * p) - 2 * p + ratio * math.cos(2 * p),
                ],
                [
                    -math.sin(2 * p) + 2 * p + ratio * math.cos(2 * p),
                    -math.cos(2 * p) - 2 * ratio * p - ratio * math.sin(2 * p),
                ],
            ]
        )

    return at(exit_) - at(start)


@pytest.mark.parametrize("ae_over_d, mode", [(1.0, "slot"), (0.5, "down"), (0.3, "up"), (0.05, "down")])
def test_mean_directional_matrix_is_altintas_zoa_matrix(ae_over_d, mode):
    c = cut(ae_over_d, mode)
    start, exit_ = c.engagement
    expected = 0.5 * KT * c.tool.teeth / (2 * math.pi) * altintas_alpha(start, exit_, KR / KT)
    assert_allclose(c.mean_directional_matrix(), expected, rtol=1e-12, atol=1e-12 * KT)


def test_engagement_angles():
    assert_allclose(cut(0.5, "down").engagement, (math.pi / 2, math.pi), rtol=1e-14)
    assert_allclose(cut(0.5, "up").engagement, (0.0, math.pi / 2), rtol=1e-14)
    assert_allclose(cut(0.25, "down").engagement, (math.acos(-0.5), math.pi), rtol=1e-14)
    assert_allclose(cut(1.0, "slot").engagement, (0.0, math.pi), rtol=1e-14)


def test_directional_matrix_is_the_tooth_force_per_chip():
    # F = K_t h (against the cutting speed) + K_r h (inward), per unit depth, for a chip h = u_r·Δ.
    c = cut()
    phi, delta = 2.0, np.array([1e-5, -3e-6])
    h = math.sin(phi) * delta[0] + math.cos(phi) * delta[1]
    force = KT * h * np.array([-math.cos(phi), math.sin(phi)]) + KR * h * np.array([-math.sin(phi), -math.cos(phi)])
    assert_allclose(c.directional_matrix(phi) @ delta, force, rtol=1e-13)


def test_revolution_average_of_tooth_matrices_is_the_zoa_matrix():
    c = cut(0.3, "up", teeth=3, pitch_deg=[100, 120, 140])
    angles = np.linspace(0, 2 * math.pi, 400_001)
    sampled = c.tooth_matrices(angles).sum(axis=-3)
    assert_allclose(np.trapezoid(sampled, angles, axis=0) / (2 * math.pi), c.mean_directional_matrix(), atol=2e-5 * KT)


def test_integrated_matrix_over_several_revolutions():
    c = cut(0.4, "down")
    start, exit_ = c.engagement
    one = c.integrated_matrix(start, exit_)
    assert_allclose(c.integrated_matrix(-3.0, -3.0 + 4 * math.pi), 2 * one, rtol=1e-12)
    assert_allclose(c.integrated_matrix(0.0, start), 0.0, atol=1e-6)


def test_fourier_coefficients_against_quadrature():
    c = cut(0.2, "down", teeth=2)
    start, exit_ = c.engagement
    coefficients = c.fourier_coefficients(3)
    for k in range(-3, 4):
        integral, _ = quad_vec(
            lambda p, k=k: c.directional_matrix(p) * np.exp(-1j * k * 2 * p), start, exit_, epsabs=1e-3
        )
        assert_allclose(coefficients[k + 3], 2 / (2 * math.pi) * integral, rtol=1e-9, atol=1e-6 * KT)
    assert_allclose(coefficients[3], c.mean_directional_matrix(), rtol=1e-12)
    assert_allclose(coefficients[::-1], coefficients.conj(), rtol=1e-12, atol=1e-6)  # a real signal


def test_fourier_series_rebuilds_the_periodic_matrix():
    c = cut(0.5, "down", teeth=3)
    r = 400
    coefficients = c.fourier_coefficients(r)
    phi = 0.37  # spindle angle where one tooth is in the cut and none at an edge
    k = np.arange(-r, r + 1)
    series = np.einsum("k,kij->ij", np.exp(1j * k * 3 * phi), coefficients).real
    assert_allclose(series, c.tooth_matrices(phi).sum(axis=0), atol=2e-3 * KT)


def test_tooth_fourier_coefficients_of_variable_pitch():
    c = cut(0.5, "down", teeth=3, pitch_deg=[110, 120, 130])
    r = 300
    coefficients = c.tooth_fourier_coefficients(r)
    phi = 0.6  # tooth 2 in the cut, 36° from its exit; teeth 0 and 1 out, away from the edges
    k = np.arange(-r, r + 1)
    series = np.einsum("k,jkab->jab", np.exp(1j * k * phi), coefficients).real
    assert_allclose(series, c.tooth_matrices(phi), atol=3e-3 * KT)
    with pytest.raises(ModelError, match="variable pitch"):
        c.fourier_coefficients(2)


def test_helix_is_the_average_over_the_depth():
    tool = MillingTool(4, 0.02, helix_deg=30)
    c = MillingCut(tool, KT, KR, 0.008, "down")
    depth = 0.01
    z = (np.arange(2000) + 0.5) / 2000 * depth  # midpoint rule over the depth
    lags = 2 * z * math.tan(math.radians(30)) / 0.02
    phi = 2.4
    slices = MillingCut(MillingTool(4, 0.02), KT, KR, 0.008, "down").tooth_matrices(phi - lags)
    assert_allclose(c.tooth_matrices(phi, axial_depth=depth), slices.mean(axis=0), atol=2e-3 * KT)
    # ... and its Fourier coefficients carry the helix factor
    h = c.fourier_coefficients(2, axial_depth=depth)
    assert_allclose(h[2], c.mean_directional_matrix(), rtol=1e-12)
    with pytest.raises(ModelError, match="axial_depth"):
        c.tooth_matrices(phi)


def test_tool_angles_and_delays():
    tool = MillingTool(3, 0.02, pitch_deg=[100, 120, 140])
    assert_allclose(np.degrees(tool.tooth_angles), [0, -120, -260], atol=1e-12)
    assert_allclose(tool.tooth_delays(6000.0), np.array([100, 120, 140]) / 360 / 100, rtol=1e-13)
    assert not tool.uniform_pitch and MillingTool(3, 0.02).uniform_pitch


@pytest.mark.parametrize(
    "make, match",
    [
        (lambda: MillingTool(0, 0.02), "teeth"),
        (lambda: MillingTool(2, -1.0), "diameter"),
        (lambda: MillingTool(2, 0.02, pitch_deg=[100, 200]), "sum to 360"),
        (lambda: MillingTool(2, 0.02, pitch_deg=[360, 0]), "> 0"),
        (lambda: MillingTool(2, 0.02, helix_deg=90), "helix_deg"),
        (lambda: MillingCut(MillingTool(2, 0.02), KT, KR, 0.03), "larger than the tool diameter"),
        (lambda: MillingCut(MillingTool(2, 0.02), KT, KR, 0.01, "slot"), "slotting needs"),
        (lambda: MillingCut(MillingTool(2, 0.02), KT, KR, 0.01, "climb"), "mode"),
        (lambda: MillingCut(MillingTool(2, 0.02), -KT, KR, 0.01), "kt"),
    ],
)
def test_bad_input(make, match):
    with pytest.raises(ModelError, match=match):
        make()


@pytest.mark.parametrize("pitch_deg", [None, [70.0, 110.0, 80.0, 100.0]])
def test_mean_static_chip_per_tooth_is_its_share_of_the_feed(pitch_deg):
    # tooth j removes the table advance over its pitch: h_j = f_z N (pitch_j / 2π) sin φ, whose mean over
    # the engagement is f_z N (pitch_j / 2π) (cos φ_start − cos φ_exit) / (φ_exit − φ_start)
    feed = 1e-4
    milling = MillingCut(MillingTool(4, 0.02, pitch_deg=pitch_deg), KT, KR, 0.3 * 0.02, "down", feed_per_tooth=feed)
    start, exit_ = milling.engagement
    mean, _ = quad_vec(lambda phi: milling.static_chip(phi), start, exit_, epsrel=1e-13)
    pitch = np.full(4, 90.0) if pitch_deg is None else np.array(pitch_deg)
    closed = feed * 4 * pitch / 360.0 * (math.cos(start) - math.cos(exit_))
    assert_allclose(mean / (exit_ - start), closed / (exit_ - start), rtol=1e-12)
    assert_allclose(milling.feed_advance, feed * 4 * pitch / 360.0, rtol=1e-12)
    assert_allclose(np.mean(milling.feed_advance), feed, rtol=1e-12)  # N f_z per revolution in all
    phi = np.linspace(start, exit_, 7)
    expected = feed * 4 * pitch[:, None] / 360.0 * np.sin(phi)
    assert_allclose(milling.static_chip(np.tile(phi, (4, 1))), expected, rtol=1e-12)  # each tooth at its angle
