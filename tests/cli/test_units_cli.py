"""Values with units on the command line: same results as SI, one-line errors, the unit-mistake warning."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

from chatterlab.cli import main
from chatterlab.dynamics import Structure, frf
from chatterlab.io import read_frf, write_frf

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


@pytest.fixture
def measured(tmp_path):
    """A 500 Hz, ζ = 3 %, 2e7 N/m tool as a measured receptance file."""
    path = tmp_path / "tool.csv"
    write_frf(path, frf(Structure.from_modal([500.0], [0.03], k=[2e7]), np.arange(1.0, 1500.0, 1.0)))
    return path


def _lobes(measured, name, c0, speed="2000:20000"):
    out = measured.parent / f"{name}.json"
    assert (
        main(
            [
                "lobes",
                "--frf",
                str(measured),
                "--c0",
                c0,
                "--beta",
                "22.5",
                "--speed-rpm",
                speed,
                "--speed-points",
                "400",
                "--json",
                str(out),
            ]
        )
        == 0
    )
    return json.loads(out.read_text())


def test_c0_with_a_unit_gives_the_lobes_of_the_si_value(measured):
    si = _lobes(measured, "si", "2e9")
    for text in ("2000N/mm^2", "2000 N/mm²", "2GPa"):
        other = _lobes(measured, "u", text, speed="2000rpm:20000rpm")
        assert_allclose(other["b_lim_min_m"], si["b_lim_min_m"], rtol=1e-15, atol=0)
        assert_allclose(other["speed_rpm"], si["speed_rpm"], rtol=1e-15, atol=0)
        assert_allclose(other["b_lim_envelope_m"], si["b_lim_envelope_m"], rtol=1e-15, atol=0)


def test_c0_of_the_wrong_dimension_exits_2_with_one_line_naming_the_flag(measured, capsys):
    code = main(["lobes", "--frf", str(measured), "--c0", "2mm", "--speed-rpm", "1000:8000"])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "Traceback" not in err
    assert "argument --c0: '2mm' is not a cutting force constant in N/m^2, N/mm^2, Pa, MPa, GPa" in err


def test_c0_written_in_n_per_mm2_without_unit_warns(measured):
    with pytest.warns(UserWarning, match=r"--c0 2000 N/m\^2 is 1e6 times below steel; did you mean 2000N/mm\^2\?"):
        small = _lobes(measured, "small", "2000")
    # the value is used as given (SI): a limit 1e6 times the one of 2e9 N/m²
    assert_allclose(small["b_lim_min_m"], 1e6 * _lobes(measured, "si", "2e9")["b_lim_min_m"], rtol=1e-12)


def test_the_unit_warning_is_one_line_naming_the_command(measured):
    # It is raised while the command line is parsed: the one-line format must hold there too.
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "chatterlab.cli",
            "lobes",
            "--frf",
            str(measured),
            "--c0",
            "2000",
            "--speed-rpm",
            "2000:20000",
            "--speed-points",
            "50",
        ],
        capture_output=True,
        text=True,
        timeout=120,
        env={**os.environ, "PYTHONWARNINGS": "default"},
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr.splitlines() == [
        "chatterlab lobes: warning: --c0 2000 N/m^2 is 1e6 times below steel; did you mean 2000N/mm^2?"
    ]


def test_frequency_grid_with_units_writes_the_same_frf(tmp_path):
    model = str(EXAMPLES / "turning_tool.toml")
    plain, united = tmp_path / "plain.csv", tmp_path / "united.csv"
    assert main(["frf", "--model", model, "--freq-hz", "2:1000:2", "--out", str(plain)]) == 0
    assert main(["frf", "--model", model, "--freq-hz", "2Hz:1kHz:2", "--out", str(united)]) == 0
    a, b = read_frf(plain), read_frf(united)
    assert_allclose(b.freq_hz, a.freq_hz, rtol=0, atol=0)
    assert_allclose(b.values, a.values, rtol=0, atol=0)


def test_width_in_metres_for_a_flag_named_in_mm(tmp_path, capsys):
    model = str(EXAMPLES / "turning_tool.toml")
    runs = []
    for width in ("0.5", "500um"):
        out = tmp_path / "run.json"
        assert (
            main(
                [
                    "simulate",
                    "--model",
                    model,
                    "--speed-rpm",
                    "3000",
                    "--width-mm",
                    width,
                    "--duration",
                    "50ms",
                    "--json",
                    str(out),
                ]
            )
            == 0
        )
        runs.append(json.loads(out.read_text()))
    for other in runs[1:]:
        assert_allclose(other["max_amplitude_m"], runs[0]["max_amplitude_m"], rtol=1e-12, atol=0)
