"""Assembly: closed forms, constrained mechanisms, redundancy, invariance, free bodies, bad input."""

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy import linalg
from scipy.spatial.transform import Rotation

from chatterlab.dynamics import frf, modes
from chatterlab.errors import ModelError
from chatterlab.fe import Material, Section, beam_mesh
from chatterlab.mechanics import (
    Assembly,
    Bushing,
    FlexibleBody,
    Marker,
    Pose,
    Prismatic,
    Revolute,
    Rigid,
    RigidBody,
    Screw,
    SpringDamper,
    TorsionSpring,
)

X, Y, Z = (1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)
SMALL = 1e-3 * np.eye(3)


def _two_mass_chain(m1=2.0, m2=1.0, k1=1e6, k2=5e5, c1=0.0, c2=0.0):
    bodies = [RigidBody("m1", m1, (0, 0, 0), SMALL), RigidBody("m2", m2, (1, 0, 0), SMALL)]
    springs = [
        SpringDamper("k1", "frame", "m1", (0, 0, 0), X, k1, d=c1),
        SpringDamper("k2", "m1", "m2", (1, 0, 0), X, k2, d=c2),
    ]
    guides = [Prismatic("g1", "frame", "m1", (0, 0, 0), axis=X), Prismatic("g2", "frame", "m2", (1, 0, 0), axis=X)]
    return Assembly(bodies, springs, guides, {"tool": Marker("m2", (1, 0, 0))})


def test_two_mass_chain_matches_its_closed_form():
    m1, m2, k1, k2 = 2.0, 1.0, 1e6, 5e5
    structure = _two_mass_chain(m1, m2, k1, k2).linearize()
    assert structure.dofs == ("m1.x", "m2.x")
    a = (k1 + k2) / m1 + k2 / m2
    b = k1 * k2 / (m1 * m2)
    omega2 = np.array([a - np.sqrt(a * a - 4 * b), a + np.sqrt(a * a - 4 * b)]) / 2
    assert_allclose(modes(structure).freq_hz, np.sqrt(omega2) / (2 * np.pi), rtol=1e-10)
    # tip receptance of the undamped chain, H22 = (k1 + k2 − m1ω²) / det
    f = np.array([10.0, 50.0, 120.0, 300.0])
    w2 = (2 * np.pi * f) ** 2
    h22 = (k1 + k2 - m1 * w2) / ((k1 + k2 - m1 * w2) * (k2 - m2 * w2) - k2**2)
    got = frf(structure, f, outputs=["tool.u"], inputs=["tool.u"], method="direct").values[0, 0]
    assert_allclose(got.real, h22, rtol=1e-9)
    assert_allclose(got.imag, 0.0, atol=1e-15)


def test_slider_on_an_inclined_guide_feels_the_projected_spring():
    # Prismatic guide along (1, 1, 0)/√2, spring along x: k_eff = k cos²45° = k/2.
    m, k = 4.0, 2e6
    axis = np.array([1.0, 1.0, 0.0]) / np.sqrt(2)
    a = Assembly(
        [RigidBody("slider", m, (0, 0, 0), SMALL)],
        [SpringDamper("k", "frame", "slider", (0, 0, 0), X, k)],
        [Prismatic("guide", "frame", "slider", (0, 0, 0), axis=axis)],
        {"tool": Marker("slider", (0, 0, 0))},
    )
    s = a.linearize()
    assert s.n_dof == 1
    assert_allclose(modes(s).freq_hz, [np.sqrt(k / (2 * m)) / (2 * np.pi)], rtol=1e-10)
    # the tool moves along the guide only
    assert_allclose(s.point("tool").matrix[:, 0] / s.point("tool").matrix[0, 0], [1.0, 1.0, 0.0], atol=1e-12)


def test_revolute_arm_on_a_torsion_spring_swings_about_its_axis():
    # Arm with its centre of mass 0.3 m from a revolute axis (world y) through the origin:
    # ω² = k / (I_yy,c + m r²), and its tip point moves perpendicular to the arm.
    m, r, I_c, k = 2.0, 0.3, 0.01, 5e3
    arm = RigidBody("arm", m, (r, 0, 0), np.diag([0.004, I_c, 0.012]))
    a = Assembly(
        [arm],
        [TorsionSpring("spring", "frame", "arm", (0, 0, 0), Y, k)],
        [Revolute("hinge", "frame", "arm", (0, 0, 0), axis=Y)],
        {"tip": Marker("arm", (0.5, 0, 0))},
    )
    s = a.linearize()
    assert s.n_dof == 1
    assert_allclose(modes(s).freq_hz, [np.sqrt(k / (I_c + m * r * r)) / (2 * np.pi)], rtol=1e-10)
    tip = s.point("tip").matrix[:, 0]
    assert_allclose(tip[[0, 1]], 0.0, atol=1e-15)  # a rotation about y moves the tip along z only


