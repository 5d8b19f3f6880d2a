"""Reading and writing measured or computed FRFs: UFF 58/58b, CSV and CutPro ``.frf``.

The format follows the file suffix (``.uff``/``.unv`` → UFF 58, ``.csv``, ``.frf``) unless given.
Files may hold receptance, mobility or inertance; :func:`read_frf` returns a receptance (or the
``form`` asked for), converted with :meth:`FRF.to` — which drops a 0 Hz point, with a warning,
when it has to divide by ``jω``.

Sign convention: chatterlab uses ``e^{+jωt}``, so a receptance has a negative imaginary part at
resonance.  An imported driving-point receptance whose imaginary part is positive at its largest
magnitude was most likely written with ``e^{-jωt}``: :func:`read_frf` refuses it unless told the
file's convention — ``convention="minus"`` conjugates every value (and says so in the notes of
:func:`load_frf`), ``convention="plus"`` takes the values as they are.  See ``docs/frf-files.md``.
"""

from __future__ import annotations

import os
import warnings
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Literal

import numpy as np

from chatterlab._files import atomic_write
from chatterlab.dynamics import FORM_UNITS, FRF, Form
from chatterlab.errors import ConfigError, DataFormatError, ModelError
from chatterlab.io import _columns, uff

__all__ = ["Convention", "FRFFile", "FileFormat", "load_frf", "read_frf", "write_frf", "check_sign_convention"]

FileFormat = Literal["uff", "uff58b", "csv", "frf"]
#: Time convention of a file's values: ``"plus"`` e^{+jωt} (chatterlab's), ``"minus"`` e^{-jωt}.
Convention = Literal["plus", "minus"]
_CONVENTIONS = ("plus", "minus")
_SUFFIX_FORMATS: dict[str, FileFormat] = {".uff": "uff", ".unv": "uff", ".csv": "csv", ".frf": "frf"}
_FORMATS = ("uff", "uff58b", "csv", "frf")
_FORMS = ("receptance", "mobility", "inertance")
_LAYOUTS = ("clean", "exporter")


def _format(path: str | os.PathLike, format: FileFormat | None) -> FileFormat:
    if format is not None:
        if format not in _FORMATS:
            raise ConfigError(f"format: expected one of {list(_FORMATS)}, got {format!r}")
        return format
    suffix = Path(path).suffix.lower()
    try:
        return _SUFFIX_FORMATS[suffix]
    except KeyError:
        raise ConfigError(
            f"{os.fspath(path)}: cannot tell the FRF file format from the suffix {suffix!r}; "
            f"expected one of {sorted(_SUFFIX_FORMATS)} or format= one of {list(_FORMATS)}"
        ) from None


def _minus_convention_pairs(frf: FRF) -> list[str]:
    """The driving-point receptances of ``frf`` whose imaginary part is positive at their peak.

    Checked: a 1×1 FRF, and every pair whose output and input carry the same name (a cross FRF
    may have either sign).  Each is given as ``"out/in at F Hz"``.
    """
    positive = frf.freq_hz > 0  # the 0 Hz point of a mobility or inertance has no receptance
    if not positive.any():
        return []
    jw = 2j * np.pi * frf.freq_hz[positive]
    power = {"receptance": 0, "mobility": 1, "inertance": 2}[frf.form]
    g = replace(frf, freq_hz=frf.freq_hz[positive], values=frf.values[..., positive] / jw**power, form="receptance")
    if g.values.shape[:2] == (1, 1):
        pairs = [(0, 0)]
    else:
        pairs = [(o, g.inputs.index(name)) for o, name in enumerate(g.outputs) if name in g.inputs]
    suspects = []
    for o, i in pairs:
        h = g.values[o, i]
        peak = int(np.argmax(np.abs(h)))
        if h[peak].imag > 0:
            suspects.append(f"{g.outputs[o]}/{g.inputs[i]} at {g.freq_hz[peak]:.6g} Hz")
    return suspects


