"""Elimination of linear constraints ``J q = 0`` by a null-space basis (paper eqs. 12–13).

With ``s`` independent constraint rows on ``r`` coordinates, the admissible motions are
``q = N q_r`` with ``J N = 0`` and ``i = r − s`` independent coordinates ``q_r`` (the paper's DOF
count).  Substituting into eq. 12 and multiplying by ``Nᵀ`` removes the multipliers
(``Nᵀ Jᵀ λ = 0``)::

    (Nᵀ M N) q̈_r + (Nᵀ D N) q̇_r + (Nᵀ K N) q_r = Nᵀ Q.

``N`` is built so that ``q_r`` is a *subset* of the original coordinates (the columns of the
reduced row echelon form of ``J`` that carry no pivot): the reduced model keeps readable DOF names
such as ``"carriage.z"`` and ``"screw.rotor.rz"``; ``N`` has an identity row for each kept
coordinate and ``−J_d⁻¹ J_i`` for the dependent ones.

Redundant constraints are rows of ``J`` that are linear combinations of earlier rows; they are
found from the rank (SVD, tolerance ``1e-9·σ_max·max(r, s)``) and named by a QR factorization of
``Jᵀ`` without pivoting, in the order the joints were given.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy import linalg

from chatterlab.errors import ModelError

_RANK_RTOL = 1e-9


@dataclass(frozen=True, eq=False)
class Elimination:
    """Null-space basis of the constraints and the bookkeeping of which rows and coordinates remain."""

    N: np.ndarray | sp.csr_array  # (r, i); sparse from eliminate(..., sparse=True)
    independent: tuple[int, ...]  # indices of q kept as q_r
    redundant_rows: tuple[int, ...]  # rows of J dependent on earlier rows
    rank: int


def _tolerance(J: np.ndarray, sigma_max: float) -> float:
    return _RANK_RTOL * max(sigma_max, np.finfo(float).tiny) * max(J.shape)


def redundant_rows(J: np.ndarray) -> tuple[tuple[int, ...], int]:
    """Rows of ``J`` (s, r) in the span of the rows before them, and the rank of ``J``."""
    if J.shape[0] == 0:
        return (), 0
    sigma = linalg.svdvals(J)
    tol = _tolerance(J, float(sigma[0]))
    rank = int(np.count_nonzero(sigma > tol))
    # Gram–Schmidt order: row k of J is redundant when its component orthogonal to rows 0..k-1
    # (|R[k, k]| of Jᵀ = Q R) vanishes.
    R = linalg.qr(J.T, mode="r")[0]
    diag = (
        np.abs(np.diag(R))
        if R.shape[0] >= J.shape[0]
        else np.concatenate([np.abs(np.diag(R)), np.zeros(J.shape[0] - R.shape[0])])
    )
    redundant = tuple(int(k) for k in np.flatnonzero(diag <= tol))
    if J.shape[0] - len(redundant) != rank:
        warnings.warn(
            f"constraint Jacobian: rank {rank} from the SVD but {J.shape[0] - len(redundant)} independent rows "
            "in joint order; the constraints are nearly dependent (ill-conditioned joints?)",
            stacklevel=3,
        )
    return redundant, rank


def eliminate(
    J: np.ndarray,
    preference: Sequence[int],
    *,
    sparse: bool = False,
    redundancy: tuple[tuple[int, ...], int] | None = None,
) -> Elimination:
    """Null-space basis ``N`` (r, r − rank) of ``J`` keeping a subset of coordinates.

    ``preference`` lists coordinate indices in the order in which they should become *dependent*
    (typically the coordinates of the second body of each joint first); all indices appear once.
    ``sparse``: ``N`` as ``scipy.sparse.csr_array`` — identity rows for the kept coordinates and the
    dense rows ``−J_d⁻¹ J_i`` of the few dependent ones, never an r × i dense array.
    ``redundancy``: :func:`redundant_rows` of ``J``, if already at hand.
    """
    n = J.shape[1]
    redundant, rank = redundant_rows(J) if redundancy is None else redundancy
    keep_rows = [k for k in range(J.shape[0]) if k not in set(redundant)]
    A = np.array(J[keep_rows], dtype=float)
    if A.shape[0] == 0:
        return Elimination(sp.identity(n, format="csr") if sparse else np.eye(n), tuple(range(n)), redundant, 0)
    tol = _tolerance(A, float(linalg.svdvals(A)[0]))
    free_rows = list(range(A.shape[0]))
    dependent: list[int] = []
    # Gauss–Jordan elimination, pivot columns taken in order of preference, pivot row by magnitude.
    for col in preference:
        if not free_rows:
            break
        column = np.abs(A[free_rows, col])
        best = int(np.argmax(column))
        if column[best] <= tol:
            continue
        row = free_rows.pop(best)
        A[row] /= A[row, col]
        others = np.flatnonzero(A[:, col] != 0)
        others = others[others != row]
        A[others] -= np.outer(A[others, col], A[row])
        dependent.append(col)
    if len(dependent) != A.shape[0]:
        raise ModelError(
            f"constraint Jacobian: {A.shape[0]} independent rows but only {len(dependent)} pivots above the "
            f"tolerance {tol:.3g}; the joints are nearly dependent — check their axes and positions"
        )
    independent = sorted(set(range(n)) - set(dependent))
    Jd = np.asarray(J[keep_rows])[:, dependent]
    Ji = np.asarray(J[keep_rows])[:, independent]
    coupling = -np.linalg.solve(Jd, Ji)  # (s, i): the dependent coordinates in terms of the kept ones
    if sparse:
        rows = np.concatenate([independent, np.repeat(dependent, len(independent))])
        cols = np.concatenate([np.arange(len(independent)), np.tile(np.arange(len(independent)), len(dependent))])
        values = np.concatenate([np.ones(len(independent)), coupling.ravel()])
        keep = values != 0.0
        N = sp.csr_array((values[keep], (rows[keep], cols[keep])), shape=(n, len(independent)))
        return Elimination(N, tuple(independent), redundant, len(dependent))
    dense = np.zeros((n, len(independent)))
    dense[independent, np.arange(len(independent))] = 1.0
    dense[dependent, :] = coupling
    return Elimination(dense, tuple(independent), redundant, len(dependent))
