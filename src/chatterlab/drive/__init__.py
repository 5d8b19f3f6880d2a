"""Feed drives (paper Chapter III): the PMSM, P/PI/PID controllers, the cascade of Fig. 3, their
coupling to a structure, loop analysis and Ziegler–Nichols tuning."""

from chatterlab.drive.analysis import (
    LoopAnalysis,
    StaticStiffness,
    StepResponse,
    analyze_loop,
    static_stiffness,
    step_response,
    to_control,
)
from chatterlab.drive.cascade import LOOPS, REFERENCE_INPUTS, Cascade, SaturationLimits
from chatterlab.drive.controllers import PI, PID, Controller, P
from chatterlab.drive.coupling import DRIVE_OUTPUTS, FeedDrive, couple
from chatterlab.drive.loops import closed_drive_loop, loop_plant
from chatterlab.drive.model_file import drives_from_dict
from chatterlab.drive.motor import PMSM, ROTOR_INERTIA_ASSUMED
from chatterlab.drive.tuning import (
    TABLE_IV_CONSTANTS,
    UltimateGain,
    ZieglerNicholsTuning,
    compare_with_table_iv,
    tune_cascade,
    ultimate_gain,
    ziegler_nichols,
)

__all__ = [
    "Cascade",
    "Controller",
    "DRIVE_OUTPUTS",
    "FeedDrive",
    "LOOPS",
    "LoopAnalysis",
    "P",
    "PI",
    "PID",
    "PMSM",
    "REFERENCE_INPUTS",
    "ROTOR_INERTIA_ASSUMED",
    "SaturationLimits",
    "StaticStiffness",
    "StepResponse",
    "TABLE_IV_CONSTANTS",
    "UltimateGain",
    "ZieglerNicholsTuning",
    "analyze_loop",
    "closed_drive_loop",
    "compare_with_table_iv",
    "couple",
    "drives_from_dict",
    "loop_plant",
    "static_stiffness",
    "step_response",
    "to_control",
    "tune_cascade",
    "ultimate_gain",
    "ziegler_nichols",
]
