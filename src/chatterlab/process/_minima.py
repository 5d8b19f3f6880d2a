"""Local minima of the limit width b_lim(f) = −1/(2·C0·Re G_y) (eq. 7), refined between the samples.

* A **system** (G_y computable anywhere): a bounded minimisation of the exact ``Re G_y`` between
  the neighbours of each grid minimum.
* A **measured FRF** (G_y known at its samples only): between the neighbours of a sample minimum
  the dynamic stiffness ``1/G_y`` is taken as the quadratic through the three samples — a mode's
  ``k(1 − r² + 2jζr)`` is a quadratic in f, so this is exact for an isolated mode, noise-free.
  Noise breaks that model, and three noisy samples can put a parabola's minimum far below every
  sample (13 % on a log grid joined to a band 0.005 Hz fine).  So a refinement is only *accepted*
  where the data support it: the quadratic through samples i−1, i, i+1 must predict the next
  samples out, i−2 and i+2, to a relative error ``|G_pred/G − 1|`` of at most 1/10 of the drop
  ``1 − b_refined/b_sample`` it makes.  Otherwise the sample minimum stands, so a measured FRF's
  minimum is never lower than its data show by more than the data confirm.  Rejecting costs at
  most ten times the model's own demonstrated error; on noisy data, whose samples disagree with any
  three-point model by about the noise, the refinement is in effect off, and noise creates no
  minima below the samples (no downward spikes in the lobes).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

__all__ = ["local_minima", "refine_minima"]

# A measured refinement must be this many times larger than the error with which the three-point
# model of 1/G_y predicts the next sample on each side.
_SUPPORT_RATIO = 10.0
_SUBSAMPLES = 33  # evaluations of the quadratic across a bracket, to screen the refinements
_NEWTON_STEPS = 40  # at most (quadratic convergence takes ~5 from a grid point; bisections 1 bit each)
#: ``f ↦ (G_y, dG_y/df, d²G_y/df²)`` at frequencies f (Hz, shape (n,)) of a system's oriented receptance.
Derivatives = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray]]
#: The same at one frequency f (Hz, a float), in Python's complex numbers (a system of a few poles).
DerivativesAt = Callable[[float], tuple[complex, complex, complex]]


def local_minima(re: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """Inner indices i where ``Re G_y < 0`` is a local minimum (b_lim a local minimum)."""
    # A neighbour with Re G_y >= 0 (e.g. a sample right at resonance) is higher by definition; the
    # bounded refinement between the neighbours still finds the minimum.
    is_min = valid[1:-1] & (re[1:-1] <= re[:-2]) & (re[1:-1] < re[2:])
    return np.flatnonzero(is_min) + 1


def _quadratic_inverse(f3: np.ndarray, g3: np.ndarray, x: np.ndarray) -> np.ndarray:
    """G_y at ``x`` from the quadratic of 1/G_y through three samples per row (Lagrange form).

    ``f3``, ``g3``: shape (n, 3); ``x``: shape (n, m); returns (n, m).
    """
    y = 1.0 / g3
    x0, x1, x2 = (f3[:, j : j + 1] for j in range(3))
    q = (
        y[:, 0:1] * (x - x1) * (x - x2) / ((x0 - x1) * (x0 - x2))
        + y[:, 1:2] * (x - x0) * (x - x2) / ((x1 - x0) * (x1 - x2))
        + y[:, 2:3] * (x - x0) * (x - x1) / ((x2 - x0) * (x2 - x1))
    )
    return 1.0 / q


def _quadratic_at(f3: np.ndarray, g3: np.ndarray) -> Callable[[float], complex]:
    """G_y at one frequency from the quadratic of 1/G_y through the samples (f3, g3)."""
    return lambda x: complex(_quadratic_inverse(f3[None, :], g3[None, :], np.array([[x]]))[0, 0])


def _bounded_minimum(evaluate: Callable[[float], complex], lo: float, hi: float) -> tuple[float, complex]:
    from scipy.optimize import minimize_scalar  # here: importing scipy.optimize costs ~0.3 s

    res = minimize_scalar(lambda x: evaluate(x).real, bounds=(lo, hi), method="bounded", options={"xatol": 1e-10 * hi})
    return float(res.x), evaluate(float(res.x))


def _supported(f: np.ndarray, g: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """The sample minima ``idx`` whose three-point refinement the next samples out confirm."""
    inner = idx[(idx >= 2) & (idx <= f.size - 3)]
    if inner.size == 0:
        return inner
    f3 = np.stack([f[inner - 1], f[inner], f[inner + 1]], axis=1)
    g3 = np.stack([g[inner - 1], g[inner], g[inner + 1]], axis=1)
    # Screen on a sub-grid of each bracket (vectorised); the accepted ones are then polished.
    x = f3[:, :1] + (f3[:, 2:] - f3[:, :1]) * np.linspace(0.0, 1.0, _SUBSAMPLES)
    with np.errstate(divide="ignore", invalid="ignore"):
        lowest = np.min(_quadratic_inverse(f3, g3, x).real, axis=1)
        drop = 1.0 - g[inner].real / lowest  # b_refined = b_sample·(1 − drop)
        outer = np.stack([f[inner - 2], f[inner + 2]], axis=1)
        predicted = _quadratic_inverse(f3, g3, outer)
        error = np.max(np.abs(predicted / np.stack([g[inner - 2], g[inner + 2]], axis=1) - 1.0), axis=1)
    ok = (lowest < 0) & (drop > 0) & (_SUPPORT_RATIO * error <= drop)
    return inner[ok]


def _at_one(exact: Callable[[np.ndarray], np.ndarray]) -> Callable[[float], complex]:
    """``exact`` (G_y on a frequency array, Hz) at one frequency."""
    return lambda x: complex(exact(np.array([x]))[0])


def _newton_minima(
    derivatives: Derivatives, start: np.ndarray, lo: np.ndarray, hi: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The minima of ``Re G_y(f)`` in the brackets ``(lo, hi)``, Hz, all at once: Newton on ``d Re G_y/df = 0``.

    Each step ``f ← f − h'/h''`` (``h = Re G_y``, its derivatives analytic) that leaves the
    bracket, or meets ``h'' <= 0``, is replaced by a bisection; the bracket shrinks to the side
    where ``h'`` changes from − to +.  Returns the frequencies and whether each converged (a step
    below 4 ulp of f) to a point no higher than its start.
    """
    f, a, b = start.astype(float), lo.astype(float), hi.astype(float)
    h_start = None
    done = np.zeros(f.size, dtype=bool)
    tolerance = 4 * np.finfo(float).eps
    with np.errstate(divide="ignore", invalid="ignore"):
        for _ in range(_NEWTON_STEPS):
            g, d1, d2 = derivatives(f)
            if h_start is None:
                h_start = g.real
            slope, curvature = d1.real, d2.real
            a = np.where(slope < 0, f, a)
            b = np.where(slope > 0, f, b)
            new = f - slope / curvature
            bisect = ~((curvature > 0) & (new >= a) & (new <= b))  # a converged step ends on the bracket
            new = np.where(bisect, 0.5 * (a + b), new)
            done = np.abs(new - f) <= tolerance * np.abs(f)
            f = new
            if done.all():
                break
    assert h_start is not None  # at least one step ran
    g_end = derivatives(f)[0].real
    return f, done & (g_end <= h_start) & (f > lo) & (f < hi)


