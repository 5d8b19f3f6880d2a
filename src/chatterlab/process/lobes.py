"""Stability lobes (paper Chapter II, steps 1–4 after eq. 8) and their lower envelope.

1. The oriented receptance G_y (eq. 2) on a frequency grid — a measured FRF's own frequencies,
   or, for a system, a grid that resolves every mode G_y sees (:func:`frequency_grid`).  Each local
   minimum of the limit width is refined: exactly for a system (bounded minimisation of
   ``Re G_y``), through a local quadratic of ``1/G_y`` for a measured FRF where its neighbouring
   samples confirm it (:mod:`chatterlab.process._minima`); the refined points join the grid.
2. ``b_lim(f)`` from eq. 7 where ``Re G_y < 0`` and, for N = 0…N_max, the speed ``n_N(f)``
   from eq. 8 (:mod:`chatterlab.process.limit`).
3. The envelope on the speed grid is the minimum over the segments of all lobes
   (:mod:`chatterlab.process._envelope`, O(n log n) in the data, noisy or not); where lobes tie
   to rounding (a crossing), the lowest lobe is reported.
4. The grid is refined: the exact lobe-minimum speeds are inserted, and where the lobe forming
   the envelope changes between two grid points the crossing (the envelope's peak) is located
   on the pieces and inserted too.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from chatterlab import _limits
from chatterlab import _validation as v
from chatterlab.dynamics import FRF, BorderedStructure, Modes, StateSpace, Structure, modes
from chatterlab.dynamics.band_limited import takes_band
from chatterlab.errors import ModelError
from chatterlab.process._envelope import LobeCurves, crossings, envelope, envelope_values
from chatterlab.process._grid import grid_around
from chatterlab.process._minima import Derivatives, DerivativesAt, local_minima, refine_minima
from chatterlab.process._oriented import oriented_system
from chatterlab.process.cut import OrthogonalCut
from chatterlab.process.diagram import Lobe, LobeDiagram, LobeEnvelope
from chatterlab.process.limit import b_lim, lobe_speed_rpm

__all__ = ["lobe_envelope", "lobes", "oriented_receptance", "speed_grid"]

_MAX_LOBES = 2000
_RELEVANT_WIDTH = 100.0  # frequencies where b_lim <= this × b_lim,min decide the default N_max
_FEW_POLES = 8  # up to this many (4 modes, a few minima), Newton costs less in Python floats than in numpy calls


def speed_grid(speed_rpm, n_speeds: int | None = None) -> np.ndarray:
    """The spindle-speed grid, rpm: ``speed_rpm`` itself, or ``n_speeds`` points over (min, max).

    Parameters
    ----------
    speed_rpm : float or array_like
        Spindle speeds, rpm, strictly increasing and > 0 — or (min, max) with ``n_speeds``.
    n_speeds : int, optional
        Number of evenly spaced speeds over (min, max).
    """
    if n_speeds is not None:
        pair = v.finite_array(speed_rpm, "speed_rpm", ndim=1)
        if pair.size != 2:
            raise ModelError(f"speed_rpm: with n_speeds, expected (min, max), got {pair.tolist()}")
        if isinstance(n_speeds, bool) or int(n_speeds) != n_speeds or n_speeds < 2:
            raise ModelError(f"n_speeds: expected an integer >= 2, got {n_speeds!r}")
        grid = np.linspace(pair[0], pair[1], int(n_speeds))
    else:
        grid = np.atleast_1d(v.finite_array(speed_rpm, "speed_rpm"))
    grid = v.increasing_grid(grid, "speed_rpm")
    if grid[0] <= 0:
        raise ModelError(f"speed_rpm: spindle speeds must be > 0 rpm, got {grid[0]:.6g}")
    return grid


@dataclass(frozen=True)
class _Oriented:
    """G_y on a frequency grid, and an exact evaluator (with its analytic derivatives, when the
    pole–residue form is accurate) when the source is a system."""

    freq_hz: np.ndarray
    gy: np.ndarray
    exact: Callable[[np.ndarray], np.ndarray] | None
    derivatives: Derivatives | None = None
    derivatives_at: DerivativesAt | None = None


def _oriented(source, cut: OrthogonalCut, point: str | None, freq_hz, system_modes: Modes | None = None) -> _Oriented:
    if not isinstance(cut, OrthogonalCut):
        raise ModelError(f"cut: expected an OrthogonalCut, got {type(cut).__name__}")
    if isinstance(source, FRF):
        if freq_hz is not None:
            raise ModelError("freq_hz: applies to a Structure or StateSpace; a measured FRF keeps its own frequencies")
        g = cut.oriented(source, point=point)
        return _Oriented(g.freq_hz, g.values[0, 0], None)
    if isinstance(source, (Structure, StateSpace, BorderedStructure)):  # a bordered one: band-limited
        f = None if freq_hz is None else v.increasing_grid(freq_hz, "freq_hz")
        dense = not takes_band(source)
        if dense and system_modes is not None:
            _require_stable(system_modes.max_real_part)

        def check_poles(poles: np.ndarray) -> None:
            # The poles are every root of the system (one eigensolution for the check and G_y); where
            # some reach Re λ >= 0, modes() decides, which sets rigid-body (zero) roots apart.
            if float(np.max(poles.real)) >= 0.0:
                _require_stable(modes(source).max_real_part)

        osys = oriented_system(
            source,
            cut,
            point=point,
            freq_max_hz=None if f is None else float(f[-1]),
            check_poles=check_poles if dense and system_modes is None else None,
        )
        if osys.freq_max_hz is not None:  # a band-limited model keeps the roots in band: check those
            # less its rigid-body roots (a free motion the cut does not see), whose sign is rounding
            _require_stable(osys.max_elastic_real_part)
        if f is None:
            # The modes that G_y sees, from the poles already at hand (no second eigensolution);
            # a band-limited model is valid in its band only: the grid ends a quarter above it.
            lam = osys.poles[(osys.poles.imag > 0) & (np.abs(osys.residues) > 1e-12 * np.max(np.abs(osys.residues)))]
            top = None if osys.freq_max_hz is None else 1.25 * osys.freq_max_hz
            f = grid_around(np.abs(lam) / (2 * np.pi), -lam.real / np.abs(lam), freq_max_hz=top)

        def exact(freq):
            return osys(2j * np.pi * np.asarray(freq, dtype=float))

        if osys.use_direct:
            return _Oriented(f, exact(f), exact)
        few = osys.poles.size <= _FEW_POLES  # Newton per minimum in Python floats
        return _Oriented(f, exact(f), exact, osys.derivatives_hz, osys.derivatives_hz_at if few else None)
    raise ModelError(f"source: expected an FRF, Structure or StateSpace, got {type(source).__name__}")


def _require_stable(max_real_part: float) -> None:
    """Eq. 7 presumes a machine that is stable before it cuts: refuse one whose roots reach Re λ >= 0 (1/s)."""
    if max_real_part >= 0.0:
        raise ModelError(
            f"system: not stable without cutting (largest real part of its roots {max_real_part:.4g} 1/s >= 0: "
            "an undamped mode, or a drive tuning that does not hold the axis); the limit width of eq. 7 does not apply"
        )


def oriented_receptance(source, cut: OrthogonalCut, *, point: str | None = "tool", freq_hz=None) -> FRF:
    """Oriented receptance G_y (eq. 2) of a measured FRF or of a system, shape (1, 1, n_freq).

    For a system the frequencies are ``freq_hz`` or :func:`frequency_grid`.

    Parameters
    ----------
    source : FRF, Structure or StateSpace
        A measured point FRF holding the cut's channels, or a system.
    cut : OrthogonalCut
        Cutting force constant and directions.
    point : str or None
        Tool point whose channels ``point.direction`` the cut refers to (None: bare directions).
    freq_hz : array_like, optional
        Frequencies, Hz, for a system.
    """
    o = _oriented(source, cut, point, freq_hz)
    return FRF(o.freq_hz, o.gy[None, None, :], "receptance", ("oriented",), ("cutting force",))


def _merge(f: np.ndarray, g: np.ndarray, f_new: np.ndarray, g_new: np.ndarray):
    """``f ∪ f_new`` sorted, with the new points replacing grid points they coincide with."""
    keep = ~np.isin(f, f_new)
    f_all = np.concatenate([f[keep], f_new])
    g_all = np.concatenate([g[keep], g_new])
    order = np.argsort(f_all, kind="stable")
    f_all, g_all = f_all[order], g_all[order]
    distinct = np.concatenate([[True], np.diff(f_all) > 0])
    return f_all[distinct], g_all[distinct]


def _runs(mask: np.ndarray, joined: np.ndarray) -> list[slice]:
    """Slices of the maximal runs of True in ``mask`` whose neighbours are ``joined``."""
    links = mask[:-1] & mask[1:] & joined
    starts = np.flatnonzero(mask & np.concatenate([[True], ~links]))
    stops = np.flatnonzero(mask & np.concatenate([~links, [True]])) + 1
    return [slice(a, b) for a, b in zip(starts, stops)]


def _highest_lobe(n_lobes, f_valid: np.ndarray, b_valid: np.ndarray, b_min: float, lowest_rpm: float) -> int:
    """N_max: as given, or enough lobes to reach ``lowest_rpm`` wherever b_lim ≤ 100 · b_lim,min."""
    if n_lobes is not None:
        if not isinstance(n_lobes, (int, np.integer)) or n_lobes < 0:
            raise ModelError(f"n_lobes: expected an integer >= 0 (highest lobe number), got {n_lobes!r}")
        return int(n_lobes)
    f_hi = float(np.max(f_valid[b_valid <= _RELEVANT_WIDTH * b_min]))
    n_max = int(np.ceil(60.0 * f_hi / lowest_rpm))
    if n_max > _MAX_LOBES:
        warnings.warn(
            f"lobes: the speed range down to {lowest_rpm:g} rpm needs {n_max} lobes; computing N = 0…{_MAX_LOBES} only",
            stacklevel=3,
        )
        n_max = _MAX_LOBES
    return n_max


@dataclass(frozen=True)
class _LobePoints:
    """Steps 1–2, shared by :func:`lobes` and :func:`lobe_envelope`: the lobes as polylines.

    grid: the requested speeds, rpm; curves: lobes N = 0…N_max over the frequencies where
    Re G_y < 0; b_min (m) and f_at_min (Hz): the absolute minimum; f_refined: the refined minima, Hz.
    """

    grid: np.ndarray
    curves: LobeCurves
    b_min: float
    f_at_min: float
    f_refined: np.ndarray

    def min_speeds(self) -> np.ndarray:
        """The speeds of the refined minima and of the absolute minimum on every lobe, rpm (the diagram's)."""
        at = np.isin(self.curves.freq_hz, np.append(self.f_refined, self.f_at_min))
        return self.curves.speed_rpm[:, at].ravel()


def _check_size(source, speed_rpm, n_speeds, n_lobes, freq_hz) -> None:
    """Sizes before any array is built (:mod:`chatterlab._limits`): ~8 float rows per speed and per
    (lobe, frequency) pair; a system's grid has at least its 2000 base frequencies."""
    n_speed = n_speeds if isinstance(n_speeds, (int, np.integer)) and n_speeds > 0 else np.size(speed_rpm)
    n_freq = source.freq_hz.size if isinstance(source, FRF) else np.size(freq_hz) if freq_hz is not None else 2000
    freq_text = (
        f"{n_freq} frequencies" if isinstance(source, FRF) or freq_hz is not None else "at least 2000 frequencies"
    )
    speed_text = f"--speed-points {n_speed}" + (f" and --lobes {n_lobes}" if n_lobes is not None else "")
    n_rows = float(n_speed) + (float(n_lobes) + 1) * n_freq if isinstance(n_lobes, (int, np.integer)) else n_speed
    _limits.check(
        f"{speed_text} over {freq_text}",
        memory_bytes=8 * _limits.FLOAT_BYTES * n_rows,
        steps=float(n_lobes) + 1 if isinstance(n_lobes, (int, np.integer)) else 0.0,
        step_name="lobes",
    )


def _lobe_points(source, cut, speed_rpm, n_speeds, n_lobes, point, freq_hz, system_modes) -> _LobePoints:
    """Steps 1–2 of the module docstring for the arguments of :func:`lobes`."""
    _check_size(source, speed_rpm, n_speeds, n_lobes, freq_hz)
    grid = speed_grid(speed_rpm, n_speeds)
    o = _oriented(source, cut, point, freq_hz, system_modes)
    re = o.gy.real
    valid = (re < 0) & (o.freq_hz > 0)
    if not valid.any():
        raise ModelError(
            "source: Re G_y >= 0 at every frequency, so no width of cut chatters; check the cut's "
            "normal/force directions and the sign convention of the FRF (e^{+jωt}: Im < 0 at resonance)"
        )
    f_refined, g_refined = refine_minima(
        o.freq_hz, o.gy, local_minima(re, valid), o.exact, derivatives=o.derivatives, derivatives_at=o.derivatives_at
    )
    f, g = _merge(o.freq_hz, o.gy, f_refined, g_refined)
    valid = (g.real < 0) & (f > 0)
    b_all = b_lim(g, cut.c0)
    i_min = int(np.argmin(np.where(valid, b_all, np.inf)))
    b_min, f_at_min = float(b_all[i_min]), float(f[i_min])

    n_max = _highest_lobe(n_lobes, f[valid], b_all[valid], b_min, grid[0])
    numbers = np.arange(n_max + 1)

    idx = np.flatnonzero(valid)
    fv, gv, bv = f[idx], g[idx], b_all[idx]
    speeds = lobe_speed_rpm(fv, gv, numbers[:, None])  # (n_lobes, n_valid)
    curves = LobeCurves(numbers, speeds, bv, fv, np.diff(idx) == 1)
    return _LobePoints(grid, curves, b_min, f_at_min, f_refined)


def lobes(
    source: FRF | Structure | StateSpace,
    cut: OrthogonalCut,
    *,
    speed_rpm,
    n_speeds: int | None = None,
    n_lobes: int | None = None,
    point: str | None = "tool",
    freq_hz=None,
) -> LobeDiagram:
    """Stability lobe diagram of a cut on a measured FRF or a system (eqs. 7–8, Fig. 9).

    Parameters
    ----------
    source : FRF, Structure or StateSpace
        A measured or computed point FRF holding the cut's channels (a 1×1 FRF for a
        single-direction cut), or a system whose FRF is computed here.
    cut : OrthogonalCut
        Cutting force constant C0, normal and force directions (G_y = factor · nᵀ G f).
    speed_rpm : array_like
        Spindle-speed grid, rpm, strictly increasing and > 0 — or (min, max) with ``n_speeds``.
    n_speeds : int, optional
        Number of evenly spaced speeds over ``speed_rpm = (min, max)``.
    n_lobes : int, optional
        Highest lobe number N_max (lobes N = 0…N_max); default: enough lobes to reach the lowest
        speed at every frequency where ``b_lim`` is within 100× its minimum.
    point : str or None
        Tool point whose channels ``point.direction`` the cut refers to (None: bare directions).
    freq_hz : array_like, optional
        Frequencies, Hz, for a system (default: the grid of :func:`frequency_grid` around the
        modes that G_y sees).

    Returns
    -------
    LobeDiagram
        For a measured FRF, ``b_lim_min_m`` is the lowest sample's limit, or below it only where
        the three-point refinement is confirmed by the next samples on each side
        (:mod:`chatterlab.process._minima`): noise never pulls it below the data.

    Examples
    --------
    An SDOF tool of 500 Hz, ζ = 3 %, k = 2·10⁷ N/m cut with C0 = 2000 N/mm²: the lowest limit
    width is b_lim,min = 2kζ(1 + ζ)/C0 = 0.618 mm.

    >>> from chatterlab.dynamics import Structure
    >>> from chatterlab.process import OrthogonalCut
    >>> s = Structure.from_modal([500.0], [0.03], k=[2e7])
    >>> d = lobes(s, OrthogonalCut.single(2e9), speed_rpm=(2000.0, 20000.0), n_speeds=200)
    >>> print(f"{d.b_lim_min_m * 1e3:.4f} mm")
    0.6180 mm
    """
    p = _lobe_points(source, cut, speed_rpm, n_speeds, n_lobes, point, freq_hz, None)
    grid, curves, b_min = p.grid, p.curves, p.b_min
    # Steps 3–4: the lobe-minimum speeds (the refined minima and the absolute minimum are points of
    # every lobe) and the crossings join the grid.
    min_speeds = p.min_speeds()
    inside = (min_speeds > grid[0]) & (min_speeds < grid[-1])
    refined = np.union1d(grid, min_speeds[inside])
    refined = np.union1d(refined, crossings(curves, refined, envelope(curves, refined)))
    result = envelope(curves, refined)
    env, env_freq, env_lobe = result.b_lim_m, result.chatter_freq_hz(curves, refined), result.lobe(curves)
    touching = np.flatnonzero(env <= b_min * (1 + 1e-9))
    if touching.size:
        speed_at_min = float(refined[touching[-1]])
    else:
        speed_at_min = float(refined[np.argmin(env)]) if np.isfinite(env).any() else math.nan

    branches = [
        Lobe(int(n), curves.speed_rpm[row, run], curves.b_lim_m[run], curves.freq_hz[run])
        for row, n in enumerate(curves.numbers)
        for run in _runs((curves.speed_rpm[row] >= grid[0]) & (curves.speed_rpm[row] <= grid[-1]), curves.joined)
        if run.stop - run.start >= 2
    ]
    return LobeDiagram(
        speed_rpm=refined,
        b_lim_envelope_m=env,
        chatter_freq_hz_envelope=env_freq,
        lobe_envelope=env_lobe,
        lobes=tuple(branches),
        b_lim_min_m=b_min,
        chatter_freq_hz_at_min=p.f_at_min,
        speed_rpm_at_min=speed_at_min,
        c0=cut.c0,
    )


def lobe_envelope(
    source: FRF | Structure | StateSpace,
    cut: OrthogonalCut,
    *,
    speed_rpm,
    n_speeds: int | None = None,
    n_lobes: int | None = None,
    point: str | None = "tool",
    freq_hz=None,
    system_modes: Modes | None = None,
) -> LobeEnvelope:
    """The lower envelope of the lobes on ``speed_rpm`` and b_lim,min, without the lobe diagram.

    The same computation as :func:`lobes` (steps 1–3 of the module docstring, one implementation),
    less what only a diagram needs: no lobe branches, no grid refinement, no crossings, no chatter
    frequency along the envelope.  ``lobe_envelope(...).b_lim_envelope_m`` equals
    ``lobes(...).envelope_at(speed_rpm)`` and ``b_lim_min_m`` equals ``lobes(...).b_lim_min_m``
    — the fast path of a parameter study (:mod:`chatterlab.studies`).

    Parameters
    ----------
    source : FRF, Structure or StateSpace
        A measured or computed point FRF holding the cut's channels, or a system.
    cut : OrthogonalCut
        Cutting force constant C0 (N/m²), normal and force directions.
    speed_rpm : array_like
        Spindle-speed grid, rpm, strictly increasing and > 0 — or (min, max) with ``n_speeds``.
    n_speeds : int, optional
        Number of evenly spaced speeds over ``speed_rpm = (min, max)``.
    n_lobes : int, optional
        Highest lobe number N_max (default as in :func:`lobes`).
    point : str or None
        Tool point whose channels ``point.direction`` the cut refers to (None: bare directions).
    freq_hz : array_like, optional
        Frequencies, Hz, for a system (default as in :func:`lobes`).
    system_modes : Modes, optional
        ``dynamics.modes(source)`` when the caller has computed it already: the stability check
        uses it instead of a second eigensolution (a system only).

    Examples
    --------
    The SDOF tool of :func:`lobes`: b_lim,min = 2kζ(1 + ζ)/C0 = 0.618 mm.

    >>> from chatterlab.dynamics import Structure
    >>> from chatterlab.process import OrthogonalCut
    >>> s = Structure.from_modal([500.0], [0.03], k=[2e7])
    >>> e = lobe_envelope(s, OrthogonalCut.single(2e9), speed_rpm=(2000.0, 20000.0), n_speeds=200)
    >>> print(f"{e.b_lim_min_m * 1e3:.4f} mm, {e.b_lim_envelope_m.size} speeds")
    0.6180 mm, 200 speeds
    """
    p = _lobe_points(source, cut, speed_rpm, n_speeds, n_lobes, point, freq_hz, system_modes)
    # The envelope at a grid speed depends on that speed alone, so on the requested grid it is
    # the diagram's envelope at those speeds, exactly.
    return LobeEnvelope(
        speed_rpm=p.grid,
        b_lim_envelope_m=envelope_values(p.curves, p.grid),
        b_lim_min_m=p.b_min,
        chatter_freq_hz_at_min=p.f_at_min,
        c0=cut.c0,
    )
