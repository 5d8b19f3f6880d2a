"""``[structure] kind = "matrices"`` with matrix files: a raw sparse FE structure, and the points table.

When ``M`` and ``K`` are file names (Matrix Market, Harwell–Boeing or Abaqus text, read by
:func:`chatterlab.fe.read_matrices`) the structure is built sparse end to end — it is never made
dense, so a model of 10⁵–10⁶ DOFs loads in the memory of its matrices and
:func:`~chatterlab.dynamics.modes`, :func:`~chatterlab.dynamics.frf` and the lobes take the
band-limited path (:mod:`chatterlab.dynamics.band_limited`):

* DOF labels are ``"n<node>.<ux|uy|uz|rx|ry|rz>"`` (as the interface DOFs of an FE body);
* ``D = D_file + α M + β K + Σ dampers``: an optional damping-matrix file, Rayleigh damping
  (``[structure.rayleigh]``: ``alpha`` 1/s and ``beta`` s, or ``zeta`` at two ``freq_hz``) and
  discrete viscous dampers at DOFs (``[[structure.dampers]]``, to ground or between two DOFs);
* ``fixed`` removes the supported DOFs (node ids: all of a node's DOFs; labels: one DOF) from the rows
  and columns — the band-limited path needs a supported structure.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import cast, get_args

import numpy as np

from chatterlab import _repr
from chatterlab._config import Table, describe
from chatterlab.dynamics import Point, Structure
from chatterlab.errors import ConfigError, ModelError

__all__ = ["FILE_FORM_KEYS", "file_structure", "is_file_form", "points_from_table"]

#: Keys of ``[structure]`` in the file form (``M`` and ``K`` are file names).
FILE_FORM_KEYS = ("kind", "point", "M", "K", "D", "dof_map", "format", "fixed", "rayleigh", "dampers", "points")
_POINT_KEYS = ("dofs", "directions", "matrix")
_RAYLEIGH_KEYS = ("alpha", "beta", "zeta", "freq_hz")
_DAMPER_KEYS = ("dofs", "c")
_MAX_LISTED = 20  # DOF labels named in a message before it is cut short


def is_file_form(structure_data: Mapping) -> bool:
    """True when ``[structure]`` of ``kind = "matrices"`` names its mass matrix by a file."""
    return isinstance(structure_data.get("M"), str)


def _known(dofs: Sequence[str]) -> str:
    return str(list(dofs)) if len(dofs) <= _MAX_LISTED else f"[{_repr.names(dofs)}]"


def _point(table: Table, name: str, dofs: Sequence[str], index: Mapping[str, int]) -> Point:
    if "dofs" in table:
        if "directions" in table or "matrix" in table:
            raise ConfigError(f"{table.where}: give either 'dofs' or 'directions' and 'matrix', not both")
        mapping = table.raw("dofs")
        if not isinstance(mapping, Mapping) or not mapping:
            raise table.fail("dofs", 'a table of direction = DOF label, e.g. { x = "x1" }', mapping)
        for direction, dof in mapping.items():
            if dof not in index:
                raise ConfigError(
                    f"{table.at('dofs')}.{direction}: expected one of the DOFs {_known(dofs)}, got {dof!r}"
                )
        return Point.from_dofs(name, dict(mapping), dofs)
    directions = table.names("directions")
    return Point(name, directions, table.matrix("matrix", (len(directions), len(dofs))))


def points_from_table(table: Table, dofs: Sequence[str], point: str) -> dict[str, Point]:
    """The ``[structure.points.NAME]`` tables on ``dofs``; without any, the tool point is every DOF."""
    if "points" not in table:
        return {point: Point(point, tuple(dofs), np.eye(len(dofs)))}
    names = table.raw("points")
    if not isinstance(names, Mapping) or not names:
        raise table.fail("points", "a table of point tables, [structure.points.NAME]", names)
    points_table = table.table("points", list(names))
    index = {d: i for i, d in enumerate(dofs)}
    points = {name: _point(points_table.table(name, _POINT_KEYS), name, dofs, index) for name in names}
    if point not in points:
        raise ConfigError(f"{table.at('point')}: the tool point {point!r} is not one of the points {list(points)}")
    return points


def _rayleigh(table: Table) -> tuple[float, float]:
    """``(α in 1/s, β in s)`` of ``D = α M + β K``: given, or from a ratio ζ at two frequencies.

    ζ(ω) = α/(2ω) + βω/2 equals ζ at ω₁ and ω₂ for α = 2ζω₁ω₂/(ω₁+ω₂), β = 2ζ/(ω₁+ω₂).
    """
    if "zeta" in table or "freq_hz" in table:
        if "alpha" in table or "beta" in table:
            raise ConfigError(f"{table.where}: give either 'alpha' and 'beta' or 'zeta' and 'freq_hz', not both")
        zeta = table.number("zeta", minimum=0.0, strict=False)
        freq = table.raw("freq_hz")
        if not isinstance(freq, list) or len(freq) != 2 or not all(isinstance(f, (int, float)) for f in freq):
            raise table.fail("freq_hz", "two frequencies [f1, f2] in Hz", freq)
        if isinstance(freq[0], bool) or isinstance(freq[1], bool) or not 0.0 < freq[0] < freq[1] < np.inf:
            raise table.fail("freq_hz", "two frequencies 0 < f1 < f2 in Hz", freq)
        w1, w2 = 2.0 * np.pi * float(freq[0]), 2.0 * np.pi * float(freq[1])
        return 2.0 * zeta * w1 * w2 / (w1 + w2), 2.0 * zeta / (w1 + w2)
    return (
        table.number("alpha", minimum=0.0, strict=False, unit="1/s", default=0.0),
        table.number("beta", minimum=0.0, strict=False, unit="s", default=0.0),
    )


def _dampers(tables: list[Table], index: Mapping[str, int], n: int, fixed: set[str]):
    """Discrete viscous dampers (N·s/m or N·m·s/rad) as a sparse matrix in the rows of ``index``."""
    import scipy.sparse as sp

    rows: list[int] = []
    cols: list[int] = []
    values: list[float] = []
    for damper in tables:
        c = damper.number("c", minimum=0.0, unit="N·s/m")
        labels = damper.raw("dofs")
        if not isinstance(labels, list) or len(labels) not in (1, 2) or not all(isinstance(x, str) for x in labels):
            raise damper.fail("dofs", 'one DOF label (to ground) or two (between them), e.g. ["n12.uy"]', labels)
        for label in labels:
            if label not in index and label not in fixed:
                raise ConfigError(f"{damper.at('dofs')}: unknown DOF {label!r}; DOFs are {_known(list(index))}")
        free = [index[label] for label in labels if label in index]  # an end on a support is grounded
        if len(labels) == 2 and labels[0] == labels[1]:
            raise damper.fail("dofs", "two different DOFs", labels)
        if len(free) == 2:
            i, j = free
            rows += [i, j, i, j]
            cols += [i, j, j, i]
            values += [c, c, -c, -c]
        elif free:
            rows.append(free[0])
            cols.append(free[0])
            values.append(c)
    return sp.csr_array((values, (rows, cols)), shape=(n, n))


def _fixed(table: Table, model, labels: Sequence[str]) -> list[int]:
    """Rows of the supported DOFs: ``fixed`` lists node ids (all their DOFs) and DOF labels."""
    entries = table.raw("fixed", [])
    if not isinstance(entries, list):
        raise table.fail("fixed", 'a list of node ids and DOF labels, e.g. [1, "n9.uz"]', entries)
    index = {label: i for i, label in enumerate(labels)}
    rows: set[int] = set()
    for k, entry in enumerate(entries):
        if isinstance(entry, int) and not isinstance(entry, bool):
            try:
                rows.update(model.node_dofs(entry))
            except ModelError as exc:
                raise ConfigError(f"{table.at('fixed')}[{k}]: {exc}") from None
        elif isinstance(entry, str) and entry in index:
            rows.add(index[entry])
        else:
            raise ConfigError(
                f"{table.at('fixed')}[{k}]: expected a node id or a DOF label such as {labels[0]!r}, got {describe(entry)}"
            )
    if len(rows) == len(labels):
        raise ConfigError(f"{table.at('fixed')}: every DOF of the model is fixed")
    return sorted(rows)


def file_structure(table: Table, resolve: Callable[[str], Path]) -> tuple[Structure, str]:
    """``kind = "matrices"`` with matrix files (see the module docstring) → a sparse Structure.

    ``resolve`` turns a file name of the table into a path (relative to the model file's folder).
    """
    import scipy.sparse as sp

    from chatterlab.fe import DOF_NAMES, MatrixFormat, read_matrices, read_matrix

    point = table.string("point", default="tool")
    fmt = cast(MatrixFormat, table.string("format", default="auto", choices=get_args(MatrixFormat)))
    mass, stiffness = resolve(table.string("M")), resolve(table.string("K"))
    dof_map = resolve(table.string("dof_map")) if "dof_map" in table else None
    model = read_matrices(mass, stiffness, dofs=dof_map, format=fmt)
    labels = tuple(f"n{node}.{DOF_NAMES[dof]}" for node, dof in model.dofs)
    M, K = sp.csr_array(model.M), sp.csr_array(model.K)
    D = read_matrix(resolve(table.string("D")), model.dofs, format=fmt) if "D" in table else sp.csr_array(M.shape)
    alpha, beta = _rayleigh(table.table("rayleigh", _RAYLEIGH_KEYS, default={}))
    D = D + alpha * M + beta * K
    fixed = _fixed(table, model, labels)
    free = np.setdiff1d(np.arange(len(labels)), fixed)
    fixed_labels = {labels[i] for i in fixed}
    labels = tuple(labels[i] for i in free)
    index = {label: i for i, label in enumerate(labels)}
    M, D, K = (sp.csr_array(A[free][:, free]) for A in (M, D, K))
    if "dampers" in table:
        dampers = table.tables("dampers", _DAMPER_KEYS)
        D = D + _dampers(dampers, index, len(labels), fixed_labels)
    if "points" not in table:  # every DOF a direction of the tool point: not for an FE model
        raise ConfigError(
            f"{table.where}: missing [structure.points.{point}]: name the tool point's DOFs, "
            f'e.g. dofs = {{ y = "{labels[-1]}" }}'
        )
    points = points_from_table(table, labels, point)
    return Structure(M, sp.csr_array(D), K, labels, points), point
