"""Results of the exact milling methods: multipliers at a point, the limit curve, the stability map."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from chatterlab import _repr
from chatterlab.process.diagram import _jsonable, _number

__all__ = ["FloquetMultipliers", "MillingStability", "StabilityMap"]

_REAL = 1e-7  # |Im μ| below this fraction of |μ|: a real multiplier


def bifurcation(multiplier: complex) -> str:
    """How a critical multiplier μ crosses the unit circle: "hopf" (complex), "flip" (real < 0) or "fold"."""
    mu = complex(multiplier)
    if not math.isfinite(mu.real):
        return "none"
    if abs(mu.imag) > _REAL * abs(mu):
        return "hopf"
    return "flip" if mu.real < 0 else "fold"


@dataclass(frozen=True, eq=False)
class FloquetMultipliers:
    """Eigenvalues of the period map at one (speed, depth).

    Attributes
    ----------
    multipliers : ndarray, complex, shape (dim,)
        Floquet multipliers μ, by decreasing modulus (dimensionless).
    speed_rpm, depth_m, period_s : float
        Spindle speed (rpm), axial depth (m), period of the coefficients T (s).
    method : str
        "sdm" or "spectral".
    """

    multipliers: np.ndarray
    speed_rpm: float
    depth_m: float
    period_s: float
    method: str

    def __repr__(self) -> str:
        return (
            f"FloquetMultipliers({self.speed_rpm:g} rpm, a {1e3 * self.depth_m:.4g} mm: ρ {self.spectral_radius:.6g}, "
            f"{self.bifurcation}, {self.method})"
        )

    @property
    def spectral_radius(self) -> float:
        """ρ = max |μ|: stable below 1."""
        return float(np.abs(self.multipliers[0]))

    @property
    def critical(self) -> complex:
        """The multiplier of largest modulus."""
        return complex(self.multipliers[0])

    @property
    def stable(self) -> bool:
        return self.spectral_radius < 1.0

    @property
    def bifurcation(self) -> str:
        """How the critical multiplier would cross the unit circle: "hopf", "flip" (real, < 0) or "fold"."""
        return bifurcation(self.critical)

    def to_dict(self) -> dict:
        return {
            "speed_rpm": self.speed_rpm,
            "depth_m": self.depth_m,
            "period_s": self.period_s,
            "method": self.method,
            "spectral_radius": self.spectral_radius,
            "bifurcation": self.bifurcation,
            "multipliers_real": self.multipliers.real.tolist(),
            "multipliers_imag": self.multipliers.imag.tolist(),
        }


@dataclass(frozen=True, eq=False)
class MillingStability:
    """Result of :func:`chatterlab.process.milling.milling_stability`: the exact limit at each speed.

    Attributes
    ----------
    speed_rpm : ndarray, shape (n_speeds,)
        Spindle speeds, rpm.
    b_lim_m : ndarray, shape (n_speeds,)
        Critical axial depth of cut, m (``inf``: stable up to the depth searched).
    chatter_freq_hz : ndarray, shape (n_speeds,)
        Chatter frequency at the limit from the critical multiplier, Hz.
    multiplier : ndarray, complex, shape (n_speeds,)
        Critical multiplier at the limit (|μ| = 1).
    bifurcation : tuple of str
        "hopf" (complex pair), "flip" (μ = −1, period doubling), "fold" (μ = +1) or "none" per speed.
    estimated_error : ndarray, shape (n_speeds,)
        Estimated relative error of each limit from the last refinement (dimensionless).
    map_dimension : ndarray of int, shape (n_speeds,)
        Dimension of the period map at the last refinement.
    method : str
        "sdm" or "spectral".
    """

    speed_rpm: np.ndarray
    b_lim_m: np.ndarray
    chatter_freq_hz: np.ndarray
    multiplier: np.ndarray
    bifurcation: tuple[str, ...]
    estimated_error: np.ndarray
    map_dimension: np.ndarray
    method: str

    def __repr__(self) -> str:
        flips = sum(b == "flip" for b in self.bifurcation)
        return (
            f"MillingStability({self.method}, {self.speed_rpm.size} speeds {_repr.span(self.speed_rpm, 'rpm', fmt='.0f')}, "
            f"b_lim min {1e3 * self.b_lim_min_m:.4g} mm at {self.speed_rpm_at_min:.0f} rpm, {flips} flip)"
        )

    @property
    def _at_min(self) -> int:
        finite = np.where(np.isfinite(self.b_lim_m), self.b_lim_m, np.inf)
        return int(np.argmin(finite))

    @property
    def b_lim_min_m(self) -> float:
        """Smallest limit over the speeds computed, m."""
        return float(self.b_lim_m[self._at_min])

    @property
    def speed_rpm_at_min(self) -> float:
        return float(self.speed_rpm[self._at_min])

    @property
    def chatter_freq_hz_at_min(self) -> float:
        return float(self.chatter_freq_hz[self._at_min])

    def to_dict(self) -> dict:
        """JSON-ready form with the keys of the turning lobes (``lobes`` is empty: one limit per speed)."""
        return {
            "method": self.method,
            "b_lim_min_m": _number(self.b_lim_min_m),
            "chatter_freq_hz_at_min": _number(self.chatter_freq_hz_at_min),
            "speed_rpm_at_min": _number(self.speed_rpm_at_min),
            "speed_rpm": _jsonable(self.speed_rpm),
            "b_lim_envelope_m": _jsonable(self.b_lim_m),
            "chatter_freq_hz_envelope": _jsonable(self.chatter_freq_hz),
            "bifurcation": list(self.bifurcation),
            "multiplier_real": _jsonable(self.multiplier.real),
            "multiplier_imag": _jsonable(self.multiplier.imag),
            "estimated_rel_error": _jsonable(self.estimated_error),
            "lobes": [],
            "axial_depth": True,  # as LobeDiagram.to_dict: b_lim is the limit axial depth a_lim
        }

    def plot(self, ax=None):
        """The limit depth (mm) against speed (rpm), Hopf parts in blue and flip parts in red; returns the axes.

        Parameters
        ----------
        ax : matplotlib Axes, optional
            Axes to draw on; default: a new figure.
        """
        import matplotlib.pyplot as plt

        if ax is None:
            _, ax = plt.subplots(figsize=(8, 4.5))
        mm = 1e3 * self.b_lim_m
        kinds = np.array(self.bifurcation)
        ax.plot(self.speed_rpm, mm, color="0.7", lw=0.8)
        for kind, color in (("hopf", "tab:blue"), ("flip", "tab:red"), ("fold", "tab:green")):
            shown = np.where(kinds == kind, mm, np.nan)
            if np.isfinite(shown).any():
                ax.plot(self.speed_rpm, shown, color=color, lw=1.8, label=f"{kind} lobes")
        finite = mm[np.isfinite(mm)]
        top = 1.3 * float(finite.max()) if finite.size else 1.0
        ax.fill_between(
            self.speed_rpm, 0.0, np.minimum(np.where(np.isfinite(mm), mm, top), top), color="tab:green", alpha=0.1
        )
        ax.set_xlim(self.speed_rpm[0], self.speed_rpm[-1])
        ax.set_ylim(0.0, top)
        ax.set_xlabel("spindle speed [rpm]")
        ax.set_ylabel("limit axial depth a_lim [mm]")
        ax.set_title(f"exact milling stability ({self.method})")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper right", fontsize="small")
        return ax


@dataclass(frozen=True, eq=False)
class StabilityMap:
    """Spectral radius of the period map on a (speed, depth) grid.

    Attributes
    ----------
    speed_rpm : ndarray, shape (n_speeds,)
        Spindle speeds, rpm.
    depth_m : ndarray, shape (n_depths,)
        Axial depths, m.
    spectral_radius : ndarray, shape (n_speeds, n_depths)
        ρ = max |μ| (stable below 1).
    method : str
        "sdm" or "spectral".
    """

    speed_rpm: np.ndarray
    depth_m: np.ndarray
    spectral_radius: np.ndarray
    method: str

    def __repr__(self) -> str:
        share = float(np.mean(self.spectral_radius < 1.0))
        return f"StabilityMap({self.speed_rpm.size} × {self.depth_m.size}, {100 * share:.0f} % stable, {self.method})"

    def to_dict(self) -> dict:
        return {
            "method": self.method,
            "speed_rpm": _jsonable(self.speed_rpm),
            "depth_m": _jsonable(self.depth_m),
            "spectral_radius": [_jsonable(row) for row in self.spectral_radius],
        }

    def plot(self, ax=None):
        """Unstable region shaded and the boundary ρ = 1 drawn over (speed, depth in mm); returns the axes.

        Parameters
        ----------
        ax : matplotlib Axes, optional
            Axes to draw on; default: a new figure.
        """
        import matplotlib.pyplot as plt

        if ax is None:
            _, ax = plt.subplots(figsize=(8, 4.5))
        x, y = np.meshgrid(self.speed_rpm, 1e3 * self.depth_m, indexing="ij")
        ax.contourf(x, y, np.log(self.spectral_radius), levels=[0.0, np.inf], colors=["tab:red"], alpha=0.25)
        ax.contour(x, y, self.spectral_radius, levels=[1.0], colors="k", linewidths=1.2)
        ax.set_xlabel("spindle speed [rpm]")
        ax.set_ylabel("axial depth a [mm]")
        ax.set_title(f"spectral radius of the period map ({self.method}); shaded: unstable")
        return ax
