"""A direct FRF at a frequency where the dynamic stiffness is singular: one clear line, not a solver's error.

A free-free spring pair (two masses, one spring: a rigid-body motion) at 0 Hz, as a dense and as
a sparse structure; away from 0 Hz the direct solve equals the closed form.
"""

import numpy as np
import pytest
import scipy.sparse as sp
from numpy.testing import assert_allclose

from chatterlab.dynamics import Point, Structure, frf
from chatterlab.errors import ModelError

MASS_KG, STIFFNESS_N_M = 2.0, 8e6


def free_pair(sparse: bool) -> Structure:
    M = np.diag([MASS_KG, MASS_KG])
    K = STIFFNESS_N_M * np.array([[1.0, -1.0], [-1.0, 1.0]])
    D = np.zeros((2, 2))
    if sparse:
        M, D, K = sp.csr_array(M), sp.csr_array(D), sp.csr_array(K)
    return Structure(M, D, K, points={"tool": Point("tool", ("y",), np.array([[1.0, 0.0]]))})


@pytest.mark.parametrize("sparse", [False, True])
def test_a_free_structure_at_0_hz_is_refused_in_one_line(sparse):
    with pytest.raises(ModelError, match=r"freq_hz: 0 Hz: the dynamic stiffness .* singular"):
        frf(free_pair(sparse), [0.0, 10.0], method="direct")


@pytest.mark.parametrize("sparse", [False, True])
def test_off_the_singular_frequency_the_direct_solve_is_the_closed_form(sparse):
    freq_hz = np.array([10.0, 150.0, 400.0])
    w = 2 * np.pi * freq_hz
    # the driven mass of a free pair: H = (k − ω²m) / (−ω²m (2k − ω²m))
    expected = (STIFFNESS_N_M - w**2 * MASS_KG) / (-(w**2) * MASS_KG * (2 * STIFFNESS_N_M - w**2 * MASS_KG))
    result = frf(free_pair(sparse), freq_hz, method="direct")
    assert_allclose(result.values[0, 0], expected, rtol=1e-12, atol=0)
