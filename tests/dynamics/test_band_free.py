"""The band-limited path of a free structure (``K`` singular): shift-invert just off its zero roots.

Reference: a free-free steel bar (Timoshenko elements, sparse), its six rigid-body motions in closed
form, its elastic modes by the dense generalised eigenproblem and the dense first-order path; a
cantilever beside a free bar that its tip does not see: its static compliance at 0 Hz.
"""

import numpy as np
import pytest
import scipy.sparse as sp
from numpy.testing import assert_allclose
from scipy import linalg

from chatterlab import fe
from chatterlab.dynamics import Point, Structure, band_limited_model, frf, modes
from chatterlab.errors import ModelError
from free_parts import cantilever_beside_a_free_bar

N_ELEMENTS = 50  # 306 DOFs


@pytest.fixture(scope="module")
def bar():
    section = fe.Section.rectangle(0.05, 0.08, nu=0.3)
    return fe.beam_mesh([0, 0, 0], [1.5, 0, 0], N_ELEMENTS, section, fe.Material.steel(), sparse=True)


def free_bar(bar, D) -> Structure:
    tip = np.zeros((2, bar.n_dof))
    tip[0, bar.n_dof - 5], tip[1, bar.n_dof - 4] = 1.0, 1.0  # uy, uz of the last node
    return Structure(bar.M, D, bar.K, points={"tool": Point("tool", ("y", "z"), tip)})


@pytest.fixture(scope="module")
def undamped(bar):
    return free_bar(bar, sp.csr_array(bar.K.shape))


@pytest.fixture(scope="module")
def rayleigh(bar):
    return free_bar(bar, 5.0 * bar.M + 1e-5 * bar.K)


def rigid_motions(bar) -> np.ndarray:
    """The six rigid-body motions of the bar along x, shape (n_dof, 6): translations along x, y, z
    and rotations about x, y, z through the origin (``u = θ × x``; DOFs ux, uy, uz, rx, ry, rz per node)."""
    R = np.zeros((bar.n_dof, 6))
    for k, node in enumerate(bar.node_ids):
        x = bar.nodes[node][0]
        rows = slice(6 * k, 6 * k + 6)
        R[rows, :3] = np.eye(6)[:, :3]
        R[rows, 3] = [0, 0, 0, 1, 0, 0]
        R[rows, 4] = [0, 0, -x, 0, 1, 0]  # e_y × x e_x = −x e_z
        R[rows, 5] = [0, x, 0, 0, 0, 1]  # e_z × x e_x = x e_y
    return R


def test_free_bar_band_modes_are_the_rigid_and_elastic_modes_of_the_dense_eigenproblem(bar, undamped):
    band = modes(undamped, method="band", n_modes=10)
    elastic_hz = np.sqrt(linalg.eigh(bar.K.toarray(), bar.M.toarray(), eigvals_only=True)[6:16]) / (2 * np.pi)
    assert band.n_rigid_body == modes(undamped, method="dense").n_rigid_body == 12  # six double zero roots
    assert_allclose(band.freq_hz, elastic_hz, rtol=1e-9)
    assert_allclose(band.zeta, 0.0, atol=1e-9)
    assert not band.stable


def test_free_bar_rigid_shapes_span_the_six_rigid_body_motions(bar, undamped):
    model = band_limited_model(undamped, freq_max_hz=500.0)
    assert model.n_rigid_body == 12
    R = rigid_motions(bar)
    Q, _ = np.linalg.qr(np.hstack([model.rigid_shapes.real, model.rigid_shapes.imag]))
    Q = Q[:, np.linalg.svd(Q, compute_uv=False) > 0]
    assert np.linalg.matrix_rank(np.hstack([model.rigid_shapes.real, model.rigid_shapes.imag]), tol=1e-6) == 6
    assert_allclose(Q @ (Q.T @ R), R, rtol=0, atol=1e-9 * np.max(np.abs(R)))


