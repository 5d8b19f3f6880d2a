"""Exact stability of the regenerative cut: the rightmost roots of its delay equation.

With the cut's force input ``b_f = B f`` and displacement output ``c_n = factor · nᵀ C`` at the tool
point (eqs. 1–4), the linear system obeys the retarded delay-differential equation

    x'(t) = (A - k b_f c_nᵀ) x(t) + k b_f c_nᵀ x(t - T),     k = C0·b,   T = 60 / speed_rpm,

whose characteristic roots λ are the zeros of the denominator of eq. 6,

    χ(λ) = 1 + C0·b·G_y(λ)·(1 - e^{-λT}) = 0,      G_y(λ) = c_nᵀ (λI - A)⁻¹ b_f.

The cut is stable when every root has a negative real part.  The roots are found in two steps:

1. Spectral collocation of the infinitesimal generator of the delay equation on M + 1 Chebyshev
   nodes of [-T, 0] (Breda, Maset & Vermiglio, SIAM J. Sci. Comput. 27, 2005): its eigenvalues
   approximate the rightmost roots.  The delay enters only through the scalar output
   ``y = c_nᵀx``, so only the history of y is collocated — a matrix of n + M rows instead of
   n(M + 1), without the spurious eigenvalues of histories that never feed back.  M starts from
   the delay measured in periods of the fastest relevant mode and is doubled until the rightmost
   roots agree.
2. Newton's method on the scalar χ(λ), with G_y and dG_y/dλ from the poles and residues of the
   full system, polishes every root to machine precision.

For systems with many states, step 1 can run on a reduced, modal system — the poles of G_y
with the largest peaks ``|r_k / Re λ_k|`` and every pole with ``Re λ_k >= 0`` — enlarged by every
weakly coupled pole that lies right of (or near) the n-th root found, since a root may sit next
to it; step 2 always uses the full χ.  Modes of the system that the cut neither excites nor observes
(zero residue) are not zeros of χ; :attr:`CharacteristicRoots.stable` checks them separately.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import Literal

import numpy as np
from scipy import linalg

from chatterlab import _validation as v
from chatterlab._threads import small_blas
from chatterlab.dynamics import StateSpace, Structure
from chatterlab.errors import ModelError
from chatterlab.process._oriented import OrientedSystem, oriented_system
from chatterlab.process.cut import OrthogonalCut

__all__ = ["CharacteristicRoots", "characteristic_roots", "chebyshev_generator", "output_history_generator"]

Method = Literal["auto", "full", "reduced"]

_FULL_STATES = 400  # collocate the full system up to this many states ("auto")
_MAX_REDUCED_MODES = 40  # complex-conjugate pairs kept by the reduction
_DOMINANCE = 1e-3  # keep modes whose peak is at least this fraction of the largest
_MAX_MATRIX = 3000  # largest collocation matrix n + M tried
_START_DOMINANCE = 0.1  # modes this strong (peak vs the largest) set the starting number of nodes
_MATCH_RTOL = 1e-5  # collocation roots at M and 2M nodes agree to this (Newton polishes further)


@dataclass(frozen=True, eq=False)
class CharacteristicRoots:
    """Rightmost characteristic roots of the regenerative cut at one (speed, b).

    Attributes
    ----------
    roots : ndarray, shape (n_roots,), complex
        Zeros of χ with ``Im λ >= 0``, 1/s, sorted by real part (rightmost first).
    residual : ndarray, shape (n_roots,)
        ``|χ(λ)|`` at each root after Newton polishing (dimensionless, as
        χ = 1 + C0·b·G_y·(1 − e^{−λT})).
    speed_rpm, b_m, delay_s : float
        Spindle speed (rpm), width of cut (m), delay T = 60/speed_rpm (s).
    n_nodes : int
        Chebyshev nodes M of the collocation whose roots agreed with those at M/2.
    method : {"full", "reduced"}
        Collocation on the full system or on its dominant modes.
    n_states_collocated : int
        States of the collocated system (all of them, or twice the dominant pairs kept).
    converged : bool
        True when the collocation roots converged and every root was polished.
    uncoupled_max_real : float
        Largest real part among the system's poles that G_y does not see (−inf if none), 1/s.
    """

    roots: np.ndarray
    residual: np.ndarray
    speed_rpm: float
    b_m: float
    delay_s: float
    n_nodes: int
    method: str
    n_states_collocated: int
    converged: bool
    uncoupled_max_real: float

    def __repr__(self) -> str:
        state = "stable" if self.stable else "chatter"
        return (
            f"CharacteristicRoots({self.speed_rpm:g} rpm, b {1e3 * self.b_m:.4g} mm: {state}, rightmost Re "
            f"{self.rightmost_real:.4g} 1/s at {self.chatter_freq_hz:.1f} Hz; {self.roots.size} roots, "
            f"{self.method}, {self.n_nodes} nodes{'' if self.converged else ', not converged'})"
        )

    @property
    def rightmost_real(self) -> float:
        """Largest real part among the roots, 1/s (negative: stable)."""
        return float(self.roots[0].real) if self.roots.size else -math.inf

    @property
    def chatter_freq_hz(self) -> float:
        """Imaginary part of the rightmost root / 2π, Hz: the frequency that grows or decays slowest."""
        return float(self.roots[0].imag / (2 * np.pi)) if self.roots.size else math.nan

    @property
    def stable(self) -> bool:
        """Every root, and every pole the cut does not see, has a negative real part."""
        return self.rightmost_real < 0 and self.uncoupled_max_real < 0

    def to_dict(self) -> dict:
        return {
            "speed_rpm": self.speed_rpm,
            "b_m": self.b_m,
            "delay_s": self.delay_s,
            "roots_real_per_s": self.roots.real.tolist(),
            "roots_imag_rad_per_s": self.roots.imag.tolist(),
            "rightmost_real_per_s": self.rightmost_real,
            "chatter_freq_hz": self.chatter_freq_hz,
            "stable": self.stable,
            "n_nodes": self.n_nodes,
            "method": self.method,
            "n_states_collocated": self.n_states_collocated,
            "converged": self.converged,
        }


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


def _peaks(osys: OrientedSystem) -> np.ndarray:
    """Peak magnitude ``|r_k / Re λ_k|`` of each pole's term of G_y at its resonance, m/N."""
    lam = osys.poles
    return np.abs(osys.residues) / np.maximum(np.abs(lam.real), 1e-12 * np.maximum(np.abs(lam), 1.0))


