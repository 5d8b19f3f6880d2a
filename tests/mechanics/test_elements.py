"""Machine elements against the paper: ball screw (Table I) and dovetail slide (eq. 25, Table III)."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from chatterlab.dynamics import modes
from chatterlab.errors import ModelError
from chatterlab.mechanics import (
    PAPER_DELTA,
    Assembly,
    BallScrew,
    DovetailSlide,
    GuideSurface,
    Marker,
    Prismatic,
    RigidBody,
    TorsionSpring,
    squeeze_film_delta,
)

Z = (0.0, 0.0, 1.0)


@pytest.mark.parametrize(
    ("nut_distance", "k_axial", "k_torsion"),
    [(0.125, 688e6, 17620.0), (0.140, 614e6, 15730.0)],  # Table I, U and W axis
)
def test_ball_screw_stiffness_reproduces_table_I(nut_distance, k_axial, k_torsion):
    screw = BallScrew("u", "slide", support=(0, 0, 0), axis=Z, nut_distance=nut_distance, rotor_inertia=1e-3)
    # Table I is printed to 3-4 significant figures
    assert_allclose(screw.screw_axial_stiffness, k_axial, rtol=1e-3)
    assert_allclose(screw.screw_torsional_stiffness, k_torsion, rtol=2e-4)
    # the implied steel core: E·A/l with E = 210 GPa → d = 22.8 mm
    area = screw.axial_rigidity / 210e9
    assert_allclose(np.sqrt(4 * area / np.pi), 0.02283, rtol=1e-3)
    # ... whose polar moment J_p = A²/2π needs G = 82.5 GPa for G·J_p (steel, ν ≈ 0.27)
    assert_allclose(screw.torsional_rigidity / (area**2 / (2 * np.pi)), 82.5e9, rtol=1e-3)


def _carriage_on_screw(hold=1e4, **kwargs):
    carriage = RigidBody("carriage", 40.0, (0, 0, 0.125), 0.2 * np.eye(3))
    screw = BallScrew("u", "carriage", support=(0, 0, 0), axis=Z, nut_distance=0.125, rotor_inertia=1.2e-3, **kwargs)
    return screw, Assembly(
        [carriage],
        [TorsionSpring("position_loop", "frame", "u.rotor", (0, 0, 0), Z, hold)],
        [Prismatic("guide", "frame", "carriage", (0, 0, 0.125), axis=Z)],
        {"tool": Marker("carriage", (0, 0, 0.125))},
        elements=[screw],
    )


def test_ball_screw_axial_compliance_is_the_series_of_its_springs():
    hold = 1e4  # N·m/rad holding the rotor (a stand-in for the position loop)
    screw, assembly = _carriage_on_screw(hold)
    s = assembly.linearize()
    assert "u.rotor.rz" in s.dofs and screw.rotor_dof == "u.rotor.rz"
    P = s.point("tool").row("w")
    compliance = P @ np.linalg.solve(s.K, P)
    h = 0.005 / (2 * np.pi)  # lead 5 mm (assumed default)
    expected = 1 / 450e6 + 1 / 688e6 + 1 / 410e6 + h**2 * (1 / 825.0 + 1 / 17620.0 + 1 / hold)
    assert_allclose(compliance, expected, rtol=1e-9)


def test_positive_rotor_angle_drives_the_carriage_forward_by_lead_over_2pi():
    _, assembly = _carriage_on_screw(
        hold=0.0,
        support_stiffness=1e15,
        nut_stiffness=1e15,
        axial_rigidity=1e15,
        torsional_rigidity=1e12,
        coupling_stiffness=1e12,
        screw_mass=0.4,
    )
    s = assembly.linearize()
    # a slow rotor turn is the rigid-body mode: in it the tool moves lead/2π per rotor radian
    result = modes(s)
    lam, vec = np.linalg.eig(np.linalg.solve(s.M, s.K))
    rigid = vec[:, np.argmin(np.abs(lam))].real
    ratio = (s.point("tool").row("w") @ rigid) / rigid[s.dofs.index("u.rotor.rz")]
    assert result.n_rigid_body == 2
    assert_allclose(ratio, 0.005 / (2 * np.pi), rtol=1e-6)


def test_ball_screw_damping_is_stiffness_proportional_as_in_the_paper():
    screw, _ = _carriage_on_screw()
    _, connectors, _ = screw.parts()
    by_name = {c.name: c for c in connectors}
    assert_allclose(by_name["u.support"].d, 2.5e-6 * 450e6, rtol=1e-12)
    assert_allclose(by_name["u.coupling"].d, 2.5e-3 * 825.0, rtol=1e-12)
    assert_allclose(by_name["u.screw_torsion"].d, 2.5e-3 * 17620.0, rtol=1e-3)


def test_ball_screw_without_position_loop_has_the_drive_rigid_body_mode():
    _, assembly = _carriage_on_screw(hold=0.0)
    result = modes(assembly.linearize())
    assert result.n_rigid_body == 2  # the rotor turns freely until a drive holds it


@pytest.mark.parametrize(
    ("length_mm", "width_mm", "b_table"),
    [(260, 35.29, 3.8), (260, 19.03, 2.1), (304, 40.30, 5.1), (304, 23.54, 3.0)],  # Table III, ×1e7 N·s/m
)
def test_dovetail_damper_coefficient_reproduces_table_III(length_mm, width_mm, b_table):
    surface = GuideSurface("h", (0, 0, 0), Z, length_mm / 1000, width_mm / 1000)
    slide = DovetailSlide("u", "slide", "frame", (1, 0, 0), [surface])
    b = slide.damper_coefficient(surface)
    assert_allclose(np.round(b / 1e7, 1), b_table, rtol=0, atol=1e-12)  # two significant figures
    assert_allclose(b, PAPER_DELTA * length_mm * width_mm * 1e-6 / 12, rtol=1e-12)


def _dovetail(contact_stiffness=None):
    s60, c60 = np.sin(np.radians(60)), np.cos(np.radians(60))
    surfaces = [
        GuideSurface("h_left", (0, -0.08, 0), Z, 0.26, 0.03529),
        GuideSurface("h_right", (0, 0.08, 0), Z, 0.26, 0.03529),
        GuideSurface("s_left", (0, -0.05, -0.01), (0, s60, -c60), 0.26, 0.01903),
        GuideSurface("s_right", (0, 0.05, -0.01), (0, -s60, -c60), 0.26, 0.01903),
    ]
    return surfaces, DovetailSlide("u", "slide", "frame", (1, 0, 0), surfaces, contact_stiffness=contact_stiffness)


def test_dovetail_places_six_dampers_per_surface_and_sums_their_damping():
    surfaces, dovetail = _dovetail(contact_stiffness=2e8)
    _, connectors, _ = dovetail.parts()
    assert len(connectors) == 24  # 4 functional surfaces × 6, as in the paper
    pts = surfaces[0].points(np.array([1.0, 0.0, 0.0]))
    assert_allclose(np.sort(np.unique(pts[:, 0])), [-0.26 / 3, 0.0, 0.26 / 3], atol=1e-15)
    assert_allclose(np.sort(np.unique(pts[:, 1])), [-0.08 - 0.03529 / 4, -0.08 + 0.03529 / 4], atol=1e-15)
    slide = RigidBody("slide", 30.0, (0, 0, 0.02), 0.3 * np.eye(3))
    s = Assembly([slide], joints=[], elements=[dovetail]).linearize()
    iz = s.dofs.index("slide.z")
    b_h, b_s = (dovetail.damper_coefficient(surfaces[k]) for k in (0, 2))
    c60 = np.cos(np.radians(60))
    assert_allclose(s.D[iz, iz], 12 * b_h + 12 * b_s * c60**2, rtol=1e-12)
    assert_allclose(s.K[iz, iz], 12 * 2e8 + 12 * 2e8 * c60**2, rtol=1e-12)
    assert_allclose(s.D[0, 0], 0.0, atol=1e-6)  # no damping along the motion


def test_symmetric_dovetail_builds_the_four_surfaces_of_the_cross_section():
    dovetail = DovetailSlide.symmetric(
        "w",
        "slide",
        "frame",
        centre=(0, 0, 0.1),
        axis=(0, 0, 1),
        up=(1, 0, 0),
        length=0.304,
        horizontal_width=0.0403,
        inclined_width=0.02354,
        horizontal_offset=0.09,
        inclined_offset=0.06,
        inclined_height=-0.01,
        flank_angle_deg=60.0,
    )
    by_label = {s.label: s for s in dovetail.surfaces}
    assert sorted(by_label) == ["h_left", "h_right", "s_left", "s_right"]
    assert_allclose(by_label["h_right"].centre, [0.0, -0.09, 0.1], atol=1e-15)  # lat = up × axis = −y
    assert_allclose(by_label["s_left"].normal, [0.5, -np.sqrt(3) / 2, 0.0], atol=1e-15)
    assert_allclose(by_label["s_right"].centre, [-0.01, -0.06, 0.1], atol=1e-15)
    assert_allclose([dovetail.damper_coefficient(s) / 1e7 for s in dovetail.surfaces], [5.1, 5.1, 3.0, 3.0], atol=0.05)
    with pytest.raises(ModelError, match="up: must not be parallel to the axis"):
        DovetailSlide.symmetric(
            "w",
            "slide",
            "frame",
            centre=(0, 0, 0),
            axis=Z,
            up=Z,
            length=0.3,
            horizontal_width=0.04,
            inclined_width=0.02,
            horizontal_offset=0.1,
            inclined_offset=0.05,
        )


def test_squeeze_film_formula_and_the_paper_delta():
    # μ W²/h³ with μ = 0.25 Pa·s, h = 10 µm: the paper's 5e10 needs W = √2·10 mm
    assert_allclose(squeeze_film_delta(0.25, 10e-6, np.sqrt(2) * 0.01), 5e10, rtol=1e-12)
    with pytest.raises(ModelError, match="clearance: expected a number > 0"):
        squeeze_film_delta(0.25, 0.0, 0.01)


def test_bad_elements_are_refused():
    with pytest.raises(ModelError, match="nut_distance: expected a number > 0"):
        BallScrew("u", "slide", support=(0, 0, 0), axis=Z, nut_distance=-0.1, rotor_inertia=1e-3)
    with pytest.raises(ModelError, match="lead: expected a non-zero lead"):
        BallScrew("u", "slide", support=(0, 0, 0), axis=Z, nut_distance=0.1, rotor_inertia=1e-3, lead=0.0)
    with pytest.raises(ModelError, match="not perpendicular to the axis"):
        DovetailSlide("u", "slide", "frame", (1, 0, 0), [GuideSurface("h", (0, 0, 0), (1, 0, 1), 0.2, 0.03)])
    with pytest.raises(ModelError, match="slide and guide are both"):
        DovetailSlide("u", "frame", "frame", (1, 0, 0), [GuideSurface("h", (0, 0, 0), Z, 0.2, 0.03)])
