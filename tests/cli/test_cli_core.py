"""The foundation's commands end to end: lobes, modes, frf — outputs, numbers, exit codes."""

import json
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

from chatterlab.cli import main
from chatterlab.dynamics import Structure, frf
from chatterlab.io import read_frf, write_frf

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def test_lobes_on_a_model_matches_the_sdof_closed_form(sdof_model, tmp_path, capsys):
    out = tmp_path / "lobes.json"
    rc = main(["lobes", "--model", str(sdof_model), "--speed-rpm", "2000:30000", "--json", str(out)])
    assert rc == 0
    data = json.loads(out.read_text())
    k, zeta, fn, c0 = 2e7, 0.03, 500.0, 1e9
    assert_allclose(data["b_lim_min_m"], 2 * k * zeta * (1 + zeta) / c0, rtol=1e-6)
    assert_allclose(data["chatter_freq_hz_at_min"], fn * np.sqrt(1 + 2 * zeta), rtol=1e-6)
    assert len(data["speed_rpm"]) == len(data["b_lim_envelope_m"]) >= 2000
    lobe = data["lobes"][0]
    assert set(lobe) >= {"N", "speed_rpm", "b_lim_m", "chatter_freq_hz"}
    assert "b_lim,min = 1.236 mm" in capsys.readouterr().out


def test_lobes_on_an_frf_file_with_beta_weights_by_sin_beta(sdof_model, tmp_path):
    s = Structure.from_modal([500.0], [0.03], k=[2e7])
    csv = tmp_path / "g.csv"
    write_frf(csv, frf(s, np.arange(0.0, 1500.0, 0.25)))
    out = tmp_path / "l.json"
    assert (
        main(
            [
                "lobes",
                "--frf",
                str(csv),
                "--c0",
                "1e9",
                "--beta",
                "30",
                "--speed-rpm",
                "2000:30000",
                "--json",
                str(out),
                "--csv",
                str(tmp_path / "l.csv"),
                "--plot",
                str(tmp_path / "l.png"),
            ]
        )
        == 0
    )
    data = json.loads(out.read_text())
    # factor sin 30° = 1/2 doubles the limit width; FRF-file path refines the minimum between samples
    assert_allclose(data["b_lim_min_m"], 2 * (2 * 2e7 * 0.03 * 1.03 / 1e9), rtol=1e-4)
    assert (tmp_path / "l.csv").read_text().startswith(("speed_rpm", "#"))
    assert (tmp_path / "l.png").stat().st_size > 1000


def test_modes_json_ascending(tmp_path):
    out = tmp_path / "m.json"
    assert main(["modes", "--model", str(EXAMPLES / "turning_tool.toml"), "--json", str(out)]) == 0
    data = json.loads(out.read_text())
    assert_allclose(data["freq_hz"], [612.0, 845.0], rtol=1e-10)
    assert_allclose(data["zeta"], [0.021, 0.034], rtol=1e-8)
    assert data["damped_freq_hz"] == sorted(data["damped_freq_hz"])


@pytest.mark.parametrize("suffix", [".csv", ".frf", ".uff"])
def test_frf_command_writes_what_the_api_computes(tmp_path, suffix):
    out = tmp_path / f"g{suffix}"
    assert (
        main(
            [
                "frf",
                "--model",
                str(EXAMPLES / "turning_tool.toml"),
                "--freq-hz",
                "2:1000:2",
                "--out",
                str(out),
                "--form",
                "inertance",
            ]
        )
        == 0
    )
    back = read_frf(out, form="inertance")
    from chatterlab.io import load_model

    model = load_model(EXAMPLES / "turning_tool.toml")
    channels = ["tool.u"] if suffix != ".uff" else ["tool.u", "tool.v"]
    ref = frf(model.structure, np.arange(2.0, 1001.0, 2.0), outputs=channels, inputs=channels, form="inertance")
    assert_allclose(back.values, ref.values, rtol=1e-10, atol=1e-12 * np.max(np.abs(ref.values)))


@pytest.mark.parametrize(
    "argv, message",
    [
        (["lobes", "--frf", "{frf}", "--speed-rpm", "1000:2000"], "--c0: the cutting force constant"),
        (["lobes", "--model", "{model}", "--speed-rpm", "2000"], "--speed-rpm: expected MIN:MAX"),
        (["lobes", "--model", "{model}", "--speed-rpm", "0:2000"], "spindle speeds must be > 0"),
        (["lobes", "--model", "{model}", "--speed-rpm", "3000:2000"], "expected 0 <= MIN < MAX"),
        (["lobes", "--model", "{model}", "--speed-rpm", "1000:2000", "--beta", "20"], "--beta: applies to --frf"),
        (["lobes", "--model", "{missing}", "--speed-rpm", "1000:2000"], "missing.toml"),
        (["lobes", "--frf", "{bad}", "--c0", "1e9", "--speed-rpm", "1000:2000"], r"bad.csv:3"),
        (["modes", "--model", "{bad_model}"], r"bad_model.toml: \[structure.modes\]\[0\].freq_hz"),
        (["frf", "--model", "{model}", "--freq-hz", "0:100", "--out", "{out}"], "MIN:MAX:STEP"),
        (["frf", "--model", "{model}", "--freq-hz", "0:100:1", "--out", "{nodir}"], "is not a folder"),
    ],
)
def test_bad_input_exits_2_with_one_line_and_writes_nothing(argv, message, sdof_model, tmp_path, capsys):
    bad = tmp_path / "bad.csv"
    bad.write_text("freq_hz,re,im\n1,1e-7,-1e-7\n2,abc,0\n")
    bad_model = tmp_path / "bad_model.toml"
    bad_model.write_text(sdof_model.read_text().replace("freq_hz = 500.0", "freq_hz = -5.0"))
    good = tmp_path / "g.csv"
    write_frf(good, frf(Structure.from_modal([500.0], [0.03], k=[2e7]), np.arange(0.0, 1000.0, 1.0)))
    names = {
        "frf": good,
        "model": sdof_model,
        "missing": tmp_path / "missing.toml",
        "bad": bad,
        "bad_model": bad_model,
        "out": tmp_path / "o.csv",
        "nodir": bad / "o.csv",
    }
    before = set(tmp_path.rglob("*"))
    rc = main([a.format(**names) for a in argv])
    err = capsys.readouterr().err
    assert rc == 2
    assert err.count("\n") == 1 and "Traceback" not in err
    import re

    assert re.search(message, err), err
    assert set(tmp_path.rglob("*")) == before  # nothing written, not even a temporary file


def test_no_command_prints_the_help(capsys):
    assert main([]) == 0
    out = capsys.readouterr().out
    assert out.startswith("usage: chatterlab") and "lobes" in out and "paper" in out


def test_a_built_in_model_name_works_as_a_model_file(capsys):
    from chatterlab.dynamics import modes
    from chatterlab.models import cross_slide

    assert main(["modes", "--model", "cross_slide", "--count", "3"]) == 0
    printed = [float(line.split()[1]) for line in capsys.readouterr().out.splitlines()[1:4]]
    assert_allclose(printed, modes(cross_slide().system(with_drive=True)).freq_hz[:3], rtol=0, atol=0.006)
    assert main(["modes", "--model", "no_such_machine"]) == 2
    assert "built-ins are ['cross_slide']" in capsys.readouterr().err
