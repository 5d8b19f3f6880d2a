"""The limiting mode: which modes make ``Re G_y`` negative at the chatter frequency (paper eqs. 2, 7, 8).

The oriented receptance (eq. 2) of a system ``x' = A x + B u`` is ``G_y(s) = c (sI − A)⁻¹ b + d``
with ``b = B f`` and ``c = factor · nᵀ C`` (:mod:`chatterlab.process`).  With ``A = V Λ V⁻¹`` it is a
sum over the modes,

    G_y(jω) = Σ_k g_k(jω) + d,    g_k(jω) = r_k/(jω − λ_k) + r̄_k/(jω − λ̄_k),    r_k = (c v_k)(w_k b),

a mode being a complex-conjugate pair of roots (an over-damped real root is a mode of its own, with
one term).  At the stability limit b_lim = −1/(2·C0·Re G_y(jω_c)) (eq. 7), so the *share* of mode k,
``Re g_k(jω_c) / Re G_y(jω_c)``, is its share of 1/b_lim: the shares (and the feed-through's) sum to 1;
a mode with a share above 1/2 sets the limit, a negative share stabilises.

The chatter frequency ω_c is that of the lowest limit (``Re G_y`` at its most negative, b_lim,min)
or, at a chosen spindle speed, that of the lobe forming the envelope there (eq. 8), solved exactly
on that lobe.  Each mode's shape is its right eigenvector, scaled so that the tool moves by 1 (per
unit) along the chip-thickness normal n: ``c v_k / factor = 1`` (a mode the tool does not see along n
keeps LAPACK's unit-norm scaling; it contributes nothing to G_y).
"""

from __future__ import annotations

import math
import re
import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Literal

import numpy as np
from scipy import linalg

from chatterlab import _repr
from chatterlab._threads import small_blas
from chatterlab.dynamics import StateSpace, Structure
from chatterlab.errors import ModelError
from chatterlab.process import OrthogonalCut, lobes, oriented_receptance, phase_shift

__all__ = ["LimitingMode", "limiting_mode"]

DOMINANT_SHARE = 0.05  # modes with at least this share of Re G_y (either sign) are listed as dominant


@dataclass(frozen=True, eq=False)
class _Decomposition:
    """The oriented system in modal form: one representative root (Im λ ≥ 0) per mode."""

    A: np.ndarray
    b: np.ndarray
    c: np.ndarray
    d: float
    factor: float
    poles: np.ndarray  # (n_modes,) complex, Im >= 0
    residues: np.ndarray  # (n_modes,) complex
    paired: np.ndarray  # (n_modes,) bool: a conjugate pair (two terms) or a real root (one)
    vectors: np.ndarray  # (n_states, n_modes) right eigenvectors, scaled so that c v / factor = 1

    def terms(self, omega: float) -> np.ndarray:
        """``g_k(jω)`` per mode, m/N."""
        s = 1j * omega
        g = self.residues / (s - self.poles)
        return g + np.where(self.paired, np.conj(self.residues) / (s - np.conj(self.poles)), 0.0)

    def gy(self, omega) -> np.ndarray:
        """``G_y(jω)`` from the modal sum, m/N, for an array of ω (rad/s)."""
        s = 1j * np.atleast_1d(np.asarray(omega, dtype=float))[:, None]
        g = self.residues / (s - self.poles) + np.where(
            self.paired, np.conj(self.residues) / (s - np.conj(self.poles)), 0
        )
        return g.sum(axis=1) + self.d

    def direct(self, omega: float) -> complex:
        """``G_y(jω)`` by one linear solve (no eigenvectors): the reference the modal sum must meet."""
        return complex(self.c @ self.state_response(omega) + self.d)

    def state_response(self, omega: float) -> np.ndarray:
        """``x̂ = (jωI − A)⁻¹ b``: the states per unit cutting force at ω (rad/s)."""
        n = self.A.shape[0]
        with small_blas(n):
            return np.linalg.solve(1j * omega * np.eye(n) - self.A, self.b.astype(complex))


