"""The paper's cross slide (Ondrášek, Ch. V) as chatterlab's built-in model.

The model lives in ``data/cross_slide.toml``: every number is ``{value, unit, source, note}`` with
``source`` "paper …" (verbatim), "assumed" or "calibrated".  :func:`build_structure` turns such data
into a :class:`~chatterlab.dynamics.Structure`; :func:`cross_slide` returns a :class:`CrossSlide`
(a :class:`~chatterlab.machine.Machine`) with the structure, the two cuts and the feed drives.
Importing :mod:`chatterlab.models` registers the model-file format ``"cross-slide"``
(:func:`machine_model`), so :func:`chatterlab.io.load_model` reads a cross-slide file.
Sketch (side view, u to the right, v up; the W axis runs into the page)::

            tool ◄─ tool holder (rigid)
                      │ bolted joint (Bushing)
          ┌───────────┴── U slide (FE, ζ 20 %) ─────┐ ◄─ nut ◄─ U screw ◄─ coupling ◄─ U rotor
          └─ U dovetail: 4 areas × 6 dampers + contact springs
      ┌──────── U console (FE, ζ 25 %) ┐
      └── bolted (Rigid) on the riser of
      ┌──────── W slide (FE, ζ 25 %) ──┘ ◄─ nut ◄─ W screw ◄─ coupling ◄─ W rotor
          └─ W dovetail: 4 areas × 6 dampers + contact springs
      ┌──── W console (FE, ζ 10 %) ───┐
      └── 4 bolted feet (seating) ────┘  frame

The model is built like a user's model, with :mod:`chatterlab.mechanics` (:func:`build_assembly`): the FE
bodies are :class:`~chatterlab.mechanics.FlexibleBody` objects keeping every FE DOF (all nodes
interface, no fixed-interface modes, Table II's ζ on the free-free elastic modes), the tool holder a
:class:`~chatterlab.mechanics.RigidBody` on a :class:`~chatterlab.mechanics.Bushing`, the dovetails
:class:`~chatterlab.mechanics.Damper` plus contact :class:`~chatterlab.mechanics.SpringDamper`, the
ball screws rigid bodies with cylindrical, revolute, prismatic and :class:`~chatterlab.mechanics.Screw`
joints and their Table I springs; :meth:`~chatterlab.mechanics.Assembly.linearize` gives the
:class:`~chatterlab.dynamics.Structure`.

DOFs: ``"<body>.<coordinate>"`` — FE nodes ``n<k>.ux … rz``, screw sections two of ``x … rz``
(along and about the screw axis), rotors ``<axis>_rotor.rz``, the tool holder ``x … rz``.  The tool
point ``"tool"`` has directions u, v, w.
"""

from __future__ import annotations

import copy
import threading
from collections import OrderedDict
from collections.abc import Mapping
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Literal

import numpy as np

from chatterlab._config import Table
from chatterlab.drive import PI, PMSM, Cascade, FeedDrive, P, couple
from chatterlab.dynamics import Point, StateSpace, Structure
from chatterlab.errors import ConfigError, ModelError
from chatterlab.fe import FEModel, element_matrices
from chatterlab.fe.section import Material, Section
from chatterlab.machine import Machine
from chatterlab.mechanics import (
    FRAME,
    Assembly,
    Bushing,
    Cylindrical,
    Damper,
    FlexibleBody,
    Marker,
    Pose,
    Prismatic,
    Revolute,
    Rigid,
    RigidBody,
    Screw,
    SpringDamper,
    TorsionSpring,
    rotation_with_z,
)
from chatterlab.models.cross_slide_file import DATA_FILE, FILE_UNITS, entries, load_data, unit_scale, value
from chatterlab.process.cut import OrthogonalCut

__all__ = [
    "CrossSlide",
    "cross_slide",
    "machine_model",
    "build_assembly",
    "build_structure",
    "load_data",
    "value",
    "unit_scale",
    "entries",
    "DATA_FILE",
    "FILE_UNITS",
]

AXES = ("U", "W")
Rotors = Literal["free", "locked"]


def _table(data: Mapping, key: str, where: str = "model file") -> Mapping:
    try:
        return data[key]
    except (KeyError, TypeError):
        raise ConfigError(f"{where}: missing table [{key}]") from None


