"""Column text files of one FRF: CSV (``freq_hz,re,im``) and CutPro-style ``.frf``.

CSV
    Comment lines start with ``#``; ``key=value`` words in them declare ``form``, ``unit``,
    ``output`` and ``input`` (other words are ignored; a value with spaces is quoted, shell-like).
    The first other line is the header: a frequency column (``freq_hz``, ``freq``, ``Frequency (Hz)``)
    and either real/imaginary (``re,im``, ``Real,Imag``) or magnitude/phase columns (``mag,phase``
    with the phase in ``deg`` or ``rad`` as the header says — unstated: degrees if any |φ| > 2π),
    in any order; extra columns such as a coherence are ignored; a unit in the header of the value
    columns (``Real (mm/N)``) declares the unit.  A tab or ``;`` in the header is the separator (then
    a decimal comma is accepted), else a comma.  Without declarations the data is a receptance in
    m/N.  What was detected is returned as a note (``read as magnitude/phase in degrees …``).
CutPro ``.frf``
    Three whitespace-separated columns (tabs when written): frequency in Hz, real and imaginary
    part of a receptance in m/N.  Lines starting with ``#`` or ``%`` are comments; a first line
    without any number (e.g. ``Freq Real Imag``) is taken as a column header and skipped.
    Exporters append the header to the first data line instead (``0 2e-7 0 Freq Hz Real mm/N
    Imag Real``) and end every line in a tab: the unit there (any of the units below) is read.

Units accepted per form (``L`` is the length unit ``m``, ``cm``, ``mm``, ``um``, ``µm`` or ``nm``;
spaces are ignored, ``·`` may also be ``*``, ``²`` also ``^2``): receptance ``L/N``; mobility
``L/(s·N)``, ``L/s/N``, ``(L/s)/N``; inertance ``L/(s²·N)``, ``L/s²/N``, ``(L/s²)/N`` and ``g/N``
(g = 9.80665 m/s²).  Values are scaled to SI on reading.  Errors name the file and line.
"""

from __future__ import annotations

import math
import os
import shlex
from dataclasses import dataclass
from typing import Literal, cast

import numpy as np

from chatterlab._reading import FRF_FILE, read_text
from chatterlab.dynamics import FORM_UNITS, FRF, Form
from chatterlab.errors import DataFormatError
from chatterlab.units import LENGTH_UNITS, parse_unit

__all__ = ["CutProLayout", "read_csv", "write_csv", "read_cutpro", "write_cutpro", "unit_scale"]

_FORMS = tuple(FORM_UNITS)
_LENGTHS = LENGTH_UNITS  # the length units of chatterlab.units
_TEMPLATES: dict[Form, tuple[str, ...]] = {
    "receptance": ("{L}/N",),
    "mobility": ("{L}/(s*N)", "{L}/(N*s)", "{L}/s/N", "({L}/s)/N"),
    "inertance": ("{L}/(s^2*N)", "{L}/(N*s^2)", "{L}/s^2/N", "({L}/s^2)/N"),
}
_STANDARD_GRAVITY = 9.80665  # m/s² per g


def _unit_table() -> dict[str, tuple[Form, float]]:
    table: dict[str, tuple[Form, float]] = {}
    for form, templates in _TEMPLATES.items():
        for template in templates:
            for length, scale in _LENGTHS.items():
                table[template.format(L=length)] = (form, scale)
    table["g/N"] = ("inertance", _STANDARD_GRAVITY)
    return table


_UNITS = _unit_table()


def _normalise_unit(unit: str) -> str:
    return unit.replace(" ", "").replace("·", "*").replace("²", "^2")


def unit_scale(unit: str, where: str) -> tuple[Form, float]:
    """The form a unit belongs to and its factor to SI, e.g. ``"mm/N"`` → ``("receptance", 1e-3)``."""
    try:
        return _UNITS[_normalise_unit(unit)]
    except KeyError:
        examples = ", ".join(FORM_UNITS.values())
        raise DataFormatError(
            f"{where}: unknown unit; expected e.g. {examples}, mm/N, um/N or g/N (see docs/frf-files.md)"
        ) from None


