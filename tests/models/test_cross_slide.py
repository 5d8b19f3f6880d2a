"""The built-in cross slide: the paper's numbers verbatim, the calibration targets, the file round trip."""

import tomllib

import numpy as np
import pytest
from numpy.testing import assert_allclose

from chatterlab.dynamics import modes
from chatterlab.errors import ConfigError
from chatterlab.identification.updating import b_lim_min, pair_modes
from chatterlab.io import load_model, model_from_dict, model_to_toml
from chatterlab.mechanics import Assembly, FlexibleBody
from chatterlab.models import build_assembly, build_structure, cross_slide, load_data
from chatterlab.models.calibration import FITTED, _global_objective, b_lim_sensitivities, calibrate, record, targets
from chatterlab.models.cross_slide import DATA_FILE, dovetail_damping, entries, value
from chatterlab.paths import get_path, set_path


@pytest.fixture(scope="module")
def data():
    return load_data()


@pytest.fixture(scope="module")
def model(data):
    return cross_slide(data=data)


def _v(data, path):
    node = data
    for key in path.split("."):
        node = node[int(key)] if isinstance(node, list) else node[key]
    return node["value"]


TABLE_I = {
    "coupling_torsion": (825.0, 825.0),
    "support_axial": (450e6, 450e6),
    "nut_axial": (410e6, 410e6),
    "screw_axial": (688e6, 614e6),
    "screw_torsion": (17620.0, 15730.0),
}
TABLE_IV = {
    "pole_pairs": 3,
    "R_s": 1.5,
    "L_s": 13.3,
    "K_E": 0.4444,
    "K_T": 0.4054,
    "r_I": 0.8,
    "T_I": 0.004,
    "r_omega": 0.75,
    "T_omega": 0.05,
    "r_theta": 5.0,
}


def test_table_i_and_chapter_v_numbers_are_verbatim(data):
    for key, (u, w) in TABLE_I.items():
        assert _v(data, f"ball_screw.U.{key}") == u and _v(data, f"ball_screw.W.{key}") == w
    assert _v(data, "ball_screw.U.table_nut_distance") == 125.0 and _v(data, "ball_screw.W.table_nut_distance") == 140.0
    assert _v(data, "damping.axial_d_per_k") == 2.5e-6 and _v(data, "damping.torsion_d_per_k") == 2.5e-3
    assert _v(data, "cut.c0") == 2e9 and _v(data, "cut.beta_deg") == 22.5
    assert _v(data, "model.paper_dof_count") == 108


def test_table_ii_damping_ratios_are_verbatim(data):
    # Table II's second row damps two of the paper's four flexible bodies: the W slide and the U console.
    zeta = {b["paper_body"]: b["zeta"]["value"] for b in data["fe_bodies"]}
    assert zeta == {"W axis console": 10.0, "W axis slide": 25.0, "U axis console": 25.0, "U axis slide": 20.0}
    assert all(b["zeta"]["unit"] == "%" for b in data["fe_bodies"])


def test_table_iii_dovetails_and_eq_25(data):
    table = {
        ("U", "h"): (260, 35.29, 3.8),
        ("U", "s"): (260, 19.03, 2.1),
        ("W", "h"): (304, 40.30, 5.1),
        ("W", "s"): (304, 23.54, 3.0),
    }
    for (axis, area), (length, width, b_v) in table.items():
        a = data["dovetail"][axis][area]
        assert (a["length"]["value"], a["width"]["value"], a["b_v"]["value"]) == (length, width, b_v * 1e7)
        assert _v(data, f"dovetail.{axis}.delta") == 5e10 and _v(data, f"dovetail.{axis}.points_per_area") == 6
        # Eq. 25 reproduces Table III to its two significant digits.
        b = dovetail_damping(5e10, length * 1e-3, width * 1e-3)
        assert round(b / 1e7, 1) == b_v


def test_table_iv_drive_numbers_are_verbatim_and_used(data, model):
    for key, x in TABLE_IV.items():
        assert _v(data, f"drive.{key}") == x
    motor = model.drives[0].motor
    assert_allclose(
        [motor.R_s, motor.L_s, motor.K_E, motor.K_T, motor.p_p], [1.5, 13.3e-3, 0.4444, 0.4054, 3], rtol=1e-15
    )
    assert [d.name for d in model.drives] == ["U", "W"] and [d.axis for d in model.drives] == ["tool.u", "tool.w"]


