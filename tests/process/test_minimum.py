"""b_lim,min from min Re G_y (eq. 7): the SDOF closed form, and the same number as the lobe diagram's."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from chatterlab.dynamics import Point, Structure, frf
from chatterlab.errors import ModelError
from chatterlab.process import OrthogonalCut, b_lim_min, lobes

K, ZETA, C0 = 2.0e7, 0.03, 2.0e9


def two_mode_structure() -> Structure:
    """Two coupled, damped DOFs at the tool in u and v: two modes, both seen by an oblique cut."""
    m = np.diag([8.0, 5.0])
    k = np.array([[3e7, -4e6], [-4e6, 2e7]])
    c = 2e-5 * k + 5.0 * m
    return Structure(m, c, k, points={"tool": Point("tool", ("u", "v"), np.eye(2))})


def test_sdof_is_the_closed_form():
    # min Re G = −1/(4kζ(1+ζ)) for an SDOF receptance, so b_lim,min = 2kζ(1+ζ)/C0.
    s = Structure.from_modal([150.0], [ZETA], k=[K])
    assert_allclose(b_lim_min(s, OrthogonalCut.single(C0)), 2 * K * ZETA * (1 + ZETA) / C0, rtol=1e-6)
    # On a coarse grid of one's own the minimum is still refined to the closed form.
    coarse = np.linspace(100.0, 200.0, 11)
    assert_allclose(b_lim_min(s, OrthogonalCut.single(C0), coarse), 2 * K * ZETA * (1 + ZETA) / C0, rtol=1e-6)


@pytest.mark.parametrize("beta_deg", [20.0, 70.0])
def test_two_modes_equal_the_lobe_diagram(beta_deg):
    s = two_mode_structure()
    cut = OrthogonalCut.from_beta(C0, beta_deg, normal="u", tangent="v", directions=("u", "v"))
    expected = lobes(s, cut, speed_rpm=(500.0, 5000.0), n_speeds=50).b_lim_min_m
    assert_allclose(b_lim_min(s, cut), expected, rtol=1e-12)


def test_a_measured_frf_equals_the_lobe_diagram():
    s = two_mode_structure()
    measured = frf(s, np.linspace(20.0, 800.0, 1500))
    cut = OrthogonalCut.from_beta(C0, 20.0, normal="u", tangent="v", directions=("u", "v"))
    expected = lobes(measured, cut, speed_rpm=(500.0, 5000.0), n_speeds=50).b_lim_min_m
    assert_allclose(b_lim_min(measured, cut), expected, rtol=1e-12)


def test_no_negative_real_part_is_unconditionally_stable():
    # Below its resonance an SDOF's Re G > 0: on a grid that stays there, no width of cut chatters.
    s = Structure.from_modal([1000.0], [ZETA], k=[K])
    assert b_lim_min(s, OrthogonalCut.single(C0), np.linspace(1.0, 100.0, 50)) == np.inf


def test_bad_arguments_name_the_argument():
    s = Structure.from_modal([150.0], [ZETA], k=[K])
    with pytest.raises(ModelError, match="cut: expected an OrthogonalCut"):
        b_lim_min(s, 2e9)
    with pytest.raises(ModelError, match="freq_hz"):
        b_lim_min(s, OrthogonalCut.single(C0), [200.0, 100.0])
