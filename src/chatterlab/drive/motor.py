"""The feed-drive motor: a PMSM reduced to its DC-motor equivalent (paper Chapter III, Fig. 2, eq. 9).

The paper replaces the three-phase permanent-magnet synchronous motor by one coil of a DC motor::

    L_s di/dt = U - R_s i - K_E ω          (armature circuit of one phase)
    M = K_Tcelk i,   K_Tcelk = 3/2 K_T     (eq. 9: the three coils together)
    J dω/dt = M - M_load                   (the rotor: the "Mechanical system" block of Fig. 2)

The rotor inertia J belongs to the mechanical side: in a coupled model it is the mass-matrix entry of
the rotor DOF of the :class:`~chatterlab.dynamics.Structure` (together with the coupling and screw
inertias), and :func:`chatterlab.drive.couple` does not add it again.  It is kept here so that a
model builder knows the motor's share.

Signs: positive current gives positive torque on the rotor DOF; the back-EMF ``K_E ω`` opposes the
applied voltage.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from chatterlab import _validation as v
from chatterlab.errors import ModelError

__all__ = ["PMSM", "ROTOR_INERTIA_ASSUMED"]

ROTOR_INERTIA_ASSUMED = 1.0e-3
"""Rotor inertia J used with Table IV, kg·m² — **assumed**, the paper does not give it.

Table IV's constants (K_T = 0.405 N·m/A, i.e. 0.61 N·m/A with eq. 9; K_E = 0.444 V·s/rad;
R_s = 1.5 Ω) describe a servo motor of the 4–8 N·m continuous-torque class (100 mm frame).
Manufacturers' data sheets of that class list rotor inertias of a few to about 15 kg·cm²
(3·10⁻⁴ … 1.5·10⁻³ kg·m²); 10 kg·cm² is a representative medium-inertia value.  It matters only
together with the screw and coupling inertias on the same DOF.
"""


@dataclass(frozen=True)
class PMSM:
    """Permanent-magnet synchronous motor as its DC-motor equivalent (Fig. 2, eq. 9).

    Parameters
    ----------
    R_s : float
        Resistance of one phase, Ω (> 0).
    L_s : float
        Inductance of one phase, H (> 0).
    K_E : float
        Voltage constant, V·s/rad (> 0).
    K_T : float
        Torque constant of one phase, N·m/A (> 0); the torque uses ``K_Tcelk = 1.5 K_T``.
    p_p : int
        Number of pole pairs (≥ 1), for the electrical frequency ``p_p ω``.
    J : float
        Rotor inertia, kg·m² (≥ 0); lives in the structure's rotor DOF (see the module notes).
    """

    R_s: float
    L_s: float
    K_E: float
    K_T: float
    p_p: int
    J: float = ROTOR_INERTIA_ASSUMED

    def __post_init__(self) -> None:
        object.__setattr__(self, "R_s", v.positive_scalar(self.R_s, "PMSM.R_s", "Ω"))
        object.__setattr__(self, "L_s", v.positive_scalar(self.L_s, "PMSM.L_s", "H"))
        object.__setattr__(self, "K_E", v.positive_scalar(self.K_E, "PMSM.K_E", "V·s/rad"))
        object.__setattr__(self, "K_T", v.positive_scalar(self.K_T, "PMSM.K_T", "N·m/A"))
        object.__setattr__(self, "J", v.nonnegative_scalar(self.J, "PMSM.J", "kg·m²"))
        if isinstance(self.p_p, bool) or int(self.p_p) != self.p_p or int(self.p_p) < 1:
            raise ModelError(f"PMSM.p_p: expected a whole number of pole pairs >= 1, got {self.p_p!r}")
        object.__setattr__(self, "p_p", int(self.p_p))

    @classmethod
    def paper_table_iv(cls, *, J: float = ROTOR_INERTIA_ASSUMED) -> PMSM:
        """Table IV: p_p = 3, R_s = 1.5 Ω, L_s = 13.3 mH, K_E = 0.4444 V·s/rad, K_T = 0.4054 N·m/A.

        ``J`` defaults to :data:`ROTOR_INERTIA_ASSUMED` (not in the paper).

        Parameters
        ----------
        J : float
            Rotor inertia, kg·m².
        """
        return cls(R_s=1.5, L_s=13.3e-3, K_E=0.4444, K_T=0.4054, p_p=3, J=J)

    @property
    def K_T_total(self) -> float:
        """``K_Tcelk = 3/2 K_T`` (eq. 9), N·m/A — torque per ampere of the equivalent coil."""
        return 1.5 * self.K_T

    @property
    def electrical_time_constant(self) -> float:
        """``L_s / R_s``, s."""
        return self.L_s / self.R_s

    def electrical_freq_hz(self, speed_rpm: float) -> float:
        """Electrical (stator current) frequency ``p_p · n``, Hz, at the rotor speed ``speed_rpm``.

        Parameters
        ----------
        speed_rpm : float
            Rotor speed, rpm.
        """
        return self.p_p * float(speed_rpm) / 60.0

    def voltage_transfer(self, s, load_inertia: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """``ω/U`` and ``i/U`` of the motor driving a rigid inertia, at complex frequencies ``s``.

        With ``J_tot = J + load_inertia``::

            ω/U = K_Tcelk / (L_s J_tot s² + R_s J_tot s + K_E K_Tcelk)
            i/U = J_tot s  / (L_s J_tot s² + R_s J_tot s + K_E K_Tcelk)

        Parameters
        ----------
        s : array_like, complex, rad/s
        load_inertia : float
            Inertia rigidly attached to the rotor, kg·m² (≥ 0).

        Returns
        -------
        (ndarray, ndarray)
            ``ω/U`` in rad/(V·s) and ``i/U`` in A/V, each of the shape of ``s``.
        """
        j_tot = self.J + v.nonnegative_scalar(load_inertia, "load_inertia", "kg·m²")
        if j_tot <= 0:
            raise ModelError("voltage_transfer: J + load_inertia must be > 0 kg·m²")
        s = np.asarray(s, dtype=complex)
        den = self.L_s * j_tot * s**2 + self.R_s * j_tot * s + self.K_E * self.K_T_total
        return self.K_T_total / den, j_tot * s / den
