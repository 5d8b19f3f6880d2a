"""Rigid-body (zero) roots of a large structure with a singular stiffness, for the band-limited path.

A structure free along some motion (a feed axis held only by its drive, a free-free body) has
``K φ_r = 0``: the quadratic pencil has a root at exactly ``s = 0``, so the shift-invert operator
about ``s = 0`` does not exist.  The band-limited path then shifts slightly off it, to a real
``s₀ > 0`` (:func:`free_shift`): ``K + s₀D + s₀²M`` is positive definite for positive
semi-definite ``K``, ``D`` and positive definite ``M`` (no root of a passive structure lies in the
right half-plane), and the rigid roots come out as the nearest ones, ``1/(0 − s₀)``.

Which roots count as rigid is decided as on the dense path (:func:`chatterlab.dynamics.modes`):
a root below the rounding bound ``RIGID_TOL · ω_max`` (``ω_max``: the highest undamped frequency)
whose shape has no undamped frequency above the same bound, at most two per independent shape (a
double root without a damper on the motion, one with).  A heavy damper's slow root ``λ ≈ −k/c`` is
small too, but its shape strains the structure.
"""

from __future__ import annotations

import numpy as np

from chatterlab._lazy import lazy_module
from chatterlab.errors import ModelError

linalg = lazy_module("scipy.linalg")  # imported at first use (chatterlab._lazy)

#: A root is zero (rigid-body) below this fraction of the highest undamped frequency: the rounding
#: bound on |λ| of a double zero root grows with the highest frequency of the mesh.
RIGID_TOL = 1e-6
# Independent rigid motions: singular values of the unit shapes above this fraction of the largest
# (the two shapes of a double zero root agree to ~sqrt(ARPACK's tolerance), ~3e-7).
_SHAPE_RANK_TOL = 1e-3
# The shift off the zero roots, as a fraction of the lowest elastic frequency (see free_shift).
_SHIFT_FRACTION = 0.05
# DOFs named in a message about a free motion.
_NAMED_DOFS = 4


def highest_omega(M, K) -> float:
    """Highest undamped natural frequency ``sqrt(max eig(K, M))`` of sparse ``M``, ``K``, rad/s.

    Only its order enters (the rounding bound and the shift), so a loose Lanczos tolerance does;
    where ``M`` cannot be factorised, the largest diagonal ratio ``K_ii / M_ii`` (a lower bound).
    """
    from scipy.sparse.linalg import ArpackNoConvergence, eigsh

    start = np.random.default_rng(0).standard_normal(K.shape[0])  # ARPACK's own start is random
    try:
        top = float(eigsh(K, k=1, M=M, which="LA", v0=start, tol=1e-3, return_eigenvectors=False)[0])
    except (ArpackNoConvergence, RuntimeError, ValueError):
        mass = M.diagonal()
        top = float(np.max(K.diagonal()[mass > 0] / mass[mass > 0]))
    return float(np.sqrt(max(top, 0.0)))


def free_shift(omega_max: float, omega_elastic: float | None, omega_cut: float | None) -> float:
    """The real shift ``s₀ > 0`` of a structure with a singular ``K``, rad/s.

    :data:`_SHIFT_FRACTION` of the lowest elastic undamped frequency ``omega_elastic`` and of the
    band's top ``omega_cut`` (rad/s, either may be None): far enough below the elastic roots that the
    rigid ones come first, far enough off zero that the rigid (double, defective) roots do not spoil
    the elastic ones (their error grows as ``1/s₀²``: 2e-1 at ``s₀ = 1e-6 ω_max``, 5e-12 at
    ``0.08 ω₁`` for a free-free bar).  Without either, the rounding bound ``RIGID_TOL · ω_max``
    (what the dense path still calls zero; ``omega_max`` the highest undamped frequency).
    """
    known = [omega for omega in (omega_elastic, omega_cut) if omega]
    shift = _SHIFT_FRACTION * min(known) if known else RIGID_TOL * omega_max
    if not shift > 0.0:
        raise ModelError("K: zero (every DOF free); the band-limited path needs a stiffness — use method='dense'")
    return shift


