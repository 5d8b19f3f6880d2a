"""Milling: the cutter, the cut and its time-periodic directional coefficients, and its stability.

* Frequency domain, on a measured 2×2 tool-tip FRF or a system: the zero-order approximation
  (:func:`zoa_lobes`) and the multi-frequency method (:func:`multi_frequency_lobes`), returning the
  :class:`~chatterlab.process.LobeDiagram` of the turning lobes (``b_lim`` is the axial depth a_lim).
* Exact, on a model: :func:`milling_stability` gives the limit depth per speed from the Floquet
  multipliers of the period map (semi-discretisation or spectral elements), with Hopf / flip
  classification.

See docs/milling.md.
"""

from chatterlab.process.milling.cut import MillingCut
from chatterlab.process.milling.exact import (
    SemiDiscretisation,
    SpectralElements,
    floquet_multipliers,
    milling_stability,
    milling_stability_map,
)
from chatterlab.process.milling.multi_frequency import multi_frequency_lobes
from chatterlab.process.milling.results import FloquetMultipliers, MillingStability, StabilityMap
from chatterlab.process.milling.tool import MillingTool
from chatterlab.process.milling.zoa import zoa_eigenvalues, zoa_lobes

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
    "multi_frequency_lobes",
    "zoa_eigenvalues",
    "zoa_lobes",
]