@dataclass
class _Declarations:
    """What the comment lines of a file declare."""

    form: Form | None = None
    unit: str | None = None
    unit_line: int = 0
    output: str | None = None
    input: str | None = None

    def read(self, comment: str, where: str, lineno: int) -> None:
        try:
            words = shlex.split(comment)  # a channel name with spaces is written quoted
        except ValueError:  # an unbalanced quote in free text
            words = comment.split()
        for word in words:
            key, sep, value = word.partition("=")
            if not sep:
                continue
            key = key.lower()
            if key == "form":
                if value not in _FORMS:
                    raise DataFormatError(f"{where}: form= expected one of {list(_FORMS)}")
                self.form = cast(Form, value)  # one of _FORMS, checked above
            elif key == "unit":
                self.unit, self.unit_line = value, lineno
            elif key in ("output", "input"):
                setattr(self, key, value)

    def form_and_scale(self, source: str) -> tuple[Form, float]:
        """The declared form and the factor that brings the values to SI."""
        if self.unit is None:
            return self.form or "receptance", 1.0
        unit_form, scale = unit_scale(self.unit, f"{source}:{self.unit_line}")
        if self.form is not None and unit_form != self.form:
            raise DataFormatError(
                f"{source}:{self.unit_line}: unit {self.unit!r} is a {unit_form} unit, but the file declares "
                f"form={self.form} (expected {FORM_UNITS[self.form]})"
            )
        return unit_form, scale


def _number(cell: str, column: str, where: str) -> float:
    try:
        x = float(cell)
    except ValueError:
        raise DataFormatError(f"{where}: column {column!r}: expected a number") from None
    if not math.isfinite(x):
        raise DataFormatError(f"{where}: column {column!r}: {x!r} is not a finite number")
    return x


def _check_frequency(freq: float, previous: float | None, where: str) -> None:
    if freq < 0:
        raise DataFormatError(f"{where}: frequency {freq!r} Hz is negative")
    if previous is not None and freq <= previous:
        raise DataFormatError(f"{where}: frequency {freq!r} Hz is not above the previous {previous!r} Hz")


def _build(rows: list[tuple[float, float, float]], form: Form, scale: float, names: _Declarations) -> FRF:
    data = np.array(rows, dtype=float)
    values = scale * (data[:, 1] + 1j * data[:, 2])
    outputs = (names.output,) if names.output else ()
    inputs = (names.input,) if names.input else ()
    return FRF(data[:, 0], values[None, None, :], form, outputs, inputs)


def _lines(path: str | os.PathLike):
    # Read with the limits of every input file; messages quote no line of it (it may be anything).
    yield from enumerate(read_text(path, FRF_FILE).splitlines(keepends=True), start=1)


_SEPARATORS = {"\t": "tab", ";": "';'", ",": "','"}
#: Header names (lower case, unit removed) of each column role.
_ROLE_NAMES = {
    "freq": ("freq", "frequency", "f"),
    "re": ("re", "real", "real part"),
    "im": ("im", "imag", "imaginary", "imag part", "imaginary part"),
    "mag": ("mag", "magnitude", "abs", "amplitude", "amp"),
    "phase": ("phase", "phi", "arg", "angle"),
}
_ROLE_OF_NAME = {name: role for role, names in _ROLE_NAMES.items() for name in names}
_PHASE_UNITS = {
    "deg": "deg",
    "degree": "deg",
    "degrees": "deg",
    "°": "deg",
    "rad": "rad",
    "radian": "rad",
    "radians": "rad",
}
_UNIT_SUFFIXES = ("_hz", "_deg", "_rad")  # freq_hz, phase_deg, phase_rad
_CANONICAL_HEADER = ("freq_hz", "re", "im")


@dataclass(frozen=True)
class _Column:
    """One header cell: its text, role (``freq``, ``re``, ``im``, ``mag``, ``phase`` or None) and unit."""

    text: str
    role: str | None
    unit: str | None