def rigid_mask(lam: np.ndarray, shapes: np.ndarray, M, K, bound: float) -> np.ndarray:
    """Mask of the rigid-body roots among ``lam`` (rad/s), their displacement shapes ``shapes``
    (n_dof, n_roots), for sparse ``M``, ``K`` and the rounding bound ``bound`` (rad/s); see the module."""
    out = np.zeros(lam.shape, dtype=bool)
    candidates = np.flatnonzero(np.abs(lam) <= bound)
    if not candidates.size:
        return out
    q = shapes[:, candidates]
    stiffness = np.abs(np.sum(q.conj() * (K @ q), axis=0))
    mass = np.maximum(np.real(np.sum(q.conj() * (M @ q), axis=0)), np.finfo(float).tiny)
    candidates = candidates[np.sqrt(stiffness / mass) <= bound]
    if not candidates.size:
        return out
    unit = shapes[:, candidates] / np.linalg.norm(shapes[:, candidates], axis=0)
    sv = np.linalg.svd(np.hstack([unit.real, unit.imag]), compute_uv=False)
    nullity = int(np.count_nonzero(sv > _SHAPE_RANK_TOL * sv[0]))
    out[candidates[np.argsort(np.abs(lam[candidates]))][: 2 * nullity]] = True
    return out


def free_motion(dofs: tuple[str, ...], shapes: np.ndarray) -> str:
    """``"n0.rz, n1.ux, n2.ux, n3.ux … (252 DOFs)"``: the DOFs that the rigid motions ``shapes``
    (n_dof, n_motions) move, largest first (a component of at least 1e-6 of the largest)."""
    size = np.max(np.abs(shapes), axis=1) if shapes.size else np.zeros(len(dofs))
    moving = np.flatnonzero(size >= 1e-6 * np.max(size)) if size.size and np.max(size) > 0 else np.zeros(0, int)
    # equal components (a translation) in DOF order, not in the order of their rounding errors
    named = moving[np.argsort(-np.round(size[moving] / np.max(size), 6), kind="stable")][:_NAMED_DOFS]
    text = ", ".join(dofs[i] for i in named)
    return text + (f" … ({moving.size} DOFs)" if moving.size > named.size else "")


