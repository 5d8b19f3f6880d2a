"""Feed drives coupled to a structure: the paper's causal interconnection (Chapter III, Figs. 2–3).

Each :class:`FeedDrive` closes its cascade around the structure::

    controller ─► U ─► L_s di/dt = U - R_s i - K_E ω ─► i ─► τ = K_Tcelk i on the rotor DOF
        ▲                                                             │
        └── ω = d(rotor DOF)/dt, x = position measurement ◄── M q'' + D q' + K q = Pᵀ F + e_r τ

State vector of :func:`couple` (all names in ``StateSpace.states``)::

    x = [q (n_dof), q' (n_dof),                       # "<dof>", "d(<dof>)/dt"
         for each drive: i,                           # "<drive>.current"
                         position-controller states,  # "<drive>.position.<state>"
                         speed-controller states,     # "<drive>.speed.integral", ...
                         current-controller states]   # "<drive>.current.integral", ...

Sign conventions: a positive current gives a positive torque on the rotor DOF; a positive rotor
angle must move the slide along the positive feed axis (the structure's screw defines the lead this
way), so that the semi-closed-loop position ``x = (lead/2π)·θ`` and a linear scale agree.  A force
input ``"tool.u"`` is a force on the tool along ``+u``; the output ``"tool.u"`` its displacement.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal, overload

import numpy as np

from chatterlab import _validation as v
from chatterlab._threads import small_blas
from chatterlab.drive.cascade import Cascade, SaturationLimits
from chatterlab.drive.controllers import Controller
from chatterlab.drive.motor import PMSM
from chatterlab.dynamics import BorderedStructure, StateSpace, Structure
from chatterlab.dynamics.band_limited import prefers_band
from chatterlab.errors import ModelError

__all__ = ["FeedDrive", "couple", "DRIVE_OUTPUTS"]

Feedback = Literal["rotor", "scale"]
CoupledForm = Literal["auto", "dense", "sparse"]

DRIVE_OUTPUTS: tuple[str, ...] = ("rotor_speed", "current", "voltage", "position")
"""Output suffixes of every drive (``"<drive>.<suffix>"``): rad/s, A, V, m."""


@dataclass(frozen=True)
class FeedDrive:
    """A feed axis: motor, cascade, where it acts on the structure and where it measures position.

    Parameters
    ----------
    name : str
        Drive name, e.g. ``"U"``; prefixes its ports and states (no ``'.'``).
    motor : PMSM
    cascade : Cascade
    rotor_dof : str
        DOF label of the motor rotor angle (rad) in the structure; it carries the rotor inertia.
    axis : str
        Channel of the feed direction (``"tool.u"`` or a slide DOF label), m: where the static
        servo stiffness is reported and, by default, where a linear scale reads.
    lead_m : float
        Ball-screw lead p, m per rotor revolution (> 0).
    feedback : {"rotor", "scale"}
        ``"rotor"``: semi-closed loop, position ``(lead/2π)·θ`` from the motor encoder;
        ``"scale"``: closed loop on the linear scale at ``scale_channel``.
    scale_channel : str or None
        Channel read by the linear scale (default ``axis``); only with ``feedback="scale"``.
    """

    name: str
    motor: PMSM
    cascade: Cascade
    rotor_dof: str
    axis: str
    lead_m: float
    feedback: Feedback = "rotor"
    scale_channel: str | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name or "." in self.name:
            raise ModelError(f"FeedDrive.name: expected a non-empty name without '.', got {self.name!r}")
        where = f"drive {self.name!r}"
        if not isinstance(self.motor, PMSM):
            raise ModelError(f"{where}: motor must be a PMSM, got {type(self.motor).__name__}")
        if not isinstance(self.cascade, Cascade):
            raise ModelError(f"{where}: cascade must be a Cascade, got {type(self.cascade).__name__}")
        object.__setattr__(self, "lead_m", v.positive_scalar(self.lead_m, f"{where} lead_m", "m"))
        if self.feedback not in ("rotor", "scale"):
            raise ModelError(f"{where} feedback: expected 'rotor' or 'scale', got {self.feedback!r}")
        if self.scale_channel is not None and self.feedback != "scale":
            raise ModelError(f"{where} scale_channel: only used with feedback='scale'")

    @property
    def position_channel(self) -> str | None:
        """Channel of the linear scale, or None for the rotor encoder."""
        return (self.scale_channel or self.axis) if self.feedback == "scale" else None

    @property
    def servo_torsional_stiffness(self) -> float:
        """``K_Tcelk · C_ω(0) · C_θ(0)`` in N·m/rad: rotor torque per rotor-angle error at DC.

        With proportional speed and position controllers (and a current loop reaching i = i* at DC)
        this is the drive's static stiffness on the rotor; ``inf`` when the speed or position
        controller integrates, ``0`` when the position loop is open.
        """
        ctrl = self.cascade.controllers()
        if ctrl["position"] is None:
            return 0.0
        assert ctrl["speed"] is not None  # Cascade: a closed position loop has a closed speed loop
        return (
            self.motor.K_T_total
            * _current_dc_ratio(ctrl["current"], self.motor)
            * ctrl["speed"].dc_gain
            * ctrl["position"].dc_gain
        )

    def saturation_limits(self) -> SaturationLimits:
        """The current/voltage limits and anti-windup of the cascade (for the time domain)."""
        return self.cascade.limits

    def to_dict(self) -> dict:
        return {
            "name": self.name,
            "rotor_dof": self.rotor_dof,
            "axis": self.axis,
            "lead_m": self.lead_m,
            "feedback": self.feedback,
            "scale_channel": self.scale_channel,
            "motor": {k: getattr(self.motor, k) for k in ("R_s", "L_s", "K_E", "K_T", "p_p", "J")},
            "cascade": self.cascade.to_dict(),
        }


def _current_dc_ratio(current: Controller | None, motor: PMSM) -> float:
    """``i/i*`` at DC with the rotor at rest: ``C_I(0)/(R_s + C_I(0))``, 1 with integral action."""
    if current is None:
        return 0.0
    gain = current.dc_gain
    return 1.0 if np.isinf(gain) else gain / (motor.R_s + gain)


class _Rows:
    """Signals as rows over the concatenated ``[state, input]`` vector of the coupled system."""

    def __init__(self, n_states: int, n_inputs: int) -> None:
        self.n_states = n_states
        self.n_inputs = n_inputs

    def zero(self) -> np.ndarray:
        return np.zeros(self.n_states + self.n_inputs)

    def state(self, index: int) -> np.ndarray:
        row = self.zero()
        row[index] = 1.0
        return row

    def input(self, index: int) -> np.ndarray:
        row = self.zero()
        row[self.n_states + index] = 1.0
        return row

    def on_states(self, coefficients: np.ndarray, start: int) -> np.ndarray:
        row = self.zero()
        row[start : start + coefficients.size] = coefficients
        return row


def _check_drives(structure: Structure, drives: tuple[FeedDrive, ...]) -> None:
    seen_names: set[str] = set()
    seen_rotors: dict[str, str] = {}
    for drive in drives:
        if not isinstance(drive, FeedDrive):
            raise ModelError(f"drives: expected FeedDrive objects, got {type(drive).__name__}")
        if drive.name in seen_names:
            raise ModelError(f"drives: the name {drive.name!r} is used twice")
        seen_names.add(drive.name)
        if drive.rotor_dof not in structure.dofs:
            raise ModelError(
                f"drive {drive.name!r} rotor_dof: {drive.rotor_dof!r} is not a DOF of the structure "
                f"(DOFs: {list(structure.dofs)[:12]}{' ...' if structure.n_dof > 12 else ''})"
            )
        if drive.rotor_dof in seen_rotors:
            raise ModelError(
                f"drive {drive.name!r} rotor_dof: {drive.rotor_dof!r} is already driven by {seen_rotors[drive.rotor_dof]!r}"
            )
        seen_rotors[drive.rotor_dof] = drive.name
        for label, channel in (("axis", drive.axis), ("scale_channel", drive.position_channel)):
            if channel is not None:
                try:
                    structure.selection([channel])
                except ModelError as exc:
                    raise ModelError(f"drive {drive.name!r} {label}: {exc}") from None


def position_row(structure: Structure, drive: FeedDrive) -> np.ndarray:
    """Measured position per generalized coordinate, shape (n_dof,), m: encoder or linear scale."""
    channel = drive.position_channel
    if channel is not None:  # feedback == "scale"
        return structure.selection([channel])[0]
    row = np.zeros(structure.n_dof)
    row[structure.dofs.index(drive.rotor_dof)] = drive.lead_m / (2.0 * np.pi)
    return row


@overload
def couple(
    structure: Structure,
    drives: Sequence[FeedDrive],
    *,
    inputs: Sequence[str] | None = ...,
    outputs: Sequence[str] | None = ...,
    form: Literal["dense"],
) -> StateSpace: ...


@overload
def couple(
    structure: Structure,
    drives: Sequence[FeedDrive],
    *,
    inputs: Sequence[str] | None = ...,
    outputs: Sequence[str] | None = ...,
    form: Literal["sparse"],
) -> BorderedStructure: ...


@overload
def couple(
    structure: Structure,
    drives: Sequence[FeedDrive],
    *,
    inputs: Sequence[str] | None = ...,
    outputs: Sequence[str] | None = ...,
    form: CoupledForm = ...,
) -> StateSpace | BorderedStructure: ...


def couple(
    structure: Structure,
    drives: Sequence[FeedDrive],
    *,
    inputs: Sequence[str] | None = None,
    outputs: Sequence[str] | None = None,
    form: CoupledForm = "auto",
) -> StateSpace | BorderedStructure:
    """The structure with its feed drives as one system (the paper's total dynamic compliance).

    Parameters
    ----------
    structure : Structure
        Linearized mechanics, dense or sparse; each drive's ``rotor_dof`` is one of its DOFs.
    drives : sequence of FeedDrive
        May be empty: the result is then the structure's own state space.
    inputs, outputs : sequence of str, optional
        Subsets of the ports (default: all).  Inputs: every point channel force of the structure
        (N; every DOF if it has no points) and each drive's command ``"<drive>.position_ref"`` (m;
        see :data:`~chatterlab.drive.cascade.REFERENCE_INPUTS` for drives with open outer loops).
        Outputs: every point channel displacement (m) and ``"<drive>.rotor_speed"`` (rad/s),
        ``".current"`` (A), ``".voltage"`` (V), ``".position"`` (m).
    form : {"auto", "dense", "sparse"}
        ``"dense"``: a :class:`~chatterlab.dynamics.StateSpace` (``(2n + n_z)²`` entries);
        ``"sparse"``: a :class:`~chatterlab.dynamics.BorderedStructure` — the sparse structure with
        the drive states as a small border, which :func:`~chatterlab.dynamics.frf`,
        :func:`~chatterlab.dynamics.modes` and the lobes take by the band-limited path;
        ``"auto"``: ``"sparse"`` for a sparse structure of more than
        :data:`~chatterlab.dynamics.BAND_LIMITED_MIN_DOF` DOFs, else ``"dense"``.

    Returns
    -------
    StateSpace or BorderedStructure
        States as in the module docstring; ``frf(result, f, outputs=["tool.u"], inputs=["tool.u"])``
        is the total dynamic compliance at the tool, ``modes(result)`` the closed-loop modes.
    """
    if form not in ("auto", "dense", "sparse"):
        raise ModelError(f"couple form: expected 'auto', 'dense' or 'sparse', got {form!r}")
    drives = tuple(drives)
    if not isinstance(structure, Structure):
        raise ModelError(f"couple structure: expected a Structure, got {type(structure).__name__}")
    _check_drives(structure, drives)
    if form == "auto":
        form = "sparse" if structure.is_sparse and prefers_band(structure) else "dense"
    bordered = _bordered(structure if form == "sparse" else structure.dense(), drives)
    if inputs is not None or outputs is not None:
        bordered = bordered.select(inputs=inputs, outputs=outputs)
    if form == "sparse":
        return bordered
    with small_blas(structure.n_dof):
        return bordered.to_state_space()


def _bordered(structure: Structure, drives: tuple[FeedDrive, ...]) -> BorderedStructure:
    """The drives as the border of ``structure`` (rows over ``[q, q', z, u]``, module docstring)."""
    import scipy.sparse as sp

    n = structure.n_dof
    channels = structure.default_channels()
    drive_inputs = tuple(f"{d.name}.{d.cascade.reference_input}" for d in drives)
    all_inputs = channels + drive_inputs
    all_outputs = channels + tuple(f"{d.name}.{s}" for d in drives for s in DRIVE_OUTPUTS)

    border_states: list[str] = []
    for d in drives:
        border_states.append(f"{d.name}.current")
        for loop in ("position", "speed", "current"):
            ctrl = d.cascade.controllers()[loop]
            if ctrl is not None:
                border_states += [f"{d.name}.{loop}.{s}" for s in ctrl.state_names]
    n_z = len(border_states)
    rows = _Rows(2 * n + n_z, len(all_inputs))
    derivative = [rows.zero() for _ in border_states]
    torque_rows: list[int] = []
    torque_cols: list[int] = []
    torques: list[float] = []

    out_rows = [rows.on_states(row, 0) for row in structure.selection(channels)]
    start = 2 * n
    for index, d in enumerate(drives):
        rotor = structure.dofs.index(d.rotor_dof)
        speed = rows.state(n + rotor)
        position = rows.on_states(position_row(structure, d), 0)
        current_state = start
        start += 1
        reference = rows.input(len(channels) + index)
        signal = reference  # command entering the outermost closed loop
        loops = d.cascade.controllers()
        # Outer to inner: each closed loop turns its error into the next loop's command.
        for loop, measured, scale in (
            ("position", position, 2.0 * np.pi / d.lead_m),
            ("speed", speed, 1.0),
            ("current", rows.state(current_state), 1.0),
        ):
            controller = loops[loop]
            if controller is None:
                continue
            A_c, B_c, C_c, D_c = controller.state_space()
            error = signal - measured
            for r in range(A_c.shape[0]):
                derivative[start + r - 2 * n] = rows.on_states(A_c[r], start) + B_c[r, 0] * error
            signal = scale * (rows.on_states(C_c[0], start) + D_c[0, 0] * error)
            start += A_c.shape[0]
        voltage = signal
        m = d.motor
        derivative[current_state - 2 * n] = (voltage - m.R_s * rows.state(current_state) - m.K_E * speed) / m.L_s
        torque_rows.append(rotor)
        torque_cols.append(current_state - 2 * n)
        torques.append(m.K_T_total)
        out_rows += [speed, rows.state(current_state), voltage, position]

    z_rows = np.array(derivative).reshape(n_z, rows.n_states + rows.n_inputs)
    out = np.array(out_rows)
    nx = rows.n_states
    force_per_input = np.zeros((n, len(all_inputs)))
    force_per_input[:, : len(channels)] = structure.selection(channels).T
    return BorderedStructure(
        structure,
        sp.csr_array((torques, (torque_rows, torque_cols)), shape=(n, n_z)),
        sp.csr_array(force_per_input),
        sp.csr_array(z_rows[:, :n]),
        sp.csr_array(z_rows[:, n : 2 * n]),
        z_rows[:, 2 * n : nx],
        z_rows[:, nx:],
        sp.csr_array(out[:, :n]),
        sp.csr_array(out[:, n : 2 * n]),
        out[:, 2 * n : nx],
        out[:, nx:],
        all_inputs,
        all_outputs,
        tuple(border_states),
    )
