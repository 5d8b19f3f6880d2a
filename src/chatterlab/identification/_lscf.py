"""Numerics of :func:`chatterlab.identification.fit_modes`: LSCF poles, stabilisation, LSFD residues.

The stabilisation-diagram types (:class:`PoleStatus`, :class:`StabilizationCriteria`,
:class:`Stabilization`) are public through :mod:`chatterlab.identification`.  The functions work
on a receptance already cut to the band and scaled channel by channel (``H``, shape
``(n_out, n_in, n_freq)``, ``omega`` in rad/s); :mod:`.modal_fit` validates the inputs and undoes
the scaling.

* :func:`lscf_poles` — the least-squares complex-frequency-domain estimator with a right matrix
  fraction ``H(ω) = N(ω) D(ω)⁻¹`` (Guillaume et al. 2003, "PolyMAX"; for one input it is the
  common-denominator LSCF of Guillaume et al. 1998).  ``N_o(ω) = Σ_j Ω_j(ω) β_oj`` (1 × n_in),
  ``D(ω) = Σ_j Ω_j(ω) α_j`` (n_in × n_in), real coefficients, ``Ω_j = exp(jωΔt·j)``,
  ``Δt = π/ω_max``.  The linearised error ``N_o − H_o D`` is minimised in the least-squares sense;
  the numerator coefficients are eliminated through the reduced normal equations
  ``M = Σ_o (T_o − S_oᵀ R⁻¹ S_o)`` with ``R = Re XᴴX``, ``S_o = Re XᴴY_o``, ``T_o = Re Y_oᴴY_o``,
  ``X = [Ω_0 … Ω_p]``, ``Y_o = −[Ω_0 H_o … Ω_p H_o]``, and ``M α = 0`` is solved with
  ``α_p = I``.  The poles are the eigenvalues ``z`` of the block companion matrix of ``D``,
  ``λ = ln(z)/Δt``; the first block of each eigenvector is the participation vector.
* :func:`track` — stabilisation between consecutive orders (frequency, damping, participation MAC).
* :func:`stable_columns` — the modes read off the diagram (one pole per persistent column).
* :func:`lsfd` — the linear least-squares frequency-domain residue fit for given poles, with
  residual terms ``c_k (jω)^k`` (the lower residual ``−L/ω²`` is ``k = −2``, the upper ``U`` is
  ``k = 0``), independent per channel.
* :func:`refine` — variable-projection least squares on the poles: the residues are re-solved by
  :func:`lsfd` at every step, so only ``(ln ω_d, ln σ)`` per pole are iterated.
"""

from __future__ import annotations

import enum
from dataclasses import asdict, dataclass

import numpy as np

from chatterlab import _repr
from chatterlab.errors import ModelError

__all__ = [
    "PoleStatus",
    "StabilizationCriteria",
    "Stabilization",
    "OrderPoles",
    "lscf_poles",
    "track",
    "stable_columns",
    "distinct",
    "lsfd",
    "shares",
    "refine",
]


class PoleStatus(enum.IntEnum):
    """Stabilisation status of a pole against the previous model order."""

    NEW = 0  #: no pole of the previous order within the frequency tolerance
    FREQUENCY = 1  #: frequency stable
    DAMPING = 2  #: frequency and damping stable
    STABLE = 3  #: frequency, damping and participation vector stable


