"""Current and voltage limits of a feed drive in the time domain (the drive's ``SaturationLimits``).

The coupled state space of :func:`chatterlab.drive.couple` is linear: the current command ``i*``
(output of the speed controller) and the coil voltage ``U`` (output of the current controller)
are unlimited there.  In a simulation each limited drive adds, per step and from the state at
``t_k`` (held over the step, like friction), corrections to the derivatives of a few states:

1. ``i*`` is recovered from the current controller's integrator, whose derivative is its error:
   ``i* = i + d(<drive>.current.integral)/dt``; it is clipped to ``±current_a``, and the change
   ``Δi*`` enters the current controller as an error change — its states get ``B_c·Δi*`` and the
   voltage ``D_c·Δi*``;
2. ``U`` (the ``"<drive>.voltage"`` output plus ``D_c·Δi*``) is clipped to ``±voltage_v``; the
   change ``ΔU`` drives the coil, ``di/dt += ΔU/L_s``;
3. anti-windup of the integrator behind a saturated signal (the speed integrator for ``i*``, the
   current integrator for ``U``): ``"clamping"`` sets its derivative to zero while the error
   pushes further into saturation; ``"back_calculation"`` adds ``(u_sat − u)/(T_t·K/T_i)``.

The explicit correction is stable while one step changes the current loop little:
``dt ≤ L_s/K_I`` (``K_I`` the current controller's gain), checked by the simulator.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from chatterlab.drive import PI, PID, FeedDrive
from chatterlab.dynamics import StateSpace
from chatterlab.errors import ModelError

__all__ = ["DriveSaturation"]


@dataclass(frozen=True, eq=False)
class DriveSaturation:
    """The current/voltage limits of one coupled feed drive, as a force element of :func:`simulate`.

    Parameters
    ----------
    drive : chatterlab.drive.FeedDrive
        The drive (its name prefixes the coupled system's states and outputs); its limits are
        ``drive.saturation_limits()``.
    """

    drive: FeedDrive

    def __post_init__(self) -> None:
        if not isinstance(self.drive, FeedDrive):
            raise ModelError(f"drive: expected a FeedDrive, got {type(self.drive).__name__}")

    @property
    def name(self) -> str:
        return self.drive.name

    @property
    def limits(self):
        return self.drive.saturation_limits()

    def max_step_s(self) -> float:
        """Largest step for the explicit voltage correction, ``L_s/K_I``, s (inf without a current controller)."""
        current = self.drive.cascade.controllers()["current"]
        return self.drive.motor.L_s / current.K if current is not None else np.inf

    def bind(self, ss: StateSpace) -> BoundSaturation:
        """Rows and columns of this drive in the coupled state space ``ss``.

        Parameters
        ----------
        ss : StateSpace
            The coupled state space the drive is part of.
        """
        return BoundSaturation(self, ss)


class BoundSaturation:
    """:class:`DriveSaturation` resolved against one state space: what the step loop evaluates."""

    def __init__(self, element: DriveSaturation, ss: StateSpace) -> None:
        name, lim = element.name, element.limits
        ctrl = element.drive.cascade.controllers()
        states = ss.states

        def state(label: str) -> int:
            try:
                return states.index(label)
            except ValueError:
                raise ModelError(
                    f"drive {name!r}: the system has no state {label!r}; simulate the coupled system "
                    "(chatterlab.drive.couple) of this drive"
                ) from None

        current, speed = ctrl["current"], ctrl["speed"]
        if not isinstance(current, (PI, PID)):  # the controllers with an integral state
            raise ModelError(f"drive {name!r}: the limits need a current controller with integral action (PI/PID)")
        self.current_limit = lim.current_a
        self.voltage_limit = lim.voltage_v
        self.anti_windup = lim.anti_windup
        self.tracking_time = lim.tracking_time_s
        self.i_state = state(f"{name}.current")
        self.current_states = [state(f"{name}.current.{s}") for s in current.state_names]
        _, B_c, _, D_c = current.state_space()
        self.current_B = B_c[:, 0]
        self.current_D = float(D_c[0, 0])
        self.current_gain = current.K / current.T_i  # integral gain K/T_i
        self.current_integral = self.current_states[current.state_names.index("integral")]
        self.speed_integral: int | None = None
        self.speed_gain: float | None = None  # set with speed_integral
        if isinstance(speed, (PI, PID)):
            self.speed_integral = state(f"{name}.speed.integral")
            self.speed_gain = speed.K / speed.T_i
        self.L_s = element.drive.motor.L_s
        v_idx = ss.output_index([f"{name}.voltage"])[0]
        self.voltage_row = np.asarray(ss.C[v_idx])
        self.voltage_feed = np.asarray(ss.D[v_idx])
        self.A_rows = np.asarray(ss.A)
        self.B_rows = np.asarray(ss.B)
        # states whose derivatives the corrections change, in a fixed order
        targets = (
            [self.i_state] + self.current_states + ([self.speed_integral] if self.speed_integral is not None else [])
        )
        self.targets = list(dict.fromkeys(targets))
        self.name = name

    def corrections(self, x: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, float, float, bool]:
        """Derivative corrections on :attr:`targets`, the limited ``i*`` (A), ``U`` (V), saturated?"""
        delta = dict.fromkeys(self.targets, 0.0)

        def rate(j: int) -> float:
            """d(state j)/dt of the linear system."""
            return float(self.A_rows[j] @ x + self.B_rows[j] @ u)

        e_current = rate(self.current_integral)
        i_cmd = float(x[self.i_state]) + e_current
        saturated = False
        d_cmd = 0.0
        if self.current_limit is not None and abs(i_cmd) > self.current_limit:
            d_cmd = np.clip(i_cmd, -self.current_limit, self.current_limit) - i_cmd
            saturated = True
            for j, b in zip(self.current_states, self.current_B):
                delta[j] += b * d_cmd
            if self.speed_integral is not None:
                assert self.speed_gain is not None
                delta[self.speed_integral] += self._windup(rate(self.speed_integral), i_cmd, d_cmd, self.speed_gain)
        voltage = float(self.voltage_row @ x + self.voltage_feed @ u) + self.current_D * d_cmd
        if self.voltage_limit is not None and abs(voltage) > self.voltage_limit:
            d_volt = np.clip(voltage, -self.voltage_limit, self.voltage_limit) - voltage
            saturated = True
            delta[self.i_state] += d_volt / self.L_s
            delta[self.current_integral] += self._windup(e_current + d_cmd, voltage, d_volt, self.current_gain)
            voltage += d_volt
        return np.array([delta[j] for j in self.targets]), i_cmd + d_cmd, voltage, saturated

    def _windup(self, integrator_rate: float, unlimited: float, excess: float, gain: float) -> float:
        """Correction of an integrator's derivative behind a saturated signal."""
        if self.anti_windup == "clamping":
            return -integrator_rate if integrator_rate * unlimited > 0 else 0.0
        return excess / (self.tracking_time * gain)
