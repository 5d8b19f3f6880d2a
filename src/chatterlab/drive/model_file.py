"""``[[drives]]`` tables of a model file → :class:`~chatterlab.drive.FeedDrive` objects.

Keys (SI units; every table except the first four keys is optional and defaults to Table IV; the
full description is in ``docs/drives.md``)::

    [[drives]]
    name = "U"                      # drive name, prefixes its ports
    rotor_dof = "U_screw.rotor.rz"  # DOF of the rotor angle in the structure, rad
    axis = "tool.u"                 # feed-direction channel, m
    lead_m = 0.005                  # ball-screw lead, m/rev
    feedback = "rotor"              # "rotor" (encoder, semi-closed) | "scale" (linear scale)
    scale_channel = "slide.u"       # channel of the scale (feedback = "scale"; default: axis)

    [drives.motor]                  # Table IV unless given; J in kg·m² (assumed 1e-3)
    R_s = 1.5    L_s = 0.0133    K_E = 0.4444    K_T = 0.4054    p_p = 3    J = 1.0e-3

    [drives.current]                # kind = "P" | "PI" | "PID" | "open"
    kind = "PI"    K = 0.8    T_i = 0.004
    [drives.speed]
    kind = "PI"    K = 0.75   T_i = 0.05
    [drives.position]
    kind = "P"     K = 5.0    # PID: K, T_i, T_d and optionally N

    [drives.limits]                 # for the time domain
    current_a = 20.0   voltage_v = 300.0   anti_windup = "clamping"   # or "back_calculation" + tracking_time_s

A loop table given for ``current``/``speed``/``position`` replaces the whole Table IV controller of
that loop.  Errors are :class:`~chatterlab.errors.ConfigError` naming ``where``, the drive index,
the table and the key.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any, cast, get_args

from chatterlab._config import Table
from chatterlab.drive.cascade import LOOPS, Cascade, SaturationLimits
from chatterlab.drive.controllers import PI, PID, Controller, P
from chatterlab.drive.coupling import Feedback, FeedDrive
from chatterlab.drive.motor import PMSM
from chatterlab.errors import ConfigError, ModelError

__all__ = ["drives_from_dict", "DRIVE_KEYS"]

DRIVE_KEYS = ("name", "rotor_dof", "axis", "lead_m", "feedback", "scale_channel", "motor", "limits") + LOOPS
_MOTOR_KEYS = ("R_s", "L_s", "K_E", "K_T", "p_p", "J")
_LIMIT_KEYS = ("current_a", "voltage_v", "anti_windup", "tracking_time_s")
_CONTROLLER_KEYS = {"P": ("K",), "PI": ("K", "T_i"), "PID": ("K", "T_i", "T_d", "N"), "open": ()}
_CONTROLLER_TYPES = {"P": P, "PI": PI, "PID": PID}


def _controller(table, where: str) -> Controller | None:
    raw = Table.at_location(table, where, ("kind", "K", "T_i", "T_d", "N"))
    kind = raw.string("kind", choices=tuple(_CONTROLLER_KEYS))
    allowed = _CONTROLLER_KEYS[kind]
    extra = [key for key in raw.keys() if key != "kind" and key not in allowed]
    if extra:
        raise ConfigError(f"{where}: key {extra[0]!r} does not belong to a {kind} controller (keys {list(allowed)})")
    if kind == "open":
        return None
    required = [key for key in allowed if key != "N"]
    missing = [key for key in required if key not in raw]
    if missing:
        raise ConfigError(f"{where}: missing key {missing[0]!r} of a {kind} controller")
    params = {key: raw.number(key) for key in allowed if key in raw}
    try:
        return _CONTROLLER_TYPES[kind](**params)
    except ModelError as exc:
        raise ConfigError(f"{where}: {exc}") from None


def _drive(table, where: str) -> FeedDrive:
    raw = Table.at_location(table, where, DRIVE_KEYS)
    name, rotor_dof, axis = (raw.string(key) for key in ("name", "rotor_dof", "axis"))
    if "lead_m" not in raw:
        raise ConfigError(f"{where}: missing key 'lead_m' (ball-screw lead, m per revolution)")
    lead = raw.number("lead_m")
    feedback = cast(Feedback, raw.string("feedback", choices=get_args(Feedback), default="rotor"))
    scale_channel = raw.string("scale_channel", default=None)

    motor_table = raw.table("motor", _MOTOR_KEYS, default={})
    motor_values = {key: motor_table.number(key) for key in motor_table.keys()}
    defaults = Cascade.paper_table_iv()
    loops = {}
    for loop in LOOPS:
        if loop in raw:
            loops[loop] = _controller(raw.raw(loop), f"{where}.{loop}")
        else:
            loops[loop] = defaults.controllers()[loop]
    limits_table = raw.table("limits", _LIMIT_KEYS, default={})
    limits: dict[str, Any] = {  # numbers and the anti_windup name; SaturationLimits validates them
        key: (limits_table.number(key) if key != "anti_windup" else limits_table.raw(key))
        for key in limits_table.keys()
    }
    try:
        motor = PMSM(**({**_table_iv_motor(), **motor_values}))
        cascade = Cascade(limits=SaturationLimits(**limits), **loops)
        return FeedDrive(name, motor, cascade, rotor_dof, axis, lead, feedback, scale_channel)
    except ModelError as exc:
        raise ConfigError(f"{where}: {exc}") from None


def _table_iv_motor() -> dict:
    m = PMSM.paper_table_iv()
    return {key: getattr(m, key) for key in _MOTOR_KEYS}


def drives_from_dict(tables: Sequence[Mapping], *, where: str = "[[drives]]") -> tuple[FeedDrive, ...]:
    """Feed drives from the parsed ``[[drives]]`` array of tables (module docstring for the keys).

    ``where`` starts every error message, e.g. ``"model.toml: [[drives]]"``.  Drive names must be
    unique; whether ``rotor_dof`` and ``axis`` exist is checked by :func:`~chatterlab.drive.couple`.

    Parameters
    ----------
    tables : sequence of mapping
        The parsed ``[[drives]]`` tables.
    where : str
        Start of every error message (file and table).
    """
    if isinstance(tables, Mapping) or not isinstance(tables, Sequence):
        raise ConfigError(f"{where}: expected an array of tables ([[drives]]), got {type(tables).__name__}")
    drives = tuple(_drive(table, f"{where}[{index}]") for index, table in enumerate(tables))
    names = [d.name for d in drives]
    for index, name in enumerate(names):
        if name in names[:index]:
            raise ConfigError(f"{where}[{index}].name: {name!r} is already the name of drive {names.index(name)}")
    return drives
