"""Reader of NIST Matrix Market files (``%%MatrixMarket`` header) holding a mass or stiffness matrix.

Format: R. F. Boisvert, R. Pozo, K. Remington, "The Matrix Market exchange formats: initial design",
NISTIR 5935 (1996).  Accepted::

    %%MatrixMarket matrix coordinate real|integer|double general|symmetric
    % comment lines
    n n nnz
    i j value          (1-based, nnz lines; symmetric files store one triangle)

and the dense ``array`` variant (``n n`` then the values column by column; the lower triangle for
``symmetric``).  ``complex``, ``pattern``, ``skew-symmetric`` and ``hermitian`` are refused: a mass
or stiffness matrix is real symmetric.  A ``general`` file must hold both halves, equal.

The format carries no DOF map; :func:`chatterlab.fe.read_matrices` takes it separately.  Abaqus also
writes ``.mtx`` files, in its own layout without this header: :mod:`chatterlab.fe.abaqus` reads those.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import scipy.sparse as sp

from chatterlab._reading import MATRIX_FILE, read_text
from chatterlab.errors import DataFormatError
from chatterlab.fe._triplets import Entries, Storage, assemble_symmetric, numbers, parse_float

__all__ = ["HEADER", "read_matrix_market"]

HEADER = "%%MatrixMarket"


def _row_label(i: int) -> str:
    return f"row {int(i) + 1}"


def read_matrix_market(path) -> sp.csr_array:
    """The real symmetric matrix stored in the Matrix Market file ``path``, shape (n, n), CSR.

    Parameters
    ----------
    path : str or os.PathLike
        The file.

    Raises
    ------
    DataFormatError
        Naming the file and line: a missing or unsupported header, a non-square size, an index out
        of range, a wrong entry count, a duplicate entry, an unequal symmetric pair.
    """
    path = Path(path)
    lines = read_text(path, MATRIX_FILE).splitlines()
    if not lines or not lines[0].startswith(HEADER):
        raise DataFormatError(
            f"{path}:1: expected a '{HEADER} matrix coordinate real symmetric' header; a .mtx file without it "
            "may be Abaqus's own layout (read it with format='abaqus')"
        )
    header = lines[0].split()
    if len(header) != 5 or header[1].lower() != "matrix":
        raise DataFormatError(f"{path}:1: expected '{HEADER} matrix <format> <field> <symmetry>'")
    layout, field, symmetry = (word.lower() for word in header[2:])
    if layout not in ("coordinate", "array"):
        raise DataFormatError(f"{path}:1: format must be 'coordinate' or 'array'")
    if field not in ("real", "integer", "double"):
        raise DataFormatError(f"{path}:1: field must be 'real' or 'integer' for a mass or stiffness matrix")
    if symmetry not in ("symmetric", "general"):
        raise DataFormatError(f"{path}:1: symmetry must be 'symmetric' or 'general' for a mass or stiffness matrix")
    data = [
        (number, line)
        for number, line in enumerate(lines[1:], start=2)
        if line.strip() and not line.lstrip().startswith("%")
    ]
    if not data:
        raise DataFormatError(f"{path}: no size line after the header")
    size_line, size_text = data[0]
    size = _integers(numbers(size_text), path, size_line, "size")
    expected = 3 if layout == "coordinate" else 2
    if len(size) != expected:
        what = "'rows columns entries'" if layout == "coordinate" else "'rows columns'"
        raise DataFormatError(f"{path}:{size_line}: expected the size line {what}, got {len(size)} numbers")
    n_rows, n_cols = size[0], size[1]
    if n_rows != n_cols or n_rows < 1:
        raise DataFormatError(f"{path}:{size_line}: a mass or stiffness matrix is square, got {n_rows} × {n_cols}")
    n = n_rows
    body = data[1:]
    if layout == "coordinate":
        entries = _coordinate_entries(body, path, n, size[2])
    else:
        entries = _array_entries(body, path, n, symmetric=symmetry == "symmetric")
    storage: Storage = "triangle" if symmetry == "symmetric" else "full"
    return assemble_symmetric(entries, n, path=path, storage=storage, label=_row_label)


def _integers(fields: list[str], path: Path, line: int, what: str) -> list[int]:
    try:
        return [int(f) for f in fields]
    except ValueError:
        raise DataFormatError(f"{path}:{line}: expected integers on the {what} line") from None


def _coordinate_entries_fast(body, n: int) -> Entries | None:
    """The entries of a well-formed coordinate body by vectorised parsing, or None for any doubt.

    10× faster than line by line (a 200,000-DOF FE matrix has ~10⁶ entries); a body with commas,
    Fortran exponents, a wrong field count, an index out of range or a non-finite value is left to
    :func:`_coordinate_entries`, whose messages name the line.
    """
    texts = [text for _, text in body]
    if any("," in text or len(text.split()) != 3 for text in texts):
        return None
    fields = np.array(" ".join(texts).split()).reshape(-1, 3)
    try:
        ij = fields[:, :2].astype(np.int64)
        values = fields[:, 2].astype(float)
    except ValueError:
        return None
    if ij.min(initial=1) < 1 or ij.max(initial=1) > n or not np.all(np.isfinite(values)):
        return None
    lines = np.array([number for number, _ in body], dtype=np.int64)
    return Entries(ij[:, 0] - 1, ij[:, 1] - 1, values, lines)


def _coordinate_entries(body, path: Path, n: int, nnz: int) -> Entries:
    if len(body) != nnz:
        raise DataFormatError(f"{path}: the size line announces {nnz} entries, the file holds {len(body)}")
    fast = _coordinate_entries_fast(body, n)
    if fast is not None:
        return fast
    rows, cols, values, lines = [], [], [], []
    for number, text in body:
        fields = numbers(text)
        if len(fields) != 3:
            raise DataFormatError(f"{path}:{number}: expected 'row column value', got {len(fields)} fields")
        try:
            i, j, value = int(fields[0]), int(fields[1]), parse_float(fields[2])
        except ValueError:
            raise DataFormatError(
                f"{path}:{number}: expected 'row column value' numbers (two integers and a value)"
            ) from None
        if not (1 <= i <= n and 1 <= j <= n):
            raise DataFormatError(f"{path}:{number}: index ({i}, {j}) outside the {n} × {n} matrix (1-based)")
        if not np.isfinite(value):
            raise DataFormatError(f"{path}:{number}: entry ({i}, {j}) is not finite: {value!r}")
        rows.append(i - 1)
        cols.append(j - 1)
        values.append(value)
        lines.append(number)
    return Entries.from_lists(rows, cols, values, lines)


def _array_entries(body, path: Path, n: int, *, symmetric: bool) -> Entries:
    if symmetric:
        pairs = [(i, j) for j in range(n) for i in range(j, n)]
    else:
        pairs = [(i, j) for j in range(n) for i in range(n)]
    if len(body) != len(pairs):
        raise DataFormatError(
            f"{path}: a {'symmetric ' if symmetric else ''}{n} × {n} array holds {len(pairs)} values, the file has {len(body)}"
        )
    rows, cols, values, lines = [], [], [], []
    for (i, j), (number, text) in zip(pairs, body):
        try:
            value = parse_float(text)
        except ValueError:
            raise DataFormatError(f"{path}:{number}: expected one number") from None
        if not np.isfinite(value):
            raise DataFormatError(f"{path}:{number}: entry ({i + 1}, {j + 1}) is not finite: {value!r}")
        if value != 0.0:
            rows.append(i)
            cols.append(j)
            values.append(value)
            lines.append(number)
    return Entries.from_lists(rows, cols, values, lines)