@dataclass(frozen=True)
class StabilizationCriteria:
    """Tolerances of the stabilisation diagram.

    Parameters
    ----------
    freq_tol : float
        Largest relative change of the natural frequency between orders (default 1 %).
    zeta_tol : float
        Largest relative change of the damping ratio (default 10 %: under noise the damping of a
        heavily damped mode jitters by several per cent from order to order).
    mac_min : float
        Smallest MAC of the participation vectors (dimensionless; several inputs only; default
        0.98).
    n_stable : int
        A column of the diagram is a mode when it is stable at ``n_stable`` or more of the upper
        orders (the last ``max(2·n_stable, max_order/4)``; default 5).
    """

    freq_tol: float = 0.01
    zeta_tol: float = 0.1
    mac_min: float = 0.98
    n_stable: int = 5

    def __post_init__(self) -> None:
        for name in ("freq_tol", "zeta_tol"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and 0 < value < 1):
                raise ModelError(f"criteria.{name}: expected a number in (0, 1), got {value!r}")
        if not (isinstance(self.mac_min, (int, float)) and 0 <= self.mac_min <= 1):
            raise ModelError(f"criteria.mac_min: expected a number in [0, 1], got {self.mac_min!r}")
        if not isinstance(self.n_stable, (int, np.integer)) or isinstance(self.n_stable, bool) or self.n_stable < 1:
            raise ModelError(f"criteria.n_stable: expected an integer >= 1, got {self.n_stable!r}")


@dataclass(frozen=True, eq=False)
class Stabilization:
    """The stabilisation diagram: every physical pole of every model order.

    Attributes
    ----------
    order : ndarray of int, shape (n_points,)
        Model order of each pole.
    freq_hz, zeta : ndarray, shape (n_points,)
        Undamped natural frequency (Hz) and damping ratio of each pole.
    status : ndarray of int, shape (n_points,)
        :class:`PoleStatus` values.
    criteria : StabilizationCriteria
    """

    order: np.ndarray
    freq_hz: np.ndarray
    zeta: np.ndarray
    status: np.ndarray
    criteria: StabilizationCriteria

    def __repr__(self) -> str:
        return (
            f"Stabilization(orders {_repr.span(self.order, fmt='.0f')}, {self.freq_hz.size} poles "
            f"{_repr.span(self.freq_hz, 'Hz')})"
        )

    def to_dict(self) -> dict:
        return {
            "order": self.order.tolist(),
            "freq_hz": self.freq_hz.tolist(),
            "zeta": self.zeta.tolist(),
            "status": [PoleStatus(s).name.lower() for s in self.status],
            "criteria": asdict(self.criteria),
        }

    def plot(self, ax=None):
        """Pole frequencies against model order, one marker per :class:`PoleStatus`; returns the axes.

        Parameters
        ----------
        ax : matplotlib Axes, optional
            Axes to draw on; default: a new figure.
        """
        import matplotlib.pyplot as plt

        if ax is None:
            _, ax = plt.subplots(figsize=(8, 4.5))
        styles = {
            PoleStatus.NEW: dict(marker=".", color="0.6", label="new"),
            PoleStatus.FREQUENCY: dict(marker="x", color="tab:blue", label="f stable"),
            PoleStatus.DAMPING: dict(marker="+", color="tab:orange", label="f, ζ stable"),
            PoleStatus.STABLE: dict(marker="o", color="tab:red", mfc="none", label="stable"),
        }
        for status, style in styles.items():
            sel = self.status == status
            if sel.any():
                ax.plot(self.freq_hz[sel], self.order[sel], linestyle="none", ms=5, **style)
        ax.set_xlabel("frequency [Hz]")
        ax.set_ylabel("model order")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper left", fontsize="small")
        return ax


@dataclass(frozen=True, eq=False)
class OrderPoles:
    """Poles of one LSCF model order: ``poles`` (Im > 0, rad/s), ``participation`` (n_in, n)."""

    order: int
    poles: np.ndarray
    participation: np.ndarray


