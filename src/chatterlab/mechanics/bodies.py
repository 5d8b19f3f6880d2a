"""Bodies of a multibody model, linearized about the operating point (paper Ch. IV A).

The paper writes a body's coordinates as ``q_i = [r_i, p_i, q_ei]`` with Euler parameters ``p_i``
for its orientation (finite rotations).  Chatter is a small vibration about a fixed operating
pose (the slide stands at its position, the feed is slow against the vibration), so each body
here carries *small* coordinates about that pose: three translations of a reference point and
three small rotations, plus elastic coordinates for a flexible body.  Linearizing the Euler
parameter form about the pose gives exactly these coordinates to first order: small rotations
commute to first order and the rotation matrix becomes ``I + [θ]×``, so nothing of eq. 10 is
lost in a linear analysis — second-order terms (gyroscopic ``Ṁq̇``, ``∂M/∂q``) vanish at rest.

All positions and directions are given in world coordinates at the operating point; a body's
:class:`~chatterlab.mechanics._kinematics.Pose` chooses its reference point and the axes of its
coordinates.  Body coordinates are labelled ``"<body>.<coordinate>"`` in the assembled model.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from types import MappingProxyType
from typing import Literal

import numpy as np
from scipy import linalg

from chatterlab import _validation as v
from chatterlab.errors import ModelError
from chatterlab.fe import DOF_NAMES, CraigBampton, craig_bampton
from chatterlab.mechanics._kinematics import COMPONENTS, Pose, rigid_attachment, skew, vector3

__all__ = ["FRAME", "Frame", "RigidBody", "FlexibleBody", "RIGID_COORDINATES"]

#: Name of the ground body; it has no coordinates.
FRAME = "frame"

#: Local coordinate names of a rigid body: translations of the reference point and small
#: rotations, both along the body axes of its pose.
RIGID_COORDINATES = ("x", "y", "z", "rx", "ry", "rz")
#: How a flexible body's modal damping ``zeta`` is applied (see :class:`FlexibleBody`).
FlexibleDamping = Literal["fixed_interface", "body_modes"]

_POSITION_TOL = 1e-6  # m: how close a position must be to a flexible body's interface node


def _check_name(name: str, what: str) -> str:
    name = str(name)
    if not name or any(c.isspace() for c in name):
        raise ModelError(f"{what} name {name!r}: expected a non-empty name without spaces")
    return name


@dataclass(frozen=True, eq=False)
class Frame:
    """The ground (the paper's body 1): fixed, no coordinates.

    Parameters
    ----------
    name : str
        Its name, ``"frame"``.
    """

    name: str = FRAME

    @property
    def coordinates(self) -> tuple[str, ...]:
        return ()

    @property
    def mass(self) -> float:
        return 0.0

    def matrices(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        empty = np.zeros((0, 0))
        return empty, empty, empty

    def attachment(self, position, *, components=range(6), where: str = "") -> np.ndarray:
        """A ground point does not move: zeros of shape (6, 0).

        Parameters
        ----------
        position : array_like, shape (3,)
            World position of the point, m.
        components : sequence of int
            Rows of ``[u; θ]`` needed (0–2 translations, 3–5 rotations).
        where : str
            What asks, named in errors.
        """
        return np.zeros((6, 0))

    def moved(self, rotation: np.ndarray, translation: np.ndarray) -> Frame:
        """The ground does not move with the world: itself.

        Parameters
        ----------
        rotation : array_like, shape (3, 3)
            Rotation of the world (orthonormal, det = +1; dimensionless).
        translation : array_like, shape (3,)
            Translation after the rotation, m.
        """
        return self


@dataclass(frozen=True, eq=False)
class RigidBody:
    """A rigid body with six small coordinates (body-axis translations ``x, y, z`` and rotations ``rx, ry, rz``).

    Parameters
    ----------
    name : str
        Body name, unique in the assembly.
    mass : float
        Mass, kg (> 0).
    com : array_like, shape (3,)
        World position of the centre of mass, m.
    inertia : array_like, shape (3, 3)
        Inertia tensor about the centre of mass in world axes, kg·m²: symmetric, positive definite,
        principal moments satisfying the triangle inequalities ``I₁ + I₂ ≥ I₃``.
    pose : Pose, optional
        Reference point and coordinate axes; default the centre of mass and the world axes.

    Notes
    -----
    With ``c = com − origin`` and ``T = diag(R, R)`` the mass matrix in the body's coordinates is
    ``M = Tᵀ [[m I, −m[c]×], [m[c]×, I_c − m[c]×[c]×]] T`` (Huygens–Steiner in matrix form).
    """

    name: str
    mass: float
    com: np.ndarray
    inertia: np.ndarray
    pose: Pose | None = None

    def __post_init__(self) -> None:
        name = _check_name(self.name, "body")
        if name == FRAME:
            raise ModelError(f"body name {FRAME!r} is reserved for the ground")
        mass = v.positive_scalar(self.mass, f"body {name!r} mass", "kg")
        com = vector3(self.com, f"body {name!r} com")
        inertia = v.symmetric(v.square_matrix(self.inertia, f"body {name!r} inertia", 3), f"body {name!r} inertia")
        v.positive_definite(inertia, f"body {name!r} inertia")
        principal = np.linalg.eigvalsh(inertia)
        # A real mass distribution has I_a + I_b >= I_c for its principal moments.
        slack = principal[0] + principal[1] - principal[2]
        if slack < -1e-9 * principal[2]:
            raise ModelError(
                f"body {name!r} inertia: principal moments {principal.tolist()} kg·m² violate the triangle "
                f"inequality I1 + I2 >= I3 (no real body has them)"
            )
        pose = self.pose if self.pose is not None else Pose(com, np.eye(3))
        if not isinstance(pose, Pose):
            raise ModelError(f"body {name!r} pose: expected a Pose, got {type(pose).__name__}")
        object.__setattr__(self, "name", name)
        object.__setattr__(self, "mass", mass)
        object.__setattr__(self, "com", v.as_readonly(com))
        object.__setattr__(self, "inertia", v.as_readonly(inertia))
        object.__setattr__(self, "pose", pose)

    @property
    def coordinates(self) -> tuple[str, ...]:
        return RIGID_COORDINATES

    def matrices(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(M, D, K)`` of the free body in its coordinates, shape (6, 6) each; D = K = 0."""
        assert self.pose is not None  # __post_init__ sets the default pose
        c = self.com - self.pose.origin
        C = skew(c)
        world = np.zeros((6, 6))
        world[:3, :3] = self.mass * np.eye(3)
        world[:3, 3:] = -self.mass * C
        world[3:, :3] = self.mass * C
        world[3:, 3:] = self.inertia - self.mass * C @ C
        T = np.zeros((6, 6))
        T[:3, :3] = T[3:, 3:] = self.pose.rotation
        M = T.T @ world @ T
        return 0.5 * (M + M.T), np.zeros((6, 6)), np.zeros((6, 6))

    def attachment(self, position, *, components=range(6), where: str = "") -> np.ndarray:
        """Displacement ``[u_P; θ_P]`` (world) of the body's point at ``position`` per coordinate, (6, 6).

        Parameters
        ----------
        position : array_like, shape (3,)
            World position of the point, m.
        components : sequence of int
            Rows of ``[u; θ]`` needed (0–2 translations, 3–5 rotations).
        where : str
            What asks, named in errors.
        """
        assert self.pose is not None  # __post_init__ sets the default pose
        return rigid_attachment(self.pose, vector3(position, f"{where or self.name} position"))

    def moved(self, rotation: np.ndarray, translation: np.ndarray) -> RigidBody:
        """The same body after the rigid motion ``x ↦ rotation @ x + translation`` of the world.

        Parameters
        ----------
        rotation : array_like, shape (3, 3)
            Rotation of the world (orthonormal, det = +1; dimensionless).
        translation : array_like, shape (3,)
            Translation after the rotation, m.
        """
        assert self.pose is not None  # __post_init__ sets the default pose
        return replace(
            self,
            com=rotation @ self.com + translation,
            inertia=rotation @ self.inertia @ rotation.T,
            pose=self.pose.moved(rotation, translation),
        )


@dataclass(frozen=True, eq=False)
class FlexibleBody:
    """A flexible body reduced by Craig–Bampton: interface DOFs and fixed-interface modes as coordinates.

    Parameters
    ----------
    name : str
        Body name, unique in the assembly.
    reduction : chatterlab.fe.CraigBampton
        The reduced model: ``M``, ``K`` (n_red × n_red); the first ``n_static`` coordinates are the
        physical interface DOFs ``reduction.interface_dofs`` (FE axes), the last ``n_dynamic`` the
        fixed-interface modal coordinates.
    zeta : float or array_like
        Modal damping ratio (the paper's Table II ``b_ri``, a fraction: 0.10 for 10 %): one value,
        or one per fixed-interface mode (``damping="fixed_interface"``, shape (n_dynamic,)) or per
        elastic body mode (``damping="body_modes"``, shape (n_reduced − n_rigid,)).
    pose : Pose, optional
        Placement of the FE model's coordinate system in the world (default: coincident).
    nodes : mapping of int to array_like (3,)
        Coordinates of (at least) the interface nodes in the FE model's axes, m — required (the
        reduction does not carry them; :meth:`from_model` takes them from the FE model).
    damping : {"fixed_interface", "body_modes"}
        Which modes the ratios damp (see Notes).

    Notes
    -----
    ``damping="fixed_interface"`` (default): ``D = diag(0, …, 0, 2 ζ_k ω_k)`` on the modal block
    (the fixed-interface modes are mass-normalised and the modal block of ``M`` is ``I``; see
    :meth:`chatterlab.fe.CraigBampton.damping`); the static (interface) block is left undamped.
    A mode dominated by interface DOFs — e.g. the bending of a cantilever whose tip is an
    interface node — then gets almost no damping of its own.

    ``damping="body_modes"``: the ratios damp the modes of the free reduced body, as multibody
    codes do after orthonormalizing the Craig–Bampton basis: with ``K φ_k = ω_k² M φ_k``,
    ``φ_kᵀ M φ_k = 1``, ``D = Σ_k 2 ζ_k ω_k (M φ_k)(M φ_k)ᵀ`` over the elastic modes
    (ω_k > 1e-6·ω_max); rigid-body motions stay undamped.

    Either way, the damping of the joints between bodies comes from their connectors.  Connectors,
    joints and markers attach at interface nodes only; there the node's FE DOFs, rotated into world
    axes, are the point's displacement.  Coordinates are labelled ``n<node>.<ux…rz>`` and ``mode<k>``.
    """

    name: str
    reduction: CraigBampton
    zeta: float | np.ndarray = 0.0
    pose: Pose = field(default_factory=Pose)
    nodes: Mapping[int, np.ndarray] | None = None
    damping: FlexibleDamping = "fixed_interface"

    def __post_init__(self) -> None:
        name = _check_name(self.name, "body")
        if name == FRAME:
            raise ModelError(f"body name {FRAME!r} is reserved for the ground")
        red = self.reduction
        if not isinstance(red, CraigBampton):
            raise ModelError(
                f"body {name!r} reduction: expected a chatterlab.fe.CraigBampton, got {type(red).__name__}"
            )
        if self.damping not in ("fixed_interface", "body_modes"):
            raise ModelError(f"body {name!r} damping: expected 'fixed_interface' or 'body_modes', got {self.damping!r}")
        n_damped = red.n_dynamic if self.damping == "fixed_interface" else self._body_modes(red)[0].size
        raw = v.finite_array(self.zeta, f"body {name!r} zeta")
        if raw.ndim > 1 or raw.size not in (1, n_damped):
            raise ModelError(
                f"body {name!r} zeta: expected one ratio or {n_damped} (one per {self.damping.replace('_', '-')} mode), "
                f"got {raw.size}"
            )
        zeta = np.broadcast_to(raw.reshape(-1), (n_damped,)).astype(float)
        if np.any(zeta < 0):
            raise ModelError(f"body {name!r} zeta: modal damping ratios must be >= 0, got {zeta.tolist()}")
        if self.nodes is None:
            raise ModelError(
                f"body {name!r} nodes: the interface node coordinates are required (FE axes, m); "
                "FlexibleBody.from_model takes them from the FE model"
            )
        nodes = {}
        for node in red.interface_nodes:
            if node not in self.nodes:
                raise ModelError(f"body {name!r} nodes: no coordinates for interface node {node}")
            nodes[int(node)] = v.as_readonly(vector3(self.nodes[node], f"body {name!r} nodes[{node}]"))
        if not isinstance(self.pose, Pose):
            raise ModelError(f"body {name!r} pose: expected a Pose, got {type(self.pose).__name__}")
        object.__setattr__(self, "name", name)
        object.__setattr__(self, "zeta", v.as_readonly(zeta))
        object.__setattr__(self, "nodes", MappingProxyType(nodes))

    @classmethod
    def from_model(
        cls,
        name: str,
        model,
        interface_nodes,
        n_modes: int,
        *,
        zeta=0.0,
        pose: Pose | None = None,
        damping: FlexibleDamping = "fixed_interface",
    ):
        """Reduce the FE ``model`` (:class:`chatterlab.fe.FEModel`) by Craig–Bampton and make it a body.

        Parameters
        ----------
        name : str
            Name of the body.
        model : FEModel
            The FE model of the body, in its own axes.
        interface_nodes : sequence of int
            Nodes kept physically (where joints and connectors attach).
        n_modes : int
            Number of fixed-interface normal modes kept.
        zeta : float or array_like
            Damping ratios (fraction of critical) of those modes or of the body modes.
        pose : Pose, optional
            Placement of the body's axes in the world; default: the world axes.
        damping : {"fixed_interface", "body_modes"}
            Which modes ``zeta`` damps.
        """
        reduction = craig_bampton(model, interface_nodes, n_modes)
        return cls(name, reduction, zeta, pose if pose is not None else Pose(), dict(model.nodes), damping)

    @staticmethod
    def _body_modes(reduction) -> tuple[np.ndarray, np.ndarray]:
        """Elastic modes of the free reduced body: ``ω`` (n_el,) rad/s and mass-normalised ``φ`` (n_red, n_el)."""
        omega2, phi = linalg.eigh(np.asarray(reduction.K), np.asarray(reduction.M))
        omega = np.sqrt(np.clip(omega2, 0.0, None))
        elastic = omega > 1e-6 * max(float(omega[-1]), np.finfo(float).tiny)
        return omega[elastic], phi[:, elastic]

    @property
    def coordinates(self) -> tuple[str, ...]:
        static = tuple(f"n{node}.{DOF_NAMES[dof]}" for node, dof in self.reduction.interface_dofs)
        return static + tuple(f"mode{k + 1}" for k in range(self.reduction.n_dynamic))

    @property
    def mass(self) -> float:
        """Translational mass, kg: ``eᵀ M e`` for a rigid translation ``e`` along the FE x axis.

        The static modes reproduce rigid-body motion exactly, so ``e`` is 1 on the interface ``ux``
        DOFs and 0 elsewhere (0 if the interface carries no ``ux``).
        """
        e = np.array(
            [1.0 if dof == 1 else 0.0 for _, dof in self.reduction.interface_dofs] + [0.0] * self.reduction.n_dynamic
        )
        return float(e @ np.asarray(self.reduction.M) @ e)

    def matrices(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(M, D, K)`` in the body's coordinates (n_red × n_red), modal damping on the modal block."""
        red = self.reduction
        M, K = np.asarray(red.M, dtype=float), np.asarray(red.K, dtype=float)
        if self.damping == "fixed_interface":
            return M, red.damping(self.zeta), K
        omega, phi = self._body_modes(red)
        Mphi = M @ phi
        D = (Mphi * (2.0 * self.zeta * omega)) @ Mphi.T
        return M, 0.5 * (D + D.T), K

    def node_position(self, node: int) -> np.ndarray:
        """World position of interface node ``node`` at the operating point, m.

        Parameters
        ----------
        node : int
            Id of an interface node.
        """
        assert self.nodes is not None  # __post_init__ requires the nodes
        return self.pose.origin + self.pose.rotation @ self.nodes[int(node)]

    def attachment(self, position, *, components=range(6), where: str = "") -> np.ndarray:
        """Displacement ``[u_P; θ_P]`` (world) at the interface node located at ``position``, (6, n_red).

        Raises ModelError when no interface node lies within 1 µm of ``position`` or when the node
        lacks a DOF among the requested ``components`` (0–2 translations, 3–5 rotations).

        Parameters
        ----------
        position : array_like, shape (3,)
            World position of the point, m.
        components : sequence of int
            Rows of ``[u; θ]`` needed (0–2 translations, 3–5 rotations).
        where : str
            What asks, named in errors.
        """
        what = where or f"body {self.name!r}"
        pos = vector3(position, f"{what} position")
        assert self.nodes is not None  # __post_init__ requires the nodes
        nodes = list(self.nodes)
        dist = [float(np.linalg.norm(self.node_position(n) - pos)) for n in nodes]
        k = int(np.argmin(dist))
        if dist[k] > _POSITION_TOL:
            raise ModelError(
                f"{what}: position {pos.tolist()} m is not at an interface node of flexible body {self.name!r}; "
                f"the nearest is node {nodes[k]} at {self.node_position(nodes[k]).tolist()} ({dist[k]:.3g} m away)"
            )
        node = nodes[k]
        local = np.zeros((6, len(self.coordinates)))
        for col, (n, dof) in enumerate(self.reduction.interface_dofs):
            if n == node:
                local[dof - 1, col] = 1.0
        missing = [c for c in components if not np.any(local[c])]
        if missing:
            raise ModelError(
                f"{what}: interface node {node} of flexible body {self.name!r} has no DOF(s) "
                f"{[COMPONENTS[c] for c in missing]} needed here"
            )
        R = self.pose.rotation
        return np.vstack([R @ local[:3], R @ local[3:]])

    def moved(self, rotation: np.ndarray, translation: np.ndarray) -> FlexibleBody:
        """The same body after the rigid motion ``x ↦ rotation @ x + translation`` of the world.

        Parameters
        ----------
        rotation : array_like, shape (3, 3)
            Rotation of the world (orthonormal, det = +1; dimensionless).
        translation : array_like, shape (3,)
            Translation after the rotation, m.
        """
        return replace(self, pose=self.pose.moved(rotation, translation))
