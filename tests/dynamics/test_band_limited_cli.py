"""``chatterlab frf`` and ``modes`` on a model that takes the band-limited path report its accuracy."""

import re

import numpy as np
import pytest
from numpy.testing import assert_allclose

from chatterlab.cli import main
from chatterlab.dynamics import Point, Structure, frf, modes
from chatterlab.io import dump_model, model_data, read_frf


@pytest.fixture
def chain(tmp_path, monkeypatch):
    """Four 2 kg masses in a chain of 1e6 N/m springs from the ground, a damper of 800 N·s/m on the
    second (non-proportional); the tool point is the last mass.  The threshold is lowered so that
    this small model takes the band-limited path."""
    monkeypatch.setattr("chatterlab.dynamics.band_limited.BAND_LIMITED_MIN_DOF", 3)
    k = 1e6
    K = k * (2 * np.eye(4) - np.eye(4, k=1) - np.eye(4, k=-1))
    K[3, 3] = k
    D = 2.0 * np.eye(4)
    D[1, 1] += 800.0
    tool = Point("tool", ("x",), np.eye(4)[[3]])
    structure = Structure(2.0 * np.eye(4), D, K, points={"tool": tool})
    path = tmp_path / "chain.toml"
    dump_model(path, model_data(structure))
    return structure, path


def test_frf_command_prints_the_band_limited_accuracy(chain, tmp_path, capsys):
    structure, path = chain
    out = tmp_path / "g.csv"
    assert main(["frf", "--model", str(path), "--freq-hz", "0:100:0.5", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    match = re.search(
        r"band-limited \(4 DOFs\): (\d+) modes up to 200 Hz .* error estimate (\S+) of max \|H\|", printed
    )
    assert match, printed
    freq = np.arange(0.0, 100.25, 0.5)
    below = modes(structure, method="dense").freq_hz <= 200.0
    assert int(match.group(1)) == np.count_nonzero(below) == 3
    assert float(match.group(2)) <= 1e-6
    direct = frf(structure, freq, outputs=["tool.x"], inputs=["tool.x"], method="direct").values
    assert_allclose(read_frf(out).values, direct, rtol=1e-6, atol=1e-9 * np.max(np.abs(direct)))


def test_modes_command_says_up_to_where_the_roots_are_complete(chain, capsys):
    structure, path = chain
    assert main(["modes", "--model", str(path), "--count", "2"]) == 0
    printed = capsys.readouterr().out
    second = modes(structure, method="dense").freq_hz[1]
    match = re.search(r"band-limited \(4 DOFs\): every root up to (\S+) Hz", printed)
    assert match, printed
    assert_allclose(float(match.group(1)), second, rtol=1e-5)
