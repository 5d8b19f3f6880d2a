"""The ``kind = "assembly"`` structure of a model file (TOML), see ``docs/mechanics.md``.

:func:`assembly_from_dict` turns the ``[structure]`` table (already parsed by tomllib, without the
loader's ``kind`` and ``point`` keys) into an :class:`~chatterlab.mechanics.Assembly`::

    [[structure.bodies]]      kind = "rigid" (mass, com, inertia) or "flexible" (beam / matrices / npz)
    [[structure.connectors]]  type = "spring" | "damper" | "torsion" | "bushing"
    [[structure.joints]]      type = "rigid" | "prismatic" | "revolute" | "cylindrical" | "screw"
    [[structure.elements]]    type = "ball_screw" | "dovetail"
    [structure.points.NAME]   body, position, directions, axes
    keep = ["<body>.<coordinate>", ...]   (optional)

Every error is a :class:`~chatterlab.errors.ConfigError` naming the table (e.g.
``[structure] bodies[2] ('carriage')``), the key and the expected value.  Paths of matrix files are
relative to ``base_dir`` (the model file's folder).
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any, TypedDict, cast, get_args

import numpy as np

from chatterlab._config import Table
from chatterlab.errors import ChatterlabError, ConfigError
from chatterlab.fe import Material, MatrixFormat, Section, beam_mesh, read_matrices, read_npz
from chatterlab.mechanics._kinematics import Pose
from chatterlab.mechanics.assembly import Assembly, Marker
from chatterlab.mechanics.bodies import FlexibleBody, FlexibleDamping, RigidBody
from chatterlab.mechanics.connectors import Bushing, Damper, SpringDamper, TorsionSpring
from chatterlab.mechanics.elements import BallScrew, DovetailSlide, GuideSurface
from chatterlab.mechanics.joints import Cylindrical, Prismatic, Revolute, Rigid, Screw

__all__ = ["assembly_from_dict"]


def _table(data, where: str, allowed: tuple[str, ...]) -> Table:
    """A table named ``where`` in messages, refusing (and naming) every key outside ``allowed``."""
    return Table.at_location(data, where, allowed, all_unknown=True)


def _build(where: str, make):
    """Run a constructor, turning its ModelError into a ConfigError that names the table."""
    try:
        return make()
    except ConfigError:
        raise
    except ChatterlabError as exc:
        raise ConfigError(f"{where}: {exc}") from exc


def _pose(t: Table, default_origin) -> Pose | None:
    origin = t.array("origin", (3,), default=None)
    axes = t.array("axes", (3, 3), default=None)
    if origin is None and axes is None:
        return None if default_origin is None else Pose(default_origin, np.eye(3))
    origin = origin if origin is not None else (default_origin if default_origin is not None else np.zeros(3))
    # In the file, rows are the body's x, y, z axes; Pose wants them as columns.
    return _build(t.where, lambda: Pose(origin, np.eye(3) if axes is None else axes.T))


def _inertia(t: Table) -> np.ndarray:
    value = t.raw("inertia")
    arr = t.array("inertia", None)
    if arr.shape == (3,):
        return np.diag(arr)
    if arr.shape == (3, 3):
        return arr
    raise t.fail("inertia", "3 principal moments [Ixx, Iyy, Izz] or a 3×3 tensor, kg·m²", value)


_RIGID_KEYS = ("name", "kind", "mass", "com", "inertia", "origin", "axes")
_FLEX_KEYS = ("name", "kind", "interface", "modes", "zeta", "damping", "origin", "axes", "beam", "matrices", "npz")
_BEAM_KEYS = (
    "start",
    "end",
    "elements",
    "section",
    "diameter",
    "outer_diameter",
    "inner_diameter",
    "width_y",
    "height_z",
    "E",
    "rho",
    "nu",
    "shear",
    "orientation",
)
_MATRIX_KEYS = ("mass", "stiffness", "dofs", "nodes", "format")


def _beam_model(t: Table):
    E, rho, nu = t.number("E", default=210e9), t.number("rho", default=7850.0), t.number("nu", default=0.3)
    kind = t.string("section", choices=("circle", "tube", "rectangle"))
    material = _build(t.where, lambda: Material(E=E, rho=rho, nu=nu))
    if kind == "circle":
        d = t.number("diameter")
        section = _build(t.where, lambda: Section.solid_circle(d, nu=nu))
    elif kind == "tube":
        do, di = t.number("outer_diameter"), t.number("inner_diameter")
        section = _build(t.where, lambda: Section.tube(do, di, nu=nu))
    else:
        wy, hz = t.number("width_y"), t.number("height_z")
        section = _build(t.where, lambda: Section.rectangle(wy, hz, nu=nu))
    shear = t.raw("shear", True)
    if not isinstance(shear, bool):
        raise t.fail("shear", "true (Timoshenko) or false (Euler–Bernoulli)", shear)
    if not shear:
        section = section.euler_bernoulli()
    start, end, n = t.array("start", (3,)), t.array("end", (3,)), t.integer("elements")
    orientation = t.array("orientation", (3,), default=None)
    return _build(t.where, lambda: beam_mesh(start, end, n, section, material, orientation=orientation))


def _resolve(base_dir: Path, name) -> Path:
    path = Path(name)
    return path if path.is_absolute() else base_dir / path


def _fe_model(t: Table, base_dir: Path):
    sources = [k for k in ("beam", "matrices", "npz") if k in t.data]
    if len(sources) != 1:
        raise ConfigError(f"{t.where}: give exactly one FE source of 'beam', 'matrices' or 'npz', got {sources}")
    if sources[0] == "beam":
        return _beam_model(t.table("beam", _BEAM_KEYS))
    if sources[0] == "npz":
        path = _resolve(base_dir, t.string("npz"))
        return _build(t.where + ".npz", lambda: read_npz(path))
    m = t.table("matrices", _MATRIX_KEYS)
    mass, stiff = _resolve(base_dir, m.string("mass")), _resolve(base_dir, m.string("stiffness"))
    dofs = m.raw("dofs", None)
    dofs = _resolve(base_dir, dofs) if isinstance(dofs, str) else dofs
    nodes = m.raw("nodes", None)
    nodes = (
        _resolve(base_dir, nodes)
        if isinstance(nodes, str)
        else ({int(k): v for k, v in nodes.items()} if isinstance(nodes, Mapping) else nodes)
    )
    fmt = cast(MatrixFormat, m.string("format", default="auto", choices=get_args(MatrixFormat)))
    return _build(m.where, lambda: read_matrices(mass, stiff, dofs=dofs, nodes=nodes, format=fmt))


def _body(data, where: str, base_dir: Path):
    kind = data.get("kind", "rigid") if isinstance(data, Mapping) else None
    if kind == "flexible":
        t = _table(data, where, _FLEX_KEYS)
        name = t.string("name")
        model = _fe_model(t, base_dir)
        interface = t.raw("interface")
        if not isinstance(interface, list) or not all(
            isinstance(n, int) and not isinstance(n, bool) for n in interface
        ):
            raise t.fail("interface", "a list of FE node ids (integers)", interface)
        n_modes = t.integer("modes")
        zeta = t.raw("zeta", 0.0)
        damping = cast(
            FlexibleDamping, t.string("damping", default="fixed_interface", choices=get_args(FlexibleDamping))
        )
        pose = _pose(t, None) or Pose()
        return _build(
            where,
            lambda: FlexibleBody.from_model(name, model, interface, n_modes, zeta=zeta, pose=pose, damping=damping),
        )
    if kind != "rigid":
        raise ConfigError(f"{where}.kind: expected 'rigid' or 'flexible', got {kind!r}")
    t = _table(data, where, _RIGID_KEYS)
    name, mass, com, inertia = t.string("name"), t.number("mass"), t.array("com", (3,)), _inertia(t)
    rigid_pose = _pose(t, com)
    return _build(where, lambda: RigidBody(name, mass, com, inertia, rigid_pose))


_LINK_KEYS = ("type", "name", "body_a", "body_b", "position", "position_b")
_CONNECTOR_KEYS = {
    "spring": _LINK_KEYS + ("direction", "k", "d", "d_per_k"),
    "damper": _LINK_KEYS + ("direction", "d"),
    "torsion": _LINK_KEYS + ("axis", "k", "d", "d_per_k"),
    "bushing": _LINK_KEYS + ("K", "D", "axes"),
}


class _LinkArgs(TypedDict):
    """The keyword arguments every connector takes."""

    name: str
    body_a: str
    body_b: str
    position: np.ndarray
    position_b: np.ndarray | None


def _connector(data, where: str):
    kind = data.get("type") if isinstance(data, Mapping) else None
    if kind not in _CONNECTOR_KEYS:
        raise ConfigError(f"{where}.type: expected one of {list(_CONNECTOR_KEYS)}, got {kind!r}")
    t = _table(data, where, _CONNECTOR_KEYS[kind])
    common = _LinkArgs(
        name=t.string("name"),
        body_a=t.string("body_a"),
        body_b=t.string("body_b"),
        position=t.array("position", (3,)),
        position_b=t.array("position_b", (3,), default=None),
    )
    if kind == "spring":
        return _build(
            where,
            lambda: SpringDamper(
                direction=t.array("direction", (3,)),
                k=t.number("k"),
                d=t.number("d", default=None),
                d_per_k=t.number("d_per_k", default=None),
                **common,
            ),
        )
    if kind == "damper":
        return _build(where, lambda: Damper(direction=t.array("direction", (3,)), d=t.number("d"), **common))
    if kind == "torsion":
        return _build(
            where,
            lambda: TorsionSpring(
                axis=t.array("axis", (3,)),
                k=t.number("k"),
                d=t.number("d", default=None),
                d_per_k=t.number("d_per_k", default=None),
                **common,
            ),
        )
    return _build(
        where,
        lambda: Bushing(
            K=t.array("K", (6, 6)),
            D=t.array("D", (6, 6), default=None),
            axes=t.array("axes", (3, 3), default=None),
            **common,
        ),
    )


_JOINT_TYPES = {
    "rigid": Rigid,
    "prismatic": Prismatic,
    "revolute": Revolute,
    "cylindrical": Cylindrical,
    "screw": Screw,
}


def _joint(data, where: str):
    kind = data.get("type") if isinstance(data, Mapping) else None
    if kind not in _JOINT_TYPES:
        raise ConfigError(f"{where}.type: expected one of {list(_JOINT_TYPES)}, got {kind!r}")
    keys: tuple[str, ...] = ("type", "name", "body_a", "body_b", "position")
    keys += () if kind == "rigid" else ("axis",)
    keys += ("lead",) if kind == "screw" else ()
    t = _table(data, where, keys)
    # Keyword arguments of one of the joint classes: the common ones, then axis and lead.
    args: dict[str, Any] = dict(
        name=t.string("name"), body_a=t.string("body_a"), body_b=t.string("body_b"), position=t.array("position", (3,))
    )
    if kind != "rigid":
        args["axis"] = t.array("axis", (3,))
    if kind == "screw":
        args["lead"] = t.number("lead")
    return _build(where, lambda: _JOINT_TYPES[kind](**args))


_SCREW_NUMBERS = (
    "nut_distance",
    "rotor_inertia",
    "lead",
    "coupling_stiffness",
    "support_stiffness",
    "nut_stiffness",
    "axial_rigidity",
    "torsional_rigidity",
    "screw_mass",
    "nut_mass",
    "rotor_mass",
    "d_per_k_axial",
    "d_per_k_torsion",
)
_SURFACE_KEYS = ("label", "centre", "normal", "length", "width")
_SYMMETRIC_NUMBERS = (
    "length",
    "horizontal_width",
    "inclined_width",
    "horizontal_offset",
    "inclined_offset",
    "inclined_height",
    "flank_angle_deg",
)
_SYMMETRIC_OPTIONAL = ("inclined_height", "flank_angle_deg")
_SYMMETRIC_KEYS = ("centre", "axis", "up") + _SYMMETRIC_NUMBERS


def _element(data, where: str):
    kind = data.get("type") if isinstance(data, Mapping) else None
    if kind == "ball_screw":
        t = _table(data, where, ("type", "name", "carriage", "housing", "support", "axis") + _SCREW_NUMBERS)
        numbers = {k: t.number(k) for k in _SCREW_NUMBERS if k in t.data}
        for required in ("nut_distance", "rotor_inertia"):
            if required not in numbers:
                raise ConfigError(f"{where}: missing required key {required!r} (m and kg·m²)")
        return _build(
            where,
            lambda: BallScrew(
                name=t.string("name"),
                carriage=t.string("carriage"),
                housing=t.string("housing", default="frame"),
                support=t.array("support", (3,)),
                axis=t.array("axis", (3,)),
                **numbers,
            ),
        )
    if kind == "dovetail" and "surfaces" not in data:
        t = _table(data, where, ("type", "name", "slide", "guide", "delta", "contact_stiffness") + _SYMMETRIC_KEYS)
        centre, axis, up = (t.array(k, (3,)) for k in ("centre", "axis", "up"))
        numbers = {k: t.number(k) for k in _SYMMETRIC_NUMBERS if k in t.data or k not in _SYMMETRIC_OPTIONAL}
        return _build(
            where,
            lambda: DovetailSlide.symmetric(
                t.string("name"),
                t.string("slide"),
                t.string("guide"),
                centre=centre,
                axis=axis,
                up=up,
                **numbers,
                delta=t.number("delta", default=5e10),
                contact_stiffness=t.number("contact_stiffness", default=None),
            ),
        )
    if kind == "dovetail":
        t = _table(data, where, ("type", "name", "slide", "guide", "axis", "delta", "contact_stiffness", "surfaces"))
        surfaces = []
        for k, s in enumerate(t.table_list("surfaces")):
            st = _table(s, f"{where}.surfaces[{k}]", _SURFACE_KEYS)
            surfaces.append(
                _build(
                    st.where,
                    lambda st=st: GuideSurface(
                        st.string("label"),
                        st.array("centre", (3,)),
                        st.array("normal", (3,)),
                        st.number("length"),
                        st.number("width"),
                    ),
                )
            )
        return _build(
            where,
            lambda: DovetailSlide(
                t.string("name"),
                t.string("slide"),
                t.string("guide"),
                t.array("axis", (3,)),
                surfaces,
                delta=t.number("delta", default=5e10),
                contact_stiffness=t.number("contact_stiffness", default=None),
            ),
        )
    raise ConfigError(f"{where}.type: expected 'ball_screw' or 'dovetail', got {kind!r}")


def _marker(data, where: str):
    t = _table(data, where, ("body", "position", "directions", "axes"))
    directions = t.raw("directions", ["u", "v", "w"])
    if not isinstance(directions, list) or not all(isinstance(d, str) for d in directions) or not directions:
        raise t.fail("directions", "a list of direction names such as ['u', 'v', 'w']", directions)
    axes = t.array("axes", (len(directions), 3), default=None)
    return _build(where, lambda: Marker(t.string("body"), t.array("position", (3,)), tuple(directions), axes))


def assembly_from_dict(
    table: Mapping, *, where: str = "[structure]", base_dir: str | os.PathLike | None = None
) -> Assembly:
    """An :class:`Assembly` from the ``[structure]`` table of a model file (``kind = "assembly"``).

    Parameters
    ----------
    table : mapping
        The parsed table: ``bodies``, ``connectors``, ``joints``, ``elements`` (arrays of tables),
        ``points`` (a table of tables) and ``keep`` (optional); a ``kind`` key, if present, must be
        ``"assembly"``.
    where : str
        Location for messages, e.g. ``"machine.toml: [structure]"``.
    base_dir : path, optional
        Folder against which relative matrix file paths are resolved (default: the current folder).
    """
    data = dict(table)
    if data.pop("kind", "assembly") != "assembly":
        raise ConfigError(f"{where}.kind: expected 'assembly' for assembly_from_dict")
    t = _table(data, where, ("bodies", "connectors", "joints", "elements", "points", "keep"))
    base = Path(base_dir) if base_dir is not None else Path.cwd()

    def label(kind: str, k: int, item) -> str:
        name = item.get("name") if isinstance(item, Mapping) else None
        return f"{where} {kind}[{k}]" + (f" ({name!r})" if name else "")

    bodies = [_body(b, label("bodies", k, b), base) for k, b in enumerate(t.table_list("bodies"))]
    if not bodies:
        raise ConfigError(f"{where}: an assembly needs at least one [[structure.bodies]] table")
    connectors = [_connector(c, label("connectors", k, c)) for k, c in enumerate(t.table_list("connectors"))]
    joints = [_joint(j, label("joints", k, j)) for k, j in enumerate(t.table_list("joints"))]
    elements = [_element(e, label("elements", k, e)) for k, e in enumerate(t.table_list("elements"))]
    raw_points = t.raw("points", {})
    if not isinstance(raw_points, Mapping):
        raise t.fail("points", "a table of point tables, e.g. [structure.points.tool]", raw_points)
    points = {name: _marker(p, f"{where}.points.{name}") for name, p in raw_points.items()}
    keep = t.raw("keep", [])
    if not isinstance(keep, list) or not all(isinstance(k, str) for k in keep):
        raise t.fail("keep", "a list of coordinate labels '<body>.<coordinate>'", keep)
    return _build(where, lambda: Assembly(bodies, connectors, joints, points, elements, keep))
