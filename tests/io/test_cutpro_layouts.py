"""CutPro ``.frf`` files as exporters write them: header on the first data line, unit labels, trailing tabs."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from chatterlab.cli import main
from chatterlab.dynamics import FRF
from chatterlab.errors import ConfigError, DataFormatError
from chatterlab.io import load_frf, read_frf, write_frf

# SDOF receptance: k = 1e7 N/m, f_n = 100 Hz, ζ = 0.05, e^{+jωt}
FREQ = np.array([20.0, 60.0, 95.5, 100.0, 104.5, 180.0, 400.0])
RATIO = FREQ / 100.0
TRUTH = 1.0 / (1e7 * (1 - RATIO**2 + 0.1j * RATIO))
OMEGA = 2 * np.pi * FREQ
G = 9.80665

# unit label → the numbers the file holds for TRUTH in that unit (mobility jωG, inertance -ω²G)
UNITS = {
    "m/N": TRUTH,
    "mm/N": TRUTH * 1e3,
    "um/N": TRUTH * 1e6,
    "µm/N": TRUTH * 1e6,
    "m/s/N": 1j * OMEGA * TRUTH,
    "mm/s/N": 1j * OMEGA * TRUTH * 1e3,
    "m/s^2/N": -(OMEGA**2) * TRUTH,
    "g/N": -(OMEGA**2) * TRUTH / G,
}


def _exporter_text(values, unit: str, header=("Freq", "Hz", "Real", "{unit}", "Imag", "Real")) -> str:
    lines = [f"{f!r}\t{z.real!r}\t{z.imag!r}\t" for f, z in zip(FREQ.tolist(), values.tolist())]
    lines[0] += "\t".join(h.format(unit=unit) for h in header) + "\t"
    return "\n".join(lines) + "\n"


def _clean_text(values) -> str:
    return "".join(f"{f!r}\t{z.real!r}\t{z.imag!r}\n" for f, z in zip(FREQ.tolist(), values.tolist()))


@pytest.mark.parametrize("unit", list(UNITS))
def test_exporter_layout_each_unit_reads_the_same_receptance_as_the_clean_layout(tmp_path, unit):
    clean = tmp_path / "clean.frf"
    clean.write_text(_clean_text(TRUTH), encoding="utf-8")
    exported = tmp_path / "exported.frf"
    exported.write_text(_exporter_text(UNITS[unit], unit), encoding="utf-8")
    reference = load_frf(clean)
    got = load_frf(exported)
    assert reference.notes == ()
    assert_allclose(got.frf.freq_hz, reference.frf.freq_hz, rtol=1e-12, atol=0)
    assert_allclose(got.frf.values, reference.frf.values, rtol=1e-12, atol=0)
    assert_allclose(got.frf.values[0, 0], TRUTH, rtol=1e-12, atol=0)
    assert got.frf.form == "receptance"
    assert got.notes == (f"read the exporter's layout: header on line 1 after the data, unit {unit}",)


def test_exporter_layout_keeps_the_file_form_when_asked(tmp_path):
    path = tmp_path / "mobility.frf"
    path.write_text(_exporter_text(UNITS["mm/s/N"], "mm/s/N"), encoding="utf-8")
    got = read_frf(path, form="mobility")
    assert got.form == "mobility"
    assert_allclose(got.values[0, 0], 1j * OMEGA * TRUTH, rtol=1e-12, atol=0)


def test_trailing_tabs_on_every_line_of_the_clean_layout_are_ignored(tmp_path):
    path = tmp_path / "tabs.frf"
    path.write_text(_clean_text(TRUTH).replace("\n", "\t\t\n"), encoding="utf-8")
    got = load_frf(path)
    assert_allclose(got.frf.values[0, 0], TRUTH, rtol=1e-12, atol=0)
    assert got.notes == ()


def test_header_with_extra_trailing_tokens_and_khz(tmp_path):
    header = ("Freq", "kHz", "Real", "{unit}", "Imag", "{unit}", "Real", "Imag", "FRF")
    text = _exporter_text(UNITS["mm/N"], "mm/N", header).splitlines(keepends=True)
    # the frequencies in kHz: every line's first cell divided by 1000
    lines = []
    for line in text:
        cells = line.split("\t")
        cells[0] = repr(float(cells[0]) / 1000.0)
        lines.append("\t".join(cells))
    path = tmp_path / "khz.frf"
    path.write_text("".join(lines), encoding="utf-8")
    got = load_frf(path)
    assert_allclose(got.frf.freq_hz, FREQ, rtol=1e-12, atol=0)
    assert_allclose(got.frf.values[0, 0], TRUTH, rtol=1e-12, atol=0)
    assert got.notes == ("read the exporter's layout: header on line 1 after the data, unit mm/N",)


def test_units_in_brackets_are_read(tmp_path):
    path = tmp_path / "brackets.frf"
    path.write_text(
        _exporter_text(UNITS["um/N"], "um/N", ("Freq", "[Hz]", "Real", "({unit})", "Imag")), encoding="utf-8"
    )
    got = load_frf(path)
    assert_allclose(got.frf.values[0, 0], TRUTH, rtol=1e-12, atol=0)
    assert got.notes == ("read the exporter's layout: header on line 1 after the data, unit um/N",)


def test_exporter_layout_without_a_unit_is_m_per_n_and_said(tmp_path):
    path = tmp_path / "nounit.frf"
    path.write_text(_exporter_text(TRUTH, "", ("Freq", "Real", "Imag")), encoding="utf-8")
    got = load_frf(path)
    assert_allclose(got.frf.values[0, 0], TRUTH, rtol=1e-12, atol=0)
    assert got.notes == ("read the exporter's layout: header on line 1 after the data, no unit given: m/N",)


def test_exporter_layout_is_checked_for_the_sign_convention(tmp_path):
    path = tmp_path / "minus.frf"
    path.write_text(_exporter_text(TRUTH.conj() * 1e3, "mm/N"), encoding="utf-8")
    with pytest.raises(DataFormatError, match=r"minus\.frf: the receptance .* positive imaginary part"):
        read_frf(path)
    got = read_frf(path, convention="minus")
    assert_allclose(got.values[0, 0], TRUTH, rtol=1e-12, atol=0)


@pytest.mark.parametrize(
    ("first_line", "message"),
    [
        ("20.0\t1e-7\t-1e-8\tFreq\tHz\tReal\tin/N\tImag\tReal\t", r"bad\.frf:1: unknown unit"),
        ("20.0\t1e-7\t-1e-8\tFreq\tHz\tReal\tmm/N\tImag\tm/N\t", r"bad\.frf:1: the header names two different"),
        ("20.0\t1e-7\t-1e-8\tFreq\t5.0\tReal\tmm/N\t", r"bad\.frf:1: expected 3 numbers .*then the header"),
    ],
)
def test_malformed_exporter_header_names_file_and_line_without_quoting_it(tmp_path, first_line, message):
    path = tmp_path / "bad.frf"
    path.write_text(first_line + "\n60.0\t2e-7\t-3e-8\t\n", encoding="utf-8")
    with pytest.raises(DataFormatError, match=message) as excinfo:
        read_frf(path)
    assert "in/N" not in str(excinfo.value) and "Freq" not in str(excinfo.value)


def test_a_header_on_a_later_data_line_is_refused_with_its_line(tmp_path):
    path = tmp_path / "late.frf"
    path.write_text("20.0\t1e-7\t-1e-8\t\n60.0\t2e-7\t-3e-8\tFreq\tHz\tReal\tm/N\t\n", encoding="utf-8")
    with pytest.raises(DataFormatError, match=r"late\.frf:2: expected 3 columns .* got 7$"):
        read_frf(path)


@pytest.mark.parametrize("layout", ["clean", "exporter"])
def test_write_then_read_round_trip_of_both_layouts(tmp_path, layout):
    frf = FRF(FREQ, TRUTH[None, None, :], "receptance", ("tool.x",), ("tool.x",))
    path = tmp_path / f"{layout}.frf"
    write_frf(path, frf, layout=layout)
    lines = path.read_text(encoding="utf-8").splitlines()
    assert len(lines) == FREQ.size
    if layout == "exporter":
        assert all(line.endswith("\t") for line in lines)
        assert lines[0].split("\t")[3:] == ["Freq", "Hz", "Real", "m/N", "Imag", "Real", ""]
    else:
        assert all(len(line.split("\t")) == 3 for line in lines)
    got = load_frf(path)
    assert_allclose(got.frf.freq_hz, FREQ, rtol=1e-12, atol=0)
    assert_allclose(got.frf.values[0, 0], TRUTH, rtol=1e-12, atol=0)
    expected = (
        ("read the exporter's layout: header on line 1 after the data, unit m/N",) if layout == "exporter" else ()
    )
    assert got.notes == expected


def test_exporter_layout_is_only_for_frf_files(tmp_path):
    frf = FRF(FREQ, TRUTH[None, None, :], "receptance", ("tool.x",), ("tool.x",))
    with pytest.raises(ConfigError, match=r"layout: 'exporter' is a layout of \.frf files; the format is 'csv'"):
        write_frf(tmp_path / "x.csv", frf, layout="exporter")
    with pytest.raises(ConfigError, match=r"layout: expected one of \['clean', 'exporter'\]"):
        write_frf(tmp_path / "x.frf", frf, layout="tabs")


def test_cli_frf_writes_the_exporter_layout(tmp_path, capsys):
    model = tmp_path / "m.toml"
    model.write_text(
        '[structure]\nkind = "modal"\ndirections = ["y"]\n[[structure.modes]]\nfreq_hz = 100.0\nzeta = 0.05\n'
        "k = 1.0e7\ndirection = [1.0]\n[cut]\nc0 = 1.0e9\nnormal = [1.0]\nforce = [1.0]\n",
        encoding="utf-8",
    )
    out = tmp_path / "out.frf"
    code = main(["frf", "--model", str(model), "--freq-hz", "50:150:10", "--out", str(out), "--frf-layout", "exporter"])
    assert code == 0, capsys.readouterr().err
    lines = out.read_text(encoding="utf-8").splitlines()
    assert lines[0].endswith("\tFreq\tHz\tReal\tm/N\tImag\tReal\t")
    got = load_frf(out)
    ratio = got.frf.freq_hz / 100.0
    assert_allclose(got.frf.values[0, 0], 1.0 / (1e7 * (1 - ratio**2 + 0.1j * ratio)), rtol=1e-9, atol=0)


def test_cli_frf_layout_exporter_with_a_csv_out_names_the_flag(tmp_path, capsys):
    model = tmp_path / "m.toml"
    model.write_text(
        '[structure]\nkind = "modal"\ndirections = ["y"]\n[[structure.modes]]\nfreq_hz = 100.0\nzeta = 0.05\n'
        "k = 1.0e7\ndirection = [1.0]\n",
        encoding="utf-8",
    )
    args = ["frf", "--model", str(model), "--freq-hz", "50:150:10", "--out", str(tmp_path / "o.csv")]
    assert main([*args, "--frf-layout", "exporter"]) == 2
    err = capsys.readouterr().err
    assert "--frf-layout: 'exporter' is a layout of .frf files" in err
    assert "Traceback" not in err


def test_cli_identify_writes_the_exporter_layout(tmp_path, capsys):
    model = tmp_path / "m.toml"
    model.write_text(
        '[structure]\nkind = "modal"\ndirections = ["y"]\n[[structure.modes]]\nfreq_hz = 100.0\nzeta = 0.05\n'
        "k = 1.0e7\ndirection = [1.0]\n",
        encoding="utf-8",
    )
    out = tmp_path / "id.frf"
    argv = ["identify", "--model", str(model), "--direction", "y", "--max-freq-hz", "200", "--rate", "2000"]
    code = main([*argv, "--form", "receptance", "--out", str(out), "--frf-layout", "exporter"])
    assert code == 0, capsys.readouterr().err
    lines = out.read_text(encoding="utf-8").splitlines()
    assert lines[0].endswith("\tFreq\tHz\tReal\tm/N\tImag\tReal\t")
    assert all(line.endswith("\t") for line in lines)
    got = load_frf(out)
    assert got.notes == ("read the exporter's layout: header on line 1 after the data, unit m/N",)
    # the swept-sine estimate near the resonance: |G(f_n)| = 1/(2ζk) = 1e-6 m/N
    near = (got.frf.freq_hz > 90) & (got.frf.freq_hz < 110)
    assert_allclose(np.max(np.abs(got.frf.values[0, 0, near])), 1e-6, rtol=0.1, atol=0)