def test_every_assumption_is_marked_and_justified(data):
    sources = {}
    for path, entry in entries(data):
        sources[path] = entry["source"]
        assert entry["source"].startswith(("paper", "assumed", "calibrated")), path
        if not entry["source"].startswith("paper"):
            assert entry.get("note"), f"{path}: an assumed value needs a one-line justification"
    for path, *_ in FITTED:
        entry_path = path.rsplit(".value", 1)[0]
        assert sources[entry_path] == "calibrated", entry_path
    cal = data["calibration"]
    assert {p["path"] for p in cal["parameters"]} == {path for path, *_ in FITTED}
    assert_allclose(cal["result"]["freq_hz"], [118.6, 160.0, 252.0], rtol=0.02)


def test_calibrated_model_meets_table_v(model):
    system = model.system(with_drive=True)
    tg = targets(model.data)
    m = modes(system)
    index = pair_modes(system, tg, point=model.point, mds=m)
    assert_allclose(m.freq_hz[index], [118.6, 160.0, 252.0], rtol=0.02)
    assert_allclose(100 * m.zeta[index], [1.4, 2.6, 2.6], atol=0.3)


def test_grooving_b_lim_min_is_within_10_percent_of_the_paper(model):
    # Fig. 9: 18.9 mm.  With the drives coupled (the paper's model) and with the rotors held.
    for system in (model.system(with_drive=True), model.locked):
        assert_allclose(b_lim_min(system, model.cuts["grooving"], point=model.point), 18.9e-3, rtol=0.10)


def test_stored_calibration_result_is_the_models(data, model):
    result = data["calibration"]["result"]
    b = b_lim_min(model.system(with_drive=True), model.cuts["grooving"], point=model.point)
    assert_allclose(1e3 * b, result["b_lim_min_grooving_mm"], rtol=1e-4)
    system = model.system(with_drive=True)
    m = modes(system)
    index = pair_modes(system, targets(data), point=model.point, mds=m)
    assert_allclose(m.freq_hz[index], result["freq_hz"], rtol=1e-5)
    assert_allclose(100 * m.zeta[index], result["damping"], rtol=1e-4)


def test_model_file_loads_and_round_trips(data, model, tmp_path):
    path = tmp_path / "cross_slide.toml"
    path.write_text(model_to_toml(dict(data)), encoding="utf-8")
    again = cross_slide(path=path)
    assert tomllib.loads(path.read_text(encoding="utf-8")) == data
    for name in ("M", "D", "K"):
        assert_allclose(getattr(again.structure, name), getattr(model.structure, name), rtol=0, atol=0)
    assert again.structure.dofs == model.structure.dofs


def test_dof_count_and_rotor_dofs(model):
    assert model.dof_count == model.locked.n_dof + 2
    assert "U_rotor.rz" in model.structure.dofs and "U_rotor.rz" not in model.locked.dofs
    assert model.body_counts["fe"] == 4


def test_built_with_chatterlab_mechanics(data, model):
    asm, counts = build_assembly(data)
    assert isinstance(asm, Assembly) and counts == dict(model.body_counts)
    again = asm.linearize()
    for name in ("M", "D", "K"):
        assert_allclose(getattr(again, name), getattr(model.structure, name), rtol=0, atol=0)
    summary = asm.summary(n_modes=1)
    assert summary.redundant == () and summary.n_dof == model.dof_count == 88
    fe = [b for b in asm.bodies if isinstance(b, FlexibleBody)]
    assert [b.name for b in fe] == ["W_console", "W_slide", "U_console", "U_slide"]
    for body, fe_data in zip(fe, data["fe_bodies"]):
        # Every FE DOF is kept: all nodes are interface nodes, no fixed-interface modes.
        assert body.reduction.n_dynamic == 0 and body.reduction.n_static == 6 * len(fe_data["nodes"]["value"])


