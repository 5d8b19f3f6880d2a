"""The compiled model of a study (io.ModelTemplate, studies.PointModels) against loading each point's data.

The reference is the loader itself: ``model_from_dict(set_path(data, {path: value}))`` — the same
machine, matrices and results (rtol 1e-12), and for a bad swept value the same one-line error.
"""

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from chatterlab.dynamics import modes
from chatterlab.errors import ConfigError
from chatterlab.io import ModelTemplate, model_from_dict
from chatterlab.paths import set_path
from chatterlab.studies import Record, evaluate_model
from chatterlab.studies.evaluate import PointModels, evaluate_machine

MODAL = {
    "structure": {
        "kind": "modal",
        "point": "tool",
        "directions": ["u", "w"],
        "modes": [
            {"freq_hz": 118.0, "zeta": 0.028, "k": 4.0e7, "direction": [1.0, 0.3]},
            {"freq_hz": 260.0, "zeta": 0.026, "m": 22.5, "direction": [0.8, -0.6]},
        ],
    },
    "cut": {"c0": 2.0e9, "beta_deg": 22.5, "normal": "u", "tangent": "w"},
}
MATRICES = {
    "structure": {
        "kind": "matrices",
        "dofs": ["x", "y"],
        "M": [[2.0, 0.0], [0.0, 3.0]],
        "D": [[80.0, -10.0], [-10.0, 60.0]],
        "K": [[4.0e6, -1.0e6], [-1.0e6, 5.0e6]],
        "points": {"tool": {"directions": ["x", "y"], "matrix": [[1.0, 0.0], [0.0, 1.0]]}},
    },
    "cut": {"c0": 1.0e9, "normal": [1.0, 0.0], "force": [0.8, 0.6]},
}
RECORD = Record(
    ("b_lim_min", "chatter_freq_hz", "envelope", "natural_freq_hz", "damping_ratio"),
    np.linspace(500.0, 5000.0, 60),
)
# (data, paths, values per point): every kind of swept number the template parses again, and a fallback.
CASES = {
    "modal: zeta, k, cut c0": (
        MODAL,
        ("structure.modes[0].zeta", "structure.modes[0].k", "cut.c0"),
        [(0.02, 3.5e7, 1.8e9), (0.035, 4.4e7, 2.3e9)],
    ),
    "modal: a frequency with a modal mass, a direction entry, beta": (
        MODAL,
        ("structure.modes[1].freq_hz", "structure.modes[1].direction[1]", "cut.beta_deg"),
        [(250.0, -0.5, 30.0), (275.0, -0.9, 15.0)],
    ),
    "modal: the structure alone": (MODAL, ("structure.modes[1].m",), [(18.0,), (30.0,)]),
    "modal: f and m of a mode given by its mass, f of one given by k, c0": (
        MODAL,
        ("structure.modes[1].freq_hz", "structure.modes[1].m", "structure.modes[0].freq_hz", "cut.c0"),
        [(250.0, 18.0, 121.0, 1.8e9), (275.0, 30.0, 110.0, 2.3e9)],
    ),
    "matrices (rebuilt whole)": (MATRICES, ("structure.K[0][0]", "cut.c0"), [(3.0e6, 1.2e9), (6.0e6, 0.8e9)]),
}


def _machines(name):
    data, paths, points = CASES[name]
    template = ModelTemplate(data, paths, source="m.toml")
    for values in points:
        reference = model_from_dict(set_path(data, dict(zip(paths, values))), source="m.toml")
        yield template.build(values), reference


@pytest.mark.parametrize("name", list(CASES))
def test_the_template_builds_the_machine_the_loader_builds(name):
    for built, reference in _machines(name):
        for matrix in ("M", "D", "K"):
            assert_allclose(getattr(built.structure, matrix), getattr(reference.structure, matrix), rtol=1e-12, atol=0)
        assert_allclose(built.structure.point("tool").matrix, reference.structure.point("tool").matrix, rtol=1e-12)
        assert_allclose(built.cut.normal, reference.cut.normal, rtol=1e-12, atol=1e-15)
        assert_allclose(built.cut.force, reference.cut.force, rtol=1e-12, atol=1e-15)
        assert_allclose([built.cut.c0, built.cut.factor], [reference.cut.c0, reference.cut.factor], rtol=1e-12)
        assert built.data == reference.data and built.point == reference.point
        assert_allclose(modes(built.system()).freq_hz, modes(reference.system()).freq_hz, rtol=1e-12)


PATCHED = [name for name in CASES if name.startswith("modal") and "direction" not in name]


