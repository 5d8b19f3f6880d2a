"""The limiting mode: modal contributions to Re G_y (exact, summing to it), the chatter frequency, the shapes."""

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy import linalg

from chatterlab.dynamics import Structure, frf
from chatterlab.errors import ModelError
from chatterlab.process import OrthogonalCut, b_lim_min, lobe_speed_rpm, lobes
from chatterlab.why import limiting_mode, why

FREQ_HZ, ZETA, STIFF = np.array([500.0, 800.0]), np.array([0.03, 0.02]), np.array([2e7, 1e7])


@pytest.fixture(scope="module")
def two_mode():
    return Structure.from_modal(FREQ_HZ, ZETA, k=STIFF)


def _re_gy_direct(structure: Structure, cut: OrthogonalCut, freq_hz: float, point="tool") -> complex:
    """G_y = factor nᵀ P (K − ω²M + jωD)⁻¹ Pᵀ f: the reference, without eigenvectors."""
    w = 2 * np.pi * freq_hz
    P = structure.selection(cut.channels(point))
    Z = structure.K - w**2 * structure.M + 1j * w * structure.D
    return complex(cut.factor * cut.normal @ P @ np.linalg.solve(Z, P.T @ cut.force))


def test_each_mode_contributes_its_own_sdof_receptance(two_mode):
    # from_modal: G_y = Σ_r 1/(k_r (1 − r² + 2jζ_r r)), r = f/f_r — each mode's term in closed form.
    lm = limiting_mode(two_mode, OrthogonalCut.single(2e9))
    r = lm.chatter_freq_hz / FREQ_HZ
    expected = 1.0 / (STIFF * (1 - r**2 + 2j * ZETA * r))
    assert_allclose(lm.contributions, expected, rtol=1e-10)
    assert_allclose(lm.freq_hz, FREQ_HZ, rtol=1e-12)
    assert_allclose(lm.zeta, ZETA, rtol=1e-10)


def test_sdof_chatter_frequency_and_limit_are_the_closed_form():
    # Re G = (1 − r²)/(k((1 − r²)² + (2ζr)²)) is lowest at r² = 1 + 2ζ: b_lim,min = 2kζ(1 + ζ)/C0.
    f_n, zeta, k, c0 = 500.0, 0.03, 2e7, 2e9
    lm = limiting_mode(Structure.from_modal([f_n], [zeta], k=[k]), OrthogonalCut.single(c0))
    assert_allclose(lm.chatter_freq_hz, f_n * np.sqrt(1 + 2 * zeta), rtol=1e-7)
    assert_allclose(lm.b_lim_m, 2 * k * zeta * (1 + zeta) / c0, rtol=1e-12)
    assert lm.at == "minimum" and lm.speed_rpm is None and lm.index == 0
    assert_allclose(lm.shares, [1.0], rtol=1e-12)


def test_contributions_sum_to_re_gy_of_the_two_mass_assembly(two_mass):
    lm = limiting_mode(two_mass.structure, two_mass.cut)
    reference = _re_gy_direct(two_mass.structure, two_mass.cut, lm.chatter_freq_hz)
    assert_allclose(lm.contributions.real.sum() + lm.feedthrough, reference.real, rtol=1e-10)
    assert_allclose(lm.gy, reference, rtol=1e-10)
    assert_allclose(lm.shares.sum(), 1.0, rtol=1e-10)


def test_contributions_sum_to_re_gy_of_the_cross_slide_with_drives(cross_slide_machine):
    system = cross_slide_machine.system()
    cut = cross_slide_machine.cut
    lm = limiting_mode(system, cut, structure=cross_slide_machine.structure)
    reference = frf(system, [lm.chatter_freq_hz], outputs=list(cut.channels("tool")), inputs=list(cut.channels("tool")))
    gy = cut.factor * cut.normal @ reference.values[:, :, 0] @ cut.force
    assert_allclose(lm.contributions.real.sum() + lm.feedthrough, gy.real, rtol=1e-10)
    # The same minimum as process.b_lim_min, and the shapes on the structure's DOFs and points.
    assert_allclose(lm.b_lim_m, b_lim_min(system, cut), rtol=1e-9)
    assert lm.coordinates == cross_slide_machine.structure.dofs
    tool = lm.point_shapes["tool"]
    along_n = cut.normal @ tool  # every shape is scaled to a unit tool motion along n
    seen = np.abs(lm.contributions) > 1e-6 * np.abs(lm.contributions).max()
    assert_allclose(along_n[seen], 1.0, rtol=1e-9)


def test_two_mass_limiting_mode_is_the_undamped_mode_with_its_shape(two_mass, two_mass_parameters):
    # D = βK: the modes are the real modes of (K, M); the low one limits.
    M1, M2, K1, K2, _ = two_mass_parameters
    lm = limiting_mode(two_mass.structure, two_mass.cut)
    w2, phi = linalg.eigh(np.array([[K1 + K2, -K2], [-K2, K2]]), np.diag([M1, M2]))
    k = lm.index
    assert_allclose(lm.freq_hz[k], np.sqrt(w2[0]) / (2 * np.pi), rtol=1e-10)
    shape = lm.shapes[:, k]
    assert_allclose(shape / shape[1], phi[:, 0] / phi[1, 0], rtol=1e-9, atol=1e-12)


def test_at_a_speed_the_frequency_solves_the_speed_equation_on_its_lobe(two_mode):
    cut = OrthogonalCut.single(2e9)
    lm = limiting_mode(two_mode, cut, speed_rpm=6000.0)
    assert lm.at == "speed" and lm.lobe is not None
    assert_allclose(lobe_speed_rpm(lm.chatter_freq_hz, lm.gy, lm.lobe), 6000.0, rtol=1e-10)
    # The envelope of a dense frequency grid around f_c agrees (its interpolation error ~1e-7 here).
    grid = np.linspace(lm.chatter_freq_hz - 2.0, lm.chatter_freq_hz + 2.0, 4001)
    dense = lobes(two_mode, cut, speed_rpm=[5990.0, 6000.0, 6010.0], freq_hz=grid, n_lobes=lm.lobe)
    assert_allclose(dense.envelope_at(6000.0), lm.b_lim_m, rtol=1e-6)
    assert_allclose(lm.contributions.real.sum(), _re_gy_direct(two_mode, cut, lm.chatter_freq_hz).real, rtol=1e-10)


@pytest.mark.parametrize(
    ("speed", "match"),
    [(-100.0, r"speed_rpm: expected a spindle speed > 0 rpm"), (0.01, r"speed_rpm: .* expected a speed of at least")],
)
def test_bad_speeds_are_refused_naming_speed_rpm(two_mode, speed, match):
    with pytest.raises(ModelError, match=match):
        limiting_mode(two_mode, OrthogonalCut.single(2e9), speed_rpm=speed)


def test_why_refuses_a_model_without_a_cut_or_of_an_unknown_kind(two_mode):
    with pytest.raises(ModelError, match=r"cut: the model has no cut"):
        why(two_mode)
    with pytest.raises(ModelError, match=r"model: expected a Machine, Assembly, Structure or StateSpace, got dict"):
        why({}, cut=OrthogonalCut.single(2e9))


@pytest.mark.parametrize("speed", [None, 6000.0])
def test_a_system_unstable_without_cutting_is_refused(speed):
    undamped = Structure.from_modal([500.0], [0.0], k=[2e7])
    with pytest.raises(ModelError, match=r"system: not stable without cutting"):
        limiting_mode(undamped, OrthogonalCut.single(2e9), speed_rpm=speed)
