"""Finite-element matrices for flexible bodies: the Timoshenko beam, matrix import, Craig–Bampton.

An :class:`FEModel` holds a body's ``M``, ``K`` and its ``(node, local DOF)`` map; it comes from
:func:`beam` / :func:`beam_mesh`, from matrix files (:func:`read_matrices`, :func:`read_npz`), and
:func:`craig_bampton` reduces it to the interface DOFs plus fixed-interface modes that the multibody
assembly (:mod:`chatterlab.mechanics`) uses.
"""

from chatterlab.fe.abaqus import read_abaqus_matrix
from chatterlab.fe.beam import beam, beam_mesh, element_matrices, local_axes
from chatterlab.fe.craig_bampton import CraigBampton, craig_bampton
from chatterlab.fe.harwell_boeing import read_harwell_boeing
from chatterlab.fe.matrix_files import (
    MatrixFormat,
    detect_format,
    read_dof_map,
    read_matrices,
    read_matrix,
    read_node_table,
    read_npz,
    write_npz,
)
from chatterlab.fe.matrix_market import read_matrix_market
from chatterlab.fe.model import DOF_NAMES, FEModel, merge
from chatterlab.fe.section import Material, Section

__all__ = [
    "DOF_NAMES",
    "CraigBampton",
    "FEModel",
    "Material",
    "MatrixFormat",
    "Section",
    "beam",
    "beam_mesh",
    "craig_bampton",
    "detect_format",
    "element_matrices",
    "local_axes",
    "merge",
    "read_abaqus_matrix",
    "read_dof_map",
    "read_harwell_boeing",
    "read_matrices",
    "read_matrix",
    "read_matrix_market",
    "read_node_table",
    "read_npz",
    "write_npz",
]
