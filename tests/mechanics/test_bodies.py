"""Rigid and flexible bodies: mass matrices, point kinematics, validation."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from chatterlab.errors import ModelError
from chatterlab.fe import Material, Section, beam_mesh, craig_bampton
from chatterlab.mechanics import FlexibleBody, Pose, RigidBody
from chatterlab.mechanics._kinematics import rotation_with_z


def test_mass_matrix_about_an_offset_reference_point_is_huygens_steiner():
    # A body with its centre of mass 0.2 m along x from the reference point: the rotational
    # inertia about z at the reference point is I_zz + m·0.2², and a rotation rz moves the
    # centre of mass by 0.2 m in y (coupling term m·0.2).
    m, I = 3.0, np.diag([0.01, 0.02, 0.03])
    body = RigidBody("b", m, (0.2, 0.0, 0.0), I, Pose((0.0, 0.0, 0.0), np.eye(3)))
    M, D, K = body.matrices()
    assert_allclose(M[5, 5], 0.03 + m * 0.2**2, rtol=1e-12)
    assert_allclose(M[4, 4], 0.02 + m * 0.2**2, rtol=1e-12)
    assert_allclose(M[3, 3], 0.01, rtol=1e-12)
    assert_allclose(M[1, 5], m * 0.2, rtol=1e-12)
    assert_allclose(M[2, 4], -m * 0.2, rtol=1e-12)
    assert_allclose(M[:3, :3], m * np.eye(3), rtol=1e-12)
    assert not D.any() and not K.any()


def test_point_kinematics_is_u_ref_plus_theta_cross_r_in_body_axes():
    R = rotation_with_z(np.array([1.0, 0.0, 0.0]))
    body = RigidBody("b", 1.0, (0.0, 0.0, 0.0), 1e-3 * np.eye(3), Pose((0.0, 0.0, 0.0), R))
    q = np.array([1e-3, -2e-3, 3e-3, 1e-4, 2e-4, -3e-4])
    point = np.array([0.1, 0.2, -0.3])
    moved = body.attachment(point) @ q
    u_world, theta_world = R @ q[:3], R @ q[3:]
    assert_allclose(moved[:3], u_world + np.cross(theta_world, point), rtol=1e-12)
    assert_allclose(moved[3:], theta_world, rtol=1e-12)


@pytest.mark.parametrize(
    ("mass", "inertia", "match"),
    [
        (-1.0, np.eye(3), "mass: expected a number > 0"),
        (1.0, np.diag([1.0, 1.0, -1.0]), "inertia: must be positive definite"),
        (1.0, np.diag([1.0, 1.0, 3.0]), "triangle inequality"),
        (1.0, [[1.0, 0.5, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]], "inertia: not symmetric"),
        (1.0, np.eye(2), r"expected shape \(3, 3\)"),
    ],
)
def test_non_physical_bodies_are_refused(mass, inertia, match):
    with pytest.raises(ModelError, match=match):
        RigidBody("b", mass, (0.0, 0.0, 0.0), inertia)


def test_bad_pose_and_reserved_name_are_refused():
    with pytest.raises(ModelError, match="pose rotation: expected an orthonormal"):
        Pose((0, 0, 0), np.diag([1.0, 1.0, -1.0]))
    with pytest.raises(ModelError, match="reserved for the ground"):
        RigidBody("frame", 1.0, (0, 0, 0), np.eye(3))


def _reduced_beam(n_modes=4):
    steel = Material.steel()
    model = beam_mesh((0, 0, 0), (0.5, 0, 0), 10, Section.solid_circle(0.03, nu=steel.nu), steel)
    return model, craig_bampton(model, [1, 11], n_modes)


def test_flexible_body_coordinates_damping_and_mass():
    model, red = _reduced_beam()
    body = FlexibleBody("arm", red, nodes=dict(model.nodes), zeta=0.1)
    assert body.coordinates[:2] == ("n1.ux", "n1.uy")
    assert body.coordinates[-1] == "mode4"
    _, D, _ = body.matrices()
    omega = 2 * np.pi * red.fixed_interface_freq_hz
    assert_allclose(np.diag(D)[12:], 2 * 0.1 * omega, rtol=1e-12)
    assert_allclose(D[:12, :12], 0.0, atol=0.0)
    steel = Material.steel()
    assert_allclose(body.mass, steel.rho * np.pi * 0.015**2 * 0.5, rtol=1e-9)


def test_flexible_body_attaches_only_at_interface_nodes():
    model, red = _reduced_beam()
    body = FlexibleBody("arm", red, nodes=dict(model.nodes), pose=Pose((1.0, 0.0, 0.0), np.eye(3)))
    a = body.attachment((1.5, 0.0, 0.0))
    assert a.shape == (6, len(body.coordinates))
    assert_allclose(a[:, 6:12], np.eye(6), atol=0.0)
    with pytest.raises(ModelError, match="not at an interface node .* nearest is node 11"):
        body.attachment((1.3, 0.0, 0.0))
    with pytest.raises(ModelError, match="nodes: the interface node coordinates are required"):
        FlexibleBody("arm", red)
    with pytest.raises(ModelError, match="no coordinates for interface node 11"):
        FlexibleBody("arm", red, nodes={1: (0, 0, 0)})
    with pytest.raises(ModelError, match="zeta: modal damping ratios must be >= 0"):
        FlexibleBody("arm", red, nodes=dict(model.nodes), zeta=-0.1)


def test_body_mode_damping_gives_every_elastic_mode_of_a_free_body_its_ratio():
    from chatterlab.dynamics import modes
    from chatterlab.mechanics import Assembly

    model, red = _reduced_beam(n_modes=6)
    free = FlexibleBody("arm", red, nodes=dict(model.nodes), zeta=0.03, damping="body_modes")
    result = modes(Assembly([free]).linearize())
    assert result.n_rigid_body == 12  # six free motions, double zero roots
    assert_allclose(result.zeta, 0.03, rtol=1e-6)
    # fixed-interface damping leaves the interface-dominated free-free modes nearly undamped
    fixed = modes(Assembly([FlexibleBody("arm", red, nodes=dict(model.nodes), zeta=0.03)]).linearize())
    assert fixed.zeta.min() < 0.01
    with pytest.raises(ModelError, match="damping: expected 'fixed_interface' or 'body_modes'"):
        FlexibleBody("arm", red, nodes=dict(model.nodes), damping="rayleigh")
    with pytest.raises(ModelError, match="zeta: expected one ratio or 6"):
        FlexibleBody("arm", red, nodes=dict(model.nodes), zeta=[0.1, 0.2])
