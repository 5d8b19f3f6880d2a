"""The paper's cross slide (Ondrášek, Ch. V) as chatterlab's built-in model.

The model lives in ``data/cross_slide.toml``: every number is ``{value, unit, source, note}`` with
``source`` "paper …" (verbatim), "assumed" or "calibrated".  :func:`build_structure` turns such data
into a :class:`~chatterlab.dynamics.Structure`; :func:`cross_slide` returns a :class:`CrossSlide`
with the structure, the two cuts and the feed drives.  Sketch (side view, u to the right, v up;
the W axis runs into the page)::

            tool ◄─ tool holder (rigid)
                      │ bolted joint
          ┌───────────┴── U slide (FE, ζ 20 %) ─────┐ ◄─ nut ◄─ U screw ◄─ coupling ◄─ U rotor
          └─ U dovetail: 4 areas × 6 dampers + contact springs
      ┌──────── U console ┐ W slide + U console (FE, ζ 25 %)
      └─ W slide ─────────┘ ◄─ nut ◄─ W screw ◄─ coupling ◄─ W rotor
          └─ W dovetail: 4 areas × 6 dampers + contact springs
      ┌──── W console (FE, ζ 10 %) ───┐
      └── 4 bolted feet (seating) ────┘  frame

Coordinates: ``"<body>.<coordinate>"`` — FE nodes ``n<k>.ux … rz``, screw sections ``x, theta``,
rotors ``theta``, the tool holder ``x … rz``.  The tool point ``"tool"`` has directions u, v, w.
"""

from __future__ import annotations

import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from types import MappingProxyType
from typing import Literal

import numpy as np

from chatterlab.drive import PI, P, PMSM, Cascade, FeedDrive, couple
from chatterlab.dynamics import StateSpace, Structure
from chatterlab.errors import ConfigError
from chatterlab.fe.section import Material, Section
from chatterlab.models._assembly import LinearAssembly
from chatterlab.process.cut import OrthogonalCut

__all__ = ["CrossSlide", "cross_slide", "build_structure", "load_data", "value", "entries", "DATA_FILE"]

DATA_FILE = "cross_slide.toml"
AXES = ("U", "W")
_SCALE = {"mm": 1e-3, "mH": 1e-3, "%": 1e-2}
Rotors = Literal["free", "locked"]


def load_data(path: str | Path | None = None) -> dict:
    """The parsed model file (default: the built-in ``data/cross_slide.toml``)."""
    try:
        if path is None:
            text = resources.files("chatterlab.models").joinpath("data", DATA_FILE).read_text(encoding="utf-8")
            return tomllib.loads(text)
        with open(path, "rb") as fh:
            return tomllib.load(fh)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"model file {str(path or DATA_FILE)!r}: {exc}") from None


def value(entry, where: str):
    """SI value of a ``{value, unit}`` entry (mm, mH → ×1e-3, % → ×1e-2); arrays as ndarray."""
    if not isinstance(entry, Mapping) or "value" not in entry:
        raise ConfigError(f"{where}: expected a table {{value = ..., unit = ..., source = ...}}, got {entry!r:.60}")
    raw = entry["value"]
    scale = _SCALE.get(entry.get("unit", ""), 1.0)
    try:
        arr = np.asarray(raw, dtype=float) * scale
    except (TypeError, ValueError):
        raise ConfigError(f"{where}: value must be a number or an array of numbers, got {raw!r:.60}") from None
    if not np.all(np.isfinite(arr)):
        raise ConfigError(f"{where}: value must be finite, got {raw!r:.60}")
    return float(arr) if arr.ndim == 0 else arr


def entries(data: Mapping, prefix: str = ""):
    """Every ``{value, …}`` entry of the model data as ``(path, entry)``, in file order."""
    if isinstance(data, Mapping) and "value" in data and "source" in data:
        yield prefix, data
        return
    if isinstance(data, Mapping):
        for key, item in data.items():
            yield from entries(item, f"{prefix}.{key}" if prefix else str(key))
    elif isinstance(data, list):
        for i, item in enumerate(data):
            yield from entries(item, f"{prefix}.{i}")


