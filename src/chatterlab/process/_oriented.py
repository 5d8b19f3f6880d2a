"""The oriented transfer ``G_y(s) = factor · nᵀ G(s) f`` of a system as a single-input state space.

The cut's force direction f and chip-thickness normal n turn the point channels of a
:class:`~chatterlab.dynamics.Structure` or :class:`~chatterlab.dynamics.StateSpace` into one input
``b = B f`` (force along f) and one output ``c = factor · nᵀ C`` (displacement along n), so that
``G_y(s) = c (sI - A)⁻¹ b + d``.  Its poles and residues,
``G_y(s) = Σ_k r_k / (s - λ_k) + d``, evaluate G_y and its derivative at any complex s — on the
imaginary axis for the lobes, off it for the characteristic roots of the delay equation.

A structure of uncoupled modes (diagonal M, D, K: :meth:`Structure.from_modal
<chatterlab.dynamics.Structure.from_modal>`, a ``kind = "modal"`` model file) needs no
eigensolution: mode r, ``m_r q̈ + c_r q̇ + k_r q = p_rᵀ F``, gives
``G_y(s) = Σ_r a_r / (m_r s² + c_r s + k_r)`` with ``a_r = factor · (nᵀ p_r)(p_rᵀ f)`` (p_r its
column of the point matrix), whose poles ``λ = −ζω_n ± jω_n√(1−ζ²)`` and residues
``±a_r / (j√(4 m_r k_r − c_r²))`` are known in closed form (:func:`_modal_system`) — exact, so
no accuracy check either.

Any other A is the same for every cut and point of one system (``Structure.to_state_space`` and
``StateSpace.select`` change only B, C and D), so its eigendecomposition is kept for the last few
matrices A (:func:`_eigen`, keyed by their content): the two cuts of a machine, or its lobes,
b_lim,min and inertances, cost one eigensolution, not one each.
"""

from __future__ import annotations

import hashlib
import math
import threading
import warnings
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from chatterlab._lazy import lazy_module
from chatterlab._threads import small_blas
from chatterlab.dynamics import BorderedStructure, StateSpace, Structure
from chatterlab.dynamics.band_limited import band_limited_model, takes_band
from chatterlab.errors import ModelError
from chatterlab.process.cut import OrthogonalCut

linalg = lazy_module("scipy.linalg")  # imported at first use (chatterlab._lazy)

#: Eigendecompositions kept (the matrices A of the last few systems): ``digest of A → (λ, V)``;
#: only up to ``_EIGEN_CACHE_MAX_STATES`` states (V of 600 states is 5.8 MB), so the cache stays small.
_EIGEN_CACHE_SIZE = 8
_EIGEN_CACHE_MAX_STATES = 600
_EIGEN: OrderedDict[bytes, tuple[np.ndarray, np.ndarray]] = OrderedDict()
_EIGEN_LOCK = threading.Lock()


