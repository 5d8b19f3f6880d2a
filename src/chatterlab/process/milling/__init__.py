"""Milling: the cutter, the cut and its time-periodic directional coefficients.

The stability methods (zero-order approximation, multi-frequency, semi-discretisation and spectral
monodromy operators) build on :class:`MillingCut`'s directional matrices; see docs/milling.md.
"""

from chatterlab.process.milling.cut import MillingCut
from chatterlab.process.milling.tool import MillingTool

__all__ = ["MillingCut", "MillingTool"]
