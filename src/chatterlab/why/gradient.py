"""The matrices of a machine's linear element parameters: ``d(M, D, K)/dp`` in its structure's DOFs.

The element parameters with a linear matrix term (:mod:`chatterlab.why._parameters`: connector
stiffnesses and dampers, bushing entries, body masses and inertias, flexible-body matrices as scale
factors, a modal DOF's m, c, k) change the reduced matrices by exactly ``Δp · Nᵀ (dM, dD, dK) N``, so
a model with changed values needs no rebuild and its derivatives are exact.  Used by
:func:`chatterlab.identification.update_model` for its exact Jacobian.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from chatterlab.machine import Machine
from chatterlab.why._parameters import ModelContext

__all__ = ["ParameterMatrices", "parameter_matrices"]


@dataclass(frozen=True, eq=False)
class ParameterMatrices:
    """One linear element parameter and its matrices per unit value, in the structure's DOFs.

    Parameters
    ----------
    name : str
        Parameter name, as :func:`chatterlab.why.sensitivities` lists it (``"kx.k"``, ``"mode1.c"``).
    unit : str
        Unit of the value (``"-"`` for a scale factor).
    value : float
        The value in the machine, in ``unit`` (SI).
    dM, dD, dK : ndarray, shape (n_dof, n_dof)
        ``∂M/∂p`` (kg per unit), ``∂D/∂p`` (N·s/m per unit), ``∂K/∂p`` (N/m per unit); rotational
        DOFs in the matching rotational units.
    """

    name: str
    unit: str
    value: float
    dM: np.ndarray
    dD: np.ndarray
    dK: np.ndarray


def parameter_matrices(machine: Machine) -> dict[str, ParameterMatrices]:
    """Every linear element parameter of ``machine`` (its structure without drives), by name.

    Parameters
    ----------
    machine : Machine
        The machine (a model file's, or a structure or assembly put into one).

    Examples
    --------
    A 1-DOF modal tool: its stiffness enters K with ∂K/∂k = 1.

    >>> from chatterlab.dynamics import Structure
    >>> found = parameter_matrices(Machine(Structure.from_modal([500.0], [0.03], k=[2e7])))
    >>> print(sorted(found), float(found["mode1.k"].dK[0, 0]))
    ['mode1.c', 'mode1.k', 'mode1.m'] 1.0
    """
    context = ModelContext(machine, machine.cut, with_drive=False)
    n = context.structure.n_dof
    out = {}
    for p in context.element_parameters():
        if p.term is None:
            continue
        WN = p.term.W @ context.N
        dM, dD, dK = (np.zeros((n, n)) if b is None else WN.T @ b @ WN for b in (p.term.dM, p.term.dD, p.term.dK))
        for matrix in (dM, dD, dK):
            matrix.setflags(write=False)
        out[p.name] = ParameterMatrices(p.name, p.unit, p.value, dM, dD, dK)
    return out
