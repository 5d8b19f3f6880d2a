"""``chatterlab fit``: measured FRF file → modes table, JSON, modal model file → ``chatterlab lobes``."""

import json
import re
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

from chatterlab.cli import main
from chatterlab.dynamics import Structure, frf
from chatterlab.io import load_model, write_frf

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
FN, ZETA, K = [420.0, 780.0], [0.02, 0.035], [3.0e7, 8.0e7]


@pytest.fixture
def tool_csv(tmp_path):
    s = Structure.from_modal(FN, ZETA, k=K, directions=("u",))
    path = tmp_path / "tool.csv"
    write_frf(path, frf(s, np.arange(0.5, 1500.0, 0.5), form="inertance"))
    return path


def table_rows(text):
    """(mode, f_n, f_d, zeta %, k) rows of the printed table."""
    return [tuple(float(x) for x in line.split()) for line in text.splitlines() if re.match(r"\s+\d+\s+\d", line)]


def test_fit_writes_json_model_and_figure_and_lobes_read_the_model(tool_csv, tmp_path, capsys):
    out_json, model, png = tmp_path / "fit.json", tmp_path / "m.toml", tmp_path / "fit.png"
    rc = main(
        [
            "fit",
            "--frf",
            str(tool_csv),
            "--json",
            str(out_json),
            "--model-out",
            str(model),
            "--c0",
            "2e9",
            "--beta",
            "30",
            "--plot",
            str(png),
        ]
    )
    assert rc == 0
    text = capsys.readouterr().out
    assert text.startswith("tool.u/tool.u, 0.5–1499.5 Hz: 2 modes")
    rows = table_rows(text)
    assert len(rows) == 2
    assert_allclose([r[1] for r in rows], FN, rtol=1e-5)
    assert_allclose([r[3] for r in rows], 100 * np.array(ZETA), rtol=1e-3)
    assert_allclose([r[4] for r in rows], K, rtol=1e-4)
    data = json.loads(out_json.read_text())
    assert_allclose(data["freq_hz"], FN, rtol=1e-9)
    assert_allclose(data["modal_stiffness"]["k_n_per_m"], K, rtol=1e-6)
    assert data["stabilization"]["criteria"]["freq_tol"] == 0.01
    assert png.stat().st_size > 10_000
    m = load_model(model)
    assert m.point == "tool" and m.structure.channels() == ("tool.u",)
    assert_allclose(m.cut.factor, 0.5, rtol=1e-12)
    # the modal model gives the lobes of the measured FRF itself
    lobes_model, lobes_frf = tmp_path / "lm.json", tmp_path / "lf.json"
    assert main(["lobes", "--model", str(model), "--speed-rpm", "2000:12000", "--json", str(lobes_model)]) == 0
    assert (
        main(
            [
                "lobes",
                "--frf",
                str(tool_csv),
                "--c0",
                "2e9",
                "--beta",
                "30",
                "--speed-rpm",
                "2000:12000",
                "--json",
                str(lobes_frf),
            ]
        )
        == 0
    )
    a, b = json.loads(lobes_model.read_text()), json.loads(lobes_frf.read_text())
    assert_allclose(a["b_lim_min_m"], b["b_lim_min_m"], rtol=1e-4)
    assert_allclose(a["chatter_freq_hz_at_min"], b["chatter_freq_hz_at_min"], rtol=1e-4)


def test_fit_of_the_example_file_recovers_its_modal_model(capsys, tmp_path):
    model = tmp_path / "tool.toml"
    assert (
        main(
            [
                "fit",
                "--frf",
                str(EXAMPLES / "data" / "turning_tool_uu.csv"),
                "--model-out",
                str(model),
                "--point",
                "tool",
                "--direction",
                "u",
            ]
        )
        == 0
    )
    rows = table_rows(capsys.readouterr().out)
    # examples/turning_tool.toml: modes 612/845 Hz, k along d = [0.94, 0.34] and [-0.28, 0.96];
    # the u-u receptance sees k / d_u² (d normalised)
    d = np.array([[0.94, 0.34], [-0.28, 0.96]])
    d_u = d[:, 0] / np.linalg.norm(d, axis=1)
    assert_allclose([r[1] for r in rows], [612.0, 845.0], rtol=1e-6)
    assert_allclose([r[3] for r in rows], [2.1, 3.4], rtol=1e-5)
    assert_allclose([r[4] for r in rows], np.array([2.4e7, 3.9e7]) / d_u**2, rtol=1e-4)
    assert load_model(model).cut is None


