"""Column text files of one FRF: CSV (``freq_hz,re,im``) and CutPro-style ``.frf``.

CSV
    Comment lines start with ``#``; ``key=value`` words in them declare ``form``, ``unit``,
    ``output`` and ``input`` (other words are ignored; a value with spaces is quoted, shell-like).  The first other line is the header,
    which must name the columns ``freq_hz``, ``re`` and ``im`` (any order; extra columns such as a
    coherence are ignored).  Without declarations the data is a receptance in m/N.
CutPro ``.frf``
    Three whitespace-separated columns (tabs when written): frequency in Hz, real and imaginary
    part of a receptance in m/N.  Lines starting with ``#`` or ``%`` are comments; a first line
    without any number (e.g. ``Freq Real Imag``) is taken as a column header and skipped.

Units accepted per form (``L`` is the length unit ``m``, ``mm``, ``um``, ``µm`` or ``nm``;
spaces are ignored, ``·`` may also be ``*``, ``²`` also ``^2``): receptance ``L/N``; mobility
``L/(s·N)``, ``L/s/N``, ``(L/s)/N``; inertance ``L/(s²·N)``, ``L/s²/N``, ``(L/s²)/N`` and ``g/N``
(g = 9.80665 m/s²).  Values are scaled to SI on reading.  Errors name the file and line.
"""

from __future__ import annotations

import math
import os
import shlex
from dataclasses import dataclass

import numpy as np

from chatterlab._reading import FRF_FILE, read_text
from chatterlab.dynamics import FORM_UNITS, FRF
from chatterlab.errors import DataFormatError

__all__ = ["read_csv", "write_csv", "read_cutpro", "write_cutpro", "unit_scale"]

_FORMS = tuple(FORM_UNITS)
_LENGTHS = {"m": 1.0, "mm": 1e-3, "um": 1e-6, "µm": 1e-6, "μm": 1e-6, "nm": 1e-9}
_TEMPLATES = {
    "receptance": ("{L}/N",),
    "mobility": ("{L}/(s*N)", "{L}/(N*s)", "{L}/s/N", "({L}/s)/N"),
    "inertance": ("{L}/(s^2*N)", "{L}/(N*s^2)", "{L}/s^2/N", "({L}/s^2)/N"),
}
_STANDARD_GRAVITY = 9.80665  # m/s² per g


def _unit_table() -> dict[str, tuple[str, float]]:
    table = {}
    for form, templates in _TEMPLATES.items():
        for template in templates:
            for length, scale in _LENGTHS.items():
                table[template.format(L=length)] = (form, scale)
    table["g/N"] = ("inertance", _STANDARD_GRAVITY)
    return table


_UNITS = _unit_table()


def _normalise_unit(unit: str) -> str:
    return unit.replace(" ", "").replace("·", "*").replace("²", "^2")


def unit_scale(unit: str, where: str) -> tuple[str, float]:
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

    form: str | None = None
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
                self.form = value
            elif key == "unit":
                self.unit, self.unit_line = value, lineno
            elif key in ("output", "input"):
                setattr(self, key, value)

    def form_and_scale(self, source: str) -> tuple[str, float]:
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


def _build(rows: list[tuple[float, float, float]], form: str, scale: float, names: _Declarations) -> FRF:
    data = np.array(rows, dtype=float)
    values = scale * (data[:, 1] + 1j * data[:, 2])
    outputs = (names.output,) if names.output else ()
    inputs = (names.input,) if names.input else ()
    return FRF(data[:, 0], values[None, None, :], form, outputs, inputs)


def _lines(path: str | os.PathLike):
    yield from enumerate(read_text(path, FRF_FILE).splitlines(), start=1)


def read_csv(path: str | os.PathLike) -> FRF:
    """Read a CSV FRF file (see the module docstring); values in SI units of the declared form."""
    source = os.fspath(path)
    names = _Declarations()
    header: list[str] | None = None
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
        cells = [c.strip() for c in text.split(",")]
        if header is None:
            header = [c.lower() for c in cells]
            missing = [c for c in ("freq_hz", "re", "im") if c not in header]
            if missing:
                raise DataFormatError(
                    f"{where}: the header row must name the columns freq_hz,re,im; missing {','.join(missing)}"
                )
            columns = [header.index(c) for c in ("freq_hz", "re", "im")]
            continue
        if len(cells) != len(header):
            raise DataFormatError(f"{where}: expected {len(header)} columns like the header row, got {len(cells)}")
        freq, re, im = (_number(cells[i], header[i], where) for i in columns)
        _check_frequency(freq, previous, where)
        previous = freq
        rows.append((freq, re, im))
    if header is None:
        raise DataFormatError(f"{source}: the file is empty (expected a header row freq_hz,re,im and data)")
    if not rows:
        raise DataFormatError(f"{source}: no data rows after the header")
    form, scale = names.form_and_scale(source)
    return _build(rows, form, scale, names)


def read_cutpro(path: str | os.PathLike) -> FRF:
    """Read a CutPro-style ``.frf`` file: frequency (Hz), real, imaginary; receptance in m/N."""
    source = os.fspath(path)
    rows: list[tuple[float, float, float]] = []
    previous = None
    first = True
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
        if len(cells) != 3:
            raise DataFormatError(f"{where}: expected 3 columns (frequency in Hz, real, imaginary), got {len(cells)}")
        freq, re, im = (_number(c, name, where) for c, name in zip(cells, columns))
        _check_frequency(freq, previous, where)
        previous = freq
        rows.append((freq, re, im))
    if not rows:
        raise DataFormatError(f"{source}: the file is empty (expected rows of frequency, real, imaginary)")
    return _build(rows, "receptance", 1.0, _Declarations())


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


def write_csv(path: str | os.PathLike, frf: FRF, *, target: str | None = None) -> None:
    """Write a one-response FRF as CSV in its own form and SI unit, values to 17 digits.

    ``target`` is the file name for messages (when ``path`` is a temporary file).
    """
    h = _single(frf, target or os.fspath(path), "CSV")
    names = f"# output={shlex.quote(frf.outputs[0])} input={shlex.quote(frf.inputs[0])}"
    head = [f"# form={frf.form} unit={frf.unit}", names, "freq_hz,re,im"]
    body = (f"{f!r},{z.real!r},{z.imag!r}" for f, z in zip(frf.freq_hz.tolist(), h.tolist()))
    with open(path, "w", encoding="utf-8", newline="\n") as fh:
        fh.write("\n".join([*head, *body]) + "\n")


def write_cutpro(path: str | os.PathLike, frf: FRF, *, target: str | None = None) -> None:
    """Write a one-response FRF as CutPro ``.frf``: tab-separated Hz, Re, Im of the receptance (m/N).

    ``target`` is the file name for messages (when ``path`` is a temporary file).
    """
    _single(frf, target or os.fspath(path), ".frf")
    g = frf.to("receptance")
    h = g.values[0, 0]
    with open(path, "w", encoding="utf-8", newline="\n") as fh:
        fh.write("".join(f"{f!r}\t{z.real!r}\t{z.imag!r}\n" for f, z in zip(g.freq_hz.tolist(), h.tolist())))
