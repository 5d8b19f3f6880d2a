"""The one place where physical inputs are checked.

Each function takes the value and the *name* under which the user passed it, and raises a
:class:`~chatterlab.errors.ModelError` naming that argument and what was expected.  Everything
downstream trusts validated objects.
"""

from __future__ import annotations

import sys

import numpy as np

from chatterlab.errors import ModelError

__all__ = [
    "as_readonly",
    "finite_array",
    "square_matrix",
    "symmetric",
    "positive_definite",
    "positive_semidefinite",
    "positive_scalar",
    "nonnegative_scalar",
    "increasing_grid",
    "is_sparse",
    "sparse_symmetric",
    "sparse_positive_definite",
]


def as_readonly(array: np.ndarray) -> np.ndarray:
    """Return a C-contiguous copy of ``array`` that cannot be written to.

    An array that is already read-only, C-contiguous and owns its data is returned as it is: no
    view of it can write either (a simulation hands its fresh results over this way, uncopied).
    """
    if isinstance(array, np.ndarray) and not array.flags.writeable and array.flags.c_contiguous and array.flags.owndata:
        return array
    out = np.array(array, copy=True, order="C")
    out.setflags(write=False)
    return out


def finite_array(value, name: str, *, dtype=float, ndim: int | None = None) -> np.ndarray:
    """``value`` as a finite array of ``dtype`` (and ``ndim`` dimensions, if given)."""
    try:
        arr = np.asarray(value, dtype=dtype)
    except (TypeError, ValueError) as exc:
        raise ModelError(f"{name}: expected numbers, got {value!r:.60}") from exc
    if ndim is not None and arr.ndim != ndim:
        raise ModelError(f"{name}: expected a {ndim}-D array, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ModelError(f"{name}: contains NaN or infinite entries")
    return arr


def square_matrix(value, name: str, n: int | None = None) -> np.ndarray:
    """A finite real square matrix, of size ``n`` if given."""
    arr = finite_array(value, name, ndim=2)
    if arr.shape[0] != arr.shape[1]:
        raise ModelError(f"{name}: expected a square matrix, got shape {arr.shape}")
    if n is not None and arr.shape[0] != n:
        raise ModelError(f"{name}: expected shape ({n}, {n}), got {arr.shape}")
    return arr


def symmetric(arr: np.ndarray, name: str, *, rtol: float = 1e-9) -> np.ndarray:
    """Check symmetry to ``rtol`` of the largest entry; return the exactly symmetrised matrix."""
    scale = np.max(np.abs(arr)) if arr.size else 0.0
    asym = np.max(np.abs(arr - arr.T)) if arr.size else 0.0
    if asym > rtol * max(scale, np.finfo(float).tiny):
        i, j = np.unravel_index(np.argmax(np.abs(arr - arr.T)), arr.shape)
        raise ModelError(
            f"{name}: not symmetric: {name}[{i},{j}] = {arr[i, j]:.6g} but {name}[{j},{i}] = {arr[j, i]:.6g}"
        )
    return 0.5 * (arr + arr.T)


def _min_eigenvalue(arr: np.ndarray) -> tuple[float, float]:
    eig = np.linalg.eigvalsh(arr)
    return float(eig[0]), float(max(np.max(np.abs(eig)), np.finfo(float).tiny))


def positive_definite(arr: np.ndarray, name: str) -> None:
    """Raise unless the symmetric matrix ``arr`` is positive definite."""
    try:
        np.linalg.cholesky(arr)
    except np.linalg.LinAlgError:
        lo, _ = _min_eigenvalue(arr)
        raise ModelError(f"{name}: must be positive definite, smallest eigenvalue is {lo:.6g}") from None


def positive_semidefinite(arr: np.ndarray, name: str, *, rtol: float = 1e-10) -> None:
    """Raise unless the symmetric matrix ``arr`` is positive semi-definite (to ``rtol`` of its norm).

    The test is a Cholesky factorization of ``arr + τI`` with ``τ = rtol·‖arr‖∞`` (≥ the largest
    eigenvalue's magnitude): a third of the cost of an eigenvalue solve, which matters for
    thousand-DOF assemblies.  Only a failing matrix pays for the eigenvalues named in the message.
    """
    if arr.size == 0:
        return
    tau = rtol * float(np.max(np.sum(np.abs(arr), axis=1)))
    if tau == 0.0:
        return  # the zero matrix
    try:
        np.linalg.cholesky(arr + tau * np.eye(arr.shape[0]))
    except np.linalg.LinAlgError:
        lo, scale = _min_eigenvalue(arr)
        raise ModelError(
            f"{name}: must be positive semi-definite, smallest eigenvalue is {lo:.6g} (largest {scale:.6g})"
        ) from None


def positive_scalar(value, name: str, unit: str = "") -> float:
    """A finite float > 0."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ModelError(f"{name}: expected a number > 0{' ' + unit if unit else ''}, got {value!r}") from None
    if not np.isfinite(x) or x <= 0.0:
        raise ModelError(f"{name}: expected a number > 0{' ' + unit if unit else ''}, got {value!r}")
    return x


def nonnegative_scalar(value, name: str, unit: str = "") -> float:
    """A finite float >= 0."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ModelError(f"{name}: expected a number >= 0{' ' + unit if unit else ''}, got {value!r}") from None
    if not np.isfinite(x) or x < 0.0:
        raise ModelError(f"{name}: expected a number >= 0{' ' + unit if unit else ''}, got {value!r}")
    return x


def increasing_grid(value, name: str) -> np.ndarray:
    """A finite, strictly increasing, non-empty 1-D grid."""
    arr = finite_array(value, name, ndim=1)
    if arr.size == 0:
        raise ModelError(f"{name}: must not be empty")
    bad = np.flatnonzero(np.diff(arr) <= 0)
    if bad.size:
        k = int(bad[0])
        raise ModelError(
            f"{name}: must be strictly increasing, but {name}[{k + 1}] = {arr[k + 1]:.6g} <= {name}[{k}] = {arr[k]:.6g}"
        )
    return arr


def is_sparse(value) -> bool:
    """True for a ``scipy.sparse`` matrix or array (without importing scipy.sparse when nothing is)."""
    sparse = sys.modules.get("scipy.sparse")
    return sparse is not None and bool(sparse.issparse(value))


def sparse_symmetric(value, name: str, n: int | None = None, *, rtol: float = 1e-9):
    """A finite, square (size ``n`` if given), symmetric sparse matrix as an exactly symmetric CSR array."""
    import scipy.sparse as sp

    mat = sp.csr_array(value, dtype=float)
    if mat.shape[0] != mat.shape[1]:
        raise ModelError(f"{name}: expected a square matrix, got shape {mat.shape}")
    if n is not None and mat.shape[0] != n:
        raise ModelError(f"{name}: expected shape ({n}, {n}), got {mat.shape}")
    if not np.all(np.isfinite(mat.data)):
        raise ModelError(f"{name}: contains NaN or infinite entries")
    scale = float(abs(mat).max()) if mat.nnz else 0.0
    asym = sp.coo_array(abs(mat - mat.T))
    if asym.nnz and float(asym.data.max()) > rtol * max(scale, np.finfo(float).tiny):
        k = int(np.argmax(asym.data))
        i, j = int(asym.row[k]), int(asym.col[k])
        raise ModelError(
            f"{name}: not symmetric: {name}[{i},{j}] = {mat[i, j]:.6g} but {name}[{j},{i}] = {mat[j, i]:.6g}"
        )
    out = ((mat + mat.T) * 0.5).tocsr()
    out.sort_indices()
    return out


def sparse_positive_definite(mat, name: str, *, semi: bool = False, rtol: float = 1e-10) -> None:
    """Raise unless the symmetric sparse ``mat`` is positive definite (``semi``: semi-definite to ``rtol``).

    The test is an LDLᵀ-like factorization by SuperLU with symmetric ordering and diagonal pivots only
    (``diag_pivot_thresh=0``): it exists with positive pivots exactly when the matrix is positive
    definite (Sylvester), for the cost of one sparse factorization.  Semi-definite: the same test of
    ``mat + τI``, ``τ = rtol·‖mat‖∞``, as :func:`positive_semidefinite`.
    """
    import scipy.sparse as sp
    from scipy.sparse.linalg import splu

    n = mat.shape[0]
    if n == 0:
        return
    tau = rtol * float(np.max(np.asarray(abs(mat).sum(axis=1)))) if semi else 0.0
    if semi and tau == 0.0:
        return  # the zero matrix
    diag = mat.diagonal()
    if np.any(diag + tau <= 0.0):
        k = int(np.argmin(diag))
        raise ModelError(
            f"{name}: must be positive {'semi-' if semi else ''}definite, but its diagonal entry "
            f"{name}[{k},{k}] = {diag[k]:.6g} is not positive"
        )
    shifted = (mat + tau * sp.identity(n, format="csr")).tocsc() if semi else sp.csc_array(mat)
    what = f"{name}: must be positive {'semi-' if semi else ''}definite"
    try:
        lu = splu(shifted, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0, options={"SymmetricMode": True})
    except RuntimeError:  # a zero pivot: singular, so not definite
        raise ModelError(f"{what}, but it is singular (a zero pivot in its factorization)") from None
    pivots = lu.U.diagonal()
    if not np.array_equal(lu.perm_r, lu.perm_c) or np.any(pivots <= 0.0):
        raise ModelError(
            f"{what}, but its factorization has {int(np.count_nonzero(pivots <= 0.0))} non-positive pivot(s)"
        )
