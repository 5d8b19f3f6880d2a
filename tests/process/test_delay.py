"""Exact characteristic roots of the regenerative delay equation: Lambert W, SDOF, envelope flips."""

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.special import lambertw

from chatterlab.dynamics import Point, StateSpace, Structure, frf
from chatterlab.errors import ModelError
from chatterlab.process import (
    OrthogonalCut,
    characteristic_roots,
    chebyshev_generator,
    lobes,
    oriented_receptance,
    output_history_generator,
)

FN, ZETA, K, C0 = 500.0, 0.03, 2.0e7, 1.0e9
B_MIN = 2 * K * ZETA * (1 + ZETA) / C0
F_STAR = FN * np.sqrt(1 + 2 * ZETA)
CUT = OrthogonalCut.single(C0)


@pytest.fixture(scope="module")
def sdof():
    return Structure.from_modal([FN], [ZETA], k=[K])


@pytest.fixture(scope="module")
def sdof_diagram(sdof):
    return lobes(sdof, CUT, speed_rpm=(2000.0, 20000.0), n_speeds=400)


def rightmost(matrix):
    lam = np.linalg.eigvals(matrix)
    return lam[np.argmax(lam.real)]


def test_generator_matches_lambert_w_and_converges_as_nodes_double():
    # x' = a x(t) + c x(t - τ): the rightmost root is a + W₀(cτ e^{-aτ})/τ.
    a, c, tau = -0.5, -2.0, 1.3
    exact = a + lambertw(c * tau * np.exp(-a * tau), 0) / tau
    errors = [
        abs(rightmost(chebyshev_generator(np.array([[a]]), np.array([[c]]), tau, m)) - exact) for m in (4, 8, 16, 32)
    ]
    assert errors[0] > errors[1] > errors[2]
    assert errors[3] < 1e-12 * abs(exact)


def test_sdof_collocation_converges_to_polished_root_as_nodes_double(sdof):
    speed, b = 7000.0, 1.5 * B_MIN
    exact = characteristic_roots(sdof, CUT, speed_rpm=speed, width_m=b).roots[0]
    ss = sdof.to_state_space(inputs=["tool.y"], outputs=["tool.y"])
    k, T = C0 * b, 60.0 / speed
    A0 = ss.A - k * ss.B @ ss.C
    errors = []
    for m in (12, 24, 48):
        full = np.linalg.eigvals(chebyshev_generator(A0, k * ss.B @ ss.C, T, m))
        history = np.linalg.eigvals(output_history_generator(A0, k * ss.B[:, 0], ss.C[0], T, m))
        errors.append(np.min(np.abs(full - exact)) / abs(exact))
        # Collocating only the delayed output's history gives the same roots.
        assert np.min(np.abs(history - exact)) / abs(exact) <= max(2 * errors[-1], 1e-12)
    assert errors[0] > 1e3 * errors[1] > 1e6 * errors[2]
    assert errors[-1] < 1e-11


@pytest.mark.parametrize("speed", [2500.0, 4200.0, 6100.0, 9000.0, 13500.0, 18000.0])
def test_sdof_rightmost_root_changes_sign_across_envelope(sdof, sdof_diagram, speed):
    b_env = float(sdof_diagram.envelope_at(speed))
    below = characteristic_roots(sdof, CUT, speed_rpm=speed, width_m=0.9 * b_env)
    above = characteristic_roots(sdof, CUT, speed_rpm=speed, width_m=1.1 * b_env)
    assert below.converged and above.converged
    assert below.rightmost_real < 0 < above.rightmost_real
    assert below.stable and not above.stable
    assert np.all(below.residual < 1e-10) and np.all(above.residual < 1e-10)
    # At the envelope itself the rightmost root sits on the imaginary axis at the chatter frequency.
    on = characteristic_roots(sdof, CUT, speed_rpm=speed, width_m=b_env)
    assert abs(on.rightmost_real) < 1e-4 * abs(on.roots[0])
    assert_allclose(
        on.chatter_freq_hz,
        float(np.interp(speed, sdof_diagram.speed_rpm, sdof_diagram.chatter_freq_hz_envelope)),
        rtol=1e-3,
    )


def test_sdof_root_on_imaginary_axis_at_lobe_minimum(sdof):
    r = np.sqrt(1 + 2 * ZETA)
    speed = 60 * F_STAR / (1 + 0.5 + np.arctan(r) / np.pi)  # lobe N = 1, from eq. 8
    res = characteristic_roots(sdof, CUT, speed_rpm=speed, width_m=B_MIN)
    assert_allclose(res.roots[0].real, 0.0, atol=1e-9 * 2 * np.pi * F_STAR)
    assert_allclose(res.chatter_freq_hz, F_STAR, rtol=1e-12)
    assert res.roots.size == 6 and np.all(np.diff(res.roots.real) <= 0)


def test_zero_width_gives_the_structure_poles(sdof):
    res = characteristic_roots(sdof, CUT, speed_rpm=5000.0, width_m=0.0, n_roots=1)
    wn = 2 * np.pi * FN
    assert_allclose(res.roots[0], -ZETA * wn + 1j * wn * np.sqrt(1 - ZETA**2), rtol=1e-12)


def chain(n=8, seed=1):
    """A mass-spring chain with non-proportional damping, tool at the free end."""
    rng = np.random.default_rng(seed)
    ks = rng.uniform(2e7, 6e7, n)
    K = np.diag(ks + np.append(ks[1:], 0.0)) - np.diag(ks[1:], 1) - np.diag(ks[1:], -1)
    D = 4e-4 * K + np.diag(rng.uniform(50.0, 300.0, n))
    dofs = [f"q{i}" for i in range(n)]
    point = Point.from_dofs("tool", {"y": f"q{n - 1}"}, dofs)
    return Structure.from_matrices(np.diag(rng.uniform(5.0, 15.0, n)), D, K, dofs=dofs, points={"tool": point})