def _axis(table: Mapping, where: str) -> np.ndarray:
    """The unit vector of ``table["axis"]`` (a non-zero 3-vector)."""
    try:
        a = np.asarray(table["axis"], dtype=float)
    except (TypeError, ValueError):
        a = np.zeros(0)
    if a.shape != (3,) or not np.all(np.isfinite(a)) or not np.linalg.norm(a) > 0:
        raise ConfigError(f"{where}.axis: expected a non-zero 3-vector [u, v, w], got {table.get('axis')!r:.60}")
    return a / np.linalg.norm(a)


def _shift(data: Mapping, carried_by: str) -> np.ndarray:
    """Displacement of bodies carried by the axes in ``carried_by`` when the nuts leave the Table I distances."""
    out = np.zeros(3)
    for axis in carried_by:
        screw = _table(_table(data, "ball_screw"), axis, "[ball_screw]")
        where = f"ball_screw.{axis}"
        travel = value(screw["nut_distance"], f"{where}.nut_distance") - value(
            screw["table_nut_distance"], f"{where}.table_nut_distance"
        )
        out += travel * _axis(screw, where)
    return out


class _Parts:
    """Bodies, connectors, joints and points of the cross slide as :mod:`chatterlab.mechanics` objects.

    Connectors and joints attach to a :class:`~chatterlab.mechanics.FlexibleBody` only at its
    interface nodes; a link away from every node goes through a light rigid *bracket* glued to the
    nearest node by a :class:`~chatterlab.mechanics.Rigid` joint (``u_P = u_node + θ_node × (P − node)``,
    the joint eliminates the bracket's coordinates).
    """

    def __init__(self, bracket_mass: float, bracket_inertia: float) -> None:
        self.bodies: list = []
        self.connectors: list = []
        self.joints: list = []
        self.points: dict[str, Marker] = {}
        self.keep: list[str] = []
        self.counts: dict[str, int] = {}
        self._fe: dict[str, tuple[np.ndarray, tuple[int, ...]]] = {}
        self._brackets: dict[tuple[str, int], str] = {}
        self._bracket = (bracket_mass, bracket_inertia)

    def add_body(self, body, kind: str) -> None:
        self.bodies.append(body)
        self.counts[kind] = self.counts.get(kind, 0) + 1

    def add_fe(self, body: FlexibleBody, nodes: np.ndarray, ids: tuple[int, ...]) -> None:
        self.add_body(body, "fe")
        self._fe[body.name] = (nodes, ids)

    def at(self, body: str, position) -> str:
        """The body to attach to at ``position``: ``body`` itself, or the bracket on its nearest FE node."""
        if body not in self._fe:
            return body
        nodes, ids = self._fe[body]
        k = int(np.argmin(np.linalg.norm(nodes - np.asarray(position, float), axis=1)))
        if np.linalg.norm(nodes[k] - position) <= 1e-9:
            return body
        key = (body, ids[k])
        if key not in self._brackets:
            name = f"{body}.n{ids[k]}_bracket"
            mass, inertia = self._bracket
            self.bodies.append(RigidBody(name, mass, nodes[k], inertia * np.eye(3)))
            self.joints.insert(0, Rigid(f"{name}.glue", body, name, nodes[k]))
            self._brackets[key] = name
        return self._brackets[key]


#: FE bodies of the last builds, by the content of what makes each one (its table, the material, the
#: shift of the axes carrying it): a rebuild with another value elsewhere (a δ, a tool-holder value, the
#: other axis's nut) reuses the body as built — a FlexibleBody is frozen, the same object serves both.
_FE_CACHE_SIZE = 24
_FE_BODIES: OrderedDict[tuple, tuple[FlexibleBody, np.ndarray, tuple[int, ...]]] = OrderedDict()
_FE_LOCK = threading.Lock()


def _content(obj) -> tuple | None:
    """A hashable key equal only for equal content (scalars by type and ``repr``); None if not known."""
    if isinstance(obj, Mapping):
        items = [(str(k), _content(v)) for k, v in obj.items()]
        return None if any(v is None for _, v in items) else ("map", tuple(items))
    if isinstance(obj, (list, tuple)):
        seq = [_content(v) for v in obj]
        return None if any(v is None for v in seq) else ("seq", tuple(seq))
    if isinstance(obj, (str, int, float, bool)) or obj is None:
        return (type(obj).__name__, repr(obj))
    return None


