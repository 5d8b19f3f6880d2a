"""The stability lobe diagram result: lobes, their lower envelope, the absolute minimum (Fig. 9).

Outputs are bounded: :meth:`LobeDiagram.to_dict` stores the envelope on the speed grid and the
lobes *as drawn* (:meth:`LobeDiagram.drawn_lobes`); every lobe at every frequency, n_freq × n_lobes
values, only with ``full=True`` (for a 100,000-point noisy FRF 80 MB of JSON in full, 0.7 MB as drawn).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

import numpy as np

from chatterlab import _repr

__all__ = ["Lobe", "LobeDiagram", "LobeEnvelope"]

DRAWN_TOLERANCE = 2e-3  # of the plot's width and height: about a pixel of the 150-dpi figure of `lobes --plot`


def _jsonable(values: np.ndarray) -> list:
    """Floats as a list, non-finite entries (an infinite limit width) as None."""
    return [float(x) if math.isfinite(x) else None for x in np.asarray(values, dtype=float)]


def _number(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def _array(values, missing: float) -> np.ndarray:
    """Inverse of :func:`_jsonable`: None becomes ``missing`` (inf for a width, NaN for a frequency)."""
    return np.array([missing if x is None else x for x in values], dtype=float)


def _simplified(x: np.ndarray, y: np.ndarray, tolerance: float, keep: np.ndarray) -> np.ndarray:
    """Indices of the polyline (x, y) kept by Ramer–Douglas–Peucker at ``tolerance``, ascending.

    Every dropped point lies within ``tolerance`` (Euclidean, in the units of x and y) of the
    chord between the kept points around it.  ``keep``: indices kept in any case (the ends are
    always kept).  Level-synchronous: every open interval is split at its farthest point at
    once, so each pass is one vectorised sweep over the points not yet settled.
    """
    n = x.size
    kept = np.zeros(n, dtype=bool)
    kept[[0, n - 1]] = True
    kept[keep] = True
    open_ = ~kept  # points inside intervals that may still need a split
    while open_.any():
        anchors = np.flatnonzero(kept)
        points = np.flatnonzero(open_)
        left = anchors[np.searchsorted(anchors, points) - 1]
        right = anchors[np.searchsorted(anchors, points)]
        dx, dy = x[right] - x[left], y[right] - y[left]
        px, py = x[points] - x[left], y[points] - y[left]
        chord = np.hypot(dx, dy)
        dist = np.where(chord > 0, np.abs(dx * py - dy * px) / np.where(chord > 0, chord, 1.0), np.hypot(px, py))
        # The farthest point of each interval (intervals are runs of equal `left`).
        starts = np.flatnonzero(np.concatenate([[True], left[1:] != left[:-1]]))
        farthest = np.maximum.reduceat(dist, starts)
        split = farthest > tolerance
        run = np.repeat(np.arange(starts.size), np.diff(np.append(starts, points.size)))
        at_max = (dist == farthest[run]) & split[run]
        first_max = np.unique(run[at_max], return_index=True)[1]
        kept[points[np.flatnonzero(at_max)[first_max]]] = True
        open_[points[~split[run]]] = False
        open_ &= ~kept
    return np.flatnonzero(kept)


def _in_sight(b_lim_m: np.ndarray, top_m: float) -> np.ndarray:
    """Indices of a branch's points that the simplification of :meth:`LobeDiagram.drawn_lobes` sees.

    All but the inner points of each run at or above the plot's top ``top_m`` (m): the curve is
    clipped there, so between the run's ends (kept: a branch end or a point of a segment that
    crosses the top) it is a straight line on which every inner point lies; the simplification
    would drop them all.  For the cross slide that is most of the millions of points of its lobes.
    The branch's lowest point is kept as well.
    """
    above = b_lim_m >= top_m
    hidden = above.copy()
    hidden[1:-1] &= above[:-2] & above[2:]
    hidden[:1] = hidden[-1:] = False
    if b_lim_m.size:
        hidden[np.argmin(b_lim_m)] = False
    return np.flatnonzero(~hidden)


@dataclass(frozen=True, eq=False)
class Lobe:
    """One branch of lobe N: the pairs speed ↔ b_lim ↔ chatter frequency of eqs. 7–8.

    A lobe contributes one branch per frequency band where ``Re G_y < 0`` and per stretch inside
    the diagram's speed range, so N may repeat in :attr:`LobeDiagram.lobes`.

    Attributes
    ----------
    N : int
        Whole waves on the surface per revolution.
    speed_rpm : ndarray, shape (n,)
        Spindle speed, rpm.
    b_lim_m : ndarray, shape (n,)
        Limit width of cut, m.
    chatter_freq_hz : ndarray, shape (n,)
        Chatter frequency at the stability limit, Hz.
    """

    N: int
    speed_rpm: np.ndarray
    b_lim_m: np.ndarray
    chatter_freq_hz: np.ndarray

    def __repr__(self) -> str:
        return (
            f"Lobe(N={self.N}, {self.speed_rpm.size} speeds {_repr.span(self.speed_rpm, 'rpm', fmt='.0f')}, "
            f"b_lim {_repr.span(self.b_lim_m, 'mm', 1e3)}, {_repr.span(self.chatter_freq_hz, 'Hz', fmt='.1f')})"
        )

    def to_dict(self) -> dict:
        return {
            "N": int(self.N),
            "speed_rpm": _jsonable(self.speed_rpm),
            "b_lim_m": _jsonable(self.b_lim_m),
            "chatter_freq_hz": _jsonable(self.chatter_freq_hz),
        }

    @classmethod
    def from_dict(cls, data: dict) -> Lobe:
        """Inverse of :meth:`to_dict`.

        Parameters
        ----------
        data : dict
            A mapping as written by :meth:`to_dict`.
        """
        return cls(
            int(data["N"]),
            _array(data["speed_rpm"], math.inf),
            _array(data["b_lim_m"], math.inf),
            _array(data["chatter_freq_hz"], math.nan),
        )


@dataclass(frozen=True, eq=False)
class LobeDiagram:
    """Result of :func:`chatterlab.process.lobes`.

    Attributes
    ----------
    speed_rpm : ndarray, shape (n_speeds,)
        The requested spindle-speed grid, rpm, with the lobe-minimum speeds and lobe crossings
        that fall between its points inserted (strictly increasing).
    b_lim_envelope_m : ndarray, shape (n_speeds,)
        Lower envelope of the lobes, m: cutting is stable for b below it (``inf`` where no lobe
        reaches a speed).
    chatter_freq_hz_envelope : ndarray, shape (n_speeds,)
        Chatter frequency of the lobe that forms the envelope, Hz (NaN where the envelope is inf).
    lobe_envelope : ndarray of int, shape (n_speeds,)
        Lobe number N forming the envelope (-1 where the envelope is inf); of lobes within
        ``TIE_RTOL`` = 1e-12 of the envelope at a speed (a crossing), the lowest, whose
        ``chatter_freq_hz_envelope`` is reported (:mod:`chatterlab.process._envelope`).
    lobes : tuple of Lobe
        The lobe branches inside the speed range, by N.
    b_lim_min_m : float
        Absolute minimum of the limit width (eq. 7) over all frequencies, m: stable at any speed
        below it.
    chatter_freq_hz_at_min : float
        Chatter frequency at that minimum, Hz.
    speed_rpm_at_min : float
        Speed in the range where the envelope is lowest, rpm — where it touches ``b_lim_min_m``
        when a lobe minimum lies in the range (the fastest such speed, i.e. the lowest N).
    c0 : float
        Cutting force constant used, N/m² (K_t for milling).
    axial_depth : bool
        A milling diagram: ``b_lim`` is the limit axial depth a_lim (labels only; default False).
    """

    speed_rpm: np.ndarray
    b_lim_envelope_m: np.ndarray
    chatter_freq_hz_envelope: np.ndarray
    lobe_envelope: np.ndarray
    lobes: tuple[Lobe, ...]
    b_lim_min_m: float
    chatter_freq_hz_at_min: float
    speed_rpm_at_min: float
    c0: float
    axial_depth: bool = False

    def __repr__(self) -> str:
        return (
            f"LobeDiagram(b_lim_min {1e3 * self.b_lim_min_m:.4g} mm at {self.speed_rpm_at_min:.0f} rpm, "
            f"{self.chatter_freq_hz_at_min:.1f} Hz; {len(self.lobes)} lobes, {self.speed_rpm.size} speeds "
            f"{_repr.span(self.speed_rpm, 'rpm', fmt='.0f')})"
        )

    def envelope_at(self, speed_rpm) -> np.ndarray:
        """The envelope interpolated (linearly) at ``speed_rpm``, m; NaN outside the range.

        Parameters
        ----------
        speed_rpm : float or array_like
            Spindle speeds, rpm.
        """
        s = np.asarray(speed_rpm, dtype=float)
        return np.interp(s, self.speed_rpm, self.b_lim_envelope_m, left=np.nan, right=np.nan)

    def plot_top_m(self) -> float:
        """Top of the plot's b axis, m: 1.3 × the envelope's highest point, at most 10 × b_lim,min.

        Lobes rise to vertical asymptotes; above this they are out of sight.
        """
        finite = np.isfinite(self.b_lim_envelope_m)
        top = 1.3 * float(np.max(self.b_lim_envelope_m[finite])) if finite.any() else 3 * self.b_lim_min_m
        return min(top, 10 * self.b_lim_min_m) if math.isfinite(self.b_lim_min_m) else top

    def drawn_lobes(self, tolerance: float = DRAWN_TOLERANCE) -> tuple[Lobe, ...]:
        """The lobes decimated to what the plot draws.

        Rule: each branch is simplified (Ramer–Douglas–Peucker) in plot coordinates — speed over
        the speed range, ``min(b, top)/top`` with ``top`` = :meth:`plot_top_m` — so that every
        point left out lies within ``tolerance`` (a fraction of the plot's width and height) of
        the drawn curve.  Always kept: each branch's ends, its lowest point (minima exactly),
        and both points of every segment that crosses ``top`` (so a chord never cuts through the
        visible part).  The number of points follows the curve's shape, not the FRF's sampling:
        a noisy FRF's zig-zag below the tolerance is not drawn.

        Parameters
        ----------
        tolerance : float
            Largest distance of a left-out point from the drawn curve, as a fraction of the plot's
            width and height (dimensionless).
        """
        if not self.lobes:
            return ()
        top = self.plot_top_m()
        width = float(self.speed_rpm[-1] - self.speed_rpm[0]) or 1.0
        # All branches go through one simplification (one call per branch, hundreds of them, cost
        # as much as drawing the figure); each branch's ends are kept, so no interval spans two
        # branches and each is simplified as if alone.
        shown = [_in_sight(lobe.b_lim_m, top) for lobe in self.lobes]
        sizes = np.array([index.size for index in shown])
        starts = np.cumsum(sizes) - sizes
        branch = np.repeat(np.arange(sizes.size), sizes)
        x = np.concatenate([(lobe.speed_rpm[i] - self.speed_rpm[0]) / width for lobe, i in zip(self.lobes, shown)])
        b = np.concatenate([lobe.b_lim_m[i] for lobe, i in zip(self.lobes, shown)])
        first, last = starts[sizes > 0], (starts + sizes - 1)[sizes > 0]
        rank = np.cumsum(sizes > 0) - 1  # a branch's place among the non-empty ones
        lowest = np.flatnonzero(b == np.minimum.reduceat(b, first)[rank[branch]])
        lowest = lowest[np.unique(branch[lowest], return_index=True)[1]]  # the first one, as argmin
        above = b >= top
        crossing = np.flatnonzero(above[1:] != above[:-1])  # one between two branches joins kept ends
        keep = np.concatenate([first, last, lowest, crossing, crossing + 1])
        kept = _simplified(x, np.minimum(b, top) / top, tolerance, keep) if b.size else np.zeros(0, dtype=int)
        pieces = np.split(kept, np.searchsorted(kept, starts[1:]))
        out = []
        for lobe, index, piece, start in zip(self.lobes, shown, pieces, starts):
            i = index[piece - start]
            out.append(Lobe(lobe.N, lobe.speed_rpm[i], lobe.b_lim_m[i], lobe.chatter_freq_hz[i]))
        return tuple(out)

    def to_dict(self, *, full: bool = False) -> dict:
        """JSON-ready form; infinite limit widths become None.

        ``axial_depth`` says whether ``b_lim`` is a milling limit axial depth a_lim.  The envelope is
        stored on the whole speed grid; the lobes as drawn
        (:meth:`drawn_lobes`, whose rule ``lobes_drawn`` records), or with ``full=True`` every
        branch at every frequency (the size of the FRF times the number of lobes).

        Parameters
        ----------
        full : bool
            Store every branch at every frequency instead of the lobes as drawn.
        """
        lobes = self.lobes if full else self.drawn_lobes()
        return {
            "c0_n_per_m2": self.c0,
            "b_lim_min_m": _number(self.b_lim_min_m),
            "chatter_freq_hz_at_min": _number(self.chatter_freq_hz_at_min),
            "speed_rpm_at_min": _number(self.speed_rpm_at_min),
            "speed_rpm": _jsonable(self.speed_rpm),
            "b_lim_envelope_m": _jsonable(self.b_lim_envelope_m),
            "chatter_freq_hz_envelope": _jsonable(self.chatter_freq_hz_envelope),
            "lobe_envelope": [int(n) for n in self.lobe_envelope],
            "lobes": [lobe.to_dict() for lobe in lobes],
            "lobes_drawn": None if full else {"tolerance": DRAWN_TOLERANCE, "b_lim_top_m": _number(self.plot_top_m())},
            "axial_depth": self.axial_depth,
        }

    @classmethod
    def from_dict(cls, data: dict) -> LobeDiagram:
        """Inverse of :meth:`to_dict` (the lobes as stored: all of them only from ``full=True``).

        Parameters
        ----------
        data : dict
            A mapping as written by :meth:`to_dict`.
        """

        def scalar(key):
            return math.nan if data[key] is None else float(data[key])

        return cls(
            speed_rpm=_array(data["speed_rpm"], math.nan),
            b_lim_envelope_m=_array(data["b_lim_envelope_m"], math.inf),
            chatter_freq_hz_envelope=_array(data["chatter_freq_hz_envelope"], math.nan),
            lobe_envelope=np.array(data["lobe_envelope"], dtype=int),
            lobes=tuple(Lobe.from_dict(lobe) for lobe in data["lobes"]),
            b_lim_min_m=math.inf if data["b_lim_min_m"] is None else float(data["b_lim_min_m"]),
            chatter_freq_hz_at_min=scalar("chatter_freq_hz_at_min"),
            speed_rpm_at_min=scalar("speed_rpm_at_min"),
            c0=float(data["c0_n_per_m2"]),
            axial_depth=bool(data.get("axial_depth", False)),  # absent from files written before the key
        )

    def to_csv(self, path: str | os.PathLike) -> None:
        """Write the envelope: columns ``speed_rpm,b_lim_m,chatter_freq_hz,N`` (inf/nan where none).

        Parameters
        ----------
        path : str or os.PathLike
            File to write.
        """
        table = np.column_stack(
            [self.speed_rpm, self.b_lim_envelope_m, self.chatter_freq_hz_envelope, self.lobe_envelope]
        )
        header = f"b_lim_min_m={self.b_lim_min_m:.9g} chatter_freq_hz_at_min={self.chatter_freq_hz_at_min:.9g}\n"
        header += "speed_rpm,b_lim_m,chatter_freq_hz,N"
        np.savetxt(path, table, delimiter=",", header=header, fmt=["%.9g", "%.9g", "%.9g", "%d"], comments="# ")

    def plot(self, ax=None):
        """Lobes and their envelope, b in mm against speed in rpm, stable region hatched (Fig. 9).

        Returns the axes.

        Parameters
        ----------
        ax : matplotlib Axes, optional
            Axes to draw on; default: a new figure.
        """
        if ax is None:
            import matplotlib.pyplot as plt

            _, ax = plt.subplots(figsize=(8, 4.5))
        env_mm = 1e3 * self.b_lim_envelope_m
        finite = np.isfinite(env_mm)
        top = 1e3 * self.plot_top_m()
        lobes = self.drawn_lobes()
        if lobes:  # one line through all lobes, NaN between them: drawn far faster than a line each
            gap = [np.nan]
            ax.plot(
                np.concatenate([np.r_[lobe.speed_rpm, gap] for lobe in lobes]),
                np.concatenate([np.r_[1e3 * lobe.b_lim_m, gap] for lobe in lobes]),
                color="0.6",
                lw=0.7,
            )
        shown = np.where(finite, np.minimum(env_mm, top), top)
        ax.fill_between(
            self.speed_rpm, 0.0, shown, facecolor="none", edgecolor="tab:green", hatch="///", lw=0.0, label="stable"
        )
        ax.plot(self.speed_rpm, shown, color="tab:blue", lw=1.6, label="envelope")
        if math.isfinite(self.b_lim_min_m):
            ax.axhline(
                1e3 * self.b_lim_min_m,
                color="tab:red",
                ls="--",
                lw=0.8,
                label=f"{'a' if self.axial_depth else 'b'}_lim,min = {1e3 * self.b_lim_min_m:.3g} mm",
            )
        ax.set_xlim(self.speed_rpm[0], self.speed_rpm[-1])
        ax.set_ylim(0.0, top)
        ax.set_xlabel("spindle speed [rpm]")
        ax.set_ylabel("limit axial depth a_lim [mm]" if self.axial_depth else "limit width of cut b_lim [mm]")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper right", fontsize="small")
        return ax


@dataclass(frozen=True, eq=False)
class LobeEnvelope:
    """Result of :func:`chatterlab.process.lobe_envelope`: the envelope on the requested speeds only.

    Attributes
    ----------
    speed_rpm : ndarray, shape (n_speeds,)
        The requested spindle-speed grid, rpm (nothing inserted).
    b_lim_envelope_m : ndarray, shape (n_speeds,)
        Lower envelope of the lobes at those speeds, m (``inf`` where no lobe reaches).
    b_lim_min_m : float
        Absolute minimum of the limit width (eq. 7), m.
    chatter_freq_hz_at_min : float
        Chatter frequency at that minimum, Hz.
    c0 : float
        Cutting force constant used, N/m².
    """

    speed_rpm: np.ndarray
    b_lim_envelope_m: np.ndarray
    b_lim_min_m: float
    chatter_freq_hz_at_min: float
    c0: float

    def __repr__(self) -> str:
        return (
            f"LobeEnvelope(b_lim_min {1e3 * self.b_lim_min_m:.4g} mm, {self.chatter_freq_hz_at_min:.1f} Hz; "
            f"{self.speed_rpm.size} speeds {_repr.span(self.speed_rpm, 'rpm', fmt='.0f')})"
        )

    def to_dict(self) -> dict:
        return {
            "speed_rpm": _jsonable(self.speed_rpm),
            "b_lim_envelope_m": _jsonable(self.b_lim_envelope_m),
            "b_lim_min_m": _number(self.b_lim_min_m),
            "chatter_freq_hz_at_min": _number(self.chatter_freq_hz_at_min),
            "c0": float(self.c0),
        }

    def plot(self, ax=None):
        """The envelope, b in mm against speed in rpm, and b_lim,min; returns the axes.

        Parameters
        ----------
        ax : matplotlib Axes, optional
            Axes to draw on; default: a new figure.
        """
        import matplotlib.pyplot as plt

        if ax is None:
            _, ax = plt.subplots(figsize=(8, 4.5))
        ax.plot(self.speed_rpm, 1e3 * self.b_lim_envelope_m, color="tab:blue", lw=1.6, label="envelope")
        if math.isfinite(self.b_lim_min_m):
            ax.axhline(1e3 * self.b_lim_min_m, color="tab:red", ls="--", lw=0.8, label="b_lim,min")
        ax.set_xlabel("spindle speed [rpm]")
        ax.set_ylabel("limit width of cut b_lim [mm]")
        ax.legend(loc="upper right", fontsize="small")
        return ax
