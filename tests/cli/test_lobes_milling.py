"""``chatterlab lobes`` for milling: a measured 2×2 tool tip (one UFF file, or CSV files per channel) and a
model file with ``[cut] kind = "milling"`` give the lobes of the API; bad input exits 2 with one line."""

import json
import warnings

import numpy as np
import pytest
from numpy.testing import assert_allclose

from chatterlab.cli import main
from chatterlab.dynamics import FRF, Structure, frf
from chatterlab.io import write_frf
from chatterlab.process import LobeDiagram
from chatterlab.process.milling import MillingCut, MillingTool, multi_frequency_lobes, zoa_lobes
from milling_models import BENCHMARK_1DOF, TWO_MODE_3_TOOTH, four_tooth

MODEL = TWO_MODE_3_TOOTH

CUT = MillingCut(MillingTool(3, 0.02), 6e8, 2e8, 0.01, "down")
CUT_FLAGS = ["--kt", "600N/mm^2", "--kr", "200MPa", "--teeth", "3", "--diameter", "20mm", "--radial-depth", "10"]
SPEEDS = ["--speed-rpm", "5000:30000", "--speed-points", "400"]
CHANNELS = ["tool.x", "tool.y"]


@pytest.fixture(scope="module")
def structure():
    return Structure.from_modal(
        [500.0, 650.0], [0.02, 0.03], k=[1e7, 1.5e7], mode_directions=[[1.0, 0.3], [0.0, 1.0]], directions=("x", "y")
    )


@pytest.fixture(scope="module")
def measured(structure):
    # 0.25 Hz steps: exact in the 6 digits of ASCII UFF frequencies.
    return frf(structure, np.arange(1.0, 1500.1, 0.25), outputs=CHANNELS, inputs=CHANNELS)


@pytest.fixture(scope="module")
def files(tmp_path_factory, measured):
    """The tool tip as one UFF file and as one CSV file per channel."""
    folder = tmp_path_factory.mktemp("tooltip")
    write_frf(folder / "tip.uff", measured)
    for out, name_out in zip(CHANNELS, "xy"):
        for inp, name_in in zip(CHANNELS, "xy"):
            write_frf(folder / f"{name_out}{name_in}.csv", measured.select(outputs=[out], inputs=[inp]))
    return folder


def envelope(data):
    """The JSON envelope at fixed speeds (grids differ by the crossings inserted)."""
    env = np.array([np.inf if b is None else b for b in data["b_lim_envelope_m"]])
    return np.interp(np.linspace(5000.0, 30000.0, 97), data["speed_rpm"], env)


def run_json(tmp_path, argv, capsys):
    out = tmp_path / "lobes.json"
    assert main(["lobes", *argv, *SPEEDS, "--json", str(out)]) == 0
    captured = capsys.readouterr()
    return json.loads(out.read_text()), captured


def test_a_measured_uff_tool_tip_gives_the_lobes_of_the_api(tmp_path, files, measured, capsys):
    data, captured = run_json(tmp_path, ["--frf", str(files / "tip.uff"), *CUT_FLAGS], capsys)
    expected = zoa_lobes(measured, CUT, speed_rpm=(5000.0, 30000.0), n_speeds=400)
    assert_allclose(data["b_lim_min_m"], expected.b_lim_min_m, rtol=1e-9)
    assert_allclose(data["b_lim_envelope_m"], expected.b_lim_envelope_m, rtol=1e-9)
    assert_allclose(data["chatter_freq_hz_at_min"], expected.chatter_freq_hz_at_min, rtol=1e-9)
    assert_allclose(data["speed_rpm"], expected.speed_rpm, rtol=1e-9)  # UFF: 12 digits
    assert data["lobes"] and data["c0_n_per_m2"] == 6e8
    assert captured.out.startswith(f"a_lim,min = {expected.b_lim_min_m * 1e3:.3f} mm (axial depth)")


