"""The step loop of :func:`.milling.simulate_milling`: rotating teeth, per-tooth delays, surface memory.

State ``x`` of ``ẋ = A x + B F`` with the tool force ``F`` (x, y) and the tool displacement ``q = C x``.
Tooth j, axial slice i (depth ``a_i``, helix lag ``ψ_i``) sits at ``φ_ji(t) = Ω t + θ_j − ψ_i``; its
edge lies at ``ρ_ji = r_j + u_r(φ)ᵀ q`` (runout ``r_j``, ``u_r = (sin φ, cos φ)``), radially, in the
frame that moves with the feed.  The material boundary it meets, ``σ_ji``, is the one tooth j−1 left
at the same angle one tooth delay ``τ_j`` earlier, brought nearer by the feed of that delay,
``Δ_j = f_z N pitch_j / 2π``::

    σ_ji(t) = L_{j−1,i}(t − τ_j) − Δ_j sin φ_ji(t),     h_ji = ρ_ji − σ_ji,
    L_ji(t) = ρ_ji           in contact (the tooth leaves its own path),
            = σ_ji           out of contact (the older surface stays: the envelope of the passes),

and the force ``F = Σ a_i g_ji h_ji b(φ_ji)``, ``b = (−K_t cos φ − K_r sin φ, K_t sin φ − K_r cos φ)``
(the conventions of :mod:`chatterlab.process.milling`).  ``g_ji`` is the fraction of the sample's cell
``[t_k − h/2, t_k + h/2]`` the edge spends inside the engagement ``[φ_start, φ_exit]``: the force's
integral over an entry or an exit is then second order in ``h`` although the force jumps there.
With loss of contact a tooth cuts only where ``h > 0``; without it, ``L = ρ`` and the force may pull
(the linear delay equation of the exact methods).  Outside the engagement ``L = ρ``: the surface
memory holds where the sample's angle itself is inside (``g > 1/2``), not in the part of a cell that
overlaps an edge — beyond the exit the feed would otherwise pile ``−Δ sin φ > 0`` onto an idle surface
every revolution.

One step (FOH of the force between samples, exact for the linear part, :mod:`.discretize`)::

    x_{k+1} = Φ x_k + G_now F_k + G_next F_{k+1},     F_{k+1} = K_{k+1} q_{k+1} − e_{k+1},

with ``K = Σ c b u_rᵀ``, ``e = Σ c b (σ − r_j)``, ``c = a_i g_ji`` over the teeth in contact: implicit
but linear, ``(I − M K) q_{k+1} = C r − M e`` with ``r = Φ x_k + G_now F_k`` and ``M = C G_next``
(2 × 2).  Contact at ``t_{k+1}`` is decided from the predictor ``q = C (r + G_next F_k)`` (the force
held): first order only at the instants a tooth jumps in or out.  ``L_{j−1}(t − τ_j)`` is read by
cubic Lagrange interpolation of its stored samples (``τ_j ≥ 2h``), from a ring buffer.

This Python loop is the reference (``engine="numpy"``); :mod:`._milling_kernel` is its compiled twin,
taking the same :class:`MillingArrays`.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


class MillingArrays(NamedTuple):
    """Everything a step needs, as float64/int64 arrays and scalars (shared by both loops)."""

    Phi: np.ndarray  # (n_s, n_s)
    G_now: np.ndarray  # (n_s, 2)
    G_next: np.ndarray  # (n_s, 2)
    C: np.ndarray  # (2, n_s)
    M: np.ndarray  # (2, 2) = C G_next
    theta: np.ndarray  # (N,) tooth angles θ_j, rad
    runout: np.ndarray  # (N,) r_j, m
    previous: np.ndarray  # (N,) int: index of tooth j−1
    lag: np.ndarray  # (N,) int: newest stored sample of the cubic read, samples back
    taps: np.ndarray  # (N, 4): its weights, newest first
    feed_advance: np.ndarray  # (N,) Δ_j, m
    psi: np.ndarray  # (S,) helix lag of each slice, rad
    depth: np.ndarray  # (S,) axial depth of each slice, m
    coefficients: np.ndarray  # (3,) K_t, K_r, K_a, N/m²
    window: np.ndarray  # (3,) φ_start, φ_exit, half the angle of one step Ω h / 2, rad
    omega_h: float  # Ω h, rad per step
    loss_of_contact: bool
    ring: int  # samples kept per (tooth, slice)


def window_fraction(phi: np.ndarray, start: float, exit_: float, half: float) -> np.ndarray:
    """Fraction of ``[φ − half, φ + half]`` inside ``[start, exit] (mod 2π)``, 0 … 1."""
    two_pi = 2.0 * np.pi
    lo = phi - half
    lo = lo - two_pi * np.floor(lo / two_pi)
    hi = lo + 2.0 * half
    inside = np.maximum(0.0, np.minimum(hi, exit_) - np.maximum(lo, start))
    inside += np.maximum(0.0, np.minimum(hi, exit_ + two_pi) - np.maximum(lo, start + two_pi))
    return inside / (2.0 * half)


class _Teeth:
    """The teeth × slices at one sample: angles, window weights, the surfaces they meet."""

    def __init__(self, arr: MillingArrays) -> None:
        self.arr = arr
        n_teeth, n_slices = arr.theta.size, arr.psi.size
        self.offset = arr.theta[:, None] - arr.psi[None, :]  # (N, S)
        # the stored surfaces L, sample k at k % ring; before t = 0 the path of a tool at rest
        self.surface = np.repeat(arr.runout[:, None, None], n_slices, axis=1).repeat(arr.ring, axis=2)
        self.read_rows = np.arange(arr.ring)
        self.n_teeth, self.n_slices = n_teeth, n_slices

    def geometry(self, k: int):
        """Angles φ (N, S), weights g, radial unit vectors (sin, cos), force directions b, surfaces σ."""
        arr = self.arr
        phi = k * arr.omega_h + self.offset
        g = window_fraction(phi, arr.window[0], arr.window[1], arr.window[2])
        sin, cos = np.sin(phi), np.cos(phi)
        kt, kr = arr.coefficients[0], arr.coefficients[1]
        bx, by = -kt * cos - kr * sin, kt * sin - kr * cos
        cols = (k - arr.lag[:, None] - np.arange(4)[None, :]) % arr.ring  # (N, 4)
        stored = self.surface[arr.previous[:, None], :, cols]  # (N, 4, S)
        read = np.einsum("jm,jms->js", arr.taps, stored)
        sigma = read - arr.feed_advance[:, None] * sin
        return g, sin, cos, bx, by, sigma

    def contact(self, geometry, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Which (tooth, slice) cut at the displacement ``q`` (m), and their chip h (m)."""
        g, sin, cos, _, _, sigma = geometry
        chip = self.arr.runout[:, None] + sin * q[0] + cos * q[1] - sigma
        cutting = g > 0.0
        if self.arr.loss_of_contact:
            cutting &= chip > 0.0
        return cutting, chip

    def linear_force(self, geometry, cutting: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``K`` (2, 2) and ``e`` (2,) of ``F = K q − e`` for the teeth ``cutting``."""
        g, sin, cos, bx, by, sigma = geometry
        c = np.where(cutting, g * self.arr.depth[None, :], 0.0)
        static = c * (sigma - self.arr.runout[:, None])
        K = np.array(
            [
                [np.sum(c * bx * sin), np.sum(c * bx * cos)],
                [np.sum(c * by * sin), np.sum(c * by * cos)],
            ]
        )
        return K, np.array([np.sum(static * bx), np.sum(static * by)])

    def store(self, k: int, geometry, cutting: np.ndarray, chip: np.ndarray) -> tuple[float, float]:
        """Store ``L(t_k)``; return the axial force Σ a g K_a h (N) and the cutting edges' share Σ g (teeth)."""
        g, _, _, _, _, sigma = geometry
        rho = chip + sigma
        inside = g > 0.5  # the sample's angle itself in the engagement (see the module doc)
        self.surface[:, :, k % self.arr.ring] = np.where(inside & ~cutting, sigma, rho)
        used = np.where(cutting, g, 0.0)
        axial = self.arr.coefficients[2] * float(np.sum(used * self.arr.depth[None, :] * chip))
        return axial, float(np.sum(used)) / self.n_slices


def numpy_loop(arr: MillingArrays, x: np.ndarray, n: int, Q: np.ndarray, F: np.ndarray, engaged: np.ndarray) -> None:
    """Advance ``x`` (rest or given) over ``n`` samples: tool displacement ``Q`` (2, n), force ``F`` (3, n; x, y, axial), teeth in the cut ``engaged`` (n,)."""
    teeth = _Teeth(arr)
    Phi, G_now, G_next, C, M = arr.Phi, arr.G_now, arr.G_next, arr.C, arr.M
    q = C @ x
    geometry = teeth.geometry(0)
    cutting, chip = teeth.contact(geometry, q)
    K, e = teeth.linear_force(geometry, cutting)
    force = K @ q - e
    Q[:, 0], F[:2, 0] = q, force
    F[2, 0], engaged[0] = teeth.store(0, geometry, cutting, chip)
    eye = np.eye(2)
    for k in range(n - 1):
        r = Phi @ x + G_now @ force
        cr = C @ r
        geometry = teeth.geometry(k + 1)
        cutting, _ = teeth.contact(geometry, cr + M @ force)  # the predictor: the force held
        K, e = teeth.linear_force(geometry, cutting)
        q = np.linalg.solve(eye - M @ K, cr - M @ e)
        force = K @ q - e
        x = r + G_next @ force
        _, chip = teeth.contact(geometry, q)
        Q[:, k + 1], F[:2, k + 1] = q, force
        F[2, k + 1], engaged[k + 1] = teeth.store(k + 1, geometry, cutting, chip)
