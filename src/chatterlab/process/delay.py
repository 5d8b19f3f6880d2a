"""Exact stability of the regenerative cut: the rightmost roots of its delay equation.

With the cut's force input ``b_f = B f`` and displacement output ``c_n = factor · nᵀ C`` at the tool
point (eqs. 1–4), the linear system obeys the retarded delay-differential equation

    x'(t) = (A - k b_f c_nᵀ) x(t) + k b_f c_nᵀ x(t - T),     k = C0·b,   T = 60 / speed_rpm,

whose characteristic roots λ are the zeros of the denominator of eq. 6,

    χ(λ) = 1 + C0·b·G_y(λ)·(1 - e^{-λT}) = 0,      G_y(λ) = c_nᵀ (λI - A)⁻¹ b_f.

The cut is stable when every root has a negative real part.  By default (``method="auto"``) the
roots are found without an eigenproblem that grows with the delay:

1. Starts for Newton: the roots at the previous point of a path (:func:`characteristic_roots_along`,
   each followed as its member N of the family ``λT + Log w(λ) + 2πjN = 0``, ``w = 1 + 1/(k G_y)``);
   else the phase condition ``ωT + arg w(jω) = 2πN``, ``Re λ ≈ −ln|w(jω)|/T`` on the imaginary axis
   (and then on the line through the n-th root found), the sign changes of χ on the real axis, and
   the first-order zero next to every pole of G_y.
2. Newton's method on the scalar χ(λ), with G_y and dG_y/dλ from the poles and residues of the
   full system, polishes every root to machine precision.
3. The argument principle proves that no root is missed: the number of zeros of χ right of a
   line Re λ = σ just left of the n-th root, ``P − Φ/π`` (P poles of G_y right of it, Φ the change
   of arg χ(σ + jω) for ω ≥ 0, certified segment by segment from bounds on χ'), must equal the roots
   found there.  Where it does not, the collocation below (dominant modes, then the full system, at
   M, 2M and 4M nodes) adds starts.

The collocation of the infinitesimal generator of the delay equation on M + 1 Chebyshev nodes of
[-T, 0] (Breda, Maset & Vermiglio, SIAM J. Sci. Comput. 27, 2005) is the reference path
(``method="full"`` or ``"reduced"``) and the last resort.  The delay enters only through the scalar
output ``y = c_nᵀx``, so only the history of y is collocated — a matrix of n + M rows instead of
n(M + 1), without the spurious eigenvalues of histories that never feed back.  M starts from the
delay measured in periods of the fastest of the modes with the largest peaks of G_y and is doubled
until the rightmost roots agree; its eigenvalues are polished by step 2.  ``"reduced"`` collocates
a modal system — the poles of G_y with the largest peaks ``|r_k / Re λ_k|`` and every pole with
``Re λ_k >= 0`` — enlarged by every weakly coupled pole that lies right of (or near) the n-th root
found, since a root may sit next to it.  Modes of the system that the cut neither excites nor
observes (zero residue), or so weakly that their zero of χ cannot be told from the pole, are not
roots; :attr:`CharacteristicRoots.stable` checks them separately.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import Literal

import numpy as np

from chatterlab import _validation as v
from chatterlab.dynamics import StateSpace, Structure
from chatterlab.errors import ModelError
from chatterlab.process._chi import Chi, conjugate_count
from chatterlab.process._collocation import (
    MAX_MATRIX,
    RootSolver,
    chebyshev_generator,
    collocation_roots,
    delay_matrices,
    dominant,
    output_history_generator,
    peaks,
    rightmost,
    with_conjugates,
)
from chatterlab.process._oriented import oriented_system
from chatterlab.process.cut import OrthogonalCut

__all__ = [
    "CharacteristicRoots",
    "characteristic_roots",
    "characteristic_roots_along",
    "chebyshev_generator",
    "output_history_generator",
]

Method = Literal["auto", "full", "reduced"]

_FULL_STATES = 400  # collocate the full system up to this many states ("full" below it for "auto")
_START_DOMINANCE = 0.1  # modes this strong (peak vs the largest) set the starting number of nodes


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
        Chebyshev nodes M of the collocation that gave the starts (0: none was needed).
    method : {"continued", "phase", "reduced", "full"}
        Where Newton's starts came from: the previous point of a path, the phase condition, the
        collocation of the dominant modes, or of the full system.
    n_states_collocated : int
        States of the collocated system (all of them, twice the dominant pairs kept, or 0).
    converged : bool
        True when every root was polished and the roots are complete: certified by the winding
        count (``"auto"``), or collocation roots agreeing as M doubled ("full", "reduced").
    uncoupled_max_real : float
        Largest real part among the system's poles that G_y does not see, or sees so weakly that
        their zero of χ cannot be told from them in floating point (−inf if none), 1/s.
    certified_right_of : float
        σ, 1/s: the winding count of χ(σ + jω) proved that χ has no zeros with Re λ > σ other than
        ``roots`` and their conjugates (nan where it was not proved).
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
    certified_right_of: float = math.nan

    def __repr__(self) -> str:
        state = "stable" if self.stable else "chatter"
        nodes = f", {self.n_nodes} nodes" if self.n_nodes else ""
        return (
            f"CharacteristicRoots({self.speed_rpm:g} rpm, b {1e3 * self.b_m:.4g} mm: {state}, rightmost Re "
            f"{self.rightmost_real:.4g} 1/s at {self.chatter_freq_hz:.1f} Hz; {self.roots.size} roots, "
            f"{self.method}{nodes}{'' if self.converged else ', not converged'})"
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
            "certified_right_of_per_s": self.certified_right_of if math.isfinite(self.certified_right_of) else None,
        }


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
        "auto": Newton from the phase-condition starts, the collocation of the dominant modes and
        then of the full system only where the winding count finds a root missing (the full
        system's collocation alone when the pole–residue form is inaccurate); "full", "reduced":
        the collocation of the full system or of its dominant modes, with node doubling (the
        reference paths).
    point : str or None
        Tool point of the cut's channels.
    n_nodes : int, optional
        Starting number M of Chebyshev nodes (default from the delay and the dominant modes of G_y).

    Returns
    -------
    CharacteristicRoots
        E.g. an SDOF (500 Hz, ζ = 0.03, k = 2·10⁷ N/m, C0 = 10⁹ N/m²) at a lobe minimum and
        b = 2kζ(1+ζ)/C0 has its rightmost root at ``j·2π·514.78`` 1/s (on the stability limit).
    """
    count = _check_options(n_roots, method, n_nodes)
    speed = v.positive_scalar(speed_rpm, "speed_rpm", "rpm")
    width = v.nonnegative_scalar(width_m, "width_m", "m")
    return _Problem(system, cut, point).solve(speed, width, count, method, n_nodes)[0]