def test_free_machine_moves_rigidly_without_strain(data):
    # Without its seating the machine floats: 6 rigid motions (+1 per free rotor: the slide follows its
    # screw), two zero roots each.  Links attached off the FE nodes through brackets must not strain.
    floating = set_path(data, {"seating.stiffness.value": 0.0})
    assert modes(build_structure(floating)).n_rigid_body == 2 * 8
    assert modes(build_structure(floating, rotors="locked")).n_rigid_body == 2 * 6


def test_nut_travel_softens_the_screw(data):
    # At twice the Table I nut distance the screw is half as stiff: the U feed mode drops.
    near = modes(build_structure(data, rotors="locked"))
    far = modes(build_structure(set_path(data, {"ball_screw.U.nut_distance.value": 250.0}), rotors="locked"))
    assert far.freq_hz[:6].sum() < near.freq_hz[:6].sum()


def test_bad_model_data_is_rejected(data):
    with pytest.raises(ConfigError, match="expected a table"):
        value(42.0, "seating.stiffness")
    with pytest.raises(ConfigError, match="rotors"):
        build_structure(data, rotors="spinning")
    with pytest.raises(ConfigError, match="not both"):
        cross_slide(path="x.toml", data=data)
    broken = {k: v for k, v in data.items() if k != "seating"}
    with pytest.raises(ConfigError, match=r"missing table \[seating\]"):
        cross_slide(data=broken)


def test_general_model_loader_reads_the_cross_slide_file(data, model, tmp_path):
    # `[model] format = "cross-slide"`: every `--model` command (lobes, modes, frf, summary …) reads it.
    path = tmp_path / DATA_FILE
    path.write_text(model_to_toml(dict(data)), encoding="utf-8")
    machine = load_model(path)
    for name in ("M", "D", "K"):
        assert_allclose(getattr(machine.structure, name), getattr(model.structure, name), rtol=0, atol=0)
    assert_allclose(machine.cut.force, model.cuts["grooving"].force, rtol=0, atol=0)
    assert [d.name for d in machine.drives] == ["U", "W"] and machine.assembly is not None
    heavier = machine.with_value("tool_holder.mass.value", 2 * data["tool_holder"]["mass"]["value"])
    assert heavier.structure.M.sum() > machine.structure.M.sum()
    turning = machine.with_value("cut.operation", "turning")
    assert_allclose(turning.cut.normal, [0.0, 0.0, 1.0])
    with pytest.raises(ConfigError, match=r"cross_slide.toml: \[cut\].operation: expected one of"):
        machine.with_value("cut.operation", "milling")
    with pytest.raises(ConfigError, match=r"x.toml: \[model\].format: expected 'cross-slide'"):
        model_from_dict(set_path(data, {"model.format": "lathe"}), source="x.toml")


def test_b_lim_sensitivity_to_c0_is_exactly_minus_one(data):
    # b_lim = −1/(2 C0 min Re G_y) (eq. 7): ∂ln b/∂ln C0 = −1 for every operation, whatever the model.
    (s,) = b_lim_sensitivities(data, paths=["cut.c0.value"])
    assert s.kind == "relative"
    assert_allclose([s.d["grooving"], s.d["turning"]], [-1.0, -1.0], rtol=1e-9)


def test_stored_sensitivities_are_those_of_the_stored_model(data):
    stored = data["calibration"]["sensitivity"]
    assert {row["kind"] for row in stored} <= {"relative", "per_10_mm"} and len(stored) >= 10
    top = stored[:2]
    fresh = b_lim_sensitivities(data, paths=[row["path"] for row in top])
    by_path = {s.path: s for s in fresh}
    for row in top:
        for op in ("grooving", "turning"):
            assert_allclose(by_path[row["path"]].d[op], row[op], rtol=0.02, atol=2e-3)


@pytest.mark.parametrize("w_end", ["lo", "hi"])
def test_u_screw_travels_with_the_u_console(data, w_end):
    # The U screw's support and nut sit on the U console, which the W axis carries.
    stroke = data["ball_screw"]["W"]["stroke"]["value"]
    varied = set_path(data, {"ball_screw.W.nut_distance.value": stroke[0] if w_end == "lo" else stroke[1]})
    shift_w = 1e-3 * (
        get_path(varied, "ball_screw.W.nut_distance.value") - get_path(varied, "ball_screw.W.table_nut_distance.value")
    )
    asm, _ = build_assembly(varied)
    bodies = {b.name: b for b in asm.bodies}
    console_w = value(varied["fe_bodies"][2]["nodes"], "nodes")[:, 2] + shift_w
    for part in ("U_rotor", "U_screw_drive_end", "U_screw_nut_end", "U_nut"):
        assert_allclose(bodies[part].com[2], console_w[0], rtol=0, atol=1e-12)


