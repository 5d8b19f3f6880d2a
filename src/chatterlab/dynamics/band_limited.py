"""Band-limited modal model of a large (sparse) structure: the modes in band plus residual flexibility.

The dense paths of :func:`~chatterlab.dynamics.modes` and :func:`~chatterlab.dynamics.frf` solve the
full ``2n × 2n`` first-order eigenproblem, O(n³): 66 s at n = 2,000.  Above
:data:`BAND_LIMITED_MIN_DOF` DOFs (or with ``method="band"``) they use this model instead, whose cost
follows the modes in the frequency band of interest, ``0 … f_max``:

1. **Modes in band.**  The roots of ``(λ²M + λD + K)φ = 0`` with ``|λ| ≤ ω_c = mode_cutoff · 2π f_max``,
   by shift-invert Arnoldi (ARPACK, :func:`scipy.sparse.linalg.eigs`) on the first-order form
   ``x = [q, q'/ω_c]`` about ``s = 0``: the operator ``x ↦ A⁻¹x`` costs one solve with the sparse LU
   of ``K`` and a product with ``D`` and ``M``.  These are the exact complex modes for any damping —
   non-proportional, dampers of hundreds × critical (their fast over-damped roots fall out of band,
   their slow ones inside).  A projection on undamped modes (Lanczos on ``K, M``) would not do: a
   heavy damper couples the undamped modes, and its slow real roots are no undamped mode at all.
2. **Residual flexibility.**  The modes left out still respond quasi-statically below their
   frequency.  Their static part ``K⁻¹ − Σ_in-band (−R_k/λ_k)`` is kept by adding the *residual
   vectors* ``K⁻¹Pᵀ``, ``K⁻¹DK⁻¹Pᵀ``, ``K⁻¹MK⁻¹Pᵀ`` of the ports ``P`` (the first terms of the
   expansion of ``(s²M + sD + K)⁻¹`` about ``s = 0``) to the basis.
3. **Reduced structure.**  ``M, D, K`` are projected on an orthonormal basis ``Q`` of
   ``[Re φ_k, Im φ_k, residual vectors]`` (Rayleigh–Ritz): an exact eigenpair whose vector lies in
   the span is an eigenpair of the projected problem, and with ``K⁻¹Pᵀ`` in the span the projected
   static receptance is ``P K⁻¹ Pᵀ`` exactly — the static correction, with its first two dynamic
   moments matched as well.  The result is a small :class:`~chatterlab.dynamics.Structure` (a
   hundred DOFs) that every dense algorithm of the package handles at once.
4. **Accuracy.**  Direct sparse solves of ``(K − ω²M + jωD) X = Pᵀ`` at the ends of the requested
   frequencies and at a few resonances in band measure the error reached
   (:class:`BandAccuracy`, reported on the FRF): the truncation error grows towards the top of the
   band, the error of the roots is largest at their resonances.

A free structure (``K`` singular: a feed axis held only by its drive, a free-free body) is expanded
about a real ``s₀`` slightly off its zero roots instead of ``s = 0`` (:mod:`chatterlab.dynamics._rigid`):
its rigid-body roots are counted as on the dense path and their shapes enter the basis; it has no
static flexibility, so an FRF at 0 Hz that sees a free motion is refused.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Generic, NamedTuple, TypeGuard, TypeVar, overload

import numpy as np

from chatterlab import _repr
from chatterlab import _validation as v
from chatterlab.dynamics import _rigid
from chatterlab.dynamics.bordered import BorderedStructure
from chatterlab.dynamics.statespace import StateSpace
from chatterlab.dynamics.structure import Point, Structure
from chatterlab.errors import ModelError

__all__ = [
    "BAND_LIMITED_MIN_DOF",
    "DEFAULT_BAND_MODES",
    "DEFAULT_MODE_CUTOFF",
    "ROUNDING_FLOOR",
    "BandAccuracy",
    "BandLimitedModel",
    "band_limited_model",
]

#: Size above which ``method="auto"`` of :func:`modes`, :func:`frf` and the lobes takes the
#: band-limited path: at 1,000 DOFs the dense first-order eigenproblem (2,000 states) takes ~10 s.
BAND_LIMITED_MIN_DOF = 1000
#: Modes are kept up to this multiple of the highest frequency of interest (``mode_cutoff``).
DEFAULT_MODE_CUTOFF = 2.0
#: Without a frequency band (``modes()``, ``lobes()`` without ``freq_hz``): this many lowest modes.
DEFAULT_BAND_MODES = 20
# An imaginary part below this fraction of |λ| is a real (over-damped) root.
_REAL_ROOT_TOL = 1e-9
# Basis directions whose pivoted-QR diagonal falls below this fraction of the largest are dependent.
_RANK_TOL = 1e-10
_MAX_CHECK_RESONANCES = 4
# ARPACK's relative tolerance on the eigenvalues 1/λ: an FRF error ~tol/ζ at a resonance.
_ARNOLDI_TOL = 1e-13
# A root this much smaller than the largest found is a rigid-body (zero) root of a singular K.
_RIGID_TOL = 1e-7
#: Smallest error estimate reported, relative to max |H|: the dense modal sum of the reduced model is
#: checked to 1e-9 and the direct sparse solves themselves agree with dense ones only to ~1e-9 for
#: stiff FE models (cond(K)·eps), so smaller checked errors do not bound the error between checks.
ROUNDING_FLOOR = 1e-8


@dataclass(frozen=True, eq=False)
class BandAccuracy:
    """Error of a band-limited FRF measured against direct sparse solves.

    Attributes
    ----------
    freq_hz : ndarray, shape (n_checks,)
        Frequencies of the direct solves, Hz: the ends of the requested grid and resonances in band.
    abs_error : ndarray, shape (n_checks,)
        ``max_{o,i} |H_band − H_direct|`` of the receptance at each, m/N.
    reference_peak : float
        Largest ``|H|`` of the receptance over the requested frequencies, m/N.
    n_modes : int
        Roots in the model (both members of a complex pair counted once).
    cutoff_hz : float
        Modes with ``|λ|/2π`` up to this frequency are in the model, Hz.
    """

    freq_hz: np.ndarray
    abs_error: np.ndarray
    reference_peak: float
    n_modes: int
    cutoff_hz: float

    @property
    def estimate(self) -> float:
        """Largest checked error relative to the largest ``|H|`` in band, at least :data:`ROUNDING_FLOOR`."""
        checked = float(np.max(self.abs_error) / max(self.reference_peak, np.finfo(float).tiny))
        return max(checked, ROUNDING_FLOOR)

    def __repr__(self) -> str:
        return (
            f"BandAccuracy(estimate {self.estimate:.2g} of max |H| from {self.freq_hz.size} direct solves "
            f"{_repr.span(self.freq_hz, 'Hz')}; {self.n_modes} modes up to {self.cutoff_hz:.6g} Hz)"
        )

    def to_dict(self) -> dict:
        """Plain-Python summary (JSON-ready)."""
        return {
            "estimate": self.estimate,
            "check_freq_hz": self.freq_hz.tolist(),
            "abs_error": self.abs_error.tolist(),
            "reference_peak": self.reference_peak,
            "n_modes": self.n_modes,
            "cutoff_hz": self.cutoff_hz,
        }


ReducedT = TypeVar("ReducedT", Structure, StateSpace)


@dataclass(frozen=True, eq=False)
class BandLimitedModel(Generic[ReducedT]):
    """The modes of a structure in band and its reduced structure (see the module docstring).

    For a :class:`~chatterlab.dynamics.BorderedStructure` (a structure with feed drives) the roots
    are those of the coupled system, ``shapes`` their displacement parts and ``reduced`` the dense
    :class:`~chatterlab.dynamics.StateSpace` of the structure projected on ``basis``, the border kept.

    Attributes
    ----------
    eigenvalues : ndarray, shape (n_roots,), complex
        Roots λ with ``|λ| ≤ 2π cutoff_hz`` and ``Im λ ≥ 0``, ascending by ``|λ|``, rad/s.
    shapes : ndarray, shape (n_dof, n_roots), complex
        Their mode shapes ``φ`` in the structure's DOFs (dimensionless, unscaled).
    cutoff_hz : float
        All roots up to this ``|λ|/2π`` are included, Hz.
    freq_max_hz : float
        Highest frequency of interest, Hz (``cutoff_hz / mode_cutoff``).
    reduced : Structure or StateSpace
        ``QᵀMQ``, ``QᵀDQ``, ``QᵀKQ`` with the points ``P Q`` (the coupled state space of a bordered structure).
    basis : ndarray, shape (n_dof, n_reduced)
        The orthonormal basis ``Q`` (``q ≈ Q q_r``; dimensionless).
    n_rigid_body : int
        Rigid-body (zero) roots of a free structure, not in ``eigenvalues`` (two per free motion
        without a damper, as :attr:`Modes.n_rigid_body <chatterlab.dynamics.Modes>`).
    rigid_shapes : ndarray, shape (n_dof, n_rigid_body), complex
        Their displacement shapes (dimensionless, unscaled; in the span of ``basis``).
    """

    eigenvalues: np.ndarray
    shapes: np.ndarray
    cutoff_hz: float
    freq_max_hz: float
    reduced: ReducedT
    basis: np.ndarray
    n_rigid_body: int = 0
    rigid_shapes: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))

    def __repr__(self) -> str:
        rigid = f" and {self.n_rigid_body} rigid-body" if self.n_rigid_body else ""
        return (
            f"BandLimitedModel({self.eigenvalues.size} roots{rigid} up to {self.cutoff_hz:.6g} Hz; "
            f"{self.basis.shape[0]} DOFs reduced to {self.basis.shape[1]})"
        )


def prefers_band(system: object) -> TypeGuard[Structure]:
    """``method="auto"``: True for a Structure of more than :data:`BAND_LIMITED_MIN_DOF` DOFs."""
    return isinstance(system, Structure) and system.n_dof > BAND_LIMITED_MIN_DOF


def takes_band(system: object) -> TypeGuard[Structure | BorderedStructure]:
    """``method="auto"`` of any system: :func:`prefers_band`, or a
    :class:`~chatterlab.dynamics.BorderedStructure` (a large FE model with drives; dense only on request)."""
    return isinstance(system, BorderedStructure) or prefers_band(system)


def _free_structure() -> ModelError:
    return ModelError(
        "K: singular (a free rigid-body motion); the band-limited path needs a supported structure — "
        "support it, or use method='dense'"
    )


class _Operators:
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
            raise _Singular() from None
        if not np.all(np.isfinite(self.K_lu.solve(np.ones(self.n)))):
            raise _Singular()

    @classmethod
    def of(cls, structure: Structure, omega_cut: float | None, *, n_lowest: int = 1, free: bool = False) -> _Operators:
        """The operators about ``s₀ = 0``, or where ``K`` is singular (``free``: known to be, from a
        first try) about the shift of :func:`_rigid.free_shift`, from the lowest elastic undamped
        frequencies found about the rounding bound (any shift off zero factorises)."""
        if not free:
            try:
                return cls(structure)
            except _Singular:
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
        start = np.random.default_rng(0).standard_normal(self.n)  # reproducible, as in _roots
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
        y1 = -self.solve_K(self.D @ x1 + self.M @ (s0 * x1 + scale * x2))
        return np.concatenate([y1, (x1 + s0 * y1) / scale])

    def root_scale(self, n_lowest: int) -> float:
        """:func:`_root_scale` about ``s₀ = 0``; about a shift (a static deflection is all rigid motion
        there) the ``n_lowest``-th elastic undamped frequency found by :meth:`of`, rad/s."""
        if not self.shift:
            return _root_scale(self, n_lowest)
        return float(self.elastic[min(n_lowest, self.elastic.size) - 1]) if self.elastic.size else self.shift

    def free(self) -> ModelError:
        return _free_structure()


class _Singular(Exception):
    """``K`` cannot be factorised, or its LU gives a root at rounding level: shift off zero."""


class _BorderedOperators:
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

    undamped_count = _Operators.undamped_count

    def free(self) -> ModelError:
        return ModelError(
            "couple: the structure with its drives has a zero root (a free rigid-body motion, or a feed axis "
            "without a closed position loop); the band-limited path needs every motion held — support it"
        )

    def inverse_state_matrix(self, x: np.ndarray, scale: float) -> np.ndarray:
        """``S⁻¹A⁻¹E S x`` with ``S = diag(I, scale·I, I)`` (the velocity part scaled as in :func:`_roots`)."""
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


def _first_count(ops: _Operators, omega_cut: float | None, n_lowest: int) -> int:
    """Roots to ask ARPACK for: two per undamped mode below the cut (a pair, or a slow and a fast
    over-damped root) and a margin for the dampers' slow roots; ``2 n_lowest + 8`` without a cut."""
    count = ops.undamped_count(omega_cut) if omega_cut is not None else None
    return (2 * count + 16 if count is not None else 2 * n_lowest + 8) + ops.n_border