def lscf_poles(omega: np.ndarray, H: np.ndarray, orders: range) -> list[OrderPoles]:
    """Poles (upper half plane) of the LSCF/pLSCF model at every order in ``orders``.

    ``H`` has shape ``(n_out, n_in, n_freq)``; the normal-equation blocks are formed once for the
    highest order, every lower order uses their leading sub-blocks (the basis is hierarchical).
    """
    n_out, n_in, n_freq = H.shape
    p = max(orders)
    dt = np.pi / float(omega[-1])
    X = np.exp(1j * np.outer(omega * dt, np.arange(p + 1)))  # (n_freq, p+1)
    R = (X.conj().T @ X).real
    S, T = [], []
    for o in range(n_out):
        # Y_o(f) = −kron(Ω(f), H_o(f)): column j·n_in + i multiplies α_j[i, :]
        Y = -(X[:, :, None] * H[o].T[:, None, :]).reshape(n_freq, (p + 1) * n_in)
        S.append((X.conj().T @ Y).real)
        T.append((Y.conj().T @ Y).real)
    out = []
    for q in orders:
        m, qn = (q + 1) * n_in, q * n_in
        Rq = R[: q + 1, : q + 1]
        M = np.zeros((m, m))
        for o in range(n_out):
            Sq = S[o][: q + 1, :m]
            M += T[o][:m, :m] - Sq.T @ np.linalg.solve(Rq, Sq)
        alpha = np.linalg.lstsq(M[:qn, :qn], -M[:qn, qn:], rcond=None)[0]  # α_0 … α_{q−1} stacked
        C = np.zeros((qn, qn))
        C[: qn - n_in, n_in:] = np.eye(qn - n_in)
        C[qn - n_in :, :] = -alpha.T
        z, V = np.linalg.eig(C)
        keep = (z.imag > 0) & (np.abs(z) > 0)
        lam = np.log(z[keep]) / dt
        L = V[:n_in, keep]
        L = L / np.maximum(np.linalg.norm(L, axis=0), np.finfo(float).tiny)
        out.append(OrderPoles(q, lam, L))
    return out


def _mac(a: np.ndarray, b: np.ndarray) -> float:
    den = float(np.real(np.vdot(a, a) * np.vdot(b, b)))
    return float(abs(np.vdot(a, b)) ** 2 / den) if den > 0 else 0.0


def track(
    per_order: list[OrderPoles],
    physical: list[np.ndarray],
    *,
    freq_tol: float,
    zeta_tol: float,
    mac_min: float,
) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """Stabilisation status and stable-chain length of every physical pole of every order.

    A pole of order ``q`` is compared with the nearest (in the complex plane) physical pole of order
    ``q − 1``: FREQUENCY if ``|Δf|/f ≤ freq_tol``, DAMPING if also ``|Δζ|/ζ ≤ zeta_tol``, STABLE
    if also the participation vectors have ``MAC ≥ mac_min`` (always true for one input); else NEW.
    The chain length counts the consecutive orders, ending at ``q``, over which it was stable.
    """
    status, chain = [], []
    previous: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None  # poles, participation, chains of q − 1
    for op, phys in zip(per_order, physical):
        lam, L = op.poles[phys], op.participation[:, phys]
        st = np.zeros(lam.size, dtype=np.int8)
        ch = np.zeros(lam.size, dtype=int)
        if previous is not None and previous[0].size and lam.size:
            prev_lam, prev_L, prev_chain = previous
            f, z = np.abs(lam), -lam.real / np.abs(lam)
            fp, zp = np.abs(prev_lam), -prev_lam.real / np.abs(prev_lam)
            # nearest in the complex plane: a spurious pole at the frequency of a heavily damped
            # mode must not stand in for it
            near = np.argmin(np.abs(lam[:, None] - prev_lam[None, :]), axis=1)
            for k, j in enumerate(near):
                if abs(f[k] - fp[j]) > freq_tol * f[k]:
                    continue
                st[k] = PoleStatus.FREQUENCY
                if abs(z[k] - zp[j]) > zeta_tol * z[k]:
                    continue
                st[k] = PoleStatus.DAMPING
                if L.shape[0] > 1 and _mac(L[:, k], prev_L[:, j]) < mac_min:
                    continue
                st[k] = PoleStatus.STABLE
                ch[k] = prev_chain[j] + 1
        status.append(st)
        chain.append(ch)
        previous = lam, L, ch
    return status, chain


