"""Milling: the cutter, the cut and its time-periodic directional coefficients, and its stability lobes.

The frequency-domain methods — the zero-order approximation (:func:`zoa_lobes`) and the
multi-frequency method (:func:`multi_frequency_lobes`) — work on a measured 2×2 tool-tip FRF or a
system and return the :class:`~chatterlab.process.LobeDiagram` of the turning lobes, ``b_lim``
standing for the axial depth a_lim; see docs/milling.md.
"""

from chatterlab.process.milling.cut import MillingCut
from chatterlab.process.milling.multi_frequency import multi_frequency_lobes
from chatterlab.process.milling.tool import MillingTool
from chatterlab.process.milling.zoa import zoa_eigenvalues, zoa_lobes

__all__ = ["MillingCut", "MillingTool", "multi_frequency_lobes", "zoa_eigenvalues", "zoa_lobes"]