def _root_scale(ops: _Operators, n_lowest: int) -> float:
    """A frequency of the order of the lowest ``n_lowest`` roots, rad/s, without a band given.

    ``n_lowest`` × the Rayleigh quotient ``√(uᵀKu / uᵀMu)`` of the static deflection ``u = K⁻¹M·1``
    under a uniform acceleration (about the lowest natural frequency): between a beam's ``n²`` and a
    solid's ``n^(2/3)`` growth of the n-th mode, and only its order matters.
    """
    u = ops.solve_K(ops.M @ np.ones(ops.n))
    omega = float(np.sqrt(abs(u @ (ops.K @ u)) / max(abs(u @ (ops.M @ u)), np.finfo(float).tiny)))
    return n_lowest * omega if np.isfinite(omega) and omega > 0.0 else 1.0


class _Roots(NamedTuple):
    """Roots in band of :func:`_roots`: ``lam`` (Im ≥ 0, ascending by |λ|, rad/s, rigid roots left
    out), their first-order vectors ``x = [q, q'/scale, ...]`` (n_states, n_roots), the band's top
    ``omega_cut`` (rad/s), the number of rigid-body (zero) roots and their displacement shapes
    (n_dof, n_rigid)."""

    lam: np.ndarray
    vectors: np.ndarray
    omega_cut: float
    n_rigid: int
    rigid_shapes: np.ndarray