def _screw_carriage(J=2e-3, lead=0.01, m=50.0, k=1e7):
    rotor = RigidBody("rotor", 1.0, (0, 0, 0), np.diag([1e-3, 1e-3, J]))
    carriage = RigidBody("carriage", m, (0, 0, 0.2), np.eye(3))
    return Assembly(
        [rotor, carriage],
        [SpringDamper("k", "frame", "carriage", (0, 0, 0.2), Z, k)],
        [
            Revolute("bearing", "frame", "rotor", (0, 0, 0), axis=Z),
            Prismatic("guide", "frame", "carriage", (0, 0, 0.2), axis=Z),
            Screw("thread", "rotor", "carriage", (0, 0, 0.2), axis=Z, lead=lead),
        ],
        {"tool": Marker("carriage", (0, 0, 0.2))},
        keep=["rotor.rz"],
    )


def test_screw_driven_carriage_has_effective_mass_m_plus_J_times_2pi_over_p_squared():
    J, lead, m, k = 2e-3, 0.01, 50.0, 1e7
    s = _screw_carriage(J, lead, m, k).linearize()
    assert s.dofs == ("rotor.rz",)
    m_eff = m + J * (2 * np.pi / lead) ** 2
    assert_allclose(modes(s).freq_hz, [np.sqrt(k / m_eff) / (2 * np.pi)], rtol=1e-10)
    # right-hand thread: turning the screw by +1 rad about +z moves the (non-turning) nut by −lead/2π
    assert_allclose(s.point("tool").row("w"), [-lead / (2 * np.pi)], rtol=1e-12)


def test_equations_of_motion_eq12_agree_with_the_reduced_model():
    a = _screw_carriage()
    eq = a.equations()
    s = a.linearize()
    assert eq.J.shape == (11, 12) and eq.redundant == ()
    assert_allclose(eq.p2(), np.zeros(11), atol=0.0)
    Q = eq.generalized_force({"tool.w": 50.0})
    qdd, lam = eq.accelerations(np.zeros(12), np.zeros(12), Q)
    assert_allclose(eq.J @ qdd, 0.0, atol=1e-12)
    P = s.point("tool").matrix
    reduced = P @ np.linalg.solve(s.M, P.T @ [0.0, 0.0, 50.0])
    assert_allclose(eq.points["tool"] @ qdd, reduced, rtol=1e-10)


def test_redundant_constraints_are_detected_and_named():
    body = RigidBody("table", 10.0, (0.5, 0, 0), 0.1 * np.eye(3))
    a = Assembly(
        [body],
        [SpringDamper("k", "frame", "table", (0.5, 0, 0), X, 1e6)],
        [
            Prismatic("rail1", "frame", "table", (0, 0, 0), axis=X),
            Prismatic("rail2", "frame", "table", (1, 0.3, 0), axis=X),
        ],
    )
    summary = a.summary()
    assert summary.redundant == ("rail2.u_perp1", "rail2.u_perp2", "rail2.rx", "rail2.ry", "rail2.rz")
    assert summary.n_constraints == 10 and summary.n_dof == 1
    assert "redundant constraints: rail2.u_perp1" in summary.format()
    assert_allclose(summary.lowest_freq_hz, [np.sqrt(1e6 / 10.0) / (2 * np.pi)], rtol=1e-10)
    # eq. 12 stays solvable: the redundant rows are left out, their multipliers are zero
    eq = a.equations()
    qdd, lam = eq.accelerations(np.zeros(6), np.zeros(6), np.array([1.0, 0, 0, 0, 0, 0]))
    assert_allclose(qdd[0], 1.0 / 10.0, rtol=1e-12)
    assert_allclose(lam[5:], 0.0, atol=0.0)