@pytest.mark.parametrize("name", PATCHED)
def test_swept_modal_numbers_and_c0_are_patched_in_without_parsing_a_table(name, monkeypatch):
    """The same matrices and cut as the loader's, bit for bit, with no mode or cut table parsed per point."""
    from chatterlab.io import model_template

    data, paths, points = CASES[name]
    template = ModelTemplate(data, paths, source="m.toml")
    parsed = []
    for parser in ("_mode", "_cut_section", "_structure_of_modes"):
        monkeypatch.setattr(model_template, parser, lambda *args, parser=parser: parsed.append(parser))
    for values in points:
        built = template.build(values)
        reference = model_from_dict(set_path(data, dict(zip(paths, values))), source="m.toml")
        for matrix in ("M", "D", "K"):
            assert_array_equal(getattr(built.structure, matrix), getattr(reference.structure, matrix), err_msg=matrix)
        assert_array_equal(built.structure.point("tool").matrix, reference.structure.point("tool").matrix)
        assert (built.cut.c0, built.structure.dofs) == (reference.cut.c0, reference.structure.dofs)
        assert_array_equal(np.r_[built.cut.normal, built.cut.force], np.r_[reference.cut.normal, reference.cut.force])
    assert parsed == []


@pytest.mark.parametrize("name", list(CASES))
def test_a_point_of_the_compiled_model_records_what_the_loaded_one_does(name):
    data, paths, points = CASES[name]
    models = PointModels(data, paths, source="study.toml")
    for values in points:
        fast = evaluate_machine(models.build(values), RECORD)
        reference = evaluate_model(set_path(data, dict(zip(paths, values))), RECORD)
        assert set(fast) == set(reference)
        for column, value in reference.items():
            assert_allclose(fast[column], value, rtol=1e-12, atol=0, err_msg=column)


@pytest.mark.parametrize(
    ("path", "value", "message"),
    [
        (
            "structure.modes[0].zeta",
            -0.01,
            r"m\.toml: \[structure\.modes\]\[0\]\.zeta: expected a number >= 0, got -0\.01",
        ),
        ("structure.modes[1].m", 0.0, r"m\.toml: \[structure\.modes\]\[1\]\.m: expected a number > 0 kg, got 0"),
        ("cut.c0", float("nan"), r"m\.toml: \[cut\]\.c0: expected a number > 0 N/m², got nan"),
    ],
)
def test_a_bad_swept_value_gets_the_loaders_one_line_error(path, value, message):
    template = ModelTemplate(MODAL, (path,), source="m.toml")
    with pytest.raises(ConfigError, match=message) as from_template:
        template.build([value])
    with pytest.raises(ConfigError) as from_loader:
        model_from_dict(set_path(MODAL, {path: value}), source="m.toml")
    assert str(from_template.value) == str(from_loader.value)
    assert "\n" not in str(from_template.value)
    template.build([MODAL["cut"]["c0"] if path == "cut.c0" else 0.03])  # the template is unharmed


def test_the_base_data_is_never_modified():
    before = repr(MODAL)
    template = ModelTemplate(MODAL, ("structure.modes[0].zeta", "cut.c0"), source="m.toml")
    template.build([0.05, 1.0e9])
    assert repr(MODAL) == before
    assert template.base.structure.D[0, 0] != template.build([0.05, 1.0e9]).structure.D[0, 0]


def test_no_eigensolution_for_a_modal_model_when_no_modal_output_is_recorded(monkeypatch):
    """A lobe-only record of a modal model: no eigensolution at all (the oriented receptance in closed form,
    its poles deciding the stability check), no modes()."""
    import scipy.linalg

    from chatterlab.process import _oriented

    calls = []
    plain_eig = scipy.linalg.eig

    def counted(*args, **kwargs):
        calls.append(args[0].shape)
        return plain_eig(*args, **kwargs)

    monkeypatch.setattr(scipy.linalg, "eig", counted)
    _oriented._EIGEN.clear()
    models = PointModels(MODAL, ("structure.modes[0].zeta",), source="m.toml")
    calls.clear()
    lobes_only = Record(("b_lim_min", "envelope"), np.linspace(500.0, 5000.0, 60))
    out = evaluate_machine(models.build([0.031]), lobes_only)
    assert calls == []  # one (4, 4) before the closed form of a modal structure
    reference = evaluate_model(set_path(MODAL, {"structure.modes[0].zeta": 0.031}), RECORD)
    assert_allclose(out["b_lim_min"], reference["b_lim_min"], rtol=1e-12)