def _newton_minimum(derivatives_at: DerivativesAt, start: float, lo: float, hi: float) -> tuple[float, bool]:
    """:func:`_newton_minima` for one bracket, in Python floats: the same steps, no numpy call per step."""
    f, a, b = start, lo, hi
    h_start = math.nan
    done = False
    tolerance = 4 * float(np.finfo(float).eps)
    for step in range(_NEWTON_STEPS):
        g, d1, d2 = derivatives_at(f)
        h_start = g.real if step == 0 else h_start
        slope, curvature = d1.real, d2.real
        a = f if slope < 0 else a
        b = f if slope > 0 else b
        new = f - slope / curvature if curvature > 0 else math.nan
        if not a <= new <= b:  # also where the curvature is not > 0 (NaN)
            new = 0.5 * (a + b)
        done = abs(new - f) <= tolerance * abs(f)
        f = new
        if done:
            break
    return f, done and derivatives_at(f)[0].real <= h_start and lo < f < hi


def refine_minima(
    freq_hz: np.ndarray,
    gy: np.ndarray,
    idx: np.ndarray,
    exact: Callable[[np.ndarray], np.ndarray] | None,
    *,
    derivatives: Derivatives | None = None,
    derivatives_at: DerivativesAt | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Frequencies (Hz) and G_y of the refined minima of ``Re G_y`` at the grid minima ``idx``.

    With ``exact`` (a system's G_y) every minimum is refined exactly: by Newton's method when the
    analytic ``derivatives`` (``f ↦ (G_y, dG_y/df, d²G_y/df²)``) are given — to the last bits of f,
    a handful of evaluations for all minima together, or per minimum with ``derivatives_at`` (the
    same at one frequency in Python floats, for a system of a few poles) — else, or where Newton
    does not converge, by a bounded Brent search (``scipy.optimize.minimize_scalar``, f to about 1.5e-8 relative).
    Without ``exact`` (a measured FRF) only the minima the data support are refined (module
    docstring), the others keep their sample.
    """
    f, g = freq_hz, gy
    if exact is None:
        idx = _supported(f, g, idx)
    f_min = np.empty(idx.size)
    g_min = np.empty(idx.size, dtype=complex)
    brent = np.ones(idx.size, dtype=bool)
    if exact is not None and (derivatives_at or derivatives) is not None and idx.size:
        if derivatives_at is not None:  # a few poles: each minimum in Python floats
            brackets = zip(f[idx].tolist(), f[idx - 1].tolist(), f[idx + 1].tolist())
            steps = [_newton_minimum(derivatives_at, *bracket) for bracket in brackets]
            f_newton, converged = np.array([x for x, _ in steps]), np.array([ok for _, ok in steps])
        else:
            assert derivatives is not None  # the condition above
            f_newton, converged = _newton_minima(derivatives, f[idx], f[idx - 1], f[idx + 1])
        f_min[converged] = f_newton[converged]
        g_min[converged] = exact(f_newton[converged])
        brent = ~converged

    exact_at = None if exact is None else _at_one(exact)
    for k, i in zip(np.flatnonzero(brent), idx[brent]):
        evaluate = exact_at if exact_at is not None else _quadratic_at(f[i - 1 : i + 2], g[i - 1 : i + 2])
        f_min[k], g_min[k] = _bounded_minimum(evaluate, f[i - 1], f[i + 1])
    if exact is None:
        # The polished minimum may not rise above the sample it refines.
        keep = g_min.real < g[idx].real
        f_min, g_min = f_min[keep], g_min[keep]
    return f_min, g_min