def _fe_bodies(parts: _Parts, data: Mapping, material: Material) -> None:
    assert material.nu is not None  # Material sets nu in __post_init__ (from G when not given)
    for i, body in enumerate(_table(data, "fe_bodies")):
        shift = _shift(data, body.get("carried_by", ""))
        table = _content(body)
        key = None if table is None else (table, repr((material.E, material.rho, material.nu)), shift.tobytes())
        kept = None
        if key is not None:
            with _FE_LOCK:
                kept = _FE_BODIES.get(key)
                if kept is not None:
                    _FE_BODIES.move_to_end(key)
        if kept is None:
            kept = _fe_body(body, f"fe_bodies.{i}", shift, material)
            if key is not None:
                with _FE_LOCK:
                    _FE_BODIES[key] = kept
                    while len(_FE_BODIES) > _FE_CACHE_SIZE:
                        _FE_BODIES.popitem(last=False)
        parts.add_fe(*kept)


def _fe_body(body: Mapping, where: str, shift: np.ndarray, material: Material):
    """One ``[[fe_bodies]]`` entry as a FlexibleBody, its node coordinates (m) and node numbers."""
    assert material.nu is not None
    nodes = np.atleast_2d(value(body["nodes"], f"{where}.nodes")) + shift
    n = 6 * nodes.shape[0]
    K, M = np.zeros((n, n)), np.zeros((n, n))
    mass_scale = value(body["mass_scale"], f"{where}.mass_scale")
    for j, e in enumerate(body["elements"]):
        a, b = _element_nodes(e.get("nodes"), nodes.shape[0], f"{where}.elements.{j}.nodes")
        size = value(e.get("section"), f"{where}.elements.{j}.section")
        if np.shape(size) != (2,) or not np.all(size > 0):
            raise ConfigError(f"{where}.elements.{j}.section: expected [height, width] > 0 in m, got {size!r}")
        section = Section.rectangle(float(size[0]), float(size[1]), nu=material.nu)
        ke, me = element_matrices(nodes[a], nodes[b], section, material)
        rows = np.r_[6 * a : 6 * a + 6, 6 * b : 6 * b + 6]
        K[np.ix_(rows, rows)] += ke
        M[np.ix_(rows, rows)] += mass_scale * me
    ids = tuple(range(1, nodes.shape[0] + 1))
    fe = FEModel(M, K, tuple((k, d) for k in ids for d in range(1, 7)), {k: nodes[k - 1] for k in ids})
    # Every node is an interface node and no fixed-interface mode is added: the reduction is the
    # full FE model.  Table II's ζ then damps each free-free elastic mode of the body.
    flexible = FlexibleBody.from_model(
        body["name"], fe, ids, 0, zeta=value(body["zeta"], f"{where}.zeta"), damping="body_modes"
    )
    nodes.setflags(write=False)
    return flexible, nodes, ids


def _bolted(parts: _Parts, data: Mapping) -> None:
    """``[[bolted]]``: FE bodies glued to each other (a :class:`~chatterlab.mechanics.Rigid` joint)."""
    for i, joint in enumerate(data.get("bolted", [])):
        where = f"bolted.{i}"
        a, b = joint["bodies"]
        p = value(joint["position"], f"{where}.position") + _shift(data, joint.get("carried_by", ""))
        parts.joints.append(Rigid(joint["name"], parts.at(a, p), parts.at(b, p), p))


def _element_nodes(pair, n_nodes: int, where: str) -> tuple[int, int]:
    if not (
        isinstance(pair, list)
        and len(pair) == 2
        and all(isinstance(k, int) and 0 <= k < n_nodes for k in pair)
        and pair[0] != pair[1]
    ):
        raise ConfigError(f"{where}: expected two different node indices in 0..{n_nodes - 1}, got {pair!r:.60}")
    return pair[0], pair[1]


