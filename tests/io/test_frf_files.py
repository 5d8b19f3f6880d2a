"""CSV and CutPro .frf files: round trips, units and forms, the sign check, and every bad input."""

import warnings

import numpy as np
import pytest
from numpy.testing import assert_allclose

from chatterlab.dynamics import FRF
from chatterlab.errors import ConfigError, DataFormatError
from chatterlab.io import read_frf, write_frf

# SDOF: k = 1e7 N/m, f_n = 100 Hz, zeta = 0.05 (e^{+jωt}: Im G < 0 at resonance)
K, FN, ZETA = 1.0e7, 100.0, 0.05
M = K / (2 * np.pi * FN) ** 2
C = 2 * ZETA * np.sqrt(K * M)


def sdof(freq_hz, form="receptance"):
    w = 2 * np.pi * np.asarray(freq_hz, dtype=float)
    g = 1.0 / (K - M * w**2 + 1j * C * w)
    return g * (1j * w) ** {"receptance": 0, "mobility": 1, "inertance": 2}[form]


def sdof_frf(freq_hz, form="receptance", name="tool.y"):
    return FRF(freq_hz, sdof(freq_hz, form)[None, None, :], form, (name,), (name,))


FREQ = np.linspace(0.0, 400.0, 801)


@pytest.mark.parametrize("form", ["receptance", "mobility", "inertance"])
def test_csv_round_trip_is_exact_in_every_form(tmp_path, form):
    original = sdof_frf(FREQ, form)
    path = tmp_path / "meas.csv"
    write_frf(path, original)
    back = read_frf(path, form=form)
    assert back.form == form and back.outputs == ("tool.y",) and back.inputs == ("tool.y",)
    assert_allclose(back.freq_hz, FREQ, rtol=0, atol=0)
    assert_allclose(back.values, original.values, rtol=1e-15, atol=0)


def test_csv_keeps_channel_names_with_spaces(tmp_path):
    path = tmp_path / "oriented.csv"
    write_frf(path, FRF(FREQ, sdof(FREQ)[None, None, :], "receptance", ("oriented",), ("cutting force",)))
    path.write_text("# it's measured on the lathe\n" + path.read_text())
    g = read_frf(path)
    assert g.outputs == ("oriented",) and g.inputs == ("cutting force",)


def test_csv_inertance_is_converted_to_the_analytic_receptance_and_0_hz_dropped(tmp_path):
    path = tmp_path / "acc.csv"
    write_frf(path, sdof_frf(FREQ, "inertance"))
    with pytest.warns(UserWarning, match="0 Hz point cannot be converted"):
        g = read_frf(path)
    assert g.form == "receptance"
    assert_allclose(g.freq_hz, FREQ[1:], rtol=0, atol=0)
    assert_allclose(g.values[0, 0], sdof(FREQ[1:]), rtol=1e-12, atol=0)
    # the peak of a receptance at resonance: -1/(2ζk)
    assert_allclose(g["tool.y", "tool.y"][FREQ[1:] == FN].imag, [-1 / (2 * ZETA * K)], rtol=1e-12)


@pytest.mark.parametrize(
    ("unit", "form", "scale"),
    [
        ("mm/N", "receptance", 1e-3),
        ("um/N", "receptance", 1e-6),
        ("µm/N", "receptance", 1e-6),
        ("m/(s·N)", "mobility", 1.0),
        ("mm/s/N", "mobility", 1e-3),
        ("m/(s^2*N)", "inertance", 1.0),
        ("(m/s²)/N", "inertance", 1.0),
        ("g/N", "inertance", 9.80665),
    ],
)
def test_csv_units_scale_to_si_and_imply_the_form(tmp_path, unit, form, scale):
    f = np.array([50.0, 100.0, 150.0])
    h = sdof(f, form) / scale
    path = tmp_path / "u.csv"
    rows = "".join(f"{a!r},{z.real!r},{z.imag!r}\n" for a, z in zip(f.tolist(), h.tolist()))
    path.write_text(f"# unit={unit}\nfreq_hz,re,im\n{rows}", encoding="utf-8")
    g = read_frf(path, form=form)
    assert g.form == form
    assert_allclose(g.values[0, 0], sdof(f, form), rtol=1e-14, atol=0)


