"""The assembly schema of model files: the documented worked example and bad input."""

import copy
import re
import tomllib
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

from chatterlab.dynamics import modes
from chatterlab.errors import ConfigError
from chatterlab.fe import Material, Section, beam_mesh, write_npz
from chatterlab.mechanics import assembly_from_dict

DOC = Path(__file__).parents[2] / "docs" / "mechanics.md"


def _worked_example() -> dict:
    block = re.search(r"```toml\n(.*?)```", DOC.read_text(encoding="utf-8"), re.S).group(1)
    return tomllib.loads(block)


def _structure_table(data=None) -> dict:
    table = copy.deepcopy((data or _worked_example())["structure"])
    table.pop("point")
    return table


def test_worked_example_of_the_docs_builds_and_linearizes():
    assembly = assembly_from_dict(_structure_table(), where="carriage.toml: [structure]")
    structure = assembly.linearize()
    summary = assembly.summary()
    assert "w_screw.rotor.rz" in structure.dofs
    assert summary.redundant == ()
    assert [e for e in summary.elements] == [("w_screw", "BallScrew"), ("w_guide", "DovetailSlide")]
    steel_holder = 7850.0 * 0.025**2 * 0.15
    assert_allclose(summary.total_mass, 40.0 + steel_holder + 1.0 + 0.8 + 7850 * 86.0e6 / 210e9 * 0.125, rtol=1e-6)
    result = modes(structure)
    assert result.n_rigid_body == 2  # the carriage rolling on its screw, no drive yet
    assert structure.point("tool").directions == ("u", "v", "w")


def test_the_loader_accepts_the_worked_example():
    from chatterlab.io import model_from_dict

    model = model_from_dict(_worked_example(), source="carriage.toml")
    assert model.assembly is not None
    assert model.structure.n_dof == model.assembly.linearize().n_dof
    assert model.cut is not None


def test_flexible_body_from_an_npz_file_relative_to_the_model(tmp_path):
    steel = Material.steel()
    fe = beam_mesh((0, 0, 0), (0.3, 0, 0), 6, Section.solid_circle(0.03, nu=steel.nu), steel)
    write_npz(tmp_path / "arm.npz", fe)
    table = {
        "bodies": [
            {"name": "arm", "kind": "flexible", "npz": "arm.npz", "interface": [1, 7], "modes": 3, "zeta": 0.05}
        ],
        "joints": [{"type": "rigid", "name": "root", "body_a": "frame", "body_b": "arm", "position": [0, 0, 0]}],
        "points": {"tool": {"body": "arm", "position": [0.3, 0, 0]}},
    }
    structure = assembly_from_dict(table, where="[structure]", base_dir=tmp_path).linearize()
    # clamped at node 1: the reduced body is its 3 fixed-interface modes plus the tip node's DOFs
    assert structure.n_dof == 6 + 3
    first = modes(structure).freq_hz[0]
    # Euler–Bernoulli cantilever 1.875² √(EI/ρA)/(2π L²); shear and rotary inertia of the
    # Timoshenko elements lower it by about 0.5 % at L/d = 10
    EI, rhoA = steel.E * np.pi * 0.03**4 / 64, steel.rho * np.pi * 0.03**2 / 4
    euler_bernoulli = 1.8751**2 * np.sqrt(EI / rhoA) / (2 * np.pi * 0.3**2)
    assert_allclose(first, euler_bernoulli, rtol=1e-2)
    assert first < euler_bernoulli


