"""The roots in band of a large (sparse) structure by shift-invert Arnoldi (ARPACK), for
:mod:`chatterlab.dynamics.band_limited`.

:class:`Operators` (a structure: the sparse LU of ``K``, or of ``K + s₀D + s₀²M`` just off the zero
roots of a free one, :mod:`chatterlab.dynamics._rigid`) and :class:`BorderedOperators` (a structure
with feed drives: the static bordered matrix) apply ``(A − s₀I)⁻¹`` of the first-order form;
:func:`arnoldi_roots` asks ARPACK for more roots until every one in band has been found.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from chatterlab.dynamics import _rigid
from chatterlab.dynamics.bordered import BorderedStructure
from chatterlab.dynamics.structure import Structure
from chatterlab.errors import ModelError

# An imaginary part below this fraction of |λ| is a real (over-damped) root.
_REAL_ROOT_TOL = 1e-9
# ARPACK's relative tolerance on the eigenvalues 1/λ: an FRF error ~tol/ζ at a resonance.
_ARNOLDI_TOL = 1e-13
# A root this much smaller than the largest found is a rigid-body (zero) root of a singular K.
_RIGID_TOL = 1e-7


def _free_structure() -> ModelError:
    return ModelError(
        "K: singular (a free rigid-body motion); the band-limited path needs a supported structure — "
        "support it, or use method='dense'"
    )


class Operators:
    """Sparse M, D, K in CSC form and the LU factors of ``K + s₀D + s₀²M`` (shared by the Arnoldi and
    the residual vectors): ``s₀ = 0`` for a supported structure, a small real ``s₀ > 0`` off the zero
    roots of a free one (:mod:`chatterlab.dynamics._rigid`)."""

    n_border = 0  # no states besides [q, q']

    def __init__(self, structure: Structure, shift: float = 0.0) -> None:
        import scipy.sparse as sp
        from scipy.sparse.linalg import splu

        self.M, self.D, self.K = (sp.csc_array(mat) for mat in (structure.M, structure.D, structure.K))
        self.n = structure.n_dof
        self.n_states = 2 * self.n
        self.dofs = structure.dofs
        self.shift = shift
        self.zero_bound = 0.0  # |λ| of a rigid root at most (rad/s): none without the shift
        self.elastic = np.zeros(0)  # lowest elastic undamped frequencies (rad/s), found about a shift
        try:
            self.K_lu = splu((self.K + shift * self.D + shift**2 * self.M).tocsc())
        except RuntimeError:
            raise Singular() from None
        if not np.all(np.isfinite(self.K_lu.solve(np.ones(self.n)))):
            raise Singular()

    @classmethod
    def of(cls, structure: Structure, omega_cut: float | None, *, n_lowest: int = 1, free: bool = False) -> Operators:
        """The operators about ``s₀ = 0``, or where ``K`` is singular (``free``: known to be, from a
        first try) about the shift of :func:`_rigid.free_shift`, from the lowest elastic undamped
        frequencies found about the rounding bound (any shift off zero factorises)."""
        if not free:
            try:
                return cls(structure)
            except Singular:
                pass
        import scipy.sparse as sp

        omega_max = _rigid.highest_omega(sp.csc_array(structure.M), sp.csc_array(structure.K))
        bound = _rigid.RIGID_TOL * omega_max
        probe = cls(structure, _rigid.free_shift(omega_max, None, None))
        elastic = probe.undamped_omegas(min(structure.n_dof - 2, 2 * n_lowest + 12))
        elastic = elastic[elastic > bound]
        ops = cls(structure, _rigid.free_shift(omega_max, elastic[0] if elastic.size else None, omega_cut))
        ops.zero_bound, ops.elastic = bound, elastic
        return ops

    def undamped_omegas(self, count: int) -> np.ndarray:
        """The ``count`` lowest undamped frequencies ``√eig(K, M)`` (rad/s, ascending; rigid ones ~0) by
        Lanczos on ``(K + s₀²M)⁻¹M``: about ``s₀ > 0``, where a static deflection is all rigid motion."""
        from scipy.sparse.linalg import LinearOperator, eigsh, splu

        undamped = splu((self.K + self.shift**2 * self.M).tocsc())
        inverse = LinearOperator((self.n, self.n), matvec=undamped.solve, dtype=float)
        start = np.random.default_rng(0).standard_normal(self.n)  # reproducible, as in roots
        theta = eigsh(
            self.K,
            k=count,
            M=self.M,
            sigma=-(self.shift**2),
            OPinv=inverse,
            v0=start,
            tol=1e-6,
            return_eigenvectors=False,
        )
        return np.sort(np.sqrt(np.clip(theta, 0.0, None)))

    def undamped_count(self, omega: float) -> int | None:
        """Undamped modes below ω (rad/s): the negative pivots of ``K − ω²M`` (Sylvester), or None.

        SuperLU with symmetric ordering and diagonal pivots only factors ``LDLᵀ``-like; where it
        breaks down or pivots off the diagonal, the count is unknown (None).
        """
        from scipy.sparse.linalg import splu

        try:
            lu = splu(
                (self.K - omega**2 * self.M).tocsc(),
                permc_spec="MMD_AT_PLUS_A",
                diag_pivot_thresh=0.0,
                options={"SymmetricMode": True},
            )
        except RuntimeError:
            return None
        if not np.array_equal(lu.perm_r, lu.perm_c):
            return None
        return int(np.count_nonzero(lu.U.diagonal() < 0.0))

    def solve_K(self, rhs: np.ndarray) -> np.ndarray:
        """``(K + s₀D + s₀²M)⁻¹ rhs``: the static flexibility (``s₀ = 0``), or the flexibility at ``s₀``."""
        return self.K_lu.solve(np.ascontiguousarray(rhs))

    def inverse_state_matrix(self, x: np.ndarray, scale: float) -> np.ndarray:
        """``(A − s₀I)⁻¹x`` of ``A = [[0, s I], [-M⁻¹K/s, -M⁻¹D]]`` (``x = [q, q'/s]``, ``s = scale``):
        ``y₁ = −(K + s₀D + s₀²M)⁻¹((D + s₀M) x₁ + s M x₂)``, ``y₂ = (x₁ + s₀y₁)/s``; eigenvalues ``1/(λ − s₀)``."""
        x1, x2 = x[: self.n], x[self.n :]
        s0 = self.shift
        rhs = self.D @ x1 + scale * (self.M @ x2)
        if not s0:  # a supported structure: s = 0 exactly
            return np.concatenate([-self.solve_K(rhs), x1 / scale])
        y1 = -self.solve_K(rhs + s0 * (self.M @ x1))
        return np.concatenate([y1, (x1 + s0 * y1) / scale])

    def root_scale(self, n_lowest: int) -> float:
        """:func:`_root_scale` about ``s₀ = 0``; about a shift (a static deflection is all rigid motion
        there) the ``n_lowest``-th elastic undamped frequency found by :meth:`of`, rad/s."""
        if not self.shift:
            return _root_scale(self, n_lowest)
        return float(self.elastic[min(n_lowest, self.elastic.size) - 1]) if self.elastic.size else self.shift

    def free(self) -> ModelError:
        return _free_structure()


class Singular(Exception):
    """``K`` cannot be factorised, or its LU gives a root at rounding level: shift off zero."""


class BorderedOperators:
    """Shift-invert at ``s = 0`` of a bordered structure ``E x' = A x`` (``x = [q, q', z]``).

    ``A y = w`` needs ``y_v = w_q`` and one solve with the sparse LU of the static bordered matrix
    ``[[-K, F_z], [G_q, A_z]]`` for ``[y_q, y_z]``: non-singular when the coupled system has no
    zero root, whether or not ``K`` is (a feed axis held by its position loop only).
    """

    shift = 0.0  # about s = 0 only: a zero root of the coupled system is refused (free())
    zero_bound = 0.0

    def __init__(self, system: BorderedStructure) -> None:
        import scipy.sparse as sp
        from scipy.sparse.linalg import splu

        s = system.structure
        self.M, self.D, self.K = (sp.csc_array(mat) for mat in (s.M, s.D, s.K))
        self.n = s.n_dof
        self.n_border = len(system.border_states)
        self.n_states = system.n_states
        self.G_v = system.G_v
        static = sp.block_array([[-self.K, system.F_z], [system.G_q, sp.csc_array(system.A_z)]], format="csc")
        try:
            self.static_lu = splu(static)
        except RuntimeError:
            raise self.free() from None
        if not np.all(np.isfinite(self.static_lu.solve(np.ones(self.n + self.n_border)))):
            raise self.free()

    undamped_count = Operators.undamped_count

    def free(self) -> ModelError:
        return ModelError(
            "couple: the structure with its drives has a zero root (a free rigid-body motion, or a feed axis "
            "without a closed position loop); the band-limited path needs every motion held — support it"
        )

    def inverse_state_matrix(self, x: np.ndarray, scale: float) -> np.ndarray:
        """``S⁻¹A⁻¹E S x`` with ``S = diag(I, scale·I, I)`` (the velocity part scaled as in :func:`arnoldi_roots`)."""
        n = self.n
        y_v = x[:n]  # A y = E S x: the first block row gives y_v = x_q
        rhs = np.concatenate([scale * (self.M @ x[n : 2 * n]) + self.D @ y_v, x[2 * n :] - self.G_v @ y_v])
        y = self.static_lu.solve(rhs)
        return np.concatenate([y[:n], y_v / scale, y[n:]])

    def root_scale(self, n_lowest: int) -> float:
        """As :func:`_root_scale`, from the coupled static deflection ``u`` under ``M·1``:
        ``ω² ≈ 1ᵀMu / uᵀMu`` (the Rayleigh quotient with the coupled static stiffness)."""
        load = self.M @ np.ones(self.n)
        u = self.static_lu.solve(np.concatenate([-load, np.zeros(self.n_border)]))[: self.n]
        omega = float(np.sqrt(abs(load @ u) / max(abs(u @ (self.M @ u)), np.finfo(float).tiny)))
        return n_lowest * omega if np.isfinite(omega) and omega > 0.0 else 1.0

    def static_moments(self, system: BorderedStructure, count: int) -> list[np.ndarray]:
        """Displacement parts of ``(A⁻¹E)^k A⁻¹B``, k < count, shape (n_dof, n_inputs) each: the
        first terms of ``(sE − A)⁻¹B`` about ``s = 0`` (residual flexibility of the coupled system)."""
        B = np.vstack([system.B_q.toarray(), system.B_z])  # type: ignore[attr-defined]
        y = self.static_lu.solve(B)
        x = np.vstack([y[: self.n], np.zeros((self.n, B.shape[1])), y[self.n :]])
        out = [x[: self.n]]
        for _ in range(count - 1):
            x = np.column_stack([self.inverse_state_matrix(col, 1.0) for col in x.T])
            out.append(x[: self.n])
        return out


def _first_count(ops: Operators, omega_cut: float | None, n_lowest: int) -> int:
    """Roots to ask ARPACK for: two per undamped mode below the cut (a pair, or a slow and a fast
    over-damped root) and a margin for the dampers' slow roots; ``2 n_lowest + 8`` without a cut."""
    count = ops.undamped_count(omega_cut) if omega_cut is not None else None
    return (2 * count + 16 if count is not None else 2 * n_lowest + 8) + ops.n_border


