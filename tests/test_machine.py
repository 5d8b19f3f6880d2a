"""chatterlab.machine: the one machine type and the registry of model-file formats."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from numpy.testing import assert_allclose

import chatterlab.io
from chatterlab import machine
from chatterlab.dynamics import Structure
from chatterlab.errors import ConfigError, ModelError
from chatterlab.io import load_model, model_from_dict
from chatterlab.machine import Machine, format_builder, register_format
from chatterlab.models import CrossSlide


def _sdof(data, *, source, base_dir):
    """A toy format: ``[oscillator] k, m, zeta`` → an SDOF machine at point ``tool`` (direction x)."""
    table = data["oscillator"]
    k, m, zeta = table["k"], table["m"], table["zeta"]
    if k <= 0:
        raise ConfigError(f"{source}: [oscillator].k: expected a number > 0 N/m, got {k!r}")
    structure = Structure.from_modal([np.sqrt(k / m) / (2 * np.pi)], [zeta], k=[k], directions=("x",), point="tool")
    return Machine(structure, data=data, source=source, base_dir=base_dir, builder=_sdof)


@pytest.fixture
def registry(monkeypatch):
    """The registry with the built-in formats, restored after the test."""
    format_builder("cross-slide")
    monkeypatch.setattr(machine, "_FORMATS", dict(machine._FORMATS))
    return machine._FORMATS


def test_a_registered_format_is_loaded_and_rebuilt_through_its_builder(registry, tmp_path):
    register_format("sdof", _sdof)
    path = tmp_path / "osc.toml"
    path.write_text('[model]\nformat = "sdof"\n[oscillator]\nk = 4.0e6\nm = 10.0\nzeta = 0.02\n', encoding="utf-8")
    osc = load_model(path)
    assert isinstance(osc, Machine) and osc.builder is _sdof and osc.base_dir == str(tmp_path)
    assert_allclose(osc.structure.K, [[4.0e6]], rtol=1e-12)
    stiffer = osc.with_value("oscillator.k", 9.0e6)  # f = √(k/m)/2π: 3/2 of the frequency
    assert_allclose(
        np.sqrt(np.diag(stiffer.structure.K) / np.diag(stiffer.structure.M)),
        1.5 * np.sqrt(np.diag(osc.structure.K) / np.diag(osc.structure.M)),
        rtol=1e-12,
    )
    with pytest.raises(ConfigError, match=r"osc\.toml: \[oscillator\]\.k: expected a number > 0 N/m, got -1\.0"):
        osc.with_value("oscillator.k", -1.0)


def test_an_unknown_format_names_the_registered_ones(registry):
    register_format("sdof", _sdof)
    expected = r"^x\.toml: \[model\]\.format: expected 'cross-slide' or 'sdof', got 'lathe'$"
    with pytest.raises(ConfigError, match=expected):
        model_from_dict({"model": {"format": "lathe"}}, source="x.toml")


def test_a_format_name_belongs_to_one_builder(registry):
    register_format("sdof", _sdof)
    register_format("sdof", _sdof)  # the same builder again: no change
    with pytest.raises(ValueError, match="'sdof' is already built by"):
        register_format("sdof", lambda data, **kw: None)
    with pytest.raises(ValueError, match="non-empty format name"):
        register_format("", _sdof)


def test_the_built_in_format_is_found_without_importing_models_first():
    # io knows no model: importing it leaves chatterlab.models alone; asking for the format imports it.
    code = (
        "import sys, chatterlab.io, chatterlab.machine as m\n"
        "assert 'chatterlab.models' not in sys.modules, 'io imported models'\n"
        "m.format_builder('cross-slide')\n"
        "assert 'chatterlab.models' in sys.modules and 'cross-slide' in m.formats()\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, timeout=120)


def test_one_machine_type():
    assert chatterlab.io.MachineModel is Machine and issubclass(CrossSlide, Machine)
    hand_made = Machine(Structure.from_modal([100.0], [0.01], k=[1e7], directions=("x",), point="tool"))
    assert hand_made.system(with_drive=True) is hand_made.structure
    assert repr(hand_made) == "Machine(source='<dict>', point='tool', n_dof=1, cut=none, drives=[])"
    with pytest.raises(ModelError, match="with_value: this machine was not built from model-file data"):
        hand_made.with_value("structure.k", 2e7)
