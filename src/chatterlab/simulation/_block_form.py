"""A real block-diagonal similarity form ``S⁻¹ A S = blockdiag(T_1 … T_m)`` (Bavely & Stewart 1979).

The compiled step loop (:mod:`._kernel`) advances a large model in these coordinates ``x = S z``:
its propagator ``e^{A h} = S blockdiag(e^{T_i h}) S⁻¹`` costs a few products per state instead of
``n``.  The plain eigenvector matrix is no basis for that: two identical drives give repeated real
roots, the dovetail dampers roots near −10⁸ 1/s beside drive roots near −10 1/s, and its
condition reaches 10⁷.  The form here keeps ``S`` well conditioned instead:

1. balance ``A`` (``D⁻¹ A D``, diagonal ``D``: states of different units — m, m/s, rad, A),
   then the real Schur form ``A_b = Q T Qᵀ`` (1 × 1 blocks: real roots, 2 × 2: complex pairs);
2. from the top, decouple the leading cluster ``T₁₁`` from the rest ``T₂₂`` by the Sylvester
   equation ``T₁₁ Y − Y T₂₂ = −T₁₂`` (LAPACK ``trsyl`` on the quasi-triangular blocks), i.e.
   ``[[I, Y], [0, I]]⁻¹ T [[I, Y], [0, I]] = blockdiag(T₁₁, T₂₂)``;
3. when ``Y`` is large (``max |Y| > max_coupling``: a root of ``T₂₂`` is close to those of
   ``T₁₁``, or nearly defective with them), move the Schur block of ``T₂₂`` with the largest
   columns of ``Y`` (without a reliable ``Y``: the closest root) next to the cluster (LAPACK
   ``trexc``), let the cluster take it and decouple again: close roots share one block;
4. ``S = D Q U N`` (``U`` the product of the decoupling steps, ``N`` the diagonal scaling to unit
   columns, which keeps the blocks); its condition (1-norm, of the balanced ``Q U N``) is
   reported, for the caller to refuse a form that is not well conditioned.  On the cross slide
   (182 states): blocks of one or two states, condition 1e5 (the eigenvector matrix: 1e7).

The eigenvalues of ``A`` are those of the blocks (``eigenvalues``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import linalg
from scipy.linalg import lapack

_MAX_COUPLING = 1e3  # largest |Y| accepted in one decoupling step; above it the roots merge into one block


@dataclass(frozen=True, eq=False)
class BlockForm:
    """``S⁻¹ A S = blockdiag(T_1 … T_m)`` of a real ``A`` (module doc).

    Attributes
    ----------
    S, S_inv : ndarray, shape (n, n)
        The change of coordinates ``x = S z`` and its inverse (in the units of the states of ``A``).
    blocks : ndarray, shape (m, 2), int
        ``start, size`` of each diagonal block, in order (they tile ``0 … n``).
    T : ndarray, shape (n, n)
        ``S⁻¹ A S`` as computed: block diagonal, the coupling outside the blocks set to zero, 1/s.
    eigenvalues : ndarray, shape (n,), complex
        The roots of ``A`` (1/s), block by block.
    condition : float
        1-norm condition number of the balanced ``Q U`` (``S`` without the diagonal scaling).
    """

    S: np.ndarray
    S_inv: np.ndarray
    blocks: np.ndarray
    T: np.ndarray
    eigenvalues: np.ndarray
    condition: float

    @property
    def largest_block(self) -> int:
        return int(self.blocks[:, 1].max())


def _schur_blocks(T: np.ndarray, start: int) -> list[tuple[int, int]]:
    """``(start, size)`` of the 1 × 1 and 2 × 2 diagonal blocks of the quasi-triangular ``T`` from ``start``."""
    n, i, out = T.shape[0], start, []
    while i < n:
        size = 2 if i + 1 < n and T[i + 1, i] != 0.0 else 1
        out.append((i, size))
        i += size
    return out


def _roots(T: np.ndarray, start: int, size: int) -> np.ndarray:
    return np.linalg.eigvals(T[start : start + size, start : start + size])


def block_diagonal_form(A, *, max_coupling: float = _MAX_COUPLING) -> BlockForm:
    """The real block-diagonal form of ``A`` (module doc); ``max_coupling`` bounds each step's ``|Y|``.

    Parameters
    ----------
    A : array_like, shape (n, n)
        Real state matrix, 1/s.
    max_coupling : float
        Largest entry of a decoupling ``Y`` (of the balanced form) accepted before the most
        coupled root joins the cluster (dimensionless).
    """
    A = np.asarray(A, dtype=float)
    n = A.shape[0]
    A_bal, (scale, _) = linalg.matrix_balance(A, permute=False, separate=True)
    T, Q = linalg.schur(A_bal, output="real")
    T, Q = np.asfortranarray(T), np.asfortranarray(Q)
    blocks = []
    i = 0
    while i < n:
        j = i + (2 if i + 1 < n and T[i + 1, i] != 0.0 else 1)
        while j < n:
            Y, ratio, info = lapack.dtrsyl(T[i:j, i:j], T[j:, j:], -T[i:j, j:], isgn=-1)
            if info == 0 and ratio == 1.0 and np.max(np.abs(Y)) <= max_coupling:
                Q[:, j:] += Q[:, i:j] @ Y
                T[i:j, j:] = 0.0
                break
            rest = _schur_blocks(T, j)
            if info == 0 and ratio == 1.0:  # the block that needs the largest coupling joins the cluster
                coupling = np.max(np.abs(Y), axis=0)
                start, size = max(rest, key=lambda block: coupling[block[0] - j : block[0] - j + block[1]].max())
            else:  # no reliable Y: the root closest to the cluster's joins it
                cluster = np.linalg.eigvals(T[i:j, i:j])
                gaps = [np.min(np.abs(_roots(T, s, m)[:, None] - cluster[None, :])) for s, m in rest]
                start, size = rest[int(np.argmin(gaps))]
            if start != j:
                T, Q, info = lapack.dtrexc(T, Q, start + 1, j + 1)
                if info != 0:  # a swap too ill-conditioned: take everything up to that block instead
                    j = start
            j += size
        blocks.append((i, j - i))
        i = j
    # a diagonal scaling inside the blocks keeps them blocks: unit columns, for the least condition (van der Sluis)
    norms = np.linalg.norm(Q, axis=0)
    Q /= norms[None, :]
    T = T * norms[:, None] / norms[None, :]
    Q_inv = np.linalg.inv(Q)
    condition = float(np.linalg.norm(Q, 1) * np.linalg.norm(Q_inv, 1))
    S = scale[:, None] * Q
    S_inv = Q_inv / scale[None, :]
    T_block = np.zeros((n, n))
    for start, size in blocks:
        T_block[start : start + size, start : start + size] = T[start : start + size, start : start + size]
    eigenvalues = np.concatenate([_roots(T_block, s, m) for s, m in blocks])
    return BlockForm(S, S_inv, np.array(blocks, dtype=np.int64).reshape(-1, 2), T_block, eigenvalues, condition)
