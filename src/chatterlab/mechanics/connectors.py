"""Connectors: linear flexible links between points of two bodies (paper Ch. V, Table I).

Each connector measures a small relative deformation ``δ = S (a_B(P) − a_A(P))`` from the
attachment matrices ``a`` of its two bodies at its position(s) (see :mod:`._kinematics`), with
``S`` selecting directions (rows of unit vectors on the translations or rotations).  It adds
``Wᵀ k W`` to the stiffness and ``Wᵀ d W`` to the damping matrix of the assembly, ``W = S (a_B − a_A)``
(the potential energy ½ δᵀkδ and Rayleigh function ½ δ̇ᵀdδ̇ of eq. 10).

Damping is given directly or proportional to stiffness, ``d = d_per_k · k``; the paper uses
``d_per_k = 2.5e-6 s`` for longitudinal and ``2.5e-3 s`` for torsional stiffness
(:data:`PAPER_D_PER_K_AXIAL`, :data:`PAPER_D_PER_K_TORSION`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import Field, dataclass, replace
from typing import Any, ClassVar, Self

import numpy as np

from chatterlab import _validation as v
from chatterlab.errors import ModelError
from chatterlab.mechanics._kinematics import unit_vector, vector3

__all__ = [
    "PAPER_D_PER_K_AXIAL",
    "PAPER_D_PER_K_TORSION",
    "SpringDamper",
    "TorsionSpring",
    "Damper",
    "Bushing",
    "Attach",
]

#: Stiffness-proportional damping of longitudinal elements in the paper, s (d = 2.5e-6·k).
PAPER_D_PER_K_AXIAL = 2.5e-6
#: Stiffness-proportional damping of torsional elements in the paper, s (d_t = 2.5e-3·k_t).
PAPER_D_PER_K_TORSION = 2.5e-3

#: ``attach(body, position, components, where) -> (6, n_coordinates)`` global attachment matrix.
Attach = Callable[[str, np.ndarray, tuple[int, ...], str], np.ndarray]


def _damping(k: float, d, d_per_k, what: str) -> float:
    if d is not None and d_per_k is not None:
        raise ModelError(f"{what}: give the damping d or d_per_k (d = d_per_k·k), not both")
    if d_per_k is not None:
        return k * v.nonnegative_scalar(d_per_k, f"{what} d_per_k", "s")
    return 0.0 if d is None else v.nonnegative_scalar(d, f"{what} d")


def _bodies(a: str, b: str, what: str) -> tuple[str, str]:
    a, b = str(a), str(b)
    if a == b:
        raise ModelError(f"{what}: body_a and body_b are both {a!r}; a link joins two different bodies")
    return a, b


class _TwoPointLink:
    """Common part: names, bodies, the position on each body and the deformation map W.

    A plain mixin (not a dataclass) so that each connector dataclass keeps its own field order;
    the annotations declare the fields every subclass defines (each subclass is a dataclass, so
    :func:`dataclasses.replace` applies).
    """

    __dataclass_fields__: ClassVar[dict[str, Field[Any]]]

    name: str
    body_a: str
    body_b: str
    position: np.ndarray
    position_b: np.ndarray | None

    def _relative(self, attach: Attach, components: tuple[int, ...]) -> np.ndarray:
        what = f"connector {self.name!r}"
        pos_b = self.position if self.position_b is None else self.position_b
        a = attach(self.body_a, self.position, components, f"{what} body_a")
        b = attach(self.body_b, pos_b, components, f"{what} body_b")
        return b - a

    def _init_common(self) -> None:
        if not str(self.name):
            raise ModelError("connector name: expected a non-empty name")
        a, b = _bodies(self.body_a, self.body_b, f"connector {self.name!r}")
        object.__setattr__(self, "body_a", a)
        object.__setattr__(self, "body_b", b)
        object.__setattr__(self, "position", vector3(self.position, f"connector {self.name!r} position"))
        if self.position_b is not None:
            object.__setattr__(self, "position_b", vector3(self.position_b, f"connector {self.name!r} position_b"))

    def moved(self, rotation: np.ndarray, translation: np.ndarray) -> Self:
        """The connector after the rigid motion ``x ↦ rotation @ x + translation`` of the world."""
        changes = {"position": rotation @ self.position + translation}
        if self.position_b is not None:
            changes["position_b"] = rotation @ self.position_b + translation
        for attr in ("direction", "axis"):
            if hasattr(self, attr):
                changes[attr] = rotation @ getattr(self, attr)
        if hasattr(self, "axes"):
            changes["axes"] = self.axes @ rotation.T
        return replace(self, **changes)


class _ScalarLink(_TwoPointLink):
    """A one-component link (spring/damper along a direction or about an axis): ``k``, ``d``."""

    k: float
    d: float | None
    d_per_k: float | None

    def _init_scalar_link(self, vector: str, k_unit: str) -> None:
        """Validate a one-component link: its unit ``vector`` field, ``k`` (``k_unit``) and damping."""
        self._init_common()
        what = f"connector {self.name!r}"
        object.__setattr__(self, vector, unit_vector(getattr(self, vector), f"{what} {vector}"))
        k = v.nonnegative_scalar(self.k, f"{what} k", k_unit)
        object.__setattr__(self, "k", k)
        object.__setattr__(self, "d", _damping(k, self.d, self.d_per_k, what))
        object.__setattr__(self, "d_per_k", None)

    def values(self) -> tuple[np.ndarray, np.ndarray]:
        """``(k, d)`` as 1×1 matrices: stiffness (N/m or N·m/rad) and damping (N·s/m or N·m·s/rad)."""
        return np.array([[self.k]]), np.array([[self.d]])

    def _scalar_terms(self, W: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return (W[None, :], *self.values())


@dataclass(frozen=True, eq=False)
class SpringDamper(_ScalarLink):
    """Linear spring and viscous damper along a direction, between two body points.

    Parameters
    ----------
    name, body_a, body_b : str
        Connector name and the two bodies (``"frame"`` for the ground).
    position : array_like, shape (3,)
        World position of the attachment on ``body_a`` (and on ``body_b`` unless ``position_b``), m.
    direction : array_like, shape (3,)
        Direction of the spring in world axes, dimensionless (normalised).
    k : float
        Stiffness, N/m (>= 0).
    d, d_per_k : float, optional
        Damping N·s/m, or stiffness-proportional damping in s (``d = d_per_k·k``); default 0.
    position_b : array_like, shape (3,), optional
        World position of the attachment on ``body_b``, m.
    """

    name: str
    body_a: str
    body_b: str
    position: np.ndarray
    direction: np.ndarray
    k: float
    d: float | None = None
    d_per_k: float | None = None
    position_b: np.ndarray | None = None

    def __post_init__(self) -> None:
        self._init_scalar_link("direction", "N/m")

    def terms(self, attach: Attach) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(W, k, d)``: deformation map (1, n) and 1×1 stiffness and damping.

        Parameters
        ----------
        attach : callable
            ``attach(body, position, components, where)`` → the attachment matrix of a body's point
            in the assembly's coordinates.
        """
        return self._scalar_terms(self.direction @ self._relative(attach, (0, 1, 2))[:3])


