"""Identification: FRF estimation from time signals, modal fitting, model updating."""

from chatterlab.identification.estimate import FRFEstimate, estimate_frf, identify_swept_sine
from chatterlab.identification.modal_fit import (
    ModalFit,
    PoleStatus,
    Stabilization,
    StabilizationCriteria,
    fit_modes,
)
from chatterlab.identification.tap import Hit, TapTestResult, exponential_window_tau_s, process_tap_test
from chatterlab.identification.updating import BLimTarget, ModeTarget, UpdateParameter, UpdateResult, update_model

__all__ = [
    "BLimTarget",
    "FRFEstimate",
    "Hit",
    "ModalFit",
    "ModeTarget",
    "UpdateParameter",
    "PoleStatus",
    "Stabilization",
    "StabilizationCriteria",
    "TapTestResult",
    "UpdateResult",
    "estimate_frf",
    "exponential_window_tau_s",
    "fit_modes",
    "identify_swept_sine",
    "process_tap_test",
    "update_model",
]
