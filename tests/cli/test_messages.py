"""Error messages of the command line name the flag or the file the user gave, never an API argument.

API errors name their argument (``dt_s: …``); each command maps its API names to its flags in its
``FLAGS`` table, applied by :func:`chatterlab.cli.main` to every message (docs/conventions.md,
"Errors").  Before, these messages read ``dt_s … (or on_coarse='substep', or resolve_hz …)``,
``give freq_hz … to lobes()``, ``'utf-8' codec can't decode …`` without a file name and
``min() arg is an empty sequence``; ``modes --count -1`` was accepted.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
from numpy.testing import assert_allclose

from chatterlab.cli import main
from chatterlab.cli._common import in_flag_terms

EXAMPLES = Path(__file__).parents[2] / "examples"
SDOF = EXAMPLES / "sdof_model.toml"  # one mode: 150 Hz, ζ = 0.03, k = 2e7 N/m, C0 = 2e9 N/m²
TOOL_CSV = EXAMPLES / "data" / "turning_tool_uu.csv"
OVERDAMPED = """[structure]
kind = "modal"
point = "tool"
directions = ["y"]
[[structure.modes]]
freq_hz = 150.0
zeta = 1.5
k = 2.0e7
[cut]
c0 = 2.0e9
normal = [1.0]
force = [1.0]
"""


def _error(capsys, argv) -> str:
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"chatterlab {argv[0]}: error: "), err
    return err


@pytest.mark.parametrize(
    ("argv", "expected", "api_names"),
    [
        (
            [
                "simulate",
                "--model",
                str(SDOF),
                "--speed-rpm",
                "1000",
                "--width-mm",
                "0.5",
                "--dt",
                "0.01",
                "--duration",
                "0.1",
            ],
            (
                r"error: --dt 0\.01 s does not resolve the mode at 153\.6 Hz in the cut \(C0·b = 1e\+06 N/m at --width-mm 0\.5\)"
                r".* need --dt <= 0\.000651 s \(10 steps per period\), or leave --dt to its default"
            ),
            ["dt_s", "on_coarse", "resolve_hz"],
        ),
        (
            ["lobes", "--frf", str(TOOL_CSV), "--c0", "-5", "--speed-rpm", "1000:2000"],
            r"error: --c0: expected a number > 0 N/m², got -5\.0",
            ["error: c0:"],
        ),
        (
            ["lobes", "--frf", str(TOOL_CSV), "--c0", "2e9", "--factor", "0", "--speed-rpm", "1000:2000"],
            r"error: --factor: expected a finite non-zero number",
            ["error: factor:"],
        ),
        (
            ["lobes", "--model", str(SDOF), "--speed-rpm", "1000:2000", "--point", "nowhere"],
            r"error: --point: 'nowhere' is not a point of the model; expected one of \['tool'\]",
            ["unknown point"],
        ),
        (
            ["lobes", "--model", str(SDOF), "--speed-rpm", "1:2", "--lobes", "0"],
            r"error: --speed-rpm/--lobes: no lobe N <= 0 lies in 1–2 rpm; raise --lobes or widen --speed-rpm",
            ["min()"],
        ),
        (
            ["identify", "--model", str(SDOF), "--direction", "y", "--rate", "-5"],
            r"error: --rate: expected a number > 0 Hz/s, got -5\.0",
            ["rate_hz_per_s"],
        ),
        (
            ["identify", "--model", str(SDOF), "--direction", "q"],
            r"error: --direction: 'tool\.q' is not a channel of the model; expected one of \['tool\.y'\]",
            ["unknown output"],
        ),
        (
            ["identify", "--model", str(SDOF), "--direction", "y", "--max-freq-hz", "-1"],
            r"error: --max-freq-hz: expected a number > 0 Hz",
            ["max_freq_hz"],
        ),
        (
            ["fit", "--frf", str(TOOL_CSV), "--range-hz", "5000:6000"],
            r"error: --range-hz: the band 5000–6000 Hz holds 0 frequencies",
            ["freq_range_hz"],
        ),
        (
            ["frf", "--model", str(SDOF), "--freq-hz", "0:100:1", "--out", "x.csv", "--input", "tool.q"],
            r"error: --input: 'tool\.q' is not a channel of the model",
            ["unknown direction"],
        ),
        (["modes", "--model", str(SDOF), "--count", "-1"], r"error: --count: expected an integer >= 0, got -1", []),
    ],
)
def test_messages_name_the_flag_not_the_api_argument(argv, expected, api_names, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    err = _error(capsys, argv)
    assert re.search(expected, err), err
    for name in api_names:
        assert name not in err, err


def test_a_model_without_resonances_names_the_model_flag_not_lobes(tmp_path, capsys):
    path = tmp_path / "overdamped.toml"
    path.write_text(OVERDAMPED)
    err = _error(capsys, ["lobes", "--model", str(path), "--speed-rpm", "1000:2000"])
    assert "error: --model: has no oscillating modes" in err and "(a model without resonances has no lobes)" in err
    assert "lobes()" not in err and "freq_hz" not in err and "freq_max_hz" not in err


@pytest.mark.parametrize(
    ("name", "content", "command", "expected"),
    [
        (
            "binary.csv",
            bytes(range(128, 256)),
            "lobes",
            r"binary\.csv: not UTF-8 text \(line 1, byte 0\); expected an FRF file",
        ),
        (
            "binary.toml",
            bytes(range(128, 256)),
            "modes",
            r"binary\.toml: not UTF-8 text \(line 1, byte 0\); expected a model file",
        ),
        ("late.csv", b"freq_hz,re,im\n1,1e-8,-1e-9\n\xff\n", "lobes", r"late\.csv: not UTF-8 text \(line 3, byte 27\)"),
        ("empty.csv", b"", "lobes", r"empty\.csv: the file is empty \(expected a header row freq_hz,re,im and data\)"),
        ("header.csv", b"freq_hz,re,im\n", "lobes", r"header\.csv: no data rows after the header"),
        ("empty.toml", b"", "modes", r"empty\.toml: missing required key 'structure'"),
    ],
)
def test_odd_files_are_named(name, content, command, expected, tmp_path, capsys):
    path = tmp_path / name
    path.write_bytes(content)
    flag = "--frf" if command == "lobes" else "--model"
    extra = ["--c0", "2e9", "--speed-rpm", "1000:2000"] if command == "lobes" else []
    err = _error(capsys, [command, flag, str(path), *extra])
    assert re.search(expected, err), err
    assert "codec" not in err


def test_a_byte_order_mark_is_accepted_in_csv_toml_and_matrix_files_alike(tmp_path, capsys):
    """Each reads as without it: the SDOF model's mode (150 Hz, ζ 3 %), the CSV's b_lim,min, a matrix."""
    bom = b"\xef\xbb\xbf"
    model = tmp_path / "bom.toml"
    model.write_bytes(bom + SDOF.read_bytes())
    assert main(["modes", "--model", str(model), "--json", str(tmp_path / "modes.json")]) == 0
    modes = json.loads((tmp_path / "modes.json").read_text())
    assert_allclose(modes["freq_hz"][0], 150.0, rtol=1e-12)
    assert_allclose(modes["zeta"][0], 0.03, rtol=1e-12)
    capsys.readouterr()
    printed = []
    for path in (TOOL_CSV, tmp_path / "bom.csv"):
        if path != TOOL_CSV:
            path.write_bytes(bom + TOOL_CSV.read_bytes())
        assert (
            main(["lobes", "--frf", str(path), "--c0", "2e9", "--speed-rpm", "1000:2000", "--speed-points", "50"]) == 0
        )
        printed.append(float(re.search(r"b_lim,min = ([\d.]+) mm", capsys.readouterr().out).group(1)))
    assert_allclose(printed[1], printed[0], rtol=0, atol=0)
    study = tmp_path / "study.toml"
    study.write_bytes(bom + b"[study]\n")
    from chatterlab.errors import ConfigError
    from chatterlab.studies import Sweep

    with pytest.raises(ConfigError, match=r"study\.toml: .*\[study\]"):  # past the parser: the BOM is not the error
        Sweep.from_toml(study)
    from chatterlab import fe

    matrix = tmp_path / "K.mtx"
    matrix.write_bytes(bom + b"%%MatrixMarket matrix coordinate real symmetric\n1 1 1\n1 1 2.5\n")
    assert fe.detect_format(matrix) == "matrix-market"
    assert_allclose(fe.read_matrix_market(matrix).toarray(), [[2.5]], rtol=0, atol=0)


def test_api_names_become_flags_only_where_they_are_names():
    flags = {"factor": "--factor", "dt_s": "--dt", "on_coarse='substep'": "no --dt", "; give freq_hz to lobes()": ""}
    assert in_flag_terms("factor: the directional factor is 0", flags) == "--factor: the directional factor is 0"
    assert (
        in_flag_terms("the step: need dt_s <= 1 s, or on_coarse='substep'", flags)
        == "the step: need --dt <= 1 s, or no --dt"
    )
    assert in_flag_terms("channel 'x_dt_s' and dt_s_max", flags) == "channel 'x_dt_s' and dt_s_max"
    assert in_flag_terms("system: no modes; give freq_hz to lobes()", flags) == "system: no modes"


def test_a_message_about_a_file_the_user_named_keeps_the_file_s_own_keys():
    from types import SimpleNamespace

    from chatterlab.cli import lobes
    from chatterlab.cli._common import error_message

    args = SimpleNamespace(run=lobes.run, model="m.toml", frf=None, speed_rpm="1000:2000", point="u")
    assert error_message(ValueError("m.toml: [cut] speed_rpm: bad"), args) == "m.toml: [cut] speed_rpm: bad"
    assert error_message(ValueError("speed_rpm: bad"), args) == "--speed-rpm: bad"
    assert error_message(ValueError("unknown point 'x'"), args) == "unknown point 'x'"
