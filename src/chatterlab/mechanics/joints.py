"""Joints: linear kinematic constraints ``J q = 0`` between two bodies (paper eqs. 11 and 13).

A joint at a world position ``P`` constrains selected components of the relative motion of the
material points of its two bodies at ``P``, ``Δ = a_B(P) − a_A(P)`` (translations then rotations,
world axes).  Linearized about the operating point, the constraint functions ``f^V(q) = 0`` of
eq. 11 become ``J q = 0`` with a constant Jacobian ``J = ∂f^V/∂qᵀ`` (eq. 13); they are scleronomic
(no explicit time), so the ``p₂`` of eq. 14 is zero.

=============  ======================================================  ====
joint          constrained relative motion                             rows
=============  ======================================================  ====
``Rigid``      all translations and rotations                          6
``Prismatic``  translations ⟂ axis, all rotations                     5
``Revolute``   all translations, rotations ⟂ axis                      5
``Cylindrical``translations and rotations ⟂ axis                      4
``Screw``      ``axis·Δu = (lead/2π)·axis·Δθ`` (nut B on screw A)      1
=============  ======================================================  ====
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, replace

import numpy as np

from chatterlab.errors import ModelError
from chatterlab.mechanics._kinematics import perpendicular_basis, unit_vector, vector3
from chatterlab.mechanics.connectors import Attach

__all__ = ["Joint", "Rigid", "Prismatic", "Revolute", "Cylindrical", "Screw"]


@dataclass(frozen=True, eq=False)
class Joint(ABC):
    """Base of the joints: a name, two bodies and a position.

    Parameters
    ----------
    name : str
        Name of the joint (constraint rows are labelled ``"<name>.<row>"``).
    body_a, body_b : str
        The two bodies joined (``"frame"`` for the ground).
    position : array_like, shape (3,)
        World position of the joint, m.
    """

    name: str
    body_a: str
    body_b: str
    position: np.ndarray

    def __post_init__(self) -> None:
        if not str(self.name):
            raise ModelError("joint name: expected a non-empty name")
        if str(self.body_a) == str(self.body_b):
            raise ModelError(
                f"joint {self.name!r}: body_a and body_b are both {self.body_a!r}; a joint joins two different bodies"
            )
        object.__setattr__(self, "body_a", str(self.body_a))
        object.__setattr__(self, "body_b", str(self.body_b))
        object.__setattr__(self, "position", vector3(self.position, f"joint {self.name!r} position"))
        if hasattr(self, "axis"):
            object.__setattr__(self, "axis", unit_vector(self.axis, f"joint {self.name!r} axis"))

    @abstractmethod
    def _selection(self) -> tuple[np.ndarray, tuple[str, ...]]:
        """Rows (m, 6) selecting constrained components of Δ, with one label per row."""

    def rows(self, attach: Attach) -> tuple[np.ndarray, tuple[str, ...]]:
        """``(J_joint, labels)``: constraint rows (m, n_coordinates) and ``"<joint>.<row>"`` labels.

        Parameters
        ----------
        attach : callable
            ``attach(body, position, components, where)`` → the attachment matrix of a body's point
            in the assembly's coordinates.
        """
        S, labels = self._selection()
        used = tuple(int(i) for i in np.flatnonzero(np.any(S != 0, axis=0)))
        what = f"joint {self.name!r}"
        rel = attach(self.body_b, self.position, used, f"{what} body_b") - attach(
            self.body_a, self.position, used, f"{what} body_a"
        )
        return S @ rel, tuple(f"{self.name}.{label}" for label in labels)

    def moved(self, rotation: np.ndarray, translation: np.ndarray) -> Joint:
        """The joint after the rigid motion ``x ↦ rotation @ x + translation`` of the world.

        Parameters
        ----------
        rotation : array_like, shape (3, 3)
            Rotation of the world (orthonormal, det = +1; dimensionless).
        translation : array_like, shape (3,)
            Translation after the rotation, m.
        """
        changes = {"position": rotation @ self.position + translation}
        if hasattr(self, "axis"):
            changes["axis"] = rotation @ self.axis
        return replace(self, **changes)


def _blocks(translations: np.ndarray, rotations: np.ndarray) -> np.ndarray:
    S = np.zeros((len(translations) + len(rotations), 6))
    S[: len(translations), :3] = translations
    S[len(translations) :, 3:] = rotations
    return S


_XYZ = ("ux", "uy", "uz")
_RXYZ = ("rx", "ry", "rz")


@dataclass(frozen=True, eq=False)
class Rigid(Joint):
    """Glues body B to body A at ``position``: six constraint rows."""

    def _selection(self):
        return _blocks(np.eye(3), np.eye(3)), _XYZ + _RXYZ


@dataclass(frozen=True, eq=False)
class Prismatic(Joint):
    """B slides on A along ``axis`` (world): five rows, one free relative translation.

    Parameters
    ----------
    axis : array_like, shape (3,)
        The joint's axis, world (dimensionless; normalised here).
    """

    axis: np.ndarray | None = None  # required; None is rejected in __post_init__

    def _selection(self):
        return _blocks(perpendicular_basis(self.axis), np.eye(3)), ("u_perp1", "u_perp2") + _RXYZ


@dataclass(frozen=True, eq=False)
class Revolute(Joint):
    """B turns on A about ``axis`` (world) through ``position``: five rows, one free rotation.

    Parameters
    ----------
    axis : array_like, shape (3,)
        The joint's axis, world (dimensionless; normalised here).
    """

    axis: np.ndarray | None = None  # required; None is rejected in __post_init__

    def _selection(self):
        return _blocks(np.eye(3), perpendicular_basis(self.axis)), _XYZ + ("r_perp1", "r_perp2")


@dataclass(frozen=True, eq=False)
class Cylindrical(Joint):
    """B slides along and turns about ``axis`` on A: four rows (e.g. a shaft in a floating bearing).

    Parameters
    ----------
    axis : array_like, shape (3,)
        The joint's axis, world (dimensionless; normalised here).
    """

    axis: np.ndarray | None = None  # required; None is rejected in __post_init__

    def _selection(self):
        perp = perpendicular_basis(self.axis)
        return _blocks(perp, perp), ("u_perp1", "u_perp2", "r_perp1", "r_perp2")


@dataclass(frozen=True, eq=False)
class Screw(Joint):
    """Screw pair: the nut (body B) advances ``lead/2π`` along ``axis`` per radian of its rotation relative to the screw (body A).

    One row: ``axis·(u_B − u_A) − (lead/2π)·axis·(θ_B − θ_A) = 0``.  A right-hand thread has
    ``lead > 0``; the other relative motions are left to other joints (a cylindrical support of the
    screw, a prismatic guide of the nut).

    Parameters
    ----------
    axis : array_like, shape (3,)
        Screw axis, world (dimensionless).
    lead : float
        Axial advance per revolution, m (non-zero; negative for a left-hand thread).
    """

    axis: np.ndarray | None = None  # required; None is rejected in __post_init__
    lead: float | None = None  # required; None is rejected in __post_init__

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.lead is None or not np.isfinite(float(self.lead)) or float(self.lead) == 0.0:
            raise ModelError(
                f"joint {self.name!r} lead: expected a non-zero lead in m per revolution, got {self.lead!r}"
            )
        object.__setattr__(self, "lead", float(self.lead))

    def _selection(self):
        S = np.zeros((1, 6))
        S[0, :3] = self.axis
        S[0, 3:] = -self.lead / (2.0 * np.pi) * self.axis
        return S, ("screw",)
