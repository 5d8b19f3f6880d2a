"""``why`` on a large sparse FE structure (through its band-limited model), and ``couple`` on a sparse one.

Reference: the dense path of the same structure.  The band path is forced at a small size by
lowering ``BAND_LIMITED_MIN_DOF`` (the threshold ``prefers_band`` reads), so both paths run in
a test: a clamped bar of 40 elements (240 DOFs) with a damper, cut along its tip's y and z.
"""

import numpy as np
import pytest
import scipy.sparse as sp
from numpy.testing import assert_allclose

from chatterlab import fe
from chatterlab.drive import couple
from chatterlab.dynamics import Point, Structure
from chatterlab.dynamics import band_limited as bl
from chatterlab.process import OrthogonalCut
from chatterlab.why import why

CUT = OrthogonalCut.from_beta(2e9, 22.5, normal="y", tangent="z", directions=("y", "z"))


def _bar(n_elements: int) -> Structure:
    bar = fe.beam_mesh(
        [0, 0, 0], [0.5, 0, 0], n_elements, fe.Section.rectangle(0.03, 0.05, nu=0.3), fe.Material.steel(), sparse=True
    )
    free = np.arange(6, bar.n_dof)
    M, K = (sp.csr_array(A[free][:, free]) for A in (bar.M, bar.K))
    n = M.shape[0]
    damper = sp.csr_array(([5e4], ([6 * (n_elements // 3) + 1], [6 * (n_elements // 3) + 1])), shape=(n, n))
    labels = [f"n{node}.{fe.DOF_NAMES[dof]}" for node, dof in np.array(bar.dofs)[free]]
    tip = np.zeros((2, n))
    tip[0, n - 5], tip[1, n - 4] = 1.0, 1.0
    return Structure(M, 5.0 * M + 2e-6 * K + damper, K, labels, {"tool": Point("tool", ("y", "z"), tip)})


@pytest.fixture(scope="module")
def bar():
    return _bar(40)


@pytest.fixture(scope="module")
def dense_result(bar):
    return why(bar.dense(), cut=CUT)


@pytest.fixture(scope="module")
def band_result(bar):
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(bl, "BAND_LIMITED_MIN_DOF", 100)
        assert bl.prefers_band(bar)
        return why(bar, cut=CUT)


def test_band_limited_why_matches_the_dense_limit_and_limiting_mode(band_result, dense_result):
    band, dense = band_result.limiting, dense_result.limiting
    assert "band-limited" in band_result.system and "band-limited" not in dense_result.system
    assert_allclose(band.b_lim_m, dense.b_lim_m, rtol=1e-5)
    assert_allclose(band.chatter_freq_hz, dense.chatter_freq_hz, rtol=1e-5)
    assert_allclose(band.freq_hz[band.index], dense.freq_hz[dense.index], rtol=1e-8)
    assert_allclose(band.zeta[band.index], dense.zeta[dense.index], rtol=1e-6)
    assert band.coordinates[0] == "ritz1"  # the shapes are in the reduced coordinates ...
    for name in ("tool",):  # ... the point shapes physical
        assert_allclose(
            band.point_shapes[name][:, band.index], dense.point_shapes[name][:, dense.index], rtol=1e-6, atol=1e-9
        )


def test_band_limited_energy_split_is_per_dof_of_the_fe_model(band_result, dense_result, bar):
    band, dense = band_result.energy, dense_result.energy
    assert band.names == bar.dofs == dense.names
    for field in ("strain_j", "kinetic_j", "dissipation_j"):
        expected = getattr(dense, field)
        assert_allclose(getattr(band, field), expected, rtol=1e-5, atol=1e-7 * np.max(np.abs(expected)))
    damper_dof = int(np.argmax(dense.dissipation_j))
    assert bar.dofs[damper_dof] == "n15.uy"  # the damper dissipates most


def test_couple_makes_a_small_sparse_structure_dense():
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "drive"))
    from drive_axis import axis_structure, table_iv_drive

    dense = axis_structure()
    sparse = Structure(
        sp.csr_array(dense.M), sp.csr_array(dense.D), sp.csr_array(dense.K), dense.dofs, dict(dense.points)
    )
    expected = couple(dense, [table_iv_drive()])
    got = couple(sparse, [table_iv_drive()])
    assert_allclose(got.A, expected.A, rtol=1e-13, atol=0)
    assert_allclose(got.B, expected.B, rtol=1e-13, atol=0)


def test_a_large_assembly_is_split_per_dof_with_the_same_totals(monkeypatch):
    # A fixed–free chain of 40 masses on guides (240 coordinates); above the (lowered) sparse threshold
    # its element matrices are not formed: the split is per DOF, its totals those of the element split.
    from chatterlab.mechanics import Assembly, Marker, Prismatic, RigidBody, SpringDamper
    from chatterlab.mechanics import assembly as assembly_module

    x, n = (1.0, 0.0, 0.0), 40
    bodies = [RigidBody(f"b{i}", 2.0, (0.01 * i, 0, 0), 1e-3 * np.eye(3)) for i in range(n)]
    springs = [
        SpringDamper(f"k{i}", "frame" if i == 0 else f"b{i - 1}", f"b{i}", (0.01 * i, 0, 0), x, 1e7, d=30.0 + i)
        for i in range(n)
    ]
    guides = [Prismatic(f"g{i}", "frame", f"b{i}", (0.01 * i, 0, 0), axis=x) for i in range(n)]
    chain = Assembly(bodies, springs, guides, {"tool": Marker(f"b{n - 1}", (0.01 * (n - 1), 0, 0))})
    cut = OrthogonalCut.single(2e9, direction="u")
    per_element = why(chain, cut=cut).energy
    monkeypatch.setattr(assembly_module, "SPARSE_MIN_COORDINATES", 100)
    per_dof = why(chain, cut=cut).energy
    assert per_element.basis == "elements" and per_dof.basis == "dofs"
    assert "not per element: the assembly has 240 coordinates, more than the 100" in per_dof.note
    for field in ("kinetic_j", "strain_j", "dissipation_j"):
        assert_allclose(getattr(per_dof, field).sum(), getattr(per_element, field).sum(), rtol=1e-9)
