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
