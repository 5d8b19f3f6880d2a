"""Identification: FRF estimation from time signals, modal fitting, model updating."""

from chatterlab.identification.updating import BLimTarget, ModeTarget, Parameter, UpdateResult, update_model

__all__ = ["BLimTarget", "ModeTarget", "Parameter", "UpdateResult", "update_model"]
