"""The cutting process: orthogonal cut, oriented FRF, limit width, speed equation, lobes (eqs. 1–8)."""

from chatterlab.process._grid import frequency_grid
from chatterlab.process.cut import OrthogonalCut
from chatterlab.process.diagram import Lobe, LobeDiagram
from chatterlab.process.limit import b_lim, lobe_speed_rpm, phase_shift
from chatterlab.process.lobes import lobes, oriented_receptance, speed_grid

__all__ = [
    "Lobe",
    "LobeDiagram",
    "OrthogonalCut",
    "b_lim",
    "frequency_grid",
    "lobe_speed_rpm",
    "lobes",
    "oriented_receptance",
    "phase_shift",
    "speed_grid",
]