def test_fit_of_several_outputs_and_a_band(tmp_path, capsys):
    s = Structure.from_modal(
        [150.0, 320.0, 900.0, 1500.0],
        [0.02, 0.01, 0.03, 0.02],
        k=[1e7, 2e7, 5e6, 1e8],
        mode_directions=[[1.0, 0.3], [0.2, 1.0], [1.0, 1.0], [1.0, 0.0]],
        directions=("x", "y"),
    )
    path = tmp_path / "simo.uff"
    write_frf(path, frf(s, np.arange(1.0, 1200.0, 0.5), inputs=["tool.x"], form="mobility"))
    assert main(["fit", "--frf", str(path), "--range-hz", "50:1100", "--modes", "3", "--channel", "tool.x"]) == 0
    text = capsys.readouterr().out
    assert text.startswith("2 outputs × 1 input, 50–1100 Hz: 3 modes")
    rows = table_rows(text)
    assert_allclose([r[1] for r in rows], [150.0, 320.0, 900.0], rtol=1e-5)
    # k along x of a mode with direction d: k / d_x²
    d_x = np.array([1.0 / np.hypot(1.0, 0.3), 0.2 / np.hypot(0.2, 1.0), np.sqrt(0.5)])
    assert_allclose([r[4] for r in rows], np.array([1e7, 2e7, 5e6]) / d_x**2, rtol=2e-3)


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--frf", "missing.csv"], "No such file"),
        (["--range-hz", "600:100"], "--range-hz"),
        (["--range-hz", "5000:6000"], "--range-hz: the band 5000–6000 Hz holds 0 frequencies"),
        (["--modes", "0"], "--modes"),
        (["--max-order", "1"], "--max-order"),
        (["--max-order", "5000"], "--max-order:"),
        (["--c0", "2e9"], "--model-out"),
        (["--beta", "30"], "--c0"),
        (["--point", "tool"], "--model-out"),
        (["--channel", "spindle.x"], "channel"),
    ],
)
def test_bad_input_exits_2_with_one_line(tool_csv, capsys, argv, message):
    args = ["fit"] + (argv if argv[0] == "--frf" else ["--frf", str(tool_csv)] + argv)
    assert main(args) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("chatterlab fit: error:") and message in err


def test_bad_files_exit_2(tmp_path, capsys):
    nan = tmp_path / "nan.csv"
    nan.write_text("freq_hz,re,im\n1,1e-8,-1e-9\n2,nan,0\n")
    back = tmp_path / "back.csv"
    back.write_text("freq_hz,re,im\n1,1e-8,-1e-9\n3,1e-8,0\n2,1e-8,0\n")
    for path, message in ((nan, "not a finite number"), (back, "not above the previous")):
        assert main(["fit", "--frf", str(path)]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and message in err


def test_a_cross_point_frf_makes_no_model_file(tmp_path, capsys):
    s = Structure.from_modal(
        [200.0, 500.0], [0.02, 0.02], k=[1e7, 1e7], mode_directions=[[1.0, 1.0], [1.0, -1.0]], directions=("x", "y")
    )
    path = tmp_path / "cross.csv"
    write_frf(path, frf(s, np.arange(0.0, 800.0, 0.5), outputs=["tool.y"], inputs=["tool.x"]))
    model = tmp_path / "m.toml"
    with pytest.warns(UserWarning, match="modal constant <= 0"):
        assert main(["fit", "--frf", str(path), "--model-out", str(model)]) == 2
    assert "positive modal stiffness" in capsys.readouterr().err
    assert not model.exists()
