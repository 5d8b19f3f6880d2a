"""Feed drives: the PMSM, P/PI/PID controllers, the cascade of Fig. 3 and their coupling to a structure."""

from chatterlab.drive.cascade import LOOPS, REFERENCE_INPUTS, Cascade, SaturationLimits
from chatterlab.drive.controllers import PI, PID, Controller, P
from chatterlab.drive.coupling import DRIVE_OUTPUTS, FeedDrive, couple
from chatterlab.drive.motor import PMSM, ROTOR_INERTIA_ASSUMED

__all__ = [
    "Cascade",
    "Controller",
    "DRIVE_OUTPUTS",
    "FeedDrive",
    "LOOPS",
    "P",
    "PI",
    "PID",
    "PMSM",
    "REFERENCE_INPUTS",
    "ROTOR_INERTIA_ASSUMED",
    "SaturationLimits",
    "couple",
]