def _with_conjugates(poles: np.ndarray, idx) -> np.ndarray:
    """``idx`` and the index of the conjugate of each complex pole among them, sorted."""
    out = set(int(i) for i in idx)
    for i in list(out):
        if poles[i].imag != 0:
            out.add(int(np.argmin(np.abs(poles - np.conj(poles[i])))))
    return np.array(sorted(out), dtype=int)


def _dominant(osys: OrientedSystem) -> np.ndarray:
    """Indices of the poles kept by the reduction: the largest peaks, every unstable one, conjugates."""
    lam = osys.poles
    peak = _peaks(osys)
    upper = np.flatnonzero(lam.imag >= 0)
    order = upper[np.argsort(peak[upper])[::-1]]
    keep = [k for k in order[:_MAX_REDUCED_MODES] if peak[k] >= _DOMINANCE * peak[order[0]]]
    keep += [k for k in np.flatnonzero(lam.real >= 0) if k not in keep]
    return _with_conjugates(lam, keep)


def _delay_matrices(osys: OrientedSystem, k: float, keep: np.ndarray | None):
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


def _collocation_roots(A0, b1, c, T: float, m: int) -> np.ndarray:
    generator = output_history_generator(A0, b1, c, T, m)
    with small_blas(generator.shape[0]):
        lam = linalg.eigvals(generator, check_finite=False)
    return lam[np.isfinite(lam)]


def _rightmost(lam: np.ndarray, scale: float, count: int) -> np.ndarray:
    """Up to ``count`` roots with Im >= 0 (conjugates folded up), rightmost first."""
    upper = lam[lam.imag >= -1e-9 * scale]
    upper = np.where(upper.imag < 0, upper.conj(), upper)
    return upper[np.argsort(-upper.real)][:count]


def _agree(coarse: np.ndarray, fine: np.ndarray, scale: float) -> bool:
    """Every root of ``fine`` has a root of ``coarse`` within the match tolerance."""
    if coarse.size < fine.size:
        return False
    return all(np.min(np.abs(coarse - z)) <= _MATCH_RTOL * max(abs(z), scale) for z in fine)


