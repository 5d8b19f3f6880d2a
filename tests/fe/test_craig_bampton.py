"""Craig–Bampton reduction against the full FE model, Guyan condensation and a closed-form cantilever."""

import re

import numpy as np
import pytest
import scipy.sparse as sp
from numpy.testing import assert_allclose
from scipy import linalg

from chatterlab import fe
from chatterlab.errors import ModelError

STEEL = fe.Material.steel()
SECTION = fe.Section.rectangle(0.03, 0.02, nu=0.3)


@pytest.fixture(scope="module")
def free_beam():
    """A free steel bar 1 m long, 30 Timoshenko elements, nodes 1..31 along x."""
    return fe.beam_mesh([0, 0, 0], [1.0, 0, 0], 30, SECTION, STEEL)


def eigenfrequencies(M, K):
    return np.sqrt(np.abs(linalg.eigh(K, M, eigvals_only=True))) / (2 * np.pi)


def test_static_modes_carry_the_rigid_body_motions_exactly(free_beam, rigid_body_modes):
    cb = fe.craig_bampton(free_beam, [1, 31], 5)
    rigid = rigid_body_modes(free_beam)
    reduced = np.vstack([rigid[list(cb.interface)], np.zeros((cb.n_dynamic, 6))])
    assert_allclose(cb.T @ reduced, rigid, atol=1e-10)  # K_ii has condition ~1e8
    assert_allclose(cb.K @ reduced, 0.0, atol=1e-9 * np.abs(cb.K).max())


def test_error_of_the_first_modes_falls_as_fixed_interface_modes_are_added(free_beam):
    full = eigenfrequencies(*free_beam.dense())
    counts = (0, 4, 8, 16, 32)
    errors = []
    for n_modes in counts:
        cb = fe.craig_bampton(free_beam, [1, 31], n_modes)
        f = eigenfrequencies(cb.M, cb.K)
        assert np.all(f[:6] < 1e-5 * full[6])  # rigid-body modes, to eigh round-off
        errors.append(f[6:10] / full[6:10] - 1.0)
    errors = np.array(errors)
    # Rayleigh–Ritz on nested subspaces: upper bounds that never get worse as modes are added
    assert np.all(errors >= -1e-10)
    assert np.all(np.diff(errors, axis=0) <= 1e-10)
    assert np.all(errors[0] > 0.19) and np.all(errors[-1] < 1e-4)


def test_interface_block_is_exactly_guyan_condensation(free_beam):
    M, K = free_beam.dense()
    cb = fe.craig_bampton(free_beam, [31, 1], 6)
    b = list(cb.interface)
    assert b == free_beam.node_dofs(31) + free_beam.node_dofs(1)
    i = [r for r in range(free_beam.n_dof) if r not in b]
    guyan = K[np.ix_(b, b)] - K[np.ix_(b, i)] @ np.linalg.solve(K[np.ix_(i, i)], K[np.ix_(i, b)])
    assert_allclose(cb.K[:12, :12], guyan, rtol=1e-9, atol=1e-9 * np.abs(guyan).max())
    assert_allclose(cb.K[:12, 12:], 0.0, atol=0)
    # fixed-interface modes: mass-normalised, ω² on the diagonal, equal to the clamped interior problem
    clamped = eigenfrequencies(M[np.ix_(i, i)], K[np.ix_(i, i)])[:6]
    assert_allclose(cb.fixed_interface_freq_hz, clamped, rtol=1e-10)
    assert_allclose(cb.K[12:, 12:], np.diag((2 * np.pi * clamped) ** 2), rtol=1e-10)
    assert_allclose(cb.M[12:, 12:], np.eye(6), atol=1e-12)
    # q_full = T q_reduced, interface coordinates kept physically, reduced matrices = Tᵀ (M, K) T
    assert_allclose(cb.T[b, :12], np.eye(12), atol=0)
    assert_allclose(cb.T[b, 12:], 0.0, atol=0)
    assert_allclose(cb.M, cb.T.T @ M @ cb.T, rtol=1e-9, atol=1e-9 * np.abs(cb.M).max())
    assert_allclose(cb.K, cb.T.T @ K @ cb.T, rtol=1e-9, atol=1e-7 * np.abs(cb.K).max())


