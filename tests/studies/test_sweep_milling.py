"""Milling parameters of a model file's ``[cut] kind = "milling"`` swept by a study, against direct API calls."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from chatterlab.dynamics import Structure
from chatterlab.errors import ConfigError
from chatterlab.process.milling import MillingCut, MillingTool, milling_stability, multi_frequency_lobes, zoa_lobes
from chatterlab.studies import Sweep, read_store, run_sweep
from chatterlab.studies.store import FAILED, FINISHED
from milling_models import four_tooth

MODEL = four_tooth()

BASE = {"teeth": 4, "immersion": 0.5, "pitch_variation_deg": 0.0, "helix_deg": 0.0, "kt": 6.0e8, "kr": 2.0e8}
SPEEDS = np.linspace(9000.0, 15000.0, 5)


def _study(path: str, values: list, method: str) -> str:
    return f"""
[study]
model = "mill.toml"
[[parameters]]
path = "{path}"
values = {values}
[record]
outputs = ["b_lim_min", "chatter_freq_hz", "envelope"]
speed_rpm = [{SPEEDS[0]}, {SPEEDS[-1]}, {SPEEDS.size}]
method = "{method}"
"""


def _structure() -> Structure:
    return Structure.from_modal(
        [900.0, 1000.0],
        [0.02, 0.015],
        k=[1.2e7, 1.0e7],
        mode_directions=[[1.0, 0.0], [0.0, 1.0]],
        directions=("x", "y"),
    )


def _cut(teeth, immersion, pitch_variation_deg, helix_deg, kt, kr) -> MillingCut:
    pitch = 360.0 / teeth + pitch_variation_deg * (1.0 - 2.0 * (np.arange(teeth) % 2))
    tool = MillingTool(int(teeth), 0.02, pitch, helix_deg)
    return MillingCut(tool, kt=kt, kr=kr, radial_depth=immersion * 0.02, mode="down")


def _run(tmp_path, study: str):
    (tmp_path / "mill.toml").write_text(MODEL)
    (tmp_path / "study.toml").write_text(study)
    sweep = Sweep.from_toml(tmp_path / "study.toml")
    run_sweep(sweep, tmp_path / "out", workers=0, progress=False)
    return read_store(tmp_path / "out")


@pytest.mark.parametrize(
    ("key", "values", "method"),
    [
        ("immersion", [0.05, 0.5], "sdm"),
        ("teeth", [2, 4], "zoa"),
        ("pitch_variation_deg", [0.0, 12.0], "spectral"),
        ("helix_deg", [0.0, 30.0], "spectral"),
        ("kt", [5.0e8, 8.0e8], "zoa"),
        ("kr", [1.0e8, 3.0e8], "zoa"),
    ],
)
def test_a_two_point_milling_sweep_equals_the_direct_calls(tmp_path, key, values, method):
    results = _run(tmp_path, _study(f"cut.{key}", values, method))
    assert list(results.status) == [FINISHED, FINISHED]
    for i, value in enumerate(values):
        cut = _cut(**{**BASE, key: value})
        if method in ("sdm", "spectral"):
            direct = milling_stability(_structure(), cut, SPEEDS, method=method, point="tool")
            envelope = direct.b_lim_m
        elif method == "zoa":
            direct = zoa_lobes(_structure(), cut, speed_rpm=SPEEDS, point="tool")
            envelope = direct.envelope_at(SPEEDS)
        else:
            direct = multi_frequency_lobes(_structure(), cut, speed_rpm=SPEEDS, harmonics=2, point="tool")
            envelope = direct.envelope_at(SPEEDS)
        assert_allclose(results.outputs["b_lim_min"][i], direct.b_lim_min_m, rtol=1e-12)
        assert_allclose(results.outputs["chatter_freq_hz"][i], direct.chatter_freq_hz_at_min, rtol=1e-12)
        assert_allclose(results.outputs["envelope"][i], envelope, rtol=1e-12)
    # the swept value changes the limit: the sweep did reach the cut
    assert not np.allclose(results.outputs["envelope"][0], results.outputs["envelope"][1], rtol=1e-6)


def test_a_fractional_number_of_teeth_fails_its_point_with_the_model_files_message(tmp_path):
    results = _run(tmp_path, _study("cut.teeth", [2.5], "zoa"))
    assert list(results.status) == [FAILED]
    assert "[cut].teeth: expected an integer >= 1, got 2.5" in results.errors[0]


def test_an_unknown_milling_method_is_refused_naming_the_key(tmp_path):
    (tmp_path / "mill.toml").write_text(MODEL)
    (tmp_path / "study.toml").write_text(_study("cut.kt", [6e8], "fft"))
    with pytest.raises(ConfigError, match=r"record.method: expected one of \['spectral', 'sdm', 'zoa', 'multi-fr"):
        Sweep.from_toml(tmp_path / "study.toml")


def test_pitch_variation_needs_an_even_number_of_teeth(tmp_path):
    from chatterlab.io import load_model

    path = tmp_path / "mill.toml"
    path.write_text(MODEL.replace("teeth = 4", "teeth = 3"))
    with pytest.raises(ConfigError, match=r"\[cut\]\.pitch_variation_deg: expected an even number of teeth"):
        load_model(path)
    path.write_text(MODEL.replace("pitch_variation_deg = 0.0", "pitch_variation_deg = 10.0"))
    assert_allclose(load_model(path).cut.tool.pitch_deg, [100.0, 80.0, 100.0, 80.0], rtol=1e-15)
