"""Finite-element matrices of one flexible body with their node/DOF map.

An :class:`FEModel` is the undamped, unconstrained ``M q'' + K q = f`` of a body as a finite-element
program (or :func:`chatterlab.fe.beam`) produced it.  Row ``i`` of ``M`` and ``K`` belongs to the
nodal degree of freedom ``dofs[i] = (node id, local DOF)``, local DOFs numbered as in Abaqus and
Nastran::

    1 = ux, 2 = uy, 3 = uz   translations, m
    4 = rx, 5 = ry, 6 = rz   small rotations about the global axes, rad

A node need not carry all six (solid elements have only 1–3).  Damping is not part of an FE model:
it is given per body as modal damping ratios after reduction (the paper's Table II).

:func:`merge` joins FE models that share nodes (a stepped shaft, a frame of several beams) by
summing their matrices on the shared DOFs — the usual finite-element assembly.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np
import scipy.sparse as sp

from chatterlab import _validation as v
from chatterlab.errors import ModelError

__all__ = ["DOF_NAMES", "FEModel", "merge"]

#: Names of the local DOFs 1..6 (index 0 unused), for messages and labels.
DOF_NAMES = ("", "ux", "uy", "uz", "rx", "ry", "rz")


def _check_matrix(value, name: str):
    """A finite, square, symmetric real matrix with a non-negative diagonal, dense or CSR."""
    if sp.issparse(value):
        mat = sp.csr_array(value, dtype=float)
        if mat.shape[0] != mat.shape[1]:
            raise ModelError(f"{name}: expected a square matrix, got shape {mat.shape}")
        if not np.all(np.isfinite(mat.data)):
            raise ModelError(f"{name}: contains NaN or infinite entries")
        scale = float(abs(mat).max()) if mat.nnz else 0.0
        asym = abs(mat - mat.T)
        if asym.nnz and float(asym.max()) > 1e-9 * max(scale, np.finfo(float).tiny):
            coo = sp.coo_array(asym)
            k = int(np.argmax(coo.data))
            i, j = int(coo.row[k]), int(coo.col[k])
            raise ModelError(
                f"{name}: not symmetric: {name}[{i},{j}] = {mat[i, j]:.6g} but {name}[{j},{i}] = {mat[j, i]:.6g}"
            )
        mat = ((mat + mat.T) * 0.5).tocsr()
        diag = mat.diagonal()
    else:
        mat = v.symmetric(v.square_matrix(value, name), name)
        diag = np.diag(mat)
    bad = np.flatnonzero(diag < 0)
    if bad.size:
        raise ModelError(
            f"{name}: diagonal entry {name}[{bad[0]},{bad[0]}] = {diag[bad[0]]:.6g} is negative; "
            "a mass or stiffness matrix has a non-negative diagonal"
        )
    return mat


@dataclass(frozen=True, eq=False)
class FEModel:
    """Mass and stiffness matrices of a finite-element body with their DOF map.

    Parameters
    ----------
    M, K : ndarray or scipy.sparse array, shape (n, n)
        Mass (kg, kg·m²) and stiffness (N/m, N·m/rad) matrices in the rows of ``dofs``, stored
        read-only: dense as NumPy arrays, sparse input as ``scipy.sparse.csr_array`` (the file
        readers return sparse, :func:`~chatterlab.fe.beam` dense unless ``sparse=True``).  Validated: finite,
        square, symmetric (to 1e-9 of the largest entry), non-negative diagonal.  Definiteness is
        not checked here: a free body has a singular ``K``, and the reduction
        (:func:`~chatterlab.fe.craig_bampton`) reports a singular partition where it matters.
    dofs : tuple of (int, int)
        ``(node id, local DOF 1..6)`` of each row; unique.
    nodes : mapping of int to ndarray, shape (3,)
        Node coordinates, m.  May be empty (unknown); if given, every node of ``dofs`` must have one.
    """

    M: np.ndarray | sp.csr_array
    K: np.ndarray | sp.csr_array
    dofs: tuple[tuple[int, int], ...]
    nodes: Mapping[int, np.ndarray] = field(default_factory=dict)
    # Row of each (node, DOF) pair, derived in __post_init__.
    _index: Mapping[tuple[int, int], int] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        M = _check_matrix(self.M, "M")
        K = _check_matrix(self.K, "K")
        n = M.shape[0]
        if n == 0:
            raise ModelError("M: the FE model has no degrees of freedom")
        if K.shape != M.shape:
            raise ModelError(f"K: expected shape {M.shape} like M, got {K.shape}")
        dofs = []
        for row, entry in enumerate(self.dofs):
            try:
                node, dof = (int(x) for x in entry)
            except (TypeError, ValueError):
                raise ModelError(f"dofs[{row}]: expected a pair (node id, local DOF 1..6), got {entry!r}") from None
            if not 1 <= dof <= 6:
                raise ModelError(
                    f"dofs[{row}]: local DOF must be 1..6 (ux, uy, uz, rx, ry, rz), got {dof} at node {node}"
                )
            dofs.append((node, dof))
        if len(dofs) != n:
            raise ModelError(f"dofs: expected {n} entries (one per row of M), got {len(dofs)}")
        index: dict[tuple[int, int], int] = {}
        for row, key in enumerate(dofs):
            if key in index:
                raise ModelError(
                    f"dofs: node {key[0]} DOF {key[1]} ({DOF_NAMES[key[1]]}) is listed twice, rows {index[key]} and {row}"
                )
            index[key] = row
        nodes: dict[int, np.ndarray] = {}
        for node, xyz in dict(self.nodes).items():
            nodes[int(node)] = v.as_readonly(v.finite_array(xyz, f"nodes[{node}]", ndim=1))
            if nodes[int(node)].shape != (3,):
                raise ModelError(f"nodes[{node}]: expected 3 coordinates (x, y, z) in m, got {np.size(xyz)}")
        if nodes:
            missing = sorted({node for node, _ in dofs} - set(nodes))
            if missing:
                raise ModelError(f"nodes: no coordinates for node(s) {missing[:10]} used in dofs")
        for name, mat in (("M", M), ("K", K)):
            if sp.issparse(mat):
                for part in (mat.data, mat.indices, mat.indptr):
                    part.setflags(write=False)
            else:
                mat = v.as_readonly(mat)
            object.__setattr__(self, name, mat)
        object.__setattr__(self, "dofs", tuple(dofs))
        object.__setattr__(self, "nodes", MappingProxyType(nodes))
        object.__setattr__(self, "_index", index)

    @property
    def n_dof(self) -> int:
        """Number of rows of ``M`` and ``K``."""
        return len(self.dofs)

    @property
    def node_ids(self) -> tuple[int, ...]:
        """The node ids that carry DOFs, in order of first appearance in ``dofs``."""
        return tuple(dict.fromkeys(node for node, _ in self.dofs))

    @property
    def is_sparse(self) -> bool:
        """True when ``M`` and ``K`` are ``scipy.sparse.csr_array``."""
        return sp.issparse(self.M)

    def index(self, node: int, dof: int) -> int:
        """Row of ``(node, dof)`` in ``M`` and ``K``.

        Parameters
        ----------
        node : int
            Node id.
        dof : int
            Local DOF 1…6 (ux, uy, uz, rx, ry, rz).
        """
        try:
            return self._index[(int(node), int(dof))]
        except KeyError:
            name = DOF_NAMES[dof] if 1 <= int(dof) <= 6 else "?"
            raise ModelError(f"FE model has no DOF {dof} ({name}) at node {node}") from None

    def node_dofs(self, node: int) -> list[int]:
        """Rows of all DOFs of ``node``, in increasing local DOF (ux, uy, uz, rx, ry, rz).

        Parameters
        ----------
        node : int
            Node id.
        """
        rows = [self._index[(int(node), d)] for d in range(1, 7) if (int(node), d) in self._index]
        if not rows:
            known = self.node_ids
            raise ModelError(
                f"FE model has no node {node}; nodes are {list(known[:20])}{' …' if len(known) > 20 else ''}"
            )
        return rows

    def dense(self) -> tuple[np.ndarray, np.ndarray]:
        """``(M, K)`` as dense arrays, shape (n, n)."""
        return _dense(self.M), _dense(self.K)


def _dense(mat: np.ndarray | sp.csr_array) -> np.ndarray:
    return np.asarray(mat) if isinstance(mat, np.ndarray) else mat.toarray()


# Shared nodes of merged models must coincide to within this distance, m.
_NODE_TOLERANCE = 1e-9


def merge(*models: FEModel) -> FEModel:
    """One FE model from several that share nodes: matrices summed on common ``(node, DOF)`` rows.

    Rows are ordered by first appearance (all of the first model's, then the new ones of the
    second, …).  The result is sparse if any part is.  Node coordinates are united; a node known to
    two parts must lie at the same place (within 1 nm).

    Example: a stepped shaft ``merge(beam_mesh(a, b, 4, thick, steel), beam_mesh(b, c, 6, thin,
    steel, first_node=5))`` shares node 5 at ``b``.

    Parameters
    ----------
    *models : FEModel
        The parts, sharing nodes by id.
    """
    if not models:
        raise ModelError("merge: give at least one FEModel")
    for k, model in enumerate(models):
        if not isinstance(model, FEModel):
            raise ModelError(f"merge: argument {k + 1} is a {type(model).__name__}, expected a chatterlab.fe.FEModel")
    index: dict[tuple[int, int], int] = {}
    nodes: dict[int, np.ndarray] = {}
    for k, model in enumerate(models):
        for key in model.dofs:
            index.setdefault(key, len(index))
        for node, xyz in model.nodes.items():
            if node in nodes and np.linalg.norm(nodes[node] - xyz) > _NODE_TOLERANCE:
                raise ModelError(
                    f"merge: node {node} of model {k + 1} lies at {xyz.tolist()} m, but an earlier model has it at "
                    f"{nodes[node].tolist()} m"
                )
            nodes.setdefault(node, xyz)
    n = len(index)
    merged = []
    for which in ("M", "K"):
        total = sp.csr_array((n, n))
        for model in models:
            rows = np.array([index[key] for key in model.dofs])
            part = sp.coo_array(getattr(model, which))
            total = total + sp.csr_array((part.data, (rows[part.row], rows[part.col])), shape=(n, n))
        merged.append(total)
    if not any(model.is_sparse for model in models):
        merged = [matrix.toarray() for matrix in merged]
    missing = sorted({node for node, _ in index} - set(nodes))
    if nodes and missing:
        warnings.warn(
            f"merge: node coordinates dropped, because node(s) {missing[:10]} have none in any part",
            stacklevel=2,
        )
        nodes = {}
    return FEModel(merged[0], merged[1], tuple(index), nodes)