@dataclass(frozen=True, eq=False)
class Damper(SpringDamper):
    """Pure viscous damper along a direction (e.g. an oil film of a guideway): ``k = 0``.

    Parameters as :class:`SpringDamper` with ``d`` in N·s/m required and ``k`` fixed at 0.
    """

    k: float = 0.0

    def __post_init__(self) -> None:
        if self.d is None:
            raise ModelError(f"connector {self.name!r}: a Damper needs its damping d, N·s/m")
        if float(self.k) != 0.0:
            raise ModelError(f"connector {self.name!r}: a Damper has no stiffness (k = 0), use SpringDamper")
        super().__post_init__()


@dataclass(frozen=True, eq=False)
class TorsionSpring(_ScalarLink):
    """Torsional spring and damper about an axis (e.g. a coupling), between two bodies.

    Parameters
    ----------
    name, body_a, body_b, position, position_b : as :class:`SpringDamper`
    axis : array_like, shape (3,)
        Axis of the twist in world axes, dimensionless (normalised).
    k : float
        Torsional stiffness, N·m/rad (>= 0).
    d, d_per_k : float, optional
        Damping N·m·s/rad, or ``d = d_per_k·k`` with ``d_per_k`` in s.
    """

    name: str
    body_a: str
    body_b: str
    position: np.ndarray
    axis: np.ndarray
    k: float
    d: float | None = None
    d_per_k: float | None = None
    position_b: np.ndarray | None = None

    def __post_init__(self) -> None:
        self._init_scalar_link("axis", "N·m/rad")

    def terms(self, attach: Attach) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(W, k, d)``: relative twist map (1, n) and 1×1 stiffness and damping.

        Parameters
        ----------
        attach : callable
            ``attach(body, position, components, where)`` → the attachment matrix of a body's point
            in the assembly's coordinates.
        """
        return self._scalar_terms(self.axis @ self._relative(attach, (3, 4, 5))[3:])


@dataclass(frozen=True, eq=False)
class Bushing(_TwoPointLink):
    """A 6×6 linear bushing: ``[F; T] = K [Δu; Δθ] + D [Δu̇; Δθ̇]`` in the bushing axes.

    Parameters
    ----------
    name, body_a, body_b, position, position_b : as :class:`SpringDamper`
    K, D : array_like, shape (6, 6)
        Stiffness and damping in the order (ux, uy, uz, rx, ry, rz) of the bushing axes: N/m,
        N/rad, N·m/rad (and ·s for D); symmetric positive semi-definite.
    axes : array_like, shape (3, 3), optional
        Rows are the bushing's x, y, z axes in world coordinates, dimensionless (default the world
        axes).
    """

    name: str
    body_a: str
    body_b: str
    position: np.ndarray
    K: np.ndarray
    D: np.ndarray | None = None
    axes: np.ndarray | None = None
    position_b: np.ndarray | None = None

    def __post_init__(self) -> None:
        self._init_common()
        what = f"connector {self.name!r}"
        K = v.symmetric(v.square_matrix(self.K, f"{what} K", 6), f"{what} K")
        v.positive_semidefinite(K, f"{what} K")
        D = np.zeros((6, 6)) if self.D is None else v.symmetric(v.square_matrix(self.D, f"{what} D", 6), f"{what} D")
        v.positive_semidefinite(D, f"{what} D")
        axes = np.eye(3) if self.axes is None else v.square_matrix(self.axes, f"{what} axes", 3)
        if not np.allclose(axes @ axes.T, np.eye(3), atol=1e-9):
            raise ModelError(f"{what} axes: expected orthonormal rows (the bushing's x, y, z axes in world)")
        object.__setattr__(self, "K", v.as_readonly(K))
        object.__setattr__(self, "D", v.as_readonly(D))
        object.__setattr__(self, "axes", v.as_readonly(axes))

    def terms(self, attach: Attach) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(W, K, D)``: relative motion in bushing axes (6, n) and the 6×6 matrices.

        Parameters
        ----------
        attach : callable
            ``attach(body, position, components, where)`` → the attachment matrix of a body's point
            in the assembly's coordinates.
        """
        rel = self._relative(attach, tuple(int(i) for i in np.flatnonzero(np.any(self.K + self.D, axis=0))))
        S = np.zeros((6, 6))
        S[:3, :3] = S[3:, 3:] = self.axes
        return (S @ rel, *self.values())

    def values(self) -> tuple[np.ndarray, np.ndarray]:
        """``(K, D)``, 6×6 each, in the bushing axes (N/m, N/rad, N·m/rad; and ·s for D)."""
        return np.asarray(self.K), np.asarray(self.D)
