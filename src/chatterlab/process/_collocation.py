"""Chebyshev collocation of the delay equation's generator: the reference path of the exact roots.

``x' = A0 x(t) + A1 x(t − T)`` on M + 1 Chebyshev nodes of [−T, 0] (Breda, Maset & Vermiglio,
SIAM J. Sci. Comput. 27, 2005); for the cut's rank-one delay only the delayed output's history
(:func:`output_history_generator`, n + M rows).  :class:`RootSolver` doubles M until the rightmost
eigenvalues agree and polishes them by Newton on χ (the ``method="full"``/``"reduced"`` paths of
:func:`~chatterlab.process.characteristic_roots`); the reduction keeps the dominant poles of G_y.
"""

from __future__ import annotations

import math
import warnings

import numpy as np

from chatterlab._lazy import lazy_module
from chatterlab._threads import small_blas
from chatterlab.process._oriented import OrientedSystem

linalg = lazy_module("scipy.linalg")  # imported at first use (chatterlab._lazy)

_MAX_REDUCED_MODES = 40  # complex-conjugate pairs kept by the reduction
_DOMINANCE = 1e-3  # keep modes whose peak is at least this fraction of the largest
MAX_MATRIX = 3000  # largest collocation matrix n + M tried
_MATCH_RTOL = 1e-5  # collocation roots at M and 2M nodes agree to this (Newton polishes further)


def _chebyshev_differentiation(m: int) -> tuple[np.ndarray, np.ndarray]:
    """Nodes ``x_j = cos(πj/m)``, j = 0…m, on [-1, 1] and the differentiation matrix (m+1, m+1).

    Trefethen, *Spectral Methods in MATLAB* (2000), program ``cheb``.
    """
    j = np.arange(m + 1)
    x = np.cos(np.pi * j / m)
    c = np.where((j == 0) | (j == m), 2.0, 1.0) * (-1.0) ** j
    dx = x[:, None] - x[None, :]
    D = np.outer(c, 1.0 / c) / (dx + np.eye(m + 1))
    D -= np.diag(D.sum(axis=1))
    return x, D


def chebyshev_generator(A0: np.ndarray, A1: np.ndarray, delay_s: float, n_nodes: int) -> np.ndarray:
    """Collocation of the infinitesimal generator of ``x' = A0 x(t) + A1 x(t - T)``.

    The state is the history on the nodes ``θ_j = T(x_j - 1)/2`` (θ_0 = 0, θ_M = -T); rows 1…M
    differentiate it (Chebyshev matrix × 2/T), row 0 is the equation ``A0 u_0 + A1 u_M``.

    Parameters
    ----------
    A0, A1 : ndarray, shape (n, n)
        Matrices of the present and the delayed state, 1/s (first-order form).
    delay_s : float
        Delay T, s (one spindle revolution).
    n_nodes : int
        Chebyshev collocation order M (M + 1 nodes on [-T, 0]).

    Returns
    -------
    ndarray, shape (n(M+1), n(M+1))
        Its eigenvalues approximate the characteristic roots (Breda, Maset & Vermiglio 2005).
    """
    n = A0.shape[0]
    _, D = _chebyshev_differentiation(n_nodes)
    gen = np.kron(D * (2.0 / delay_s), np.eye(n)).astype(np.result_type(A0, A1, float))
    gen[:n, :] = 0.0
    gen[:n, :n] = A0
    gen[:n, n * n_nodes :] = A1
    return gen


def output_history_generator(A0: np.ndarray, b1: np.ndarray, c: np.ndarray, delay_s: float, n_nodes: int) -> np.ndarray:
    """Collocation of the generator of ``x' = A0 x(t) + b1 · cᵀx(t - T)`` — a rank-one delay.

    Only the delayed output ``y = cᵀx`` needs a history, so the state is ``x(t)`` and y on the
    nodes θ_1…θ_M (y at θ_0 = 0 is ``cᵀx``).  The eigenvalues are those of
    :func:`chebyshev_generator` with ``A1 = b1 cᵀ`` less the spurious ones of the histories
    that never feed back, and the matrix has n + M rows instead of n(M + 1).

    Parameters
    ----------
    A0 : ndarray, shape (n, n)
        Matrix of the present state, 1/s.
    b1, c : ndarray, shape (n,)
        Input and output vectors of the delayed feedback ``b1 · cᵀx(t - T)`` (their product in 1/s).
    delay_s : float
        Delay T, s.
    n_nodes : int
        Chebyshev collocation order M.

    Returns
    -------
    ndarray, shape (n + M, n + M)
    """
    n = A0.shape[0]
    _, D = _chebyshev_differentiation(n_nodes)
    D = D * (2.0 / delay_s)
    gen = np.zeros((n + n_nodes, n + n_nodes), dtype=np.result_type(A0, b1, c, float))
    gen[:n, :n] = A0
    gen[:n, -1] = b1
    gen[n:, :n] = np.outer(D[1:, 0], c)
    gen[n:, n:] = D[1:, 1:]
    return gen