def test_csv_files_per_channel_give_the_same_lobes_and_a_missing_cross_term_is_said(tmp_path, files, measured, capsys):
    uff, _ = run_json(tmp_path, ["--frf", str(files / "tip.uff"), *CUT_FLAGS], capsys)
    per_channel = ["--frf", str(files / "xx.csv"), "--frf-yy", str(files / "yy.csv")]
    with pytest.warns(UserWarning, match=r"--frf-yx not given: taking G_yx = G_xy \(reciprocity\)"):
        full, _ = run_json(tmp_path, [*per_channel, "--frf-xy", str(files / "xy.csv"), *CUT_FLAGS], capsys)
    assert_allclose(envelope(full), envelope(uff), rtol=1e-8)
    with pytest.warns(UserWarning, match=r"no cross FRF given \(--frf-xy/--frf-yx\): taking G_xy = G_yx = 0"):
        none, _ = run_json(tmp_path, [*per_channel, *CUT_FLAGS], capsys)
    direct_only = measured.values * np.eye(2)[:, :, None]
    expected = zoa_lobes(
        FRF(measured.freq_hz, direct_only, "receptance", ("x", "y"), ("x", "y")),
        CUT,
        speed_rpm=(5000.0, 30000.0),
        n_speeds=400,
        point=None,
    )
    assert_allclose(none["b_lim_min_m"], expected.b_lim_min_m, rtol=1e-9)
    assert abs(none["b_lim_min_m"] / full["b_lim_min_m"] - 1) > 0.01  # the cross terms matter here


def test_a_model_file_with_a_milling_cut_gives_the_lobes_of_the_api(tmp_path, structure, capsys):
    model = tmp_path / "mill.toml"
    model.write_text(MODEL)
    data, _ = run_json(tmp_path, ["--model", str(model), "--method", "zoa"], capsys)
    expected = zoa_lobes(structure, CUT, speed_rpm=(5000.0, 30000.0), n_speeds=400)
    assert_allclose(data["b_lim_min_m"], expected.b_lim_min_m, rtol=1e-9)
    assert_allclose(data["b_lim_envelope_m"], expected.b_lim_envelope_m, rtol=1e-9)
    # Flags override the file; multi-frequency with its harmonics.
    flags = ["--radial-depth", "1mm", "--method", "multi-frequency", "--harmonics", "1", "--lobes", "0"]
    data, captured = run_json(tmp_path, ["--model", str(model), *flags], capsys)
    low = MillingCut(MillingTool(3, 0.02), 6e8, 2e8, 0.001, "down")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the CLI printed the same warnings, if any
        expected = multi_frequency_lobes(
            structure, low, speed_rpm=(5000.0, 30000.0), n_speeds=400, harmonics=1, n_lobes=0
        )
    read_back = LobeDiagram.from_dict(data)
    assert_allclose(read_back.b_lim_envelope_m, expected.b_lim_envelope_m, rtol=1e-9)
    assert data["axial_depth"] is True and read_back.axial_depth  # still a milling a_lim once read back
    assert "(multi-frequency, 3 teeth, a_e/D 0.05, down)" in captured.out


def test_a_model_gets_the_exact_limit_by_default_with_its_bifurcation(tmp_path, structure, capsys):
    from chatterlab.process.milling import milling_stability

    model = tmp_path / "mill.toml"
    model.write_text(MODEL)
    out = tmp_path / "exact.json"
    argv = ["lobes", "--model", str(model), "--speed-rpm", "8000:24000", "--speed-points", "12", "--json", str(out)]
    assert main(argv) == 0
    data = json.loads(out.read_text())
    expected = milling_stability(structure, CUT, np.linspace(8000.0, 24000.0, 12), point="tool")
    assert data["method"] == "spectral" and data["bifurcation"] == list(expected.bifurcation)
    assert data["axial_depth"] is True  # the key of the lobe diagrams: b_lim is the axial depth a_lim
    assert set(data["bifurcation"]) <= {"hopf", "flip"}
    assert_allclose(data["b_lim_envelope_m"], expected.b_lim_m, rtol=1e-9)
    assert_allclose(data["b_lim_min_m"], expected.b_lim_min_m, rtol=1e-9)
    assert "(spectral, 3 teeth, a_e/D 0.5, down)" in capsys.readouterr().out
    assert main([*argv, "--lobes", "3"]) == 2
    assert capsys.readouterr().err.strip() == (
        "chatterlab lobes: error: --lobes: applies to the lobe methods (zoa, multi-frequency), not to spectral"
    )


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (
            ["--radial-depth", "30mm"],
            "lobes: error: --radial-depth: a_e = 0.03 m is larger than the tool diameter D = 0.02 m",
        ),
        (["--teeth", "0"], "lobes: error: --teeth: expected a whole number of teeth >= 1, got 0"),
        (["--method", "sdm"], "lobes: error: --method: sdm needs a model (the exact methods integrate"),
        (["--c0", "2e9"], "lobes: error: --c0: applies to a turning cut; milling uses --kt and --kr"),
    ],
)
def test_bad_milling_flags_exit_2_with_one_line(files, capsys, change, message):
    argv = ["lobes", "--frf", str(files / "tip.uff"), *CUT_FLAGS, *SPEEDS, *change]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("chatterlab " + message)


