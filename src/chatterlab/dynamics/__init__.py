"""Linear dynamics: structures, state spaces, modes (eqs. 23–24) and FRFs (eq. 15)."""

from chatterlab.dynamics.frf import FORM_UNITS, FRF, Form, frf
from chatterlab.dynamics.modes import Modes, modes
from chatterlab.dynamics.statespace import StateSpace
from chatterlab.dynamics.structure import Point, Structure

__all__ = ["FRF", "FORM_UNITS", "Form", "Modes", "Point", "StateSpace", "Structure", "frf", "modes"]