def characteristic_roots(
    system: Structure | StateSpace,
    cut: OrthogonalCut,
    *,
    speed_rpm: float,
    width_m: float,
    point: str | None = "tool",
    n_roots: int = 6,
    method: Method = "auto",
    n_nodes: int | None = None,
) -> CharacteristicRoots:
    """Rightmost roots of the characteristic equation χ(λ) = 0 of the cut at (speed_rpm, width_m).

    Parameters
    ----------
    system : Structure or StateSpace
        Holds the cut's channels ``point.direction`` as force inputs and displacement outputs.
    cut : OrthogonalCut
    speed_rpm : float
        Spindle speed, rpm (> 0); the delay is T = 60/speed_rpm s.
    width_m : float
        Width of cut, m (>= 0).
    n_roots : int
        Number of rightmost roots returned (>= 1).
    method : {"auto", "full", "reduced"}
        Collocate the full system or its dominant modes; "auto": full up to 400 states.
    point : str or None
        Tool point of the cut's channels.
    n_nodes : int, optional
        Starting number M of Chebyshev nodes (default from the delay and the fastest relevant mode).

    Returns
    -------
    CharacteristicRoots
        E.g. an SDOF (500 Hz, ζ = 0.03, k = 2·10⁷ N/m, C0 = 10⁹ N/m²) at a lobe minimum and
        b = 2kζ(1+ζ)/C0 has its rightmost root at ``j·2π·514.78`` 1/s (on the stability limit).
    """
    speed = v.positive_scalar(speed_rpm, "speed_rpm", "rpm")
    width = v.nonnegative_scalar(width_m, "width_m", "m")
    if int(n_roots) < 1:
        raise ModelError(f"n_roots: expected an integer >= 1, got {n_roots!r}")
    if method not in ("auto", "full", "reduced"):
        raise ModelError(f"method: expected 'auto', 'full' or 'reduced', got {method!r}")
    osys = oriented_system(system, cut, point=point)
    if osys.d != 0.0:
        raise ModelError(
            "system: the displacement along the normal has a direct feedthrough of the force; "
            "the delay equation would be of neutral type, which is not supported"
        )
    T = 60.0 / speed
    k = cut.c0 * width
    coupled = np.abs(osys.residues) > 1e-12 * max(np.max(np.abs(osys.residues)), np.finfo(float).tiny)
    uncoupled = osys.poles[~coupled]
    uncoupled_max_real = float(np.max(uncoupled.real)) if uncoupled.size else -math.inf
    if k == 0.0:  # no cut: χ ≡ 1, the roots are the poles of G_y
        poles = _rightmost(osys.poles[coupled], 1.0, int(n_roots))
        return CharacteristicRoots(poles, np.zeros(poles.size), speed, width, T, 0, "full", 0, True, uncoupled_max_real)
    chosen = method if method != "auto" else ("full" if osys.n_states <= _FULL_STATES else "reduced")
    scale = float(np.max(np.abs(osys.poles))) if osys.poles.size else 1.0
    # Chebyshev interpolation resolves e^{λθ} on [-T, 0] once M exceeds about |λ|T/2; the
    # rightmost roots lie near (somewhat above) the modes with the largest peaks.
    peak = _peaks(osys)
    fastest = float(np.max(np.abs(osys.poles[peak >= _START_DOMINANCE * np.max(peak)])))
    m0 = int(n_nodes) if n_nodes is not None else int(np.ceil(0.75 * fastest * T)) + 20
    if m0 < 4:
        raise ModelError(f"n_nodes: expected an integer >= 4, got {n_nodes!r}")
    count = int(n_roots)
    solver = _RootSolver(osys, k, T, count, scale, uncoupled)
    if chosen == "full":
        roots, residual, m, n, converged = solver.solve(None, m0)
    else:
        # Collocate the dominant modes; then add every weakly coupled pole that lies right of
        # (or near) the n-th root found — a root may sit next to it — and collocate again.
        candidates = coupled & (osys.poles.imag >= 0)
        keep = _dominant(osys)
        for _ in range(4):
            roots, residual, m, n, converged = solver.solve(keep, m0)
            edge = roots[count - 1].real if roots.size >= count else -math.inf
            extra = np.setdiff1d(np.flatnonzero(candidates & (osys.poles.real >= edge - abs(edge))), keep)
            if extra.size == 0:
                break
            keep = _with_conjugates(osys.poles, np.concatenate([keep, extra]))
    return CharacteristicRoots(
        roots=roots,
        residual=residual,
        speed_rpm=speed,
        b_m=width,
        delay_s=T,
        n_nodes=m,
        method=chosen,
        n_states_collocated=n,
        converged=converged,
        uncoupled_max_real=uncoupled_max_real,
    )


class _RootSolver:
    """Collocation with node doubling, then Newton polishing on the full χ."""

    def __init__(
        self, osys: OrientedSystem, k: float, T: float, count: int, scale: float, uncoupled: np.ndarray
    ) -> None:
        self.osys, self.k, self.T, self.count, self.scale, self.uncoupled = osys, k, T, count, scale, uncoupled

    def collocate(self, keep: np.ndarray | None, m: int) -> tuple[np.ndarray, int, int, bool]:
        """Rightmost collocation roots once M and 2M agree: (roots, M, n_states, converged)."""
        A0, b1, c = _delay_matrices(self.osys, self.k, keep)
        n, wanted = A0.shape[0], 2 * self.count + 4

        def roots_at(nodes):
            return _rightmost(_collocation_roots(A0, b1, c, self.T, nodes), self.scale, wanted)

        coarse = roots_at(m)
        while n + 2 * m <= _MAX_MATRIX:
            m *= 2
            fine = roots_at(m)
            if _agree(coarse, fine[: self.count], self.scale):
                return fine, m, n, True
            coarse = fine
        warnings.warn(
            f"characteristic_roots: the collocation roots did not converge with {m} nodes "
            f"({n} states); the rightmost roots may be inaccurate",
            stacklevel=4,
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
        order = np.argsort(-np.real(polished))[: self.count]
        return (np.asarray(polished, dtype=complex)[order], np.asarray(residual, dtype=float)[order], m, n, converged)


def _is_uncoupled(z: complex, uncoupled: np.ndarray, scale: float) -> bool:
    """Whether a collocation root is a pole that G_y does not see (Newton on χ cannot find it)."""
    return bool(uncoupled.size) and float(np.min(np.abs(uncoupled - z))) <= 1e-6 * max(abs(z), scale)