def test_csv_columns_in_any_order_extra_columns_ignored(tmp_path):
    path = tmp_path / "c.csv"
    path.write_text("# form=receptance\n im , freq_hz,coherence, re\n-2e-7, 10, 0.99, 1e-7\n-3e-7, 20, 0.98, 2e-7\n")
    g = read_frf(path)
    assert_allclose(g.freq_hz, [10.0, 20.0], rtol=0)
    assert_allclose(g.values[0, 0], [1e-7 - 2e-7j, 2e-7 - 3e-7j], rtol=1e-15)


def test_csv_without_declarations_is_a_receptance_in_m_per_n(tmp_path):
    path = tmp_path / "plain.csv"
    path.write_text("freq_hz,re,im\n1.5,2.5e-8,-1e-9\n")
    g = read_frf(path)
    assert g.form == "receptance" and g.values.shape == (1, 1, 1)
    assert_allclose(g.values[0, 0, 0], 2.5e-8 - 1e-9j, rtol=1e-15)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (
            "freq_hz,re,im\n100,1e-7,-1e-7\n250.0,1,-1\n250.0,1,-1\n",
            r"meas\.csv:4: frequency 250\.0 Hz is not above the previous 250\.0 Hz",
        ),
        (
            "freq_hz,re,im\n100,1e-7,-1e-7\n90,1e-7,-1e-7\n",
            r"meas\.csv:3: frequency 90\.0 Hz is not above the previous 100\.0 Hz",
        ),
        ("# a comment\nfreq_hz,re,im\n10,1e-7,abc\n", r"meas\.csv:3: column 'im': expected a number"),
        ("freq_hz,re,im\n10,nan,1\n", r"meas\.csv:2: column 're': nan is not a finite number"),
        ("freq_hz,re\n10,1e-7\n", r"meas\.csv:1: the header row must name the columns freq_hz,re,im; missing im"),
        ("freq_hz,re,im\n10,1e-7,-1e-7\n20,1e-7\n", r"meas\.csv:3: expected 3 columns like the header row, got 2"),
        ("", r"meas\.csv: the file is empty"),
        ("# only a comment\n\n", r"meas\.csv: the file is empty"),
        ("freq_hz,re,im\n", r"meas\.csv: no data rows after the header"),
        ("freq_hz,re,im\n-5,1e-7,-1e-7\n", r"meas\.csv:2: frequency -5\.0 Hz is negative"),
        ("10,1e-7,-1e-7\n", r"meas\.csv:1: the header row must name the columns"),
        (
            "# form=receptance unit=mm/(s*N)\nfreq_hz,re,im\n10,1,1\n",
            r"meas\.csv:1: unit 'mm/\(s\*N\)' is a mobility unit, but the file declares form=receptance",
        ),
        ("# unit=furlong/N\nfreq_hz,re,im\n10,1,1\n", r"meas\.csv:1: unknown unit; expected e\.g\. m/N"),
        ("# form=compliance\nfreq_hz,re,im\n10,1,1\n", r"meas\.csv:1: form= expected one of \['receptance'"),
    ],
)
def test_bad_csv_is_refused_naming_file_and_line(tmp_path, text, message):
    path = tmp_path / "meas.csv"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(DataFormatError, match=message):
        read_frf(path)


def test_an_inertance_at_0_hz_only_has_no_receptance(tmp_path):
    path = tmp_path / "dc.csv"
    path.write_text("# form=inertance\nfreq_hz,re,im\n0,1,0\n")
    with (
        pytest.warns(UserWarning, match="0 Hz point"),
        pytest.raises(DataFormatError, match=r"dc\.csv: .*no frequencies left above 0 Hz"),
    ):
        read_frf(path)


def test_cutpro_round_trip_is_exact_and_tab_separated(tmp_path):
    original = sdof_frf(FREQ)
    path = tmp_path / "tool.frf"
    write_frf(path, original)
    first = path.read_text().splitlines()[1]
    assert first.count("\t") == 2
    back = read_frf(path)
    assert back.form == "receptance"
    assert_allclose(back.values, original.values, rtol=1e-15, atol=0)
    assert_allclose(back.freq_hz, FREQ, rtol=0, atol=0)