def _header_cell(cell: str) -> _Column:
    """``"Frequency (Hz)"`` → role ``freq``, unit ``"Hz"``; ``"phase_deg"`` → ``phase``, ``"deg"``."""
    text = cell.strip().strip('"').strip()
    name, unit = text.lower(), None  # the text keeps its case for messages
    for left, right in ("()", "[]"):
        if name.endswith(right) and left in name:
            cut = name.rindex(left)
            name, unit = name[:cut].strip(), text[cut + 1 : -1].strip()
            break
    else:
        for suffix in _UNIT_SUFFIXES:
            if name.endswith(suffix) and name[: -len(suffix)] in _ROLE_OF_NAME:
                name, unit = name[: -len(suffix)], suffix[1:]
                break
    return _Column(text, _ROLE_OF_NAME.get(name), unit)


def _frequency_scale(column: _Column, where: str) -> float:
    """Factor to Hz of the frequency column's unit (``Hz``, ``kHz``; none: Hz)."""
    if column.unit is None or column.unit.lower() in ("hz", "hertz"):
        return 1.0
    try:
        factor, dimension = parse_unit(column.unit)
    except KeyError:
        dimension = None
    if dimension != parse_unit("Hz")[1]:
        raise DataFormatError(f"{where}: the frequency column {column.text!r} is not in Hz (or kHz)")
    return factor


def _separator(header: str) -> str:
    """Tab or ``;`` when the header row holds one, else a comma."""
    return "\t" if "\t" in header else ";" if ";" in header else ","


@dataclass
class _Layout:
    """Where the numbers of a CSV file are: separator, column indices and units."""

    separator: str
    columns: list[_Column]
    index: dict[str, int]
    polar: bool  # magnitude/phase instead of real/imaginary
    value_unit: str | None  # a unit written in the header of the value columns
    freq_scale: float = 1.0  # to Hz, from a unit in the frequency header (kHz)
    decimal_comma: bool = False

    @classmethod
    def from_header(cls, text: str, where: str) -> _Layout:
        sep = _separator(text)
        columns = [_header_cell(c) for c in text.split(sep)]
        index: dict[str, int] = {}
        for k, col in enumerate(columns):
            if col.role is None:
                continue  # a coherence, say
            if col.role in index:
                raise DataFormatError(
                    f"{where}: two {col.role} columns, {columns[index[col.role]].text!r} and {col.text!r}"
                )
            index[col.role] = k
        cartesian = "re" in index or "im" in index or not ("mag" in index or "phase" in index)
        wanted = ("freq", "re", "im") if cartesian else ("freq", "mag", "phase")
        missing = [r for r in wanted if r not in index]
        if missing:
            names = {"freq": "freq_hz", "re": "re", "im": "im", "mag": "mag", "phase": "phase"}
            raise DataFormatError(
                f"{where}: the header row must name the columns {','.join(names[r] for r in wanted)}; missing "
                f"{','.join(names[r] for r in missing)} (also accepted: 'Frequency (Hz),Real,Imag', "
                "'freq;mag;phase_deg'; see docs/frf-files.md)"
            )
        freq_scale = _frequency_scale(columns[index["freq"]], where)
        if not cartesian:
            phase = columns[index["phase"]]
            if phase.unit is not None and phase.unit.lower() not in _PHASE_UNITS:
                raise DataFormatError(f"{where}: the phase column {phase.text!r}: its unit is neither deg nor rad")
        value_units = {
            unit for r in (("re", "im") if cartesian else ("mag",)) if (unit := columns[index[r]].unit) is not None
        }
        if len(value_units) > 1:
            raise DataFormatError(f"{where}: the value columns have different units {sorted(value_units)}")
        return cls(sep, columns, index, not cartesian, value_units.pop() if value_units else None, freq_scale)

    def cells(self, text: str) -> list[str]:
        return [c.strip().strip('"').strip() for c in text.split(self.separator)]

    def number(self, cells: list[str], role: str, where: str) -> float:
        k = self.index[role]
        cell = cells[k].replace(",", ".") if self.decimal_comma else cells[k]
        return _number(cell, self.columns[k].text, where)

    def phase_unit(self, phases: np.ndarray) -> tuple[str, bool]:
        """The phase unit and whether the header stated it (unstated: degrees once any |φ| > 2π)."""
        stated = self.columns[self.index["phase"]].unit
        if stated is not None:
            return _PHASE_UNITS[stated.lower()], True
        return ("deg" if np.max(np.abs(phases)) > 2 * np.pi else "rad"), False

    def note(self, phase_unit: str | None, phase_stated: bool) -> str | None:
        """One line saying how a non-canonical file was read, or None for ``freq_hz,re,im`` with commas."""
        roles = ("freq", "mag", "phase") if self.polar else ("freq", "re", "im")
        used = ", ".join(repr(self.columns[self.index[r]].text) for r in roles)
        if self.polar:
            assert phase_unit is not None  # the reader calls phase_unit() for every polar file
            how = {"deg": "degrees", "rad": "radians"}[phase_unit]
            if not phase_stated:
                how += (
                    " (unit not stated: some |phase| > 2π)"
                    if phase_unit == "deg"
                    else " (unit not stated: every |phase| <= 2π)"
                )
            layout = f"read as magnitude/phase in {how} from columns {used}"
        elif tuple(self.columns[self.index[r]].text.lower() for r in roles) != _CANONICAL_HEADER:
            layout = f"read as real/imaginary from columns {used}"
        else:
            layout = None
        details = []
        if self.separator != ",":
            details.append(f"separator {_SEPARATORS[self.separator]}")
        if self.decimal_comma:
            details.append("decimal comma")
        if self.value_unit is not None:
            details.append(f"unit {self.value_unit} from the header")
        if layout is None:
            return "read with " + ", ".join(details) if details else None
        return ", ".join([layout, *details])


