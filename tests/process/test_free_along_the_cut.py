"""A structure left free along the cut by a rigid-body motion is refused; a free motion the cut does not see is not.

References: a mass on a spring (eq. 7's closed form b_lim,min = 2kζ(1 + ζ)/C0 of one mode) with and
without a second, free mass beside it that the cut does not see; the same mass made free by its
spring to a free mass instead of to the ground; a free-free FE bar on the dense and on the
band-limited path; a cantilever cut at its tip beside a free-free bar it does not see, whose
band-limited limit width is the dense path's with one BLAS thread or two.
"""

import numpy as np
import pytest
from numpy.testing import assert_allclose
from threadpoolctl import threadpool_limits

from chatterlab import fe
from chatterlab.dynamics import Point, Structure
from chatterlab.errors import ModelError
from chatterlab.process import OrthogonalCut, lobes
from free_parts import cantilever_beside_a_free_bar

MASS_KG, STIFFNESS_N_M, ZETA, C0 = 2.0, 8e6, 0.03, 2e9
CUT = OrthogonalCut.single(C0)
SPEEDS_RPM = np.linspace(600.0, 6000.0, 400)


def at_the_tool(M, D, K) -> Structure:
    return Structure(M, D, K, points={"tool": Point("tool", ("y",), np.eye(1, M.shape[0]))})


def held_mass(with_free_mass: bool) -> Structure:
    """The tool mass on a ground spring; optionally a second mass, free and coupled to nothing."""
    n = 2 if with_free_mass else 1
    M, D, K = np.eye(n) * MASS_KG, np.zeros((n, n)), np.zeros((n, n))
    K[0, 0] = STIFFNESS_N_M
    D[0, 0] = 2 * ZETA * np.sqrt(STIFFNESS_N_M * MASS_KG)
    if with_free_mass:
        D[1, 1] = 1.0  # a damper to the ground: its root −c/m, its other root zero
    return at_the_tool(M, D, K)


def test_a_free_motion_the_cut_does_not_see_leaves_the_limit_width_of_one_mode():
    expected = 2 * STIFFNESS_N_M * ZETA * (1 + ZETA) / C0
    for with_free_mass in (False, True):
        diagram = lobes(held_mass(with_free_mass), CUT, speed_rpm=SPEEDS_RPM)
        assert_allclose(diagram.b_lim_min_m, expected, rtol=1e-9, err_msg=f"free mass: {with_free_mass}")


def test_a_tool_on_a_spring_to_a_free_mass_is_refused():
    M = np.eye(2) * MASS_KG
    K = STIFFNESS_N_M * np.array([[1.0, -1.0], [-1.0, 1.0]])
    D = 2 * ZETA * np.sqrt(STIFFNESS_N_M * MASS_KG) * np.array([[1.0, -1.0], [-1.0, 1.0]])
    with pytest.raises(ModelError, match=r"free along the cut: a rigid-body motion of q1, q2 moves the tool"):
        lobes(at_the_tool(M, D, K), CUT, speed_rpm=SPEEDS_RPM)


@pytest.fixture(scope="module")
def free_bar() -> Structure:
    section = fe.Section.rectangle(0.05, 0.08, nu=0.3)
    bar = fe.beam_mesh([0, 0, 0], [1.5, 0, 0], 30, section, fe.Material.steel(), sparse=True)
    tip = np.zeros((1, bar.n_dof))
    tip[0, bar.n_dof - 5] = 1.0  # uy of the last node
    return Structure(bar.M, 5.0 * bar.M + 1e-5 * bar.K, bar.K, points={"tool": Point("tool", ("y",), tip)})


@pytest.mark.parametrize("band", [False, True], ids=["dense", "band-limited"])
def test_a_free_free_bar_is_refused_on_both_paths(free_bar, band, monkeypatch):
    if band:  # 186 DOFs: through the band-limited model, whose basis keeps the free motions
        monkeypatch.setattr("chatterlab.dynamics.band_limited.BAND_LIMITED_MIN_DOF", 100)
    with pytest.raises(ModelError, match=r"free along the cut: a rigid-body motion of .* \(\d+ DOFs\)"):
        lobes(free_bar, CUT, speed_rpm=SPEEDS_RPM)


def test_a_free_part_the_cut_does_not_see_leaves_the_band_path_the_dense_limit_width(monkeypatch):
    """The free bar's undamped rigid motions are double zero roots of the reduced model, found as
    ~1e-3 1/s of either sign (BLAS threads decide): only the elastic roots may decide stability."""
    structure, _ = cantilever_beside_a_free_bar(free_damper=False)
    dense = lobes(structure, CUT, speed_rpm=SPEEDS_RPM)  # 246 DOFs: the dense path
    monkeypatch.setattr("chatterlab.dynamics.band_limited.BAND_LIMITED_MIN_DOF", 100)
    for threads in (1, 2):
        with threadpool_limits(threads):
            band = lobes(structure, CUT, speed_rpm=SPEEDS_RPM)
        assert_allclose(band.b_lim_min_m, dense.b_lim_min_m, rtol=1e-8, err_msg=f"{threads} BLAS threads")
        assert_allclose(band.chatter_freq_hz_at_min, dense.chatter_freq_hz_at_min, rtol=1e-8)