def _structure_roots(
    structure: Structure, omega_cut: float | None, n_lowest: int, cutoff: float
) -> tuple[_Operators, _Roots]:
    """The operators of ``structure`` and its roots in band; a numerically singular ``K`` (a root at
    rounding level about ``s₀ = 0``) is factorised again off zero (:mod:`chatterlab.dynamics._rigid`)."""
    ops = _Operators.of(structure, omega_cut, n_lowest=n_lowest)
    try:
        return ops, _roots(ops, omega_cut, n_lowest, cutoff)
    except _Singular:
        ops = _Operators.of(structure, omega_cut, n_lowest=n_lowest, free=True)
        return ops, _roots(ops, omega_cut, n_lowest, cutoff)


def _roots(ops, omega_cut: float | None, n_lowest: int, cutoff: float) -> _Roots:
    """Roots with ``|λ| ≤ omega_cut`` and their vectors; ``omega_cut=None``: ``cutoff`` × the ``n_lowest``-th mode.

    ``ops``: :class:`_Operators` of a structure or :class:`_BorderedOperators`.  ARPACK returns the
    k largest ``|1/(λ − s₀)|``; k grows until one root lies beyond ``|λ − s₀| = omega_cut + s₀``, so
    that every root with ``|λ| ≤ omega_cut`` has been found.  Raises :class:`_Singular` for a root at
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
            if s0 == 0.0 and isinstance(ops, _Operators):
                raise _Singular() from None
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
        if isinstance(ops, _Operators):
            raise _Singular()
        raise ops.free()
    rigid_shapes = X[: ops.n, rigid]
    keep = ~rigid & (np.abs(lam) <= omega_cut) & (lam.imag >= -_REAL_ROOT_TOL * np.abs(lam))
    lam, phi = lam[keep], X[:, keep]
    real = np.abs(lam.imag) <= _REAL_ROOT_TOL * np.abs(lam)
    lam = np.where(real, lam.real, lam)
    order = np.argsort(np.abs(lam))
    return _Roots(lam[order], phi[:, order], float(omega_cut), int(np.count_nonzero(rigid)), rigid_shapes)


@overload
def band_limited_model(
    structure: Structure,
    *,
    freq_max_hz: float | None = ...,
    channels: Sequence[str] | None = ...,
    mode_cutoff: float = ...,
    n_modes: int = ...,
) -> BandLimitedModel[Structure]: ...


@overload
def band_limited_model(
    structure: BorderedStructure,
    *,
    freq_max_hz: float | None = ...,
    channels: Sequence[str] | None = ...,
    mode_cutoff: float = ...,
    n_modes: int = ...,
) -> BandLimitedModel[StateSpace]: ...


def band_limited_model(
    structure: Structure | BorderedStructure,
    *,
    freq_max_hz: float | None = None,
    channels: Sequence[str] | None = None,
    mode_cutoff: float = DEFAULT_MODE_CUTOFF,
    n_modes: int = DEFAULT_BAND_MODES,
) -> BandLimitedModel:
    """The modes in band of a (sparse) structure and its reduced structure.

    Parameters
    ----------
    structure : Structure or BorderedStructure
        Dense or sparse ``M``, ``D``, ``K`` of a supported structure (``K`` non-singular) — or a
        structure with feed drives (:func:`chatterlab.drive.couple`), held by them or its supports.
    freq_max_hz : float, optional
        Highest frequency of interest, Hz; modes with ``|λ|/2π ≤ mode_cutoff · freq_max_hz`` are
        kept.  Default: the natural frequency of the ``n_modes``-th lowest oscillating mode.
    channels : sequence of str, optional
        Force/displacement channels whose residual vectors enter the basis; default every point
        channel (every input of a bordered structure).
    mode_cutoff : float
        Multiple of ``freq_max_hz`` up to which modes are kept (dimensionless, ≥ 1).
    n_modes : int
        Number of lowest oscillating modes when ``freq_max_hz`` is not given.
    """
    if not isinstance(structure, (Structure, BorderedStructure)):
        raise ModelError(f"structure: expected a Structure, got {type(structure).__name__}")
    cutoff = v.positive_scalar(mode_cutoff, "mode_cutoff")
    if cutoff < 1.0:
        raise ModelError(f"mode_cutoff: expected a multiple >= 1 of the highest frequency, got {mode_cutoff!r}")
    if not isinstance(n_modes, (int, np.integer)) or n_modes < 1:
        raise ModelError(f"n_modes: expected an integer >= 1, got {n_modes!r}")
    if structure.n_dof < 3:
        raise ModelError(f"structure: {structure.n_dof} DOFs is too small for the band-limited path; use 'dense'")
    omega_cut = None
    if freq_max_hz is not None:
        omega_cut = 2.0 * np.pi * cutoff * v.nonnegative_scalar(freq_max_hz, "freq_max_hz", "Hz")
    if isinstance(structure, BorderedStructure):
        return _bordered_model(structure, omega_cut, channels, cutoff, int(n_modes))
    ports = structure.selection(tuple(channels) if channels is not None else structure.default_channels())
    if omega_cut == 0.0:  # a static response only
        ops = _Operators.of(structure, None)
        roots = _Roots(
            np.zeros(0, complex), np.zeros((structure.n_dof, 0), complex), 0.0, 0, np.zeros((structure.n_dof, 0))
        )
    else:
        ops, roots = _structure_roots(structure, omega_cut, int(n_modes), cutoff)
    lam, phi, omega_cut = roots.lam, roots.vectors[: structure.n_dof], roots.omega_cut
    # the moments of the dynamic flexibility about s₀ (0, or just off the zero roots of a free structure)
    static = ops.solve_K(ports.T)
    moments = [static, ops.solve_K(ops.D @ static), ops.solve_K(ops.M @ static)]
    Q = _ritz_basis(lam, phi, [roots.rigid_shapes.real, roots.rigid_shapes.imag, *moments])
    reduced_matrices = [0.5 * (Q.T @ (A @ Q) + (Q.T @ (A @ Q)).T) for A in (ops.M, ops.D, ops.K)]
    points = {name: Point(name, p.directions, p.matrix @ Q) for name, p in structure.points.items()}
    dofs = tuple(f"ritz{i + 1}" for i in range(Q.shape[1]))
    reduced = Structure(reduced_matrices[0], reduced_matrices[1], reduced_matrices[2], dofs, points)
    top_hz = omega_cut / (2.0 * np.pi)
    return BandLimitedModel(lam, phi, top_hz, top_hz / cutoff, reduced, Q, roots.n_rigid, roots.rigid_shapes)


def _ritz_basis(lam: np.ndarray, phi: np.ndarray, residual: list[np.ndarray]) -> np.ndarray:
    """Orthonormal basis of ``[Re φ_k, Im φ_k, residual vectors]`` (pivoted QR, dependent directions dropped)."""
    import scipy.linalg as sl

    columns = []
    for root, shape in zip(lam, phi.T):
        shape = shape / shape[np.argmax(np.abs(shape))]  # largest component real: Im φ only from damping
        columns.append(shape.real)
        if root.imag != 0.0:
            columns.append(shape.imag)
    for block in residual:
        columns += [*block.T]
    V = np.array(columns).T
    norms = np.linalg.norm(V, axis=0)
    V = V[:, norms > 0] / norms[norms > 0]
    Q, R, _ = sl.qr(V, mode="economic", pivoting=True, check_finite=False)
    diag = np.abs(np.diag(R))
    return Q[:, diag > _RANK_TOL * diag[0]]


def _bordered_model(
    system: BorderedStructure, omega_cut: float | None, inputs: Sequence[str] | None, cutoff: float, n_modes: int
) -> BandLimitedModel[StateSpace]:
    """The coupled roots in band and the coupled state space projected on their displacement parts
    and the coupled static moments of ``inputs`` (default all): see :meth:`BorderedStructure.projected`."""
    n = system.n_dof
    ops = _BorderedOperators(system)
    if omega_cut == 0.0:
        lam, X = np.zeros(0, complex), np.zeros((system.n_states, 0), complex)
    else:
        lam, X, omega_cut, _, _ = _roots(ops, omega_cut, n_modes, cutoff)
    ported = system.select(inputs=[ch for ch in inputs if ch in system.inputs]) if inputs is not None else system
    Q = _ritz_basis(lam, X[:n], ops.static_moments(ported, 3))
    assert omega_cut is not None  # set by _roots, or 0.0
    reduced = system.projected(Q).to_state_space()
    return BandLimitedModel(lam, X[:n], omega_cut / (2.0 * np.pi), omega_cut / (2.0 * np.pi * cutoff), reduced, Q)


def band_roots(structure: Structure | BorderedStructure, *, freq_max_hz: float | None, n_modes: int) -> _Roots:
    """Roots ``λ`` (Im ≥ 0) with ``|λ|/2π ≤ freq_max_hz`` (default: the ``n_modes`` lowest modes' band).

    Returns the :class:`_Roots`: vectors ``φ`` (n_dof, n_roots) of a structure, the first-order
    ``[q, q'/scale, z]`` (n_states, n_roots) of a bordered structure; the band's top in rad/s; the
    rigid-body (zero) roots of a free structure counted, as on the dense path.  Used by
    :func:`~chatterlab.dynamics.modes`.
    """
    if not isinstance(n_modes, (int, np.integer)) or n_modes < 1:
        raise ModelError(f"n_modes: expected an integer >= 1, got {n_modes!r}")
    omega_cut = None if freq_max_hz is None else 2.0 * np.pi * v.positive_scalar(freq_max_hz, "freq_max_hz", "Hz")
    if isinstance(structure, BorderedStructure):
        return _roots(_BorderedOperators(structure), omega_cut, int(n_modes), 1.0)
    roots = _structure_roots(structure, omega_cut, int(n_modes), 1.0)[1]
    return roots._replace(vectors=roots.vectors[: structure.n_dof])


def check_accuracy(
    structure: Structure | BorderedStructure,
    model: BandLimitedModel,
    Pin: np.ndarray,
    Pout: np.ndarray,
    freq_hz: np.ndarray,
    values: np.ndarray,
) -> BandAccuracy:
    """Direct sparse solves at the ends of ``freq_hz`` and at up to four resonances in band.

    ``values`` (n_out, n_in, n_freq) is the band-limited receptance at ``freq_hz`` (Hz);
    ``Pin``/``Pout`` the port selections of a structure, the input/output indices of a bordered one.
    """
    from scipy.sparse.linalg import splu

    peaks = np.abs(model.eigenvalues.imag) / (2.0 * np.pi)
    peaks = peaks[(peaks > freq_hz[0]) & (peaks < freq_hz[-1])]
    if peaks.size > _MAX_CHECK_RESONANCES:  # the highest in band, where the roots converged last, and spread
        peaks = peaks[np.unique(np.linspace(peaks.size - 1, 0, _MAX_CHECK_RESONANCES).round().astype(int))]
    idx = np.unique(np.concatenate([[0, freq_hz.size - 1], np.searchsorted(freq_hz, peaks).clip(0, freq_hz.size - 1)]))
    errors = []
    if isinstance(structure, BorderedStructure):
        for i in idx:
            direct = structure.response(2.0 * np.pi * freq_hz[i], Pin, Pout)
            errors.append(float(np.max(np.abs(values[..., i] - direct))))
    else:
        import scipy.sparse as sp

        M, D, K = (sp.csc_array(mat) for mat in (structure.M, structure.D, structure.K))
        for i in idx:
            omega = 2.0 * np.pi * freq_hz[i]
            stiffness = (K - omega**2 * M + 1j * omega * D).astype(complex).tocsc()
            x = splu(stiffness).solve(np.ascontiguousarray(Pin.T, dtype=complex))
            errors.append(float(np.max(np.abs(values[..., i] - Pout @ x))))
    accuracy = BandAccuracy(
        v.as_readonly(freq_hz[idx]),
        v.as_readonly(np.array(errors)),
        float(np.max(np.abs(values))),
        int(model.eigenvalues.size),
        model.cutoff_hz,
    )
    if accuracy.estimate > 1e-3:
        warnings.warn(
            f"frf: the band-limited model is accurate only to {accuracy.estimate:.2g} of max |H| (direct solves "
            f"at {accuracy.freq_hz.size} frequencies); raise mode_cutoff or use method='direct'",
            stacklevel=3,
        )
    return accuracy
