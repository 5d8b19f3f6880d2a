"""The stability lobe diagram result: lobes, their lower envelope, the absolute minimum (Fig. 9)."""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

import numpy as np

__all__ = ["Lobe", "LobeDiagram"]


def _jsonable(values: np.ndarray) -> list:
    """Floats as a list, non-finite entries (an infinite limit width) as None."""
    return [float(x) if math.isfinite(x) else None for x in np.asarray(values, dtype=float)]


def _number(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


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

    def to_dict(self) -> dict:
        return {
            "N": int(self.N),
            "speed_rpm": _jsonable(self.speed_rpm),
            "b_lim_m": _jsonable(self.b_lim_m),
            "chatter_freq_hz": _jsonable(self.chatter_freq_hz),
        }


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
        Lobe number N forming the envelope (-1 where the envelope is inf).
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
        Cutting force constant used, N/m².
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

    def envelope_at(self, speed_rpm) -> np.ndarray:
        """The envelope interpolated (linearly) at ``speed_rpm``, m; NaN outside the range."""
        s = np.asarray(speed_rpm, dtype=float)
        return np.interp(s, self.speed_rpm, self.b_lim_envelope_m, left=np.nan, right=np.nan)

    def to_dict(self) -> dict:
        """JSON-ready form; infinite limit widths become None."""
        return {
            "c0_n_per_m2": self.c0,
            "b_lim_min_m": _number(self.b_lim_min_m),
            "chatter_freq_hz_at_min": _number(self.chatter_freq_hz_at_min),
            "speed_rpm_at_min": _number(self.speed_rpm_at_min),
            "speed_rpm": _jsonable(self.speed_rpm),
            "b_lim_envelope_m": _jsonable(self.b_lim_envelope_m),
            "chatter_freq_hz_envelope": _jsonable(self.chatter_freq_hz_envelope),
            "lobe_envelope": [int(n) for n in self.lobe_envelope],
            "lobes": [lobe.to_dict() for lobe in self.lobes],
        }

    def to_csv(self, path: str | os.PathLike) -> None:
        """Write the envelope: columns ``speed_rpm,b_lim_m,chatter_freq_hz,N`` (inf/nan where none)."""
        table = np.column_stack(
            [self.speed_rpm, self.b_lim_envelope_m, self.chatter_freq_hz_envelope, self.lobe_envelope]
        )
        header = f"b_lim_min_m={self.b_lim_min_m:.9g} chatter_freq_hz_at_min={self.chatter_freq_hz_at_min:.9g}\n"
        header += "speed_rpm,b_lim_m,chatter_freq_hz,N"
        np.savetxt(path, table, delimiter=",", header=header, fmt=["%.9g", "%.9g", "%.9g", "%d"], comments="# ")

    def plot(self, ax=None):
        """Lobes and their envelope, b in mm against speed in rpm, stable region hatched (Fig. 9).

        Returns the axes.
        """
        import matplotlib.pyplot as plt

        if ax is None:
            _, ax = plt.subplots(figsize=(8, 4.5))
        env_mm = 1e3 * self.b_lim_envelope_m
        finite = np.isfinite(env_mm)
        # Lobes rise to vertical asymptotes: show up to a few times the envelope's highest point.
        top = 1.3 * float(np.max(env_mm[finite])) if finite.any() else 1e3 * 3 * self.b_lim_min_m
        top = min(top, 1e3 * 10 * self.b_lim_min_m) if math.isfinite(self.b_lim_min_m) else top
        if self.lobes:  # one line through all lobes, NaN between them: drawn far faster than a line each
            gap = [np.nan]
            ax.plot(np.concatenate([np.r_[lobe.speed_rpm, gap] for lobe in self.lobes]),
                    np.concatenate([np.r_[1e3 * lobe.b_lim_m, gap] for lobe in self.lobes]), color="0.6", lw=0.7)
        shown = np.where(finite, np.minimum(env_mm, top), top)
        ax.fill_between(self.speed_rpm, 0.0, shown, facecolor="none", edgecolor="tab:green",
                        hatch="///", lw=0.0, label="stable")
        ax.plot(self.speed_rpm, shown, color="tab:blue", lw=1.6, label="envelope")
        if math.isfinite(self.b_lim_min_m):
            ax.axhline(1e3 * self.b_lim_min_m, color="tab:red", ls="--", lw=0.8,
                       label=f"b_lim,min = {1e3 * self.b_lim_min_m:.3g} mm")
        ax.set_xlim(self.speed_rpm[0], self.speed_rpm[-1])
        ax.set_ylim(0.0, top)
        ax.set_xlabel("spindle speed [rpm]")
        ax.set_ylabel("limit width of cut b_lim [mm]")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper right", fontsize="small")
        return ax
