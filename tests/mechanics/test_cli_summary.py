"""``chatterlab summary --model FILE`` on the documented worked example."""

import json
import re
from pathlib import Path

from chatterlab.cli import main

DOC = Path(__file__).parents[2] / "docs" / "mechanics.md"


def _write_example(folder: Path) -> Path:
    block = re.search(r"```toml\n(.*?)```", DOC.read_text(encoding="utf-8"), re.S).group(1)
    path = folder / "carriage.toml"
    path.write_text(block, encoding="utf-8")
    return path


def test_summary_prints_bodies_elements_dofs_constraints_mass_and_modes(tmp_path, capsys):
    path = _write_example(tmp_path)
    out_json = tmp_path / "summary.json"
    assert main(["summary", "--model", str(path), "--json", str(out_json)]) == 0
    text = capsys.readouterr().out
    assert "w_screw.rotor            rigid" in text
    assert "holder                   flexible" in text
    assert "12 interface DOFs (nodes 1, 5 × 6) + 4 fixed-interface modes" in text
    assert "w_guide                  DovetailSlide" in text
    assert "redundant constraints: none" in text
    assert re.search(r"DOF i = r - s = 21\n", text)
    data = json.loads(out_json.read_text())
    assert data["dof"] == 21 and data["coordinates"] == 46 and data["rigid_body_roots"] == 2
    assert len(data["lowest_freq_hz"]) == 6 and data["drives"] == 0


def test_summary_of_a_bad_model_exits_2_with_one_line(tmp_path, capsys):
    path = _write_example(tmp_path)
    path.write_text(path.read_text().replace("mass = 40.0", "mass = -40.0"))
    assert main(["summary", "--model", str(path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "mass: expected a number > 0 kg, got -40.0" in err[0]


def test_modes_frf_and_lobes_commands_accept_assembly_models(tmp_path, capsys):
    path = _write_example(tmp_path)
    assert main(["modes", "--model", str(path), "--count", "3"]) == 0
    assert "rigid-body roots: 2" in capsys.readouterr().out
    out = tmp_path / "tool.csv"
    assert (
        main(
            [
                "frf",
                "--model",
                str(path),
                "--freq-hz",
                "100:2000:50",
                "--out",
                str(out),
                "--output",
                "tool.u",
                "--input",
                "tool.u",
            ]
        )
        == 0
    )
    assert out.exists()
    lobes_json = tmp_path / "lobes.json"
    assert (
        main(
            [
                "lobes",
                "--model",
                str(path),
                "--point",
                "tool",
                "--speed-rpm",
                "2000:3000",
                "--speed-points",
                "40",
                "--json",
                str(lobes_json),
            ]
        )
        == 0
    )
    data = json.loads(lobes_json.read_text())
    assert data["b_lim_min_m"] > 0


def test_summary_of_a_modal_model_lists_dofs_and_modes(tmp_path, capsys):
    path = tmp_path / "modal.toml"
    path.write_text(
        '[structure]\nkind = "modal"\ndirections = ["x", "y"]\n'
        "[[structure.modes]]\nfreq_hz = 100.0\nzeta = 0.02\nk = 1e7\ndirection = [1.0, 0.0]\n"
    )
    assert main(["summary", "--model", str(path)]) == 0
    text = capsys.readouterr().out
    assert "structure: 1 DOFs, points ['tool']" in text
    assert "lowest natural frequencies [Hz]: 100\n" in text
