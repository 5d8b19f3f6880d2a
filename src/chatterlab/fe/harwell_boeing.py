"""Reader of Harwell–Boeing files (types RSA and RUA) holding a mass or stiffness matrix.

Format: I. S. Duff, R. G. Grimes, J. G. Lewis, "Users' guide for the Harwell-Boeing sparse matrix
collection", CERFACS TR/PA/92/86 (1992).  Fixed-width Fortran records::

    line 1   title (A72), key (A8)
    line 2   TOTCRD PTRCRD INDCRD VALCRD RHSCRD            card counts
    line 3   MXTYPE (A3), NROW NCOL NNZERO NELTVL           e.g. "RSA"
    line 4   PTRFMT INDFMT VALFMT RHSFMT                    e.g. (10I8) (10I8) (4E20.12)
    line 5   only if RHSCRD > 0 (right-hand sides are ignored)
    then PTRCRD lines of column pointers (NCOL + 1), INDCRD lines of row indices, VALCRD lines of values

compressed by column, 1-based.  ``RSA`` (real symmetric assembled) stores the lower triangle; ``RUA``
(real unsymmetric assembled) must hold both halves, equal.  ``scipy.io.hb_read`` reads only ``RUA``,
hence this reader.  Fields are cut by the declared widths (they may touch), ``D`` exponents accepted.
The format carries no DOF map; :func:`chatterlab.fe.read_matrices` takes it separately.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import scipy.sparse as sp

from chatterlab._reading import MATRIX_FILE, read_text
from chatterlab.errors import DataFormatError
from chatterlab.fe._triplets import Entries, Storage, assemble_symmetric, parse_float

__all__ = ["read_harwell_boeing"]

_FORMAT = re.compile(r"^(\d*)([IEDFG])(\d+)(?:\.\d+)?(?:E\d+)?$")


def _fortran_format(text: str, path: Path, what: str) -> tuple[int, int]:
    """``(fields per line, field width)`` of a format like ``(10I8)`` or ``(1P,4E20.12)``."""
    spec = re.sub(r"\s", "", text.upper()).strip("()")
    spec = re.sub(r"^\d*P,?", "", spec)
    match = _FORMAT.match(spec)
    if match is None:
        raise DataFormatError(f"{path}:4: cannot read the {what} format; expected e.g. (10I8) or (4E20.12)")
    return int(match.group(1) or 1), int(match.group(3))


def _section(lines: list[str], first: int, n_lines: int, count: int, fmt: tuple[int, int], path: Path, what: str):
    """``count`` fields from ``n_lines`` lines starting at 0-based line ``first``: (texts, file lines).

    A line holding exactly the expected number of blank-separated fields is split on blanks (some
    writers, scipy's among them, pad fields differently from the declared width); otherwise it is
    cut by the declared width, as Fortran reads it (fields may touch).
    """
    per_line, width = fmt
    texts: list[str] = []
    where: list[int] = []
    for k in range(first, first + n_lines):
        if k >= len(lines):
            raise DataFormatError(
                f"{path}: the file ends at line {len(lines)} inside the {what} (header promised more lines)"
            )
        line = lines[k]
        expected = per_line if k < first + n_lines - 1 else count - per_line * (n_lines - 1)
        fields = line.split()
        if len(fields) != expected:
            fields = [line[f * width : (f + 1) * width].strip() for f in range(per_line)]
        for field in filter(None, fields):
            texts.append(field)
            where.append(k + 1)
    if len(texts) != count:
        raise DataFormatError(f"{path}:{first + 1}-{first + n_lines}: expected {count} {what}, found {len(texts)}")
    return texts, where


def read_harwell_boeing(path) -> sp.csr_array:
    """The real symmetric matrix stored in the Harwell–Boeing file ``path``, shape (n, n), CSR.

    Parameters
    ----------
    path : str or os.PathLike
        The file.

    Raises
    ------
    DataFormatError
        Naming the file and line: an unsupported type (pattern, complex, elemental, rectangular,
        Hermitian, skew), a bad header, pointers or indices out of range, an unequal symmetric pair.
    """
    path = Path(path)
    lines = read_text(path, MATRIX_FILE).splitlines()
    if len(lines) < 4:
        raise DataFormatError(f"{path}: a Harwell-Boeing file has at least 4 header lines, found {len(lines)}")
    try:
        cards = [int(x) for x in lines[1].split()]
        counts = [int(x) for x in lines[2][3:].split()]
    except ValueError:
        raise DataFormatError(f"{path}:2-3: expected integer card counts and sizes in the header") from None
    if len(cards) < 4 or len(counts) < 3:
        raise DataFormatError(
            f"{path}:2-3: expected 'TOTCRD PTRCRD INDCRD VALCRD [RHSCRD]' and 'MXTYPE NROW NCOL NNZERO'"
        )
    ptr_lines, ind_lines, val_lines = cards[1], cards[2], cards[3]
    rhs_lines = cards[4] if len(cards) > 4 else 0
    mxtype = lines[2][:3].upper()
    n_rows, n_cols, nnz = counts[:3]
    if mxtype[0] != "R":
        kind = {"P": "pattern (no values)", "C": "complex"}.get(mxtype[0], "not a Harwell-Boeing type")
        raise DataFormatError(f"{path}:3: the matrix type is {kind}; a mass or stiffness matrix is real (RSA or RUA)")
    if mxtype[1] not in "SU" or mxtype[2] != "A":
        raise DataFormatError(f"{path}:3: matrix type not supported; expected RSA or RUA (real, assembled)")
    if n_rows != n_cols or n_rows < 1:
        raise DataFormatError(f"{path}:3: a mass or stiffness matrix is square, got {n_rows} × {n_cols}")
    formats = re.findall(r"\([^)]*\)", lines[3])
    if len(formats) < 3:
        raise DataFormatError(f"{path}:4: expected the pointer, index and value formats, got {len(formats)} formats")
    ptr_fmt = _fortran_format(formats[0], path, "pointer")
    ind_fmt = _fortran_format(formats[1], path, "index")
    val_fmt = _fortran_format(formats[2], path, "value")
    first = 5 if rhs_lines > 0 else 4
    ptr_text, ptr_where = _section(lines, first, ptr_lines, n_cols + 1, ptr_fmt, path, "column pointers")
    first += ptr_lines
    ind_text, ind_where = _section(lines, first, ind_lines, nnz, ind_fmt, path, "row indices")
    first += ind_lines
    val_text, val_where = _section(lines, first, val_lines, nnz, val_fmt, path, "values")
    try:
        pointers = np.array([int(t) for t in ptr_text])
        rows = np.array([int(t) for t in ind_text]) - 1
    except ValueError:
        raise DataFormatError(f"{path}: column pointers and row indices must be integers") from None
    parsed: list[float] = []
    for text, line in zip(val_text, val_where):
        try:
            parsed.append(parse_float(text))
        except ValueError:
            raise DataFormatError(f"{path}:{line}: expected a number in the values") from None
    if pointers[0] != 1 or pointers[-1] != nnz + 1 or np.any(np.diff(pointers) < 0):
        raise DataFormatError(
            f"{path}:{ptr_where[0]}: column pointers must start at 1, never decrease and end at NNZERO + 1 = {nnz + 1}"
        )
    bad = np.flatnonzero((rows < 0) | (rows >= n_rows))
    if bad.size:
        k = int(bad[0])
        raise DataFormatError(f"{path}:{ind_where[k]}: row index {rows[k] + 1} outside 1..{n_rows}")
    cols = np.repeat(np.arange(n_cols), np.diff(pointers))
    values = np.asarray(parsed, dtype=float)
    if not np.all(np.isfinite(values)):
        k = int(np.flatnonzero(~np.isfinite(values))[0])
        raise DataFormatError(f"{path}:{val_where[k]}: value {values[k]!r} is not finite")
    if mxtype[1] == "S" and np.any(rows < cols):
        k = int(np.flatnonzero(rows < cols)[0])
        raise DataFormatError(
            f"{path}:{ind_where[k]}: an RSA file stores the lower triangle, but entry ({rows[k] + 1}, {cols[k] + 1}) is above it"
        )
    entries = Entries(rows, cols, values, np.asarray(val_where))
    storage: Storage = "triangle" if mxtype[1] == "S" else "full"
    return assemble_symmetric(entries, n_rows, path=path, storage=storage, label=lambda i: f"row {int(i) + 1}")