def _root_scale(ops: Operators, n_lowest: int) -> float:
    """A frequency of the order of the lowest ``n_lowest`` roots, rad/s, without a band given.

    ``n_lowest`` × the Rayleigh quotient ``√(uᵀKu / uᵀMu)`` of the static deflection ``u = K⁻¹M·1``
    under a uniform acceleration (about the lowest natural frequency): between a beam's ``n²`` and a
    solid's ``n^(2/3)`` growth of the n-th mode, and only its order matters.
    """
    u = ops.solve_K(ops.M @ np.ones(ops.n))
    omega = float(np.sqrt(abs(u @ (ops.K @ u)) / max(abs(u @ (ops.M @ u)), np.finfo(float).tiny)))
    return n_lowest * omega if np.isfinite(omega) and omega > 0.0 else 1.0


class Roots(NamedTuple):
    """Roots in band of :func:`arnoldi_roots`: ``lam`` (Im ≥ 0, ascending by |λ|, rad/s, rigid roots left
    out), their first-order vectors ``x = [q, q'/scale, ...]`` (n_states, n_roots), the band's top
    ``omega_cut`` (rad/s), the number of rigid-body (zero) roots and their displacement shapes
    (n_dof, n_rigid)."""

    lam: np.ndarray
    vectors: np.ndarray
    omega_cut: float
    n_rigid: int
    rigid_shapes: np.ndarray