def _tool_holder(parts: _Parts, data: Mapping) -> None:
    th = _table(data, "tool_holder")
    shift = _shift(data, th.get("carried_by", ""))
    get = lambda key: value(th[key], f"tool_holder.{key}")  # noqa: E731
    mass = get("mass")
    parts.add_body(
        RigidBody("tool_holder", mass, get("com") + shift, mass * get("radius_of_gyration") ** 2 * np.eye(3)), "rigid"
    )
    bolt = get("bolt_position") + shift
    K = np.diag([get("bolt_stiffness")] * 3 + [get("bolt_torsion")] * 3)
    parts.connectors.append(
        Bushing("tool_holder.bolts", parts.at(th["body"], bolt), "tool_holder", bolt, K, get("bolt_d_per_k") * K)
    )
    parts.points[data["model"].get("tool_point", "tool")] = Marker("tool_holder", get("tool") + shift)


def _seating(parts: _Parts, data: Mapping) -> None:
    seat = _table(data, "seating")
    k = value(seat["stiffness"], "seating.stiffness")
    d_per_k = value(seat["d_per_k"], "seating.d_per_k")
    for i, p in enumerate(np.atleast_2d(value(seat["points"], "seating.points"))):
        for direction, label in zip(np.eye(3), "xyz"):
            parts.connectors.append(
                SpringDamper(
                    f"seating.{i + 1}.{label}", FRAME, parts.at(seat["console"], p), p, direction, k, d_per_k=d_per_k
                )
            )


def dovetail_damping(delta: float, length: float, width: float) -> float:
    """Damping coefficient of one dovetail damper ``b_v = δ l_v d_v / 12`` (paper eq. 25), N·s/m."""
    return delta * length * width / 12.0


def _dovetails(parts: _Parts, data: Mapping) -> None:
    for axis, dt in _table(data, "dovetail").items():
        where = f"dovetail.{axis}"
        get = lambda key, dt=dt, where=where: value(dt[key], f"{where}.{key}")  # noqa: E731
        along = np.asarray(dt["along"], float)
        lateral = np.asarray(dt["lateral"], float)
        up = np.cross(along, lateral)
        up = up if up[1] > 0 else -up
        center = get("center") + _shift(data, dt.get("carried_by", ""))
        n_points = int(get("points_per_area"))
        k, d_per_k, delta = get("contact_stiffness"), get("contact_d_per_k"), get("delta")
        alpha = np.radians(get("inclination_deg"))
        for area in ("h", "s"):
            a = dt[area]
            length = value(a["length"], f"{where}.{area}.length")
            b_v = dovetail_damping(delta, length, value(a["width"], f"{where}.{area}.width"))
            offset = value(a["lateral_offset"], f"{where}.{area}.lateral_offset")
            for side, side_label in ((-1.0, "left"), (1.0, "right")):
                normal = up if area == "h" else np.cos(alpha) * up + side * np.sin(alpha) * lateral
                # Points evenly spread over the area's length, pairs opposite each other (paper Ch. V):
                # the oil-film damper b_v (eq. 25) and, in parallel, the contact stiffness of gib and film.
                for j, t in enumerate((np.arange(n_points) + 0.5) / n_points - 0.5, start=1):
                    p = center + side * offset * lateral + t * length * along
                    console, slide = parts.at(dt["console"], p), parts.at(dt["slide"], p)
                    label = f"{axis}_dovetail.{area}_{side_label}.{j}"
                    parts.connectors.append(Damper(f"{label}.film", console, slide, p, normal, d=b_v))
                    parts.connectors.append(
                        SpringDamper(f"{label}.contact", console, slide, p, normal, k, d_per_k=d_per_k)
                    )


def _cylinder(mass: float, polar: float, length: float, axis: np.ndarray) -> np.ndarray:
    """Inertia tensor (world) of a cylinder of ``mass`` with polar moment ``polar`` about ``axis``."""
    lateral = mass * (3.0 * 2.0 * polar / mass + length**2) / 12.0
    return lateral * np.eye(3) + (polar - lateral) * np.outer(axis, axis)