def _decompose(system: Structure | StateSpace, cut: OrthogonalCut, point: str | None) -> _Decomposition:
    channels = cut.channels(point)
    if isinstance(system, Structure):
        ss = system.to_state_space(inputs=channels, outputs=channels)
    else:
        missing = [ch for ch in channels if ch not in system.inputs or ch not in system.outputs]
        if missing:
            raise ModelError(
                f"system: the cut needs the channels {list(channels)} as inputs and outputs; missing {missing}"
            )
        ss = system.select(inputs=channels, outputs=channels)
    A = np.asarray(ss.A)
    b = ss.B @ cut.force
    c = cut.factor * (cut.normal @ ss.C)
    d = float(cut.factor * (cut.normal @ ss.D @ cut.force))
    with small_blas(A.shape[0]):
        lam, V = linalg.eig(A, check_finite=False)
        left = np.linalg.solve(V, b.astype(complex))
    # LAPACK returns the roots of a real matrix as exact conjugate pairs: keep Im >= 0, the partner's
    # residue and vector are the conjugates.
    keep = lam.imag >= 0
    lam, V, left = lam[keep], V[:, keep], left[keep]
    order = np.argsort(np.abs(lam), kind="stable")
    lam, V, left = lam[order], V[:, order], left[order]
    tool = c @ V / cut.factor
    seen = np.abs(tool) > 1e-300
    vectors = V / np.where(seen, tool, 1.0)
    residues = (c @ V) * left
    return _Decomposition(A, b, c, d, cut.factor, lam, residues, lam.imag > 0, vectors)


