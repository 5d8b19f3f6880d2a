"""Exact discretisation of ``x' = A x + B u`` for inputs held between samples.

With a step ``h`` and the input either held constant (ZOH) or interpolated linearly (FOH)
between the samples ``u_k = u(k h)``, the state at the next sample is exactly

    x_{k+1} = Φ x_k + G_now u_k + G_next u_{k+1},

    Φ = e^{A h},   Γ₀ = ∫₀ʰ e^{Aτ} dτ B,   Γ₁ = ∫₀ʰ e^{A(h−s)} s ds B,
    ZOH: G_now = Γ₀,            G_next = 0,
    FOH: G_now = Γ₀ − Γ₁/h,     G_next = Γ₁/h.

The three blocks come from one matrix exponential of the augmented matrix (Van Loan 1978)
``[[A, B, 0], [0, 0, I], [0, 0, 0]]·h`` (:func:`discretize`).  The recursion is exact for every
``h``: it is unconditionally stable, even for heavily over-damped fast roots, and has no error of
its own beyond the hold of the inputs.

A known input sequence is propagated either block by block with matrix products
(:func:`lifted_response`, the fast path of :func:`~chatterlab.simulation.simulate` for linear
runs), or in the complex modes ``A = V Λ V⁻¹`` (:func:`modal_discretize`, :func:`modal_response`):
each mode ``z' = λ z + g`` advances with ``φ = e^{λh}``, ``γ₀ = h E₁(λh)``, ``γ₁ = h² E₂(λh)``,
``E₁(x) = (eˣ−1)/x``, ``E₂(x) = (eˣ−1−x)/x²``, and is filtered on its own.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from scipy import linalg

from chatterlab import _validation as v
from chatterlab.errors import ModelError

__all__ = [
    "Hold",
    "Discretization",
    "ModalDiscretization",
    "discretize",
    "lifted_response",
    "modal_discretize",
    "modal_response",
]

Hold = Literal["zoh", "foh"]

_SERIES_LIMIT = 1e-2  # below this |λh| the closed forms of E₁, E₂ cancel; their Taylor series is exact to eps
_MODAL_RTOL = 1e-9  # largest relative error of V Λ V⁻¹ accepted for the modal path
_TIME_CHUNK = 16384  # samples filtered at once: bounds memory at n_modes·chunk complex numbers


@dataclass(frozen=True, eq=False)
class Discretization:
    """Dense exact discretisation ``x_{k+1} = Φ x_k + G_now u_k + G_next u_{k+1}``.

    Attributes
    ----------
    dt_s : float
        Step h, s.
    hold : {"zoh", "foh"}
    Phi : ndarray, shape (n_states, n_states)
        State transition ``e^{A·dt}`` (dimensionless for states of one unit).
    G_now, G_next : ndarray, shape (n_states, n_inputs)
        Input matrices of the samples k and k + 1 (zoh: ``G_next`` = 0), in the units of ``B``
        times s.
    """

    dt_s: float
    hold: Hold
    Phi: np.ndarray
    G_now: np.ndarray
    G_next: np.ndarray

    @property
    def G_held(self) -> np.ndarray:
        """Input matrix of an input held constant over the step (``G_now + G_next``)."""
        return self.G_now + self.G_next


def _check_hold(hold: str) -> None:
    if hold not in ("zoh", "foh"):
        raise ModelError(f"hold: expected 'zoh' or 'foh', got {hold!r}")


def discretize(A, B, dt_s: float, *, hold: Hold = "foh") -> Discretization:
    """Exact discretisation by one matrix exponential of the augmented matrix (see module doc).

    Parameters
    ----------
    A : array_like, shape (n, n)
        State matrix, 1/s (for states of one unit).
    B : array_like, shape (n, m)
        Input matrix, state units per input unit and s.
    dt_s : float
        Step, s (> 0).
    hold : {"zoh", "foh"}
        Inputs constant over the step, or linear between samples.
    """
    _check_hold(hold)
    h = v.positive_scalar(dt_s, "dt_s", "s")
    A = v.square_matrix(A, "A")
    B = v.finite_array(B, "B", ndim=2)
    n, m = A.shape[0], B.shape[1]
    if B.shape[0] != n:
        raise ModelError(f"B: expected {n} rows (one per state), got shape {B.shape}")
    aug = np.zeros((n + 2 * m, n + 2 * m))
    aug[:n, :n] = A * h
    aug[:n, n : n + m] = B * h
    aug[n : n + m, n + m :] = np.eye(m)  # u' = w (dimensionless after scaling by h)
    E = linalg.expm(aug)
    Phi = E[:n, :n]
    gamma0 = E[:n, n : n + m]
    gamma1_over_h = E[:n, n + m :]  # = Γ₁/h because the w-block was scaled by h once less
    if hold == "zoh":
        return Discretization(h, hold, Phi, gamma0, np.zeros_like(gamma0))
    return Discretization(h, hold, Phi, gamma0 - gamma1_over_h, gamma1_over_h)


def _phi_functions(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``E₁(x) = (eˣ−1)/x`` and ``E₂(x) = (eˣ−1−x)/x²`` for complex ``x``, accurate near 0."""
    x = np.asarray(x, dtype=complex)
    small = np.abs(x) < _SERIES_LIMIT
    safe = np.where(small, 1.0, x)
    em1 = np.expm1(safe)
    e1 = np.where(small, 1 + x / 2 + x**2 / 6 + x**3 / 24 + x**4 / 120 + x**5 / 720, em1 / safe)
    e2 = np.where(small, 0.5 + x / 6 + x**2 / 24 + x**3 / 120 + x**4 / 720 + x**5 / 5040, (em1 - safe) / safe**2)
    return e1, e2


