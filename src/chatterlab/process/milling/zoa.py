"""Zero-order approximation (ZOA) of milling stability: Altintas & Budak (1995), in chatterlab's signs.

The regenerative force of the cut per unit axial depth a is ``F(t) = a Σ_j g(φ_j) H(φ_j) Δ(t)``
with ``Δ(t) = q(t) − q(t − τ)`` (:mod:`chatterlab.process.milling.cut`; uniform pitch, one delay
τ = 2π/(NΩ)).  ZOA keeps the mean of the periodic matrix only, ``A0`` =
:meth:`~chatterlab.process.milling.MillingCut.mean_directional_matrix` (N/m²), so
``F = a A0 Δ``.  With the tool-tip receptance ``q = G(iω) F`` (2×2, m/N, e^{+iωt}) a vibration
``F e^{iωt}`` is self-sustained when

    det[ I − a (1 − e^{−iωτ}) A0 G(iω) ] = 0.

Let μ(ω) be an eigenvalue of ``A0 G(iω)`` (1/m; both eigenvalues are used, each gives its own
lobes).  Then ``a (1 − e^{−iωτ}) μ = 1``, and a real depth a > 0 needs, with
``1 − e^{−iε} = 2 sin(ε/2) e^{i(π/2 − ε/2)}`` and ``ε = ωτ mod 2π``:

    a_lim(ω) = 1 / (2 Re μ)          (only where Re μ > 0),
    ε = π + 2 arg μ  ∈ (0, 2π),       ωτ = 2πk + ε  (k = 0, 1, 2, … whole waves between teeth),
    speed_rpm = 60 f / (N (k + ε/2π)),    f = ω/2π the chatter frequency.

This is Altintas & Budak's ``a_lim = −2π Λ_R (1 + κ²)/(N K_t)`` with their ``Λ = −1/μ`` after the
factor ``N K_t/4π`` they keep outside ``[α0]``; and for one direction it is the turning limit
``b_lim = −1/(2 C0 Re G)`` with ``−C0 G`` in place of μ — so the turning code's limit, speed
equation (:mod:`chatterlab.process.limit`), noise-proof minimum refinement
(:mod:`chatterlab.process._minima`) and lobe envelope are used as they are, with G_y := −μ and
C0 := 1, and the speeds divided by the N teeth.  In the diagram ``b_lim`` is the axial depth a_lim.

The eigenvalues of the 2×2 ``A0 G`` are computed in closed form for the whole grid at once and
ordered along the frequency by continuity (at each step the order that moves them least), so a
10,000-point measured FRF takes a few milliseconds (``benchmarks/milling_zoa.py``).
Uniform pitch only; the helix does not enter (A0 does not depend on it).

Reference: Y. Altintas, E. Budak, *Analytical prediction of stability lobes in milling*, CIRP
Annals 44 (1995) 357–362.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from chatterlab import _limits
from chatterlab.dynamics import FRF, StateSpace, Structure
from chatterlab.errors import ModelError
from chatterlab.process._envelope import LobeCurves
from chatterlab.process._minima import local_minima, refine_minima
from chatterlab.process.diagram import LobeDiagram
from chatterlab.process.limit import b_lim, lobe_speed_rpm
from chatterlab.process.lobes import _highest_lobe, _merge, speed_grid
from chatterlab.process.milling._frequency import ToolTip, milling_diagram, tool_tip
from chatterlab.process.milling.cut import MillingCut

__all__ = ["zoa_eigenvalues", "zoa_lobes"]

_ROUND_OFF = 1e-12  # of the largest |μ|: below it Re μ is round-off


def _eigenvalues_2x2(m: np.ndarray) -> np.ndarray:
    """Both eigenvalues of each 2×2 matrix, shape (..., 2): ``tr/2 ± √(tr²/4 − det)``."""
    half_trace = 0.5 * (m[..., 0, 0] + m[..., 1, 1])
    det = m[..., 0, 0] * m[..., 1, 1] - m[..., 0, 1] * m[..., 1, 0]
    root = np.sqrt(half_trace**2 - det)
    return np.stack([half_trace + root, half_trace - root], axis=-1)


def _tracked(mu: np.ndarray) -> np.ndarray:
    """The pairs ``mu`` (n, 2) reordered so that each column moves least from one row to the next."""
    if mu.shape[0] < 2:
        return mu
    same = np.abs(mu[1:, 0] - mu[:-1, 0]) + np.abs(mu[1:, 1] - mu[:-1, 1])
    swapped = np.abs(mu[1:, 0] - mu[:-1, 1]) + np.abs(mu[1:, 1] - mu[:-1, 0])
    # The order of row i+1 relative to row i depends on those two rows only, so the parity of
    # the swaps up to each row puts every row in the order of the first.
    flip = np.concatenate([[False], np.cumsum(swapped < same) % 2 == 1])
    return np.where(flip[:, None], mu[:, ::-1], mu)


def zoa_eigenvalues(g, cut: MillingCut) -> np.ndarray:
    """Eigenvalues μ of ``A0 G`` at each frequency, 1/m, shape (n_freq, 2), ordered by continuity.

    ``a_lim = 1/(2 Re μ)`` where ``Re μ > 0`` (module docstring).

    Parameters
    ----------
    g : array_like, complex, shape (n_freq, 2, 2)
        Tool-tip receptance in the cut's (x, y) order, m/N.
    cut : MillingCut
        The cut (its ZOA matrix A0, N/m²).
    """
    g = np.asarray(g, dtype=complex)
    if g.ndim != 3 or g.shape[1:] != (2, 2):
        raise ModelError(f"g: expected the 2×2 receptance of shape (n_freq, 2, 2), got {g.shape}")
    return _tracked(_eigenvalues_2x2(cut.mean_directional_matrix() @ g))


@dataclass(frozen=True)
class ZoaCurves:
    """The ZOA lobes of both eigenvalue branches on the points where ``Re μ > 0``.

    curves: lobe rows k = 0…k_max over the points (the branches one after the other, not joined);
    mu: μ at each point (1/m); minima_hz: frequencies of the refined minima and of the absolute one.
    """

    curves: LobeCurves
    mu: np.ndarray
    minima_hz: np.ndarray
    b_min: float
    freq_at_min: float


def _branch_evaluator(tip: ToolTip, cut: MillingCut, mu_branch: np.ndarray):
    """−μ of one branch at any frequency of a system: the eigenvalue nearest the branch's sampled one."""
    a0 = cut.mean_directional_matrix()

    def exact(freq):
        freq = np.asarray(freq, dtype=float)
        both = _eigenvalues_2x2(a0 @ tip.at(freq))
        near = np.interp(freq, tip.freq_hz, mu_branch.real) + 1j * np.interp(freq, tip.freq_hz, mu_branch.imag)
        pick = np.argmin(np.abs(both - near[..., None]), axis=-1)
        return -np.take_along_axis(both, pick[..., None], axis=-1)[..., 0]

    return exact