def stable_columns(per_order, physical, status, *, freq_tol: float, n_stable: int) -> np.ndarray:
    """One pole per stable column of the diagram, the most persistent columns first.

    Only the upper orders count, the last ``n_w = max(2·n_stable, max_order/4)``: at low orders one
    pole may stand for two close modes.  Stable poles of these orders are grouped into columns
    (within ``freq_tol`` of the column's highest-order pole); a column is kept when it has a stable
    pole at ``n_stable`` or more of the ``n_w`` orders — a noise pole may stabilise for an order or
    two, a mode stays (under noise the damping of a heavily damped mode jitters, so the stable
    orders need not be consecutive).  Each column is represented by its pole of the highest order.
    """
    max_order = per_order[-1].order
    n_window = max(2 * n_stable, max_order // 4)
    centres: list[complex] = []
    orders: list[set] = []
    for op, phys, st in zip(reversed(per_order), reversed(physical), reversed(status)):
        if op.order <= max_order - n_window:
            break
        lam = op.poles[phys]
        for k in np.flatnonzero(st == PoleStatus.STABLE):
            f = abs(lam[k])
            match = [c for c, centre in enumerate(centres) if abs(f - abs(centre)) <= freq_tol * f]
            if match:
                orders[min(match, key=lambda c: abs(lam[k] - centres[c]))].add(op.order)
            else:
                centres.append(lam[k])
                orders.append({op.order})
    keep = sorted((c for c in range(len(centres)) if len(orders[c]) >= n_stable), key=lambda c: -len(orders[c]))
    return np.array([centres[c] for c in keep], dtype=complex)


def distinct(lam: np.ndarray, *, freq_tol: float, zeta_tol: float) -> np.ndarray:
    """``lam`` without the poles that repeat an earlier one within the frequency and damping tolerances."""
    keep: list[int] = []
    f, z = np.abs(lam), -lam.real / np.abs(lam)
    for k in range(lam.size):
        if not any(abs(f[k] - f[j]) <= freq_tol * f[k] and abs(z[k] - z[j]) <= zeta_tol * z[k] for j in keep):
            keep.append(k)
    return lam[np.array(keep, dtype=int)]


def _basis(lam: np.ndarray, omega: np.ndarray, powers: tuple[int, ...]) -> np.ndarray:
    """Columns of the pole–residue model, shape (n_freq, 2 n_modes + n_powers), complex.

    With ``R = a + jb``, ``R/(jω − λ) + R*/(jω − λ*) = a (P + Q) + b j(P − Q)``,
    ``P = 1/(jω − λ)``, ``Q = 1/(jω − λ*)``: two real unknowns per mode and channel; then one
    real coefficient per residual term ``(jω)^k``, ``k`` in ``powers``.
    """
    jw = 1j * omega[:, None]
    P = 1.0 / (jw - lam[None, :])
    Q = 1.0 / (jw - lam.conj()[None, :])
    return np.hstack([P + Q, 1j * (P - Q)] + [jw**k + 0j for k in powers])


def lsfd(lam: np.ndarray, omega: np.ndarray, H: np.ndarray, powers: tuple[int, ...]):
    """Residues and residual terms of every channel for the poles ``lam`` (Im > 0).

    ``H`` shape (n_channels, n_freq); ``powers`` the exponents ``k`` of the residual terms
    ``c_k (jω)^k`` (``−2``: the lower residual ``−L/ω²``, ``c = L``; ``0``: the upper residual).
    Returns ``(residues (n_modes, n_channels) complex, coefficients (n_powers, n_channels),
    misfit (2 n_freq, n_channels))``; the real least-squares problem stacks real and imaginary
    parts, its columns scaled to unit norm for conditioning.
    """
    n = lam.size
    B = _basis(lam, omega, powers)
    A = np.vstack([B.real, B.imag])
    scale = np.linalg.norm(A, axis=0)
    scale[scale == 0] = 1.0
    Y = np.vstack([H.T.real, H.T.imag])
    x = np.linalg.lstsq(A / scale, Y, rcond=None)[0] / scale[:, None]
    misfit = Y - A @ x
    return x[:n] + 1j * x[n : 2 * n], x[2 * n :], misfit


def shares(lam: np.ndarray, omega: np.ndarray, H: np.ndarray, powers: tuple[int, ...]):
    """Energy of each mode's term per channel, ``‖R P + R* Q‖²`` (n_modes, n_channels), and the
    misfit energy per channel (n_channels,), after an :func:`lsfd` fit."""
    residues, _, misfit = lsfd(lam, omega, H, powers)
    jw = 1j * omega[None, :]
    energy = np.empty((lam.size, H.shape[0]))
    for r, l in enumerate(lam):
        term = residues[r][:, None] / (jw - l) + residues[r].conj()[:, None] / (jw - l.conj())
        energy[r] = np.sum(np.abs(term) ** 2, axis=1)
    return energy / np.sum(np.abs(H) ** 2, axis=1)[None, :], np.sum(misfit**2, axis=0) / np.sum(np.abs(H) ** 2, axis=1)


def refine(
    lam0: np.ndarray, omega: np.ndarray, H: np.ndarray, powers: tuple[int, ...]
) -> tuple[np.ndarray, float, float]:
    """Poles minimising the LSFD misfit ``Σ |H − Ĥ(λ)|²`` (variable projection).

    Parameters ``x = (ln ω_d, ln σ)`` per pole keep every pole stable.  The Jacobian is Kaufman's
    approximation of the variable-projection Jacobian, ``J = −P⊥ (∂A/∂x) c``: ``A`` the LSFD
    matrix, ``c`` its solution, ``P⊥`` the projector onto the complement of the range of ``A``;
    ``∂(jω − λ)⁻¹/∂x = (jω − λ)⁻² ∂λ/∂x`` with ``∂λ/∂ln ω_d = jω_d``, ``∂λ/∂ln σ = −σ``.
    Returns the poles and the initial and final misfit norms.
    """
    Y = np.vstack([H.T.real, H.T.imag])
    n = lam0.size
    cache: dict = {}

    def solve(x: np.ndarray):
        key = x.tobytes()
        if key not in cache:
            cache.clear()
            lam = -np.exp(x[1::2]) + 1j * np.exp(x[0::2])
            B = _basis(lam, omega, powers)
            A = np.vstack([B.real, B.imag])
            scale = np.linalg.norm(A, axis=0)
            scale[scale == 0] = 1.0
            U, sv, Vt = np.linalg.svd(A / scale, full_matrices=False)
            rank = int(np.count_nonzero(sv > sv[0] * 1e-13))
            U, sv, Vt = U[:, :rank], sv[:rank], Vt[:rank]
            coef = (Vt.T @ ((U.T @ Y) / sv[:, None])) / scale[:, None]
            cache[key] = (lam, coef, Y - A @ coef, U)
        return cache[key]

    def residual(x: np.ndarray) -> np.ndarray:
        return solve(x)[2].ravel()

    def jacobian(x: np.ndarray) -> np.ndarray:
        lam, coef, _, U = solve(x)
        jw = 1j * omega[:, None]
        J = np.empty((Y.size, 2 * n))
        for r in range(n):
            P2, Q2 = 1.0 / (jw - lam[r]) ** 2, 1.0 / (jw - np.conj(lam[r])) ** 2
            for j, dlam in ((2 * r, 1j * lam[r].imag), (2 * r + 1, lam[r].real)):
                dP, dQ = P2 * dlam, Q2 * np.conj(dlam)
                dM = (dP + dQ) * coef[r][None, :] + 1j * (dP - dQ) * coef[n + r][None, :]  # (n_freq, n_ch)
                dM = np.vstack([dM.real, dM.imag])
                J[:, j] = -(dM - U @ (U.T @ dM)).ravel()
        return J

    x0 = np.ravel(np.column_stack([np.log(lam0.imag), np.log(-lam0.real)]))
    r0 = float(np.linalg.norm(residual(x0)))
    from scipy import optimize  # here: importing scipy.optimize costs ~0.3 s

    sol = optimize.least_squares(residual, x0, jac=jacobian, method="lm", xtol=1e-12, ftol=1e-12)
    lam = -np.exp(sol.x[1::2]) + 1j * np.exp(sol.x[0::2])
    return lam, r0, float(np.linalg.norm(sol.fun))
