"""Machine elements of the paper's cross slide (Ch. V): the ball screw and the dovetail slide.

Each element is a composite of bodies, connectors and joints (:meth:`parts`), named
``"<element>.<part>"``, with the paper's parameters as defaults.

Ball screw (Table I, overhung screw, nut at distance ``l`` from the support)::

    housing ─┬─[support k_s, axial]── screw ══(k_ax = EA/l, k_t = GJ_p/l)══ shaft ─thread─ nut ─[k_n]─ carriage
             │                          │
             └─bearing─ rotor ─[coupling k_c, torsion]┘          (rotor.rz: the drive's input)

Dovetail slide (eq. 25, Table III): viscous dampers normal to each functional surface, six points
evenly spread over each surface (3 along its length × 2 across its width), the points of the two
bodies coinciding (opposite each other along the normal).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from chatterlab import _validation as v
from chatterlab.errors import ModelError
from chatterlab.mechanics._kinematics import Pose, rotation_with_z, unit_vector, vector3
from chatterlab.mechanics.bodies import FRAME, RigidBody
from chatterlab.mechanics.connectors import (
    PAPER_D_PER_K_AXIAL,
    PAPER_D_PER_K_TORSION,
    Damper,
    SpringDamper,
    TorsionSpring,
)
from chatterlab.mechanics.joints import Cylindrical, Prismatic, Revolute, Screw

__all__ = [
    "BallScrew",
    "DovetailSlide",
    "GuideSurface",
    "PAPER_DELTA",
    "TABLE_I_AXIAL_RIGIDITY",
    "TABLE_I_TORSIONAL_RIGIDITY",
    "squeeze_film_delta",
]

#: E·A of the screw implied by Table I: 688e6 N/m × 0.125 m (U axis), N.  With E = 210 GPa this is
#: a steel core of A = 4.10e-4 m², diameter 22.8 mm; the W axis (614e6 N/m at 0.140 m) gives the
#: same to 0.05 %.
TABLE_I_AXIAL_RIGIDITY = 688e6 * 0.125
#: G·J_p of the screw implied by Table I: 17620 N·m/rad × 0.125 m, N·m².  For the 22.8 mm core
#: this means G = 82.5 GPa (ν = 0.27 with E = 210 GPa) — consistent with steel.
TABLE_I_TORSIONAL_RIGIDITY = 17620.0 * 0.125
#: Specific damping coefficient of the dovetail oil film used in the paper, N·s/m³.
PAPER_DELTA = 5e10

_STEEL_E = 210e9  # Pa, to turn E·A into a cross-section for the default screw mass
_STEEL_RHO = 7850.0  # kg/m³


def squeeze_film_delta(viscosity: float, clearance: float, width: float) -> float:
    """Specific damping ``δ = μ W²/h³`` (N·s/m³) of a squeeze film under a long strip of width ``W``.

    From Reynolds' equation for two parallel plates approaching at speed ``ḣ``:
    ``(h³/12μ) p'' = ḣ`` with ``p = 0`` at the edges gives ``p = 6μḣ(W²/4 − x²)/h³`` and a force
    per unit length ``μ W³ ḣ/h³``, i.e. ``μ W²/h³`` per unit area (Hamrock, *Fundamentals of Fluid
    Film Lubrication*, ch. on squeeze films).  The paper's ``δ = 5e10`` from μ = 0.25 Pa·s and
    h = 10 µm corresponds to ``W = 14.1 mm``; the shear (Couette) film ``μ/h`` gives only 2.5e4.

    Parameters
    ----------
    viscosity : float — dynamic viscosity μ, Pa·s.
    clearance : float — film thickness h, m.
    width : float — width W of the film across which the oil is squeezed out, m.
    """
    mu = v.positive_scalar(viscosity, "viscosity", "Pa·s")
    h = v.positive_scalar(clearance, "clearance", "m")
    w = v.positive_scalar(width, "width", "m")
    return mu * w**2 / h**3


def _cylinder_inertia(mass: float, radius: float, length: float, rotation: np.ndarray) -> np.ndarray:
    axial = 0.5 * mass * radius**2
    lateral = mass * (3.0 * radius**2 + length**2) / 12.0
    return rotation @ np.diag([lateral, lateral, axial]) @ rotation.T


@dataclass(frozen=True, eq=False)
class BallScrew:
    """An overhung ball screw with its motor rotor, coupling, support and nut (paper Table I).

    Parameters
    ----------
    name : str
        Element name; parts are ``"<name>.rotor"``, ``"<name>.screw"`` (at the support),
        ``"<name>.shaft"`` (at the nut), ``"<name>.nut"``.
    carriage : str
        The body driven by the nut.
    support : array_like, shape (3,)
        World position of the screw support bearing, m (rotor and coupling sit there too).
    axis : array_like, shape (3,)
        Screw axis, pointing from the support towards the nut (dimensionless, normalised).
    nut_distance : float
        Distance ``l`` of the nut from the support, m (the paper: l_U = 0.125, l_W = 0.140).
    rotor_inertia : float
        Mass moment of inertia ``J`` of the motor rotor (with the coupling half), kg·m².
    lead : float
        Lead, m per revolution.  Not given in the paper: 5 mm is assumed.
    housing : str
        Body carrying the support and motor (default the frame).
    coupling_stiffness, support_stiffness, nut_stiffness : float
        825 N·m/rad, 450e6 N/m, 410e6 N/m (Table I).
    axial_rigidity, torsional_rigidity : float
        ``E·A`` (N) and ``G·J_p`` (N·m²) of the screw; the screw's stiffness between support and nut
        is ``k_ax = EA/l``, ``k_t = GJ_p/l``.  Defaults reproduce Table I (688e6 N/m and 17620 N·m/rad
        at 0.125 m; 614e6 N/m and 15730 N·m/rad at 0.140 m).
    screw_mass : float, optional
        Mass of the screw between support and nut, kg, lumped half at each end; default the steel
        core ``ρ (EA/E) l`` (an assumption: 0.40 kg at l = 0.125 m).
    nut_mass : float
        Mass of the nut, kg; 0.8 kg assumed (a 25 mm ball nut).
    rotor_mass : float
        Mass of the rotor, kg; enters only the total mass (its bearings hold its translations).
    d_per_k_axial, d_per_k_torsion : float
        Stiffness-proportional damping, s: the paper's 2.5e-6 and 2.5e-3.

    Notes
    -----
    The drive acts on the rotor angle, DOF ``"<name>.rotor.rz"``, which the assembly keeps as a
    coordinate.  Its sign: a positive rotor angle moves the nut by ``+lead/2π`` per radian along
    ``axis`` (the rotor's z axis is ``−axis`` and the thread is right-handed, see
    :class:`~chatterlab.mechanics.Screw`).  The screw is laterally rigid (cylindrical guides at the
    support and at the nut): the paper gives only its axial and torsional stiffness.
    """

    name: str
    carriage: str
    support: np.ndarray
    axis: np.ndarray
    nut_distance: float
    rotor_inertia: float
    lead: float = 0.005
    housing: str = FRAME
    coupling_stiffness: float = 825.0
    support_stiffness: float = 450e6
    nut_stiffness: float = 410e6
    axial_rigidity: float = TABLE_I_AXIAL_RIGIDITY
    torsional_rigidity: float = TABLE_I_TORSIONAL_RIGIDITY
    screw_mass: float | None = None
    nut_mass: float = 0.8
    rotor_mass: float = 1.0
    d_per_k_axial: float = PAPER_D_PER_K_AXIAL
    d_per_k_torsion: float = PAPER_D_PER_K_TORSION

    def __post_init__(self) -> None:
        what = f"ball screw {self.name!r}"
        if not str(self.name) or "." in str(self.name):
            raise ModelError(f"{what}: expected a non-empty element name without '.'")
        if str(self.carriage) == str(self.housing):
            raise ModelError(f"{what}: carriage and housing are both {self.carriage!r}")
        object.__setattr__(self, "support", vector3(self.support, f"{what} support"))
        object.__setattr__(self, "axis", unit_vector(self.axis, f"{what} axis"))
        for attr, unit in (
            ("nut_distance", "m"),
            ("rotor_inertia", "kg·m²"),
            ("coupling_stiffness", "N·m/rad"),
            ("support_stiffness", "N/m"),
            ("nut_stiffness", "N/m"),
            ("axial_rigidity", "N"),
            ("torsional_rigidity", "N·m²"),
            ("nut_mass", "kg"),
            ("rotor_mass", "kg"),
        ):
            object.__setattr__(self, attr, v.positive_scalar(getattr(self, attr), f"{what} {attr}", unit))
        if self.lead is None or not np.isfinite(float(self.lead)) or float(self.lead) == 0.0:
            raise ModelError(f"{what} lead: expected a non-zero lead in m per revolution, got {self.lead!r}")
        if self.screw_mass is not None:
            object.__setattr__(self, "screw_mass", v.positive_scalar(self.screw_mass, f"{what} screw_mass", "kg"))
        for attr in ("d_per_k_axial", "d_per_k_torsion"):
            object.__setattr__(self, attr, v.nonnegative_scalar(getattr(self, attr), f"{what} {attr}", "s"))

    # ------------------------------------------------------------------ stiffness (Table I)
    @property
    def screw_axial_stiffness(self) -> float:
        """``k_ax = E·A/l`` of the screw between support and nut, N/m."""
        return self.axial_rigidity / self.nut_distance

    @property
    def screw_torsional_stiffness(self) -> float:
        """``k_t = G·J_p/l`` of the screw between support and nut, N·m/rad."""
        return self.torsional_rigidity / self.nut_distance

    @property
    def rotor_dof(self) -> str:
        """The DOF the feed drive acts on: the rotor angle about the screw axis, rad."""
        return f"{self.name}.rotor.rz"

    @property
    def keep(self) -> tuple[str, ...]:
        """Coordinates the assembly keeps as DOFs: the rotor angle."""
        return (self.rotor_dof,)

    @property
    def nut_position(self) -> np.ndarray:
        """World position of the nut, m."""
        return self.support + self.nut_distance * self.axis

    def parts(self) -> tuple[list, list, list]:
        """``(bodies, connectors, joints)`` of the element."""
        n, ax, sup, nut = self.name, self.axis, self.support, self.nut_position
        R = rotation_with_z(ax)
        m_screw = (
            self.screw_mass
            if self.screw_mass is not None
            else (_STEEL_RHO * self.axial_rigidity / _STEEL_E * self.nut_distance)
        )
        radius = np.sqrt(self.axial_rigidity / _STEEL_E / np.pi)
        half = 0.5 * m_screw
        bodies = [
            # The rotor's z axis points from the nut back to the motor: with a right-hand thread a
            # positive rotor angle then drives the nut along +axis (the feed drive's convention).
            RigidBody(
                f"{n}.rotor", self.rotor_mass, sup, self.rotor_inertia * np.eye(3), Pose(sup, rotation_with_z(-ax))
            ),
            RigidBody(
                f"{n}.screw", half, sup, _cylinder_inertia(half, radius, 0.5 * self.nut_distance, R), Pose(sup, R)
            ),
            RigidBody(
                f"{n}.shaft", half, nut, _cylinder_inertia(half, radius, 0.5 * self.nut_distance, R), Pose(nut, R)
            ),
            RigidBody(
                f"{n}.nut",
                self.nut_mass,
                nut,
                _cylinder_inertia(self.nut_mass, 2 * radius, 2 * radius, R),
                Pose(nut, R),
            ),
        ]
        da, dt = self.d_per_k_axial, self.d_per_k_torsion
        connectors = [
            TorsionSpring(f"{n}.coupling", f"{n}.rotor", f"{n}.screw", sup, ax, self.coupling_stiffness, d_per_k=dt),
            SpringDamper(f"{n}.support", self.housing, f"{n}.screw", sup, ax, self.support_stiffness, d_per_k=da),
            SpringDamper(
                f"{n}.screw_axial",
                f"{n}.screw",
                f"{n}.shaft",
                sup,
                ax,
                self.screw_axial_stiffness,
                d_per_k=da,
                position_b=nut,
            ),
            TorsionSpring(
                f"{n}.screw_torsion",
                f"{n}.screw",
                f"{n}.shaft",
                sup,
                ax,
                self.screw_torsional_stiffness,
                d_per_k=dt,
                position_b=nut,
            ),
            SpringDamper(f"{n}.nut_axial", f"{n}.nut", self.carriage, nut, ax, self.nut_stiffness, d_per_k=da),
        ]
        joints = [
            Revolute(f"{n}.motor_bearing", self.housing, f"{n}.rotor", sup, axis=ax),
            Cylindrical(f"{n}.support_bearing", self.housing, f"{n}.screw", sup, axis=ax),
            Cylindrical(f"{n}.shaft_guide", self.housing, f"{n}.shaft", nut, axis=ax),
            Screw(f"{n}.thread", f"{n}.shaft", f"{n}.nut", nut, axis=ax, lead=self.lead),
            Prismatic(f"{n}.nut_mount", self.carriage, f"{n}.nut", nut, axis=ax),
        ]
        return bodies, connectors, joints

    def moved(self, rotation: np.ndarray, translation: np.ndarray) -> BallScrew:
        """The element after the rigid motion ``x ↦ rotation @ x + translation`` of the world.

        Parameters
        ----------
        rotation : array_like, shape (3, 3)
            Rotation of the world (orthonormal, det = +1; dimensionless).
        translation : array_like, shape (3,)
            Translation after the rotation, m.
        """
        return replace(self, support=rotation @ self.support + translation, axis=rotation @ self.axis)


@dataclass(frozen=True, eq=False)
class GuideSurface:
    """One functional surface of a guideway: a rectangle ``length × width`` centred at ``centre``.

    Parameters
    ----------
    label : str
        Name of the surface, e.g. ``"h_left"`` (horizontal) or ``"s_right"`` (inclined).
    centre : array_like, shape (3,)
        World position of the surface centre, m.
    normal : array_like, shape (3,)
        Normal of the surface (world; dimensionless, normalised): the direction of its dampers.
    length : float
        ``l_v``: extent along the direction of motion, m.
    width : float
        ``d_v``: extent across, in the surface plane, m.
    """

    label: str
    centre: np.ndarray
    normal: np.ndarray
    length: float
    width: float

    def __post_init__(self) -> None:
        what = f"guide surface {self.label!r}"
        object.__setattr__(self, "centre", vector3(self.centre, f"{what} centre"))
        object.__setattr__(self, "normal", unit_vector(self.normal, f"{what} normal"))
        object.__setattr__(self, "length", v.positive_scalar(self.length, f"{what} length", "m"))
        object.__setattr__(self, "width", v.positive_scalar(self.width, f"{what} width", "m"))

    def points(self, axis: np.ndarray) -> np.ndarray:
        """The six damper positions (6, 3): thirds along ``axis`` × halves across, centre of each cell.

        Parameters
        ----------
        axis : ndarray, shape (3,)
            Direction of the sliding motion, world (dimensionless, unit).
        """
        across = np.cross(self.normal, axis)
        along_offsets = np.array([-1.0, 0.0, 1.0]) * self.length / 3.0
        across_offsets = np.array([-0.25, 0.25]) * self.width
        return np.array([self.centre + a * axis + c * across for a in along_offsets for c in across_offsets])

    def moved(self, rotation: np.ndarray, translation: np.ndarray) -> GuideSurface:
        """The surface after the rigid motion ``x ↦ rotation @ x + translation`` of the world.

        Parameters
        ----------
        rotation : array_like, shape (3, 3)
            Rotation of the world (orthonormal, det = +1; dimensionless).
        translation : array_like, shape (3,)
            Translation after the rotation, m.
        """
        return replace(self, centre=rotation @ self.centre + translation, normal=rotation @ self.normal)


@dataclass(frozen=True, eq=False)
class DovetailSlide:
    """A dovetail guideway between a sliding and a guiding body, modelled by normal oil-film dampers.

    Each functional surface carries 6 dampers along its normal, each ``b_v = δ·l_v·d_v/12`` (eq. 25;
    Table III lists this per-damper value).  A surface then carries ``6 b_v = δ·A/2`` in total: the
    paper does not explain its factor 12; our reading is the film damping ``δ·A`` of the surface
    shared by its 6 point pairs and halved for the clearance split between the two opposite sides
    of the groove ("the normal clearance on one side of the groove").

    Parameters
    ----------
    name : str
        Element name; dampers are ``"<name>.<surface>.<k>"``, k = 1…6.
    slide, guide : str
        The moving and the guiding body.
    axis : array_like, shape (3,)
        Direction of the sliding motion (world, dimensionless); must lie in every surface plane.
    surfaces : sequence of GuideSurface
        The functional surfaces (the paper: two horizontal and two inclined per dovetail).
    delta : float
        Specific damping coefficient δ, N·s/m³ (default the paper's 5e10).
    contact_stiffness : float, optional
        Normal stiffness per point, N/m (a preloaded guideway); default none (pure dampers, as in
        the paper).
    """

    name: str
    slide: str
    guide: str
    axis: np.ndarray
    surfaces: Sequence[GuideSurface]
    delta: float = PAPER_DELTA
    contact_stiffness: float | None = None

    def __post_init__(self) -> None:
        what = f"dovetail slide {self.name!r}"
        if str(self.slide) == str(self.guide):
            raise ModelError(f"{what}: slide and guide are both {self.slide!r}; it joins two different bodies")
        axis = unit_vector(self.axis, f"{what} axis")
        surfaces = tuple(self.surfaces)
        if not surfaces:
            raise ModelError(f"{what} surfaces: expected at least one functional surface")
        for s in surfaces:
            if not isinstance(s, GuideSurface):
                raise ModelError(f"{what} surfaces: expected GuideSurface entries, got {type(s).__name__}")
            if abs(float(s.normal @ axis)) > 1e-6:
                raise ModelError(
                    f"{what} surface {s.label!r}: normal {s.normal.tolist()} is not perpendicular to the axis "
                    f"{axis.tolist()} of the motion"
                )
        labels = [s.label for s in surfaces]
        if len(set(labels)) != len(labels):
            raise ModelError(f"{what} surfaces: labels must be unique, got {labels}")
        object.__setattr__(self, "axis", axis)
        object.__setattr__(self, "surfaces", surfaces)
        object.__setattr__(self, "delta", v.positive_scalar(self.delta, f"{what} delta", "N·s/m³"))
        if self.contact_stiffness is not None:
            object.__setattr__(
                self,
                "contact_stiffness",
                v.nonnegative_scalar(self.contact_stiffness, f"{what} contact_stiffness", "N/m"),
            )

    @classmethod
    def symmetric(
        cls,
        name: str,
        slide: str,
        guide: str,
        *,
        centre,
        axis,
        up,
        length: float,
        horizontal_width: float,
        inclined_width: float,
        horizontal_offset: float,
        inclined_offset: float,
        inclined_height: float = 0.0,
        flank_angle_deg: float = 55.0,
        delta: float = PAPER_DELTA,
        contact_stiffness: float | None = None,
    ) -> DovetailSlide:
        r"""A dovetail of two horizontal and two inclined surfaces, mirror-symmetric about its centre plane.

        Cross-section (looking along ``axis``; ``lat = up × axis``)::

                 h_left              h_right         normal up, centres at ∓horizontal_offset·lat
            ─────────────┐        ┌─────────────
                  s_left  \      /  s_right         normal cos α·up ± sin α·lat (α = flank angle
                           \____/                    to the horizontal), centres at ∓inclined_offset·lat
                                                     + inclined_height·up

        Parameters
        ----------
        centre : array_like (3,) — world point on the centre plane, at the middle of the length, m.
        name : str — name of the element.
        slide, guide : str — the sliding and the guiding body.
        axis, up : array_like (3,) — direction of motion and normal of the horizontal surfaces
            (world, dimensionless).
        length : float — ``l_v`` of all four surfaces, m.
        horizontal_width, inclined_width : float — ``d_v`` of the horizontal and inclined surfaces, m.
        horizontal_offset, inclined_offset : float — lateral distance of the surface centres, m.
        inclined_height : float — height of the inclined surfaces' centres above ``centre``, m.
        flank_angle_deg : float — angle between an inclined surface and the horizontal, degrees.
        delta, contact_stiffness : as the class.
        """
        what = f"dovetail slide {name!r}"
        ax = unit_vector(axis, f"{what} axis")
        up_vec = unit_vector(up, f"{what} up")
        up_vec = up_vec - (up_vec @ ax) * ax
        if np.linalg.norm(up_vec) < 1e-9:
            raise ModelError(f"{what} up: must not be parallel to the axis {ax.tolist()}")
        up_vec /= np.linalg.norm(up_vec)
        lat = np.cross(up_vec, ax)
        c = vector3(centre, f"{what} centre")
        alpha = np.radians(float(flank_angle_deg))
        if not 0.0 < alpha < np.pi / 2:
            raise ModelError(f"{what} flank_angle_deg: expected an angle in (0, 90) degrees, got {flank_angle_deg!r}")
        h_off, s_off = float(horizontal_offset), float(inclined_offset)
        s_centre = c + float(inclined_height) * up_vec
        surfaces = [
            GuideSurface("h_left", c - h_off * lat, up_vec, length, horizontal_width),
            GuideSurface("h_right", c + h_off * lat, up_vec, length, horizontal_width),
            GuideSurface(
                "s_left", s_centre - s_off * lat, np.cos(alpha) * up_vec + np.sin(alpha) * lat, length, inclined_width
            ),
            GuideSurface(
                "s_right", s_centre + s_off * lat, np.cos(alpha) * up_vec - np.sin(alpha) * lat, length, inclined_width
            ),
        ]
        return cls(name, slide, guide, ax, surfaces, delta=delta, contact_stiffness=contact_stiffness)

    def damper_coefficient(self, surface: GuideSurface) -> float:
        """``b_v = δ·l_v·d_v/12`` of one damper of ``surface`` (eq. 25), N·s/m.

        Parameters
        ----------
        surface : GuideSurface
            One surface of the slide.
        """
        return self.delta * surface.length * surface.width / 12.0

    @property
    def keep(self) -> tuple[str, ...]:
        return ()

    def parts(self) -> tuple[list, list, list]:
        """``(bodies, connectors, joints)``: no bodies or joints, 6 dampers per surface."""
        connectors: list[SpringDamper] = []  # Damper is a SpringDamper with k = 0
        for s in self.surfaces:
            b = self.damper_coefficient(s)
            for k, p in enumerate(s.points(self.axis), start=1):
                label = f"{self.name}.{s.label}.{k}"
                if self.contact_stiffness is None:
                    connectors.append(Damper(label, self.guide, self.slide, p, s.normal, d=b))
                else:
                    connectors.append(
                        SpringDamper(label, self.guide, self.slide, p, s.normal, self.contact_stiffness, d=b)
                    )
        return [], connectors, []

    def moved(self, rotation: np.ndarray, translation: np.ndarray) -> DovetailSlide:
        """The element after the rigid motion ``x ↦ rotation @ x + translation`` of the world.

        Parameters
        ----------
        rotation : array_like, shape (3, 3)
            Rotation of the world (orthonormal, det = +1; dimensionless).
        translation : array_like, shape (3,)
            Translation after the rotation, m.
        """
        return replace(
            self, axis=rotation @ self.axis, surfaces=[s.moved(rotation, translation) for s in self.surfaces]
        )