def zoa_curves(
    tip: ToolTip, cut: MillingCut, lowest_rpm: float, n_lobes: int | None, *, refine: bool = True
) -> ZoaCurves:
    """The ZOA lobe curves of a tool tip, for lobes k = 0…``n_lobes`` (default: down to ``lowest_rpm``).

    ``refine``: add the refined minima between the grid points (:mod:`chatterlab.process._minima`).
    """
    if not cut.tool.uniform_pitch:
        raise ModelError(
            "cut: the frequency-domain methods (ZOA, multi-frequency) need a uniform pitch; "
            "use the exact methods (sdm, spectral) for a variable pitch"
        )
    mu = zoa_eigenvalues(tip.g, cut)
    # An eigenvalue at round-off level (a tool flexible in one direction has μ₂ = 0) is not a lobe.
    floor = _ROUND_OFF * float(np.max(np.abs(mu)))
    f_parts: list[np.ndarray] = []
    g_parts: list[np.ndarray] = []
    joined_parts: list[np.ndarray] = []
    refined: list[np.ndarray] = []
    for branch in range(2):
        gy = -mu[:, branch]  # the turning form G_y with C0 = 1 (module docstring)
        valid = (gy.real < -floor) & (tip.freq_hz > 0)
        exact = None if tip.measured else _branch_evaluator(tip, cut, mu[:, branch])
        minima = local_minima(gy.real, valid) if refine else np.zeros(0, dtype=int)
        f_ref, g_ref = refine_minima(tip.freq_hz, gy, minima, exact)
        f, g = _merge(tip.freq_hz, gy, f_ref, g_ref)
        idx = np.flatnonzero((g.real < -floor) & (f > 0))
        if idx.size == 0:
            continue
        if f_parts:
            joined_parts.append(np.zeros(1, dtype=bool))
        f_parts.append(f[idx])
        g_parts.append(g[idx])
        joined_parts.append(np.diff(idx) == 1)
        refined.append(f_ref)
    if not f_parts:
        raise ModelError(
            "source: Re μ <= 0 at every frequency for both eigenvalues of A0·G, so no axial depth chatters; "
            "check the FRF's directions (x feed, y normal) and its sign convention (e^{+iωt}: Im G < 0 at resonance)"
        )
    fv, gv = np.concatenate(f_parts), np.concatenate(g_parts)
    joined = np.concatenate(joined_parts).astype(bool)
    bv = b_lim(gv, 1.0)
    i_min = int(np.argmin(bv))
    b_min, f_at_min = float(bv[i_min]), float(fv[i_min])
    teeth = cut.tool.teeth
    numbers = np.arange(_highest_lobe(n_lobes, fv, bv, b_min, lowest_rpm * teeth) + 1)
    speeds = lobe_speed_rpm(fv, gv, numbers[:, None]) / teeth
    minima_hz = np.append(np.concatenate(refined), f_at_min)
    return ZoaCurves(LobeCurves(numbers, speeds, bv, fv, joined), -gv, minima_hz, b_min, f_at_min)