@dataclass(frozen=True, eq=False)
class ModalDiscretization:
    """Exact discretisation in the complex modes ``A = V Λ V⁻¹``.

    Mode ``i`` advances as ``z_{k+1} = φ_i z_k + c_now_i g_k + c_next_i g_{k+1}`` with the modal input
    ``g = V⁻¹ B u``; the state is ``x = V z``.

    Attributes
    ----------
    dt_s : float
    hold : {"zoh", "foh"}
    eigenvalues : ndarray, shape (n,), complex — λ, 1/s
    V, V_inv : ndarray, shape (n, n), complex
        Eigenvectors of ``A`` (unit norm; dimensionless for states of one unit) and its inverse.
    modal_B : ndarray, shape (n, m), complex — ``V⁻¹ B``
    phi, c_now, c_next : ndarray, shape (n,), complex
        ``e^{λ·dt}`` (dimensionless) and the input weights of samples k and k + 1, s.
    """

    dt_s: float
    hold: Hold
    eigenvalues: np.ndarray
    V: np.ndarray
    V_inv: np.ndarray
    modal_B: np.ndarray
    phi: np.ndarray
    c_now: np.ndarray
    c_next: np.ndarray


def modal_discretize(A, B, dt_s: float, *, hold: Hold = "foh") -> ModalDiscretization:
    """Diagonal exact discretisation (see module doc).

    Raises :class:`ModelError` when ``A`` is too close to defective for its eigenvectors to
    reproduce it (relative error of ``V Λ V⁻¹`` above 1e-9): use :func:`discretize` then.

    Parameters
    ----------
    A : array_like, shape (n, n)
        State matrix, 1/s (for states of one unit).
    B : array_like, shape (n, m)
        Input matrix.
    dt_s : float
        Step h, s (> 0).
    hold : {"zoh", "foh"}
        Input held constant over a step, or interpolated linearly.
    """
    _check_hold(hold)
    h = v.positive_scalar(dt_s, "dt_s", "s")
    A = v.square_matrix(A, "A")
    B = v.finite_array(B, "B", ndim=2)
    lam, V = linalg.eig(A, check_finite=False)
    try:
        V_inv = np.linalg.inv(V)
    except np.linalg.LinAlgError:
        raise ModelError("A: defective (singular eigenvector matrix); use the dense discretisation") from None
    err = np.linalg.norm((V * lam) @ V_inv - A) / max(np.linalg.norm(A), np.finfo(float).tiny)
    if err > _MODAL_RTOL:
        raise ModelError(
            f"A: nearly defective, V Λ V⁻¹ reproduces A only to {err:.2g} (need {_MODAL_RTOL:g}); "
            "use the dense discretisation"
        )
    e1, e2 = _phi_functions(lam * h)
    phi = np.exp(lam * h)
    if hold == "zoh":
        c_now, c_next = h * e1, np.zeros_like(e1)
    else:
        c_now, c_next = h * (e1 - e2), h * e2
    return ModalDiscretization(h, hold, lam, V, V_inv, V_inv @ B.astype(complex), phi, c_now, c_next)


