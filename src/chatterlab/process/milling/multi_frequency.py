"""Multi-frequency milling stability: Budak & Altintas (1998), Merdol & Altintas (2004), in chatterlab's signs.

The directional matrix of the cut is periodic at the tooth-passing frequency ω_T = NΩ,
``Σ_j g H(φ_j(t)) = Σ_m c_m e^{i m ω_T t}`` (:meth:`~chatterlab.process.milling.MillingCut.fourier_coefficients`,
N/m²; ``c_0 = A0``).  A vibration at the chatter frequency ω is answered by forces at
``ω + r ω_T``; since ``e^{−i r ω_T τ} = 1`` every harmonic has the same regeneration factor, and the
harmonic balance of ``F = a A(t) (q(t) − q(t − τ))``, ``q = G F`` on r = −h … h reads

    F_p = a (1 − e^{−iωτ}) Σ_r c_{p−r} G(i(ω + r ω_T)) F_r,   p = −h … h,

i.e. ``det[ I − a (1 − e^{−iωτ}) C Ĝ ] = 0`` with the block Toeplitz ``C = [c_{p−r}]`` and the
block diagonal ``Ĝ = diag(G(i(ω + r ω_T)))`` (2(2h+1) square).  For an eigenvalue μ of ``C Ĝ``
the ZOA relations hold unchanged (:mod:`chatterlab.process.milling.zoa`):

    a_lim = 1/(2 Re μ),   ε = π + 2 arg μ,   speed_rpm = 60 f / (N (k + ε/2π)),

but μ now depends on the speed (through ω_T) and, with a helix, on the depth (through the helix
factor of each c_m).  **Scheme**: each point of a ZOA lobe — chatter frequency f, lobe k, the
ZOA eigenvalue μ0, tooth period T0 = 60/(N·speed) and depth a0 — is continued at fixed f: evaluate
``C(a) Ĝ(f, T)``, take its eigenvalue μ nearest the previous one (so the branch that grows out of
μ0 is followed), and solve the phase condition ``R(T) = 2π(fT − k) − ε(μ(T)) = 0`` by the secant
method (its own term 2πfT dominates, so it converges where the plain fixed point
``T = (k + ε/2π)/f`` would run away on the low lobes), with ``a = 1/(2 Re μ)`` updated at each
step, until |R| < 10⁻⁹ rad and a changes by less than 10⁻⁹ (relative).  All points are iterated at
once (batched eigenvalues).  With h = 0 the matrix is ``A0 G``, R(T0) = 0 and the first step
returns the ZOA lobes exactly.  A point whose eigenvalue leaves Re μ > 0 ends its lobe; points that
do not settle within 60 steps, or whose harmonics ``f + r/T`` fall outside a measured FRF's band
(G is interpolated linearly on its samples, ``G(−f) = conj G(f)``), are left out, with one warning
saying how many.  On a measured FRF the lobes start from the samples only (ZOA's refined minima
between them have no interpolated G to match).

**What it does not find**: lobes without a ZOA counterpart — the period-doubling (flip) lobes of
low radial immersion — and the parts of a lobe that fold away from its ZOA start; where no
continued lobe reaches a speed the envelope is left open (``inf``, ``null`` in JSON).  The exact
time-periodic methods (semi-discretisation, spectral) find them.

The lobes are continued near the requested speed range (ZOA speeds from half its lowest to twice
its highest speed) and up to 30× the ZOA minimum depth (the lobe walls above are left out; a plot
shows up to 10×; with h = 0 all of them, as ZOA), and points that do not settle deeper than 30×
that minimum are left out as lobe walls without a warning.
``b_lim_min_m`` is the lowest depth of the lobe points inside the speed range (the depth depends
on the speed, so there is no speed-independent minimum as in ZOA).  Uniform pitch only.

References: E. Budak, Y. Altintas, *Analytical prediction of chatter stability in milling —
Parts I and II*, J. Dyn. Sys. Meas. Control 120 (1998) 22–36; S. D. Merdol, Y. Altintas,
*Multi frequency solution of chatter stability for low immersion milling*, J. Manuf. Sci.
Eng. 126 (2004) 459–466.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import replace

import numpy as np

from chatterlab import _limits
from chatterlab.dynamics import FRF, StateSpace, Structure
from chatterlab.errors import ModelError
from chatterlab.process._envelope import LobeCurves
from chatterlab.process.diagram import LobeDiagram
from chatterlab.process.limit import lobe_speed_rpm
from chatterlab.process.lobes import speed_grid
from chatterlab.process.milling._frequency import ToolTip, milling_diagram, tool_tip
from chatterlab.process.milling.cut import MillingCut, _harmonics
from chatterlab.process.milling.zoa import _eigenvalues_2x2, zoa_curves

__all__ = ["multi_frequency_lobes"]

_MAX_ITERATIONS = 60
_PLAIN_STEPS = 20  # after these, unsettled points deeper than the relevant depth are dropped
_PHASE_TOL = 1e-9  # rad, on the phase condition
_RTOL = 1e-9
_WINDOW = 2.0  # lobe points are continued where their ZOA speed is within [lo/2, 2·hi] …
_RELEVANT_DEPTH = 30.0  # … and their ZOA depth within 30× its minimum (a plot shows up to 10×);
# an unsettled point deeper than that is a lobe wall, left out without a warning
_MAX_MATRIX_ENTRIES = 2e8  # complex entries of the batched harmonic matrices held at once


def _helix_factors(cut: MillingCut, m: np.ndarray, depth: np.ndarray) -> np.ndarray:
    """``(1 − e^{−i m N ψ})/(i m N ψ)`` with ψ = 2a tan(helix)/D, shape (n_points, m.size); 1 without a helix."""
    if cut.tool.helix_deg == 0.0:
        return np.ones((depth.size, m.size), dtype=complex)
    psi = 2.0 * depth * math.tan(math.radians(cut.tool.helix_deg)) / cut.tool.diameter
    x = np.outer(psi, m * cut.tool.teeth).astype(complex)
    small = np.abs(x) < 1e-12
    safe = np.where(small, 1.0, x)
    return np.where(small, 1.0, (1.0 - np.exp(-1j * safe)) / (1j * safe))


def _harmonic_eigenvalues(coefficients: np.ndarray, g: np.ndarray, factors: np.ndarray) -> np.ndarray:
    """Eigenvalues of ``C Ĝ`` per point, 1/m, shape (n_points, 2(2h+1)).

    coefficients: (4h+1, 2, 2), c_m for m = −2h … 2h; g: (n_points, 2h+1, 2, 2) at f + r f_T,
    r = −h … h; factors: (n_points, 4h+1) helix factors of the c_m.
    """
    n, width = g.shape[0], g.shape[1]
    h = (width - 1) // 2
    r = np.arange(width)
    c = coefficients[None] * factors[:, :, None, None]  # (n, 4h+1, 2, 2)
    blocks = c[:, (r[:, None] - r[None, :]) + 2 * h] @ g[:, None, :]  # (n, p, r, 2, 2): c_{p−r} G_r
    if h == 0:
        return _eigenvalues_2x2(blocks[:, 0, 0])
    return np.linalg.eigvals(blocks.transpose(0, 1, 3, 2, 4).reshape(n, 2 * width, 2 * width))


def _continue(
    tip: ToolTip,
    cut: MillingCut,
    h: int,
    freq_hz: np.ndarray,
    k: np.ndarray,
    mu0: np.ndarray,
    depth0: np.ndarray,
    depth_cap: float,
):
    """The continuation of the module docstring (secant on the phase condition in the tooth period).

    Returns speed (rpm) and depth (m) per point, which points settled, which left the measured band,
    and which did not settle below ``depth_cap`` (m).  The others are lobe walls far above any
    envelope, or points where the eigenvalue leaves Re μ > 0 (no real depth: the lobe ends there).
    """
    teeth = cut.tool.teeth
    straight = replace(cut, tool=replace(cut.tool, helix_deg=0.0))
    coefficients = straight.fourier_coefficients(2 * h)
    m = np.arange(-2 * h, 2 * h + 1)
    r = np.arange(-h, h + 1)
    mu = mu0.copy()
    speed = lobe_speed_rpm(freq_hz, -mu, k) / teeth  # rpm, as ZOA
    period = 60.0 / (teeth * speed)  # tooth period T = τ, s
    depth = depth0.copy()
    previous = np.full((2, freq_hz.size), np.nan)  # (T, R) of the step before, for the secant
    active = np.ones(freq_hz.size, dtype=bool)
    done = np.zeros(freq_hz.size, dtype=bool)
    out_of_band = np.zeros(freq_hz.size, dtype=bool)
    no_depth = np.zeros(freq_hz.size, dtype=bool)
    for step in range(_MAX_ITERATIONS):
        idx = np.flatnonzero(active)
        if idx.size == 0:
            break
        g = tip.at(freq_hz[idx, None] + r[None, :] / period[idx, None])
        bad = ~np.all(np.isfinite(g), axis=(1, 2, 3))
        out_of_band[idx[bad]] = True
        active[idx[bad]] = False
        idx, g = idx[~bad], g[~bad]
        eig = _harmonic_eigenvalues(coefficients, g, _helix_factors(cut, m, depth[idx]))
        new_mu = eig[np.arange(idx.size), np.argmin(np.abs(eig - mu[idx, None]), axis=1)]
        lost = new_mu.real <= 0.0  # no real depth: the lobe does not continue to this frequency
        no_depth[idx[lost]] = True
        active[idx[lost]] = False
        idx, new_mu = idx[~lost], new_mu[~lost]
        # Phase condition ωT = 2πk + ε(μ(T)) as a residual in T; its own term 2πfT dominates.
        eps = np.mod(np.pi + 2.0 * np.angle(new_mu), 2.0 * np.pi)
        t = period[idx]
        residual = 2.0 * np.pi * (freq_hz[idx] * t - k[idx]) - eps
        new_depth = 1.0 / (2.0 * new_mu.real)
        settled = (np.abs(residual) <= _PHASE_TOL) & (np.abs(new_depth - depth[idx]) <= _RTOL * new_depth)
        mu[idx], depth[idx] = new_mu, new_depth
        done[idx[settled]] = True
        active[idx[settled]] = False
        # Next T: the secant on the residual, or (first step, flat secant, T ≤ 0) the fixed point.
        fixed_point = (k[idx] + eps / (2.0 * np.pi)) / freq_hz[idx]
        t_before, r_before = previous[:, idx]
        with np.errstate(invalid="ignore", divide="ignore"):
            secant = t - residual * (t - t_before) / (residual - r_before)
        usable = np.isfinite(secant) & (secant > 0)
        previous[:, idx] = t, residual
        moving = ~settled
        next_t = np.where(usable, secant, fixed_point)[moving]
        period[idx[moving]] = next_t
        speed[idx[moving]] = 60.0 / (teeth * next_t)
        if step >= _PLAIN_STEPS:  # an unsettled lobe wall far above the envelope is not worth more steps
            active[idx[moving & (new_depth > depth_cap)]] = False
    unsettled = ~done & ~out_of_band & ~no_depth & (depth <= depth_cap)
    return speed, depth, done, out_of_band, unsettled


def _warn_left_out(n_failed: int, n_band: int, n_total: int, tip: ToolTip, h: int) -> None:
    if n_band:
        warnings.warn(
            f"multi-frequency: at {n_band} of {n_total} lobe points a harmonic f ± r·f_T (r <= {h}) falls outside "
            f"the measured band {tip.freq_hz[0]:g}–{tip.freq_hz[-1]:g} Hz; those points are left out "
            "(the harmonics must stay inside the band: lower harmonics or measure a wider band)",
            stacklevel=3,
        )
    if n_failed:
        warnings.warn(
            f"multi-frequency: the iteration did not settle at {n_failed} of {n_total} lobe points "
            f"within {_MAX_ITERATIONS} steps; those points are left out",
            stacklevel=3,
        )


def multi_frequency_lobes(
    source: FRF | Structure | StateSpace,
    cut: MillingCut,
    *,
    speed_rpm,
    harmonics: int = 2,
    n_speeds: int | None = None,
    n_lobes: int | None = None,
    point: str | None = "tool",
    freq_hz=None,
) -> LobeDiagram:
    """Milling stability lobes by the multi-frequency method (module docstring), on a measured FRF or a system.

    Parameters
    ----------
    source : FRF, Structure or StateSpace
        A measured tool-tip FRF holding the cut's (x, y) channels as outputs and inputs, or a system.
    cut : MillingCut
        The cut (uniform pitch; a helix enters through the depth-dependent Fourier coefficients).
    speed_rpm : array_like
        Spindle-speed grid, rpm, strictly increasing and > 0 — or (min, max) with ``n_speeds``.
    harmonics : int
        Number h of tooth-passing harmonics each side of the chatter frequency (≥ 0; 0 is ZOA).
    n_speeds : int, optional
        Number of evenly spaced speeds over ``speed_rpm = (min, max)``.
    n_lobes : int, optional
        Highest lobe number k (default: enough to reach the lowest speed, as :func:`zoa_lobes`).
    point : str or None
        Tool point whose channels ``point.x``, ``point.y`` the cut refers to (None: bare directions).
    freq_hz : array_like, optional
        Chatter frequencies, Hz, for a system (default: a grid dense around its modes).

    Returns
    -------
    LobeDiagram
        ``b_lim_*`` fields hold the axial depth a_lim, m; ``c0`` holds K_t.
    """
    h = _harmonics(harmonics)
    grid = speed_grid(speed_rpm, n_speeds)
    tip = tool_tip(source, cut, point=point, freq_hz=freq_hz)
    # On a measured FRF the refined minima of ZOA lie between the samples, where the harmonics'
    # interpolated G would not match the refined one: continue the samples only.
    zoa = zoa_curves(tip, cut, grid[0], n_lobes, refine=not tip.measured)
    c = zoa.curves
    with np.errstate(invalid="ignore"):
        near = (c.speed_rpm >= grid[0] / _WINDOW) & (c.speed_rpm <= grid[-1] * _WINDOW)
    if h > 0:  # the cost of the harmonics spent where the envelope can be
        near &= (c.b_lim_m <= _RELEVANT_DEPTH * zoa.b_min)[None, :]
    # A segment from a point inside the window to one outside still spans grid speeds: keep both.
    near[:, 1:] |= near[:, :-1] & c.joined
    near[:, :-1] |= near[:, 1:] & c.joined
    rows, cols = np.nonzero(near)
    size = 2 * (2 * h + 1)
    _limits.check(
        f"--harmonics {h} on {rows.size} lobe points",
        memory_bytes=16.0 * rows.size * (2 * h + 1) * size * size,
    )
    speed = np.full(c.speed_rpm.shape, np.nan)
    depth = np.full(c.speed_rpm.shape, np.inf)
    depth_cap = _RELEVANT_DEPTH * zoa.b_min
    chunk = max(1, int(_MAX_MATRIX_ENTRIES // ((2 * h + 1) * size * size)))
    n_failed = n_band = 0
    for start in range(0, rows.size, chunk):
        rr, cc = rows[start : start + chunk], cols[start : start + chunk]
        s, a, ok, band, unsettled = _continue(
            tip, cut, h, c.freq_hz[cc], c.numbers[rr].astype(float), zoa.mu[cc], c.b_lim_m[cc], depth_cap
        )
        if h > 0:  # a lobe continued far above the relevant depth is a wall, not a lobe to draw through
            ok &= a <= depth_cap
        speed[rr[ok], cc[ok]], depth[rr[ok], cc[ok]] = s[ok], a[ok]
        n_band += int(band.sum())
        n_failed += int(unsettled.sum())
    _warn_left_out(n_failed, n_band, rows.size, tip, h)
    valid = np.isfinite(depth)
    if not valid.any():
        raise ModelError(
            f"harmonics: no lobe point near {grid[0]:g}–{grid[-1]:g} rpm could be continued with {h} harmonics"
        )
    joined = c.joined[None, :] & valid[:, 1:] & valid[:, :-1]
    curves = LobeCurves(c.numbers, speed, depth, c.freq_hz, joined)
    # The depth depends on the speed: the minimum is that of the lobes inside the range (if any).
    with np.errstate(invalid="ignore"):
        in_range = valid & (speed >= grid[0]) & (speed <= grid[-1])
    i_min = np.unravel_index(
        int(np.argmin(np.where(in_range if in_range.any() else valid, depth, np.inf))), depth.shape
    )
    minima = np.isin(c.freq_hz, zoa.minima_hz)[None, :] & valid
    extra = np.append(speed[minima], speed[i_min])
    return milling_diagram(
        curves,
        grid,
        extra_speeds=extra,
        b_min=float(depth[i_min]),
        freq_at_min=float(c.freq_hz[i_min[1]]),
        kt=cut.kt,
    )
