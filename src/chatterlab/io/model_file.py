"""Model files (TOML): a machine's structure, its cut and its feed drives → :class:`~chatterlab.machine.Machine`.

A model file is data, never code: it is parsed with :mod:`tomllib` and checked strictly — an
unknown key, a missing key, a wrong type or a value out of range is a
:class:`~chatterlab.errors.ConfigError` naming the file, table, key and the expected value, e.g.
``model.toml: [structure.modes][2].freq_hz: expected a number > 0 Hz, got -5``.

Structure forms (``[structure] kind = ...``; the schema is in ``docs/model-file.md``):

* ``"modal"``    — modes at the tool point (f_r, ζ_r, modal stiffness k_r or mass m_r, direction
  d_r) → :meth:`Structure.from_modal`;
* ``"matrices"`` — ``dofs``, ``M``, ``D``, ``K`` (eq. 22) and optional ``[structure.points.NAME]``;
  or ``M``, ``K`` (and ``D``) as matrix files of an FE model, kept sparse, with supports, Rayleigh
  damping and dampers (:mod:`chatterlab.io._fe_structure`);
* ``"assembly"`` — a multibody assembly, parsed by :func:`chatterlab.mechanics.assembly_from_dict`
  and linearised.

``[cut]`` gives an :class:`~chatterlab.process.OrthogonalCut` (vectors, or the paper's β) — or,
with ``kind = "milling"``, a :class:`~chatterlab.process.MillingCut` and its tool;
``[[drives]]`` tables are parsed by :func:`chatterlab.drive.drives_from_dict`.

A file whose ``[model]`` table names a ``format`` is built by the builder registered for that
format in :mod:`chatterlab.machine` (``"cross-slide"``: the paper's cross slide of
:mod:`chatterlab.models.cross_slide` and its edited copies), so every command that takes ``--model``
reads it too; this module knows no model.
"""

from __future__ import annotations

import copy
import os
from collections.abc import Mapping
from dataclasses import replace
from pathlib import Path

import numpy as np

from chatterlab._config import Table
from chatterlab._files import atomic_write
from chatterlab._reading import MODEL_FILE, read_toml
from chatterlab.dynamics import Point, Structure
from chatterlab.errors import ConfigError, ModelError
from chatterlab.io import _toml_writer
from chatterlab.io._fe_structure import FILE_FORM_KEYS, file_structure, is_file_form, points_from_table
from chatterlab.machine import Machine, format_builder
from chatterlab.process import MillingCut, MillingTool, OrthogonalCut

__all__ = ["MachineModel", "load_model", "model_from_dict", "model_data", "model_to_toml", "dump_model"]

_KINDS = ("modal", "matrices", "assembly")
_ROOT_KEYS = ("structure", "cut", "drives")
_MODAL_KEYS = ("kind", "point", "directions", "modes")
_MODE_KEYS = ("freq_hz", "zeta", "k", "m", "direction")
_MATRIX_KEYS = ("kind", "point", "dofs", "M", "D", "K", "points")
_CUT_KEYS = ("kind", "c0", "normal", "force", "beta_deg", "tangent", "directions", "factor")
_CUT_KINDS = ("turning", "milling")
_MILLING_KEYS = (
    "kind",
    "teeth",
    "diameter",
    "pitch_deg",
    "pitch_variation_deg",
    "helix_deg",
    "runout",
    "kt",
    "kr",
    "ka",
    "radial_depth",
    "immersion",
    "mode",
    "feed_per_tooth",
    "directions",
)
_LOADER_KEYS = ("kind", "point")  # read here, not passed on to assembly_from_dict


#: The machine a model file describes: :class:`chatterlab.machine.Machine` (this name is kept for
#: existing code).
MachineModel = Machine


# ----------------------------------------------------------------------------- structure forms
def _modal_structure(table: Table) -> tuple[Structure, str]:
    """``kind = "modal"``: modes at one point (textbook / CutPro form) → Structure.from_modal."""
    point = table.string("point", default="tool")
    directions = table.names("directions")
    modes = [_mode(mode, directions) for mode in table.tables("modes", _MODE_KEYS)]
    return _structure_of_modes(modes, directions, point), point