def _ball_screws(parts: _Parts, data: Mapping) -> None:
    """Each axis as :mod:`chatterlab.mechanics` parts, the topology of :class:`~chatterlab.mechanics.BallScrew`.

    ``<axis>_rotor`` (revolute in the console; its z axis points from the nut back to the motor, so a
    positive ``<axis>_rotor.rz`` drives the slide along +axis) –coupling– ``<axis>_screw_drive_end``
    (cylindrical in the console, support spring) –screw axial and torsion over the nut distance–
    ``<axis>_screw_nut_end`` (cylindrical) –thread (Screw joint)– ``<axis>_nut`` (prismatic on the
    slide) –nut spring– slide.  Built from the parts rather than ``BallScrew`` to keep the model
    file's screw section inertias and the Table I stiffnesses of each axis verbatim.
    """
    axial = value(data["damping"]["axial_d_per_k"], "damping.axial_d_per_k")
    torsion = value(data["damping"]["torsion_d_per_k"], "damping.torsion_d_per_k")
    rotor_inertia = value(data["drive"]["rotor_inertia"], "drive.rotor_inertia")
    for axis, bs in _table(data, "ball_screw").items():
        where = f"ball_screw.{axis}"
        get = lambda key, bs=bs, where=where: value(bs[key], f"{where}.{key}")  # noqa: E731
        a = _axis(bs, where)
        if not get("nut_distance") > 0 or not get("table_nut_distance") > 0 or not get("lead") > 0:
            raise ConfigError(f"{where}: nut_distance, table_nut_distance and lead must be > 0")
        l_ratio = get("table_nut_distance") / get("nut_distance")
        support = get("support") + _shift(data, bs.get("carried_by", ""))
        nut = support + get("nut_distance") * a
        R = rotation_with_z(a)
        rotor, drive_end, nut_end, nut_body = (
            f"{axis}_{p}" for p in ("rotor", "screw_drive_end", "screw_nut_end", "nut")
        )
        m, j = get("screw_mass"), get("screw_inertia")
        half_length = 0.5 * get("nut_distance")
        parts.add_body(
            RigidBody(
                rotor,
                get("rotor_mass"),
                support,
                (rotor_inertia + get("coupling_inertia")) * np.eye(3),
                Pose(support, rotation_with_z(-a)),
            ),
            "rotor",
        )
        parts.add_body(RigidBody(drive_end, m, support, _cylinder(m, j, half_length, a), Pose(support, R)), "axial")
        parts.add_body(RigidBody(nut_end, m, nut, _cylinder(m, j, half_length, a), Pose(nut, R)), "axial")
        m_nut = get("nut_mass")
        parts.add_body(RigidBody(nut_body, m_nut, nut, 1e-4 * m_nut * np.eye(3), Pose(nut, R)), "nut")
        housing_s, housing_n = parts.at(bs["console"], support), parts.at(bs["console"], nut)
        slide = parts.at(bs["slide"], nut)
        parts.connectors += [
            TorsionSpring(f"{axis}_coupling", rotor, drive_end, support, a, get("coupling_torsion"), d_per_k=torsion),
            SpringDamper(f"{axis}_support", housing_s, drive_end, support, a, get("support_axial"), d_per_k=axial),
            SpringDamper(
                f"{axis}_screw_axial",
                drive_end,
                nut_end,
                support,
                a,
                get("screw_axial") * l_ratio,
                d_per_k=axial,
                position_b=nut,
            ),
            TorsionSpring(
                f"{axis}_screw_torsion",
                drive_end,
                nut_end,
                support,
                a,
                get("screw_torsion") * l_ratio,
                d_per_k=torsion,
                position_b=nut,
            ),
            SpringDamper(f"{axis}_nut_axial", nut_body, slide, nut, a, get("nut_axial"), d_per_k=axial),
        ]
        parts.joints += [
            Prismatic(f"{axis}_nut_mount", slide, nut_body, nut, axis=a),
            Screw(f"{axis}_thread", nut_end, nut_body, nut, axis=a, lead=get("lead")),
            Cylindrical(f"{axis}_shaft_guide", housing_n, nut_end, nut, axis=a),
            Cylindrical(f"{axis}_support_bearing", housing_s, drive_end, support, axis=a),
            Revolute(f"{axis}_motor_bearing", housing_s, rotor, support, axis=a),
        ]
        parts.keep.append(f"{rotor}.rz")


def build_assembly(data: Mapping) -> tuple[Assembly, dict[str, int]]:
    """The cross slide as a :class:`chatterlab.mechanics.Assembly` and its body counts by kind.

    Parameters
    ----------
    data : mapping
        Parsed cross-slide model file (:func:`load_data`).
    """
    mat = _table(data, "material")
    material = Material(
        E=value(mat["E"], "material.E"), rho=value(mat["rho"], "material.rho"), nu=value(mat["nu"], "material.nu")
    )
    br = _table(data, "bracket")
    parts = _Parts(value(br["mass"], "bracket.mass"), value(br["inertia"], "bracket.inertia"))
    _fe_bodies(parts, data, material)
    _bolted(parts, data)
    _tool_holder(parts, data)
    _seating(parts, data)
    _dovetails(parts, data)
    _ball_screws(parts, data)
    asm = Assembly(parts.bodies, parts.connectors, parts.joints, parts.points, keep=parts.keep)
    return asm, parts.counts


