"""Exact milling stability: Floquet multipliers of the time-periodic delay equation, critical depths.

The linear regenerative milling equation of a structure ``ẋ = A x + B F``, ``q = C x`` at the tool,

    ẋ(t) = A x(t) + a B Σ_j H_j(Ωt) C (x(t) − x(t − τ_j)),

has coefficients of period T (the tooth period 60/(N·speed_rpm) for a uniform pitch, the spindle
period for a variable one, with one delay τ_j = pitch_j/Ω per tooth).  Its period map (monodromy
operator) Φ(a, Ω) decides stability: the cut is stable at depth a when every Floquet multiplier μ
(eigenvalue of Φ) has |μ| < 1 (Insperger & Stépán 2011, ch. 2).  At the limit the *critical*
multiplier crosses the unit circle

* as a complex pair μ = e^{±iωT}: a (secondary) Hopf bifurcation — quasi-periodic chatter at
  f = ±ω/2π + k/T;
* at μ = −1: a flip (period doubling) — chatter at f = (k + ½)/T, typical of low radial immersion
  (Davies et al. 2002; Insperger et al. 2003), which averaged (ZOA) methods miss.

Φ is built by two independent methods (:mod:`chatterlab.process.milling._floquet`): first-order
semi-discretisation (``"sdm"``, Insperger & Stépán 2004, exact interval averages of H) or spectral
elements (``"spectral"``, Chebyshev collocation).  Only the teeth-in-the-cut part of the period is
discretised; the free flight is one exact exponential.  The resolution follows the physics: the
interval length (SDM) or element length (spectral) is a fraction of the period of the fastest mode the
tool sees, and every critical depth is checked by refinement (SDM: half the interval, error estimate
``|a_h − a_{h/2}|/3`` for the observed order 2; spectral: four more nodes per element, error
``|a_q − a_{q+4}|``) until the estimate is below ``rtol``.

The critical depth a_lim(Ω) is the root of log ρ(a) = 0 (ρ the spectral radius), bracketed by a
geometric ladder from the zero-order (ZOA) limit and refined by the Illinois method, all speeds at
once (vectorised); :func:`milling_stability_map` gives ρ on a (speed, depth) grid.

References: T. Insperger, G. Stépán, *Updated semi-discretization method for periodic
delay-differential equations with discrete delay*, Int. J. Numer. Meth. Eng. 61 (2004) 117–141;
T. Insperger, G. Stépán, *Semi-Discretization for Time-Delay Systems*, Springer (2011);
F. A. Khasawneh, B. P. Mann, *A spectral element approach for the stability of delay systems*,
Int. J. Numer. Meth. Eng. 87 (2011) 566–592; P. V. Bayly, J. E. Halley, B. P. Mann, M. A. Davies,
*Stability of interrupted cutting by temporal finite element analysis*, J. Manuf. Sci. Eng. 125 (2003).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import Literal

import numpy as np

from chatterlab import _validation as v
from chatterlab._lazy import lazy_module
from chatterlab._threads import small_blas
from chatterlab.errors import ModelError
from chatterlab.process.milling._floquet import sdm_monodromy, spectral_monodromy
from chatterlab.process.milling._problem import MillingProblem, tool_system
from chatterlab.process.milling.cut import MillingCut
from chatterlab.process.milling.results import FloquetMultipliers, MillingStability, StabilityMap, bifurcation

linalg = lazy_module("scipy.linalg")  # imported at first use (chatterlab._lazy)

__all__ = [
    "SemiDiscretisation",
    "SpectralElements",
    "floquet_multipliers",
    "milling_stability",
    "milling_stability_map",
]

MethodName = Literal["sdm", "spectral"]

_LADDER = 1.5  # depth ratio of the bracketing ladder
_FINE_LADDER = 1.03  # ... and of the ladder around the previous resolution's limit
_MAX_LADDER = 40
_ROOT_RTOL = 2e-5  # relative tolerance of the root in depth (far below any rtol of the curve)
_ROOT_FTOL = 1e-6  # ... or |log ρ| below this (d log ρ / d log a is of order 1)
_MAX_REFINEMENTS = 4
_BINS = 8  # speeds whose longest step is within e^{1/8} share a mesh (at most 12 % finer than asked)


@dataclass(frozen=True)
class SemiDiscretisation:
    """First-order semi-discretisation: intervals per period of the fastest mode the tool sees.

    Parameters
    ----------
    steps_per_period : float
        Intervals per natural period 2π/|λ_max| of the fastest mode at the tool (dimensionless, > 0);
        refinement halves the interval.
    """

    steps_per_period: float = 16.0

    def __post_init__(self) -> None:
        v.positive_scalar(self.steps_per_period, "steps_per_period")

    name = "sdm"

    def max_step(self, omega_fast: float, spindle: float) -> float:
        """Longest interval, rad of spindle angle (spindle speed in rad/s, |λ_max| in rad/s)."""
        return spindle * 2.0 * math.pi / (omega_fast * self.steps_per_period)

    def resolution(self, level: int) -> tuple[int, int]:
        """(polynomial order, halvings of every interval) at refinement ``level``."""
        return 1, level

    def error(self, coarse: np.ndarray, fine: np.ndarray) -> np.ndarray:
        """Estimated relative error of the fine value (order 2, step ratio 2)."""
        return np.abs(fine - coarse) / (3.0 * np.abs(fine))


@dataclass(frozen=True)
class SpectralElements:
    """Chebyshev spectral elements: element length and polynomial degree.

    Parameters
    ----------
    elements_per_period : float
        Elements per natural period of the fastest mode the tool sees (dimensionless, > 0).
    order : int
        Polynomial degree q per element (≥ 2); refinement adds 4.
    """

    elements_per_period: float = 1.0
    order: int = 8

    def __post_init__(self) -> None:
        v.positive_scalar(self.elements_per_period, "elements_per_period")
        if isinstance(self.order, bool) or not isinstance(self.order, int) or self.order < 2:
            raise ModelError(f"order: expected a whole number >= 2, got {self.order!r}")

    name = "spectral"

    def max_step(self, omega_fast: float, spindle: float) -> float:
        """Longest element, rad of spindle angle (spindle speed in rad/s, |λ_max| in rad/s)."""
        return spindle * 2.0 * math.pi / (omega_fast * self.elements_per_period)

    def resolution(self, level: int) -> tuple[int, int]:
        """(polynomial order, halvings of every element) at refinement ``level``."""
        return self.order + 4 * level, 0

    def error(self, coarse: np.ndarray, fine: np.ndarray) -> np.ndarray:
        """Estimated relative error of the fine value: the change itself (spectral convergence)."""
        return np.abs(fine - coarse) / np.abs(fine)


Method = SemiDiscretisation | SpectralElements


def _method(method) -> Method:
    if isinstance(method, SemiDiscretisation | SpectralElements):
        return method
    if method == "sdm":
        return SemiDiscretisation()
    if method == "spectral":
        return SpectralElements()
    raise ModelError(f"method: expected 'sdm', 'spectral' or a method object, got {method!r}")


class _Solver:
    """Period maps of one problem and method, batched over (speed, depth) cases with a shared mesh."""

    def __init__(self, problem: MillingProblem, method: Method) -> None:
        self.problem = problem
        self.method = method
        self.omega_fast = problem.system.fastest_rad_s
        self._meshes: dict = {}
        self._flights: dict[tuple[float, float], np.ndarray] = {}

    def _free(self, omega: np.ndarray):
        """Free-flight propagators of these speeds, cached: they depend on the speed, not the depth."""
        a = self.problem.system.a

        def flight(angle: float) -> np.ndarray:
            keys = [(angle, float(w)) for w in omega]
            missing = [i for i, k in enumerate(keys) if k not in self._flights]
            if missing:
                new = linalg.expm(a[None] * (angle / omega[missing])[:, None, None])
                self._flights.update(zip((keys[i] for i in missing), new, strict=True))
            return np.stack([self._flights[k] for k in keys])

        return flight

    def _mesh(self, depth: float, step_bin: int, level: int):
        order, halvings = self.method.resolution(level)
        key = (step_bin, level, depth if self.problem.helical else None)
        if key not in self._meshes:
            mesh = self.problem.mesh(depth, math.exp(step_bin / _BINS), order, halvings)
            base = (
                self.problem.interval_coefficients(mesh, depth)
                if mesh.order == 1
                else self.problem.node_coefficients(mesh, depth)
            )
            self._meshes[key] = (mesh, base)
        return self._meshes[key]

    def maps(self, omega: np.ndarray, depth: np.ndarray, level: int) -> list[tuple[np.ndarray, np.ndarray]]:
        """Period maps grouped by mesh: [(case indices, maps (cases, dim, dim))]."""
        steps = np.array([self.method.max_step(self.omega_fast, w) for w in omega])
        # speeds share a mesh (batched) when their longest step falls in the same bin of log(step)
        keys = [
            (math.floor(math.log(s) * _BINS), float(d) if self.problem.helical else None)
            for s, d in zip(steps, depth, strict=True)
        ]
        groups: dict = {}
        for i, k in enumerate(keys):
            groups.setdefault(k, []).append(i)
        system = self.problem.system
        out = []
        for (log_step, _), members in groups.items():
            idx = np.array(members)
            mesh, base = self._mesh(float(depth[idx[0]]), log_step, level)
            gains = depth[idx]
            kg = base[None] * gains.reshape((-1,) + (1,) * base.ndim)
            k0 = -kg.sum(axis=-3)
            kernel = sdm_monodromy if mesh.order == 1 else spectral_monodromy
            out.append((idx, kernel(mesh, system.a, system.b, system.c, omega[idx], k0, kg, self._free(omega[idx]))))
        return out

    def radius(self, omega: np.ndarray, depth: np.ndarray, level: int) -> np.ndarray:
        rho = np.empty(omega.size)
        for idx, maps in self.maps(omega, depth, level):
            rho[idx] = np.max(np.abs(np.linalg.eigvals(maps)), axis=-1)
        return rho

    def critical(self, omega: np.ndarray, depth: np.ndarray, level: int):
        """Spectral radius, critical multiplier, its x(0) eigenvector part, map dimension."""
        n = self.problem.system.a.shape[0]
        rho = np.empty(omega.size)
        mu = np.empty(omega.size, dtype=complex)
        x0 = np.empty((omega.size, n), dtype=complex)
        dims = np.empty(omega.size, dtype=int)
        for idx, maps in self.maps(omega, depth, level):
            lam, vec = np.linalg.eig(maps)
            k = np.argmax(np.abs(lam), axis=-1)
            rows = np.arange(idx.size)
            mu[idx] = lam[rows, k]
            rho[idx] = np.abs(mu[idx])
            x0[idx] = vec[rows, :n, k]
            dims[idx] = maps.shape[-1]
        return rho, mu, x0, dims


def _log_radius(solver: _Solver, omega: np.ndarray, depth: np.ndarray, level: int) -> np.ndarray:
    return np.log(solver.radius(omega, depth, level))


def _critical_depth(
    solver: _Solver, omega: np.ndarray, start: np.ndarray, level: int, ladder: float, max_depth: float
) -> np.ndarray:
    """Lowest depth where log ρ crosses 0 near ``start``: ladder bracket, then Illinois in log depth."""
    lo = np.full(omega.size, np.nan)  # stable depth
    hi = np.full(omega.size, np.nan)  # unstable depth
    g_lo = np.full(omega.size, np.nan)
    g_hi = np.full(omega.size, np.nan)
    depth = start.copy()
    g = _log_radius(solver, omega, depth, level)
    up = g < 0
    lo[up], g_lo[up] = depth[up], g[up]
    hi[~up], g_hi[~up] = depth[~up], g[~up]
    open_ = np.ones(omega.size, dtype=bool)
    for _ in range(_MAX_LADDER):
        open_ = np.isnan(lo) | np.isnan(hi)
        open_ &= np.where(up, depth < max_depth, depth > 1e-9 * start)
        if not open_.any():
            break
        i = np.flatnonzero(open_)
        depth[i] = np.where(up[i], depth[i] * ladder, depth[i] / ladder)
        g[i] = _log_radius(solver, omega[i], depth[i], level)
        stable = g[i] < 0
        lo[i[stable]], g_lo[i[stable]] = depth[i[stable]], g[i[stable]]
        unstable = ~stable
        hi[i[unstable]], g_hi[i[unstable]] = depth[i[unstable]], g[i[unstable]]
        # a downward ladder stops at its first stable depth; an upward one at its first unstable one
    result = np.where(np.isnan(hi), np.inf, np.where(np.isnan(lo), 0.0, np.nan))
    todo = np.flatnonzero(np.isnan(result))
    x_lo, x_hi = np.log(lo[todo]), np.log(hi[todo])
    f_lo, f_hi = g_lo[todo], g_hi[todo]
    side = np.zeros(todo.size, dtype=int)
    active = np.ones(todo.size, dtype=bool)
    hit = np.full(todo.size, np.nan)  # log depth where |log ρ| fell below _ROOT_FTOL
    for _ in range(60):
        active &= ((x_hi - x_lo) > _ROOT_RTOL) & np.isnan(hit)
        if not active.any():
            break
        j = np.flatnonzero(active)
        x = (x_lo[j] * f_hi[j] - x_hi[j] * f_lo[j]) / (f_hi[j] - f_lo[j])
        x = np.clip(x, x_lo[j] + 0.1 * _ROOT_RTOL, x_hi[j] - 0.1 * _ROOT_RTOL)
        f = _log_radius(solver, omega[todo[j]], np.exp(x), level)
        close = np.abs(f) < _ROOT_FTOL
        hit[j[close]] = x[close]
        neg = f < 0
        a, b = j[neg], j[~neg]
        x_lo[a], f_lo[a] = x[neg], f[neg]
        f_hi[a] *= np.where(side[a] == -1, 0.5, 1.0)  # Illinois: halve the stale end's value
        side[a] = -1
        x_hi[b], f_hi[b] = x[~neg], f[~neg]
        f_lo[b] *= np.where(side[b] == 1, 0.5, 1.0)
        side[b] = 1
    root = np.clip((x_lo * f_hi - x_hi * f_lo) / (f_hi - f_lo), x_lo, x_hi)
    result[todo] = np.exp(np.where(np.isnan(hit), root, hit))
    return result


def _lowest_crossings(solver: _Solver, omega: np.ndarray, limit: np.ndarray, max_depth: float) -> np.ndarray:
    """Move each limit down to a lower crossing that a neighbouring speed's limit reveals.

    A ladder can step over a narrow unstable island (a flip island at low immersion) that lies
    below the crossing it found; where the neighbour's (lower) limit is unstable at this speed too,
    the limit is searched again downward from there.  Repeated until nothing moves, so an island
    found at one speed spreads along the speeds it covers.
    """
    limit = limit.copy()
    for _ in range(omega.size):
        left = np.concatenate([[np.inf], limit[:-1]])
        right = np.concatenate([limit[1:], [np.inf]])
        trial = 0.98 * np.minimum(left, right)
        i = np.flatnonzero(np.isfinite(trial) & (trial > 0) & (trial < limit))
        if i.size == 0:
            break
        i = i[_log_radius(solver, omega[i], trial[i], 0) >= 0]
        if i.size == 0:
            break
        limit[i] = _critical_depth(solver, omega[i], trial[i], 0, _LADDER, max_depth)
    return limit


def _zoa_start(problem: MillingProblem) -> float:
    """The zero-order (ZOA) minimum limit depth 1/(2 max Re Λ), Λ eigenvalues of G(iω)·A₀, m."""
    system = problem.system
    lam = system.poles
    zeta = np.clip(-lam.real / np.abs(lam), 1e-4, 0.5)
    omega = np.concatenate([np.abs(w) * (1.0 + z * np.linspace(-4.0, 4.0, 161)) for w, z in zip(lam, zeta)])
    omega = omega[omega > 0]
    eig = np.linalg.eigvals(system.receptance(omega) @ problem.cut.mean_directional_matrix())
    best = float(np.max(eig.real))
    return 0.5 / best if best > 0 else 1e-3


def _speeds(speed_rpm) -> np.ndarray:
    s = np.atleast_1d(v.finite_array(speed_rpm, "speed_rpm")).astype(float)
    if s.ndim != 1 or np.any(s <= 0):
        raise ModelError(f"speed_rpm: expected spindle speeds > 0 rpm, got {speed_rpm!r:.60}")
    return s


def _problem(model, cut, point) -> MillingProblem:
    if not isinstance(cut, MillingCut):
        raise ModelError(f"cut: expected a MillingCut, got {type(cut).__name__}")
    return MillingProblem(tool_system(model, cut, point), cut)


def _chatter_freq_hz(problem: MillingProblem, mu: np.ndarray, x0: np.ndarray, period_s: np.ndarray) -> np.ndarray:
    """The frequency of the family (±arg μ/2π + k)/T closest to the mode that dominates x(0), Hz."""
    system = problem.system
    lam, vec = np.linalg.eig(system.a)
    amplitude = np.abs(np.linalg.solve(vec, x0.T)).T * np.linalg.norm(system.c @ vec, axis=0)
    amplitude = np.where(lam.imag >= 0, amplitude, 0.0)
    mode_hz = np.abs(lam[np.argmax(amplitude, axis=1)].imag) / (2.0 * np.pi)
    frac = np.abs(np.angle(mu)) / (2.0 * np.pi)
    base = 1.0 / period_s
    out = np.empty(mu.size)
    for i in range(mu.size):
        k = np.floor(mode_hz[i] / base[i])
        cands = np.array([k - 1, k, k + 1, k + 2])[:, None] * base[i] + np.array([frac[i], -frac[i]]) * base[i]
        cands = cands[cands > 0]
        out[i] = cands[np.argmin(np.abs(cands - mode_hz[i]))]
    return out


def _period_s(problem: MillingProblem, speed_rpm: np.ndarray) -> np.ndarray:
    return problem.period / (speed_rpm * 2.0 * math.pi / 60.0)


def floquet_multipliers(
    model,
    cut: MillingCut,
    speed_rpm: float,
    axial_depth_m: float,
    *,
    method: MethodName | Method = "spectral",
    point: str | None = None,
    level: int = 0,
) -> FloquetMultipliers:
    """The Floquet multipliers of the milling cut at one speed and depth.

    Parameters
    ----------
    model : Structure or StateSpace
        The structure; its force inputs and displacement outputs at ``point`` in the cut's
        directions (x feed, y normal) are the tool point.
    cut : MillingCut
        Cutter, engagement and cutting-force coefficients.
    speed_rpm : float
        Spindle speed, rpm.
    axial_depth_m : float
        Axial depth of cut a, m (≥ 0).
    method : {"sdm", "spectral"} or SemiDiscretisation or SpectralElements
        How the period map is discretised.
    point : str, optional
        Tool point of a Structure (its channels ``point.x``, ``point.y``); None for bare channels.
    level : int
        Refinement level (0: the method's resolution; each level halves the SDM interval or adds 4
        nodes per spectral element).
    """
    problem = _problem(model, cut, point)
    solver = _Solver(problem, _method(method))
    speed = _speeds(speed_rpm)[:1]
    depth = np.array([v.nonnegative_scalar(axial_depth_m, "axial_depth_m", "m")])
    omega = speed * 2.0 * math.pi / 60.0
    with small_blas(problem.system.a.shape[0]):
        ((_, maps),) = solver.maps(omega, depth, level)
        lam = np.linalg.eigvals(maps[0])
    order = np.argsort(-np.abs(lam))
    return FloquetMultipliers(
        multipliers=lam[order],
        speed_rpm=float(speed[0]),
        depth_m=float(depth[0]),
        period_s=float(_period_s(problem, speed)[0]),
        method=solver.method.name,
    )


def milling_stability(
    model,
    cut: MillingCut,
    speed_rpm,
    *,
    method: MethodName | Method = "spectral",
    point: str | None = None,
    rtol: float = 0.005,
    max_depth_m: float = 1.0,
) -> MillingStability:
    """Critical (limit) axial depth of cut at each speed from the exact period map, with its bifurcation.

    Parameters
    ----------
    model : Structure or StateSpace
        The structure with the tool point (see :func:`floquet_multipliers`).
    cut : MillingCut
        Cutter, engagement and cutting-force coefficients.
    speed_rpm : array_like, shape (n_speeds,)
        Spindle speeds, rpm (> 0).
    method : {"sdm", "spectral"} or SemiDiscretisation or SpectralElements
        Semi-discretisation or spectral elements (default "spectral": faster for the same accuracy).
    point : str, optional
        Tool point of a Structure; None for a StateSpace with bare channels ``x``, ``y``.
    rtol : float
        Relative accuracy of the critical depth reached by refinement (dimensionless, default 0.5 %).
    max_depth_m : float
        Depth above which a speed counts as unconditionally stable (limit ``inf``), m.

    Returns
    -------
    MillingStability
        Limit depth, chatter frequency, critical multiplier and bifurcation type ("hopf" / "flip")
        at each speed, and the estimated error of each limit.

    Examples
    --------
    The 1-DOF benchmark of Insperger & Stépán (2004): 2 teeth, a_e/D = 0.05 down-milling.

    >>> from chatterlab.dynamics import Structure
    >>> from chatterlab.process.milling import MillingCut, MillingTool
    >>> s = Structure.from_modal([922.0], [0.011], m=[0.03993], directions=("x", "y"), mode_directions=[[0, 1]])
    >>> cut = MillingCut(MillingTool(2, 0.02), 6e8, 2e8, 0.001, "down")
    >>> r = milling_stability(s, cut, [9000.0, 12000.0], point="tool")
    >>> for b, kind, f in zip(r.b_lim_m, r.bifurcation, r.chatter_freq_hz):
    ...     print(f"{b * 1e3:.2f} mm, {kind}, {f:.0f} Hz")
    4.86 mm, flip, 1050 Hz
    4.36 mm, hopf, 984 Hz
    """
    problem = _problem(model, cut, point)
    solver = _Solver(problem, _method(method))
    speed = _speeds(speed_rpm)
    tol = v.positive_scalar(rtol, "rtol")
    top = v.positive_scalar(max_depth_m, "max_depth_m", "m")
    omega = speed * 2.0 * math.pi / 60.0
    with small_blas(solver.problem.system.a.shape[0]):
        start = np.full(speed.size, min(_zoa_start(problem), top / 2))
        coarse = _lowest_crossings(solver, omega, _critical_depth(solver, omega, start, 0, _LADDER, top), top)
        level = 1
        best = coarse.copy()
        error = np.full(speed.size, np.inf)
        todo = np.flatnonzero(np.isfinite(coarse) & (coarse > 0))
        error[~(np.isfinite(coarse) & (coarse > 0))] = 0.0
        levels = np.zeros(speed.size, dtype=int)
        while todo.size and level <= _MAX_REFINEMENTS:
            fine = _critical_depth(solver, omega[todo], best[todo], level, _FINE_LADDER, top)
            error[todo] = solver.method.error(best[todo], fine)
            best[todo] = fine
            levels[todo] = level
            todo = todo[error[todo] > tol]
            level += 1
        if todo.size:
            warnings.warn(
                f"milling_stability: the limit at {todo.size} speeds did not converge to rtol {tol:g} "
                f"(largest estimated error {np.max(error[todo]):.3g})",
                stacklevel=2,
            )
        mu = np.full(speed.size, np.nan + 0j)
        freq = np.full(speed.size, np.nan)
        dims = np.zeros(speed.size, dtype=int)
        for lev in np.unique(levels):
            i = np.flatnonzero((levels == lev) & np.isfinite(best) & (best > 0))
            if i.size:
                _, mu[i], x0, dims[i] = solver.critical(omega[i], best[i], int(lev))
                freq[i] = _chatter_freq_hz(problem, mu[i], x0, _period_s(problem, speed[i]))
    kinds = [bifurcation(m) for m in mu]
    return MillingStability(
        speed_rpm=speed,
        b_lim_m=best,
        chatter_freq_hz=freq,
        multiplier=mu,
        bifurcation=tuple(kinds),
        estimated_error=error,
        map_dimension=dims,
        method=solver.method.name,
    )


def milling_stability_map(
    model,
    cut: MillingCut,
    speed_rpm,
    depth_m,
    *,
    method: MethodName | Method = "spectral",
    point: str | None = None,
) -> StabilityMap:
    """Spectral radius of the period map on a (speed, depth) grid.

    Parameters
    ----------
    model : Structure or StateSpace
        The structure with the tool point (see :func:`floquet_multipliers`).
    cut : MillingCut
        Cutter, engagement and cutting-force coefficients.
    speed_rpm : array_like, shape (n_speeds,)
        Spindle speeds, rpm.
    depth_m : array_like, shape (n_depths,)
        Axial depths of cut, m (≥ 0).
    method : {"sdm", "spectral"} or SemiDiscretisation or SpectralElements
        Discretisation of the period map (at its base resolution).
    point : str, optional
        Tool point of a Structure.
    """
    problem = _problem(model, cut, point)
    solver = _Solver(problem, _method(method))
    speed = _speeds(speed_rpm)
    depth = np.atleast_1d(v.finite_array(depth_m, "depth_m")).astype(float)
    if depth.ndim != 1 or np.any(depth < 0):
        raise ModelError("depth_m: expected axial depths >= 0 m")
    omega = np.repeat(speed * 2.0 * math.pi / 60.0, depth.size)
    with small_blas(problem.system.a.shape[0]):
        rho = solver.radius(omega, np.tile(depth, speed.size), 0).reshape(speed.size, depth.size)
    return StabilityMap(speed_rpm=speed, depth_m=depth, spectral_radius=rho, method=solver.method.name)