def _eigen(A: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``λ, V = eig(A)`` (read-only arrays), computed once per content of ``A`` among the last few.

    The key is a digest of A's bytes and shape, so an equal matrix of another system object hits too,
    and a changed one never does; the decomposition returned is bitwise the one eig gave for it.
    """
    digest = hashlib.blake2b(f"{A.dtype.str}{A.shape}".encode(), digest_size=20)
    digest.update(np.ascontiguousarray(A).tobytes())
    key = digest.digest()
    with _EIGEN_LOCK:
        hit = _EIGEN.get(key)
        if hit is not None:
            _EIGEN.move_to_end(key)
            return hit
    with small_blas(A.shape[0]):
        lam, V = linalg.eig(A, check_finite=False)
    lam.setflags(write=False)
    V.setflags(write=False)
    if A.shape[0] <= _EIGEN_CACHE_MAX_STATES:
        with _EIGEN_LOCK:
            _EIGEN[key] = (lam, V)
            while len(_EIGEN) > _EIGEN_CACHE_SIZE:
                _EIGEN.popitem(last=False)
    return lam, V


@dataclass(frozen=True, eq=False)
class OrientedSystem:
    """``x' = A x + b F``, ``y = c x + d F``: force F along f (N), displacement y along n (m).

    Attributes
    ----------
    A : ndarray, shape (n_states, n_states)
    b : ndarray, shape (n_states,)
    c : ndarray, shape (n_states,)
    d : float
        Feedthrough, m/N.
    poles : ndarray, shape (n_states,), complex
        Eigenvalues λ_k of A, 1/s.
    residues : ndarray, shape (n_states,), complex
        Residues r_k of G_y at λ_k, m/(N·s).
    n_rigid_body : int
        Rigid-body (zero) roots among the poles, as counted by a band-limited model of a free structure
        (:attr:`BandLimitedModel.n_rigid_body <chatterlab.dynamics.band_limited.BandLimitedModel>`): the
        ``n_rigid_body`` poles of least ``|λ|``, whose real parts are rounding of either sign.
    """

    A: np.ndarray
    b: np.ndarray
    c: np.ndarray
    d: float
    poles: np.ndarray
    residues: np.ndarray
    use_direct: bool = False  # the pole–residue sum was found inaccurate: evaluate by linear solves
    freq_max_hz: float | None = None  # a band-limited model of a large structure: valid up to here, Hz
    n_rigid_body: int = 0

    @property
    def n_states(self) -> int:
        return self.A.shape[0]

    @property
    def max_elastic_real_part(self) -> float:
        """Largest ``Re λ`` of the poles less the rigid-body ones (1/s; −inf without any), as
        :attr:`Modes.max_real_part <chatterlab.dynamics.Modes>` of the dense path: only these decide stability."""
        elastic = np.argsort(np.abs(self.poles), kind="stable")[self.n_rigid_body :]
        return float(np.max(self.poles.real[elastic], initial=-np.inf))

    def __call__(self, s) -> np.ndarray:
        """``G_y(s)``, m/N, for complex ``s`` (any shape), from the pole–residue sum.

        Falls back to one linear solve per value when :attr:`use_direct` (a nearly defective system).
        """
        s = np.asarray(s, dtype=complex)
        flat = s.reshape(-1)
        out = np.empty(flat.shape, dtype=complex)
        if self.use_direct:
            for k, value in enumerate(flat):
                out[k] = self.direct(value)
            return out.reshape(s.shape)
        # One pass over the values per pole: numpy divides by a whole array fast, but a (values, poles)
        # table, whose rows are a few poles long, row by row (5-10 times slower for a few modes).
        out[:] = self.d
        term = np.empty_like(out)
        for pole, residue in zip(self.poles.tolist(), self.residues.tolist()):
            np.subtract(flat, pole, out=term)
            np.divide(residue, term, out=term)
            out += term
        return out.reshape(s.shape)

    def derivative(self, s) -> np.ndarray:
        """``dG_y/ds``, m/(N·s⁻¹), at complex ``s`` (scalar or small array)."""
        s = np.asarray(s, dtype=complex)
        return -(self.residues / (s[..., None] - self.poles) ** 2).sum(axis=-1)

    def derivatives_hz(self, freq_hz: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``G_y``, ``dG_y/df`` and ``d²G_y/df²`` on the imaginary axis ``s = j2πf``, from the poles and residues.

        ``dG/ds = -Σ r_k/(s - λ_k)²`` and ``d²G/ds² = 2 Σ r_k/(s - λ_k)³``; ``ds/df = j2π``.  Units m/N,
        m/(N·Hz), m/(N·Hz²); ``freq_hz`` of shape (n,), Hz (a few values: the minima of the lobes).
        """
        s = 2j * np.pi * np.asarray(freq_hz, dtype=float)[:, None]
        inverse = 1.0 / (s - self.poles)  # (n, n_states)
        terms = self.residues * inverse
        g = terms.sum(axis=1) + self.d
        dg_ds = -(terms * inverse).sum(axis=1)
        d2g_ds2 = 2.0 * (terms * inverse * inverse).sum(axis=1)
        return g, 2j * np.pi * dg_ds, (2j * np.pi) ** 2 * d2g_ds2

    def derivatives_hz_at(self, freq_hz: float) -> tuple[complex, complex, complex]:
        """:meth:`derivatives_hz` at one frequency ``freq_hz`` (Hz), in Python's complex arithmetic.

        For a system of a few poles, where numpy's cost per call outweighs the sums: Newton's method
        on the lobes' minima evaluates it a handful of times per minimum.
        """
        s = 2j * math.pi * float(freq_hz)
        g = dg_ds = d2g_ds2 = 0j
        for pole, residue in zip(self.poles.tolist(), self.residues.tolist()):
            inverse = 1.0 / (s - pole)
            term = residue * inverse
            g += term
            term *= inverse
            dg_ds -= term
            d2g_ds2 += 2.0 * term * inverse
        return g + self.d, 2j * math.pi * dg_ds, (2j * math.pi) ** 2 * d2g_ds2

    def direct(self, s: complex) -> complex:
        """``G_y(s)`` by a linear solve of ``(sI - A) x = b`` — the reference for the residues."""
        try:
            with small_blas(self.n_states):
                x = np.linalg.solve(s * np.eye(self.n_states) - self.A, self.b.astype(complex))
        except np.linalg.LinAlgError:
            raise ModelError(
                f"system: G_y is unbounded at s = {complex(s):.6g} 1/s (an undamped mode or a free rigid-body "
                "motion at that frequency); add damping or support the structure"
            ) from None
        return complex(self.c @ x + self.d)


def _modal_system(structure: Structure, cut: OrthogonalCut, channels: tuple[str, ...]) -> OrientedSystem | None:
    """The oriented system of a structure of uncoupled, underdamped modes in closed form (module docstring).

    None unless M, D and K are dense and diagonal with ``c_r² < 4 m_r k_r`` for every mode (a
    critically damped, overdamped or free mode takes the eigensolution).  ``A, b, c`` are those of
    :meth:`Structure.to_state_space` (states ``[q, q̇]``); poles and residues in conjugate pairs.
    """
    if structure.is_sparse:
        return None
    matrices = (structure.M, structure.D, structure.K)
    m, c, k = (X.diagonal() for X in matrices)
    if any(np.count_nonzero(X) != np.count_nonzero(d) for X, d in zip(matrices, (m, c, k))):
        return None  # an off-diagonal entry (D, K >= 0: K_ij != 0 needs K_ii, K_jj != 0): coupled coordinates
    root = 4.0 * m * k - c * c  # > 0: a conjugate pair of poles
    if not np.all(root > 0.0):
        return None
    P = structure.selection(channels)  # (n_channels, n_modes)
    force_q = P.T @ cut.force  # generalised force per newton along f
    normal_q = cut.factor * (cut.normal @ P)  # displacement along n per unit q, times the factor
    sqrt_root = np.sqrt(root)
    upper = (-c + 1j * sqrt_root) / (2.0 * m)  # −ζω_n + jω_n√(1−ζ²)
    residue = normal_q * force_q / (1j * sqrt_root)  # a_r / (m_r (λ⁺ − λ⁻))
    n = m.size
    A = np.zeros((2 * n, 2 * n))  # states [q, q̇]: q̇' = −(k q + c q̇)/m
    A[:n, n:].flat[:: n + 1] = 1.0
    A[n:, :n].flat[:: n + 1] = -k / m
    A[n:, n:].flat[:: n + 1] = -c / m
    poles, residues = np.empty(2 * n, dtype=complex), np.empty(2 * n, dtype=complex)
    poles[0::2], poles[1::2] = upper, upper.conj()  # conjugate pairs
    residues[0::2], residues[1::2] = residue, residue.conj()
    b, c_out = np.zeros(2 * n), np.zeros(2 * n)
    b[n:], c_out[:n] = force_q / m, normal_q
    return OrientedSystem(A, b, c_out, 0.0, poles, residues)


def require_held_along_the_cut(structure: Structure, cut: OrthogonalCut, point: str | None, named_in=None) -> None:
    """Refuse (``ModelError``) a structure that a rigid-body motion leaves free along the cut.

    Its receptance then grows as 1/ω² towards 0 Hz and the limit width of eq. 7 falls to zero at
    the lowest frequencies: a number that only says nothing holds the tool (eq. 7 needs a machine
    held along the cut; :meth:`Structure.rigid_motions_seen` decides which free motions the cut sees).

    Parameters
    ----------
    structure : Structure
        The structure cut (dense or sparse; a band-limited model's reduced one).
    cut : OrthogonalCut
        The cut: its force direction and normal (dimensionless).
    point : str or None
        The point cut (``None``: the cut's channels as they are).
    named_in : (Structure, ndarray (n_dof, n_reduced)), optional
        A reduced structure's full structure and basis ``Q`` (dimensionless), whose DOFs name the motion.
    """
    rows = structure.selection(cut.channels(point))
    seen = structure.rigid_motions_seen(rows.T @ cut.force, rows.T @ cut.normal)
    if not seen.shape[1]:
        return
    full, basis = named_in if named_in is not None else (structure, None)
    motion = full.motion_dofs(seen if basis is None else basis @ seen)
    raise ModelError(
        f"system: free along the cut: a rigid-body motion of {motion} moves the tool along the cut's force and "
        "normal, so its receptance grows without bound towards 0 Hz and the limit width of eq. 7 falls to 0 "
        "there; hold the motion (a support, a locked DOF, or its feed drive)"
    )


def oriented_system(
    system: Structure | StateSpace | BorderedStructure,
    cut: OrthogonalCut,
    *,
    point: str | None,
    freq_max_hz: float | None = None,
    check_poles: Callable[[np.ndarray], None] | None = None,
) -> OrientedSystem:
    """The oriented single-input, single-output form of ``system`` for ``cut`` at ``point``.

    ``check_poles(poles)``, if given, sees the eigenvalues of A (1/s) as soon as they are known,
    before any evaluation of G_y (e.g. to refuse an unstable system by raising).

    A Structure of more than ``BAND_LIMITED_MIN_DOF`` DOFs or a BorderedStructure (:func:`takes_band`) is first
    replaced by its band-limited model (:mod:`chatterlab.dynamics.band_limited`) up to ``freq_max_hz`` (Hz; default
    the band of its lowest modes), which :attr:`OrientedSystem.freq_max_hz` then records.
    """
    channels = cut.channels(point)
    band_hz, named_in, n_rigid = None, None, 0
    if takes_band(system):
        band = band_limited_model(system, freq_max_hz=freq_max_hz, channels=channels)
        named_in = (system, band.basis) if isinstance(system, Structure) else None
        system, band_hz, n_rigid = band.reduced, band.freq_max_hz, band.n_rigid_body
    if isinstance(system, Structure) and band_hz is None:
        modal = _modal_system(system, cut, channels)
        if modal is not None:
            if check_poles is not None:
                check_poles(modal.poles)
            return modal
    if isinstance(system, Structure):
        # a band-limited model's basis keeps the free motions; its full structure names them
        require_held_along_the_cut(system, cut, point, named_in)
        ss = system.to_state_space(inputs=channels, outputs=channels)
    elif isinstance(system, StateSpace):
        missing = [ch for ch in channels if ch not in system.inputs or ch not in system.outputs]
        if missing:
            raise ModelError(
                f"system: the cut needs the channels {list(channels)} as inputs and outputs; missing {missing} "
                f"(inputs {list(system.inputs)}, outputs {list(system.outputs)})"
            )
        ss = system.select(inputs=channels, outputs=channels)
    else:
        raise ModelError(f"system: expected a Structure or StateSpace, got {type(system).__name__}")
    b = ss.B @ cut.force
    c = cut.factor * (cut.normal @ ss.C)
    d = float(cut.factor * (cut.normal @ ss.D @ cut.force))
    lam, V = _eigen(ss.A)
    if check_poles is not None:
        check_poles(lam)
    with small_blas(ss.n_states):
        left = np.linalg.solve(V, b.astype(complex))
    residues = (c @ V) * left
    out = OrientedSystem(np.asarray(ss.A), b, c, d, lam, residues, freq_max_hz=band_hz, n_rigid_body=n_rigid)
    # The residues lose accuracy as cond(V) grows (nearly defective systems): measure it at the
    # natural frequencies of a few oscillating modes — where lobes form — against a direct solve.
    # Near-zero (rigid-body) roots are left out: the sum is inaccurate only right next to them.
    osc = lam[(lam.imag > 0) & (-lam.real < 0.5 * np.abs(lam))]
    osc = osc[np.abs(osc) > 1e-4 * np.max(np.abs(osc))] if osc.size else osc
    probe = np.sort(np.abs(osc))
    for omega in probe[np.linspace(0, probe.size - 1, min(3, probe.size)).astype(int)] if probe.size else []:
        ref = out.direct(1j * omega)
        err = abs(complex(out(1j * omega)) - ref) / max(abs(ref), np.finfo(float).tiny)
        if err > 1e-6:  # ample for a limit width; the roots are polished on this form too
            warnings.warn(
                f"oriented_system: the pole-residue form of G_y is inaccurate (relative error "
                f"{err:.2g} at {omega / (2 * np.pi):.4g} Hz; nearly defective eigenvectors); "
                "evaluating by direct solves",
                stacklevel=3,
            )
            return replace(out, use_direct=True)
    return out
