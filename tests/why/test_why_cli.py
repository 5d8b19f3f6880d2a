"""``chatterlab why`` end to end: the cross slide, a user's assembly file, the JSON and figures, bad input."""

import json

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy import linalg

from chatterlab.cli import main
from chatterlab.process import b_lim_min


def test_cross_slide_names_its_limiting_mode_and_elements(capsys, cross_slide_machine):
    assert main(["why", "--model", "cross_slide", "--top", "3"]) == 0
    out = capsys.readouterr().out
    expected_mm = 1e3 * b_lim_min(cross_slide_machine.system(), cross_slide_machine.cut)
    assert f"b_lim,min = {expected_mm:.3f} mm, chatter at 248.0 Hz" in out
    assert "structure + drives U, W" in out
    lines = out.splitlines()
    header = next(i for i, x in enumerate(lines) if x.split()[:2] == ["mode", "f_n"])
    first_mode = lines[header + 1].split()
    assert_allclose(float(first_mode[1]), 254.87, atol=0.01)  # f_n of the limiting mode, Hz
    strain = lines[lines.index("  top by strain energy:") + 1].split()
    assert strain[0] == "tool_holder"


def test_an_assembly_file_writes_json_and_figures(two_mass_file, two_mass_parameters, tmp_path, capsys):
    out, figures = tmp_path / "why.json", tmp_path / "figs"
    rc = main(["why", "--model", str(two_mass_file), "--json", str(out), "--plot", str(figures)])
    assert rc == 0, capsys.readouterr().err
    data = json.loads(out.read_text())
    assert set(data) == {"model", "limiting", "energy", "energy_by_group", "energy_note", "sensitivity"}
    limiting = data["limiting"]
    sens = data["sensitivity"]  # the exact sensitivities (tests/why/test_sensitivity*.py check the numbers)
    assert_allclose(sens["b_lim_m"], limiting["b_lim_m"], rtol=1e-9)
    assert {p["name"] for p in sens["parameters"]} >= {"head.mass", "k1.k", "k2.k", "cut.c0"}
    assert {"chatter_freq_hz", "b_lim_m", "re_gy_m_per_n", "limiting_mode", "modes", "dominant"} <= set(limiting)
    assert_allclose(sum(limiting["modes"]["share"]) + limiting["feedthrough_m_per_n"] / limiting["re_gy_m_per_n"], 1.0)
    m1, m2, k1, k2, _ = two_mass_parameters
    w2 = linalg.eigh([[k1 + k2, -k2], [-k2, k2]], np.diag([m1, m2]), eigvals_only=True)
    assert_allclose(limiting["dominant"][0]["freq_hz"], np.sqrt(w2[0]) / (2 * np.pi), rtol=1e-9)
    entries = {e["name"]: e for e in data["energy"]["entries"]}
    assert set(entries) == {"base", "head", "k1", "k2"}
    assert_allclose(sum(e["strain_share"] for e in entries.values()), 1.0, rtol=1e-12)
    assert "tool" in limiting["dominant"][0]["point_shapes"]
    assert sorted(p.name for p in figures.iterdir()) == ["energy.png", "mode_shape.png", "sensitivity.png"]
    assert all(p.stat().st_size > 1000 for p in figures.iterdir())


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--speed-rpm", "-300"], "--speed-rpm: expected a spindle speed > 0 rpm, got -300"),
        (["--speed-rpm", "5"], "--speed-rpm: 5 rpm needs"),
        (["--top", "0"], "--top: expected an integer >= 1, got 0"),
        (["--point", "spindle"], "--point: 'spindle' is not a point of the model"),
    ],
)
def test_bad_input_exits_2_with_one_line(two_mass_file, capsys, extra, message):
    assert main(["why", "--model", str(two_mass_file), *extra]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and message in err, err


def test_a_model_without_a_cut_exits_2(tmp_path, capsys):
    path = tmp_path / "nocut.toml"
    path.write_text(
        '[structure]\nkind = "modal"\ndirections = ["y"]\n[[structure.modes]]\nfreq_hz = 500.0\n'
        "zeta = 0.03\nk = 2e7\ndirection = [1.0]\n"
    )
    assert main(["why", "--model", str(path)]) == 2
    err = capsys.readouterr().err.strip()
    assert err == f"chatterlab why: error: {path}: the model has no [cut] table; add one"