def _table(data: Mapping, key: str, where: str = "model file") -> Mapping:
    try:
        return data[key]
    except (KeyError, TypeError):
        raise ConfigError(f"{where}: missing table [{key}]") from None


def _shift(data: Mapping, carried_by: str) -> np.ndarray:
    """Displacement of bodies carried by the axes in ``carried_by`` when the nuts leave the Table I distances."""
    out = np.zeros(3)
    for axis in carried_by:
        screw = _table(_table(data, "ball_screw"), axis, "[ball_screw]")
        where = f"ball_screw.{axis}"
        travel = value(screw["nut_distance"], f"{where}.nut_distance") - value(
            screw["table_nut_distance"], f"{where}.table_nut_distance"
        )
        out += travel * np.asarray(screw["axis"], float)
    return out


def _fe_bodies(asm: LinearAssembly, data: Mapping, material: Material) -> None:
    for i, body in enumerate(_table(data, "fe_bodies")):
        where = f"fe_bodies.{i}"
        nodes = np.atleast_2d(value(body["nodes"], f"{where}.nodes")) + _shift(data, body.get("carried_by", ""))
        elements = []
        for e in body["elements"]:
            a, b = (int(n) for n in e["nodes"])
            section = Section.rectangle(float(e["size_y"]), float(e["size_across"]), nu=material.nu)
            elements.append((a, b, section))
        asm.fe_body(
            body["name"],
            nodes=nodes,
            elements=elements,
            material=material,
            zeta=value(body["zeta"], f"{where}.zeta"),
            mass_scale=value(body["mass_scale"], f"{where}.mass_scale"),
        )


def _tool_holder(asm: LinearAssembly, data: Mapping) -> None:
    th = _table(data, "tool_holder")
    shift = _shift(data, th.get("carried_by", ""))
    get = lambda key: value(th[key], f"tool_holder.{key}")  # noqa: E731
    asm.rigid("tool_holder", mass=get("mass"), com=get("com") + shift, inertia=get("inertia"))
    asm.bushing(th["body"], "tool_holder", get("bolt_position") + shift, k=get("bolt_stiffness"), k_t=get("bolt_torsion"), d_per_k=get("bolt_d_per_k"))
    asm.point(data["model"].get("tool_point", "tool"), "tool_holder", get("tool") + shift)


def _seating(asm: LinearAssembly, data: Mapping) -> None:
    seat = _table(data, "seating")
    k = value(seat["stiffness"], "seating.stiffness")
    d_per_k = value(seat["d_per_k"], "seating.d_per_k")
    for p in np.atleast_2d(value(seat["points"], "seating.points")):
        for direction in np.eye(3):
            asm.spring_between("frame", seat["console"], p, direction, k=k, d=d_per_k * k)


def dovetail_damping(delta: float, length: float, width: float) -> float:
    """Damping coefficient of one dovetail damper ``b_v = δ l_v d_v / 12`` (paper eq. 25), N·s/m."""
    return delta * length * width / 12.0


def _dovetails(asm: LinearAssembly, data: Mapping) -> None:
    for axis, dt in _table(data, "dovetail").items():
        where = f"dovetail.{axis}"
        get = lambda key: value(dt[key], f"{where}.{key}")  # noqa: E731
        along = np.asarray(dt["along"], float)
        lateral = np.asarray(dt["lateral"], float)
        up = np.cross(along, lateral)
        up = up if up[1] > 0 else -up
        center = get("center") + _shift(data, dt.get("carried_by", ""))
        n_points = int(get("points_per_area"))
        k = get("contact_stiffness")
        alpha = np.radians(get("inclination_deg"))
        for area in ("h", "s"):
            a = dt[area]
            length = value(a["length"], f"{where}.{area}.length")
            b_v = dovetail_damping(get("delta"), length, value(a["width"], f"{where}.{area}.width"))
            offset = value(a["lateral_offset"], f"{where}.{area}.lateral_offset")
            for side in (-1.0, 1.0):
                normal = up if area == "h" else np.cos(alpha) * up + side * np.sin(alpha) * lateral
                # Points evenly spread over the area's length, pairs opposite each other (paper Ch. V).
                for t in (np.arange(n_points) + 0.5) / n_points - 0.5:
                    p = center + side * offset * lateral + t * length * along
                    asm.spring_between(dt["console"], dt["slide"], p, normal, k=k, d=b_v + get("contact_d_per_k") * k)