def test_cutpro_writes_a_mobility_as_receptance(tmp_path):
    f = np.linspace(10.0, 300.0, 30)
    path = tmp_path / "mob.frf"
    write_frf(path, sdof_frf(f, "mobility"))
    assert_allclose(read_frf(path).values[0, 0], sdof(f), rtol=1e-14, atol=0)


def test_cutpro_is_lenient_on_whitespace_comments_and_a_header_line(tmp_path):
    path = tmp_path / "cp.frf"
    path.write_text("% exported\nFreq\tReal\tImag\n  10.0   1e-7\t-2e-7 \n\n20.0\t\t2e-7  -3e-7\n# end\n")
    g = read_frf(path)
    assert_allclose(g.freq_hz, [10.0, 20.0], rtol=0)
    assert_allclose(g.values[0, 0], [1e-7 - 2e-7j, 2e-7 - 3e-7j], rtol=1e-15)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("10\t1e-7\t-1e-7\n10\t1e-7\t-1e-7\n", r"tool\.frf:2: frequency 10\.0 Hz is not above the previous 10\.0 Hz"),
        ("10\t1e-7\t-1e-7\n20\t1e-7\n", r"tool\.frf:2: expected 3 columns \(frequency in Hz, real, imaginary\), got 2"),
        ("10\t1e-7\t-1e-7\n20\t1e-7\tx\n", r"tool\.frf:2: column 'imaginary': expected a number"),
        ("Freq Real Imag\n", r"tool\.frf: the file is empty"),
        ("", r"tool\.frf: the file is empty"),
        ("-1\t1e-7\t-1e-7\n", r"tool\.frf:1: frequency -1\.0 Hz is negative"),
    ],
)
def test_bad_cutpro_file_is_refused_naming_file_and_line(tmp_path, text, message):
    path = tmp_path / "tool.frf"
    path.write_text(text)
    with pytest.raises(DataFormatError, match=message):
        read_frf(path)


def test_a_receptance_in_the_other_time_convention_is_refused(tmp_path):
    path = tmp_path / "conj.csv"
    conjugated = FRF(FREQ, sdof(FREQ).conj()[None, None, :])
    write_frf(path, conjugated)
    with pytest.raises(
        DataFormatError,
        match=r"conj\.csv: .* at 99\.5 Hz has a positive imaginary part at its peak.*e\^\(-jωt\).*--convention minus",
    ):
        read_frf(path)


def test_a_receptance_in_chatterlab_convention_reads_without_warning(tmp_path):
    path = tmp_path / "ok.csv"
    write_frf(path, sdof_frf(FREQ))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        read_frf(path)


def test_format_from_suffix_or_given(tmp_path):
    path = tmp_path / "data.txt"
    with pytest.raises(ConfigError, match=r"data\.txt: cannot tell the FRF file format from the suffix '\.txt'"):
        write_frf(path, sdof_frf(FREQ))
    write_frf(path, sdof_frf(FREQ), format="csv")
    assert_allclose(read_frf(path, format="csv").values, sdof_frf(FREQ).values, rtol=1e-15)
    with pytest.raises(ConfigError, match="format: expected one of"):
        read_frf(path, format="xlsx")
    with pytest.raises(ConfigError, match="form: expected one of"):
        read_frf(path, format="csv", form="compliance")


def test_a_multichannel_frf_does_not_fit_a_csv(tmp_path):
    two = FRF(FREQ, np.stack([sdof(FREQ), sdof(FREQ)])[:, None, :])
    with pytest.raises(DataFormatError, match=r"two\.csv: a CSV file holds one response, got 2 outputs × 1 inputs"):
        write_frf(tmp_path / "two.csv", two)
    assert list(tmp_path.iterdir()) == []  # written whole or not at all


def test_a_failed_write_leaves_the_old_file(tmp_path):
    path = tmp_path / "keep.frf"
    write_frf(path, sdof_frf(FREQ))
    before = path.read_bytes()
    with pytest.raises(DataFormatError):
        write_frf(path, FRF(FREQ, np.ones((2, 2, FREQ.size))))
    assert path.read_bytes() == before and len(list(tmp_path.iterdir())) == 1