@dataclass(frozen=True, eq=False)
class LimitingMode:
    """The chatter frequency, each mode's share of ``Re G_y`` there, and the modes' shapes.

    Attributes
    ----------
    at : {"minimum", "speed"}
        At b_lim,min (the most negative ``Re G_y``) or on the envelope at :attr:`speed_rpm`.
    speed_rpm : float or None
        Spindle speed, rpm (None at the minimum: every lobe touches it, at its own speed).
    lobe : int or None
        Lobe number N of the envelope at :attr:`speed_rpm` (None at the minimum).
    b_lim_m : float
        Limit width of cut there (eq. 7), m.
    chatter_freq_hz : float
        Chatter frequency f_c, Hz.
    gy : complex
        ``G_y(jω_c)`` by a direct solve, m/N.
    feedthrough : float
        ``d`` of the oriented system, m/N (0 for a structure).
    freq_hz, zeta : ndarray, shape (n_modes,)
        Undamped natural frequency ``|λ|/2π`` (Hz) and damping ratio ``−Re λ/|λ|`` of each mode,
        ascending (over-damped real roots included, ζ ≥ 1).
    eigenvalues : ndarray, shape (n_modes,), complex
        The root λ of each mode with ``Im λ ≥ 0``, 1/s.
    contributions : ndarray, shape (n_modes,), complex
        ``g_k(jω_c)``, m/N; ``contributions.real.sum() + feedthrough`` is ``Re G_y``.
    coordinates : tuple of str
        Labels of the rows of :attr:`shapes` (the structure's DOFs, or the state space's states).
    shapes : ndarray, shape (n_coordinates, n_modes), complex
        Mode shapes scaled to a unit tool displacement along the cut's normal n (m/m, rad/m).
    point_shapes : mapping of str to ndarray (n_directions, n_modes)
        The shapes at the model's named points (empty for a state space without a structure).
    point_directions : mapping of str to tuple of str
        Direction labels of the rows of each point's shape.
    """

    at: Literal["minimum", "speed"]
    speed_rpm: float | None
    lobe: int | None
    b_lim_m: float
    chatter_freq_hz: float
    gy: complex
    feedthrough: float
    freq_hz: np.ndarray
    zeta: np.ndarray
    eigenvalues: np.ndarray
    contributions: np.ndarray
    coordinates: tuple[str, ...]
    shapes: np.ndarray
    point_shapes: Mapping[str, np.ndarray] = field(default_factory=dict)
    point_directions: Mapping[str, tuple[str, ...]] = field(default_factory=dict)

    def __repr__(self) -> str:
        k = self.index
        where = "b_lim,min" if self.speed_rpm is None else f"{self.speed_rpm:.0f} rpm (N = {self.lobe})"
        return (
            f"LimitingMode(at {where}: b_lim {1e3 * self.b_lim_m:.4g} mm, f_c {self.chatter_freq_hz:.1f} Hz; "
            f"mode {k + 1} of {self.freq_hz.size} at {self.freq_hz[k]:.1f} Hz, ζ {100 * self.zeta[k]:.3g} %, "
            f"share {100 * self.shares[k]:.1f} %; modes {_repr.span(self.freq_hz, 'Hz')})"
        )

    @property
    def shares(self) -> np.ndarray:
        """``Re g_k / Re G_y`` per mode (dimensionless); with ``feedthrough / Re G_y`` they sum to 1."""
        return self.contributions.real / self.gy.real

    @property
    def ranking(self) -> np.ndarray:
        """Mode indices by share, largest (most destabilising) first."""
        return np.argsort(-self.shares, kind="stable")

    @property
    def index(self) -> int:
        """Index of the limiting mode: the largest share of ``Re G_y``."""
        return int(self.ranking[0])

    @property
    def dominant(self) -> np.ndarray:
        """Indices of the modes with a share of at least ±5 %, largest first (at least the limiting one)."""
        ranked = self.ranking
        keep = np.abs(self.shares[ranked]) >= DOMINANT_SHARE
        keep[0] = True
        return ranked[keep]

    def mode_dict(self, k: int) -> dict:
        """Mode ``k``: frequency, damping, contribution, share and its shape at the points (JSON-ready).

        Parameters
        ----------
        k : int
            Mode index (0-based, as in :attr:`freq_hz`).
        """
        return {
            "mode": int(k) + 1,
            "freq_hz": float(self.freq_hz[k]),
            "damped_freq_hz": float(self.eigenvalues[k].imag / (2 * np.pi)),
            "zeta": float(self.zeta[k]),
            "re_contribution_m_per_n": float(self.contributions[k].real),
            "im_contribution_m_per_n": float(self.contributions[k].imag),
            "share": float(self.shares[k]),
            "point_shapes": {
                name: {
                    d: {"abs": float(abs(z)), "phase_deg": float(np.degrees(np.angle(z)))}
                    for d, z in zip(self.point_directions[name], shape[:, k])
                }
                for name, shape in self.point_shapes.items()
            },
        }

    def to_dict(self) -> dict:
        """Plain-Python summary: the limit, every mode's frequency, damping and share, the dominant modes' shapes."""
        return {
            "at": self.at,
            "speed_rpm": self.speed_rpm,
            "lobe": self.lobe,
            "b_lim_m": self.b_lim_m,
            "chatter_freq_hz": self.chatter_freq_hz,
            "re_gy_m_per_n": self.gy.real,
            "im_gy_m_per_n": self.gy.imag,
            "feedthrough_m_per_n": self.feedthrough,
            "limiting_mode": self.index + 1,
            "modes": {
                "freq_hz": self.freq_hz.tolist(),
                "zeta": self.zeta.tolist(),
                "share": self.shares.tolist(),
            },
            "dominant": [self.mode_dict(int(k)) for k in self.dominant],
        }


def _minimum(dec: _Decomposition, freq_hz: np.ndarray, gy: np.ndarray) -> float:
    """ω_c, rad/s, of the most negative ``Re G_y``: the grid's lowest local minima, refined on the modal sum."""
    re = np.where((gy.real < 0) & (freq_hz > 0), gy.real, np.inf)
    if not np.isfinite(re).any():
        raise ModelError(
            "system: Re G_y >= 0 at every frequency, so no width of cut chatters; check the cut's normal/force directions"
        )
    inner = np.flatnonzero((re[1:-1] <= re[:-2]) & (re[1:-1] <= re[2:])) + 1
    candidates = np.union1d(inner[np.argsort(re[inner])[:5]], [int(np.argmin(re))])
    best_f, best_re = float(freq_hz[int(np.argmin(re))]), float(np.min(re))
    for i in candidates:
        lo, hi = freq_hz[max(i - 1, 0)], freq_hz[min(i + 1, freq_hz.size - 1)]
        if hi <= lo:
            continue
        from scipy import optimize  # here: importing scipy.optimize costs ~0.3 s

        fit = optimize.minimize_scalar(
            lambda f: float(dec.gy(2 * np.pi * f)[0].real),
            bounds=(lo, hi),
            method="bounded",
            options={"xatol": 1e-9 * hi},
        )
        if fit.fun < best_re:
            best_f, best_re = float(fit.x), float(fit.fun)
    return 2 * np.pi * best_f