def _ball_screws(asm: LinearAssembly, data: Mapping, rotors: Rotors) -> None:
    axial = value(data["damping"]["axial_d_per_k"], "damping.axial_d_per_k")
    torsion = value(data["damping"]["torsion_d_per_k"], "damping.torsion_d_per_k")
    rotor_inertia = value(data["drive"]["rotor_inertia"], "drive.rotor_inertia")
    for axis, bs in _table(data, "ball_screw").items():
        where = f"ball_screw.{axis}"
        get = lambda key: value(bs[key], f"{where}.{key}")  # noqa: E731
        a = np.asarray(bs["axis"], float)
        l_ratio = get("table_nut_distance") / get("nut_distance")
        drive_end, nut_end, rotor = f"{axis}_screw_drive_end", f"{axis}_screw_nut_end", f"{axis}_rotor"
        for name in (drive_end, nut_end):
            asm.axial(name, mass=get("screw_mass"), inertia=get("screw_inertia"), axis=a)
        if rotors == "free":
            asm.rotor(rotor, inertia=rotor_inertia + get("coupling_inertia"), axis=a)
        support = get("support")
        console_at_support, _ = asm.motion(bs["console"], support)
        k = get("support_axial")
        asm.link(asm.coordinate(drive_end, "x") - a @ console_at_support, k=k, d=axial * k)
        k = get("screw_axial") * l_ratio
        asm.link(asm.coordinate(nut_end, "x") - asm.coordinate(drive_end, "x"), k=k, d=axial * k)
        k = get("screw_torsion") * l_ratio
        asm.link(asm.coordinate(nut_end, "theta") - asm.coordinate(drive_end, "theta"), k=k, d=torsion * k)
        nut = support + get("nut_distance") * a
        slide_at_nut, _ = asm.motion(bs["slide"], nut)
        # A positive rotor angle moves the slide along +axis: δ = u_slide − x − (p/2π) θ.
        helix = asm.coordinate(nut_end, "x") + get("lead") / (2 * np.pi) * asm.coordinate(nut_end, "theta")
        k = get("nut_axial")
        asm.link(a @ slide_at_nut - helix, k=k, d=axial * k)
        k = get("coupling_torsion")
        screw_angle = asm.coordinate(drive_end, "theta")
        if rotors == "free":
            screw_angle = screw_angle - asm.coordinate(rotor, "theta")
        asm.link(screw_angle, k=k, d=torsion * k)


def _assembly(data: Mapping, rotors: Rotors) -> LinearAssembly:
    mat = _table(data, "material")
    material = Material(E=value(mat["E"], "material.E"), rho=value(mat["rho"], "material.rho"), nu=value(mat["nu"], "material.nu"))
    asm = LinearAssembly()
    _fe_bodies(asm, data, material)
    _tool_holder(asm, data)
    _seating(asm, data)
    _dovetails(asm, data)
    _ball_screws(asm, data, rotors)
    return asm


def build_structure(data: Mapping, *, rotors: Rotors = "free") -> Structure:
    """The linearized cross slide (paper eq. 22) from model data.

    ``rotors="free"``: each motor rotor is a DOF ``"<axis>_rotor.theta"`` for the feed drive to act
    on; ``"locked"``: the rotors are held at rest (the mechanics alone, without drives).
    """
    if rotors not in ("free", "locked"):
        raise ConfigError(f"rotors: expected 'free' or 'locked', got {rotors!r}")
    return _assembly(data, rotors).structure()