def _mode(mode: Table, directions: tuple[str, ...]) -> tuple[float, float, float, np.ndarray]:
    """One ``[[structure.modes]]`` table: (f_r Hz, ζ_r, k_r N/m, direction vector)."""
    f = mode.number("freq_hz", minimum=0.0, unit="Hz")
    zeta = mode.number("zeta", minimum=0.0, strict=False)
    if ("k" in mode) == ("m" in mode):
        raise ConfigError(f"{mode.where}: give exactly one of 'k' (modal stiffness, N/m) or 'm' (modal mass, kg)")
    if "k" in mode:
        stiffness = mode.number("k", minimum=0.0, unit="N/m")
    else:
        stiffness = _stiffness_of_mass(mode.number("m", minimum=0.0, unit="kg"), f)
    if "direction" in mode:
        vector = mode.vector("direction", len(directions), nonzero=True, labels=directions)
    elif len(directions) == 1:
        vector = np.ones(1)
    else:
        raise ConfigError(f"{mode.where}: missing required key 'direction' (a vector in {list(directions)})")
    return f, zeta, stiffness, vector


def _stiffness_of_mass(m: float, freq_hz: float) -> float:
    """Modal stiffness k = m·(2π f)², N/m, of a mode given by its modal mass m (kg) at f (Hz)."""
    return m * (2.0 * np.pi * freq_hz) ** 2


def _structure_of_modes(modes, directions: tuple[str, ...], point: str) -> Structure:
    """The Structure of the parsed modes of :func:`_mode`."""
    freq, zeta, stiffness, vectors = zip(*modes)
    return Structure.from_modal(
        list(freq), list(zeta), k=list(stiffness), mode_directions=np.array(vectors), directions=directions, point=point
    )


def _matrix_structure(table: Table) -> tuple[Structure, str]:
    """``kind = "matrices"``: M, D, K with DOF labels (eq. 22) and the points on them."""
    point = table.string("point", default="tool")
    dofs = table.names("dofs")
    n = len(dofs)
    M, D, K = (table.matrix(key, (n, n)) for key in ("M", "D", "K"))
    return Structure.from_matrices(M, D, K, dofs=dofs, points=points_from_table(table, dofs, point)), point


def _assembly_structure(data: Mapping, source: str, base_dir: str | None):
    """``kind = "assembly"``: the mechanics package parses and linearises the assembly."""
    from chatterlab.mechanics import assembly_from_dict

    rest = {k: v for k, v in data.items() if k not in _LOADER_KEYS}
    assembly = assembly_from_dict(rest, where=f"{source}: [structure]", base_dir=base_dir)
    return assembly, assembly.linearize()


def _name_in(folder: Path, name: str) -> Path:
    """A file name of a model file: relative names refer to the model file's ``folder``."""
    path = Path(name)
    return path if path.is_absolute() else folder / path


# ----------------------------------------------------------------------------- cut, drives
def _cut(table: Table, tool: Point) -> OrthogonalCut:
    """``[cut]``: C0 and the normal / force vectors, or the paper's β from the tangent axis."""
    c0 = table.number("c0", minimum=0.0, unit="N/m²")
    if "directions" in table:
        directions = table.names("directions")
        missing = [d for d in directions if d not in tool.directions]
        if missing:
            raise table.fail("directions", f"directions of point {tool.name!r} {list(tool.directions)}", missing)
    else:
        directions = tool.directions
    factor = table.number("factor", default=1.0)
    if factor == 0:
        raise table.fail("factor", "a non-zero number", 0)
    if "beta_deg" in table:
        if "force" in table:
            raise ConfigError(
                f"{table.where}: give either 'beta_deg' with 'normal' and 'tangent' names or a 'force' vector"
            )
        beta = table.number("beta_deg", unit="degrees")
        normal = table.string("normal", choices=directions)
        tangent = table.string("tangent", choices=directions)
        if normal == tangent:
            raise table.fail("tangent", f"a direction other than the normal {normal!r}", tangent)
        cut = OrthogonalCut.from_beta(c0, beta, normal=normal, tangent=tangent, directions=directions)
        return cut if factor == 1.0 else replace(cut, factor=factor)  # from_beta's factor is 1
    if "tangent" in table:
        raise ConfigError(f"{table.where}: 'tangent' goes with 'beta_deg'; with vectors give 'normal' and 'force'")
    normal_vector = table.vector("normal", len(directions), nonzero=True, labels=directions)
    force = table.vector("force", len(directions), nonzero=True, labels=directions)
    return OrthogonalCut(c0, normal_vector, force, directions, factor)


def _alternating_pitch(table: Table, teeth: int, pitch) -> np.ndarray:
    """``pitch_variation_deg = Δ``: the alternating pitch 360/N + Δ, 360/N − Δ, … (N even), deg.

    One number, so a study can sweep the pitch while the angles keep closing the circle.
    """
    if pitch is not None:
        raise ConfigError(f"{table.where}: give 'pitch_deg' or 'pitch_variation_deg', not both")
    if teeth % 2:
        raise table.fail("pitch_variation_deg", "an even number of teeth (alternating pitch)", f"{teeth} teeth")
    uniform = 360.0 / teeth
    delta = table.number("pitch_variation_deg", strict=False, unit="deg")
    if not abs(delta) < uniform:
        raise table.fail("pitch_variation_deg", f"an angle with |Δ| < 360/N = {uniform:.6g} deg", delta)
    return uniform + delta * (1.0 - 2.0 * (np.arange(teeth) % 2))


