"""Milling: the cutter, the cut and its time-periodic directional coefficients; exact stability.

The stability methods (zero-order approximation, multi-frequency, semi-discretisation and spectral
monodromy operators) build on :class:`MillingCut`'s directional matrices; see docs/milling.md.
:func:`milling_stability` gives the exact limit depth per speed (Floquet multipliers of the period
map by semi-discretisation or spectral elements), with Hopf / flip classification.
"""

from chatterlab.process.milling.cut import MillingCut
from chatterlab.process.milling.exact import (
    SemiDiscretisation,
    SpectralElements,
    floquet_multipliers,
    milling_stability,
    milling_stability_map,
)
from chatterlab.process.milling.results import FloquetMultipliers, MillingStability, StabilityMap
from chatterlab.process.milling.tool import MillingTool

__all__ = [
    "FloquetMultipliers",
    "MillingCut",
    "MillingStability",
    "MillingTool",
    "SemiDiscretisation",
    "SpectralElements",
    "StabilityMap",
    "floquet_multipliers",
    "milling_stability",
    "milling_stability_map",
]