def characteristic_roots_along(
    system: Structure | StateSpace,
    cut: OrthogonalCut,
    *,
    speed_rpm,
    width_m,
    point: str | None = "tool",
    n_roots: int = 6,
) -> list[CharacteristicRoots]:
    """Rightmost roots of χ along a path of (speed, width), each point started from the previous one.

    The roots at the previous point, moved by the first-order predictor
    ``dλ = −(∂χ/∂T dT + ∂χ/∂k dk)/χ'`` and by ±2π/T (their neighbours in the family
    ``ωT + arg w = 2πN``), start Newton on χ; the winding count right of a line just left of the
    n-th root certifies that no root was missed — a root entering from the left, or two starts
    reaching the same root — and where it does not, that point is solved afresh as by
    :func:`characteristic_roots` (``method="auto"``).  The oriented system and its poles are
    computed once.  The cost per point is a few vectorised evaluations of χ, not an eigenproblem
    growing with the delay.

    Parameters
    ----------
    system : Structure or StateSpace
        Holds the cut's channels ``point.direction`` as force inputs and displacement outputs.
    cut : OrthogonalCut
    speed_rpm : float or array_like, shape (n_points,)
        Spindle speeds, rpm (> 0), in the order followed.
    width_m : float or array_like, shape (n_points,)
        Widths of cut, m (>= 0); broadcast against ``speed_rpm``.
    point : str or None
        Tool point of the cut's channels.
    n_roots : int
        Number of rightmost roots returned at each point (>= 1).

    Returns
    -------
    list of CharacteristicRoots
        One per point; ``method`` is ``"continued"`` where the previous roots sufficed.
    """
    count = _check_options(n_roots, "auto", None)
    speeds = np.atleast_1d(np.asarray(speed_rpm, dtype=float))
    widths = np.atleast_1d(np.asarray(width_m, dtype=float))
    if speeds.ndim != 1 or widths.ndim != 1 or (speeds.size != widths.size and 1 not in (speeds.size, widths.size)):
        raise ModelError(
            f"speed_rpm, width_m: expected numbers or 1-D arrays of one length, got shapes {speeds.shape} "
            f"and {widths.shape}"
        )
    speeds, widths = np.broadcast_arrays(speeds, widths)
    for i, (speed, width) in enumerate(zip(speeds, widths, strict=True)):
        v.positive_scalar(speed, f"speed_rpm[{i}]", "rpm")
        v.nonnegative_scalar(width, f"width_m[{i}]", "m")
    problem = _Problem(system, cut, point)
    results: list[CharacteristicRoots] = []
    previous = None
    for speed, width in zip(speeds, widths, strict=True):
        result, previous = problem.solve(float(speed), float(width), count, "auto", None, previous)
        results.append(result)
    return results


