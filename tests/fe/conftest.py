"""Helpers shared by the FE tests."""

import numpy as np
import pytest


def _rigid_body_modes(model):
    """The six rigid-body displacement fields ``u = t + θ × x`` of a model with node coordinates, (n_dof, 6)."""
    modes = np.zeros((model.n_dof, 6))
    for row, (node, dof) in enumerate(model.dofs):
        x = model.nodes[node]
        for k in range(3):
            axis = np.eye(3)[k]
            if dof <= 3:
                modes[row, k] = axis[dof - 1]
                modes[row, 3 + k] = np.cross(axis, x)[dof - 1]
            else:
                modes[row, 3 + k] = axis[dof - 4]
    return modes


@pytest.fixture
def rigid_body_modes():
    """``rigid_body_modes(model)`` → the six rigid-body motions, shape (n_dof, 6)."""
    return _rigid_body_modes