def test_reduced_cantilever_has_the_exact_static_tip_stiffness(free_beam):
    """Clamping the reduced model at node 1 and pulling node 31 sideways gives the full model's
    tip deflection, which is Timoshenko's P L³/3EI + P L/κGA."""
    cb = fe.craig_bampton(free_beam, [1, 31], 3)
    free = list(range(6, cb.n_reduced))  # the reduced coordinates of node 1 come first: drop them
    force = np.zeros(cb.n_reduced)
    force[6 + 1] = 1.0e3  # node 31, uy (local y = global y)
    tip = np.linalg.solve(cb.K[np.ix_(free, free)], force[free])[1]
    M, K = free_beam.dense()
    keep = [r for r in range(free_beam.n_dof) if r not in free_beam.node_dofs(1)]
    full_force = np.zeros(free_beam.n_dof)
    full_force[free_beam.index(31, 2)] = 1.0e3
    full_tip = np.linalg.solve(K[np.ix_(keep, keep)], full_force[keep])[keep.index(free_beam.index(31, 2))]
    theory = 1.0e3 / (3 * STEEL.E * SECTION.Iz) + 1.0e3 / (STEEL.G * SECTION.shear_area_y)
    assert_allclose(tip, full_tip, rtol=1e-10)
    assert_allclose(tip, theory, rtol=1e-10)


def test_sparse_path_agrees_with_dense(free_beam):
    M, K = free_beam.dense()
    sparse_model = fe.FEModel(sp.csr_array(M), sp.csr_array(K), free_beam.dofs, free_beam.nodes)
    dense = fe.craig_bampton(free_beam, [1, 16, 31], 10, solver="dense")
    sparse = fe.craig_bampton(sparse_model, [1, 16, 31], 10, solver="sparse")
    assert_allclose(sparse.fixed_interface_freq_hz, dense.fixed_interface_freq_hz, rtol=1e-9)
    assert_allclose(sparse.K[:18, :18], dense.K[:18, :18], rtol=1e-9, atol=1e-9 * np.abs(dense.K).max())
    assert_allclose(eigenfrequencies(sparse.M, sparse.K)[6:], eigenfrequencies(dense.M, dense.K)[6:], rtol=1e-8)


def test_large_beam_takes_the_sparse_path_and_matches_clamped_clamped_closed_form():
    """Interface at both ends: the fixed-interface modes are those of a clamped-clamped beam,
    β_n L = 4.7300, 7.8532, 10.9956 (Blevins, Table 8-1).  2,106 DOFs: "auto" goes sparse."""
    section = fe.Section.solid_circle(0.004, nu=0.3).euler_bernoulli()  # slender: rotary inertia < 1e-5
    bar = fe.beam_mesh([0, 0, 0], [2.0, 0, 0], 350, section, STEEL, sparse=True)
    cb = fe.craig_bampton(bar, [1, 351], 6)
    beta_l = np.array([4.730040744862704, 7.853204624095838, 10.99560783800167])
    expected = beta_l**2 / (2 * np.pi * 2.0**2) * np.sqrt(STEEL.E * section.Iz / (STEEL.rho * section.area))
    assert_allclose(cb.fixed_interface_freq_hz[::2], expected, rtol=1e-4)
    assert_allclose(cb.fixed_interface_freq_hz[1::2], expected, rtol=1e-4)  # the circle's twin plane


def test_sparse_beam_assembly_equals_dense():
    dense = fe.beam_mesh([0, 0, 0], [1, 1, 0], 5, SECTION, STEEL)
    sparse = fe.beam_mesh([0, 0, 0], [1, 1, 0], 5, SECTION, STEEL, sparse=True)
    assert sparse.is_sparse and not dense.is_sparse
    assert_allclose(sparse.K.toarray(), dense.K, rtol=0, atol=0)
    assert_allclose(sparse.M.toarray(), dense.M, rtol=0, atol=0)


def test_describe_and_labels_report_what_was_kept_in_order(free_beam):
    cb = fe.craig_bampton(free_beam, [1, 31], 8)
    assert (cb.n_static, cb.n_dynamic, cb.n_reduced) == (12, 8, 20)
    text = cb.describe()
    assert re.fullmatch(
        r"12 interface DOFs \(nodes 1, 31 × 6\) \+ 8 fixed-interface modes \([\d.]+–[\d.]+ Hz\)", text
    ), text
    lo, hi = (float(x) for x in re.findall(r"([\d.]+)(?:–| Hz)", text))
    assert_allclose([lo, hi], cb.fixed_interface_freq_hz[[0, -1]], rtol=1e-3)
    assert cb.labels[:7] == ("1:ux", "1:uy", "1:uz", "1:rx", "1:ry", "1:rz", "31:ux") and cb.labels[-1] == "mode8"
    assert cb.interface_dofs[6] == (31, 1) and cb.interface_nodes == (1, 31)
    assert fe.craig_bampton(free_beam, [16], 0).describe() == "6 interface DOFs (node 16 × 6) + 0 fixed-interface modes"
    summary = cb.to_dict()
    assert summary["description"] == text and summary["n_static"] == 12 and summary["interface_dofs"][6] == [31, 1]
    assert_allclose(summary["fixed_interface_freq_hz"], cb.fixed_interface_freq_hz, rtol=0)


