"""Finite-element matrices for flexible bodies: the Timoshenko beam, matrix import, Craig–Bampton.

An :class:`FEModel` holds a body's ``M``, ``K`` and its ``(node, local DOF)`` map; it comes from
:func:`beam` / :func:`beam_mesh` or from a file, and :func:`craig_bampton` reduces it to the interface
DOFs plus fixed-interface modes that the multibody assembly (:mod:`chatterlab.mechanics`) uses.
"""

from chatterlab.fe.beam import beam, beam_mesh, element_matrices, local_axes
from chatterlab.fe.craig_bampton import CraigBampton, craig_bampton
from chatterlab.fe.model import DOF_NAMES, FEModel
from chatterlab.fe.section import Material, Section

__all__ = [
    "DOF_NAMES",
    "CraigBampton",
    "FEModel",
    "Material",
    "Section",
    "beam",
    "beam_mesh",
    "craig_bampton",
    "element_matrices",
    "local_axes",
]