def _on_lobe(dec: _Decomposition, f0: float, lobe: int, speed_rpm: float) -> float:
    """ω_c, rad/s, where lobe N passes exactly through ``speed_rpm`` (eq. 8), from the envelope's f0.

    Solves ``N + ε(f)/2π − 60 f/n = 0`` near f0 (ε is continuous where Re G_y < 0); f0 if no bracket.
    """

    def residual(f: float) -> float:
        g = dec.gy(2 * np.pi * f)[0]
        return lobe + float(phase_shift(g)) / (2 * np.pi) - 60.0 * f / speed_rpm if g.real < 0 else math.nan

    r0 = residual(f0)
    for width in (1e-6, 1e-5, 1e-4, 1e-3, 1e-2):
        for lo, hi in ((f0 * (1 - width), f0), (f0, f0 * (1 + width))):
            r_lo, r_hi = (r0, residual(hi)) if lo == f0 else (residual(lo), r0)
            if np.isfinite(r_lo) and np.isfinite(r_hi) and r_lo * r_hi <= 0:
                from scipy import optimize  # here: importing scipy.optimize costs ~0.3 s

                return 2 * np.pi * float(optimize.brentq(residual, lo, hi, xtol=1e-12 * f0, rtol=1e-15))
    return 2 * np.pi * f0


def _envelope_at(system, dec: _Decomposition, cut: OrthogonalCut, point: str | None, speed_rpm) -> tuple[float, int]:
    """ω_c (rad/s) and lobe N of the envelope at ``speed_rpm``."""
    s = float(speed_rpm)
    if not math.isfinite(s) or s <= 0:
        raise ModelError(f"speed_rpm: expected a spindle speed > 0 rpm, got {speed_rpm!r}")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        diagram = lobes(system, cut, speed_rpm=[s], point=point)
    for w in caught:
        text = str(w.message)
        needed = re.search(r"needs (\d+) lobes; computing N = 0…(\d+) only", text)
        if needed:  # lobes() computed fewer lobes than reach this speed: its envelope there is not the limit
            lowest = s * int(needed[1]) / int(needed[2])
            raise ModelError(
                f"speed_rpm: {s:g} rpm needs {needed[1]} lobes, more than the {needed[2]} computed; "
                f"expected a speed of at least {lowest:.4g} rpm"
            )
        warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    i = int(np.flatnonzero(diagram.speed_rpm == s)[0])
    if not np.isfinite(diagram.b_lim_envelope_m[i]):
        raise ModelError(f"speed_rpm: no lobe reaches {s:g} rpm (the cut is stable at any width there)")
    lobe = int(diagram.lobe_envelope[i])
    return _on_lobe(dec, float(diagram.chatter_freq_hz_envelope[i]), lobe, s), lobe


def _state_rows(system, structure: Structure | None) -> tuple[tuple[str, ...], np.ndarray | None]:
    """Labels of the shape rows and the state indices of the structure's DOFs (None: all states)."""
    if isinstance(system, Structure):
        return system.dofs, np.arange(system.n_dof)
    if structure is not None:
        where = {name: i for i, name in enumerate(system.states)}
        if all(d in where for d in structure.dofs):
            return structure.dofs, np.array([where[d] for d in structure.dofs])
    return system.states, None