def test_modal_damping_of_the_fixed_interface_modes(free_beam):
    cb = fe.craig_bampton(free_beam, [1], 4)
    D = cb.damping([0.1, 0.1, 0.25, 0.2])
    omega = 2 * np.pi * cb.fixed_interface_freq_hz
    assert_allclose(np.diag(D)[6:], 2 * np.array([0.1, 0.1, 0.25, 0.2]) * omega, rtol=1e-14)
    assert_allclose(D[:6], 0.0, atol=0)
    # the modal block is SDOF-like: M = 1, K = ω², D = 2ζω  → ζ recovered
    assert_allclose(np.diag(D)[6:] / (2 * np.sqrt(np.diag(cb.K)[6:])), [0.1, 0.1, 0.25, 0.2], rtol=1e-12)
    with pytest.raises(ModelError, match="damping ratios must be >= 0"):
        cb.damping(-0.1)


def test_massless_interior_dofs_are_allowed_but_not_as_modes():
    """A lumped-mass model (no rotary inertia): M_ii is singular, the pencil is solved as M φ = μ K φ."""
    beam = fe.beam_mesh([0, 0, 0], [1.0, 0, 0], 4, SECTION, STEEL)
    _, K = beam.dense()
    lumped = np.diag([STEEL.rho * SECTION.area * 0.25 if dof <= 3 else 0.0 for _, dof in beam.dofs])
    model = fe.FEModel(lumped, K, beam.dofs)
    cb = fe.craig_bampton(model, [1], 12)  # 4 interior nodes × 3 translations carry mass
    keep = [r for r in range(model.n_dof) if r not in model.node_dofs(1)]
    # reference: condense the massless rotations statically, then solve the massive DOFs
    massive = [r for r in keep if model.dofs[r][1] <= 3]
    rot = [r for r in keep if model.dofs[r][1] > 3]
    Kc = K[np.ix_(massive, massive)] - K[np.ix_(massive, rot)] @ np.linalg.solve(
        K[np.ix_(rot, rot)], K[np.ix_(rot, massive)]
    )
    expected = eigenfrequencies(lumped[np.ix_(massive, massive)], Kc)
    assert_allclose(cb.fixed_interface_freq_hz, expected, rtol=1e-9)
    with pytest.raises(ModelError, match="have mass"):
        fe.craig_bampton(model, [1], 13)


@pytest.mark.parametrize(
    "interface, n_modes, match",
    [
        ([1, 99], 4, "interface_nodes: FE model has no node 99"),
        ([1, 1], 4, r"interface_nodes: node\(s\) \[1\] given more than once"),
        ([1], -1, r"n_modes: expected an integer in 0\.\.180"),
        ([1], 181, r"n_modes: expected an integer in 0\.\.180"),
        ([1], 2.5, "n_modes: expected an integer"),
        ([], 4, "K_ii is singular"),
    ],
)
def test_bad_reduction_requests_are_refused(free_beam, interface, n_modes, match):
    with pytest.raises(ModelError, match=match):
        fe.craig_bampton(free_beam, interface, n_modes)


def test_a_free_part_behind_the_interface_is_reported():
    """Two bars sharing no node: holding the first leaves the second free."""
    a = fe.beam_mesh([0, 0, 0], [1, 0, 0], 2, SECTION, STEEL)
    M, K = a.dense()
    n = a.n_dof
    both = fe.FEModel(
        linalg.block_diag(M, M), linalg.block_diag(K, K), a.dofs + tuple((node + 10, dof) for node, dof in a.dofs)
    )
    with pytest.raises(ModelError, match="part of the body can still move freely"):
        fe.craig_bampton(both, [1], 2)
    with pytest.raises(ModelError, match="part of the body can still move freely"):
        fe.craig_bampton(fe.FEModel(sp.csr_array(both.M), sp.csr_array(both.K), both.dofs), [1], 2, solver="sparse")
    assert fe.craig_bampton(both, [1, 11], 2).n_static == 12 and n == 18
    with pytest.raises(ModelError, match="solver"):
        fe.craig_bampton(both, [1, 11], 2, solver="fast")
    with pytest.raises(ModelError, match="model: expected a chatterlab.fe.FEModel"):
        fe.craig_bampton((M, K), [1], 2)