def read_csv(path: str | os.PathLike) -> tuple[FRF, list[str]]:
    """Read a CSV FRF file (see the module docstring); values in SI units of the declared form.

    Returns the FRF and the notes on how it was read (empty for ``freq_hz,re,im`` with commas).
    """
    source = os.fspath(path)
    names = _Declarations()
    layout: _Layout | None = None
    rows: list[tuple[float, float, float]] = []
    previous = None
    for lineno, line in _lines(path):
        text = line.strip()
        where = f"{source}:{lineno}"
        if not text:
            continue
        if text.startswith("#"):
            names.read(text[1:], where, lineno)
            continue
        if layout is None:
            layout = _Layout.from_header(line.strip(" \r\n"), where)
            header_line = lineno
            continue
        cells = layout.cells(text)
        if len(cells) != len(layout.columns):
            raise DataFormatError(
                f"{where}: expected {len(layout.columns)} columns like the header row, got {len(cells)}"
            )
        if not rows and layout.separator != ",":
            # "1,5;2,5e-7" — a decimal comma, as spreadsheets write it in many countries
            layout.decimal_comma = any("," in cells[k] for k in layout.index.values())
        second, third = ("mag", "phase") if layout.polar else ("re", "im")
        freq, a, b = (layout.number(cells, r, where) for r in ("freq", second, third))
        freq *= layout.freq_scale
        if layout.polar and a < 0:
            column = layout.columns[layout.index["mag"]].text
            raise DataFormatError(f"{where}: column {column!r}: magnitude {a!r} is negative")
        _check_frequency(freq, previous, where)
        previous = freq
        rows.append((freq, a, b))
    if layout is None:
        raise DataFormatError(f"{source}: the file is empty (expected a header row freq_hz,re,im and data)")
    if not rows:
        raise DataFormatError(f"{source}: no data rows after the header")
    if layout.value_unit is not None:
        if names.unit is not None and _normalise_unit(names.unit) != _normalise_unit(layout.value_unit):
            raise DataFormatError(
                f"{source}:{header_line}: the header's unit {layout.value_unit!r} differs from unit={names.unit!r} "
                f"declared on line {names.unit_line}"
            )
        if names.unit is None:
            names.unit, names.unit_line = layout.value_unit, header_line
    form, scale = names.form_and_scale(source)
    phase_unit, phase_stated = None, False
    if layout.polar:
        data = np.array(rows, dtype=float)
        phase_unit, phase_stated = layout.phase_unit(data[:, 2])
        phase = np.radians(data[:, 2]) if phase_unit == "deg" else data[:, 2]
        h = data[:, 1] * np.exp(1j * phase)
        rows = list(zip(data[:, 0].tolist(), h.real.tolist(), h.imag.tolist()))
    note = layout.note(phase_unit, phase_stated)
    return _build(rows, form, scale, names), [note] if note else []


