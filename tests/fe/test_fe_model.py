"""FEModel: the DOF map and the validation of its matrices."""

import numpy as np
import pytest
import scipy.sparse as sp
from numpy.testing import assert_allclose

from chatterlab import fe
from chatterlab.errors import ModelError

DOFS = ((7, 1), (7, 3), (2, 6), (7, 2))
M = np.diag([1.0, 2.0, 3.0, 4.0])
K = np.array([[2.0, -1, 0, 0], [-1, 2, -1, 0], [0, -1, 2, -1], [0, 0, -1, 1]])


def test_dof_map_queries():
    model = fe.FEModel(M, K, DOFS, {7: [0, 0, 0], 2: [1.0, 0, 0]})
    assert model.n_dof == 4 and model.node_ids == (7, 2) and not model.is_sparse
    assert model.index(2, 6) == 2 and model.index(7, 2) == 3
    assert model.node_dofs(7) == [0, 3, 1]  # ascending local DOF: ux, uy, uz
    assert_allclose(model.nodes[2], [1.0, 0, 0])
    with pytest.raises(ValueError, match="read-only"):
        model.K[0, 0] = 5.0
    with pytest.raises(ModelError, match=r"no DOF 4 \(rx\) at node 7"):
        model.index(7, 4)
    with pytest.raises(ModelError, match=r"no node 3; nodes are \[7, 2\]"):
        model.node_dofs(3)


def test_sparse_matrices_are_kept_sparse_and_symmetrised():
    model = fe.FEModel(sp.csr_array(M), sp.coo_array(K), DOFS)
    assert model.is_sparse and sp.issparse(model.K)
    with pytest.raises(ValueError, match="read-only"):
        model.K.data[0] = 5.0
    dense_M, dense_K = model.dense()
    assert_allclose(dense_K, K, atol=0)
    assert_allclose(dense_M, M, atol=0)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"dofs": ((7, 1), (7, 3), (2, 7), (7, 2))}, r"dofs\[2\]: local DOF must be 1..6"),
        ({"dofs": ((7, 1), (7, 3), (7, 1), (7, 2))}, r"node 7 DOF 1 \(ux\) is listed twice, rows 0 and 2"),
        ({"dofs": DOFS[:3]}, "dofs: expected 4 entries"),
        ({"dofs": ((7, 1), "x", (2, 6), (7, 2))}, r"dofs\[1\]: expected a pair"),
        ({"K": K[:3, :3]}, r"K: expected shape \(4, 4\) like M"),
        ({"K": K + np.triu(np.ones((4, 4)), 1)}, r"K: not symmetric"),
        ({"K": sp.csr_array(K + np.triu(np.ones((4, 4)), 1))}, r"K: not symmetric"),
        ({"M": np.diag([1.0, -2.0, 3.0, 4.0])}, r"M: diagonal entry M\[1,1\] = -2 is negative"),
        ({"M": np.diag([1.0, np.nan, 3.0, 4.0])}, "M: contains NaN"),
        ({"M": np.zeros((0, 0)), "K": np.zeros((0, 0)), "dofs": ()}, "no degrees of freedom"),
        ({"M": np.ones((4, 3))}, "M: expected a square matrix"),
        ({"nodes": {7: [0, 0, 0]}}, r"nodes: no coordinates for node\(s\) \[2\]"),
        ({"nodes": {7: [0, 0], 2: [0, 0, 1]}}, r"nodes\[7\]: expected 3 coordinates"),
    ],
)
def test_bad_models_are_refused(kwargs, match):
    args = {"M": M, "K": K, "dofs": DOFS, "nodes": {}}
    args.update(kwargs)
    with pytest.raises(ModelError, match=match):
        fe.FEModel(**args)


def test_merge_sums_matrices_on_shared_nodes_like_one_mesh():
    """A bar meshed in one go equals two halves merged at their common node."""
    steel, section = fe.Material.steel(), fe.Section.rectangle(0.02, 0.01, nu=0.3)
    whole = fe.beam_mesh([0, 0, 0], [1.0, 0, 0], 6, section, steel)
    left = fe.beam_mesh([0, 0, 0], [0.5, 0, 0], 3, section, steel)
    right = fe.beam_mesh([0.5, 0, 0], [1.0, 0, 0], 3, section, steel, first_node=4, sparse=True)
    merged = fe.merge(left, right)
    assert merged.dofs == whole.dofs and merged.is_sparse
    assert_allclose(merged.K.toarray(), whole.K, rtol=1e-13, atol=1e-13 * np.abs(whole.K).max())
    assert_allclose(merged.M.toarray(), whole.M, rtol=1e-13, atol=1e-13 * np.abs(whole.M).max())
    assert_allclose(merged.nodes[7], [1.0, 0, 0])
    # a stepped cantilever under a tip load: the element is exact in statics, so the tip deflection is
    # P/3E [(L³ − (L−a)³)/I₁ + (L−a)³/I₂] + P a/κGA₁ + P (L−a)/κGA₂ (virtual work)
    slim = fe.Section.rectangle(0.01, 0.01, nu=0.3)
    stepped = fe.merge(left, fe.beam_mesh([0.5, 0, 0], [1.0, 0, 0], 3, slim, steel, first_node=4))
    _, Ks = stepped.dense()
    free = [r for r in range(stepped.n_dof) if r not in stepped.node_dofs(1)]
    load = np.zeros(stepped.n_dof)
    load[stepped.index(7, 2)] = 100.0
    tip = np.linalg.solve(Ks[np.ix_(free, free)], load[free])[free.index(stepped.index(7, 2))]
    a, L = 0.5, 1.0
    expected = 100.0 / (3 * steel.E) * ((L**3 - (L - a) ** 3) / section.Iz + (L - a) ** 3 / slim.Iz)
    expected += 100.0 * a / (steel.G * section.shear_area_y) + 100.0 * (L - a) / (steel.G * slim.shear_area_y)
    assert_allclose(tip, expected, rtol=1e-10)


def test_merge_refuses_nodes_that_do_not_coincide_and_warns_when_coordinates_are_lost():
    steel, section = fe.Material.steel(), fe.Section.rectangle(0.02, 0.01, nu=0.3)
    left = fe.beam_mesh([0, 0, 0], [0.5, 0, 0], 3, section, steel)
    shifted = fe.beam_mesh([0.6, 0, 0], [1.0, 0, 0], 3, section, steel, first_node=4)
    with pytest.raises(ModelError, match=r"merge: node 4 of model 2 lies at \[0\.6, 0\.0, 0\.0\] m"):
        fe.merge(left, shifted)
    with pytest.raises(ModelError, match="merge: give at least one FEModel"):
        fe.merge()
    with pytest.raises(ModelError, match="argument 2 is a tuple"):
        fe.merge(left, (M, K))
    spring = fe.FEModel(np.eye(2), np.array([[1.0, -1.0], [-1.0, 1.0]]), ((4, 1), (99, 1)))
    with pytest.warns(UserWarning, match=r"node coordinates dropped, because node\(s\) \[99\]"):
        joined = fe.merge(left, spring)
    assert len(joined.nodes) == 0 and joined.index(99, 1) == 24