def test_dovetail_from_its_cross_section_in_a_model_file():
    table = _structure_table()
    table["elements"][1] = {
        "type": "dovetail",
        "name": "w_guide",
        "slide": "carriage",
        "guide": "frame",
        "contact_stiffness": 2e8,
        "centre": [0.0, 0.0, 0.125],
        "axis": [0.0, 0.0, 1.0],
        "up": [1.0, 0.0, 0.0],
        "length": 0.26,
        "horizontal_width": 0.03529,
        "inclined_width": 0.01903,
        "horizontal_offset": 0.08,
        "inclined_offset": 0.05,
        "inclined_height": -0.01,
        "flank_angle_deg": 60.0,
    }
    explicit = assembly_from_dict(_structure_table()).linearize()
    symmetric = assembly_from_dict(table).linearize()
    # the documented example lists the same four surfaces explicitly (up to the left/right labels)
    assert_allclose(modes(symmetric).freq_hz, modes(explicit).freq_hz, rtol=1e-6)  # 0.8660254 ≈ √3/2
    table["elements"][1]["flank_angle_deg"] = 95.0
    with pytest.raises(ConfigError, match=r"elements\[1\] \('w_guide'\): .*flank_angle_deg: expected an angle"):
        assembly_from_dict(table)


def _with(change):
    table = _structure_table()
    change(table)
    return table


@pytest.mark.parametrize(
    ("change", "match"),
    [
        (
            lambda t: t["bodies"][0].update(mass=-40.0),
            r"bodies\[0\] \('carriage'\): body 'carriage' mass: expected a number > 0",
        ),
        (lambda t: t["bodies"][0].update(inertia=[1.0, 1.0, 3.0]), "triangle inequality"),
        (lambda t: t["bodies"][0].update(colour="red"), r"bodies\[0\] \('carriage'\): unknown key\(s\) \['colour'\]"),
        (
            lambda t: t["bodies"][0].update(kind="liquid"),
            r"bodies\[0\] \('carriage'\).kind: expected 'rigid' or 'flexible'",
        ),
        (lambda t: t["joints"][0].update(body_b="ghost"), "joint 'clamp' body_b: unknown body 'ghost'"),
        (lambda t: t["joints"][0].update(body_b="carriage"), "joint 'clamp': body_a and body_b are both 'carriage'"),
        (lambda t: t["joints"][0].update(type="weld"), r"joints\[0\] \('clamp'\).type: expected one of"),
        (lambda t: t["points"]["tool"].update(body="spindle"), "point 'tool': on unknown body 'spindle'"),
        (
            lambda t: t["points"]["tool"].update(position=[0.1, 0.0]),
            r"points.tool.position: expected an array of shape \(3,\)",
        ),
        (lambda t: t["elements"][0].pop("rotor_inertia"), r"elements\[0\] \('w_screw'\): .*rotor_inertia"),
        (lambda t: t["elements"][1]["surfaces"][0].update(width=-1.0), r"surfaces\[0\].*width: expected a number > 0"),
        (lambda t: t["bodies"][1].pop("beam"), "give exactly one FE source"),
        (lambda t: t.update(bodies=[]), "needs at least one"),
    ],
)
def test_bad_model_files_are_refused_naming_table_and_key(change, match):
    with pytest.raises(ConfigError, match=match):
        assembly_from_dict(_with(change), where="carriage.toml: [structure]")


def test_feed_drive_on_the_ball_screw_rotor_holds_the_carriage_with_a_linear_scale():
    # The drive package's convention: a positive rotor angle moves the slide along +axis.  A scale
    # loop on the carriage is then negative feedback (stable); a left-hand thread would invert it.
    from chatterlab.drive import PMSM, Cascade, FeedDrive, couple

    drive = FeedDrive(
        "W",
        PMSM.paper_table_iv(J=1.3e-3),
        Cascade.paper_table_iv(),
        rotor_dof="w_screw.rotor.rz",
        axis="carriage.z",
        lead_m=0.005,
        feedback="scale",
    )
    right_hand = modes(couple(assembly_from_dict(_structure_table()).linearize(), [drive]))
    assert right_hand.stable and right_hand.n_rigid_body == 0
    table = _structure_table()
    table["elements"][0]["lead"] = -0.005
    left_hand = modes(couple(assembly_from_dict(table).linearize(), [drive]))
    assert not left_hand.stable