def _check_options(n_roots: int, method: str, n_nodes: int | None) -> int:
    if int(n_roots) < 1:
        raise ModelError(f"n_roots: expected an integer >= 1, got {n_roots!r}")
    if method not in ("auto", "full", "reduced"):
        raise ModelError(f"method: expected 'auto', 'full' or 'reduced', got {method!r}")
    if n_nodes is not None and int(n_nodes) < 4:
        raise ModelError(f"n_nodes: expected an integer >= 4, got {n_nodes!r}")
    return int(n_roots)


_Previous = tuple[Chi, np.ndarray]  # χ at the previous point and the roots tracked there


class _Problem:
    """The oriented system of one cut, prepared once for the roots at any (speed, width)."""

    def __init__(self, system: Structure | StateSpace, cut: OrthogonalCut, point: str | None) -> None:
        osys = oriented_system(system, cut, point=point)
        if osys.d != 0.0:
            raise ModelError(
                "system: the displacement along the normal has a direct feedthrough of the force; "
                "the delay equation would be of neutral type, which is not supported"
            )
        self.osys, self.c0 = osys, cut.c0
        self.coupled = np.abs(osys.residues) > 1e-12 * max(np.max(np.abs(osys.residues)), np.finfo(float).tiny)
        self.uncoupled = osys.poles[~self.coupled]
        self.uncoupled_max_real = float(np.max(self.uncoupled.real)) if self.uncoupled.size else -math.inf
        self.scale = float(np.max(np.abs(osys.poles))) if osys.poles.size else 1.0
        # Chebyshev interpolation resolves e^{λθ} on [-T, 0] once M exceeds about |λ|T/2; the
        # rightmost roots lie near (somewhat above) the modes with the largest peaks of G_y.
        peak = peaks(osys)
        self.fastest = float(np.max(np.abs(osys.poles[peak >= _START_DOMINANCE * np.max(peak)])))

    def solve(
        self,
        speed: float,
        width: float,
        count: int,
        method: str,
        n_nodes: int | None,
        previous: _Previous | None = None,
    ) -> tuple[CharacteristicRoots, _Previous | None]:
        """The roots at (speed rpm, width m) and what the next point of a path starts from."""
        osys, T, k = self.osys, 60.0 / speed, self.c0 * width

        def result(roots, residual, m, how, n, converged, sigma) -> CharacteristicRoots:
            unseen = self.uncoupled_max_real
            if k != 0.0 and not osys.use_direct:  # and the poles whose zeros Newton cannot tell from them
                unseen = max(unseen, float(np.max(chi.unresolved_poles(roots).real, initial=-math.inf)))
            return CharacteristicRoots(
                roots[:count], residual[:count], speed, width, T, m, how, n, converged, unseen, sigma
            )

        chi = Chi(osys.poles, osys.residues, self.coupled, k, T)
        if k == 0.0:  # no cut: χ ≡ 1, the roots are the poles of G_y
            poles = rightmost(osys.poles[self.coupled], 1.0, count)
            return result(poles, np.zeros(poles.size), 0, "full", 0, True, math.nan), None
        m0 = int(n_nodes) if n_nodes is not None else int(np.ceil(0.75 * self.fastest * T)) + 20
        if method == "auto" and not osys.use_direct:
            found, residual = np.empty(0, dtype=complex), np.empty(0)
            so_far = [found]  # what the later start sets are built around
            for how, m, n, starts in self._starts(chi, m0, 2 * count + 4, previous, so_far):
                # Every attempt keeps the roots found so far: the next one only has to add the missing.
                found, residual = chi.newton(np.concatenate([found, starts]))
                so_far[0] = found
                sigma = _certified_line(chi, found, count)
                if np.isfinite(sigma):
                    return result(found, residual, m, how, n, True, sigma), (chi, found[: 2 * count + 4])
            warnings.warn(
                f"characteristic_roots: the winding count of χ at {speed:g} rpm, b = {width:g} m finds roots that "
                f"neither Newton nor the collocation up to {m} nodes reached; the rightmost roots may be missing",
                stacklevel=3,
            )
            return result(found, residual, m, how, n, False, math.nan), None
        chosen = "full" if method == "full" or (method == "auto" and osys.n_states <= _FULL_STATES) else "reduced"
        solver = RootSolver(osys, k, T, count, self.scale, self.uncoupled)
        if chosen == "full":
            roots, residual, m, n, converged = solver.solve(None, m0)
        else:
            # Collocate the dominant modes; then add every weakly coupled pole that lies right of
            # (or near) the n-th root found — a root may sit next to it — and collocate again.
            candidates = self.coupled & (osys.poles.imag >= 0)
            keep = dominant(osys)
            for _ in range(4):
                roots, residual, m, n, converged = solver.solve(keep, m0)
                edge = roots[count - 1].real if roots.size >= count else -math.inf
                extra = np.setdiff1d(np.flatnonzero(candidates & (osys.poles.real >= edge - abs(edge))), keep)
                if extra.size == 0:
                    break
                keep = with_conjugates(osys.poles, np.concatenate([keep, extra]))
        sigma = math.nan if osys.use_direct else _certified_line(chi, roots, count)
        return result(roots, residual, m, chosen, n, converged, sigma), None

    def _starts(self, chi: Chi, m0: int, wanted: int, previous: _Previous | None, so_far: list[np.ndarray]):
        """Newton's start sets, cheapest first: (how, M, n_states_collocated, starts).

        The previous point's roots followed; the phase condition on the imaginary axis, then on
        the line through the n-th root found (``so_far[0]``: the roots so far) — for roots far from
        the axis (heavy damping, high speed); then the collocation of the dominant modes and of
        the full system at M, 2M and 4M nodes.  The roots next to weakly coupled poles stay there: their
        first-order starts join the first set.
        """
        near_poles = chi.near_pole_starts()
        if previous is not None:
            before, tracked = previous
            yield "continued", 0, 0, np.concatenate([chi.followed(before, tracked), near_poles])
            near_poles = np.empty(0, dtype=complex)
        yield "phase", 0, 0, np.concatenate([chi.phase_starts(wanted), near_poles])
        if so_far[0].size:
            yield "phase", 0, 0, chi.phase_starts(wanted, sigma=float(so_far[0][: wanted // 2][-1].real))
        for keep, how in ((dominant(self.osys), "reduced"), (None, "full")):
            A0, b1, c = delay_matrices(self.osys, chi.k, keep)
            for m in (m0, 2 * m0, 4 * m0):  # the count refused Newton's roots: a last resort, kept bounded
                if A0.shape[0] + m <= MAX_MATRIX:
                    collocated = rightmost(collocation_roots(A0, b1, c, chi.T, m), self.scale, wanted)
                    yield how, m, A0.shape[0], collocated


def _certified_line(chi: Chi, roots: np.ndarray, count: int) -> float:
    """A line Re λ = σ (1/s) right of which χ has exactly the zeros ``roots[:j]`` (j ≥ count) and their
    conjugates, by the winding count; nan if ``roots`` (sorted, rightmost first) lack one.

    σ lies halfway between the last root kept and the next one found (or 10 % of its distance to
    the axis further left), so that the line passes no root closely.  A zero that Newton cannot
    resolve from its pole (:meth:`Chi.unresolved_poles`) counts where the pole lies.
    """
    if roots.size < count:
        return math.nan
    real = roots.real
    tie = 1e-9 * max(abs(roots[count - 1]), 1.0)
    j = count
    while j < roots.size and real[j] >= real[count - 1] - tie:
        j += 1
    if j < roots.size:
        sigma = 0.5 * (real[j - 1] + real[j])
    else:
        sigma = real[j - 1] - max(0.1 * abs(real[j - 1]), 1e-3 * abs(roots[j - 1]), 1e-6)
    zeros = chi.zeros_right_of(sigma)
    unresolved = int(np.count_nonzero(chi.unresolved_poles(roots).real > sigma))
    return sigma if zeros is not None and zeros == conjugate_count(roots[:j]) + unresolved else math.nan
