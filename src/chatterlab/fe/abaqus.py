"""Reader of Abaqus matrix text: ``*MATRIX INPUT`` data and ``*MATRIX OUTPUT`` ``.mtx`` files.

Abaqus writes (``*MATRIX GENERATE`` + ``*MATRIX OUTPUT, FORMAT=MATRIX INPUT``, the default) and reads
(``*MATRIX INPUT``) one sparse matrix as data lines::

    row node, row DOF, column node, column DOF, value

(Abaqus Keywords Reference Guide, ``*MATRIX INPUT``).  A symmetric matrix may be given as its lower
triangle, its upper triangle or in full; entries given twice must be equal.  Accepted here:

* data lines with commas and/or blanks; ``**`` comment lines; blank lines;
* optionally one ``*MATRIX INPUT`` keyword line, whose ``SCALE FACTOR`` is applied and whose
  ``TYPE=UNSYMMETRIC`` makes the reader demand both halves (still equal: M and K are symmetric);
* the ``FORMAT=COORDINATE`` layout ``row, column, value`` (1-based equation numbers), which has no
  DOF map: pass ``dofs`` for it;
* integer node labels and displacement/rotation DOFs 1..6 only.

Not accepted (refused with the line): ``FORMAT=LABELS`` element-labelled output, other keywords,
``INPUT=`` references to further files, DOFs above 6 (pressure, temperature, warping).
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import cast

import numpy as np
import scipy.sparse as sp

from chatterlab._reading import MATRIX_FILE, read_text
from chatterlab.errors import DataFormatError
from chatterlab.fe._triplets import Entries, Storage, assemble_symmetric, numbers, parse_float
from chatterlab.fe.model import DOF_NAMES

__all__ = ["AbaqusMatrix", "read_abaqus_matrix"]

_KEYWORD = re.compile(r"^\*\s*MATRIX\s+INPUT\b(.*)$", re.IGNORECASE)


@dataclass(frozen=True, eq=False)
class AbaqusMatrix:
    """Entries of one Abaqus matrix file before assembly.

    ``rows`` and ``cols`` hold ``(node, DOF)`` pairs in the matrix-input layout and 0-based equation
    numbers in the coordinate layout (``coordinate=True``); ``lines`` are the entries' file lines.
    """

    path: Path
    # Equation numbers (0-based) in the coordinate layout, else (node, DOF) pairs: see _equations/_pairs.
    rows: list[tuple[int, int]] | list[int]
    cols: list[tuple[int, int]] | list[int]
    values: list[float]
    lines: list[int]
    coordinate: bool
    symmetric_storage: bool

    def _equations(self) -> tuple[list[int], list[int]]:
        """``(rows, cols)`` of the coordinate layout (``coordinate`` True): equation numbers."""
        return cast(list[int], self.rows), cast(list[int], self.cols)

    def _pairs(self) -> tuple[list[tuple[int, int]], list[tuple[int, int]]]:
        """``(rows, cols)`` of the matrix-input layout (``coordinate`` False): (node, DOF) pairs."""
        return cast(list[tuple[int, int]], self.rows), cast(list[tuple[int, int]], self.cols)

    def dofs(self) -> set[tuple[int, int]]:
        """The ``(node, DOF)`` pairs the file mentions (matrix-input layout only)."""
        rows, cols = self._pairs()
        return set(rows) | set(cols)

    def assemble(self, dofs: Sequence[tuple[int, int]]) -> sp.csr_array:
        """The symmetric matrix in the rows of ``dofs`` (CSR)."""
        n = len(dofs)
        if self.coordinate:
            rows, cols = self._equations()
            for r, c, line in zip(rows, cols, self.lines):
                if r >= n or c >= n:
                    raise DataFormatError(
                        f"{self.path}:{line}: equation ({r + 1}, {c + 1}) outside the DOF map of {n} DOFs"
                    )

            def label(i: int) -> str:
                node, dof = dofs[int(i)]
                return f"equation {int(i) + 1} (node {node} {DOF_NAMES[dof]})"
        else:
            index = {key: k for k, key in enumerate(dofs)}
            pair_rows, pair_cols = self._pairs()
            for key, line in zip(pair_rows + pair_cols, self.lines + self.lines):
                if key not in index:
                    raise DataFormatError(
                        f"{self.path}:{line}: node {key[0]} DOF {key[1]} is not in the DOF map ({n} DOFs)"
                    )
            rows = [index[key] for key in pair_rows]
            cols = [index[key] for key in pair_cols]

            def label(i: int) -> str:
                node, dof = dofs[int(i)]
                return f"node {node} {DOF_NAMES[dof]}"

        entries = Entries.from_lists(rows, cols, self.values, self.lines)
        storage: Storage = "triangle" if self.symmetric_storage else "full"
        return assemble_symmetric(entries, n, path=self.path, storage=storage, label=label)


def _keyword_options(text: str, path: Path, line: int) -> tuple[float, bool]:
    """``(scale factor, symmetric storage)`` from the parameters of a ``*MATRIX INPUT`` line."""
    scale, symmetric = 1.0, True
    for item in filter(None, (p.strip() for p in text.split(","))):
        name, _, value = (s.strip().upper() for s in item.partition("="))
        if name == "SCALE FACTOR":
            try:
                scale = parse_float(value)
            except ValueError:
                raise DataFormatError(f"{path}:{line}: SCALE FACTOR must be a number") from None
        elif name == "TYPE":
            if value not in ("SYMMETRIC", "UNSYMMETRIC"):
                raise DataFormatError(f"{path}:{line}: TYPE must be SYMMETRIC or UNSYMMETRIC")
            symmetric = value == "SYMMETRIC"
        elif name in ("INPUT", "MATRIX"):
            raise DataFormatError(
                f"{path}:{line}: *MATRIX INPUT, {name}= refers to another file; read that file directly"
            )
        elif name != "NAME":
            raise DataFormatError(
                f"{path}:{line}: unsupported *MATRIX INPUT parameter; expected NAME, TYPE or SCALE FACTOR"
            )
    return scale, symmetric


def read_abaqus_file(path) -> AbaqusMatrix:
    """Parse the Abaqus matrix text file ``path`` (see the module docstring for what is accepted)."""
    path = Path(path)
    text = read_text(path, MATRIX_FILE)
    scale, symmetric, seen_keyword = 1.0, True, False
    layout: int | None = None
    rows: list = []
    cols: list = []
    values: list[float] = []
    lines: list[int] = []
    if text.startswith("%%MatrixMarket"):
        raise DataFormatError(f"{path}:1: this is a Matrix Market file, not Abaqus text; read it with format='auto'")
    for number, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line or line.startswith("**"):
            continue
        if line.startswith("*"):
            match = _KEYWORD.match(line)
            if match is None:
                raise DataFormatError(f"{path}:{number}: unexpected keyword; expected *MATRIX INPUT or matrix data")
            if seen_keyword or rows:
                raise DataFormatError(f"{path}:{number}: a second matrix in the file; give one matrix per file")
            seen_keyword = True
            scale, symmetric = _keyword_options(match.group(1), path, number)
            continue
        fields = numbers(line)
        if layout is None:
            if len(fields) not in (3, 5):
                raise DataFormatError(
                    f"{path}:{number}: expected 'row node, row DOF, column node, column DOF, value' (matrix input "
                    f"format) or 'row, column, value' (coordinate format), got {len(fields)} fields"
                )
            layout = len(fields)
        if len(fields) != layout:
            raise DataFormatError(
                f"{path}:{number}: expected {layout} fields like the first data line, got {len(fields)}"
            )
        try:
            ints = [int(f) for f in fields[:-1]]
            value = parse_float(fields[-1]) * scale
        except ValueError:
            raise DataFormatError(f"{path}:{number}: expected integer labels and a number") from None
        if not np.isfinite(value):
            raise DataFormatError(f"{path}:{number}: the matrix entry is not finite: {value!r}")
        if layout == 5:
            for dof in (ints[1], ints[3]):
                if not 1 <= dof <= 6:
                    raise DataFormatError(
                        f"{path}:{number}: DOF {dof} is not a displacement or rotation DOF (1..6 = ux … rz)"
                    )
            rows.append((ints[0], ints[1]))
            cols.append((ints[2], ints[3]))
        else:
            if min(ints) < 1:
                raise DataFormatError(f"{path}:{number}: equation numbers are 1-based, got {ints}")
            rows.append(ints[0] - 1)
            cols.append(ints[1] - 1)
        values.append(value)
        lines.append(number)
    if not rows:
        raise DataFormatError(f"{path}: no matrix entries found")
    return AbaqusMatrix(path, rows, cols, values, lines, coordinate=layout == 3, symmetric_storage=symmetric)


def read_abaqus_matrix(
    path, *, dofs: Sequence[tuple[int, int]] | None = None
) -> tuple[sp.csr_array, tuple[tuple[int, int], ...]]:
    """The matrix of an Abaqus text file and its DOF map.

    Parameters
    ----------
    path : str or Path
        The ``.mtx`` / ``*MATRIX INPUT`` file.
    dofs : sequence of (node, DOF), optional
        Row order.  Default for the matrix-input layout: every ``(node, DOF)`` of the file, sorted
        by node then DOF; required for the coordinate layout.

    Returns
    -------
    (csr_array, tuple of (int, int))
        The symmetric matrix, shape (n, n), and its ``dofs``.
    """
    parsed = read_abaqus_file(path)
    if dofs is None:
        if parsed.coordinate:
            raise DataFormatError(
                f"{parsed.path}: the coordinate layout 'row, column, value' carries no DOF map; pass dofs=[(node, dof), ...]"
            )
        dofs = sorted(parsed.dofs())
    dofs = tuple((int(node), int(dof)) for node, dof in dofs)
    return parsed.assemble(dofs), dofs
