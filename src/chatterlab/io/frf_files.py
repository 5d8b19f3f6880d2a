"""Reading and writing measured or computed FRFs: UFF 58/58b, CSV and CutPro ``.frf``.

The format follows the file suffix (``.uff``/``.unv`` → UFF 58, ``.csv``, ``.frf``) unless given.
Files may hold receptance, mobility or inertance; :func:`read_frf` returns a receptance (or the
``form`` asked for), converted with :meth:`FRF.to` — which drops a 0 Hz point, with a warning,
when it has to divide by ``jω``.

Sign convention: chatterlab uses ``e^{+jωt}``, so a receptance has a negative imaginary part at
resonance.  An imported driving-point receptance whose imaginary part is positive at its largest
magnitude was most likely written with ``e^{-jωt}``: :func:`read_frf` warns (conjugate it with
``dataclasses.replace(frf, values=frf.values.conj())`` if so).  See ``docs/frf-files.md``.
"""

from __future__ import annotations

import os
import warnings
from dataclasses import replace
from pathlib import Path
from typing import Literal

import numpy as np

from chatterlab.dynamics import FRF, Form
from chatterlab.errors import ConfigError, DataFormatError, ModelError
from chatterlab.io import _columns, uff
from chatterlab._files import atomic_write

__all__ = ["FileFormat", "read_frf", "write_frf", "check_sign_convention"]

FileFormat = Literal["uff", "uff58b", "csv", "frf"]
_SUFFIX_FORMATS: dict[str, FileFormat] = {".uff": "uff", ".unv": "uff", ".csv": "csv", ".frf": "frf"}
_FORMATS = ("uff", "uff58b", "csv", "frf")
_FORMS = ("receptance", "mobility", "inertance")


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


def check_sign_convention(frf: FRF, source: str) -> None:
    """Warn if a driving-point receptance looks like it uses the ``e^{-jωt}`` convention.

    Checked: a 1×1 FRF, and every pair whose output and input carry the same name.  The
    imaginary part of a driving-point receptance is negative at the peak of its magnitude in the
    ``e^{+jωt}`` convention of chatterlab.
    """
    positive = frf.freq_hz > 0  # the 0 Hz point of a mobility or inertance has no receptance
    if not positive.any():
        return
    jw = 2j * np.pi * frf.freq_hz[positive]
    power = {"receptance": 0, "mobility": 1, "inertance": 2}[frf.form]
    g = replace(frf, freq_hz=frf.freq_hz[positive], values=frf.values[..., positive] / jw**power, form="receptance")
    if g.values.shape[:2] == (1, 1):
        pairs = [(0, 0)]
    else:
        pairs = [(o, g.inputs.index(name)) for o, name in enumerate(g.outputs) if name in g.inputs]
    for o, i in pairs:
        h = g.values[o, i]
        peak = int(np.argmax(np.abs(h)))
        if h[peak].imag > 0:
            warnings.warn(
                f"{source}: the receptance {g.outputs[o]}/{g.inputs[i]} has a positive imaginary part at its "
                f"peak ({g.freq_hz[peak]:.6g} Hz): it looks like the e^(-jωt) convention, chatterlab uses "
                "e^(+jωt) (conjugate the values if so)",
                stacklevel=3,
            )


def read_frf(path: str | os.PathLike, *, format: FileFormat | None = None, form: Form | None = None) -> FRF:
    """Read an FRF file.

    Parameters
    ----------
    path : path-like
        The file; errors name it and the offending line (text formats) or data set (UFF).
    format : {"uff", "uff58b", "csv", "frf"}, optional
        Default: from the suffix.  ``"uff"`` and ``"uff58b"`` read both ASCII and binary UFF.
    form : {"receptance", "mobility", "inertance"}, optional
        Form of the returned FRF (default receptance, m/N), converted from the file's form.

    Returns
    -------
    FRF
        ``values`` of shape (n_outputs, n_inputs, n_freq) in SI units.

    Raises
    ------
    DataFormatError
        Empty file, missing column, non-numeric cell, negative or not strictly increasing
        frequency, unknown unit or a unit inconsistent with the declared form, non-FRF UFF data.
    """
    fmt = _format(path, format)
    target_form = form or "receptance"
    if target_form not in _FORMS:
        raise ConfigError(f"form: expected one of {list(_FORMS)}, got {form!r}")
    source = os.fspath(path)
    if fmt == "csv":
        stored = _columns.read_csv(path)
    elif fmt == "frf":
        stored = _columns.read_cutpro(path)
    else:
        stored = uff.read_uff(path)
    check_sign_convention(stored, source)
    try:
        return stored.to(target_form)
    except ModelError as exc:  # e.g. an inertance measured at 0 Hz only
        raise DataFormatError(f"{source}: {exc}") from None


def write_frf(path: str | os.PathLike, frf: FRF, *, format: FileFormat | None = None) -> None:
    """Write ``frf`` to ``path`` in its own form (``.frf`` always holds a receptance).

    ``format`` defaults to the suffix's; ``"uff58b"`` writes binary UFF.  CSV and ``.frf`` hold
    one response (a 1×1 FRF); UFF writes one data set per output/input pair.  The file is
    written whole or not at all (a temporary file renamed into place).  Numbers are
    written to 17 significant digits (CSV, ``.frf``), 12 (ASCII UFF ordinates; frequencies 6)
    or exactly (58b).
    """
    if not isinstance(frf, FRF):
        raise ConfigError(f"frf: expected an FRF, got {type(frf).__name__}")
    fmt = _format(path, format)
    if fmt == "csv":
        atomic_write(path, lambda tmp: _columns.write_csv(tmp, frf, target=os.fspath(path)))
    elif fmt == "frf":
        atomic_write(path, lambda tmp: _columns.write_cutpro(tmp, frf, target=os.fspath(path)))
    else:
        atomic_write(path, lambda tmp: uff.write_uff(tmp, frf, binary=fmt == "uff58b", target=os.fspath(path)))
