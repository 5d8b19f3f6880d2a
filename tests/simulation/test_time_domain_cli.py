"""``chatterlab simulate`` and ``chatterlab identify`` on the example model file."""

import json
from pathlib import Path

import numpy as np
from numpy.testing import assert_allclose

from chatterlab.cli import main
from chatterlab.dynamics import Structure, frf
from chatterlab.io import read_frf

MODEL = Path(__file__).resolve().parents[2] / "examples" / "sdof_model.toml"
# examples/sdof_model.toml: f_n = 150 Hz, ζ = 0.03, k = 2e7 N/m, C0 = 2e9 N/m²: b_lim,min = 0.618 mm


def test_simulate_writes_the_summary_and_the_plot(tmp_path, capsys):
    out, png = tmp_path / "run.json", tmp_path / "run.png"
    code = main(
        [
            "simulate",
            "--model",
            str(MODEL),
            "--speed-rpm",
            "3000",
            "--width-mm",
            "0.5",
            "--duration",
            "1.0",
            "--json",
            str(out),
            "--plot",
            str(png),
        ]
    )
    assert code == 0
    data = json.loads(out.read_text())
    assert data["stable"] is True and data["growth_rate_per_s"] < 0
    assert png.stat().st_size > 1000
    assert "stable" in capsys.readouterr().out


def test_simulate_an_unstable_cut_chatters_near_the_mode(tmp_path):
    out = tmp_path / "run.json"
    assert (
        main(
            [
                "simulate",
                "--model",
                str(MODEL),
                "--speed-rpm",
                "3380",
                "--width-mm",
                "1.0",
                "--duration",
                "1.5",
                "--json",
                str(out),
            ]
        )
        == 0
    )
    data = json.loads(out.read_text())
    assert data["stable"] is False and data["fraction_out_of_cut"] > 0
    assert 150.0 < data["chatter_freq_hz"] < 165.0
    assert data["chatter_amplitude_m"] > 0


def test_simulate_refuses_bad_options(tmp_path, capsys):
    assert main(["simulate", "--model", str(MODEL), "--speed-rpm", "-5", "--width-mm", "1"]) == 2
    assert "--speed-rpm: expected a number > 0 rpm" in capsys.readouterr().err
    assert main(["simulate", "--model", str(MODEL), "--speed-rpm", "3000", "--width-mm", "nan"]) == 2
    assert "argument --width-mm: expected a chip width in m, mm, um" in capsys.readouterr().err


def test_identify_writes_the_estimated_frf(tmp_path):
    out = tmp_path / "frf.csv"
    assert main(["identify", "--model", str(MODEL), "--direction", "y", "--form", "receptance", "--out", str(out)]) == 0
    est = read_frf(out)
    s = Structure.from_modal([150.0], [0.03], k=[2e7], directions=("y",))
    direct = frf(s, est.freq_hz, outputs=["tool.y"], inputs=["tool.y"])
    assert_allclose(np.abs(est.values[0, 0]), np.abs(direct.values[0, 0]), rtol=0.02)


def test_identify_refuses_an_unknown_direction(capsys):
    assert main(["identify", "--model", str(MODEL), "--direction", "q"]) == 2
    assert "tool.q" in capsys.readouterr().err
