"""``chatterlab drive``: prints the loop table and stiffness, writes plots and JSON."""

import json

import pytest
from drive_axis import model_toml

from chatterlab.cli import main


def test_drive_command_prints_and_writes(tmp_path, capsys):
    pytest.importorskip("chatterlab.io")
    model = model_toml(tmp_path / "axis.toml")
    out = tmp_path / "plots"
    out.mkdir()
    code = main(["drive", "--model", str(model), "--out", str(out), "--json", str(tmp_path / "drive.json")])
    text = capsys.readouterr().out
    assert code == 0
    for word in ("current", "speed", "position", "bandwidth", "k DC"):
        assert word in text
    names = sorted(p.name for p in out.iterdir())
    assert "U_speed_bode.png" in names and "U_position_step.png" in names
    data = json.loads((tmp_path / "drive.json").read_text())
    assert [row["loop"] for row in data["loops"]] == ["current", "speed", "position"]
    assert data["static_stiffness"][0]["channel"] == "tool.u"


def test_drive_command_refuses_a_model_without_drives(tmp_path, capsys):
    pytest.importorskip("chatterlab.io")
    model = tmp_path / "bare.toml"
    model.write_text(
        '[structure]\nkind = "modal"\ndirections = ["u"]\n[[structure.modes]]\nfreq_hz = 100.0\nzeta = 0.05\nk = 1e7\n'
    )
    assert main(["drive", "--model", str(model)]) == 2
    assert "has no [[drives]]" in capsys.readouterr().err
