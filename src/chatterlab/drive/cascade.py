"""The cascade control circuit of the paper's Fig. 3 and the drive's saturation limits.

Three nested loops, innermost first::

    x* ─►(+)─► C_θ ─► ×2π/p ─►(+)─► C_ω ─►(+)─► C_I ─► U ─► motor ─┬─ i ─► K_Tcelk ─► torque
         ▲ -  position loop      ▲ -  speed loop  ▲ -  current loop │
         │                       │                └──────── i ──────┘
         │                       └────────────── ω (rotor speed) ◄── structure
         └──────────────────────────────── x (rotor angle·p/2π, or a linear scale) ◄──┘

* position controller ``C_θ``: position error (m) → feed-velocity command (m/s); Table IV's
  ``r_θ = 5 1/s`` is a P controller.  ``2π/p`` (lead ``p`` in m) turns it into the rotor-speed
  command ω* (rad/s), so the loop is the same as one closed on the rotor angle with gain r_θ.
* speed controller ``C_ω``: rotor-speed error (rad/s) → current command i* (A); Table IV PI
  ``r_ω = 0.75 A·s/rad``, ``T_ω = 0.05 s``.
* current controller ``C_I``: current error (A) → voltage U (V); Table IV PI ``r_I = 0.8 V/A``,
  ``T_I = 0.004 s``.

A loop set to ``None`` is open, and then so must be every loop outside it: a drive with only the
current loop is a torque drive whose input is the current command.  The reference of the outermost
closed loop is the drive's input (see :data:`REFERENCE_INPUTS`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from chatterlab import _validation as v
from chatterlab.drive.controllers import PI, Controller, P
from chatterlab.errors import ModelError

__all__ = ["Cascade", "SaturationLimits", "LOOPS", "REFERENCE_INPUTS"]

LOOPS: tuple[str, ...] = ("current", "speed", "position")
"""Loop names, innermost first."""

REFERENCE_INPUTS: dict[int, str] = {0: "voltage_ref", 1: "current_ref", 2: "speed_ref", 3: "position_ref"}
"""Input name suffix (``"<drive>.<suffix>"``) by the number of closed loops; units V, A, rad/s, m."""

AntiWindup = Literal["clamping", "back_calculation"]


@dataclass(frozen=True)
class SaturationLimits:
    """Current and voltage limits of a drive, for the time domain (the linear coupling ignores them).

    How a simulator applies them (one drive, per time step):

    1. the current command ``i*`` (speed-controller output) is clipped to ``±current_a``;
    2. the voltage ``U`` (current-controller output) is clipped to ``±voltage_v``;
    3. anti-windup of the integrator of the saturating controller (state ``"<drive>.speed.integral"``
       for the current limit, ``"<drive>.current.integral"`` for the voltage limit):

       * ``"clamping"`` — the integrator stops (its derivative is set to 0) while the output is
         saturated and the error would drive it further into saturation;
       * ``"back_calculation"`` — the integrator (the error integral ``z``, output ``K z/T_i``)
         gets ``(u_sat - u)·T_i/(K·tracking_time_s)`` added to its derivative, so that the
         controller output relaxes to the limit with the time constant ``tracking_time_s``.

    Parameters
    ----------
    current_a : float or None
        Peak phase current, A (> 0); None: unlimited.
    voltage_v : float or None
        Peak coil voltage available from the converter, V (> 0); None: unlimited.
    anti_windup : {"clamping", "back_calculation"}
    tracking_time_s : float or None
        Back-calculation time constant, s (> 0); required for ``"back_calculation"``, else None.
    """

    current_a: float | None = None
    voltage_v: float | None = None
    anti_windup: AntiWindup = "clamping"
    tracking_time_s: float | None = None

    def __post_init__(self) -> None:
        if self.current_a is not None:
            object.__setattr__(self, "current_a", v.positive_scalar(self.current_a, "limits.current_a", "A"))
        if self.voltage_v is not None:
            object.__setattr__(self, "voltage_v", v.positive_scalar(self.voltage_v, "limits.voltage_v", "V"))
        if self.anti_windup not in ("clamping", "back_calculation"):
            raise ModelError(f"limits.anti_windup: expected 'clamping' or 'back_calculation', got {self.anti_windup!r}")
        if self.anti_windup == "back_calculation":
            if self.tracking_time_s is None:
                raise ModelError("limits.tracking_time_s: required (> 0 s) with anti_windup='back_calculation'")
            object.__setattr__(
                self, "tracking_time_s", v.positive_scalar(self.tracking_time_s, "limits.tracking_time_s", "s")
            )
        elif self.tracking_time_s is not None:
            raise ModelError("limits.tracking_time_s: only used with anti_windup='back_calculation'")

    def to_dict(self) -> dict:
        return {
            "current_a": self.current_a,
            "voltage_v": self.voltage_v,
            "anti_windup": self.anti_windup,
            "tracking_time_s": self.tracking_time_s,
        }


@dataclass(frozen=True)
class Cascade:
    """Current, speed and position controllers of Fig. 3 (any may be None = open, outer ones first).

    Parameters
    ----------
    current : Controller or None
        Current error (A) → voltage (V).
    speed : Controller or None
        Rotor-speed error (rad/s) → current command (A).
    position : Controller or None
        Position error (m) → feed-velocity command (m/s).
    limits : SaturationLimits
        Current/voltage limits and anti-windup for the time domain.
    """

    current: Controller | None
    speed: Controller | None = None
    position: Controller | None = None
    limits: SaturationLimits = SaturationLimits()

    def __post_init__(self) -> None:
        loops = self.controllers()
        for name, ctrl in loops.items():
            if ctrl is not None and not isinstance(ctrl, Controller):
                raise ModelError(
                    f"Cascade.{name}: expected a P, PI or PID controller or None, got {type(ctrl).__name__}"
                )
        closed = [ctrl is not None for ctrl in loops.values()]
        if closed != sorted(closed, reverse=True):
            raise ModelError(
                "Cascade: an outer loop cannot be closed around an open inner one; closed loops are "
                f"{[n for n, c in zip(LOOPS, closed) if c]}, expected a prefix of {list(LOOPS)}"
            )
        if not isinstance(self.limits, SaturationLimits):
            raise ModelError(f"Cascade.limits: expected SaturationLimits, got {type(self.limits).__name__}")

    @classmethod
    def paper_table_iv(cls, *, limits: SaturationLimits | None = None) -> Cascade:
        """Table IV: current PI (0.8 V/A, 0.004 s), speed PI (0.75 A·s/rad, 0.05 s), position P (5 1/s).

        Parameters
        ----------
        limits : SaturationLimits, optional
            Current and voltage limits; default: none.
        """
        return cls(
            current=PI(K=0.8, T_i=0.004),
            speed=PI(K=0.75, T_i=0.05),
            position=P(K=5.0),
            limits=limits or SaturationLimits(),
        )

    def controllers(self) -> dict[str, Controller | None]:
        """``{"current": ..., "speed": ..., "position": ...}``, innermost first."""
        return {"current": self.current, "speed": self.speed, "position": self.position}

    @property
    def n_closed(self) -> int:
        """Number of closed loops, 0…3."""
        return sum(ctrl is not None for ctrl in self.controllers().values())

    @property
    def reference_input(self) -> str:
        """Suffix of the drive's command input: ``"position_ref"`` for the full cascade."""
        return REFERENCE_INPUTS[self.n_closed]

    def opened_from(self, loop: str) -> Cascade:
        """The same cascade with ``loop`` and every loop outside it open (for tuning and analysis).

        Parameters
        ----------
        loop : {"current", "speed", "position"}
            Innermost loop to open.
        """
        if loop not in LOOPS:
            raise ModelError(f"loop: expected one of {list(LOOPS)}, got {loop!r}")
        keep = LOOPS.index(loop)
        kept = {name: (ctrl if i < keep else None) for i, (name, ctrl) in enumerate(self.controllers().items())}
        return Cascade(limits=self.limits, **kept)

    def with_controller(self, loop: str, controller: Controller | None) -> Cascade:
        """The same cascade with the controller of ``loop`` replaced.

        Parameters
        ----------
        loop : {"current", "speed", "position"}
            The loop whose controller is replaced.
        controller : Controller or None
            The new controller (None: the loop open).
        """
        if loop not in LOOPS:
            raise ModelError(f"loop: expected one of {list(LOOPS)}, got {loop!r}")
        loops = self.controllers()
        loops[loop] = controller
        return Cascade(limits=self.limits, **loops)

    def to_dict(self) -> dict:
        return {name: (ctrl.to_dict() if ctrl is not None else None) for name, ctrl in self.controllers().items()} | {
            "limits": self.limits.to_dict()
        }