def _spatial_model():
    """Two rigid bodies and a flexible beam with off-axis springs, a bushing and a torsion spring."""
    steel = Material.steel()
    fe = beam_mesh((0, 0, 0), (0.4, 0, 0), 6, Section.solid_circle(0.04, nu=steel.nu), steel)
    arm = FlexibleBody.from_model("arm", fe, [1, 7], 3, zeta=0.05, pose=Pose((0.1, 0.2, 0.0), np.eye(3)))
    base = RigidBody("base", 20.0, (0.0, 0.1, 0.0), np.diag([0.3, 0.4, 0.5]))
    head = RigidBody("head", 5.0, (0.55, 0.25, 0.05), np.diag([0.02, 0.03, 0.04]))
    K6 = np.diag([2e7, 3e7, 4e7, 1e4, 2e4, 3e4])
    connectors = [
        Bushing("mount", "frame", "base", (0.0, 0.0, 0.0), K6, 1e-5 * K6),
        SpringDamper("tie", "frame", "base", (0.2, 0.1, 0.1), (1.0, 2.0, 0.5), 5e6, d_per_k=2.5e-6),
        TorsionSpring("twist", "base", "head", (0.5, 0.2, 0.0), (0.0, 0.3, 1.0), 3e3),
        SpringDamper("prop", "frame", "head", (0.6, 0.3, 0.1), (0.2, 1.0, 1.0), 4e6),
        Bushing("wrist", "arm", "head", (0.5, 0.2, 0.0), np.diag([1e7, 1e7, 1e7, 1e4, 1e4, 1e4])),
    ]
    joints = [Rigid("clamp", "base", "arm", (0.1, 0.2, 0.0))]
    return Assembly([base, arm, head], connectors, joints, {"tool": Marker("head", (0.6, 0.25, 0.05))})


def test_natural_frequencies_do_not_change_when_the_model_is_moved_or_rotated():
    model = _spatial_model()
    reference = modes(model.linearize())
    R = Rotation.from_euler("xyz", [30.0, -50.0, 75.0], degrees=True).as_matrix()
    moved = modes(model.moved(R, (1.5, -2.0, 0.7)).linearize())
    assert len(reference) > 20
    assert_allclose(moved.freq_hz, reference.freq_hz, rtol=1e-8)
    assert_allclose(moved.zeta, reference.zeta, rtol=1e-6, atol=1e-12)


def test_a_free_floating_model_reports_its_rigid_body_modes():
    m1, m2, k = 3.0, 1.0, 1e6
    a = Assembly(
        [RigidBody("a", m1, (0, 0, 0), 0.01 * np.eye(3)), RigidBody("b", m2, (0.5, 0, 0), 0.01 * np.eye(3))],
        [SpringDamper("k", "a", "b", (0, 0, 0), X, k, position_b=(0.5, 0, 0))],
    )
    result = modes(a.linearize())
    assert result.n_rigid_body == 2 * 11  # 11 free motions, each a double zero root
    assert not result.stable
    assert_allclose(result.freq_hz, [np.sqrt(k * (m1 + m2) / (m1 * m2)) / (2 * np.pi)], rtol=1e-8)
    assert a.summary().n_rigid_body == 22


def test_flexible_cantilever_with_tip_mass_matches_the_full_fe_model():
    steel = Material.steel()
    fe = beam_mesh((0, 0, 0), (0.6, 0, 0), 12, Section.solid_circle(0.03, nu=steel.nu), steel)
    m_tip = 2.0
    arm = FlexibleBody.from_model("arm", fe, [1, 13], 8)
    tip = RigidBody("tip", m_tip, (0.6, 0, 0), 1e-9 * np.eye(3) + 1e-6 * np.eye(3))
    a = Assembly(
        [arm, tip], joints=[Rigid("root", "frame", "arm", (0, 0, 0)), Rigid("weld", "arm", "tip", (0.6, 0, 0))]
    )
    got = modes(a.linearize()).freq_hz[:4]
    M, K = fe.dense()
    M = M.copy()
    tip_rows = fe.node_dofs(13)
    M[np.ix_(tip_rows, tip_rows)] += np.diag([m_tip] * 3 + [1e-9 + 1e-6] * 3)
    free = [i for i in range(fe.n_dof) if i not in fe.node_dofs(1)]
    full = np.sqrt(linalg.eigh(K[np.ix_(free, free)], M[np.ix_(free, free)], eigvals_only=True)[:4]) / (2 * np.pi)
    assert_allclose(got, full, rtol=1e-3)