def test_a_missing_channel_or_key_exits_2_naming_it(tmp_path, files, capsys):
    assert main(["lobes", "--frf", str(files / "xx.csv"), *CUT_FLAGS, *SPEEDS]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--frf-yy: missing channel" in err[0]
    model = tmp_path / "bad.toml"
    model.write_text(MODEL.replace("teeth = 3", "teeth = 0"))
    assert main(["lobes", "--model", str(model), *SPEEDS]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"chatterlab lobes: error: {model}: [cut].teeth: expected an integer >= 1, got 0"]
    model.write_text(MODEL.replace("radial_depth = 0.01", "radial_depth = 0.01\nimmersion = 0.5"))
    assert main(["lobes", "--model", str(model), *SPEEDS]) == 2
    assert "give exactly one of 'radial_depth' (a_e, m) or 'immersion'" in capsys.readouterr().err


def test_plot_of_an_exact_method_marks_hopf_blue_and_flip_red_with_a_legend(tmp_path, monkeypatch, capsys):
    import chatterlab.cli.lobes as lobes_cli

    figures = []
    real_writer = lobes_cli.figure_writer
    monkeypatch.setattr(lobes_cli, "figure_writer", lambda figure: figures.append(figure) or real_writer(figure))
    model = tmp_path / "mill.toml"
    model.write_text(BENCHMARK_1DOF)  # flip lobes at low immersion (docs/milling.md)
    out, data_file = tmp_path / "lobes.png", tmp_path / "lobes.json"
    argv = ["lobes", "--model", str(model), "--method", "spectral", "--speed-rpm", "8000:24000", "--speed-points", "12"]
    assert main([*argv, "--plot", str(out), "--json", str(data_file)]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    data = json.loads(data_file.read_text())
    kinds = np.array(data["bifurcation"])
    assert {"hopf", "flip"} <= set(kinds)
    mm = 1e3 * np.array(data["b_lim_envelope_m"])
    (ax,) = figures[0].axes
    lines = {line.get_label(): line for line in ax.get_lines()}
    for kind, color in (("hopf", "tab:blue"), ("flip", "tab:red")):
        line = lines[f"{kind} lobes"]
        assert line.get_color() == color
        assert_allclose(line.get_ydata(), np.where(kinds == kind, mm, np.nan), rtol=1e-12)
    assert [t.get_text() for t in ax.get_legend().get_texts()] == ["hopf lobes", "flip lobes"]


def test_a_variable_pitch_model_counts_its_fold_limits_too(tmp_path, capsys):
    model = tmp_path / "mill.toml"
    model.write_text(
        four_tooth(pitch_variation_deg=25.0)
    )  # examples/milling_variable_pitch.py at Δ = 25°: a fold at 18,000 rpm
    argv = ["lobes", "--model", str(model), "--speed-rpm", "17900:18100", "--speed-points", "3", "--json"]
    assert main([*argv, str(tmp_path / "out.json")]) == 0
    kinds = json.loads((tmp_path / "out.json").read_text())["bifurcation"]
    counts = ", ".join(f"{kind} at {kinds.count(kind)}" for kind in ("hopf", "flip", "fold"))
    assert "fold" in kinds
    assert f"at 3 speeds ({counts})" in capsys.readouterr().out