def modal_response(disc: ModalDiscretization, C, x0, U) -> np.ndarray:
    """Outputs ``y_k = C x_k`` of the discretised system for a known input sequence.

    Each complex mode is a first-order recursive filter (``scipy.signal.lfilter``).  For a real
    system the modes come in conjugate pairs whose contributions are conjugate: only the modes
    with ``Im λ ≥ 0`` are filtered, those with ``Im λ > 0`` counted twice (real part).

    Parameters
    ----------
    disc : ModalDiscretization
    C : array_like, shape (n_out, n)
    x0 : array_like, shape (n,)
        State at sample 0.
    U : array_like, shape (m, n_t)
        Input samples ``u_k``.

    Returns
    -------
    ndarray, shape (n_out, n_t)
    """
    C = np.asarray(C, dtype=float)
    U = np.asarray(U, dtype=float)
    keep = disc.eigenvalues.imag >= 0
    weight = np.where(disc.eigenvalues.imag[keep] > 0, 2.0, 1.0)
    CV = (C @ disc.V[:, keep]) * weight  # (n_out, n_keep)
    Bm = disc.modal_B[keep]
    z = (disc.V_inv @ np.asarray(x0, dtype=complex))[keep]
    phi, c_now, c_next = disc.phi[keep], disc.c_now[keep], disc.c_next[keep]
    n_t = U.shape[1]
    Y = np.empty((C.shape[0], n_t))
    # lfilter (transposed direct form II) computes z[k] = c_next g[k] + s[k-1] with the state
    # s[k] = φ z[k] + c_now g[k]: the state after one chunk starts the next one exactly.
    from scipy import signal  # imported here: scipy.signal (with scipy.stats) costs ~1 s to import

    state = np.empty(z.size, dtype=complex)
    for start in range(0, n_t, _TIME_CHUNK):
        G = Bm @ U[:, start : start + _TIME_CHUNK]  # (n_keep, chunk) modal inputs
        Z = np.empty_like(G)
        first = 0
        if start == 0:
            Z[:, 0] = z
            state[:] = phi * z + c_now * G[:, 0]
            first = 1
        for i in range(G.shape[0]):
            Z[i, first:], s_out = signal.lfilter(
                [c_next[i], c_now[i]], [1.0, -phi[i]], G[i, first:], zi=state[i : i + 1]
            )
            state[i] = s_out[0]
        Y[:, start : start + _TIME_CHUNK] = (CV @ Z).real
    return Y


