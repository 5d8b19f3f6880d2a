"""Shared machinery of the matrix readers: (row, column, value) entries with their file lines.

Every reader turns its file into :class:`Entries` and calls :func:`assemble_symmetric`, which
refuses duplicates and unequal symmetric pairs with a :class:`~chatterlab.errors.DataFormatError`
naming the file, both lines and the entries in the file's own terms (``label``).
"""

from __future__ import annotations

import re
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np
import scipy.sparse as sp

from chatterlab.errors import DataFormatError

__all__ = ["Entries", "assemble_symmetric", "numbers", "parse_float"]

# Relative difference allowed between the two stored halves of a symmetric pair: text files
# written with 15+ significant digits agree far better; 1e-8 leaves room for 9-digit writers.
SYMMETRY_RTOL = 1e-8

_FORTRAN_EXPONENT = re.compile(r"(?<=[0-9.])([+-]\d+)$")


def parse_float(text: str) -> float:
    """A float written in C or Fortran style (``1.5D+03``, ``1.5-103`` without the ``E``)."""
    token = text.strip().replace("D", "E").replace("d", "e")
    try:
        return float(token)
    except ValueError:
        return float(_FORTRAN_EXPONENT.sub(r"E\1", token))


def numbers(line: str) -> list[str]:
    """The fields of a data line separated by commas and/or blanks."""
    return [f for f in re.split(r"[,\s]+", line.strip()) if f]


@dataclass
class Entries:
    """Matrix entries read from a file: 0-based ``rows``, ``cols``, ``values`` and 1-based ``lines``."""

    rows: np.ndarray
    cols: np.ndarray
    values: np.ndarray
    lines: np.ndarray

    @classmethod
    def from_lists(cls, rows: list[int], cols: list[int], values: list[float], lines: list[int]) -> Entries:
        return cls(
            np.asarray(rows, dtype=np.int64),
            np.asarray(cols, dtype=np.int64),
            np.asarray(values, dtype=float),
            np.asarray(lines, dtype=np.int64),
        )


#: How a file stores a symmetric matrix: one triangle (mirrored on reading) or both halves.
Storage = Literal["triangle", "full"]


def assemble_symmetric(
    entries: Entries,
    n: int,
    *,
    path: Path,
    storage: Storage,
    label: Callable[[int], str],
) -> sp.csr_array:
    """A symmetric ``n × n`` CSR matrix from its stored entries.

    ``storage="triangle"``: each off-diagonal pair may be stored once (either triangle, mirrored
    here) or twice (then both must agree).  ``storage="full"``: both halves must be stored and agree
    (a "general" file holding a matrix that must be symmetric).  ``label(i)`` names row ``i`` in
    messages, e.g. ``"row 4"`` or ``"node 7 uz"``.
    """
    rows, cols, values, lines = entries.rows, entries.cols, entries.values, entries.lines
    if rows.size == 0:
        return sp.csr_array((n, n))
    keys = rows * n + cols
    order = np.argsort(keys, kind="stable")
    sorted_keys = keys[order]
    same = np.flatnonzero(sorted_keys[1:] == sorted_keys[:-1])
    if same.size:
        first, second = order[same[0]], order[same[0] + 1]
        raise DataFormatError(
            f"{path}: entry ({label(rows[first])}, {label(cols[first])}) is given twice, "
            f"lines {lines[first]} and {lines[second]}"
        )
    off = np.flatnonzero(rows != cols)
    mirror_keys = cols[off] * n + rows[off]
    pos = np.searchsorted(sorted_keys, mirror_keys)
    pos = np.minimum(pos, sorted_keys.size - 1)
    has_mirror = sorted_keys[pos] == mirror_keys
    # Check each stored pair once, from its lower entry.
    paired = off[has_mirror & (rows[off] > cols[off])]
    if paired.size:
        partner = order[np.searchsorted(sorted_keys, cols[paired] * n + rows[paired])]
        a, b = values[paired], values[partner]
        scale = max(float(np.max(np.abs(values))), np.finfo(float).tiny)
        tol = SYMMETRY_RTOL * np.maximum(np.maximum(np.abs(a), np.abs(b)), 1e-12 * scale)
        bad = np.flatnonzero(np.abs(a - b) > tol)
        if bad.size:
            k, m = paired[bad[0]], partner[bad[0]]
            raise DataFormatError(
                f"{path}: not symmetric: ({label(rows[k])}, {label(cols[k])}) = {values[k]:.10g} on line {lines[k]} "
                f"but ({label(cols[k])}, {label(rows[k])}) = {values[m]:.10g} on line {lines[m]}"
            )
    lonely = off[~has_mirror]
    if storage == "full":
        lonely_nonzero = lonely[values[lonely] != 0.0]
        if lonely_nonzero.size:
            k = lonely_nonzero[0]
            raise DataFormatError(
                f"{path}: not symmetric: ({label(rows[k])}, {label(cols[k])}) = {values[k]:.10g} on line {lines[k]} "
                f"has no entry ({label(cols[k])}, {label(rows[k])}); a mass or stiffness matrix must be symmetric"
            )
    all_rows = np.concatenate([rows, cols[lonely]])
    all_cols = np.concatenate([cols, rows[lonely]])
    all_values = np.concatenate([values, values[lonely]])
    return sp.csr_array((all_values, (all_rows, all_cols)), shape=(n, n))
