"""The cutting process: orthogonal cut, oriented FRF, limit width, speed equation, lobes (eqs. 1–8),
the minimum limit width b_lim,min, milling (cutter, cut, directional coefficients), and the exact characteristic roots of the regenerative delay equation."""

from chatterlab.process._grid import frequency_grid
from chatterlab.process._oriented import require_held_along_the_cut
from chatterlab.process.cut import OrthogonalCut
from chatterlab.process.delay import (
    CharacteristicRoots,
    characteristic_roots,
    characteristic_roots_along,
    chebyshev_generator,
    output_history_generator,
)
from chatterlab.process.diagram import Lobe, LobeDiagram, LobeEnvelope
from chatterlab.process.limit import b_lim, lobe_speed_rpm, phase_shift
from chatterlab.process.lobes import lobe_envelope, lobes, oriented_receptance, speed_grid
from chatterlab.process.milling import MillingCut, MillingTool
from chatterlab.process.minimum import b_lim_min
from chatterlab.process.stability import is_stable, regenerative_loop

__all__ = [
    "CharacteristicRoots",
    "Lobe",
    "LobeDiagram",
    "LobeEnvelope",
    "MillingCut",
    "MillingTool",
    "OrthogonalCut",
    "b_lim",
    "b_lim_min",
    "characteristic_roots",
    "characteristic_roots_along",
    "chebyshev_generator",
    "regenerative_loop",
    "require_held_along_the_cut",
    "frequency_grid",
    "is_stable",
    "lobe_envelope",
    "lobe_speed_rpm",
    "lobes",
    "oriented_receptance",
    "output_history_generator",
    "phase_shift",
    "speed_grid",
]
