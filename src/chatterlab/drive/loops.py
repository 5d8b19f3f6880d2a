"""One loop of a drive's cascade cut open: its plant, open-loop response and closed loop.

For the loop ``X`` of drive ``d`` (``"current"``, ``"speed"`` or ``"position"``), the *plant* is the
coupled system (structure and every drive) with ``X`` and the loops outside it open, from the
command that ``X``'s controller produces to the quantity that ``X`` measures:

=========  ==========================  ====================  ================
loop       plant input                  plant output          controller C_X
=========  ==========================  ====================  ================
current    voltage U, V                 current i, A          V/A
speed      current command i*, A        rotor speed ω, rad/s  A·s/rad
position   feed-velocity command, m/s   position x, m         1/s
=========  ==========================  ====================  ================

The open loop is ``L(jω) = C_X(jω) G_X(jω)`` (negative feedback), the closed loop
``T = L/(1 + L)``, which :func:`closed_drive_loop` builds from :func:`~chatterlab.drive.couple` directly.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from chatterlab.drive.cascade import LOOPS
from chatterlab.drive.coupling import FeedDrive, couple
from chatterlab.dynamics import StateSpace, Structure
from chatterlab.errors import ModelError

__all__ = ["loop_plant", "closed_drive_loop", "find_drive", "siso_response"]


def find_drive(drives, name: str) -> tuple[int, FeedDrive]:
    """Index and drive called ``name``."""
    for index, drive in enumerate(drives):
        if drive.name == name:
            return index, drive
    raise ModelError(f"unknown drive {name!r}; the drives are {[d.name for d in drives]}")


def _check_loop(loop: str) -> None:
    if loop not in LOOPS:
        raise ModelError(f"loop: expected one of {list(LOOPS)}, got {loop!r}")


def _with_cascade(drives, index: int, cascade) -> tuple[FeedDrive, ...]:
    out = list(drives)
    out[index] = replace(drives[index], cascade=cascade)
    return tuple(out)


_MEASURED = {"current": "current", "speed": "rotor_speed", "position": "position"}


def loop_plant(structure: Structure, drives, drive: str, loop: str) -> StateSpace:
    """SISO plant ``G_X`` seen by the controller of ``loop`` of ``drive`` (see the module table).

    The loops inside ``loop`` must be closed; ``loop``'s own controller is not used.

    Returns a StateSpace with one input, named ``"<drive>.<loop>_command"``, and one output, the
    measured quantity ``"<drive>.current" | ".rotor_speed" | ".position"``.

    Parameters
    ----------
    structure : Structure
        Linearized mechanics the drives act on.
    drives : sequence of FeedDrive
        All feed drives of the machine.
    drive : str
        Name of the drive.
    loop : {"current", "speed", "position"}
        The loop.
    """
    _check_loop(loop)
    drives = tuple(drives)
    index, d = find_drive(drives, drive)
    inner = LOOPS[: LOOPS.index(loop)]
    if any(d.cascade.controllers()[name] is None for name in inner):
        raise ModelError(f"drive {drive!r}: the loops inside the {loop} loop ({list(inner)}) must be closed")
    opened = _with_cascade(drives, index, d.cascade.opened_from(loop))
    reference = f"{drive}.{opened[index].cascade.reference_input}"
    system = _dense_couple(structure, opened, reference, f"{drive}.{_MEASURED[loop]}")
    # The position controller commands a feed velocity; the drive turns it into ω* = (2π/p)·v*.
    scale = 2.0 * np.pi / d.lead_m if loop == "position" else 1.0
    return StateSpace(
        system.A,
        system.B * scale,
        system.C,
        system.D * scale,
        inputs=(f"{drive}.{loop}_command",),
        outputs=system.outputs,
        states=system.states,
    )


def closed_drive_loop(structure: Structure, drives, drive: str, loop: str) -> StateSpace:
    """SISO closed ``loop`` (outer loops open): its reference → its measured quantity.

    Parameters
    ----------
    structure : Structure
        Linearized mechanics the drives act on.
    drives : sequence of FeedDrive
        All feed drives of the machine.
    drive : str
        Name of the drive.
    loop : {"current", "speed", "position"}
        The loop.
    """
    _check_loop(loop)
    drives = tuple(drives)
    index, d = find_drive(drives, drive)
    if d.cascade.controllers()[loop] is None:
        raise ModelError(f"drive {drive!r}: the {loop} loop is open in its cascade; nothing to analyse")
    outer = LOOPS.index(loop) + 1
    cascade = d.cascade.opened_from(LOOPS[outer]) if outer < len(LOOPS) else d.cascade
    closed = _with_cascade(drives, index, cascade)
    reference = f"{drive}.{cascade.reference_input}"
    return _dense_couple(structure, closed, reference, f"{drive}.{_MEASURED[loop]}")


def _dense_couple(structure: Structure, drives, reference: str, measured: str) -> StateSpace:
    """The SISO coupled state space; a large sparse structure (coupled as a BorderedStructure) is refused."""
    system = couple(structure, drives, inputs=[reference], outputs=[measured])
    if not isinstance(system, StateSpace):
        raise ModelError(
            f"drive loop analysis: needs the dense coupled state space, but the structure has {structure.n_dof} "
            "sparse DOFs (coupled by the band-limited path); reduce it first (fe.craig_bampton, an assembly)"
        )
    return system


def siso_response(system: StateSpace, s) -> np.ndarray:
    """``C (sI - A)⁻¹ B + D`` of a one-input, one-output system at complex ``s``, shape of ``s``."""
    if system.B.shape[1] != 1 or system.C.shape[0] != 1:
        raise ModelError(f"expected a one-input, one-output system, got {system.C.shape[0]}×{system.B.shape[1]}")
    s = np.asarray(s, dtype=complex)
    flat = s.reshape(-1)
    eye = np.eye(system.n_states)
    x = np.linalg.solve(
        flat[:, None, None] * eye[None] - system.A[None], np.broadcast_to(system.B, (flat.size,) + system.B.shape)
    )
    return (np.einsum("on,fni->f", system.C, x) + system.D[0, 0]).reshape(s.shape)