@pytest.mark.parametrize("speed", [6000.0, 25000.0])
def test_reduced_collocation_gives_the_full_rightmost_roots(speed):
    s = chain()
    env = float(lobes(s, CUT, speed_rpm=[speed]).b_lim_envelope_m[0])
    for factor in (0.9, 1.1):
        full = characteristic_roots(s, CUT, speed_rpm=speed, width_m=factor * env, method="full", n_roots=4)
        reduced = characteristic_roots(s, CUT, speed_rpm=speed, width_m=factor * env, method="reduced", n_roots=4)
        assert reduced.n_states_collocated < full.n_states_collocated == 16
        assert_allclose(reduced.roots, full.roots, rtol=1e-10)
        assert full.stable == reduced.stable == (factor < 1)


def test_quadrant_case_flips_where_imaginary_part_is_positive():
    """Mode 2 is oriented against the cut: the envelope is formed where Im G_y > 0 (ε < π)."""
    s = Structure.from_modal(
        [300.0, 800.0], [0.02, 0.02], k=[5e7, 3e7], mode_directions=[[1.0, 0.0], [0.0, 1.0]], directions=("x", "y")
    )
    cut = OrthogonalCut(C0, [1.0, 1.0], [1.0, -1.0], ("x", "y"))  # nᵀd·fᵀd: +1/2 mode 1, -1/2 mode 2
    d = lobes(s, cut, speed_rpm=(8000.0, 60000.0), n_speeds=300)
    f_env = d.chatter_freq_hz_envelope
    band = (f_env > 500.0) & (f_env < 800.0)  # below mode 2, where Re < 0 and Im > 0
    assert band.sum() > 10
    for speed in d.speed_rpm[band][:: max(1, band.sum() // 3)][:3]:
        b_env = float(d.envelope_at(speed))
        assert characteristic_roots(s, cut, speed_rpm=speed, width_m=0.9 * b_env).stable
        assert not characteristic_roots(s, cut, speed_rpm=speed, width_m=1.1 * b_env).stable


def test_uncoupled_pole_is_not_a_root_but_counts_for_stability():
    M, K = np.eye(2), np.diag([1e7, 4e7])
    D = np.diag([2 * 0.05 * np.sqrt(1e7), 2 * 0.01 * np.sqrt(4e7)])
    tool = Point.from_dofs("tool", {"y": "a"}, ["a", "b"])  # DOF "b" is neither excited nor seen
    s = Structure.from_matrices(M, D, K, dofs=["a", "b"], points={"tool": tool})
    res = characteristic_roots(s, CUT, speed_rpm=3000.0, width_m=1e-5)
    assert_allclose(res.uncoupled_max_real, -0.01 * np.sqrt(4e7), rtol=1e-9)
    assert np.all(np.abs(res.roots - (-0.01 * np.sqrt(4e7) + 1j * np.sqrt(4e7 * (1 - 1e-4)))) > 1.0)
    assert res.stable


def test_oriented_transfer_from_residues_matches_direct_solve():
    """Non-proportional damping with two guideway-like dampers hundreds of times critical."""
    rng = np.random.default_rng(4)
    n = 12
    A, B = rng.normal(size=(n, n)), rng.normal(size=(n, n))
    M = A @ A.T / n + np.eye(n)
    K = 1e6 * (B @ B.T / n + 0.1 * np.eye(n))
    D = np.diag(rng.uniform(1.0, 30.0, n))
    D[0, 0] += 4e5
    D[5, 5] += 1e5
    P = np.zeros((3, n))
    P[0, 1], P[1, 2], P[2, 3], P[0, 0] = 1.0, 1.0, 1.0, 0.5
    s = Structure(M, D, K, points={"tool": Point("tool", ("u", "v", "w"), P)})
    cut = OrthogonalCut.from_beta(C0, 22.5, normal="u", tangent="v", directions=("u", "v", "w"))
    f = np.array([0.5, 3.0, 40.0, 170.0])
    direct = cut.oriented(frf(s, f, method="direct"), point="tool").values[0, 0]
    computed = oriented_receptance(s, cut, freq_hz=f).values[0, 0]
    assert_allclose(computed, direct, rtol=1e-9)


def test_bad_input_refused(sdof):
    with pytest.raises(ModelError, match="width_m: expected a number >= 0"):
        characteristic_roots(sdof, CUT, speed_rpm=3000.0, width_m=-1e-3)
    with pytest.raises(ModelError, match="speed_rpm: expected a number > 0"):
        characteristic_roots(sdof, CUT, speed_rpm=0.0, width_m=1e-3)
    with pytest.raises(ModelError, match="n_roots"):
        characteristic_roots(sdof, CUT, speed_rpm=3000.0, width_m=1e-3, n_roots=0)
    with pytest.raises(ModelError, match="method"):
        characteristic_roots(sdof, CUT, speed_rpm=3000.0, width_m=1e-3, method="fast")
    ss = StateSpace(
        np.array([[0.0, 1.0], [-1e6, -10.0]]),
        np.array([[0.0], [1.0]]),
        np.array([[1.0, 0.0]]),
        np.zeros((1, 1)),
        inputs=["tool.x"],
        outputs=["tool.x"],
    )
    with pytest.raises(ModelError, match=r"missing \['tool.y'\]"):
        characteristic_roots(ss, CUT, speed_rpm=3000.0, width_m=1e-3)
    with pytest.raises(ModelError, match="system: expected a Structure or StateSpace"):
        characteristic_roots("sdof", CUT, speed_rpm=3000.0, width_m=1e-3)