def _undamped_modes(structure) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``ω²`` (rad²/s²) and M-orthonormal shapes of the dense eigenproblem of ``K, M``, and the rigid mask:
    a root below ``RIGID_TOL`` of the highest is rigid, as on the dense path of :func:`chatterlab.dynamics.modes`.

    Not a Cholesky factor as the test of a free motion: a reduced model's rigid root is rounding of
    either sign, so K factorises or not by chance (BLAS threads decide); the roots decide.
    """
    dense = structure.dense() if structure.is_sparse else structure
    K, M = np.asarray(dense.K, dtype=float), np.asarray(dense.M, dtype=float)
    omega_sq, shapes = linalg.eigh(K, M)
    rigid = np.abs(omega_sq) <= RIGID_TOL**2 * float(np.max(np.abs(omega_sq)))
    return omega_sq, shapes, rigid


def rigid_motions_seen(structure, force: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """The rigid-body motions of ``structure`` that a cut sees, shape (n_dof, n_seen); none: (n_dof, 0).

    ``force`` and ``normal`` (n_dof,) are the cut's force direction and normal as generalized rows
    (``selection(channels)ᵀ · direction``) — or (n_dof, n_inputs) and (n_dof, n_outputs), the input and
    output channels of an FRF, seen when any (output, input) pair sees them.  Along a rigid motion ``r``
    (``K r = 0``, M-orthonormal) the receptance ``nᵀ G f`` has the term ``(nᵀr)(rᵀf)/(−ω²)``: unbounded
    towards 0 Hz.  It counts when at the lowest elastic frequency ``ω₁`` it exceeds 1e-6 of the
    elastic static compliances along n and f, ``sqrt(Σ_e (nᵀφ_e)²/ω_e² · Σ_e (fᵀφ_e)²/ω_e²)`` (the bound
    of the cross compliance ``Σ_e (nᵀφ_e)(φ_eᵀf)/ω_e²``, which may vanish: an FRF between two parts) —
    a structure whose free motions (a rotor, a free slide) the cut does not see passes
    (:func:`_undamped_modes` tells the rigid roots).
    """
    omega_sq, shapes, rigid = _undamped_modes(structure)
    none = np.zeros((shapes.shape[0], 0))
    n_dof = shapes.shape[0]
    along_normal = np.reshape(normal, (n_dof, -1)).T @ shapes  # (n_outputs, n_roots)
    along_force = np.reshape(force, (n_dof, -1)).T @ shapes  # (n_inputs, n_roots)
    coupling = np.abs(along_normal[:, rigid] @ along_force[:, rigid].T)  # (n_outputs, n_inputs)
    magnitude = np.abs(along_normal[:, rigid]) @ np.abs(along_force[:, rigid]).T
    seen = coupling > 1e-12 * magnitude  # not: no free motion, none seen, or a cancellation to rounding
    elastic = ~rigid
    if np.any(elastic):
        along_normal_sq, along_force_sq = along_normal[:, elastic] ** 2, along_force[:, elastic] ** 2
        compliance = np.sqrt(
            np.outer(along_normal_sq @ (1.0 / omega_sq[elastic]), along_force_sq @ (1.0 / omega_sq[elastic]))
        )
        seen &= coupling / float(np.min(omega_sq[elastic])) > 1e-6 * compliance
    return shapes[:, rigid] if np.any(seen) else none


def elastic_static_receptance(structure, inputs: np.ndarray, outputs: np.ndarray) -> np.ndarray:
    """The 0 Hz receptance of a free structure less its rigid-body term, m/N, shape (n_outputs, n_inputs).

    ``inputs`` (n_dof, n_inputs) and ``outputs`` (n_dof, n_outputs) are generalized rows
    (``selection(channels)ᵀ``) that see no rigid motion (:func:`rigid_motions_seen`), dense matrices.  With
    ``Φ`` the M-orthonormal shapes of ``K, M`` split into rigid (r) and elastic (e) ones, ``Λ_e`` the
    elastic ``ω²`` and ``D̃ = ΦᵀDΦ``, the receptance ``(s²M + sD + K)⁻¹`` less its rigid term
    ``Φ_r (s(sI + D̃_rr))⁻¹ Φ_rᵀ`` tends as s → 0 to ``Ûᵀ Λ_e⁻¹ V̂``, ``V̂ = Φ_eᵀ i − D̃_er D̃_rr⁺ Φ_rᵀ i``
    (``Û`` likewise of the outputs): the elastic static compliance, and the strain of a free motion's
    drift through its damper (none without one; ``D̃_rr⁺`` drops the rounding of an undamped motion).
    """
    omega_sq, shapes, rigid = _undamped_modes(structure)
    dense = structure.dense() if structure.is_sparse else structure
    D = shapes.T @ np.asarray(dense.D, dtype=float) @ shapes
    elastic = ~rigid
    D_rr = D[np.ix_(rigid, rigid)]
    D_rr_plus = linalg.pinv(D_rr, atol=1e-10 * float(np.max(np.abs(D)))) if np.any(D_rr) else D_rr.T
    drift = D[np.ix_(elastic, rigid)] @ D_rr_plus
    static = []
    for rows in (inputs, outputs):
        modal = shapes.T @ rows  # (n_roots, n_channels)
        static.append(modal[elastic] - drift @ modal[rigid])
    v_hat, u_hat = static
    return u_hat.T @ (v_hat / omega_sq[elastic][:, None])