def _check_size(source, n_speeds, speed_rpm, n_lobes) -> None:
    n_speed = n_speeds if isinstance(n_speeds, (int, np.integer)) and n_speeds > 0 else np.size(speed_rpm)
    n_freq = source.freq_hz.size if isinstance(source, FRF) else 2000
    lobes = float(n_lobes) + 1 if isinstance(n_lobes, (int, np.integer)) else 1.0
    _limits.check(
        f"--speed-points {n_speed} and --lobes {n_lobes} over {n_freq} frequencies",
        memory_bytes=8 * _limits.FLOAT_BYTES * (float(n_speed) + lobes * 2 * n_freq),
        steps=lobes,
        step_name="lobes",
    )


def zoa_lobes(
    source: FRF | Structure | StateSpace,
    cut: MillingCut,
    *,
    speed_rpm,
    n_speeds: int | None = None,
    n_lobes: int | None = None,
    point: str | None = "tool",
    freq_hz=None,
) -> LobeDiagram:
    """Milling stability lobes by the zero-order approximation (module docstring), on a measured FRF or a system.

    Parameters
    ----------
    source : FRF, Structure or StateSpace
        A measured tool-tip FRF holding the cut's (x, y) channels as outputs and inputs (a missing
        cross term given as zeros), or a system whose receptance is computed here.
    cut : MillingCut
        The cut (uniform pitch).
    speed_rpm : array_like
        Spindle-speed grid, rpm, strictly increasing and > 0 — or (min, max) with ``n_speeds``.
    n_speeds : int, optional
        Number of evenly spaced speeds over ``speed_rpm = (min, max)``.
    n_lobes : int, optional
        Highest lobe number k (lobes k = 0…k_max, k whole waves between two teeth); default: enough
        to reach the lowest speed wherever a_lim is within 100× its minimum.
    point : str or None
        Tool point whose channels ``point.x``, ``point.y`` the cut refers to (None: bare directions).
    freq_hz : array_like, optional
        Frequencies, Hz, for a system (default: a grid dense around its modes).

    Returns
    -------
    LobeDiagram
        ``b_lim_*`` fields hold the axial depth a_lim, m; ``c0`` holds K_t.

    Examples
    --------
    Slotting with two teeth on a tool flexible along y only (500 Hz, ζ = 2 %, k = 10⁷ N/m),
    K_r = 200 N/mm²: ``A0_yy = −N K_r/4``, ``min Re G_yy = −1/(4kζ(1 + ζ))``, so
    ``a_lim,min = −2/(N K_r min Re G_yy) = 8 k ζ (1 + ζ)/(N K_r)`` = 4.08 mm.

    >>> from chatterlab.dynamics import Structure
    >>> from chatterlab.process import MillingCut, MillingTool
    >>> s = Structure.from_modal([500.0], [0.02], k=[1e7], mode_directions=[[0.0, 1.0]], directions=("x", "y"))
    >>> cut = MillingCut(MillingTool(2, 0.02), kt=6e8, kr=2e8, radial_depth=0.02, mode="slot")
    >>> d = zoa_lobes(s, cut, speed_rpm=(3000.0, 30000.0), n_speeds=200)
    >>> print(f"{d.b_lim_min_m * 1e3:.3f} mm")
    4.080 mm
    """
    _check_size(source, n_speeds, speed_rpm, n_lobes)
    grid = speed_grid(speed_rpm, n_speeds)
    tip = tool_tip(source, cut, point=point, freq_hz=freq_hz)
    zoa = zoa_curves(tip, cut, grid[0], n_lobes)
    c = zoa.curves
    extra = c.speed_rpm[:, np.isin(c.freq_hz, zoa.minima_hz)].ravel()
    return milling_diagram(c, grid, extra_speeds=extra, b_min=zoa.b_min, freq_at_min=zoa.freq_at_min, kt=cut.kt)