def test_free_bar_with_damping_matches_the_dense_first_order_path(rayleigh):
    band = modes(rayleigh, method="band", freq_max_hz=3000.0)
    dense = modes(rayleigh, method="dense")
    # D = 5 M + 1e-5 K: a rigid motion has the roots 0 and −5 1/s; only 0 is below the rounding bound
    assert band.n_rigid_body == dense.n_rigid_body == 6
    in_band = dense.freq_hz <= 3000.0
    assert len(band) == np.count_nonzero(in_band) == 16
    assert_allclose(band.eigenvalues, dense.eigenvalues[in_band], rtol=1e-9)
    slow = dense.overdamped_roots[np.abs(dense.overdamped_roots) <= 2 * np.pi * 3000.0]
    assert_allclose(band.overdamped_roots, slow, rtol=1e-6)  # six roots at −5 1/s, a defective-like cluster
    assert_allclose(band.overdamped_roots, -5.0, rtol=1e-6)


def test_free_bar_band_frf_matches_the_direct_solve_above_0_hz(rayleigh):
    freq = np.linspace(1.0, 1000.0, 200)
    band = frf(rayleigh, freq, method="band")
    direct = frf(rayleigh, freq[[0, 57, 133, 199]], method="direct").values
    peak = np.max(np.abs(direct))
    assert_allclose(band.values[..., [0, 57, 133, 199]], direct, rtol=1e-6, atol=1e-8 * peak)
    assert band.accuracy.estimate <= 1e-6


def test_free_structure_has_no_static_receptance(rayleigh):
    with pytest.raises(
        ModelError,
        match=r"freq_hz: 0 Hz: a free structure has no static receptance \(a rigid-body "
        r"motion of q\d+, .* \(\d+ DOFs\)\); start above 0 Hz",
    ):
        frf(rayleigh, [0.0, 100.0], method="band")


@pytest.fixture(scope="module", params=[False, True], ids=["undamped bar", "damped bar"])
def beside(request):
    return cantilever_beside_a_free_bar(free_damper=request.param)


def test_a_band_frf_from_0_hz_whose_channels_do_not_see_the_free_motion_is_the_held_parts(beside):
    """A cantilever and a free bar coupled to nothing: from the tip, the tip's static compliance at
    0 Hz, nothing from the bar; above 0 Hz the direct solve."""
    structure, compliance = beside
    freq = np.array([0.0, 5.0, 40.0, 200.0])
    band = frf(structure, freq, outputs=["tool.y"], inputs=["tool.y", "bar.y"], method="band")
    assert_allclose(band.values[0, :, 0].real, [compliance, 0.0], rtol=1e-8, atol=1e-10 * compliance)
    assert_allclose(band.values[0, :, 0].imag, 0.0, atol=1e-10 * compliance)
    direct = frf(structure, freq[1:], outputs=["tool.y"], inputs=["tool.y", "bar.y"], method="direct").values
    assert_allclose(band.values[..., 1:], direct, rtol=1e-6, atol=1e-8 * np.max(np.abs(direct)))


def test_a_force_on_the_free_bar_drags_the_tip_through_a_damper_to_its_static_deflection():
    """The bar linked to the tip by a damper only: a steady force on the bar drifts it at the speed where
    the damper passes the whole force to the tip, so the 0 Hz receptance tip/bar is the tip's compliance."""
    structure, compliance = cantilever_beside_a_free_bar(link_n_s_per_m=2e3)
    band = frf(structure, [0.0, 5.0], outputs=["tool.y"], inputs=["bar.y"], method="band")
    assert_allclose(band.values[0, 0, 0], compliance, rtol=1e-7)


def test_a_band_frf_from_0_hz_whose_channels_see_the_free_motion_is_refused(beside):
    structure, _ = beside
    with pytest.raises(ModelError, match=r"freq_hz: 0 Hz: a free structure has no static receptance \(a rigid-body"):
        frf(structure, [0.0, 100.0], outputs=["tool.y", "bar.y"], inputs=["bar.y"], method="band")
