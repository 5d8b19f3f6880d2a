"""``[cut] kind = "milling"`` in model files: the cutter and the cut, SI, with located errors."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from chatterlab.errors import ConfigError
from chatterlab.io import model_from_dict
from chatterlab.process import MillingCut, OrthogonalCut


def data(**cut):
    return {
        "structure": {
            "kind": "modal",
            "directions": ["x", "y", "z"],
            "modes": [{"freq_hz": 500.0, "zeta": 0.02, "k": 1e7, "direction": [0.0, 1.0, 0.0]}],
        },
        "cut": {"kind": "milling", "teeth": 4, "diameter": 0.016, "kt": 6e8, "kr": 2e8, **cut},
    }


def test_a_milling_cut_with_its_tool_immersion_and_directions():
    model = model_from_dict(
        data(immersion=0.25, mode="up", pitch_deg=[80, 100, 80, 100], helix_deg=30.0, directions=["z", "y"])
    )
    cut = model.cut
    assert isinstance(cut, MillingCut)
    assert_allclose(cut.radial_depth, 0.004, rtol=1e-12)
    assert cut.mode == "up" and cut.directions == ("z", "y") and cut.tool.teeth == 4
    assert model_from_dict(data(radial_depth=0.002)).cut.directions == ("x", "y")
    assert_allclose(np.asarray(cut.tool.pitch_deg), [80, 100, 80, 100], rtol=1e-12)
    assert cut.tool.helix_deg == 30.0 and cut.ka == 0.0
    # the default cut kind stays turning
    turning = data()
    turning["cut"] = {"c0": 1e9, "normal": [0.0, 1.0, 0.0], "force": [0.0, 1.0, 0.0]}
    # a point without x and y names its milling directions
    uvw = data(radial_depth=0.002)
    uvw["structure"]["directions"] = ["u", "v", "w"]
    with pytest.raises(ConfigError, match=r"\[cut\]: missing 'directions': the tool point 'tool' has directions"):
        model_from_dict(uvw)
    assert isinstance(model_from_dict(turning).cut, OrthogonalCut)


@pytest.mark.parametrize(
    ("cut", "message"),
    [
        ({"radial_depth": 0.002, "c0": 1e9}, r"<dict>: \[cut\]: unknown key 'c0'"),
        ({"immersion": 1.5}, r"\[cut\].immersion: expected a_e/D in \(0, 1\], got 1.5"),
        ({"radial_depth": 0.002, "teeth": 0}, r"\[cut\].teeth: expected an integer >= 1, got 0"),
        ({"radial_depth": 0.002, "directions": ["u", "y"]}, r"\[cut\].directions: expected directions of point"),
        ({"radial_depth": 0.002, "pitch_deg": [90, 90]}, r"\[cut\].pitch_deg: expected an array of shape \(4,\)"),
        ({"radial_depth": 0.02}, r"\[cut\]: radial_depth: a_e = 0.02 m is larger than the tool diameter"),
    ],
)
def test_bad_milling_keys_name_the_key(cut, message):
    with pytest.raises(ConfigError, match=message):
        model_from_dict(data(**cut))
