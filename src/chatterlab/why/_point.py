"""The chatter points of a system: the lobe minima (eq. 7) and the envelope at a speed (eqs. 7–8).

A *chatter point* is a frequency ω at which the limit width ``b_lim = −1/(2·C0·Re G_y(jω))`` is
taken: a local minimum of ``Re G_y`` (each mode's lobe minimum; the lowest is b_lim,min), or, at a
spindle speed n (rev/s), a root of the phase condition of eq. 8,

    Φ(ω) = ω/(2π n) − N − ε(ω)/(2π) = 0,   ε = (2·arg G_y − π) mod 2π,

on lobe N (the lowest such b_lim is the envelope).  At a point the resolvent vectors of the oriented
state space ``G_y(s) = c (sI − A)⁻¹ b + d`` are kept, ``x = (jωI − A)⁻¹ b`` and
``u = c (jωI − A)⁻¹``: every first-order change of G_y follows from them,
``dG_y = u dA x + u db + dc x + dd``, and ``dG_y/dω = −j u x``.

The minima are located on a grid around the modes G_y sees (:func:`_grid`, from the poles and
residues of one eigen-solution) and refined to rounding by Newton steps on ``d Re G_y/dω = 0``
(direct solves), so the lowest one is :func:`chatterlab.process.b_lim_min`'s b_lim,min.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import linalg

from chatterlab.dynamics import StateSpace, Structure
from chatterlab.errors import ModelError
from chatterlab.process import OrthogonalCut, phase_shift

__all__ = ["ChatterPoint", "OrientedStateSpace", "chatter_points"]


@dataclass(frozen=True, eq=False)
class OrientedStateSpace:
    """``G_y(s) = c (sI − A)⁻¹ b + d`` of a system for a cut (force along f in, displacement along n out).

    ``A`` (n_states, n_states), ``b`` and ``c`` (n_states,), ``d`` m/N.
    """

    A: np.ndarray
    b: np.ndarray
    c: np.ndarray
    d: float

    @classmethod
    def of(cls, system: Structure | StateSpace, cut: OrthogonalCut, point: str | None) -> OrientedStateSpace:
        """The oriented form of ``system`` (a Structure or a StateSpace with the cut's channels)."""
        channels = cut.channels(point)
        if isinstance(system, Structure):
            ss = system.to_state_space(inputs=channels, outputs=channels)
        else:
            ss = system.select(inputs=channels, outputs=channels)
        return cls(
            np.asarray(ss.A),
            np.asarray(ss.B) @ cut.force,
            cut.factor * (cut.normal @ np.asarray(ss.C)),
            float(cut.factor * (cut.normal @ np.asarray(ss.D) @ cut.force)),
        )

    def __call__(self, omega: float) -> complex:
        """``G_y(jω)``, m/N, by one complex solve (ω in rad/s)."""
        x = np.linalg.solve(1j * omega * np.eye(self.A.shape[0]) - self.A, self.b.astype(complex))
        return complex(self.c @ x + self.d)


@dataclass(frozen=True, eq=False)
class ChatterPoint:
    """One chatter point: frequency, G_y, the resolvent vectors and, on the envelope, lobe and speed.

    Attributes
    ----------
    omega : float
        Chatter frequency ω, rad/s.
    gy : complex
        ``G_y(jω)``, m/N (``Re G_y < 0``).
    x, u : ndarray, shape (n_states,), complex
        ``(jωI − A)⁻¹ b`` and ``c (jωI − A)⁻¹``.
    lobe : int or None
        Lobe number N on the envelope; None for a lobe minimum.
    speed_rev_s : float or None
        Spindle speed n, rev/s, on the envelope; None for a lobe minimum.
    """

    omega: float
    gy: complex
    x: np.ndarray
    u: np.ndarray
    lobe: int | None = None
    speed_rev_s: float | None = None

    @property
    def freq_hz(self) -> float:
        return self.omega / (2.0 * math.pi)

    def b_lim(self, c0: float) -> float:
        """The limit width at this point (eq. 7), m."""
        return -1.0 / (2.0 * c0 * self.gy.real)

    def dgy_domega(self) -> complex:
        """``dG_y/dω`` at the point, m/(N·rad/s)."""
        return complex(-1j * (self.u @ self.x))

    def shift_weight(self) -> complex | None:
        """How a change dG_y moves ω along the lobe: ``dω = Im(w · dG_y)`` (None at a lobe minimum).

        From ``dΦ = 0`` with ``Φ = ω/(2πn) − N − ε/(2π)`` and ``dε = 2 Im(dG_y/G_y)``:
        ``dω = Im(dG_y/G_y)/π / (1/(2πn) − Im(G_y'/G_y)/π)``, so ``w = 1/(π·G_y·Φ_ω)``.
        """
        if self.speed_rev_s is None:
            return None
        phi_omega = 1.0 / (2.0 * math.pi * self.speed_rev_s) - (self.dgy_domega() / self.gy).imag / math.pi
        return 1.0 / (math.pi * self.gy * phi_omega)


def _resolvent(oss: OrientedStateSpace, omega: float, **where) -> ChatterPoint:
    n = oss.A.shape[0]
    lu = linalg.lu_factor(1j * omega * np.eye(n) - oss.A, check_finite=False)
    x = linalg.lu_solve(lu, oss.b.astype(complex), check_finite=False)
    u = linalg.lu_solve(lu, oss.c.astype(complex), trans=1, check_finite=False)
    return ChatterPoint(float(omega), complex(oss.c @ x + oss.d), x, u, **where)


def _grid(oss: OrientedStateSpace) -> tuple[np.ndarray, np.ndarray]:
    """Frequencies (Hz) around every mode G_y sees and G_y there, from one eigen-solution of A.

    The grid only *locates* the chatter points (each is then refined by direct solves), so it is
    sparser than :func:`chatterlab.process.frequency_grid`: 500 base points to 2.5 × the highest
    mode, and per mode 33 points over ±4 and 81 over ±40 half-power bandwidths ``2ζ f_n``.
    """
    lam, V = linalg.eig(oss.A, check_finite=False)
    if np.max(lam.real) >= 0.0:
        raise ModelError(
            f"system: not stable without cutting (largest real part of its roots {np.max(lam.real):.4g} 1/s "
            ">= 0); the limit width of eq. 7 does not apply"
        )
    residues = (oss.c @ V) * np.linalg.solve(V, oss.b.astype(complex))
    seen = (lam.imag > 0) & (np.abs(residues) > 1e-12 * np.max(np.abs(residues)))
    if not seen.any():
        raise ModelError("system: G_y sees no oscillating mode, so no width of cut chatters")
    fn = np.abs(lam[seen]) / (2 * math.pi)
    bandwidth = np.maximum(-2.0 * lam[seen].real / np.abs(lam[seen]), 1e-5) * fn
    top = 2.5 * float(np.max(fn))
    parts = [np.linspace(top / 500, top, 500)]
    parts += [fn[:, None] + bandwidth[:, None] * np.linspace(-4.0, 4.0, 33)[None, :]]
    parts += [fn[:, None] + bandwidth[:, None] * np.linspace(-40.0, 40.0, 81)[None, :]]
    f = np.unique(np.concatenate([p.ravel() for p in parts]))
    f = f[(f > 0) & (f <= top)]
    s = 2j * math.pi * f
    g = np.empty(f.size, dtype=complex)
    for start in range(0, f.size, 512):  # bounds the (chunk, n_states) temporary
        g[start : start + 512] = (residues / (s[start : start + 512, None] - lam)).sum(axis=1)
    return f, g + oss.d


def _derivatives(oss: OrientedStateSpace, omega: float) -> tuple[float, float]:
    """``d Re G_y/dω`` and ``d² Re G_y/dω²`` at ω: ``G' = −j u x``, ``G'' = 2 u R x``, ``R = (jωI − A)⁻¹``."""
    n = oss.A.shape[0]
    lu = linalg.lu_factor(1j * omega * np.eye(n) - oss.A, check_finite=False)
    x = linalg.lu_solve(lu, oss.b.astype(complex), check_finite=False)
    u = linalg.lu_solve(lu, oss.c.astype(complex), trans=1, check_finite=False)
    return float((-1j * (u @ x)).real), float((-2.0 * (u @ linalg.lu_solve(lu, x, check_finite=False))).real)


def _minima(oss: OrientedStateSpace, f: np.ndarray, g: np.ndarray) -> list[float]:
    """Refined local minima of Re G_y, rad/s: the roots of ``d Re G_y/dω`` between the grid neighbours.

    A safeguarded Newton iteration (bisection where a step leaves the bracket), to rounding: a
    minimiser of Re G_y alone stops at a relative ω error of about √ε, and the fixed-frequency
    derivatives change on the scale ζω of the peak — a 1e-5 error in the sensitivities of a
    lightly damped mode.
    """
    re = g.real
    valid = (re < 0) & (f > 0)
    inner = np.flatnonzero(valid[1:-1] & (re[1:-1] <= re[:-2]) & (re[1:-1] < re[2:])) + 1
    out = []
    for i in inner:
        lo, hi = 2 * math.pi * f[i - 1], 2 * math.pi * f[i + 1]
        if not (_derivatives(oss, lo)[0] < 0 < _derivatives(oss, hi)[0]):
            continue  # no stationary point inside (a minimum at a pole of the grid's resolution)
        omega = 2 * math.pi * f[i]
        for _ in range(60):
            slope, curvature = _derivatives(oss, omega)
            lo, hi = (omega, hi) if slope < 0 else (lo, omega)
            step = slope / curvature if curvature > 0 else math.inf
            omega = omega - step if lo < omega - step < hi else 0.5 * (lo + hi)
            if abs(step) <= 1e-14 * omega or hi - lo <= 1e-14 * hi:
                break
        out.append(omega)
    return out


def _envelope_roots(oss: OrientedStateSpace, f: np.ndarray, g: np.ndarray, n: float) -> list[tuple[float, int]]:
    """Every root (ω rad/s, lobe N) of the phase condition at speed n rev/s where Re G_y < 0."""
    from scipy.optimize import brentq  # ~0.3 s with scipy.special: where it is used (issue 17)

    valid = (g.real < 0) & (f > 0)
    h = f / n - phase_shift(g) / (2 * math.pi)  # = N on lobe N; ε is continuous where Re G_y < 0
    out = []
    for i in np.flatnonzero(valid[:-1] & valid[1:]):
        lo_n, hi_n = sorted((h[i], h[i + 1]))
        for lobe in range(max(0, math.ceil(lo_n)), math.floor(hi_n) + 1):
            if lobe == lo_n or lobe == hi_n:
                continue  # a root exactly at a grid point is found by the neighbouring interval too

            def phase(w, lobe=lobe):
                return w / (2 * math.pi * n) - lobe - phase_shift(oss(w)) / (2 * math.pi)

            w = brentq(phase, 2 * math.pi * f[i], 2 * math.pi * f[i + 1], xtol=1e-12 * f[i + 1], rtol=1e-14)
            out.append((float(w), lobe))
    return out


def chatter_points(
    system: Structure | StateSpace, cut: OrthogonalCut, *, point: str | None, speed_rpm: float | None = None
) -> list[ChatterPoint]:
    """The chatter points of ``system``, lowest limit width first (see the module docstring).

    ``speed_rpm=None``: the refined lobe minima (the first is b_lim,min); otherwise the roots of
    the phase condition at that speed (the first is the envelope there).
    """
    oss = OrientedStateSpace.of(system, cut, point)
    f, g = _grid(oss)
    if speed_rpm is None:
        points = [_resolvent(oss, w) for w in _minima(oss, f, g)]
        if not points and (g.real < 0).any():  # the minimum lies on the grid's edge
            i = int(np.argmin(np.where(g.real < 0, g.real, np.inf)))
            points = [_resolvent(oss, 2 * math.pi * f[i])]
    else:
        n = float(speed_rpm) / 60.0
        if not n > 0:
            raise ModelError(f"speed_rpm: expected a spindle speed > 0 rpm, got {speed_rpm!r}")
        points = [_resolvent(oss, w, lobe=lobe, speed_rev_s=n) for w, lobe in _envelope_roots(oss, f, g, n)]
    points = [p for p in points if p.gy.real < 0]
    if not points:
        raise ModelError(
            "system: Re G_y >= 0 at every frequency"
            + ("" if speed_rpm is None else f" on every lobe at {speed_rpm} rpm")
            + ", so no width of cut chatters and b_lim has no sensitivity"
        )
    return sorted(points, key=lambda p: p.gy.real)