def _milling_cut(table: Table, tool_point: Point) -> MillingCut:
    """``[cut] kind = "milling"``: the cutter, the cutting-force coefficients and the engagement (SI)."""
    if "directions" in table:
        directions = table.names("directions")
    elif {"x", "y"} <= set(tool_point.directions):
        directions = ("x", "y")
    elif len(tool_point.directions) == 2:
        directions = tuple(tool_point.directions)
    else:
        raise ConfigError(
            f"{table.where}: missing 'directions': the tool point {tool_point.name!r} has directions "
            f"{list(tool_point.directions)}; name the feed x and the normal y, e.g. directions = ['u', 'v']"
        )
    if len(directions) != 2:
        raise table.fail("directions", "two names, the feed direction x and the normal y", list(directions))
    missing = [d for d in directions if d not in tool_point.directions]
    if missing:
        raise table.fail(
            "directions", f"directions of point {tool_point.name!r} {list(tool_point.directions)}", missing
        )
    teeth = table.integer("teeth", minimum=1)
    diameter = table.number("diameter", minimum=0.0, unit="m")
    pitch = table.array("pitch_deg", (teeth,), default=None)
    if "pitch_variation_deg" in table:
        pitch = _alternating_pitch(table, teeth, pitch)
    runout = table.array("runout", (teeth,), default=None)
    tool = MillingTool(teeth, diameter, pitch, table.number("helix_deg", default=0.0), runout)
    if ("radial_depth" in table) == ("immersion" in table):
        raise ConfigError(f"{table.where}: give exactly one of 'radial_depth' (a_e, m) or 'immersion' (a_e/D)")
    if "immersion" in table:
        immersion = table.number("immersion", minimum=0.0)
        if immersion > 1.0:
            raise table.fail("immersion", "a_e/D in (0, 1]", immersion)
        radial_depth = immersion * diameter
    else:
        radial_depth = table.number("radial_depth", minimum=0.0, unit="m")
    return MillingCut(
        tool,
        kt=table.number("kt", minimum=0.0, unit="N/m²"),
        kr=table.number("kr", minimum=0.0, strict=False, unit="N/m²"),
        radial_depth=radial_depth,
        mode=table.string("mode", choices=("down", "up", "slot"), default="down"),
        ka=table.number("ka", minimum=0.0, strict=False, unit="N/m²", default=0.0),
        feed_per_tooth=table.number("feed_per_tooth", minimum=0.0, strict=False, unit="m", default=0.0),
        directions=(directions[0], directions[1]),
    )


def _cut_section(root: Table, tool: Point) -> OrthogonalCut | MillingCut | None:
    """The ``[cut]`` table of the model file's ``root`` (None without one), for the tool point ``tool``."""
    if "cut" not in root:
        return None
    try:
        raw_cut = root.raw("cut")
        cut_header = Table(raw_cut, root.source, "cut", tuple(raw_cut) if isinstance(raw_cut, Mapping) else ())
        if cut_header.string("kind", choices=_CUT_KINDS, default="turning") == "milling":
            return _milling_cut(root.table("cut", _MILLING_KEYS), tool)
        return _cut(root.table("cut", _CUT_KEYS), tool)
    except ConfigError:
        raise
    except ModelError as exc:
        raise ConfigError(f"{root.source}: [cut]: {exc}") from exc


def _drives(tables, source: str) -> tuple:
    where = f"{source}: [[drives]]"
    if not isinstance(tables, list) or not all(isinstance(t, Mapping) for t in tables):
        raise ConfigError(f"{where}: expected an array of tables ([[drives]]), got {type(tables).__name__}")
    from chatterlab.drive import drives_from_dict

    return tuple(drives_from_dict(tables, where=where))


