"""The time-periodic milling problem: the tool-point system, the cut's period, delays and coefficients.

With the tool-point force F (x, y) entering ``ẋ = A x + B F`` and the tool displacement ``q = C x``,
the regenerative force ``F = a Σ_j H_j(φ) (q(t) − q(t − τ_j))`` gives the form of
:mod:`chatterlab.process.milling._floquet` with

* uniform pitch: period Φ = 2π/N (the tooth period), one delay θ = Φ, ``K_1 = −a Σ_j H_j``;
* variable pitch: period Φ = 2π (the spindle period), one delay per tooth θ_j = pitch_j,
  ``K_j = −a H_j``;

and ``K_0 = −Σ_g K_g``.  B and C are reduced to their ranks (a mode along y alone sees one output),
and a large model to the modes the tool point sees.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from chatterlab._lazy import lazy_module
from chatterlab.errors import ModelError
from chatterlab.process.milling._floquet import Mesh
from chatterlab.process.milling.cut import MillingCut

linalg = lazy_module("scipy.linalg")  # imported at first use (chatterlab._lazy)

_RANK_RTOL = 1e-10
_SEEN = 1e-3  # a mode sets the resolution when its peak receptance at the tool is this fraction of the largest
_MAX_STATES = 24  # larger systems are reduced to the modes the tool point sees:
_KEEP_PEAK = 1e-7  # those with a peak receptance of at least this fraction of the largest,
_KEEP_STATIC = 1e-5  # or a static compliance of at least this fraction of the total (dropped modes lose theirs)
_GAUSS = np.polynomial.legendre.leggauss(8)


@dataclass(frozen=True, eq=False)
class ToolSystem:
    """The structure at the tool point in (x, y): ``ẋ = A x + B_r L F``, ``q = U C_r x``.

    Attributes
    ----------
    a, b, c : ndarray
        A (n, n) 1/s, B_r (n, p), C_r (r, n) with p, r the ranks of the force input and displacement output.
    lb, uc : ndarray
        L (p, 2) and U (2, r): ``B = B_r L``, ``C = U C_r``.
    poles : ndarray, complex
        Poles (Im ≥ 0) of the modes the tool sees, rad/s.
    """

    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    lb: np.ndarray
    uc: np.ndarray
    poles: np.ndarray

    @property
    def fastest_rad_s(self) -> float:
        """|λ| of the fastest mode the tool sees, rad/s."""
        return float(np.max(np.abs(self.poles)))

    def receptance(self, omega: np.ndarray) -> np.ndarray:
        """Tool-point receptance in (x, y), m/N, shape (n_freq, 2, 2)."""
        n = self.a.shape[0]
        res = np.linalg.solve(
            1j * omega[:, None, None] * np.eye(n) - self.a, np.broadcast_to(self.b, (omega.size,) + self.b.shape)
        )
        return self.uc @ (self.c @ res) @ self.lb


def _split(matrix: np.ndarray, *, rows: bool) -> tuple[np.ndarray, np.ndarray]:
    """Rank factors: C = U C_r (rows=True) or B = B_r L."""
    u, s, vt = np.linalg.svd(matrix, full_matrices=False)
    rank = int(np.count_nonzero(s > _RANK_RTOL * (s[0] if s.size else 0.0)))
    if rank == 0:
        raise ModelError("model: the tool point is not connected to the structure (zero force input or output)")
    if rows:
        return u[:, :rank], s[:rank, None] * vt[:rank]
    return u[:, :rank] * s[:rank], vt[:rank]


def _modal(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Poles the tool sees and, for a large system, its real modal reduction to them."""
    lam, v = linalg.eig(a)
    w = np.linalg.inv(v)
    residue = np.linalg.norm(c @ v, axis=0) * np.linalg.norm(w @ b, axis=1)
    peak = residue / np.maximum(np.abs(lam.real), 1e-12 * np.abs(lam))
    static = residue / np.abs(lam) ** 2
    upper = lam.imag >= 0
    poles = lam[(peak >= _SEEN * peak.max()) & upper]
    if a.shape[0] <= _MAX_STATES:
        return a, b, c, poles
    keep = np.flatnonzero(((peak >= _KEEP_PEAK * peak.max()) | (static >= _KEEP_STATIC * static.sum())) & upper)
    blocks, rows, cols = [], [], []
    for i in keep:
        wb, cv = w[i] @ b, c @ v[:, i]
        if lam[i].imag == 0:
            blocks.append(np.array([[lam[i].real]]))
            rows.append(wb.real[None])
            cols.append(cv.real[:, None])
        else:
            sigma, om = lam[i].real, lam[i].imag
            blocks.append(np.array([[sigma, -om], [om, sigma]]))
            rows.append(np.vstack([wb.real, wb.imag]))
            cols.append(np.column_stack([2 * cv.real, -2 * cv.imag]))
    return linalg.block_diag(*blocks), np.vstack(rows), np.hstack(cols), poles


