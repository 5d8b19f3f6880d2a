"""Identification: FRF estimation from time signals, modal fitting, model updating."""

from chatterlab.identification.estimate import FRFEstimate, estimate_frf, identify_swept_sine
from chatterlab.identification.updating import BLimTarget, ModeTarget, Parameter, UpdateResult, update_model

__all__ = [
    "BLimTarget",
    "FRFEstimate",
    "ModeTarget",
    "Parameter",
    "UpdateResult",
    "estimate_frf",
    "identify_swept_sine",
    "update_model",
]