# ----------------------------------------------------------------------------- entry points
def model_from_dict(data: Mapping, *, source: str = "<dict>", base_dir: str | os.PathLike | None = None) -> Machine:
    """Build a :class:`~chatterlab.machine.Machine` from parsed model-file data (see the module docstring).

    ``source`` starts every error message; ``base_dir`` is the folder relative file names in the
    data refer to (default: the current folder).

    Parameters
    ----------
    data : mapping
        Parsed model-file data (the TOML tables).
    source : str
        Start of every error message (the file name).
    base_dir : str or os.PathLike, optional
        Folder that relative file names in the data refer to.
    """
    base_dir = os.fspath(base_dir) if base_dir is not None else None
    header = data.get("model") if isinstance(data, Mapping) else None
    if isinstance(header, Mapping) and "format" in header:
        build = format_builder(header["format"], where=f"{source}: [model].format")
        return build(data, source=source, base_dir=base_dir)
    root = Table(data, source, "", _ROOT_KEYS)
    raw_structure = root.raw("structure")
    if not isinstance(raw_structure, Mapping):
        raise root.fail("structure", "a table [structure]", raw_structure)
    header = Table(raw_structure, source, "structure", tuple(raw_structure))  # each form checks its keys
    kind = header.string("kind", choices=_KINDS)
    assembly = None
    try:
        if kind == "modal":
            structure, point = _modal_structure(root.table("structure", _MODAL_KEYS))
        elif kind == "matrices" and is_file_form(raw_structure):
            folder = Path(base_dir) if base_dir is not None else Path.cwd()
            structure, point = file_structure(
                root.table("structure", FILE_FORM_KEYS), lambda name: _name_in(folder, name)
            )
        elif kind == "matrices":
            structure, point = _matrix_structure(root.table("structure", _MATRIX_KEYS))
        else:
            point = header.string("point", default="tool")
            assembly, structure = _assembly_structure(raw_structure, source, base_dir)
    except ConfigError:
        raise
    except ModelError as exc:
        raise ConfigError(f"{source}: [structure]: {exc}") from exc
    if point not in structure.points:
        raise ConfigError(
            f"{source}: [structure].point: {point!r} is not a point of the structure {sorted(structure.points)}"
        )
    cut = _cut_section(root, structure.point(point))
    drives = _drives(root.raw("drives"), source) if "drives" in root else ()
    return Machine(
        structure, cut, point, drives, assembly, copy.deepcopy(dict(data)), source, base_dir, model_from_dict
    )


def load_model(path: str | os.PathLike) -> Machine:
    """Read a model file (TOML) and build its :class:`~chatterlab.machine.Machine`.

    The file is read with the limits of :mod:`chatterlab._reading` (a regular UTF-8 file of at
    most 16 MiB, nesting and integers checked); a TOML syntax error is reported with tomllib's line
    and column.

    Parameters
    ----------
    path : str or os.PathLike
        The TOML model file.
    """
    source = os.fspath(path)
    data = read_toml(path, MODEL_FILE)
    return model_from_dict(data, source=source, base_dir=os.path.dirname(os.path.abspath(source)))


# ----------------------------------------------------------------------------- writing
def model_data(structure: Structure, *, cut: OrthogonalCut | None = None, point: str = "tool") -> dict:
    """Model-file data of any structure in the ``"matrices"`` form (and its cut, as vectors).

    Every point is written as a ``directions`` + ``matrix`` table, so the data rebuilds the same
    Structure exactly: ``model_from_dict(model_data(s)).structure``.

    Parameters
    ----------
    structure : Structure
        The structure written.
    cut : OrthogonalCut, optional
        A cut, written as its vectors.
    point : str
        Tool point named in the ``[structure]`` table.
    """
    if structure.is_sparse:
        raise ModelError(
            f"model_data: a sparse structure ({structure.n_dof} DOFs) is not written as nested lists; "
            'keep its matrix files and name them in the model file (kind = "matrices", M = "….mtx")'
        )
    points = {
        name: {"directions": list(p.directions), "matrix": p.matrix.tolist()} for name, p in structure.points.items()
    }
    table: dict = {"kind": "matrices", "point": point, "dofs": list(structure.dofs)}
    table.update(M=structure.M.tolist(), D=structure.D.tolist(), K=structure.K.tolist())
    if points:
        table["points"] = points
    data: dict = {"structure": table}
    if cut is not None:
        data["cut"] = {
            "c0": cut.c0,
            "directions": list(cut.directions),
            "normal": cut.normal.tolist(),
            "force": cut.force.tolist(),
            "factor": cut.factor,
        }
    return data


def model_to_toml(model: Machine | Mapping) -> str:
    """TOML text of a model (its :attr:`~chatterlab.machine.Machine.data`) or of model-file data.

    Parameters
    ----------
    model : Machine or mapping
        A machine (its data is written) or model-file data.
    """
    data = model.data if isinstance(model, Machine) else model
    return _toml_writer.dumps(data)


def dump_model(path: str | os.PathLike, model: Machine | Mapping) -> None:
    """Write a model (or model-file data) as a TOML model file that :func:`load_model` reads back.

    Parameters
    ----------
    path : str or os.PathLike
        The file written.
    model : Machine or mapping
        A machine (its data is written) or model-file data.
    """
    text = model_to_toml(model)
    atomic_write(path, lambda tmp: Path(tmp).write_text(text, encoding="utf-8", newline="\n"))
