"""A study point at the cost of its physics: the lean evaluation and the path template give the
numbers of the full chain (``lobes`` + ``modes`` on a model re-parsed from its TOML)."""

import copy
import tomllib

import numpy as np
import pytest
from numpy.testing import assert_allclose

from chatterlab.dynamics import modes
from chatterlab.io import load_model, model_from_dict
from chatterlab.paths import PathTemplate, set_path
from chatterlab.process import lobes
from chatterlab.studies import Record, evaluate_model

TWO_MODES = """
[structure]
kind = "modal"
point = "tool"
directions = ["u", "w"]
[[structure.modes]]
freq_hz = {f0}
zeta = {zeta0}
k = 4.0e7
direction = [1.0, 0.3]
[[structure.modes]]
freq_hz = 260.0
zeta = 0.026
k = {k1}
direction = [0.8, -0.6]
[cut]
c0 = {c0}
beta_deg = 22.5
normal = "u"
tangent = "w"
"""
BASE = {"f0": 118.0, "zeta0": 0.028, "k1": 6.0e7, "c0": 2.0e9}
PATHS = {"f0": "structure.modes[0].freq_hz", "zeta0": "structure.modes[0].zeta", "k1": "structure.modes[1].k"}
POINT = {"f0": 131.5, "zeta0": 0.041, "k1": 5.1e7}
RECORD = Record(
    ("b_lim_min", "chatter_freq_hz", "envelope", "natural_freq_hz", "damping_ratio"),
    np.linspace(500.0, 5000.0, 60),
    n_modes=3,
)


@pytest.fixture(scope="module")
def base_data():
    return tomllib.loads(TWO_MODES.format(**BASE))


def test_template_substitutes_like_set_path_and_shares_the_rest(base_data):
    before = copy.deepcopy(base_data)
    template = PathTemplate(base_data, [PATHS[k] for k in POINT])
    data = template.substitute(list(POINT.values()))
    assert data == set_path(base_data, {PATHS[k]: v for k, v in POINT.items()})
    assert base_data == before  # the base data untouched
    assert data["cut"] is base_data["cut"]  # what no path changes is shared, not copied
    assert data["structure"]["modes"][0] is not base_data["structure"]["modes"][0]


def test_template_model_equals_the_model_reparsed_from_its_toml(tmp_path, base_data):
    template = PathTemplate(base_data, [PATHS[k] for k in POINT])
    built = model_from_dict(template.substitute(list(POINT.values())))
    file = tmp_path / "point.toml"
    file.write_text(TWO_MODES.format(**{**BASE, **POINT}))
    reparsed = load_model(file)
    for name in ("M", "D", "K"):
        assert_allclose(getattr(built.structure, name), getattr(reparsed.structure, name), rtol=1e-15, atol=0)
    assert_allclose(built.structure.point("tool").matrix, reparsed.structure.point("tool").matrix, rtol=1e-15)
    assert_allclose(
        [built.cut.c0, *built.cut.normal, *built.cut.force],
        [reparsed.cut.c0, *reparsed.cut.normal, *reparsed.cut.force],
        rtol=1e-15,
    )


def test_template_refuses_a_missing_path(base_data):
    from chatterlab.errors import ConfigError

    with pytest.raises(ConfigError, match=r"structure\.modes has 2 entries, no index 5"):
        PathTemplate(base_data, ["structure.modes[5].zeta"])


def test_lean_evaluation_equals_the_full_lobes_and_modes(tmp_path, base_data):
    """evaluate_model (lobe_envelope, one modal analysis) = lobes().envelope_at / b_lim_min_m and modes()."""
    data = PathTemplate(base_data, [PATHS[k] for k in POINT]).substitute(list(POINT.values()))
    out = evaluate_model(data, RECORD)
    file = tmp_path / "point.toml"
    file.write_text(TWO_MODES.format(**{**BASE, **POINT}))
    model = load_model(file)
    system = model.system(with_drive=True)
    full = lobes(system, model.cut, speed_rpm=RECORD.speed_rpm, point=model.point)
    m = modes(system)
    assert_allclose(out["envelope"], full.envelope_at(RECORD.speed_rpm), rtol=1e-12, atol=0)
    assert_allclose(out["b_lim_min"], full.b_lim_min_m, rtol=1e-12)
    assert_allclose(out["chatter_freq_hz"], full.chatter_freq_hz_at_min, rtol=1e-12)
    assert_allclose(out["natural_freq_hz"], [*m.freq_hz, np.nan], rtol=1e-12)
    assert_allclose(out["damping_ratio"], [*m.zeta, np.nan], rtol=1e-12)
    # and the physics: the first mode moved to the point's 131.5 Hz, ζ = 0.041 (light coupling)
    assert_allclose(out["natural_freq_hz"][0], 131.5, rtol=1e-9)
    assert_allclose(out["damping_ratio"][0], 0.041, rtol=1e-9)