@pytest.mark.parametrize(
    ("build", "match"),
    [
        (
            lambda: Assembly(
                [RigidBody("a", 1.0, (0, 0, 0), SMALL)], [SpringDamper("k", "frame", "ghost", (0, 0, 0), X, 1.0)]
            ),
            "connector 'k' body_b: unknown body 'ghost'",
        ),
        (
            lambda: Assembly([RigidBody("a", 1.0, (0, 0, 0), SMALL)], points={"tool": Marker("nowhere", (0, 0, 0))}),
            "point 'tool': on unknown body 'nowhere'",
        ),
        (
            lambda: Assembly([RigidBody("a", 1.0, (0, 0, 0), SMALL)], points={"tool": Marker("frame", (0, 0, 0))}),
            "point 'tool': on unknown body 'frame'",
        ),
        (lambda: Rigid("weld", "a", "a", (0, 0, 0)), "joint 'weld': body_a and body_b are both 'a'"),
        (lambda: SpringDamper("k", "a", "a", (0, 0, 0), X, 1.0), "connector 'k': body_a and body_b are both 'a'"),
        (
            lambda: Assembly([RigidBody("a", 1.0, (0, 0, 0), SMALL), RigidBody("a", 2.0, (0, 0, 0), SMALL)]),
            "body 'a': the name is used twice",
        ),
        (
            lambda: Assembly([RigidBody("a", 1.0, (0, 0, 0), SMALL)], keep=["a.q"]),
            r"keep: unknown coordinate\(s\) \['a.q'\]",
        ),
        (lambda: Screw("s", "a", "b", (0, 0, 0), axis=Z, lead=0.0), "joint 's' lead: expected a non-zero lead"),
        (
            lambda: SpringDamper("k", "a", "b", (0, 0, 0), (0, 0, 0), 1.0),
            "connector 'k' direction: expected a non-zero",
        ),
        (lambda: SpringDamper("k", "a", "b", (0, 0, 0), X, -5.0), "connector 'k' k: expected a number >= 0"),
        (lambda: SpringDamper("k", "a", "b", (0, 0, 0), X, 5.0, d=1.0, d_per_k=1e-6), "not both"),
    ],
)
def test_bad_assemblies_are_refused_with_a_clear_error(build, match):
    with pytest.raises(ModelError, match=match):
        build()


def test_a_kept_coordinate_that_the_joints_fix_is_reported():
    a = Assembly(
        [RigidBody("a", 1.0, (0, 0, 0), SMALL)],
        [SpringDamper("k", "frame", "a", (0, 0, 0), X, 1e4)],
        [Prismatic("guide", "frame", "a", (0, 0, 0), axis=X)],
        keep=["a.rz"],
    )
    with pytest.warns(UserWarning, match=r"\['a.rz'\] asked to be kept are fixed"):
        assert a.linearize().dofs == ("a.x",)


def test_a_fully_fixed_model_is_refused():
    a = Assembly([RigidBody("a", 1.0, (0, 0, 0), SMALL)], joints=[Rigid("weld", "frame", "a", (0, 0, 0))])
    with pytest.raises(ModelError, match="leave no degree of freedom"):
        a.linearize()


def test_a_large_assembly_is_assembled_and_reduced_sparse(monkeypatch):
    # 40 equal masses in a fixed–free chain along x (240 coordinates: above SPARSE_MIN_COORDINATES,
    # lowered from 1000 to 100 to keep the test fast): ω_j = 2 √(k/m) sin((2j − 1)π / (2(2n + 1))).
    from chatterlab.mechanics import assembly as assembly_module

    monkeypatch.setattr(assembly_module, "SPARSE_MIN_COORDINATES", 100)
    n, m, k, c = 40, 2.0, 1e7, 30.0
    bodies = [RigidBody(f"b{i}", m, (0.01 * i, 0, 0), SMALL) for i in range(n)]
    springs = [
        SpringDamper(f"k{i}", "frame" if i == 0 else f"b{i - 1}", f"b{i}", (0.01 * i, 0, 0), X, k, d=c)
        for i in range(n)
    ]
    guides = [Prismatic(f"g{i}", "frame", f"b{i}", (0.01 * i, 0, 0), axis=X) for i in range(n)]
    chain = Assembly(bodies, springs, guides, {"tool": Marker(f"b{n - 1}", (0.01 * (n - 1), 0, 0))})
    assert len(chain.coordinates) > assembly_module.SPARSE_MIN_COORDINATES
    structure = chain.linearize()
    assert structure.is_sparse and structure.n_dof == n
    j = np.arange(1, 11)
    expected = 2 * np.sqrt(k / m) * np.sin((2 * j - 1) * np.pi / (2 * (2 * n + 1))) / (2 * np.pi)
    assert_allclose(modes(structure, method="dense").freq_hz[:10], expected, rtol=1e-9)
    dense = chain._reduce(chain.equations(sparse=False))  # the dense path of small assemblies
    assert not dense.is_sparse and dense.dofs == structure.dofs
    for name in ("M", "D", "K"):
        expected_matrix = getattr(dense, name)
        assert_allclose(
            getattr(structure, name).toarray(), expected_matrix, rtol=1e-12, atol=1e-12 * np.abs(expected_matrix).max()
        )
    assert_allclose(structure.points["tool"].matrix, dense.points["tool"].matrix, rtol=1e-12, atol=1e-15)