def lifted_response(disc: Discretization, C, D, x0, U, *, block: int | None = None) -> np.ndarray:
    """Outputs ``y_k = C x_k + D u_k`` of the dense recursion for a known input, by blocks of samples.

    The recursion ``x_{k+1} = Φ x_k + G_now u_k + G_next u_{k+1}`` is *lifted* over blocks of ``L``
    samples (Bamieh & Pearson 1992): with ``Ψ_d = C Φ^d``, the outputs of a block starting at
    ``k₀`` and the state after it are

        y_{k₀+j} = Ψ_j x_{k₀} + Σ_i T_{ji} u_{k₀+i},     x_{k₀+L} = Φ^L x_{k₀} + Σ_i R_i u_{k₀+i},

        T_{ji} = Ψ_{j−1−i} G_now [i < j] + Ψ_{j−i} G_next [1 ≤ i ≤ j] + D [i = j],
        R_i    = Φ^{L−1−i} G_now [i < L] + Φ^{L−i} G_next [i ≥ 1],     i = 0 … L.

    Only the block-to-block state recursion is sequential (``n_t/L`` products with ``Φ^L``); every
    output comes from a few large matrix products.  Same result as stepping, to rounding.

    Parameters
    ----------
    disc : Discretization
    C : array_like, shape (n_out, n)
    D : array_like, shape (n_out, m)
    x0 : array_like, shape (n,)
    U : array_like, shape (m, n_t)
    block : int, optional
        Block length L (default: the number of states, at least 32).

    Returns
    -------
    ndarray, shape (n_out, n_t)
    """
    C = np.asarray(C, dtype=float)
    D = np.asarray(D, dtype=float)
    U = np.asarray(U, dtype=float)
    n, (m, n_t) = disc.Phi.shape[0], U.shape
    p = C.shape[0]
    L = int(block) if block is not None else max(32, n)
    n_blocks = -(-(n_t - 1) // L) if n_t > 1 else 0
    # Ψ_d = C Φ^d, d = 0 … L (rows), and Φ^d G for both input matrices, by repeated products
    psi = np.empty((L + 1, p, n))
    psi[0] = C
    for d in range(1, L + 1):
        psi[d] = psi[d - 1] @ disc.Phi
    # Φ^d [G_now, G_next], d = 0 … L
    powers = np.empty((L + 1, n, 2 * m))
    powers[0] = np.hstack([disc.G_now, disc.G_next])
    for d in range(1, L + 1):
        powers[d] = disc.Phi @ powers[d - 1]
    pow_now, pow_next = powers[..., :m], powers[..., m:]
    phi_L = np.linalg.matrix_power(disc.Phi, L)
    markov_now = psi[:L] @ disc.G_now  # (L, p, m): Ψ_d G_now
    markov_next = psi[: L + 1] @ disc.G_next  # (L+1, p, m): Ψ_d G_next
    T = np.zeros((L, p, L + 1, m))
    j, i = np.tril_indices(L, -1)
    T[j, :, i] += markov_now[j - 1 - i]
    j, i = np.tril_indices(L, 0)
    T[j[i >= 1], :, i[i >= 1]] += markov_next[(j - i)[i >= 1]]
    diag = np.arange(L)
    T[diag, :, diag] += D
    R = np.zeros((n, L + 1, m))
    R[:, :L] += pow_now[L - 1 - np.arange(L)].transpose(1, 0, 2)
    R[:, 1:] += pow_next[L - np.arange(1, L + 1)].transpose(1, 0, 2)
    # inputs of every block, L+1 samples each (one shared with the next block), zero-padded at the end
    padded = np.zeros((m, n_blocks * L + 1))
    padded[:, :n_t] = U
    idx = np.arange(n_blocks)[:, None] * L + np.arange(L + 1)[None, :]
    blocks = padded[:, idx].transpose(1, 2, 0).reshape(n_blocks, (L + 1) * m)  # (n_blocks, (L+1)·m)
    carry = blocks @ R.reshape(n, (L + 1) * m).T  # (n_blocks, n): Σ R_i u_i of every block
    starts = np.empty((n_blocks + 1, n))
    starts[0] = np.asarray(x0, dtype=float)
    for b in range(n_blocks):
        starts[b + 1] = phi_L @ starts[b] + carry[b]
    free = (starts[:n_blocks] @ psi[:L].reshape(L * p, n).T).reshape(n_blocks, L, p)
    forced = (blocks @ T.reshape(L * p, (L + 1) * m).T).reshape(n_blocks, L, p)
    Y = np.empty((p, n_blocks * L + 1))
    Y[:, : n_blocks * L] = (free + forced).reshape(n_blocks * L, p).T
    Y[:, -1] = C @ starts[-1] + D @ padded[:, n_blocks * L]
    return Y[:, :n_t]


def centred_quadratic_columns(A, b, dt_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Exact response over one step to an input interpolated quadratically through three samples.

    With ``u(s)``, ``0 ≤ s ≤ h``, the parabola through ``u_{k−1}, u_k, u_{k+1}`` (at ``s = −h, 0, h``),
    ``∫₀ʰ e^{A(h−s)} b u(s) ds = w_prev u_{k−1} + w_now u_k + w_next u_{k+1}`` with
    ``w_prev = E₂ − E₁/2``, ``w_now = Γ₀ − 2E₂``, ``w_next = E₂ + E₁/2``,
    ``E₁ = Γ₁/h``, ``E₂ = Γ₂/(2h²)``, ``Γ_j = ∫₀ʰ e^{A(h−s)} s^j ds b`` — from one exponential of
    ``[[A, b, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1], [0, 0, 0, 0]]·h`` (Van Loan 1978).  The error of the
    read is third order in ``h`` per step where FOH's is second (a delayed input's second-order read).

    Parameters
    ----------
    A : array_like, shape (n, n)
        State matrix, 1/s.
    b : array_like, shape (n,)
        Input column, state units per input unit and s.
    dt_s : float
        Step h, s (> 0).

    Returns
    -------
    w_prev, w_now, w_next : ndarray, shape (n,)
        Weights of the samples k − 1, k and k + 1, in the units of ``b`` times s.
    """
    h = v.positive_scalar(dt_s, "dt_s", "s")
    A = v.square_matrix(A, "A")
    b = v.finite_array(b, "b", ndim=1)
    n = A.shape[0]
    aug = np.zeros((n + 3, n + 3))
    aug[:n, :n] = A * h
    aug[:n, n] = b * h
    aug[n, n + 1] = aug[n + 1, n + 2] = 1.0  # in the time s/h: w1' = w2, w2' = w3 (a parabola)
    E = linalg.expm(aug)
    gamma0, e1, e2 = E[:n, n], E[:n, n + 1], E[:n, n + 2]
    return e2 - 0.5 * e1, gamma0 - 2.0 * e2, e2 + 0.5 * e1