#: The header an exporter appends to the first data line, written as such by ``layout="exporter"``.
_EXPORTER_HEADER = ("Freq", "Hz", "Real", "m/N", "Imag", "Real")
CutProLayout = Literal["clean", "exporter"]


def _exporter_header(tokens: list[str], where: str) -> tuple[float, str | None]:
    """The frequency factor to Hz and the FRF unit named by header tokens after the first data line's numbers.

    The tokens are column names (``Freq``, ``Real``, ``Imag``), each possibly followed by a unit:
    ``Hz``/``kHz`` for the frequency, an FRF unit (``mm/N``, ``m/s/N``, ``g/N``, …) for the values,
    either possibly in brackets (``(mm/N)``, ``[Hz]``).
    """
    freq_scale, value_unit = 1.0, None
    hertz = parse_unit("Hz")[1]
    for cell in tokens:
        # "(mm/N)" or "[Hz]": a unit in brackets, as some exporters write it after the name
        token = cell[1:-1] if len(cell) > 2 and cell[0] + cell[-1] in ("()", "[]") else cell
        if _is_number(token):
            raise DataFormatError(f"{where}: expected 3 numbers (frequency in Hz, real, imaginary), then the header")
        if "/" in token:
            unit = token
            unit_scale(unit, where)  # refuses an unknown unit, naming the line
            if value_unit is not None and _normalise_unit(value_unit) != _normalise_unit(unit):
                raise DataFormatError(f"{where}: the header names two different FRF units")
            value_unit = unit
            continue
        try:
            factor, dimension = parse_unit(token)
        except (KeyError, ValueError):
            continue  # a column name such as Freq, Real or Imag
        if dimension == hertz:
            freq_scale = factor
    return freq_scale, value_unit


def read_cutpro(path: str | os.PathLike) -> tuple[FRF, list[str]]:
    """Read a CutPro-style ``.frf`` file: frequency (Hz), real, imaginary of an FRF (default m/N).

    Two layouts: the clean one (three columns, an optional header line without numbers) and the
    exporter's, whose first data line carries the column header after its three numbers
    (``0\\t2.04e-07\\t0\\tFreq\\tHz\\tReal\\tm/N\\tImag\\tReal\\t``); a unit there (``mm/N``,
    ``m/s/N``, ``g/N``, …) sets the form and scale.  Trailing tabs are ignored.

    Returns the FRF (in the file's form, SI units) and the notes on how it was read (empty for
    the clean layout in m/N).
    """
    source = os.fspath(path)
    rows: list[tuple[float, float, float]] = []
    previous = None
    first = True
    header_line, freq_scale, value_unit = 0, 1.0, None
    columns = ("frequency", "real", "imaginary")
    for lineno, line in _lines(path):
        text = line.strip()
        where = f"{source}:{lineno}"
        if not text or text[0] in "#%":
            continue
        cells = text.split()
        if first:
            first = False
            if not any(_is_number(c) for c in cells):
                continue  # a column header such as "Freq Real Imag"
            if len(cells) > 3 and all(_is_number(c) for c in cells[:3]) and not _is_number(cells[3]):
                header_line = lineno
                freq_scale, value_unit = _exporter_header(cells[3:], where)
                cells = cells[:3]
        if len(cells) != 3:
            raise DataFormatError(f"{where}: expected 3 columns (frequency in Hz, real, imaginary), got {len(cells)}")
        freq, re, im = (_number(c, name, where) for c, name in zip(cells, columns))
        freq *= freq_scale
        _check_frequency(freq, previous, where)
        previous = freq
        rows.append((freq, re, im))
    if not rows:
        raise DataFormatError(f"{source}: the file is empty (expected rows of frequency, real, imaginary)")
    form: Form = "receptance"
    scale = 1.0
    if value_unit is not None:
        form, scale = unit_scale(value_unit, f"{source}:{header_line}")
    notes = []
    if header_line:
        unit = f"unit {value_unit}" if value_unit is not None else "no unit given: m/N"
        notes.append(f"read the exporter's layout: header on line {header_line} after the data, {unit}")
    return _build(rows, form, scale, _Declarations()), notes


