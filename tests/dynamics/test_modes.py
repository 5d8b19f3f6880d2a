"""Modes (eqs. 23–24) against closed forms, including heavy and non-proportional damping."""

import numpy as np
from numpy.testing import assert_allclose
from scipy import linalg

from chatterlab.dynamics import Structure, modes


def sdof(f_n, zeta, k=1e7):
    return Structure.from_modal([f_n], [zeta], k=[k])


def test_sdof_natural_and_damped_frequency_and_zeta():
    m = modes(sdof(150.0, 0.04))
    assert_allclose(m.freq_hz, [150.0], rtol=1e-12)
    assert_allclose(m.damped_freq_hz, [150.0 * np.sqrt(1 - 0.04**2)], rtol=1e-12)
    assert_allclose(m.zeta, [0.04], rtol=1e-10)
    assert m.stable and m.n_rigid_body == 0 and m.overdamped_roots.size == 0


def test_overdamped_sdof_gives_two_real_roots():
    zeta, wn = 300.0, 2 * np.pi * 100.0
    m = modes(sdof(100.0, zeta))
    assert len(m) == 0
    expected = -zeta * wn + np.array([1, -1]) * wn * np.sqrt(zeta**2 - 1)
    # the slow root -ωn/(2ζ) is the hard one: it must keep full relative accuracy
    assert_allclose(np.sort(m.overdamped_roots), np.sort(expected), rtol=1e-9)


def test_two_dof_chain_against_closed_form():
    m1, m2, k1, k2 = 3.0, 1.0, 4e6, 1e6
    M = np.diag([m1, m2])
    K = np.array([[k1 + k2, -k2], [-k2, k2]])
    s = Structure(M, np.zeros((2, 2)), K)
    # det(K - ω²M) = 0 → m1 m2 ω⁴ - (m1 k2 + m2 (k1 + k2)) ω² + k1 k2 = 0
    a, b, c = m1 * m2, -(m1 * k2 + m2 * (k1 + k2)), k1 * k2
    w2 = np.sort(np.roots([a, b, c]).real)
    res = modes(s)
    assert_allclose(res.freq_hz, np.sqrt(w2) / (2 * np.pi), rtol=1e-12)
    assert_allclose(res.zeta, 0.0, atol=1e-12)
    # undamped shapes: amplitude ratio x2/x1 = (k1 + k2 - m1 ω²)/k2
    ratio = res.shapes[1] / res.shapes[0]
    assert_allclose(ratio.real, (k1 + k2 - m1 * w2) / k2, rtol=1e-9)


def test_non_proportional_heavy_damping_matches_quadratic_eigenproblem():
    rng = np.random.default_rng(3)
    n = 8
    A = rng.normal(size=(n, n))
    M = A @ A.T / n + np.eye(n)
    B = rng.normal(size=(n, n))
    K = 1e6 * (B @ B.T / n + 0.1 * np.eye(n))
    D = np.zeros((n, n))
    D[0, 0] = 5e5  # several hundred times critical for the modes it touches
    D[3, 3] = 2e2
    s = Structure(M, D, K)
    res = modes(s)
    # reference: the generalized linearization λ [[D, M],[M, 0]] + [[K, 0],[0, -M]]
    Z = np.zeros((n, n))
    lam = linalg.eigvals(-np.block([[K, Z], [Z, -M]]), np.block([[D, M], [M, Z]]))
    pairs = np.sort_complex(lam[lam.imag > 0])
    pairs = pairs[np.argsort(np.abs(pairs))]
    assert_allclose(res.eigenvalues, pairs, rtol=1e-9)
    reals = np.sort(lam[lam.imag == 0].real)
    assert_allclose(np.sort(res.overdamped_roots), reals, rtol=1e-8)
    assert res.overdamped_roots.size == 2 and res.stable


def test_free_floating_structure_reports_rigid_body_modes():
    M = np.diag([1.0, 1.0])
    K = 1e6 * np.array([[1.0, -1.0], [-1.0, 1.0]])
    res = modes(Structure(M, 1e-5 * K, K))
    assert res.n_rigid_body == 2
    assert not res.stable
    assert_allclose(res.freq_hz, [np.sqrt(2e6) / (2 * np.pi)], rtol=1e-10)


def test_point_shapes_follow_the_point_matrix():
    s = Structure.from_modal(
        [100.0, 200.0], [0.01, 0.01], k=[1e7, 1e7], mode_directions=[[1, 0], [0, 1]], directions=("x", "y")
    )
    res = modes(s)
    assert_allclose(np.abs(res.point_shapes["tool"]), np.eye(2), atol=1e-12)


def test_state_space_modes_equal_structure_modes():
    s = Structure.from_modal([80.0, 260.0], [0.02, 0.3], k=[1e7, 3e7])
    a, b = modes(s), modes(s.to_state_space())
    assert_allclose(b.freq_hz, a.freq_hz, rtol=1e-10)
    assert_allclose(b.zeta, a.zeta, rtol=1e-9)


def test_unstable_state_space_is_flagged():
    from chatterlab.dynamics import StateSpace

    A = np.array([[0.0, 1.0], [-100.0, +2.0]])  # negative damping
    res = modes(StateSpace(A, np.zeros((2, 1)), np.zeros((1, 2)), np.zeros((1, 1))))
    assert not res.stable
    assert_allclose(res.max_real_part, 1.0, rtol=1e-12)