def tool_system(model, cut: MillingCut, point: str | None) -> ToolSystem:
    """The :class:`ToolSystem` of a Structure (with ``point``) or StateSpace at the cut's (x, y) channels."""
    ss = cut.tool_state_space(model, point=point)
    a, b, c, poles = _modal(np.asarray(ss.A), np.asarray(ss.B), np.asarray(ss.C))
    if np.any(poles.real >= 0):
        raise ModelError(
            "model: the structure has a mode with no damping or an unstable one; milling stability needs ζ > 0"
        )
    b_r, lb = _split(b, rows=False)
    uc, c_r = _split(c, rows=True)
    return ToolSystem(a, b_r, c_r, lb, uc, poles)


@dataclass(frozen=True, eq=False)
class MillingProblem:
    """A milling cut on a tool-point system: period, delays and coefficient matrices (angles in rad)."""

    system: ToolSystem
    cut: MillingCut

    @property
    def uniform(self) -> bool:
        return self.cut.tool.uniform_pitch

    @property
    def period(self) -> float:
        """Φ: the tooth period for a uniform pitch, the spindle period otherwise, rad."""
        return 2.0 * math.pi / self.cut.tool.teeth if self.uniform else 2.0 * math.pi

    @property
    def delays(self) -> np.ndarray:
        return np.array([self.period]) if self.uniform else np.asarray(self.cut.tool.pitch)

    @property
    def helical(self) -> bool:
        return self.cut.tool.helix_deg > 0.0

    def _groups(self, spindle_angle: np.ndarray, depth: float) -> np.ndarray:
        """H per delay group at the angles, N/m², shape (..., G, 2, 2)."""
        h = self.cut.tooth_matrices(spindle_angle, axial_depth=depth if self.helical else None)
        return h.sum(axis=-3, keepdims=True) if self.uniform else h

    def segments(self, depth: float) -> tuple[list[tuple[float, float, bool]], np.ndarray]:
        """Free and active segments of [0, Φ] and the breakpoints of the coefficients."""
        start, exit_ = self.cut.engagement
        lag = self.cut.tool.lag_angle(depth) if self.helical else 0.0
        theta = self.cut.tool.tooth_angles
        edges = np.array([start, start + lag, exit_, exit_ + lag])[None, :] - theta[:, None]
        points = np.unique(np.concatenate([[0.0, self.period], np.mod(edges.ravel(), self.period)]))
        points = points[np.concatenate([[True], np.diff(points) > 1e-9 * self.period])]
        points[-1] = self.period
        mid = 0.5 * (points[:-1] + points[1:])
        active = np.any(np.abs(self._groups(mid, depth)) > 0.0, axis=(-3, -2, -1))
        segments: list[tuple[float, float, bool]] = []
        for lo, hi, on in zip(points[:-1], points[1:], active, strict=True):
            if segments and segments[-1][2] == bool(on):
                segments[-1] = (segments[-1][0], float(hi), bool(on))
            else:
                segments.append((float(lo), float(hi), bool(on)))
        return segments, points[1:-1]

    def active_angle(self, depth: float) -> float:
        segments, _ = self.segments(depth)
        return sum(hi - lo for lo, hi, on in segments if on)

    def mesh(self, depth: float, max_step: float, order: int, halvings: int) -> Mesh:
        segments, breakpoints = self.segments(depth)
        return Mesh.build(
            self.period, self.delays, segments, breakpoints, max_step=max_step, order=order, halvings=halvings
        )

    def _reduced(self, h: np.ndarray) -> np.ndarray:
        """L H U: the coefficient between the reduced output and input, shape (..., p, r)."""
        return self.system.lb @ h @ self.system.uc

    def interval_coefficients(self, mesh: Mesh, depth: float) -> np.ndarray:
        """−(1/Δφ)∫ L H_g U dφ over each interval per unit depth (K_g/a), shape (E, G, p, r)."""
        width = mesh.hi - mesh.lo
        if not self.helical:
            ints = self.cut.integrated_matrix(
                mesh.lo[:, None] + self.cut.tool.tooth_angles, mesh.hi[:, None] + self.cut.tool.tooth_angles
            )
            h = ints.sum(axis=1, keepdims=True) if self.uniform else ints
            return -self._reduced(h / width[:, None, None, None])
        s, w = _GAUSS  # the helix-averaged H is smooth between breakpoints: Gauss is exact to rounding
        angles = mesh.lo[:, None] + (s + 1.0)[None, :] * 0.5 * width[:, None]
        h = np.einsum("k,ekgij->egij", 0.5 * w, self._groups(angles, depth))
        return -self._reduced(h)

    def node_coefficients(self, mesh: Mesh, depth: float) -> np.ndarray:
        """−L H_g U at :meth:`Mesh.coefficient_angles` per unit depth, shape (E, q, G, p, r)."""
        return -self._reduced(self._groups(mesh.coefficient_angles(), depth))
