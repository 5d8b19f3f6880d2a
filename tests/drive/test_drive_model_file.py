"""[[drives]] tables: defaults (Table IV), overrides, errors, and a model file through chatterlab.io."""

import numpy as np
import pytest
from drive_axis import axis_matrices, model_toml
from numpy.testing import assert_allclose

from chatterlab.drive import PID, PMSM, Cascade, P, drives_from_dict
from chatterlab.errors import ConfigError

BASE = {"name": "U", "rotor_dof": "rotor.rz", "axis": "tool.u", "lead_m": 0.005}


def test_minimal_table_gives_table_iv():
    (drive,) = drives_from_dict([BASE], where="m.toml: [[drives]]")
    assert drive.motor == PMSM.paper_table_iv()
    assert drive.cascade == Cascade.paper_table_iv()
    assert (drive.feedback, drive.lead_m, drive.saturation_limits().current_a) == ("rotor", 0.005, None)


def test_overrides():
    table = dict(
        BASE,
        feedback="scale",
        scale_channel="slide.u",
        motor={"J": 2e-3, "R_s": 1.2},
        position={"kind": "PID", "K": 20.0, "T_i": 0.5, "T_d": 0.01},
        limits={"current_a": 20.0, "voltage_v": 300, "anti_windup": "back_calculation", "tracking_time_s": 0.01},
    )
    (drive,) = drives_from_dict([table])
    assert (drive.motor.J, drive.motor.R_s, drive.motor.L_s) == (2e-3, 1.2, 13.3e-3)
    assert drive.cascade.position == PID(20.0, 0.5, 0.01, 10.0)
    assert drive.position_channel == "slide.u"
    assert drive.saturation_limits().to_dict() == {
        "current_a": 20.0, "voltage_v": 300.0, "anti_windup": "back_calculation", "tracking_time_s": 0.01,
    }  # fmt: skip
    (torque,) = drives_from_dict([dict(BASE, speed={"kind": "open"}, position={"kind": "open"})])
    assert torque.cascade.reference_input == "current_ref"


@pytest.mark.parametrize(
    "change, match",
    [
        ({"lead_m": None}, r"\[\[drives\]\]\[0\]: missing key 'lead_m'"),
        ({"motor": {"R_s": -1.5}}, r"\[0\]: PMSM.R_s: expected a number > 0"),
        ({"motor": {"Rs": 1.5}}, r"\[0\].motor: unknown key 'Rs'"),
        ({"speed": {"kind": "PI", "K": 0.75, "T_i": 0.0}}, r"\[0\].speed: PI.T_i"),
        ({"speed": {"kind": "PI", "K": 0.75}}, r"\[0\].speed: missing key 'T_i'"),
        ({"position": {"kind": "P", "K": 5.0, "T_i": 1.0}}, "does not belong to a P controller"),
        ({"speed": {"kind": "open"}}, "outer loop"),
        ({"feedback": "laser"}, r"\[0\].feedback"),
        ({"lead_m": True}, r"\[0\].lead_m: expected a finite number"),
        ({"gear": 2}, "unknown key 'gear'"),
    ],
)
def test_bad_tables_name_the_key(change, match):
    table = dict(BASE, **change)
    table = {k: v for k, v in table.items() if v is not None}
    with pytest.raises(ConfigError, match=match):
        drives_from_dict([table], where="m.toml: [[drives]]")


def test_duplicate_names_are_refused():
    with pytest.raises(ConfigError, match=r"\[1\].name: 'U' is already"):
        drives_from_dict([BASE, BASE])


def test_model_file_round_trip_through_io(tmp_path):
    pytest.importorskip("chatterlab.io")
    from chatterlab.io import load_model

    model = load_model(model_toml(tmp_path / "axis.toml", '[drives.position]\nkind = "P"\nK = 8.0'))
    (drive,) = model.drives
    assert drive.cascade.position == P(8.0)
    coupled = model.system(with_drive=True)
    assert "U.position_ref" in coupled.inputs
    assert_allclose(model.system(with_drive=False).K, axis_matrices()[2], rtol=1e-15)
    assert np.all(np.isfinite(coupled.A))