def peaks(osys: OrientedSystem) -> np.ndarray:
    """Peak magnitude ``|r_k / Re λ_k|`` of each pole's term of G_y at its resonance, m/N."""
    lam = osys.poles
    return np.abs(osys.residues) / np.maximum(np.abs(lam.real), 1e-12 * np.maximum(np.abs(lam), 1.0))


def with_conjugates(poles: np.ndarray, idx) -> np.ndarray:
    """``idx`` and the index of the conjugate of each complex pole among them, sorted."""
    out = set(int(i) for i in idx)
    for i in list(out):
        if poles[i].imag != 0:
            out.add(int(np.argmin(np.abs(poles - np.conj(poles[i])))))
    return np.array(sorted(out), dtype=int)


def dominant(osys: OrientedSystem) -> np.ndarray:
    """Indices of the poles kept by the reduction: the largest peaks, every unstable one, conjugates."""
    lam = osys.poles
    peak = peaks(osys)
    upper = np.flatnonzero(lam.imag >= 0)
    order = upper[np.argsort(peak[upper])[::-1]]
    keep = [k for k in order[:_MAX_REDUCED_MODES] if peak[k] >= _DOMINANCE * peak[order[0]]]
    keep += [k for k in np.flatnonzero(lam.real >= 0) if k not in keep]
    return with_conjugates(lam, keep)


def delay_matrices(osys: OrientedSystem, k: float, keep: np.ndarray | None):
    """``A0 = A - k b cᵀ``, the delayed input ``k b`` and the output ``c``.

    ``keep`` None: the full system; else the modal form ``diag(λ_keep)``, b = residues, c = 1.
    """
    if keep is None:
        return osys.A - k * np.outer(osys.b, osys.c), k * osys.b, osys.c
    r = osys.residues[keep]
    ones = np.ones(keep.size)
    return np.diag(osys.poles[keep]) - k * np.outer(r, ones), k * r, ones


def _chi(osys: OrientedSystem, k: float, T: float, lam: complex) -> tuple[complex, complex]:
    """χ(λ) and χ'(λ)."""
    g = complex(osys(lam))
    dg = complex(osys.derivative(lam))
    e = np.exp(-lam * T)
    return 1.0 + k * g * (1.0 - e), k * (dg * (1.0 - e) + g * T * e)


def _polish(osys: OrientedSystem, k: float, T: float, lam: complex) -> tuple[complex, float, bool]:
    """Newton on χ from ``lam``; the root, |χ| there, and whether it converged."""
    with np.errstate(all="ignore"):
        for _ in range(50):
            chi, dchi = _chi(osys, k, T, lam)
            step = chi / dchi if dchi != 0 else complex(np.nan)
            # A start far from any root can run off into the left half-plane, where e^{-λT} overflows.
            if not np.isfinite(step) or (lam - step).real * T < -700.0:
                return lam, math.inf, False
            lam -= step
            if abs(step) <= 1e-14 * max(abs(lam), 1.0):
                break
        chi, _ = _chi(osys, k, T, lam)
    return lam, abs(chi), abs(chi) < 1e-8


def _near_pole(osys: OrientedSystem, k: float, T: float, p: int) -> complex:
    """First-order root of χ next to the weakly coupled pole λ_p (a start for Newton).

    With ``G_y = r_p/(λ - λ_p) + G_rest``, χ = 0 gives
    ``λ - λ_p ≈ -k r_p (1 - e^{-λ_p T}) / (1 + k (1 - e^{-λ_p T}) G_rest(λ_p))``.
    """
    lam_p, r_p = osys.poles[p], osys.residues[p]
    others = np.arange(osys.poles.size) != p
    g_rest = np.sum(osys.residues[others] / (lam_p - osys.poles[others])) + osys.d
    with np.errstate(all="ignore"):
        lag = 1.0 - np.exp(-lam_p * T)
        return complex(lam_p - k * r_p * lag / (1.0 + k * lag * g_rest))


