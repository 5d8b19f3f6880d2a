"""First-order eigen-decomposition shared by :func:`modes` and the modal FRF path.

For a :class:`Structure` the quadratic problem ``(λ²M + λD + K)φ = 0`` (eq. 23) is linearized in
mass-normalised coordinates ``p = Lᵀq`` (``M = L Lᵀ``)::

    x = [p, p'],   A = [[0, I], [-K̃, -D̃]],   K̃ = L⁻¹ K L⁻ᵀ,   D̃ = L⁻¹ D L⁻ᵀ.

Working with K̃ and D̃ instead of M⁻¹K keeps the matrix well scaled, so that eigenvalues stay
accurate when some dampers are hundreds of times critical (LAPACK's ``geev`` also balances).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from chatterlab._lazy import lazy_module
from chatterlab._threads import small_blas
from chatterlab.dynamics.statespace import StateSpace
from chatterlab.dynamics.structure import Structure

linalg = lazy_module("scipy.linalg")  # imported at first use (chatterlab._lazy)


@dataclass(frozen=True, eq=False)
class FirstOrder:
    """``x' = A x + B u``, ``y = C x`` of a system, with the map from eigenvectors to DOFs."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    to_coordinates: np.ndarray  # (n_coords, n_states): eigenvector -> DOFs (Structure) or outputs


def first_order(system: Structure | StateSpace, Pin: np.ndarray | None, Pout: np.ndarray | None) -> FirstOrder:
    """First-order form of ``system``; ``Pin``/``Pout`` select forces/displacements of a Structure.

    For a StateSpace, ``Pin`` and ``Pout`` are index arrays of inputs and outputs (or None: all).
    """
    with small_blas(state_count(system)):
        return _first_order(system, Pin, Pout)


def state_count(system: Structure | StateSpace) -> int:
    """Dimension of the first-order form: 2·n_dof of a Structure, n_states of a StateSpace."""
    return 2 * system.n_dof if isinstance(system, Structure) else system.n_states


def _first_order(system: Structure | StateSpace, Pin: np.ndarray | None, Pout: np.ndarray | None) -> FirstOrder:
    if isinstance(system, Structure):
        n = system.n_dof
        L = np.linalg.cholesky(system.M)
        Linv = linalg.solve_triangular(L, np.eye(n), lower=True)
        Kt = Linv @ system.K @ Linv.T
        Dt = Linv @ system.D @ Linv.T
        A = np.block([[np.zeros((n, n)), np.eye(n)], [-0.5 * (Kt + Kt.T), -0.5 * (Dt + Dt.T)]])
        Pin = np.zeros((0, n)) if Pin is None else Pin
        Pout = np.zeros((0, n)) if Pout is None else Pout
        B = np.vstack([np.zeros((n, Pin.shape[0])), Linv @ Pin.T])
        C = np.hstack([Pout @ Linv.T, np.zeros((Pout.shape[0], n))])
        to_q = np.hstack([Linv.T, np.zeros((n, n))])
        return FirstOrder(A, B, C, np.zeros((Pout.shape[0], Pin.shape[0])), to_q)
    ii = slice(None) if Pin is None else Pin
    oo = slice(None) if Pout is None else Pout
    return FirstOrder(
        np.asarray(system.A),
        np.asarray(system.B)[:, ii],
        np.asarray(system.C)[oo, :],
        np.asarray(system.D)[oo][:, ii],
        np.asarray(system.C),
    )


def eig(A: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Eigenvalues (n,) and right eigenvectors (n, n) of the real matrix A (balanced LAPACK geev)."""
    with small_blas(A.shape[0]):
        lam, V = linalg.eig(A, check_finite=False)
    return lam, V
