"""Identification: FRF estimation from time signals, modal fitting, model updating."""

from chatterlab.identification.estimate import FRFEstimate, estimate_frf, identify_swept_sine
from chatterlab.identification.modal_fit import (
    ModalFit,
    PoleStatus,
    Stabilization,
    StabilizationCriteria,
    fit_modes,
)
from chatterlab.identification.updating import BLimTarget, ModeTarget, UpdateParameter, UpdateResult, update_model

__all__ = [
    "BLimTarget",
    "FRFEstimate",
    "ModalFit",
    "ModeTarget",
    "UpdateParameter",
    "PoleStatus",
    "Stabilization",
    "StabilizationCriteria",
    "UpdateResult",
    "estimate_frf",
    "fit_modes",
    "identify_swept_sine",
    "update_model",
]