def _hold_rotors(free: Structure) -> Structure:
    """The structure with the rotor angles held at zero (their DOFs removed)."""
    keep = [i for i, d in enumerate(free.dofs) if not d.endswith("_rotor.rz")]
    ix = np.ix_(keep, keep)
    points = {n: Point(n, p.directions, p.matrix[:, keep]) for n, p in free.points.items()}
    return Structure(free.M[ix], free.D[ix], free.K[ix], tuple(free.dofs[i] for i in keep), points)


def build_structure(data: Mapping, *, rotors: Rotors = "free") -> Structure:
    """The linearized cross slide (paper eq. 22) from model data, via ``Assembly.linearize()``.

    ``rotors="free"``: each motor rotor is a DOF ``"<axis>_rotor.rz"`` for the feed drive to act
    on; ``"locked"``: the rotors are held at rest (the mechanics alone, without drives).

    Parameters
    ----------
    data : mapping
        Parsed cross-slide model file (:func:`load_data`).
    rotors : {"free", "locked"}
        Motor rotors as DOFs for the drives, or held at rest.
    """
    if rotors not in ("free", "locked"):
        raise ConfigError(f"rotors: expected 'free' or 'locked', got {rotors!r}")
    free = build_assembly(data)[0].linearize()
    return free if rotors == "free" else _hold_rotors(free)


def _drives(data: Mapping) -> tuple[FeedDrive, ...]:
    d = _table(data, "drive")
    get = lambda key: value(d[key], f"drive.{key}")  # noqa: E731
    motor = PMSM(
        R_s=get("R_s"),
        L_s=get("L_s"),
        K_E=get("K_E"),
        K_T=get("K_T"),
        p_p=int(get("pole_pairs")),
        J=get("rotor_inertia"),
    )
    cascade = Cascade(
        current=PI(K=get("r_I"), T_i=get("T_I")),
        speed=PI(K=get("r_omega"), T_i=get("T_omega")),
        position=P(K=get("r_theta")),
    )
    point = data["model"].get("tool_point", "tool")
    out = []
    for axis, bs in _table(data, "ball_screw").items():
        feed = "uvw"[int(np.argmax(np.abs(_axis(bs, f"ball_screw.{axis}"))))]
        out.append(
            FeedDrive(
                name=axis,
                motor=motor,
                cascade=cascade,
                rotor_dof=f"{axis}_rotor.rz",
                axis=f"{point}.{feed}",
                lead_m=value(bs["lead"], f"ball_screw.{axis}.lead"),
                feedback=d.get("feedback", "rotor"),
            )
        )
    return tuple(out)


OPERATIONS = ("grooving", "turning")


def _cuts(data: Mapping) -> dict[str, OrthogonalCut]:
    cut = _table(data, "cut")
    c0 = value(cut["c0"], "cut.c0")
    beta = value(cut["beta_deg"], "cut.beta_deg")
    return {
        name: OrthogonalCut.from_beta(
            c0, beta, normal=cut[name]["normal"], tangent=cut[name]["tangent"], directions=("u", "v", "w")
        )
        for name in OPERATIONS
    }


def _operation(data: Mapping) -> str:
    cut = _table(data, "cut")
    return Table.at_location(cut, "[cut]", tuple(cut)).string("operation", choices=OPERATIONS, default="grooving")


