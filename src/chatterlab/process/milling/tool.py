"""The milling cutter: teeth, diameter, pitch angles (uniform or variable), helix, runout.

Conventions (fixed here, used by every milling method and by the time domain):

* The cutter turns at spindle speed Ω (rad/s); angles φ are measured clockwise (the direction of
  rotation) from the +y axis, the feed is along +x (Altintas & Budak 1995).
* Teeth are numbered in cutting order: tooth j follows tooth j−1 at the pitch angle ``pitch[j]``
  (cyclic, so ``pitch[0]`` is the angle from the last tooth to tooth 0).  Tooth j sits at
  ``φ_j(t) = Ω t + θ_j`` with ``θ_0 = 0`` and ``θ_j = θ_{j−1} − pitch[j]``, and it cuts the surface
  left by tooth j−1 one tooth delay ``τ_j = pitch[j] / Ω`` earlier.
* Helix: a point at height z above the tool tip lags the tip by ``ψ(z) = 2 z tan(helix) / D``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from chatterlab import _validation as v
from chatterlab.errors import ModelError

__all__ = ["MillingTool"]

_PITCH_SUM_RTOL = 1e-6  # the pitch angles must close the circle to this fraction of 360°


@dataclass(frozen=True, eq=False)
class MillingTool:
    """A milling cutter.

    Parameters
    ----------
    teeth : int
        Number of teeth N (≥ 1).
    diameter : float
        Cutter diameter D, m (> 0).
    pitch_deg : array_like, shape (teeth,), optional
        Pitch angle of each tooth from the tooth before it, deg; positive, summing to 360.
        None (default): uniform pitch 360/N.
    helix_deg : float
        Helix angle, deg, in [0, 90) (default 0: straight teeth).
    runout : array_like, shape (teeth,), optional
        Radial runout of each tooth (its radius minus the nominal D/2), m; default 0.  Used by
        the time domain (static chip thickness); linear stability does not depend on it.
    """

    teeth: int
    diameter: float
    pitch_deg: np.ndarray | None = None
    helix_deg: float = 0.0
    runout: np.ndarray | None = None

    def __post_init__(self) -> None:
        if isinstance(self.teeth, bool) or not isinstance(self.teeth, int | np.integer) or self.teeth < 1:
            raise ModelError(f"teeth: expected a whole number of teeth >= 1, got {self.teeth!r}")
        teeth = int(self.teeth)
        diameter = v.positive_scalar(self.diameter, "diameter", "m")
        if self.pitch_deg is None:
            pitch = np.full(teeth, 360.0 / teeth)
        else:
            pitch = v.finite_array(self.pitch_deg, "pitch_deg", ndim=1)
            if pitch.size != teeth:
                raise ModelError(f"pitch_deg: expected {teeth} angles (one per tooth), got {pitch.size}")
            if np.any(pitch <= 0):
                raise ModelError(f"pitch_deg: every pitch angle must be > 0 deg, got {pitch.tolist()}")
            if abs(pitch.sum() - 360.0) > _PITCH_SUM_RTOL * 360.0:
                raise ModelError(f"pitch_deg: the pitch angles must sum to 360 deg, got {pitch.sum():.6g}")
            pitch = pitch * (360.0 / pitch.sum())
        helix = float(self.helix_deg)
        if not (math.isfinite(helix) and 0.0 <= helix < 90.0):
            raise ModelError(f"helix_deg: expected an angle in [0, 90) deg, got {self.helix_deg!r}")
        if self.runout is None:
            runout = np.zeros(teeth)
        else:
            runout = v.finite_array(self.runout, "runout", ndim=1)
            if runout.size != teeth:
                raise ModelError(f"runout: expected {teeth} values (one per tooth, m), got {runout.size}")
            if np.any(np.abs(runout) >= diameter / 2):
                raise ModelError(f"runout: must be smaller than the radius {diameter / 2:.6g} m")
        object.__setattr__(self, "teeth", teeth)
        object.__setattr__(self, "diameter", diameter)
        object.__setattr__(self, "pitch_deg", v.as_readonly(pitch))
        object.__setattr__(self, "helix_deg", helix)
        object.__setattr__(self, "runout", v.as_readonly(runout))

    def __repr__(self) -> str:
        pitch = "uniform" if self.uniform_pitch else "pitch " + "/".join(f"{p:.4g}" for p in np.asarray(self.pitch_deg))
        return (
            f"MillingTool({self.teeth} teeth, D {self.diameter * 1e3:.4g} mm, {pitch}, helix {self.helix_deg:.4g} deg)"
        )

    @property
    def pitch(self) -> np.ndarray:
        """Pitch angle of each tooth from the one before it, rad, shape (teeth,)."""
        return np.radians(np.asarray(self.pitch_deg))

    @property
    def uniform_pitch(self) -> bool:
        """Whether all pitch angles are equal (one delay)."""
        pitch = np.asarray(self.pitch_deg)
        return bool(np.allclose(pitch, 360.0 / self.teeth, rtol=0.0, atol=1e-9))

    @property
    def tooth_angles(self) -> np.ndarray:
        """Angular position θ_j of each tooth relative to tooth 0, rad, shape (teeth,); θ_0 = 0."""
        theta = -np.cumsum(self.pitch)
        return theta - theta[0]

    def tooth_delays(self, speed_rpm) -> np.ndarray:
        """Delay τ_j = pitch_j / Ω between tooth j−1 and tooth j, s, shape (..., teeth).

        Parameters
        ----------
        speed_rpm : float or array_like
            Spindle speed, rpm (> 0).
        """
        speed = np.asarray(speed_rpm, dtype=float)
        if np.any(~np.isfinite(speed)) or np.any(speed <= 0):
            raise ModelError(f"speed_rpm: expected spindle speeds > 0 rpm, got {speed_rpm!r:.60}")
        omega = speed[..., None] * (2.0 * np.pi / 60.0)
        return self.pitch / omega

    def lag_angle(self, axial_depth: float) -> float:
        """Helix lag ψ = 2 a tan(helix) / D of the top of a cut of axial depth ``a`` behind its tip, rad.

        Parameters
        ----------
        axial_depth : float
            Axial depth of cut a, m (≥ 0).
        """
        a = v.nonnegative_scalar(axial_depth, "axial_depth", "m")
        return 2.0 * a * math.tan(math.radians(self.helix_deg)) / self.diameter
