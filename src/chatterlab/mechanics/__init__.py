"""Mechanical system: bodies, connectors, joints, machine elements and their assembly (paper Ch. IV A, V).

The assembly is linearized about the operating point into a :class:`chatterlab.dynamics.Structure`
(``M``, ``D``, ``K`` with named points) for modes, FRFs and lobes, and provides the constrained
equations of motion of eq. 12 for the time domain.  See ``docs/mechanics.md``.
"""

from chatterlab.mechanics._kinematics import Pose, rotation_with_z
from chatterlab.mechanics.assembly import Assembly, AssemblySummary, ElementMatrices, Equations, Marker
from chatterlab.mechanics.bodies import FRAME, FlexibleBody, Frame, RigidBody
from chatterlab.mechanics.connectors import (
    PAPER_D_PER_K_AXIAL,
    PAPER_D_PER_K_TORSION,
    Bushing,
    Damper,
    SpringDamper,
    TorsionSpring,
)
from chatterlab.mechanics.elements import (
    PAPER_DELTA,
    TABLE_I_AXIAL_RIGIDITY,
    TABLE_I_TORSIONAL_RIGIDITY,
    BallScrew,
    DovetailSlide,
    GuideSurface,
    squeeze_film_delta,
)
from chatterlab.mechanics.joints import Cylindrical, Joint, Prismatic, Revolute, Rigid, Screw
from chatterlab.mechanics.model_file import assembly_from_dict

__all__ = [
    "FRAME",
    "PAPER_D_PER_K_AXIAL",
    "PAPER_D_PER_K_TORSION",
    "PAPER_DELTA",
    "TABLE_I_AXIAL_RIGIDITY",
    "TABLE_I_TORSIONAL_RIGIDITY",
    "Assembly",
    "BallScrew",
    "DovetailSlide",
    "GuideSurface",
    "AssemblySummary",
    "Bushing",
    "Cylindrical",
    "Damper",
    "ElementMatrices",
    "Equations",
    "FlexibleBody",
    "Frame",
    "Joint",
    "Marker",
    "Pose",
    "Prismatic",
    "Revolute",
    "Rigid",
    "RigidBody",
    "Screw",
    "SpringDamper",
    "TorsionSpring",
    "assembly_from_dict",
    "rotation_with_z",
    "squeeze_film_delta",
]
