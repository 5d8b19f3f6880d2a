"""First-order kinematics shared by bodies, connectors and joints.

A body's *attachment matrix* at a world position ``P`` maps its coordinates to the small
displacement of its material point at ``P``, stacked ``[u_P; θ_P]`` (6 rows: translations in m,
rotations in rad, both in world axes).  For a rigid body with reference point ``o``, axes ``R``
(columns = body axes in world) and coordinates ``[u; θ]`` in body axes::

    u_P = R u + (R θ) × (P − o) = R u − [P − o]× R θ,     θ_P = R θ

which is exact to first order in the small rotation ``θ`` (finite rotations do not commute, but
their first-order parts do, so adding small-rotation vectors is exact to that order).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from chatterlab import _validation as v
from chatterlab.errors import ModelError

#: Rows of an attachment matrix: three translations then three rotations, world axes.
COMPONENTS = ("ux", "uy", "uz", "rx", "ry", "rz")


def skew(r: np.ndarray) -> np.ndarray:
    """The cross-product matrix ``[r]×`` with ``[r]× a = r × a``, shape (3, 3)."""
    x, y, z = r
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def vector3(value, name: str) -> np.ndarray:
    """A finite 3-vector."""
    arr = v.finite_array(value, name, ndim=1)
    if arr.shape != (3,):
        raise ModelError(f"{name}: expected 3 components (x, y, z), got {arr.size}")
    return arr


def unit_vector(value, name: str) -> np.ndarray:
    """A finite non-zero 3-vector, normalised."""
    arr = vector3(value, name)
    norm = float(np.linalg.norm(arr))
    if norm == 0.0:
        raise ModelError(f"{name}: expected a non-zero direction vector, got {arr.tolist()}")
    return arr / norm


def perpendicular_basis(axis: np.ndarray) -> np.ndarray:
    """Two unit vectors orthogonal to the unit ``axis`` and to each other, rows of shape (2, 3)."""
    helper = np.eye(3)[int(np.argmin(np.abs(axis)))]
    e1 = np.cross(axis, helper)
    e1 /= np.linalg.norm(e1)
    return np.vstack([e1, np.cross(axis, e1)])


def rotation_with_z(axis: np.ndarray) -> np.ndarray:
    """A rotation matrix whose third column is the unit ``axis`` (columns = body axes in world).

    Parameters
    ----------
    axis : ndarray, shape (3,)
        Unit vector of the body z axis, world (dimensionless).
    """
    e1, e2 = perpendicular_basis(axis)
    return np.column_stack([e1, e2, axis])


@dataclass(frozen=True, eq=False)
class Pose:
    """Position and orientation of a body's coordinate frame at the operating point.

    Parameters
    ----------
    origin : array_like, shape (3,)
        World position of the body's reference point, m.
    rotation : array_like, shape (3, 3)
        Columns are the body's x, y, z axes in world coordinates (orthonormal, det = +1;
        dimensionless).
    """

    origin: np.ndarray = field(default_factory=lambda: np.zeros(3))
    rotation: np.ndarray = field(default_factory=lambda: np.eye(3))

    def __post_init__(self) -> None:
        origin = vector3(self.origin, "pose origin")
        rot = v.square_matrix(self.rotation, "pose rotation", 3)
        if not np.allclose(rot.T @ rot, np.eye(3), atol=1e-9) or np.linalg.det(rot) < 0:
            raise ModelError(
                "pose rotation: expected an orthonormal matrix with determinant +1 (columns = body axes), "
                f"got {np.round(rot, 6).tolist()}"
            )
        object.__setattr__(self, "origin", v.as_readonly(origin))
        object.__setattr__(self, "rotation", v.as_readonly(rot))

    @classmethod
    def with_z_axis(cls, origin, axis) -> Pose:
        """A pose at ``origin`` whose body z axis is ``axis`` (e.g. a screw or rotor axis).

        Parameters
        ----------
        origin : array_like, shape (3,)
            World position of the reference point, m.
        axis : array_like, shape (3,)
            Direction of the body z axis, world (dimensionless; normalised here).
        """
        return cls(vector3(origin, "pose origin"), rotation_with_z(unit_vector(axis, "pose axis")))

    def moved(self, rotation: np.ndarray, translation: np.ndarray) -> Pose:
        """This pose after the rigid motion ``x ↦ rotation @ x + translation`` of the world.

        Parameters
        ----------
        rotation : array_like, shape (3, 3)
            Rotation of the world (orthonormal, det = +1; dimensionless).
        translation : array_like, shape (3,)
            Translation after the rotation, m.
        """
        return Pose(rotation @ self.origin + translation, rotation @ self.rotation)


def rigid_attachment(pose: Pose, position: np.ndarray) -> np.ndarray:
    """Attachment matrix (6, 6) of a rigid body's coordinates ``[u; θ]`` (body axes) at ``position``."""
    R = pose.rotation
    r = np.asarray(position, dtype=float) - pose.origin
    out = np.zeros((6, 6))
    out[:3, :3] = R
    out[:3, 3:] = -skew(r) @ R
    out[3:, 3:] = R
    return out
