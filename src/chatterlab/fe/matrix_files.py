"""Finite-element models from files: mass and stiffness matrix files with a DOF map, or ``.npz``.

* :func:`read_matrices` reads a mass and a stiffness file in Matrix Market, Harwell–Boeing or Abaqus
  matrix text (recognised by content, see :func:`detect_format`).  Matrix Market and Harwell–Boeing
  files, and Abaqus's coordinate layout, carry no DOF map: give it as ``dofs=[(node, dof), ...]``
  (one pair per matrix row) or as the path of a DOF-map file::

      # node, dof        one line per matrix row, in row order
      1, 1               dof as 1..6 or ux, uy, uz, rx, ry, rz
      1, ux

  Abaqus matrix-input files name each entry's node and DOF; their rows are all ``(node, DOF)`` of
  both files sorted by node, then DOF, unless ``dofs`` is given.
* ``nodes`` (optional) gives node coordinates in m: a mapping ``{id: (x, y, z)}`` or the path of a
  text file of lines ``id, x, y, z``.
* :func:`read_matrix` reads one more matrix (a damping matrix) in the rows of a given DOF map.
* :func:`read_npz` / :func:`write_npz`: one NumPy archive with arrays ``M`` (n, n), ``K`` (n, n),
  ``dofs`` (n, 2) integer ``(node, dof)`` rows, and optionally ``nodes`` (m, 4) rows ``id, x, y, z``.

Every error is a :class:`~chatterlab.errors.DataFormatError` naming the file and, where there is
one, the line.
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, Literal

import numpy as np

from chatterlab._reading import MATRIX_FILE, FileKind, checked_path, read_npz_arrays, read_text
from chatterlab.errors import DataFormatError, ModelError
from chatterlab.fe._triplets import numbers, parse_float
from chatterlab.fe.abaqus import read_abaqus_file
from chatterlab.fe.harwell_boeing import read_harwell_boeing
from chatterlab.fe.matrix_market import HEADER, read_matrix_market
from chatterlab.fe.model import DOF_NAMES, FEModel

__all__ = [
    "MatrixFormat",
    "detect_format",
    "read_dof_map",
    "read_matrices",
    "read_matrix",
    "read_node_table",
    "read_npz",
    "write_npz",
]

MatrixFormat = Literal["auto", "matrix-market", "harwell-boeing", "abaqus"]

_HEAD_BYTES = 4096  # the three header lines any layout is recognised by
_HB_TYPE = re.compile(r"^[RCP][SUHZR][AE]\s")
_DOF_BY_NAME = {name: k for k, name in enumerate(DOF_NAMES) if name}


def detect_format(path) -> Literal["matrix-market", "harwell-boeing", "abaqus"]:
    """The layout of a matrix file, by content: a ``%%MatrixMarket`` header, the Harwell–Boeing
    header (integer card counts on line 2, a type such as ``RSA`` on line 3), else Abaqus text.

    Parameters
    ----------
    path : str or os.PathLike
        The file.
    """
    path = checked_path(path, MATRIX_FILE)
    with path.open("rb") as handle:
        start = handle.read(_HEAD_BYTES)  # the reader proper decodes strictly; a guess needs no more
    head = (start.decode("utf-8-sig", errors="replace").splitlines() + ["", "", ""])[:3]
    if head[0].startswith(HEADER):
        return "matrix-market"
    card_counts = head[1].split()
    if _HB_TYPE.match(head[2]) and 4 <= len(card_counts) <= 5 and all(c.isdigit() for c in card_counts):
        return "harwell-boeing"
    return "abaqus"


def _dof_number(text: str, path: Path, line: int) -> int:
    word = text.strip().lower()
    if word in _DOF_BY_NAME:
        return _DOF_BY_NAME[word]
    try:
        dof = int(word)
    except ValueError:
        dof = 0
    if not 1 <= dof <= 6:
        raise DataFormatError(f"{path}:{line}: DOF must be 1..6 or one of {list(_DOF_BY_NAME)}")
    return dof


def _data_lines(path: Path, what: str):
    for number, raw in enumerate(read_text(path, FileKind(what, MATRIX_FILE.max_bytes)).splitlines(), start=1):
        line = raw.split("#", 1)[0].strip()
        if line:
            yield number, line


def read_dof_map(path) -> tuple[tuple[int, int], ...]:
    """``(node, dof)`` per matrix row from a DOF-map file (lines ``node, dof``; ``#`` comments).

    Parameters
    ----------
    path : str or os.PathLike
        The file.
    """
    path = Path(path)
    dofs: list[tuple[int, int]] = []
    seen: dict[tuple[int, int], int] = {}
    for number, line in _data_lines(path, "DOF map"):
        fields = numbers(line)
        if len(fields) != 2:
            raise DataFormatError(f"{path}:{number}: expected 'node, dof', got {len(fields)} fields")
        try:
            node = int(fields[0])
        except ValueError:
            raise DataFormatError(f"{path}:{number}: node must be an integer id") from None
        key = (node, _dof_number(fields[1], path, number))
        if key in seen:
            raise DataFormatError(
                f"{path}:{number}: node {key[0]} DOF {key[1]} is listed twice (also line {seen[key]})"
            )
        seen[key] = number
        dofs.append(key)
    if not dofs:
        raise DataFormatError(f"{path}: the DOF map is empty")
    return tuple(dofs)


def read_node_table(path) -> dict[int, np.ndarray]:
    """Node coordinates in m from lines ``id, x, y, z`` (``#`` comments).

    Parameters
    ----------
    path : str or os.PathLike
        The file.
    """
    path = Path(path)
    nodes: dict[int, np.ndarray] = {}
    for number, line in _data_lines(path, "node table"):
        fields = numbers(line)
        try:
            if len(fields) != 4:
                raise ValueError
            node = int(fields[0])
            xyz = np.array([parse_float(f) for f in fields[1:]])
        except ValueError:
            raise DataFormatError(f"{path}:{number}: expected 'id, x, y, z' (integer id, coordinates in m)") from None
        if node in nodes:
            raise DataFormatError(f"{path}:{number}: node {node} is listed twice")
        nodes[node] = xyz
    return nodes


def _resolve_dofs(dofs) -> tuple[tuple[int, int], ...] | None:
    if dofs is None:
        return None
    if isinstance(dofs, (str, Path)):
        return read_dof_map(dofs)
    try:
        return tuple((int(node), int(dof)) for node, dof in dofs)
    except (TypeError, ValueError):
        raise ModelError(f"dofs: expected a DOF-map path or pairs (node, dof), got {dofs!r:.80}") from None


def read_matrices(
    mass_file,
    stiffness_file,
    *,
    dofs: Sequence[tuple[int, int]] | str | Path | None = None,
    nodes: Mapping[int, Sequence[float]] | str | Path | None = None,
    format: MatrixFormat = "auto",
) -> FEModel:
    """An :class:`FEModel` from a mass file and a stiffness file (see the module docstring).

    Parameters
    ----------
    mass_file, stiffness_file : str or Path
        The two matrix files, each Matrix Market, Harwell–Boeing or Abaqus text.
    dofs : sequence of (node, dof), or path of a DOF-map file, optional
        Row order; required unless both files are Abaqus matrix-input layout.
    nodes : mapping of id to (x, y, z), or path of a node table, optional
        Node coordinates, m.
    format : {"auto", "matrix-market", "harwell-boeing", "abaqus"}
        Layout of both files; ``"auto"`` recognises each by its content.
    """
    if format not in ("auto", "matrix-market", "harwell-boeing", "abaqus"):
        raise ModelError(f"format: expected 'auto', 'matrix-market', 'harwell-boeing' or 'abaqus', got {format!r}")
    paths = (Path(mass_file), Path(stiffness_file))
    dof_map = _resolve_dofs(dofs)
    layouts = [detect_format(p) if format == "auto" else format for p in paths]
    abaqus = {p: read_abaqus_file(p) for p, layout in zip(paths, layouts) if layout == "abaqus"}
    if dof_map is None:
        needs_map = [p for p, layout in zip(paths, layouts) if layout != "abaqus" or abaqus[p].coordinate]
        if needs_map:
            kind = {
                "matrix-market": "Matrix Market",
                "harwell-boeing": "Harwell-Boeing",
                "abaqus": "Abaqus coordinate-layout",
            }
            raise DataFormatError(
                f"{needs_map[0]}: this {kind[layouts[paths.index(needs_map[0])]]} file carries no DOF map; pass "
                "dofs=[(node, dof), ...] or dofs='<DOF-map file>' (lines 'node, dof', one per matrix row)"
            )
        dof_map = tuple(sorted(abaqus[paths[0]].dofs() | abaqus[paths[1]].dofs()))
    matrices = [_matrix_in_rows(path, layout, dof_map, abaqus.get(path)) for path, layout in zip(paths, layouts)]
    # Coordinates as given (array_like); FEModel validates and stores them as arrays.
    node_table: Mapping[int, Any] = read_node_table(nodes) if isinstance(nodes, (str, Path)) else dict(nodes or {})
    try:
        return FEModel(matrices[0], matrices[1], dof_map, node_table)
    except ModelError as exc:
        raise DataFormatError(f"{paths[0]}, {paths[1]}: {exc}") from None


def _matrix_in_rows(path: Path, layout: str, dof_map, abaqus_file=None):
    """The sparse matrix of one file in the rows of ``dof_map``; its size must match the map."""
    if layout == "abaqus":
        matrix = (abaqus_file or read_abaqus_file(path)).assemble(dof_map)
    elif layout == "matrix-market":
        matrix = read_matrix_market(path)
    else:
        matrix = read_harwell_boeing(path)
    if matrix.shape[0] != len(dof_map):
        raise DataFormatError(
            f"{path}: the matrix has {matrix.shape[0]} rows but the DOF map lists {len(dof_map)} DOFs"
        )
    return matrix


def read_matrix(path, dofs: Sequence[tuple[int, int]] | str | Path, *, format: MatrixFormat = "auto"):
    """One symmetric matrix file (e.g. a damping matrix) in the rows of a DOF map, as ``scipy.sparse.csr_array``.

    Parameters
    ----------
    path : str or Path
        Matrix Market, Harwell–Boeing or Abaqus text.
    dofs : sequence of (node, dof), or path of a DOF-map file
        The rows (e.g. ``model.dofs`` of the :class:`FEModel` the matrix belongs to).
    format : {"auto", "matrix-market", "harwell-boeing", "abaqus"}
        Layout; ``"auto"`` recognises it by content.
    """
    if format not in ("auto", "matrix-market", "harwell-boeing", "abaqus"):
        raise ModelError(f"format: expected 'auto', 'matrix-market', 'harwell-boeing' or 'abaqus', got {format!r}")
    dof_map = _resolve_dofs(dofs)
    if dof_map is None:
        raise ModelError("dofs: expected a DOF-map path or pairs (node, dof), one per matrix row, got None")
    path = Path(path)
    return _matrix_in_rows(path, detect_format(path) if format == "auto" else format, dof_map)


def read_npz(path) -> FEModel:
    """An :class:`FEModel` from a NumPy archive with ``M``, ``K``, ``dofs`` and optional ``nodes``.

    Parameters
    ----------
    path : str or os.PathLike
        The file.
    """
    path = Path(path)
    archive = read_npz_arrays(path, names=("M", "K", "dofs", "nodes"))
    missing = [key for key in ("M", "K", "dofs") if key not in archive]
    if missing:
        raise DataFormatError(f"{path}: missing array(s) {missing}; expected M (n, n), K (n, n), dofs (n, 2)")
    M, K, dofs = archive["M"], archive["K"], archive["dofs"]
    nodes = archive.get("nodes", np.zeros((0, 4)))
    if dofs.ndim != 2 or dofs.shape[1] != 2 or not np.issubdtype(dofs.dtype, np.integer):
        raise DataFormatError(
            f"{path}: dofs must be an integer array of shape (n, 2) (node, dof), got {dofs.dtype} {dofs.shape}"
        )
    if nodes.ndim != 2 or nodes.shape[1] != 4:
        raise DataFormatError(f"{path}: nodes must have shape (m, 4) rows (id, x, y, z), got {nodes.shape}")
    if nodes.size and np.any(nodes[:, 0] != np.round(nodes[:, 0])):
        raise DataFormatError(f"{path}: nodes[:, 0] must hold integer node ids")
    node_table = {int(row[0]): row[1:] for row in nodes}
    if len(node_table) != nodes.shape[0]:
        raise DataFormatError(f"{path}: nodes lists a node id twice")
    try:
        return FEModel(M, K, tuple(map(tuple, dofs.tolist())), node_table)
    except ModelError as exc:
        raise DataFormatError(f"{path}: {exc}") from None


def write_npz(path, model: FEModel) -> None:
    """Write ``model`` as ``.npz`` (dense ``M``, ``K``; ``dofs``; ``nodes`` if known) for :func:`read_npz`.

    Parameters
    ----------
    path : str or os.PathLike
        The ``.npz`` file written.
    model : FEModel
        The model.
    """
    M, K = model.dense()
    nodes = np.array([[node, *xyz] for node, xyz in model.nodes.items()], dtype=float).reshape(-1, 4)
    np.savez(Path(path), M=M, K=K, dofs=np.array(model.dofs, dtype=np.int64).reshape(-1, 2), nodes=nodes)
