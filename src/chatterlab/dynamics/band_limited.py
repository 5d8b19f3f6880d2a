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
from typing import Generic, TypeGuard, TypeVar, overload

import numpy as np

from chatterlab import _repr
from chatterlab import _validation as v
from chatterlab.dynamics._band_roots import BorderedOperators, Operators, Roots, arnoldi_roots, structure_roots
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
# Basis directions whose pivoted-QR diagonal falls below this fraction of the largest are dependent.
_RANK_TOL = 1e-10
_MAX_CHECK_RESONANCES = 4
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
        ops = Operators.of(structure, None)
        roots = Roots(
            np.zeros(0, complex), np.zeros((structure.n_dof, 0), complex), 0.0, 0, np.zeros((structure.n_dof, 0))
        )
    else:
        ops, roots = structure_roots(structure, omega_cut, int(n_modes), cutoff)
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
    ops = BorderedOperators(system)
    if omega_cut == 0.0:
        lam, X = np.zeros(0, complex), np.zeros((system.n_states, 0), complex)
    else:
        lam, X, omega_cut, _, _ = arnoldi_roots(ops, omega_cut, n_modes, cutoff)
    ported = system.select(inputs=[ch for ch in inputs if ch in system.inputs]) if inputs is not None else system
    Q = _ritz_basis(lam, X[:n], ops.static_moments(ported, 3))
    assert omega_cut is not None  # set by roots, or 0.0
    reduced = system.projected(Q).to_state_space()
    return BandLimitedModel(lam, X[:n], omega_cut / (2.0 * np.pi), omega_cut / (2.0 * np.pi * cutoff), reduced, Q)


def band_roots(structure: Structure | BorderedStructure, *, freq_max_hz: float | None, n_modes: int) -> Roots:
    """Roots ``λ`` (Im ≥ 0) with ``|λ|/2π ≤ freq_max_hz`` (default: the ``n_modes`` lowest modes' band).

    Returns the :class:`Roots`: vectors ``φ`` (n_dof, n_roots) of a structure, the first-order
    ``[q, q'/scale, z]`` (n_states, n_roots) of a bordered structure; the band's top in rad/s; the
    rigid-body (zero) roots of a free structure counted, as on the dense path.  Used by
    :func:`~chatterlab.dynamics.modes`.
    """
    if not isinstance(n_modes, (int, np.integer)) or n_modes < 1:
        raise ModelError(f"n_modes: expected an integer >= 1, got {n_modes!r}")
    omega_cut = None if freq_max_hz is None else 2.0 * np.pi * v.positive_scalar(freq_max_hz, "freq_max_hz", "Hz")
    if isinstance(structure, BorderedStructure):
        return arnoldi_roots(BorderedOperators(structure), omega_cut, int(n_modes), 1.0)
    roots = structure_roots(structure, omega_cut, int(n_modes), 1.0)[1]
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

    ``values`` (n_out, n_in, n_freq) is the band-limited receptance at ``freq_hz`` (Hz) — of a free
    structure, checked above 0 Hz only (its 0 Hz value, where its channels see no free motion, is
    :func:`~chatterlab.dynamics._rigid.elastic_static_receptance`'s);
    ``Pin``/``Pout`` the port selections of a structure, the input/output indices of a bordered one.
    """
    from scipy.sparse.linalg import splu

    peaks = np.abs(model.eigenvalues.imag) / (2.0 * np.pi)
    peaks = peaks[(peaks > freq_hz[0]) & (peaks < freq_hz[-1])]
    if peaks.size > _MAX_CHECK_RESONANCES:  # the highest in band, where the roots converged last, and spread
        peaks = peaks[np.unique(np.linspace(peaks.size - 1, 0, _MAX_CHECK_RESONANCES).round().astype(int))]
    idx = np.unique(np.concatenate([[0, freq_hz.size - 1], np.searchsorted(freq_hz, peaks).clip(0, freq_hz.size - 1)]))
    if model.n_rigid_body:  # a free structure's dynamic stiffness is singular at 0 Hz: checked above it
        idx = idx[freq_hz[idx] > 0.0]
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
