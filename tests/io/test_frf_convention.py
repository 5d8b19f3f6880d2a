"""The e^(-jωt) time convention: refused unless given, conjugated with convention='minus' (API and CLI)."""

import json

import numpy as np
import pytest
from numpy.testing import assert_allclose

from chatterlab.cli import main
from chatterlab.dynamics import FRF
from chatterlab.errors import DataFormatError
from chatterlab.io import load_frf, read_frf, write_frf

# SDOF at the tool: k = 2e7 N/m, f_n = 500 Hz, ζ = 0.03 (e^{+jωt}: Im G < 0 at resonance)
K, FN, ZETA = 2.0e7, 500.0, 0.03
FREQ = np.linspace(1.0, 1500.0, 3000)


def receptance(freq_hz):
    w = 2 * np.pi * freq_hz
    wn = 2 * np.pi * FN
    return 1.0 / (K * (1 - (w / wn) ** 2 + 2j * ZETA * w / wn))


@pytest.fixture
def files(tmp_path):
    """The same measurement written in e^{+jωt} (right.csv) and e^{-jωt} (conj.csv)."""
    right, conj = tmp_path / "right.csv", tmp_path / "conj.csv"
    write_frf(right, FRF(FREQ, receptance(FREQ)[None, None, :], "receptance", ("tool.y",), ("tool.y",)))
    write_frf(conj, FRF(FREQ, receptance(FREQ).conj()[None, None, :], "receptance", ("tool.y",), ("tool.y",)))
    return right, conj


def test_an_e_minus_file_is_refused_naming_the_file_and_the_way_out(files):
    _, conj = files
    with pytest.raises(
        DataFormatError,
        match=r"conj\.csv: the receptance tool\.y/tool\.y at 499\.\d* Hz has a positive "
        r"imaginary part.*convention='minus'",
    ):
        read_frf(conj)


def test_convention_minus_conjugates_and_says_so(files):
    right, conj = files
    loaded = load_frf(conj, convention="minus")
    assert_allclose(loaded.frf.values, read_frf(right).values, rtol=1e-15, atol=0)
    assert loaded.notes == ("conjugated: read as the e^(-jωt) time convention (convention='minus')",)
    # plus takes the values as they are: the conjugate, unchanged
    assert_allclose(read_frf(conj, convention="plus").values[0, 0], receptance(FREQ).conj(), rtol=1e-15, atol=0)


def test_convention_minus_on_an_e_plus_file_warns(files):
    right, _ = files
    with pytest.warns(UserWarning, match=r"right\.csv: convention='minus' was given.*probably e\^\(\+jωt\) already"):
        read_frf(right, convention="minus")


def test_bad_convention_value_is_refused(files):
    right, _ = files
    with pytest.raises(ValueError, match=r"convention: expected one of \['plus', 'minus'\]"):
        read_frf(right, convention="negative")


def _numbers(data) -> np.ndarray:
    """Every number of a JSON document, in order (None → NaN)."""
    if isinstance(data, dict):
        return np.concatenate([_numbers(data[k]) for k in sorted(data)] or [np.empty(0)])
    if isinstance(data, list):
        return np.concatenate([_numbers(v) for v in data] or [np.empty(0)])
    if isinstance(data, (int, float)) and not isinstance(data, bool):
        return np.array([float(data)])
    if data is None:
        return np.array([np.nan])
    return np.empty(0)


def _lobes_json(tmp_path, name, *args):
    out = tmp_path / f"{name}.json"
    code = main(
        ["lobes", *args, "--c0", "1e9", "--speed-rpm", "2000:20000", "--speed-points", "300", "--json", str(out)]
    )
    return code, (json.loads(out.read_text()) if code == 0 else None)


def test_cli_refuses_an_e_minus_file_and_reads_it_with_convention_minus(files, tmp_path, capsys):
    right, conj = files
    code, _ = _lobes_json(tmp_path, "refused", "--frf", str(conj))
    err = capsys.readouterr().err
    assert code == 2 and "conj.csv: the receptance tool.y/tool.y" in err and "--convention minus" in err
    assert len(err.strip().splitlines()) == 1

    _, expected = _lobes_json(tmp_path, "right", "--frf", str(right))
    code, converted = _lobes_json(tmp_path, "minus", "--frf", str(conj), "--convention", "minus")
    assert code == 0
    assert "conjugated: read as the e^(-jωt) time convention" in capsys.readouterr().err
    assert_allclose(_numbers(converted), _numbers(expected), rtol=1e-12, atol=0)
    # taking the conjugate as it is gives other lobes: the speeds of eq. 8 depend on the phase
    _, taken_as_is = _lobes_json(tmp_path, "plus", "--frf", str(conj), "--convention", "plus")
    assert not np.allclose(taken_as_is["speed_rpm_at_min"], expected["speed_rpm_at_min"], rtol=1e-3)
