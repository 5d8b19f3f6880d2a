"""The one place where physical inputs are checked.

Each function takes the value and the *name* under which the user passed it, and raises a
:class:`~chatterlab.errors.ModelError` naming that argument and what was expected.  Everything
downstream trusts validated objects.
"""

from __future__ import annotations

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
]


def as_readonly(array: np.ndarray) -> np.ndarray:
    """Return a C-contiguous copy of ``array`` that cannot be written to."""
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
