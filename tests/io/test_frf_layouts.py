"""CSV layouts from other software: tab and ';' separators, named headers, magnitude/phase — detected and said."""

import cmath
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from chatterlab.cli import main
from chatterlab.errors import DataFormatError
from chatterlab.io import load_frf, read_frf

# SDOF: k = 1e7 N/m, f_n = 100 Hz, ζ = 0.05, e^{+jωt}
FREQ = [20.0, 60.0, 95.5, 100.0, 104.5, 180.0, 400.0]
TRUTH = np.array([1.0 / (1e7 * (1 - (f / 100.0) ** 2 + 0.1j * f / 100.0)) for f in FREQ])


def _rows(sep: str, cells) -> str:
    return "".join(sep.join(cells(f, complex(z))) + "\n" for f, z in zip(FREQ, TRUTH))


def _cartesian(f, z, scale=1.0, comma=False):
    out = (repr(f), repr(z.real * scale), repr(z.imag * scale))
    return tuple(c.replace(".", ",") for c in out) if comma else out


def _polar(f, z, degrees):
    phase = cmath.phase(z)
    return repr(f), repr(abs(z)), repr(math.degrees(phase) if degrees else phase)


LAYOUTS = {
    "canonical": ("freq_hz,re,im\n" + _rows(",", _cartesian), None),
    "tab, named header": (
        "Frequency (Hz)\tReal\tImag\n" + _rows("\t", _cartesian),
        "read as real/imaginary from columns 'Frequency (Hz)', 'Real', 'Imag', separator tab",
    ),
    "semicolon, decimal comma": (
        "freq;re;im\n" + _rows(";", lambda f, z: _cartesian(f, z, comma=True)),
        "read as real/imaginary from columns 'freq', 're', 'im', separator ';', decimal comma",
    ),
    "semicolon, canonical names": ("freq_hz;re;im\n" + _rows(";", _cartesian), "read with separator ';'"),
    "magnitude/phase in degrees": (
        "Frequency (Hz),Magnitude (m/N),Phase (deg)\n" + _rows(",", lambda f, z: _polar(f, z, True)),
        (
            "read as magnitude/phase in degrees from columns 'Frequency (Hz)', 'Magnitude (m/N)', 'Phase (deg)', "
            "unit m/N from the header"
        ),
    ),
    "magnitude/phase in radians, semicolon": (
        "freq;mag;phase_rad\n" + _rows(";", lambda f, z: _polar(f, z, False)),
        "read as magnitude/phase in radians from columns 'freq', 'mag', 'phase_rad', separator ';'",
    ),
    "phase unit not stated, degrees": (
        "freq,mag,phase\n" + _rows(",", lambda f, z: _polar(f, z, True)),
        "read as magnitude/phase in degrees (unit not stated: some |phase| > 2π) from columns 'freq', 'mag', 'phase'",
    ),
    "phase unit not stated, radians": (
        "freq\tmagnitude\tphase\n" + _rows("\t", lambda f, z: _polar(f, z, False)),
        (
            "read as magnitude/phase in radians (unit not stated: every |phase| <= 2π) from columns 'freq', "
            "'magnitude', 'phase', separator tab"
        ),
    ),
    "frequency in kHz": (
        "Frequency (kHz),Real,Imag\n" + _rows(",", lambda f, z: (repr(f / 1000), repr(z.real), repr(z.imag))),
        "read as real/imaginary from columns 'Frequency (kHz)', 'Real', 'Imag'",
    ),
    "header units mm/N": (
        "Frequency [Hz],Real [mm/N],Imag [mm/N]\n" + _rows(",", lambda f, z: _cartesian(f, z, scale=1e3)),
        "read as real/imaginary from columns 'Frequency [Hz]', 'Real [mm/N]', 'Imag [mm/N]', unit mm/N from the header",
    ),
}


@pytest.mark.parametrize("layout", list(LAYOUTS))
def test_every_layout_reads_the_same_frf_and_says_how(tmp_path, layout):
    text, note = LAYOUTS[layout]
    path = tmp_path / "meas.csv"
    path.write_text(text, encoding="utf-8")
    loaded = load_frf(path)
    assert_allclose(loaded.frf.freq_hz, FREQ, rtol=0, atol=0)
    assert_allclose(loaded.frf.values[0, 0], TRUTH, rtol=1e-14, atol=0)
    assert loaded.notes == (() if note is None else (note,))


def test_the_cli_prints_the_note_on_stderr(tmp_path, capsys):
    path = tmp_path / "meas.csv"
    path.write_text(LAYOUTS["magnitude/phase in degrees"][0], encoding="utf-8")
    assert main(["lobes", "--frf", str(path), "--c0", "1e9", "--speed-rpm", "1000:5000", "--speed-points", "50"]) == 0
    err = capsys.readouterr().err
    assert f"{path}: read as magnitude/phase in degrees from columns 'Frequency (Hz)'" in err


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (
            "freq;mag\n1;2\n",
            r"meas\.csv:1: the header row must name the columns freq_hz,mag,phase; missing phase \(also",
        ),
        (
            "freq,mag,phase (grad)\n1,1,1\n",
            r"meas\.csv:1: the phase column 'phase \(grad\)': its unit is neither deg nor rad",
        ),
        (
            "Frequency (rad/s),Real,Imag\n1,1,1\n",
            r"meas\.csv:1: the frequency column 'Frequency \(rad/s\)' is not in Hz",
        ),
        ("Frequency (s),Real,Imag\n1,1,1\n", r"meas\.csv:1: the frequency column 'Frequency \(s\)' is not in Hz"),
        ("freq,re,real,im\n1,1,1,1\n", r"meas\.csv:1: two re columns, 're' and 'real'"),
        ("freq,mag,phase\n10,-1e-7,30\n", r"meas\.csv:2: column 'mag': magnitude -1e-07 is negative"),
        (
            "# unit=m/N\nfreq,re (mm/N),im (mm/N)\n1,1,1\n",
            r"meas\.csv:2: the header's unit 'mm/N' differs from unit='m/N' declared on line 1",
        ),
        ("freq,re (mm/N),im (um/N)\n1,1,1\n", r"meas\.csv:1: the value columns have different units"),
    ],
)
def test_bad_layouts_are_refused_naming_file_and_line(tmp_path, text, message):
    path = tmp_path / "meas.csv"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(DataFormatError, match=message):
        read_frf(path)
