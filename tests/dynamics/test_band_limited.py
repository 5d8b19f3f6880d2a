"""The band-limited modal path of large (sparse) structures against the dense path and direct solves."""

import numpy as np
import pytest
import scipy.sparse as sp
from numpy.testing import assert_allclose
from scipy import linalg
from scipy.sparse.linalg import spsolve

from chatterlab import fe
from chatterlab.dynamics import BAND_LIMITED_MIN_DOF, Point, Structure, band_limited_model, frf, modes
from chatterlab.errors import ModelError
from chatterlab.process import OrthogonalCut, lobes

# A damper of 1e6 N·s/m at a third of the beam: ~350 × the critical damping of the first bending
# mode (c_cr = 2 m ω ≈ 2.8e3 N·s/m for the 47 kg beam at 30 Hz), so strongly non-proportional.
HEAVY_DAMPER = 1e6
BAND_HZ = 2000.0


def clamped_beam(n_elements: int, damper: float = HEAVY_DAMPER) -> Structure:
    """A steel cantilever (1.5 m, 50 × 80 mm) clamped at node 1, sparse, with a tip point ``tool`` (y, z).

    Damping: Rayleigh ``5 M + 1e-5 K`` plus a viscous damper on uy of the node at a third of the length.
    """
    section = fe.Section.rectangle(0.05, 0.08, nu=0.3)
    model = fe.beam_mesh([0, 0, 0], [1.5, 0, 0], n_elements, section, fe.Material.steel(), sparse=True)
    free = np.arange(6, model.n_dof)  # node 1 clamped
    K = model.K[free][:, free]
    M = model.M[free][:, free]
    n = K.shape[0]
    row = 6 * (n_elements // 3) - 5  # uy of node n_elements // 3 + 1, after the clamped node's 6 DOFs
    D = 5.0 * M + 1e-5 * K + sp.csr_array(([damper], ([row], [row])), shape=(n, n))
    tip = np.zeros((2, n))
    tip[0, n - 5], tip[1, n - 4] = 1.0, 1.0  # uy, uz of the last node
    return Structure(M, D, K, points={"tool": Point("tool", ("y", "z"), tip)})


@pytest.fixture(scope="module")
def beam():
    return clamped_beam(60)  # 360 DOFs: small enough for the dense path


@pytest.fixture(scope="module")
def freq():
    return np.linspace(0.0, BAND_HZ, 801)


@pytest.fixture(scope="module")
def band_frf(beam, freq):
    return frf(beam, freq, method="band")


@pytest.fixture(scope="module")
def dense_modes(beam):
    return modes(beam, method="dense")


def test_band_frf_matches_dense_path_with_heavy_nonproportional_damper(beam, freq, band_frf):
    dense = frf(beam.dense(), freq, method="modal")
    peak = np.max(np.abs(dense.values))
    assert dense.accuracy is None and band_frf.accuracy is not None
    assert_allclose(band_frf.values, dense.values, rtol=1e-6, atol=1e-9 * peak)


def test_band_modes_match_dense_roots_including_the_slow_overdamped_root(beam, dense_modes):
    band = modes(beam, method="band", freq_max_hz=BAND_HZ)
    in_band = dense_modes.freq_hz <= BAND_HZ
    assert_allclose(band.freq_max_hz, BAND_HZ, rtol=1e-12)
    assert len(band) == np.count_nonzero(in_band) == 13
    assert_allclose(band.eigenvalues, dense_modes.eigenvalues[in_band], rtol=1e-9)
    # the damper's slow real root (k/c ≈ 4 1/s) is in band; its fast partner (~1e5 1/s) is not
    slow = dense_modes.overdamped_roots[np.abs(dense_modes.overdamped_roots) <= 2 * np.pi * BAND_HZ]
    assert slow.size == 1
    assert_allclose(band.overdamped_roots, slow, rtol=1e-9)
    assert_allclose(np.abs(band.point_shapes["tool"]), np.abs(dense_modes.point_shapes["tool"][:, in_band]), atol=1e-7)


def test_default_band_is_the_lowest_modes(beam, dense_modes):
    lowest = modes(beam, method="band", n_modes=5)
    assert_allclose(lowest.freq_hz, dense_modes.freq_hz[:5], rtol=1e-9)
    assert_allclose(lowest.freq_max_hz, dense_modes.freq_hz[4], rtol=1e-8)


def test_error_estimate_bounds_the_true_error(beam, freq):
    # mode_cutoff 1: no modes above the band, so the truncation error (~1e-6) stands above rounding
    coarse = frf(beam, freq, method="band", mode_cutoff=1.0)
    probe = freq[[37, 151, 290, 433, 612, 755, 790]]  # none of them a checked frequency
    assert not np.isin(probe, coarse.accuracy.freq_hz).any()
    true = np.max(np.abs(coarse.values[..., np.isin(freq, probe)] - frf(beam, probe, method="direct").values))
    peak = np.max(np.abs(coarse.values))
    estimate = coarse.accuracy.estimate
    assert 1e-7 < estimate < 1e-4
    assert true / peak <= estimate
    # and it is not vacuous: the largest true error over the whole band is the estimate, to 2x
    everywhere = np.max(np.abs(coarse.values - frf(beam.dense(), freq, method="modal").values)) / peak
    assert_allclose(estimate, everywhere, rtol=0.5)


def test_estimate_is_converted_with_the_form(beam, freq, band_frf):
    mobility = band_frf.to("mobility")
    omega = 2 * np.pi * band_frf.accuracy.freq_hz
    assert_allclose(mobility.accuracy.abs_error, band_frf.accuracy.abs_error * omega, rtol=1e-12)
    assert_allclose(mobility.accuracy.reference_peak, np.max(np.abs(mobility.values)), rtol=1e-12)


def test_residual_flexibility_gives_the_static_compliance(beam):
    static = spsolve(beam.K.tocsc(), beam.points["tool"].matrix.T)
    expected = beam.points["tool"].matrix @ static
    # a band far below the first mode (30 Hz): no mode in it, the response is the residual alone
    low = frf(beam, [0.0, 1e-3], method="band")
    assert low.accuracy.n_modes == 0
    assert_allclose(low.values[..., 0], expected, rtol=1e-9, atol=1e-12 * np.max(np.abs(expected)))
    # at 1 mHz the damper's slow root (0.66 Hz) already shows; the residual vectors carry it
    direct = frf(beam, [1e-3], method="direct").values[..., 0]
    assert_allclose(low.values[..., 1], direct, rtol=1e-6, atol=1e-12 * np.max(np.abs(expected)))


def test_reduced_structure_keeps_the_modes_in_band(beam, dense_modes):
    model = band_limited_model(beam, freq_max_hz=BAND_HZ)
    reduced = modes(model.reduced)
    in_band = dense_modes.eigenvalues[dense_modes.freq_hz <= model.cutoff_hz]
    matched = reduced.eigenvalues[np.argmin(np.abs(reduced.eigenvalues[:, None] - in_band[None, :]), axis=0)]
    assert_allclose(matched, in_band, rtol=1e-9)


def test_auto_takes_the_band_path_above_the_threshold():
    big = clamped_beam(BAND_LIMITED_MIN_DOF // 6 + 1)
    assert big.n_dof > BAND_LIMITED_MIN_DOF
    result = frf(big, np.linspace(0.0, 500.0, 51))
    assert result.accuracy is not None and result.accuracy.estimate <= 1e-8
    assert np.isfinite(modes(big).freq_max_hz)


def test_lobes_of_the_band_model_match_the_dense_lobes(beam, monkeypatch):
    cut = OrthogonalCut(2e9, normal=[1.0, 0.0], force=[0.8, 0.6], directions=("y", "z"))
    speeds = dict(speed_rpm=(600.0, 6000.0), n_speeds=300)
    dense = lobes(beam, cut, **speeds)
    monkeypatch.setattr("chatterlab.dynamics.band_limited.BAND_LIMITED_MIN_DOF", 100)
    band = lobes(beam, cut, **speeds)
    assert_allclose(band.b_lim_min_m, dense.b_lim_min_m, rtol=1e-6)
    assert_allclose(band.speed_rpm_at_min, dense.speed_rpm_at_min, rtol=1e-6)


@pytest.mark.parametrize(
    ("matrices", "message"),
    [
        ({"K": sp.csr_array(np.array([[2.0, 1.0], [0.0, 2.0]]))}, r"K: not symmetric: K\[0,1\] = 1 but K\[1,0\] = 0"),
        ({"M": sp.csr_array(np.array([[1.0, 2.0], [2.0, 1.0]]))}, "M: must be positive definite"),
        ({"D": sp.csr_array(np.diag([1.0, -1.0]))}, "D: must be positive semi-definite"),
        ({"K": sp.csr_array(np.eye(3))}, r"K: expected shape \(2, 2\)"),
    ],
)
def test_bad_sparse_matrices_are_refused(matrices, message):
    good = {"M": sp.identity(2, format="csr"), "D": sp.csr_array((2, 2)), "K": sp.identity(2, format="csr")}
    with pytest.raises(ModelError, match=message):
        Structure(**{**good, **matrices})


def test_band_path_refuses_bad_input(beam):
    free = Structure(beam.M, beam.D, sp.csr_array(beam.K.shape), points=dict(beam.points))
    with pytest.raises(ModelError, match=r"K: zero \(every DOF free\); the band-limited path needs a stiffness"):
        frf(free, [0.0, 100.0], method="band")
    with pytest.raises(ModelError, match="mode_cutoff: expected a multiple >= 1"):
        frf(beam, [0.0, 100.0], method="band", mode_cutoff=0.5)
    with pytest.raises(ModelError, match="method: expected 'auto', 'modal', 'band' or 'direct'"):
        frf(beam, [0.0, 100.0], method="lanczos")
    with pytest.raises(ModelError, match="method='band': applies to a Structure"):
        modes(beam.to_state_space(), method="band")


# A damper of 1e7 N·s/m on a 600-DOF bar: its slow real root k/c ≈ 0.43 1/s lies below the rounding
# bound of a zero root (1e-6 of the highest FE frequency, ≈ 1.2 rad/s), which grows with the mesh.
@pytest.fixture(scope="module")
def fine_bar():
    return clamped_beam(100, damper=1e7)


def test_dense_path_reports_no_rigid_body_root_of_a_clamped_bar(fine_bar):
    assert fine_bar.n_dof == 600
    dense = modes(fine_bar, method="dense")
    band = modes(fine_bar, method="band", freq_max_hz=BAND_HZ)
    assert dense.n_rigid_body == 0 and dense.stable
    in_band = dense.freq_hz <= BAND_HZ
    assert_allclose(dense.freq_hz[in_band], band.freq_hz, rtol=1e-8)
    slow = dense.overdamped_roots[np.abs(dense.overdamped_roots) <= 2 * np.pi * BAND_HZ]
    assert_allclose(slow, band.overdamped_roots, rtol=1e-8)


def test_dense_path_of_the_undamped_clamped_bar_is_the_generalised_eigenproblem(fine_bar):
    undamped = Structure(fine_bar.M, 0 * fine_bar.M, fine_bar.K).dense()
    expected_hz = np.sqrt(linalg.eigh(undamped.K, undamped.M, eigvals_only=True)) / (2 * np.pi)
    result = modes(undamped, method="dense")
    assert result.n_rigid_body == 0
    assert_allclose(result.freq_hz, expected_hz, rtol=1e-8)


def test_free_bar_still_has_its_rigid_body_modes():
    section = fe.Section.rectangle(0.05, 0.08, nu=0.3)
    model = fe.beam_mesh([0, 0, 0], [1.5, 0, 0], 40, section, fe.Material.steel())
    n = model.n_dof
    undamped = modes(Structure(model.M, np.zeros((n, n)), model.K))
    assert undamped.n_rigid_body == 12  # six free motions, each a double zero root
    elastic_hz = np.sqrt(linalg.eigh(model.K, model.M, eigvals_only=True)[6:]) / (2 * np.pi)
    assert_allclose(undamped.freq_hz, elastic_hz, rtol=1e-8)
    damper = np.zeros((n, n))
    damper[7, 7] = 1e7  # on uy of node 2: that free translation has one zero root and one real root
    assert modes(Structure(model.M, damper, model.K)).n_rigid_body == 11