@dataclass(frozen=True, eq=False, repr=False)  # the Machine's one-line repr
class CrossSlide(Machine):
    """The built-in cross slide: a :class:`~chatterlab.machine.Machine` with both cuts and held rotors.

    Besides those of a Machine (documented there):

    Attributes
    ----------
    data : mapping
        The parsed model file (change a value with :meth:`with_value`, or with
        :func:`chatterlab.paths.set_path` and rebuild with :func:`cross_slide` ``(data=...)``).
    structure : Structure
        Mechanics with free rotors (the drives act on ``"<axis>_rotor.rz"``).
    locked : Structure
        Mechanics with the rotors held (no drives): ``system(with_drive=False)``.
    drives : tuple of FeedDrive
        The U and W feed drives with the Table IV parameters.
    cuts : mapping of str to OrthogonalCut
        ``"grooving"`` (normal u) and ``"turning"`` (normal w), β and C0 of Ch. V; ``cut`` is the one
        named by ``[cut].operation`` (default grooving).
    body_counts : mapping of str to int
        Bodies by kind: ``fe``, ``rigid`` (the tool holder), ``axial`` (screw sections), ``rotor``,
        ``nut`` (the attachment brackets of the FE bodies are not counted).
    """

    source: str = DATA_FILE
    locked: Structure = field(kw_only=True)
    cuts: Mapping[str, OrthogonalCut] = field(default_factory=dict, kw_only=True)
    body_counts: Mapping[str, int] = field(default_factory=dict, kw_only=True)

    @property
    def dof_count(self) -> int:
        """DOFs of the mechanical model with free rotors (the paper's model has 108)."""
        return self.structure.n_dof

    def system(self, *, with_drive: bool = True) -> StateSpace | Structure:
        """The coupled state space (structure + drives) or the mechanics with the rotors held.

        Parameters
        ----------
        with_drive : bool
            The coupled state space (True) or the mechanics with the rotors held.
        """
        if not with_drive:
            return self.locked
        return couple(self.structure, self.drives, form="dense")  # 91 DOFs: always the dense state space


@contextmanager
def _reading(source: str):
    """Errors while building from a file's data become one ConfigError line starting with ``source``."""
    try:
        yield
    except ConfigError as exc:
        text = str(exc)
        raise ConfigError(text if text.startswith(f"{source}:") else f"{source}: {text}") from None
    except KeyError as exc:
        raise ConfigError(f"{source}: missing key {exc}") from None
    except (ModelError, TypeError, ValueError, IndexError) as exc:
        raise ConfigError(f"{source}: {type(exc).__name__ if not str(exc) else exc}") from None


def machine_model(data: Mapping, *, source: str = "<dict>", base_dir: str | None = None) -> Machine:
    """A cross-slide file as a :class:`~chatterlab.machine.Machine`: the builder of format ``"cross-slide"``.

    Structure with free rotors, the Table IV drives, the cut named by ``[cut].operation``
    (default grooving) and the assembly; errors name ``source``.  ``base_dir`` is taken for the
    builder's signature (the file names no other file).
    """
    with _reading(source):
        asm, _ = build_assembly(data)
        cut = _cuts(data)[_operation(data)]
        drives = _drives(data)
        structure = asm.linearize()
        point = data["model"].get("tool_point", "tool")
    return Machine(structure, cut, point, drives, asm, copy.deepcopy(dict(data)), source, base_dir, machine_model)


def cross_slide(*, path: str | Path | None = None, data: Mapping | None = None) -> CrossSlide:
    """The paper's cross slide from the built-in model file, another file, or parsed ``data``.

    Parameters
    ----------
    path : str or Path, optional
        A cross-slide model file; default: the built-in one.
    data : mapping, optional
        Parsed model data instead of a file (not together with ``path``).
    """
    if path is not None and data is not None:
        raise ConfigError("cross_slide: give a model file path or parsed data, not both")
    d = dict(data) if data is not None else load_data(path)
    source = str(path) if path is not None else ("<data>" if data is not None else DATA_FILE)
    return _cross_slide(d, source=source)


def _cross_slide(data: Mapping, *, source: str, base_dir: str | None = None) -> CrossSlide:
    """The builder of a :class:`CrossSlide` from parsed data (what its ``with_value`` rebuilds with)."""
    d = dict(data)
    with _reading(source):
        asm, counts = build_assembly(d)
        free = asm.linearize()
        cuts = _cuts(d)
        return CrossSlide(
            structure=free,
            cut=cuts[_operation(d)],
            point=d["model"].get("tool_point", "tool"),
            drives=_drives(d),
            assembly=asm,
            data=MappingProxyType(d),
            source=source,
            base_dir=base_dir,
            builder=_cross_slide,
            locked=_hold_rotors(free),
            cuts=MappingProxyType(cuts),
            body_counts=MappingProxyType(counts),
        )