def _is_number(cell: str) -> bool:
    try:
        float(cell)
    except ValueError:
        return False
    return True


def _single(frf: FRF, target: str, what: str) -> np.ndarray:
    if frf.values.shape[:2] != (1, 1):
        raise DataFormatError(
            f"{target}: a {what} file holds one response, got {frf.values.shape[0]} outputs × "
            f"{frf.values.shape[1]} inputs; write one with frf.select(outputs=[...], inputs=[...]) or use UFF"
        )
    return frf.values[0, 0]


def write_csv(path: str | os.PathLike, frf: FRF, *, coherence=None, target: str | None = None) -> None:
    """Write a one-response FRF as CSV in its own form and SI unit, values to 17 digits.

    ``coherence`` (shape (n_freq,), optional) adds a fourth column ``coherence``; ``target`` is the
    file name for messages (when ``path`` is a temporary file).
    """
    where = target or os.fspath(path)
    h = _single(frf, where, "CSV")
    names = f"# output={shlex.quote(frf.outputs[0])} input={shlex.quote(frf.inputs[0])}"
    rows = [f"{f!r},{z.real!r},{z.imag!r}" for f, z in zip(frf.freq_hz.tolist(), h.tolist())]
    header = "freq_hz,re,im"
    if coherence is not None:
        gamma2 = np.asarray(coherence, dtype=float).reshape(-1)
        if gamma2.shape != frf.freq_hz.shape or not np.all((gamma2 >= 0) & (gamma2 <= 1 + 1e-12)):
            raise DataFormatError(f"{where}: coherence: expected {frf.freq_hz.size} values 0 … 1")
        header += ",coherence"
        rows = [f"{row},{g!r}" for row, g in zip(rows, gamma2.tolist())]
    head = [f"# form={frf.form} unit={frf.unit}", names, header]
    body = rows
    with open(path, "w", encoding="utf-8", newline="\n") as fh:
        fh.write("\n".join([*head, *body]) + "\n")


def write_cutpro(
    path: str | os.PathLike, frf: FRF, *, layout: CutProLayout = "clean", target: str | None = None
) -> None:
    """Write a one-response FRF as CutPro ``.frf``: tab-separated Hz, Re, Im of the receptance (m/N).

    ``layout="clean"`` writes three columns per line; ``"exporter"`` ends every line in a tab and
    appends the exporter's column header to the first line (``…\tFreq\tHz\tReal\tm/N\tImag\tReal\t``).
    ``target`` is the file name for messages (when ``path`` is a temporary file).
    """
    _single(frf, target or os.fspath(path), ".frf")
    g = frf.to("receptance")
    h = g.values[0, 0]
    end = "\t\n" if layout == "exporter" else "\n"
    lines = [f"{f!r}\t{z.real!r}\t{z.imag!r}" for f, z in zip(g.freq_hz.tolist(), h.tolist())]
    if layout == "exporter" and lines:
        lines[0] += "\t" + "\t".join(_EXPORTER_HEADER)
    with open(path, "w", encoding="utf-8", newline="\n") as fh:
        fh.write("".join(line + end for line in lines))
