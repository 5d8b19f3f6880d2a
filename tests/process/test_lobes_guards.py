"""Guards of the lobe computation: refinement next to resonance samples, unstable or unphysical input."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from chatterlab.dynamics import FRF, Point, StateSpace, Structure, frf
from chatterlab.errors import ModelError
from chatterlab.process import OrthogonalCut, lobes


def test_minimum_next_to_a_sample_at_resonance_is_still_refined():
    # ζ = 1 %, 2 Hz grid with a sample exactly at f_n = 150 Hz (Re G = 0 there): the grid minimum's
    # neighbour is not in the Re G < 0 band, and the refinement must still find the true minimum.
    k, zeta, fn, c0 = 2e7, 0.01, 150.0, 1e9
    g = frf(Structure.from_modal([fn], [zeta], k=[k]), np.arange(2.0, 400.0, 2.0))
    d = lobes(g, OrthogonalCut.single(c0), speed_rpm=[2000.0, 9000.0], n_speeds=500, point=None)
    assert_allclose(d.b_lim_min_m, 2 * k * zeta * (1 + zeta) / c0, rtol=1e-6)
    assert_allclose(d.chatter_freq_hz_at_min, fn * np.sqrt(1 + 2 * zeta), rtol=1e-5)


def test_a_system_unstable_without_cutting_is_refused():
    A = np.array([[0.0, 1.0], [-1e6, +10.0]])  # negative damping
    ss = StateSpace(A, [[0.0], [1.0]], [[1.0, 0.0]], [[0.0]], inputs=("tool.y",), outputs=("tool.y",))
    with pytest.raises(ModelError, match="not stable without cutting"):
        lobes(ss, OrthogonalCut.single(1e9), speed_rpm=[1000.0, 5000.0], n_speeds=10)


def test_an_undamped_mode_at_a_grid_frequency_is_reported_not_a_raw_linalg_error():
    s = Structure(
        np.eye(1),
        np.zeros((1, 1)),
        np.array([[(2 * np.pi * 100.0) ** 2]]),
        points={"tool": Point("tool", ("y",), [[1.0]])},
    )
    with pytest.raises(ModelError, match="not stable without cutting"):
        lobes(s, OrthogonalCut.single(1e9), speed_rpm=[1000.0, 5000.0], n_speeds=10, freq_hz=[50.0, 100.0, 150.0])


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(c0=1e9, normal=[1.0], force=[-1.0]), "pull the tool into the material"),
        (dict(c0=1e9, normal=[1.0], force=[1.0], factor=-0.5), "pull the tool into the material"),
        (dict(c0=1e9, normal=[1.0, 0.0], force=[1.0, 0.0], directions=("y", "y")), "directions: must be unique"),
    ],
)
def test_unphysical_cuts_are_refused(kwargs, match):
    with pytest.raises(ModelError, match=match):
        OrthogonalCut(**kwargs)


@pytest.mark.parametrize("beta", [0.0, 180.0, 200.0, -10.0])
def test_beta_outside_the_open_half_circle_is_refused(beta):
    with pytest.raises(ModelError, match="beta_deg"):
        OrthogonalCut.from_beta(1e9, beta, normal="u", tangent="v", directions=("u", "v"))


def test_fractional_speed_count_is_refused():
    g = FRF([100.0, 200.0], np.array([[[-1e-7 - 1e-7j, -1e-8 - 1e-8j]]]))
    with pytest.raises(ModelError, match="n_speeds"):
        lobes(g, OrthogonalCut.single(1e9), speed_rpm=[1000.0, 2000.0], n_speeds=2.7, point=None)
