"""Linear dynamics: structures, state spaces, modes (eqs. 23–24) and FRFs (eq. 15)."""

from chatterlab.dynamics.band_limited import (
    BAND_LIMITED_MIN_DOF,
    BandAccuracy,
    BandLimitedModel,
    band_limited_model,
)
from chatterlab.dynamics.bordered import BorderedStructure
from chatterlab.dynamics.frf import FORM_UNITS, FRF, Form, frf
from chatterlab.dynamics.modes import Modes, modes
from chatterlab.dynamics.statespace import StateSpace
from chatterlab.dynamics.structure import Point, Structure

__all__ = [
    "BAND_LIMITED_MIN_DOF",
    "FRF",
    "FORM_UNITS",
    "BandAccuracy",
    "BandLimitedModel",
    "BorderedStructure",
    "Form",
    "Modes",
    "Point",
    "StateSpace",
    "Structure",
    "band_limited_model",
    "frf",
    "modes",
]