def collocation_roots(A0, b1, c, T: float, m: int) -> np.ndarray:
    generator = output_history_generator(A0, b1, c, T, m)
    with small_blas(generator.shape[0]):
        lam = linalg.eigvals(generator, check_finite=False)
    return lam[np.isfinite(lam)]


def rightmost(lam: np.ndarray, scale: float, count: int) -> np.ndarray:
    """Up to ``count`` roots with Im >= 0 (conjugates folded up), rightmost first."""
    upper = lam[lam.imag >= -1e-9 * scale]
    upper = np.where(upper.imag < 0, upper.conj(), upper)
    return upper[np.argsort(-upper.real)][:count]


def _agree(coarse: np.ndarray, fine: np.ndarray, scale: float) -> bool:
    """Every root of ``fine`` has a root of ``coarse`` within the match tolerance."""
    if coarse.size < fine.size:
        return False
    return all(np.min(np.abs(coarse - z)) <= _MATCH_RTOL * max(abs(z), scale) for z in fine)


class RootSolver:
    """Collocation with node doubling, then Newton polishing on the full χ."""

    def __init__(
        self, osys: OrientedSystem, k: float, T: float, count: int, scale: float, uncoupled: np.ndarray
    ) -> None:
        self.osys, self.k, self.T, self.count, self.scale, self.uncoupled = osys, k, T, count, scale, uncoupled

    def collocate(self, keep: np.ndarray | None, m: int) -> tuple[np.ndarray, int, int, bool]:
        """Rightmost collocation roots once M and 2M agree: (roots, M, n_states, converged)."""
        A0, b1, c = delay_matrices(self.osys, self.k, keep)
        n, wanted = A0.shape[0], 2 * self.count + 4

        def roots_at(nodes):
            return rightmost(collocation_roots(A0, b1, c, self.T, nodes), self.scale, wanted)

        coarse = roots_at(m)
        while n + 2 * m <= MAX_MATRIX:
            m *= 2
            fine = roots_at(m)
            if _agree(coarse, fine[: self.count], self.scale):
                return fine, m, n, True
            coarse = fine
        warnings.warn(
            f"characteristic_roots: the collocation roots did not converge with {m} nodes "
            f"({n} states); the rightmost roots may be inaccurate",
            stacklevel=5,
        )
        return coarse, m, n, False

    def solve(self, keep: np.ndarray | None, m0: int):
        """Polished rightmost roots: (roots, residuals, M, n_states, converged)."""
        osys, k, T = self.osys, self.k, self.T
        coarse, m, n, converged = self.collocate(keep, m0)
        starts = list(coarse)
        if keep is not None:
            omitted = np.setdiff1d(np.flatnonzero(osys.poles.imag >= 0), keep)
            starts += [_near_pole(osys, k, T, p) for p in omitted if abs(osys.residues[p]) > 0]
        polished: list[complex] = []
        residual: list[float] = []
        for i, z in enumerate(starts):
            root, res, ok = _polish(osys, k, T, complex(z))
            if not ok:
                # A matched collocation root that Newton cannot polish must be a pole χ does not see.
                converged = converged and (i >= self.count or _is_uncoupled(z, self.uncoupled, self.scale))
                continue
            root = root.conjugate() if root.imag < 0 else root
            if all(abs(root - p) > 1e-8 * max(abs(root), 1.0) for p in polished):
                polished.append(root)
                residual.append(res)
        order = np.argsort(-np.real(polished))
        return (np.asarray(polished, dtype=complex)[order], np.asarray(residual, dtype=float)[order], m, n, converged)


def _is_uncoupled(z: complex, uncoupled: np.ndarray, scale: float) -> bool:
    """Whether a collocation root is a pole that G_y does not see (Newton on χ cannot find it)."""
    return bool(uncoupled.size) and float(np.min(np.abs(uncoupled - z))) <= 1e-6 * max(abs(z), scale)