def check_sign_convention(frf: FRF, source: str) -> None:
    """Refuse an FRF whose driving-point receptance looks like the ``e^{-jωt}`` convention.

    The imaginary part of a driving-point receptance is negative at the peak of its magnitude in
    the ``e^{+jωt}`` convention of chatterlab; a positive one means the file was most likely written
    with ``e^{-jωt}`` (all values conjugated).  Raises :class:`DataFormatError` naming ``source``.

    Parameters
    ----------
    frf : FRF
        The FRF read.
    source : str
        The file (or other origin) named in the error.
    """
    suspects = _minus_convention_pairs(frf)
    if suspects:
        raise DataFormatError(
            f"{source}: the receptance {', '.join(suspects)} has a positive imaginary part at its peak, as in the "
            "e^(-jωt) time convention (chatterlab uses e^(+jωt)); if the file uses e^(-jωt), read it with "
            "--convention minus (API: convention='minus') to conjugate it, or give --convention plus to take it as it is"
        )


@dataclass(frozen=True)
class FRFFile:
    """An FRF read from a file, with what was detected or converted on the way.

    ``notes`` are one-line remarks for the user, e.g. ``"read as magnitude/phase in degrees,
    separator ';'"`` or ``"conjugated: the file uses e^(-jωt) (convention='minus')"``; empty for a
    file in the canonical layout.

    Parameters
    ----------
    frf : FRF
        The FRF, in chatterlab's convention and the requested form.
    notes : tuple of str
        One-line remarks on how the file was read.
    """

    frf: FRF
    notes: tuple[str, ...]


def load_frf(
    path: str | os.PathLike,
    *,
    format: FileFormat | None = None,
    form: Form | None = None,
    convention: Convention | None = None,
) -> FRFFile:
    """Read an FRF file like :func:`read_frf`, keeping the notes on how it was read.

    Parameters
    ----------
    path : str or os.PathLike
        The file.
    format : {"csv", "frf", "uff", "uff58b"}, optional
        File format; default: from the suffix.
    form : {"receptance", "mobility", "inertance"}, optional
        Form returned (converted from the file's); default receptance.
    convention : {"plus", "minus"}, optional
        Time convention of the file, e^{+jωt} or e^{-jωt} (conjugated); default: checked, and a
        file that looks like e^{-jωt} is refused.
    """
    fmt = _format(path, format)
    target_form = form or "receptance"
    if target_form not in _FORMS:
        raise ConfigError(f"form: expected one of {list(_FORMS)}, got {form!r}")
    if convention is not None and convention not in _CONVENTIONS:
        raise ConfigError(f"convention: expected one of {list(_CONVENTIONS)} (e^(+jωt), e^(-jωt)), got {convention!r}")
    source = os.fspath(path)
    notes: list[str] = []
    if fmt == "csv":
        stored, layout = _columns.read_csv(path)
        notes.extend(layout)
    elif fmt == "frf":
        stored, layout = _columns.read_cutpro(path)
        notes.extend(layout)
    else:
        stored = uff.read_uff(path)
    if convention is None:
        check_sign_convention(stored, source)
    elif convention == "minus":
        stored = replace(stored, values=stored.values.conj())
        notes.append("conjugated: read as the e^(-jωt) time convention (convention='minus')")
        suspects = _minus_convention_pairs(stored)
        if suspects:
            warnings.warn(
                f"{source}: convention='minus' was given, but after conjugation the receptance {', '.join(suspects)} "
                "has a positive imaginary part at its peak: the file was probably e^(+jωt) already",
                stacklevel=2,
            )
    try:
        frf = stored.to(target_form)
    except ModelError as exc:  # e.g. an inertance measured at 0 Hz only
        raise DataFormatError(f"{source}: {exc}") from None
    return FRFFile(frf, tuple(notes))


