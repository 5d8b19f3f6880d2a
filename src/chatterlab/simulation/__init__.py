"""Time domain: exact discretisation, nonlinear elements (friction, regenerative cut, drive limits),
chirps, growth rates, regenerative chatter from a small disturbance;
milling with rotating teeth (``simulate_milling``)."""

from chatterlab.simulation.chatter import ChatterRun, simulate_chatter
from chatterlab.simulation.discretize import Discretization, ModalDiscretization, discretize, modal_discretize
from chatterlab.simulation.forces import GuidewayFriction, RegenerativeCut
from chatterlab.simulation.growth import GrowthFit, dominant_frequency, fit_growth
from chatterlab.simulation.milling import MillingRun, simulate_milling
from chatterlab.simulation.response import TimeResponse
from chatterlab.simulation.saturation import DriveSaturation
from chatterlab.simulation.signals import Chirp, chirp
from chatterlab.simulation.simulate import simulate

__all__ = [
    "ChatterRun",
    "Chirp",
    "Discretization",
    "DriveSaturation",
    "GrowthFit",
    "GuidewayFriction",
    "MillingRun",
    "ModalDiscretization",
    "RegenerativeCut",
    "TimeResponse",
    "chirp",
    "discretize",
    "dominant_frequency",
    "fit_growth",
    "modal_discretize",
    "simulate",
    "simulate_chatter",
    "simulate_milling",
]
