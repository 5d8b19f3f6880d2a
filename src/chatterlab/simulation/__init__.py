"""Time domain: exact discretisation, nonlinear forces (friction, regenerative cut), chirps, growth rates."""

from chatterlab.simulation.discretize import Discretization, ModalDiscretization, discretize, modal_discretize
from chatterlab.simulation.forces import GuidewayFriction, RegenerativeCut
from chatterlab.simulation.growth import GrowthFit, dominant_frequency, fit_growth
from chatterlab.simulation.response import TimeResponse
from chatterlab.simulation.signals import Chirp, chirp
from chatterlab.simulation.simulate import simulate

__all__ = [
    "Chirp",
    "Discretization",
    "GrowthFit",
    "GuidewayFriction",
    "ModalDiscretization",
    "RegenerativeCut",
    "TimeResponse",
    "chirp",
    "discretize",
    "dominant_frequency",
    "fit_growth",
    "modal_discretize",
    "simulate",
]