def analyse(
    system: Structure | StateSpace,
    cut: OrthogonalCut,
    *,
    point: str | None = "tool",
    speed_rpm: float | None = None,
    structure: Structure | None = None,
) -> tuple[LimitingMode, _Decomposition, np.ndarray | None]:
    """:func:`limiting_mode` and what the energy split needs: the modal form and the DOF rows of the states."""
    if not isinstance(cut, OrthogonalCut):
        raise ModelError(f"cut: expected an OrthogonalCut, got {type(cut).__name__}")
    if not isinstance(system, (Structure, StateSpace)):
        raise ModelError(f"system: expected a Structure or StateSpace, got {type(system).__name__}")
    if structure is None and isinstance(system, Structure):
        structure = system
    dec = _decompose(system, cut, point)
    if speed_rpm is None:
        grid = oriented_receptance(system, cut, point=point)  # refuses a system unstable without cutting
        omega, lobe = _minimum(dec, grid.freq_hz, grid.values[0, 0]), None
    else:  # lobes() refuses a system unstable without cutting with the same message
        omega, lobe = _envelope_at(system, dec, cut, point, speed_rpm)
    gy = dec.direct(omega)
    coordinates, rows = _state_rows(system, structure)
    shapes = dec.vectors if rows is None else dec.vectors[rows]
    if structure is not None and rows is not None:
        point_shapes = {name: p.matrix @ shapes for name, p in structure.points.items()}
        directions = {name: p.directions for name, p in structure.points.items()}
    else:
        point_shapes, directions = {}, {}
    for array in (shapes, *point_shapes.values()):
        array.setflags(write=False)
    lam = dec.poles
    result = LimitingMode(
        at="minimum" if speed_rpm is None else "speed",
        speed_rpm=None if speed_rpm is None else float(speed_rpm),
        lobe=lobe,
        b_lim_m=-1.0 / (2.0 * cut.c0 * gy.real) if gy.real < 0 else math.inf,
        chatter_freq_hz=omega / (2 * np.pi),
        gy=gy,
        feedthrough=dec.d,
        freq_hz=np.abs(lam) / (2 * np.pi),
        zeta=-lam.real / np.abs(lam),
        eigenvalues=lam,
        contributions=dec.terms(omega),
        coordinates=tuple(coordinates),
        shapes=shapes,
        point_shapes=MappingProxyType(point_shapes),
        point_directions=MappingProxyType(directions),
    )
    return result, dec, rows


def limiting_mode(
    system: Structure | StateSpace,
    cut: OrthogonalCut,
    *,
    point: str | None = "tool",
    speed_rpm: float | None = None,
    structure: Structure | None = None,
) -> LimitingMode:
    """The chatter frequency at b_lim,min (or at ``speed_rpm``) and each mode's share of ``Re G_y`` there.

    Parameters
    ----------
    system : Structure or StateSpace
        The machine (stable without cutting), e.g. ``machine.system()`` with its drives coupled.
    cut : OrthogonalCut
        Cutting force constant C0 (N/m²) and the normal and force directions of eq. 2.
    point : str or None
        Tool point whose channels ``point.direction`` the cut refers to.
    speed_rpm : float, optional
        Spindle speed, rpm: the limit on the lobe envelope there (default: at b_lim,min).
    structure : Structure, optional
        For a state space (structure + drives, :func:`chatterlab.drive.couple`): the structure whose
        DOFs are states of it, so that the shapes are given on its DOFs and points.

    Returns
    -------
    LimitingMode
        ``contributions.real.sum() + feedthrough == gy.real`` (to rounding).

    Examples
    --------
    An SDOF tool, 500 Hz, ζ = 3 %, k = 2·10⁷ N/m, C0 = 2000 N/mm²: one mode holds all of ``Re G_y``
    at f_c = f_n·√(1 + 2ζ) and b_lim,min = 2kζ(1 + ζ)/C0.

    >>> from chatterlab.dynamics import Structure
    >>> lm = limiting_mode(Structure.from_modal([500.0], [0.03], k=[2e7]), OrthogonalCut.single(2e9))
    >>> print(f"{lm.chatter_freq_hz:.2f} Hz, {lm.b_lim_m * 1e3:.4f} mm, share {lm.shares[0]:.3f}")
    514.78 Hz, 0.6180 mm, share 1.000
    """
    return analyse(system, cut, point=point, speed_rpm=speed_rpm, structure=structure)[0]
