"""Craig–Bampton reduction of a finite-element body to interface DOFs plus fixed-interface modes.

R. R. Craig, M. C. C. Bampton, "Coupling of substructures for dynamic analyses", AIAA J. 6 (1968)
1313–1319.  Partition the DOFs into interface ``b`` (the nodes where joints and connectors attach)
and interior ``i``.  The full displacements are approximated by::

    q = T η,   T = [[ I,  0 ],      rows b      η = [q_b, p]
                    [ Ψ,  Φ ]]      rows i

* static (constraint) modes ``Ψ = −K_ii⁻¹ K_ib``: the interior's static response to a unit
  displacement of each interface DOF with the others held;
* fixed-interface normal modes ``Φ``: the ``n_modes`` lowest solutions of ``K_ii φ = ω² M_ii φ``,
  mass-normalised (``Φᵀ M_ii Φ = I``).

The reduced matrices are ``M_r = Tᵀ M T`` and ``K_r = Tᵀ K T = diag(K_bb − K_bi K_ii⁻¹ K_ib, Ω²)``:
the interface block of ``K_r`` is exactly the Guyan static condensation, so the reduced body has the
exact static stiffness at its interface, and its rigid-body motions are kept exactly (they are
static modes).  The first ``n_static`` reduced coordinates are the interface DOFs themselves (in
physical units, in the order of :attr:`CraigBampton.interface`), the next ``n_dynamic`` are modal
amplitudes.

The eigenproblem is solved as ``M_ii φ = μ K_ii φ`` with ``μ = 1/ω²`` (``K_ii`` is positive definite
once the interface is held; ``M_ii`` may be singular, e.g. massless rotations), densely with
``scipy.linalg.eigh``, or for large sparse models by shift-invert Lanczos (``scipy.sparse.linalg.eigsh``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from chatterlab import _validation as v
from chatterlab.errors import ModelError
from chatterlab.fe.model import DOF_NAMES, FEModel

__all__ = ["CraigBampton", "craig_bampton"]

Solver = Literal["auto", "dense", "sparse"]

#: Interior size above which a sparse-in-fact model is reduced with sparse LU and Lanczos.
SPARSE_THRESHOLD = 2000
# A pivot of K_ii below this fraction of its largest diagonal entry means K_ii is singular.
_SINGULAR_PIVOT = 1e-12


@dataclass(frozen=True, eq=False)
class CraigBampton:
    """A Craig–Bampton reduced body (result of :func:`craig_bampton`).

    Attributes
    ----------
    M, K : ndarray, shape (n_reduced, n_reduced)
        Reduced mass and stiffness, ``n_reduced = n_static + n_dynamic``.  ``K`` is block diagonal:
        the Guyan-condensed interface stiffness, then ``diag(ω_r²)``; the modal block of ``M`` is ``I``.
        Static block in the units of the full model's DOFs (kg and N/m, kg·m² and N·m/rad); modal
        block per unit modal mass (1 and rad²/s²).
    T : ndarray, shape (n_full, n_reduced)
        Transformation ``q_full = T @ q_reduced`` (rows in the order of the full model's ``dofs``);
        dimensionless in the static columns.
    interface : tuple of int
        Rows of the full model kept physically; reduced coordinate ``k < n_static`` is full row
        ``interface[k]`` (node by node as given, local DOFs ascending within a node).
    interface_dofs : tuple of (int, int)
        ``(node, local DOF)`` of each interface coordinate.
    interface_nodes : tuple of int
        The interface nodes, in the order given.
    n_static, n_dynamic : int
        Number of static (constraint) modes = interface DOFs, and of fixed-interface normal modes.
    fixed_interface_freq_hz : ndarray, shape (n_dynamic,)
        Natural frequencies of the body with its interface clamped, ascending, Hz.
    """

    M: np.ndarray
    K: np.ndarray
    T: np.ndarray
    interface: tuple[int, ...]
    interface_dofs: tuple[tuple[int, int], ...]
    interface_nodes: tuple[int, ...]
    n_static: int
    n_dynamic: int
    fixed_interface_freq_hz: np.ndarray

    @property
    def n_reduced(self) -> int:
        """Number of reduced coordinates, ``n_static + n_dynamic``."""
        return self.n_static + self.n_dynamic

    @property
    def labels(self) -> tuple[str, ...]:
        """Names of the reduced coordinates: ``"<node>:<dof>"`` (e.g. ``"7:uz"``), then ``"mode<r>"``."""
        return tuple(f"{node}:{DOF_NAMES[dof]}" for node, dof in self.interface_dofs) + tuple(
            f"mode{r + 1}" for r in range(self.n_dynamic)
        )

    def damping(self, zeta) -> np.ndarray:
        """Modal damping ``D_r`` (n_reduced × n_reduced) from damping ratios of the fixed-interface modes.

        ``D_r = diag(0, …, 0, 2 ζ_r ω_r)``: the paper's damping ratio ``b_ri`` (Table II) applied to
        each normal mode; the static modes carry no damping of their own (the joints and connectors
        attached at the interface do).  ``zeta`` is a scalar or shape (n_dynamic,), fraction of critical.

        Parameters
        ----------
        zeta : float or array_like, shape (n_dynamic,)
            Damping ratios of the fixed-interface modes (fraction of critical).
        """
        z = np.broadcast_to(v.finite_array(zeta, "zeta"), (self.n_dynamic,))
        if np.any(z < 0):
            raise ModelError(f"zeta: damping ratios must be >= 0, got {np.unique(z).tolist()}")
        D = np.zeros((self.n_reduced, self.n_reduced))
        omega = 2.0 * np.pi * self.fixed_interface_freq_hz
        D[self.n_static :, self.n_static :] = np.diag(2.0 * z * omega)
        return D

    def to_dict(self) -> dict:
        """A JSON-ready summary: what was kept, in order, and the fixed-interface frequencies (Hz)."""
        return {
            "description": self.describe(),
            "n_static": self.n_static,
            "n_dynamic": self.n_dynamic,
            "interface_dofs": [list(pair) for pair in self.interface_dofs],
            "fixed_interface_freq_hz": self.fixed_interface_freq_hz.tolist(),
        }

    def describe(self) -> str:
        """What was kept, in order, e.g. ``"12 interface DOFs (nodes 1, 7 × 6) + 8 fixed-interface modes (312–4180 Hz)"``."""
        per_node = {node: 0 for node in self.interface_nodes}
        for node, _ in self.interface_dofs:
            per_node[node] += 1
        counts = set(per_node.values())
        if not per_node:
            static = "0 interface DOFs"
        elif len(counts) == 1:
            static = f"{self.n_static} interface DOFs (node{'s' if len(per_node) > 1 else ''} {', '.join(map(str, per_node))} × {counts.pop()})"
        else:
            static = f"{self.n_static} interface DOFs (nodes {', '.join(f'{n} × {c}' for n, c in per_node.items())})"
        if self.n_dynamic == 0:
            return f"{static} + 0 fixed-interface modes"
        f = self.fixed_interface_freq_hz
        span = f"{f[0]:.4g} Hz" if self.n_dynamic == 1 else f"{f[0]:.4g}–{f[-1]:.4g} Hz"
        return f"{static} + {self.n_dynamic} fixed-interface mode{'s' if self.n_dynamic > 1 else ''} ({span})"


def craig_bampton(
    model: FEModel,
    interface_nodes: Sequence[int],
    n_modes: int,
    *,
    solver: Solver = "auto",
) -> CraigBampton:
    """Reduce ``model`` to all DOFs of ``interface_nodes`` plus ``n_modes`` fixed-interface modes.

    Parameters
    ----------
    model : FEModel
        The full body.
    interface_nodes : sequence of int
        Nodes kept physically (all their DOFs), in this order; unique.  May be empty (then the
        model must be grounded and the result is its lowest ``n_modes`` normal modes).
    n_modes : int
        Number of fixed-interface normal modes, ``0 <= n_modes <= n_interior``.
    solver : {"auto", "dense", "sparse"}
        ``"auto"``: sparse factorisation and Lanczos when there are more than
        :data:`SPARSE_THRESHOLD` interior DOFs and ``K`` is sparse in fact (under 5 % non-zeros,
        whether stored dense or sparse), dense LAPACK otherwise.

    Raises
    ------
    ModelError
        Unknown or repeated interface nodes, ``n_modes`` out of range, an interior that is not held
        by the interface (singular ``K_ii``: a free part or a mechanism), or modes without mass.
    """
    if not isinstance(model, FEModel):
        raise ModelError(f"model: expected a chatterlab.fe.FEModel, got {type(model).__name__}")
    nodes = [int(n) for n in interface_nodes]
    repeated = sorted({n for n in nodes if nodes.count(n) > 1})
    if repeated:
        raise ModelError(f"interface_nodes: node(s) {repeated} given more than once")
    boundary: list[int] = []
    for node in nodes:
        try:
            boundary.extend(model.node_dofs(node))
        except ModelError as exc:
            raise ModelError(f"interface_nodes: {exc}") from None
    interior = np.setdiff1d(np.arange(model.n_dof), boundary)
    n_interior = interior.size
    if int(n_modes) != n_modes or not 0 <= n_modes <= n_interior:
        raise ModelError(f"n_modes: expected an integer in 0..{n_interior} (the interior DOFs), got {n_modes!r}")
    n_modes = int(n_modes)
    if solver not in ("auto", "dense", "sparse"):
        raise ModelError(f"solver: expected 'auto', 'dense' or 'sparse', got {solver!r}")
    b = np.asarray(boundary, dtype=int)
    use_sparse = solver == "sparse" or (solver == "auto" and n_interior > SPARSE_THRESHOLD and _is_sparse_enough(model))
    if n_interior == 0:
        psi, phi, omega2 = np.zeros((0, b.size)), np.zeros((0, 0)), np.zeros(0)
        M_full, K_full = model.dense()
    elif use_sparse and n_modes < n_interior - 1:  # Lanczos (eigsh) needs fewer modes than n - 1
        M_full, K_full = sp.csr_array(model.M), sp.csr_array(model.K)  # no copy if already CSR
        psi, phi, omega2 = _interior_sparse(M_full, K_full, b, interior, n_modes)
    else:
        M_full, K_full = model.dense()
        psi, phi, omega2 = _interior_dense(M_full, K_full, b, interior, n_modes)

    nb, n_red = b.size, b.size + n_modes
    T = np.zeros((model.n_dof, n_red))
    T[b, np.arange(nb)] = 1.0
    T[interior, :nb] = psi
    T[interior, nb:] = phi

    # Interior blocks stay sparse for sparse models: only products with Ψ and Φ are formed densely.
    M_bb, K_bb = _dense(_block(M_full, b, b)), _dense(_block(K_full, b, b))
    M_bi, K_bi, M_ii = _block(M_full, b, interior), _block(K_full, b, interior), _block(M_full, interior, interior)
    M_ii_psi = M_ii @ psi
    M_red = np.zeros((n_red, n_red))
    M_red[:nb, :nb] = M_bb + M_bi @ psi + (M_bi @ psi).T + psi.T @ M_ii_psi
    M_red[:nb, nb:] = M_bi @ phi + M_ii_psi.T @ phi
    M_red[nb:, :nb] = M_red[:nb, nb:].T
    M_red[nb:, nb:] = np.eye(n_modes)
    K_red = np.zeros((n_red, n_red))
    K_red[:nb, :nb] = K_bb + K_bi @ psi
    K_red[nb:, nb:] = np.diag(omega2)
    M_red = 0.5 * (M_red + M_red.T)
    K_red = 0.5 * (K_red + K_red.T)
    return CraigBampton(
        M=v.as_readonly(M_red),
        K=v.as_readonly(K_red),
        T=v.as_readonly(T),
        interface=tuple(int(r) for r in b),
        interface_dofs=tuple(model.dofs[r] for r in b),
        interface_nodes=tuple(nodes),
        n_static=nb,
        n_dynamic=n_modes,
        fixed_interface_freq_hz=v.as_readonly(np.sqrt(omega2) / (2.0 * np.pi)),
    )


def _is_sparse_enough(model: FEModel) -> bool:
    """True when ``K`` has under 5 % non-zeros, as assembled FE matrices do (dense input included)."""
    nnz = np.count_nonzero(model.K) if isinstance(model.K, np.ndarray) else model.K.nnz
    return bool(nnz < 0.05 * model.n_dof**2)


def _block(matrix, rows: np.ndarray, cols: np.ndarray):
    """Sub-matrix ``matrix[rows][:, cols]``, sparse (CSR) for a sparse matrix, dense otherwise."""
    if sp.issparse(matrix):
        return matrix[rows][:, cols]
    return matrix[np.ix_(rows, cols)]


def _dense(block) -> np.ndarray:
    return block.toarray() if sp.issparse(block) else np.asarray(block)


def _singular_interior(pivots: np.ndarray, diag: np.ndarray) -> ModelError | None:
    """An error if the smallest elimination pivot (``L_kk²`` of Cholesky, ``|U_kk|`` of LU) shows
    ``K_ii`` singular relative to its largest diagonal entry, else None."""
    scale = float(np.max(np.abs(diag))) if diag.size else 0.0
    if scale == 0.0 or float(np.min(pivots)) <= _SINGULAR_PIVOT * scale:
        return ModelError(
            "craig_bampton: the interior stiffness K_ii is singular — with the interface nodes held, part of "
            "the body can still move freely (rigid-body motion or a mechanism); add interface nodes"
        )
    return None


def _mass_normalised(mu: np.ndarray, vectors: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """From ``M φ = μ K φ`` with ``φᵀKφ = 1``: ascending ``ω² = 1/μ`` and ``φ/√μ`` (``φᵀMφ = 1``)."""
    order = np.argsort(mu)[::-1]
    mu, vectors = mu[order], vectors[:, order]
    if mu.size and mu[-1] <= 1e-14 * max(float(mu[0]), np.finfo(float).tiny):
        raise ModelError(
            f"n_modes: only {int(np.sum(mu > 1e-14 * mu[0]))} of the requested {mu.size} fixed-interface modes "
            "have mass (the rest have infinite frequency); request fewer modes"
        )
    return 1.0 / mu, vectors / np.sqrt(mu)


def _interior_dense(M, K, b, interior, n_modes):
    """Static modes Ψ, normal modes Φ and ω² of the interior, dense LAPACK path."""
    K_ii = K[np.ix_(interior, interior)]
    M_ii = M[np.ix_(interior, interior)]
    try:
        factor = sla.cho_factor(K_ii, lower=True)
    except np.linalg.LinAlgError:
        raise _singular_interior(np.zeros(1), np.diag(K_ii)) from None
    error = _singular_interior(np.diag(factor[0]) ** 2, np.diag(K_ii))
    if error is not None:
        raise error
    psi = -sla.cho_solve(factor, K[np.ix_(interior, b)])
    if n_modes == 0:
        return psi, np.zeros((interior.size, 0)), np.zeros(0)
    n = interior.size
    mu, vectors = sla.eigh(M_ii, K_ii, subset_by_index=[n - n_modes, n - 1])
    omega2, phi = _mass_normalised(mu, vectors)
    return psi, phi, omega2


def _interior_sparse(M, K, b, interior, n_modes):
    """Static modes Ψ, normal modes Φ and ω² of the interior, sparse LU and shift-invert Lanczos."""
    K_ii = sp.csc_array(K[interior][:, interior])
    M_ii = sp.csc_array(M[interior][:, interior])
    try:
        lu = spla.splu(K_ii)
    except RuntimeError:
        raise _singular_interior(np.zeros(1), K_ii.diagonal()) from None
    error = _singular_interior(np.abs(lu.U.diagonal()), K_ii.diagonal())
    if error is not None:
        raise error
    psi = -lu.solve(K[interior][:, b].toarray())
    if n_modes == 0:
        return psi, np.zeros((interior.size, 0)), np.zeros(0)
    op_inv = spla.LinearOperator(K_ii.shape, matvec=lu.solve, dtype=float)
    omega2, phi = spla.eigsh(K_ii, k=n_modes, M=M_ii, sigma=0.0, which="LM", OPinv=op_inv)
    order = np.argsort(omega2)
    omega2, phi = omega2[order], phi[:, order]
    # eigsh normalises φᵀ M φ = 1 already; a non-positive ω² means a massless or singular pencil.
    if np.any(omega2 <= 0):
        raise ModelError("craig_bampton: the sparse eigen-solution returned non-positive ω²; try solver='dense'")
    return psi, phi, omega2