def structure_roots(
    structure: Structure, omega_cut: float | None, n_lowest: int, cutoff: float
) -> tuple[Operators, Roots]:
    """The operators of ``structure`` and its roots in band; a numerically singular ``K`` (a root at
    rounding level about ``s₀ = 0``) is factorised again off zero (:mod:`chatterlab.dynamics._rigid`)."""
    ops = Operators.of(structure, omega_cut, n_lowest=n_lowest)
    try:
        return ops, arnoldi_roots(ops, omega_cut, n_lowest, cutoff)
    except Singular:
        ops = Operators.of(structure, omega_cut, n_lowest=n_lowest, free=True)
        return ops, arnoldi_roots(ops, omega_cut, n_lowest, cutoff)


def arnoldi_roots(ops, omega_cut: float | None, n_lowest: int, cutoff: float) -> Roots:
    """Roots with ``|λ| ≤ omega_cut`` and their vectors; ``omega_cut=None``: ``cutoff`` × the ``n_lowest``-th mode.

    ``ops``: :class:`Operators` of a structure or :class:`BorderedOperators`.  ARPACK returns the
    k largest ``|1/(λ − s₀)|``; k grows until one root lies beyond ``|λ − s₀| = omega_cut + s₀``, so
    that every root with ``|λ| ≤ omega_cut`` has been found.  Raises :class:`Singular` for a root at
    rounding level about ``s₀ = 0`` of a structure (a numerically singular ``K``).
    """
    from scipy.sparse.linalg import ArpackError, LinearOperator, eigs

    n = ops.n_states
    s0, bound = ops.shift, ops.zero_bound
    # x = [q, q'/scale]: both halves of one order, else ARPACK stalls short of its tolerance (seconds
    # to minutes at 10³ DOFs with scale 1 rad/s for roots at 10⁴ rad/s)
    scale = omega_cut if omega_cut else ops.root_scale(n_lowest)

    def inverse_state_matrix(x: np.ndarray) -> np.ndarray:
        return ops.inverse_state_matrix(x, scale)

    operator = LinearOperator((n, n), matvec=inverse_state_matrix, dtype=float)
    k = min(_first_count(ops, omega_cut, n_lowest), n - 2)
    start = np.random.default_rng(0).standard_normal(n)  # ARPACK's own start is random: be reproducible
    while True:
        try:
            nu, X = eigs(operator, k=k, which="LM", ncv=min(n, max(2 * k + 1, 40)), v0=start, tol=_ARNOLDI_TOL)
        except ArpackError:  # the LU of a numerically singular K about s₀ = 0 gives ARPACK no shifts
            if s0 == 0.0 and isinstance(ops, Operators):
                raise Singular() from None
            raise ModelError(
                f"band-limited modes: ARPACK did not converge for {k} roots; use method='dense' or a narrower band"
            ) from None
        lam = s0 + 1.0 / nu
        if omega_cut is None:  # the band of the lowest n_lowest oscillating modes
            osc = np.sort(np.abs(lam[(lam.imag > _REAL_ROOT_TOL * np.abs(lam)) & (np.abs(lam) > bound)]))
            if osc.size >= n_lowest:
                omega_cut = cutoff * float(osc[n_lowest - 1]) * (1.0 + 1e-9)
        if omega_cut is not None and (np.max(np.abs(lam - s0)) > omega_cut + s0 or k >= n - 2):
            break
        if k >= n - 2:
            omega_cut = float(np.max(np.abs(lam)))
            break
        k = min(max(_first_count(ops, omega_cut, n_lowest), int(1.5 * k) + 10), n - 2)
    rigid = np.zeros(lam.shape, dtype=bool)
    if s0 > 0.0:
        rigid = _rigid.rigid_mask(lam, X[: ops.n], ops.M, ops.K, bound)
    elif np.min(np.abs(lam)) <= _RIGID_TOL * np.max(np.abs(lam)):  # K⁻¹ of a numerically singular K
        if isinstance(ops, Operators):
            raise Singular()
        raise ops.free()
    rigid_shapes = X[: ops.n, rigid]
    keep = ~rigid & (np.abs(lam) <= omega_cut) & (lam.imag >= -_REAL_ROOT_TOL * np.abs(lam))
    lam, phi = lam[keep], X[:, keep]
    real = np.abs(lam.imag) <= _REAL_ROOT_TOL * np.abs(lam)
    lam = np.where(real, lam.real, lam)
    order = np.argsort(np.abs(lam))
    return Roots(lam[order], phi[:, order], float(omega_cut), int(np.count_nonzero(rigid)), rigid_shapes)
