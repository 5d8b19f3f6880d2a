"""A small linear assembler for the built-in cross slide (stand-in for ``chatterlab.mechanics``).

It collects generalized coordinates with their mass, damping and stiffness blocks, scalar links
``k δ²/2`` with ``δ = r q`` (springs and dampers, paper eq. 10 via the potential energy and the
Rayleigh function), and named points, and returns a :class:`~chatterlab.dynamics.Structure`.

Bodies (small motions about the operating pose, world axes x = u, y = v, z = w):

* ``rigid`` — six coordinates ``x, y, z, rx, ry, rz`` of the centre of mass; a point ``P`` of the
  body moves by ``u_P = t + θ × (P − c)``;
* ``axial`` — a screw section: translation along and rotation about a fixed axis ``a``;
* ``rotor`` — a motor rotor: rotation about its axis only (the housing is part of its console);
* ``fe`` — a flexible body meshed with :func:`chatterlab.fe.beam.element_matrices` (six DOFs per
  node); its free-free elastic modes get the modal damping ratio ζ (the paper's Table II):
  ``D = M Φ diag(2 ζ ω_r) Φᵀ M`` with mass-normalised elastic modes Φ.  A point attaches rigidly
  to the nearest node.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
from scipy import linalg

from chatterlab.dynamics import Point, Structure
from chatterlab.errors import ModelError
from chatterlab.fe.beam import element_matrices
from chatterlab.fe.section import Material, Section

__all__ = ["LinearAssembly"]

_RIGID = ("x", "y", "z", "rx", "ry", "rz")
_NODE = ("ux", "uy", "uz", "rx", "ry", "rz")


def _skew(r: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])


class _Body:
    """Coordinates of one body and how its points move: ``point(P)`` → (3, n) translations, (3, n) rotations."""

    def __init__(self, name: str, kind: str, index: np.ndarray, **geometry):
        self.name, self.kind, self.index, self.geometry = name, kind, index, geometry

    def motion(self, position: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
        trans = np.zeros((3, n))
        rot = np.zeros((3, n))
        g = self.geometry
        if self.kind == "rigid":
            trans[:, self.index[:3]] = np.eye(3)
            trans[:, self.index[3:]] = -_skew(position - g["com"])
            rot[:, self.index[3:]] = np.eye(3)
        elif self.kind == "axial":
            trans[:, self.index[0]] = g["axis"]
            rot[:, self.index[1]] = g["axis"]
        elif self.kind == "rotor":
            rot[:, self.index[0]] = g["axis"]
        else:  # fe: rigid attachment to the nearest node
            nodes = g["nodes"]
            k = int(np.argmin(np.linalg.norm(nodes - position, axis=1)))
            cols = self.index[6 * k : 6 * k + 6]
            trans[:, cols[:3]] = np.eye(3)
            trans[:, cols[3:]] = -_skew(position - nodes[k])
            rot[:, cols[3:]] = np.eye(3)
        return trans, rot


class LinearAssembly:
    """Coordinates, links and points of a linear multibody model; :meth:`structure` assembles them."""

    def __init__(self) -> None:
        self._dofs: list[str] = []
        self._blocks: list[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = []
        self._links: list[tuple[np.ndarray, float, float]] = []
        self._bodies: dict[str, _Body] = {}
        self._points: dict[str, tuple[tuple[str, ...], np.ndarray]] = {}

    # ------------------------------------------------------------------ bodies
    def _add(self, name: str, labels: Sequence[str], M, D=None, K=None) -> np.ndarray:
        if name in self._bodies or name == "frame":
            raise ModelError(f"body {name!r}: the name is already used (or reserved for the ground)")
        start = len(self._dofs)
        self._dofs += [f"{name}.{c}" for c in labels]
        index = np.arange(start, len(self._dofs))
        zero = np.zeros((len(labels), len(labels)))
        self._blocks.append((index, np.asarray(M, float), zero if D is None else D, zero if K is None else K))
        return index

    def rigid(self, name: str, *, mass: float, com, inertia) -> None:
        """A rigid body: mass (kg), centre of mass (m), principal inertias about world axes (kg·m²)."""
        M = np.diag([mass] * 3 + list(inertia))
        self._bodies[name] = _Body(name, "rigid", self._add(name, _RIGID, M), com=np.asarray(com, float))

    def axial(self, name: str, *, mass: float, inertia: float, axis) -> None:
        """A shaft section moving along and turning about ``axis``: mass (kg), polar inertia (kg·m²)."""
        a = np.asarray(axis, float) / np.linalg.norm(axis)
        self._bodies[name] = _Body(name, "axial", self._add(name, ("x", "theta"), np.diag([mass, inertia])), axis=a)

    def rotor(self, name: str, *, inertia: float, axis) -> None:
        """A motor rotor turning about ``axis``, inertia kg·m²."""
        a = np.asarray(axis, float) / np.linalg.norm(axis)
        self._bodies[name] = _Body(name, "rotor", self._add(name, ("theta",), np.array([[inertia]])), axis=a)

    def fe_body(
        self,
        name: str,
        *,
        nodes: np.ndarray,
        elements: Sequence[tuple[int, int, Section]],
        material: Material,
        zeta: float,
        mass_scale: float = 1.0,
    ) -> int:
        """A flexible body of beam elements between ``nodes`` (n_nodes, 3); returns its number of elastic modes.

        ``mass_scale`` multiplies the consistent mass (an effective density of ribbed castings with
        attached parts).
        """
        nodes = np.asarray(nodes, float)
        n = 6 * nodes.shape[0]
        K = np.zeros((n, n))
        M = np.zeros((n, n))
        for a, b, section in elements:
            ke, me = element_matrices(nodes[a], nodes[b], section, material)
            rows = np.r_[6 * a : 6 * a + 6, 6 * b : 6 * b + 6]
            K[np.ix_(rows, rows)] += ke
            M[np.ix_(rows, rows)] += mass_scale * me
        omega2, phi = linalg.eigh(K, M)
        # Free-free: six rigid-body modes at (numerically) zero frequency get no damping.
        elastic = omega2 > 1e-6 * omega2[-1]
        phi_e = phi[:, elastic]
        D = M @ phi_e @ np.diag(2.0 * zeta * np.sqrt(omega2[elastic])) @ phi_e.T @ M
        labels = [f"n{k + 1}.{c}" for k in range(nodes.shape[0]) for c in _NODE]
        self._bodies[name] = _Body(name, "fe", self._add(name, labels, M, 0.5 * (D + D.T), K), nodes=nodes)
        return int(np.count_nonzero(elastic))

    # ------------------------------------------------------------------ kinematics
    @property
    def n_dof(self) -> int:
        return len(self._dofs)

    def motion(self, body: str, position) -> tuple[np.ndarray, np.ndarray]:
        """Translation and rotation of the point ``position`` of ``body`` per coordinate, (3, n) each."""
        if body == "frame":
            return np.zeros((3, self.n_dof)), np.zeros((3, self.n_dof))
        try:
            b = self._bodies[body]
        except KeyError:
            raise ModelError(f"unknown body {body!r}; bodies are {sorted(self._bodies)} and 'frame'") from None
        return b.motion(np.asarray(position, float), self.n_dof)

    def coordinate(self, body: str, label: str) -> np.ndarray:
        """Row selecting one coordinate ``"<body>.<label>"``, shape (n,)."""
        row = np.zeros(self.n_dof)
        row[self._dofs.index(f"{body}.{label}")] = 1.0
        return row

    # ------------------------------------------------------------------ links and points
    def link(self, row: np.ndarray, *, k: float, d: float) -> None:
        """A spring ``k`` (N/m or N·m/rad) and damper ``d`` on the deformation ``δ = row · q``."""
        self._links.append((np.asarray(row, float), float(k), float(d)))

    def spring_between(self, body_a: str, body_b: str, position, direction, *, k: float, d: float) -> None:
        """Spring-damper along unit ``direction`` between coincident points of two bodies."""
        n = np.asarray(direction, float) / np.linalg.norm(direction)
        ta, _ = self.motion(body_a, position)
        tb, _ = self.motion(body_b, position)
        self.link(n @ (tb - ta), k=k, d=d)

    def bushing(self, body_a: str, body_b: str, position, *, k: float, k_t: float, d_per_k: float) -> None:
        """Three translational (k, N/m) and three rotational (k_t, N·m/rad) springs along world axes."""
        ta, ra = self.motion(body_a, position)
        tb, rb = self.motion(body_b, position)
        for i in range(3):
            self.link((tb - ta)[i], k=k, d=d_per_k * k)
            self.link((rb - ra)[i], k=k_t, d=d_per_k * k_t)

    def point(self, name: str, body: str, position, directions: Sequence[str] = ("u", "v", "w")) -> None:
        """A named point of ``body``; its directions are the world axes x, y, z."""
        trans, _ = self.motion(body, position)
        self._points[name] = (tuple(directions), trans[: len(directions)])

    # ------------------------------------------------------------------ result
    def structure(self) -> Structure:
        """The assembled M, D, K (paper eq. 22) with DOF labels ``"<body>.<coordinate>"`` and the points."""
        n = self.n_dof
        M, D, K = np.zeros((n, n)), np.zeros((n, n)), np.zeros((n, n))
        for index, m, d, k in self._blocks:
            M[np.ix_(index, index)] += m
            D[np.ix_(index, index)] += d
            K[np.ix_(index, index)] += k
        for short, k, d in self._links:
            # A link's row only spans the coordinates that existed when it was made.
            row = np.zeros(n)
            row[: short.size] = short
            outer = np.outer(row, row)
            K += k * outer
            D += d * outer
        points = {}
        for name, (dirs, short) in self._points.items():
            mat = np.zeros((len(dirs), n))
            mat[:, : short.shape[1]] = short
            points[name] = Point(name, dirs, mat)
        return Structure(M, D, K, tuple(self._dofs), points)

    def body_counts(self) -> Mapping[str, int]:
        """Number of bodies of each kind."""
        out: dict[str, int] = {}
        for b in self._bodies.values():
            out[b.kind] = out.get(b.kind, 0) + 1
        return out