def read_frf(
    path: str | os.PathLike,
    *,
    format: FileFormat | None = None,
    form: Form | None = None,
    convention: Convention | None = None,
) -> FRF:
    """Read an FRF file.

    Parameters
    ----------
    path : path-like
        The file; errors name it and the offending line (text formats) or data set (UFF).
    format : {"uff", "uff58b", "csv", "frf"}, optional
        Default: from the suffix.  ``"uff"`` and ``"uff58b"`` read both ASCII and binary UFF.
    form : {"receptance", "mobility", "inertance"}, optional
        Form of the returned FRF (default receptance, m/N), converted from the file's form.
    convention : {"plus", "minus"}, optional
        Time convention of the file: ``"plus"`` e^{+jωt} (values taken as they are), ``"minus"``
        e^{-jωt} (every value conjugated).  Default: e^{+jωt}, and a driving-point receptance that
        looks like e^{-jωt} is refused (:func:`check_sign_convention`).

    Returns
    -------
    FRF
        ``values`` of shape (n_outputs, n_inputs, n_freq) in SI units and e^{+jωt}.

    Raises
    ------
    DataFormatError
        Empty file, missing column, non-numeric cell, negative or not strictly increasing
        frequency, unknown unit or a unit inconsistent with the declared form, non-FRF UFF data,
        a driving point in the e^{-jωt} convention without ``convention``.
    """
    return load_frf(path, format=format, form=form, convention=convention).frf


def write_frf(
    path: str | os.PathLike,
    frf: FRF,
    *,
    format: FileFormat | None = None,
    layout: _columns.CutProLayout = "clean",
    coherence=None,
) -> None:
    """Write ``frf`` to ``path`` in its own form (``.frf`` always holds a receptance).

    ``format`` defaults to the suffix's; ``"uff58b"`` writes binary UFF.  CSV and ``.frf`` hold
    one response (a 1×1 FRF); UFF writes one data set per output/input pair.  The file is
    written whole or not at all (a temporary file renamed into place).  Numbers are
    written to 17 significant digits (CSV, ``.frf``), 12 (ASCII UFF ordinates; frequencies 6)
    or exactly (58b).

    Parameters
    ----------
    path : str or os.PathLike
        The file written.
    frf : FRF
        The data, in its own form.
    format : {"csv", "frf", "uff", "uff58b"}, optional
        File format; default: from the suffix.
    layout : {"clean", "exporter"}, optional
        ``.frf`` only: ``"clean"`` (default) three tab-separated columns; ``"exporter"`` as CutPro
        exporters write it, every line ending in a tab and the column header with its unit after
        the numbers of the first line.
    coherence : array_like, shape (n_freq,), optional
        CSV only: the coherence γ² (dimensionless, 0 … 1) of the estimate, written as a fourth
        column ``coherence`` (readers of the three FRF columns ignore it).
    """
    if not isinstance(frf, FRF):
        raise ConfigError(f"frf: expected an FRF, got {type(frf).__name__}")
    if frf.form not in FORM_UNITS:
        raise ConfigError(f"frf: FRF files hold a {', '.join(FORM_UNITS)}; got a dimensionless {frf.form}")
    fmt = _format(path, format)
    if layout not in _LAYOUTS:
        raise ConfigError(f"layout: expected one of {list(_LAYOUTS)}, got {layout!r}")
    if layout != "clean" and fmt != "frf":
        raise ConfigError(f"layout: {layout!r} is a layout of .frf files; the format is {fmt!r}")
    if coherence is not None and fmt != "csv":
        raise ConfigError(f"coherence: written to CSV files only; the format is {fmt!r}")
    if fmt == "csv":
        atomic_write(path, lambda tmp: _columns.write_csv(tmp, frf, coherence=coherence, target=os.fspath(path)))
    elif fmt == "frf":
        atomic_write(path, lambda tmp: _columns.write_cutpro(tmp, frf, layout=layout, target=os.fspath(path)))
    else:
        atomic_write(path, lambda tmp: uff.write_uff(tmp, frf, binary=fmt == "uff58b", target=os.fspath(path)))