def test_unknown_units_and_malformed_entries_are_refused_naming_the_field(data, tmp_path):
    with pytest.raises(ConfigError, match=r"drive.rotor_inertia: unit 'kg·cm\^2' is not one of"):
        value({"value": 12.3, "unit": "kg·cm^2", "source": "assumed"}, "drive.rotor_inertia")
    bad = {
        "fe_bodies.1.elements.0.section.value": ([0.1], r"fe_bodies.1.elements.0.section: expected \[height, width\]"),
        "ball_screw.U.axis": ([1.0, 0.0], r"ball_screw.U.axis: expected a non-zero 3-vector"),
        "ball_screw.U.lead.value": (0.0, r"ball_screw.U: nut_distance, table_nut_distance and lead must be > 0"),
        "fe_bodies.0.elements.1.nodes": ([1, 7], r"fe_bodies.0.elements.1.nodes: expected two different node indices"),
    }
    for path, (new, message) in bad.items():
        broken = (
            set_path(data, {path: new})
            if not path.endswith("axis") and not path.endswith("nodes")
            else _replace(data, path, new)
        )
        file = tmp_path / "broken.toml"
        file.write_text(model_to_toml(broken), encoding="utf-8")
        with pytest.raises(ConfigError, match=f"^{str(file)}: {message}"):
            cross_slide(path=file)
        with pytest.raises(ConfigError, match=f"^{str(file)}: {message}"):
            load_model(file)
    missing = {k: v for k, v in data["tool_holder"].items() if k != "body"}
    with pytest.raises(ConfigError, match=r"^<data>: missing key 'body'"):
        cross_slide(data={**data, "tool_holder": missing})


def _replace(data, path, new):
    """A deep copy of ``data`` with the non-numeric entry at ``path`` replaced (set_path takes numbers only)."""
    import copy

    out = copy.deepcopy(dict(data))
    *head, last = path.split(".")
    node = out
    for key in head:
        node = node[int(key)] if isinstance(node, list) else node[key]
    node[last] = new
    return out


def test_calibration_objective_and_record_agree_with_the_stored_fit(data):
    # The global objective is small where the stored fit meets its targets; a short least-squares run
    # start from the stored values (its Jacobian, no step) keeps them and its record has one named residual per target.
    x = np.array([np.log(get_path(data, p)) if log else get_path(data, p) for p, _, _, log in FITTED])
    stored = data["calibration"]["result"]
    f, z = np.array(stored["freq_hz"]), np.array(stored["damping"])
    expected = (
        np.sum((5 * (f - [118.6, 160.0, 252.0]) / [118.6, 160.0, 252.0]) ** 2)
        + np.sum(((z - [1.4, 2.6, 2.6]) / [1.4, 2.6, 2.6]) ** 2)
        + np.log(stored["b_lim_min_grooving_mm"] / 18.9) ** 2
        + 0.25 * np.log(stored["b_lim_min_grooving_rotors_held_mm"] / 18.9) ** 2
    )
    assert_allclose(_global_objective(x, data), expected, rtol=1e-3)
    result = calibrate(data, with_b_lim=True, max_evaluations=1)
    rec = record(result, data, [])
    assert rec["residual_names"] == [
        "mode 1 f",
        "mode 1 zeta",
        "mode 2 f",
        "mode 2 zeta",
        "mode 3 f",
        "mode 3 zeta",
        "b_lim,min",
    ]
    assert_allclose(rec["result"]["freq_hz"], data["calibration"]["result"]["freq_hz"], rtol=1e-4)
    assert_allclose(
        rec["result"]["b_lim_min_grooving_mm"], data["calibration"]["result"]["b_lim_min_grooving_mm"], rtol=1e-3
    )
    assert all(len(p["d_residuals_d_ln_p"]) == 7 for p in rec["parameters"])