def _drives(data: Mapping) -> tuple[FeedDrive, ...]:
    d = _table(data, "drive")
    get = lambda key: value(d[key], f"drive.{key}")  # noqa: E731
    motor = PMSM(
        R_s=get("R_s"), L_s=get("L_s"), K_E=get("K_E"), K_T=get("K_T"), p_p=int(get("pole_pairs")), J=get("rotor_inertia")
    )
    cascade = Cascade(
        current=PI(K=get("r_I"), T_i=get("T_I")), speed=PI(K=get("r_omega"), T_i=get("T_omega")), position=P(K=get("r_theta"))
    )
    point = data["model"].get("tool_point", "tool")
    out = []
    for axis, bs in _table(data, "ball_screw").items():
        feed = "uvw"[int(np.argmax(np.abs(np.asarray(bs["axis"], float))))]
        out.append(
            FeedDrive(
                name=axis,
                motor=motor,
                cascade=cascade,
                rotor_dof=f"{axis}_rotor.theta",
                axis=f"{point}.{feed}",
                lead_m=value(bs["lead"], f"ball_screw.{axis}.lead"),
                feedback=d.get("feedback", "rotor"),
            )
        )
    return tuple(out)


def _cuts(data: Mapping) -> dict[str, OrthogonalCut]:
    cut = _table(data, "cut")
    c0 = value(cut["c0"], "cut.c0")
    beta = value(cut["beta_deg"], "cut.beta_deg")
    return {
        name: OrthogonalCut.from_beta(c0, beta, normal=cut[name]["normal"], tangent=cut[name]["tangent"], directions=("u", "v", "w"))
        for name in ("grooving", "turning")
    }


@dataclass(frozen=True, eq=False)
class CrossSlide:
    """The built-in cross slide: data, structure, drives and cuts.

    Attributes
    ----------
    data : mapping
        The parsed model file (change a value with :func:`chatterlab.paths.set_path`
        and rebuild with :func:`cross_slide` ``(data=...)``).
    structure : Structure
        Mechanics with free rotors (the drives act on ``"<axis>_rotor.theta"``).
    locked : Structure
        Mechanics with the rotors held (no drives).
    drives : tuple of FeedDrive
        The U and W feed drives with the Table IV parameters.
    cuts : mapping of str to OrthogonalCut
        ``"grooving"`` (normal u) and ``"turning"`` (normal w), β and C0 of Ch. V.
    point : str
        The tool point.
    body_counts : mapping of str to int
        Bodies by kind: ``fe``, ``rigid``, ``axial`` (screw sections), ``rotor``.
    """

    data: Mapping
    structure: Structure
    locked: Structure
    drives: tuple[FeedDrive, ...]
    cuts: Mapping[str, OrthogonalCut]
    point: str = "tool"
    body_counts: Mapping[str, int] = field(default_factory=dict)
    source: str = DATA_FILE

    @property
    def dof_count(self) -> int:
        """DOFs of the mechanical model with free rotors (the paper's model has 108)."""
        return self.structure.n_dof

    def system(self, *, with_drive: bool = True) -> StateSpace | Structure:
        """The coupled state space (structure + drives) or the mechanics with the rotors held."""
        if not with_drive:
            return self.locked
        return couple(self.structure, self.drives)


def cross_slide(*, path: str | Path | None = None, data: Mapping | None = None) -> CrossSlide:
    """The paper's cross slide from the built-in model file, another file, or parsed ``data``."""
    if path is not None and data is not None:
        raise ConfigError("cross_slide: give a model file path or parsed data, not both")
    d = dict(data) if data is not None else load_data(path)
    asm = _assembly(d, "free")
    counts = dict(asm.body_counts())
    return CrossSlide(
        data=MappingProxyType(d),
        structure=asm.structure(),
        locked=build_structure(d, rotors="locked"),
        drives=_drives(d),
        cuts=MappingProxyType(_cuts(d)),
        point=d["model"].get("tool_point", "tool"),
        body_counts=MappingProxyType(counts),
        source=str(path) if path is not None else ("<data>" if data is not None else DATA_FILE),
    )
