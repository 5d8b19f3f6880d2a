"""The assembly of bodies, connectors, joints and machine elements, and its linearization.

Coordinates ``q`` (dimension ``r``) are the bodies' coordinates stacked in body order, labelled
``"<body>.<coordinate>"``.  The assembly builds the matrices of eq. 12:

* ``M`` block-diagonal from the bodies, ``D`` and ``K`` from flexible bodies and connectors
  (``Σ Wᵀ k W``, see :mod:`.connectors`);
* ``J`` (``s × r``) from the joints (eq. 13).

:meth:`Assembly.linearize` eliminates the constraints by the null-space basis ``N`` of
:mod:`._constraints` (``q = N q_r``; ``M_r = Nᵀ M N``, ``D_r = Nᵀ D N``, ``K_r = Nᵀ K N``) and
returns a :class:`~chatterlab.dynamics.Structure` of ``i = r − s`` DOFs whose points
(:class:`Marker`) map ``q_r`` to world displacements, ``P_r = P N``.  :meth:`Assembly.equations`
returns eq. 12 itself for the time domain.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from types import MappingProxyType

import numpy as np
import scipy.sparse as sp

from chatterlab import _validation as v
from chatterlab._threads import small_blas
from chatterlab.dynamics import Point, Structure, modes
from chatterlab.errors import ModelError
from chatterlab.mechanics._geometry import Geometry, geometry
from chatterlab.mechanics._kinematics import vector3
from chatterlab.mechanics.bodies import FRAME, FlexibleBody, Frame, RigidBody
from chatterlab.mechanics.connectors import Bushing, SpringDamper, TorsionSpring
from chatterlab.mechanics.joints import Joint

__all__ = ["Marker", "Assembly", "Equations", "AssemblySummary", "ElementMatrices"]


@dataclass(frozen=True, eq=False)
class Marker:
    """A named point of a body whose displacement is an output (and force an input), e.g. the tool.

    Parameters
    ----------
    body : str
        The body the point moves with.
    position : array_like, shape (3,)
        World position, m.
    directions : tuple of str
        Labels of the point's directions, default ``("u", "v", "w")``.
    axes : array_like, shape (n_directions, 3), optional
        Rows are the world unit vectors of the directions, dimensionless (default: world x, y, z).
    """

    body: str
    position: np.ndarray
    directions: tuple[str, ...] = ("u", "v", "w")
    axes: np.ndarray | None = None

    def __post_init__(self) -> None:
        dirs = tuple(str(d) for d in self.directions)
        axes = np.eye(3)[: len(dirs)] if self.axes is None else v.finite_array(self.axes, "marker axes", ndim=2)
        if axes.shape != (len(dirs), 3):
            raise ModelError(
                f"marker on {self.body!r} axes: expected shape ({len(dirs)}, 3), one row per direction, got {axes.shape}"
            )
        norms = np.linalg.norm(axes, axis=1)
        if np.any(norms == 0):
            raise ModelError(f"marker on {self.body!r} axes: a direction vector is zero")
        object.__setattr__(self, "body", str(self.body))
        object.__setattr__(self, "position", v.as_readonly(vector3(self.position, f"marker on {self.body!r} position")))
        object.__setattr__(self, "directions", dirs)
        object.__setattr__(self, "axes", v.as_readonly(axes / norms[:, None]))


@dataclass(frozen=True, eq=False)
class Equations:
    """Eq. 12 at the operating point: ``[[M, −Jᵀ], [J, 0]] [q̈; λ] = [p₁ − D q̇ − K q; p₂]``.

    Attributes
    ----------
    M, D, K : ndarray or scipy.sparse.csr_array, shape (r, r)
        Mass, damping and stiffness of the unconstrained coordinates, in their SI units (kg, N·s/m,
        N/m for translations; kg·m², N·m·s/rad, N·m/rad for rotations); sparse for a large assembly
        (:meth:`Assembly.equations`).
    J : ndarray, shape (s, r)
        Constraint Jacobian (eq. 13), all rows including redundant ones; read-only, as the point maps
        (shared by the assemblies of one geometry, :mod:`chatterlab.mechanics._geometry`).
    coordinates : tuple of str
        Labels of ``q``.
    constraints : tuple of str
        Labels ``"<joint>.<row>"`` of the rows of ``J``.
    redundant : tuple of str
        Labels of redundant rows (left out when the system is solved).
    points : mapping of str to ndarray (n_directions, r)
        Displacement of each marker per coordinate; a force ``F`` at a marker is ``Q = Pᵀ F``.
    point_directions : mapping of str to tuple of str
        Direction labels of each marker (the rows of ``points[name]``).

    Notes
    -----
    About a fixed operating pose with constant linear constraints, eq. 14 reduces to
    ``p₁ = Q`` (``Ṁ = 0``, ``∂M/∂q = 0`` at first order; gravity ``f^g`` is balanced by the static
    preload that defines the operating point) and ``p₂ = 0`` (``J`` constant, no explicit time).
    """

    M: np.ndarray | sp.csr_array
    D: np.ndarray | sp.csr_array
    K: np.ndarray | sp.csr_array
    J: np.ndarray
    coordinates: tuple[str, ...]
    constraints: tuple[str, ...]
    redundant: tuple[str, ...]
    points: Mapping[str, np.ndarray]
    point_directions: Mapping[str, tuple[str, ...]]

    def generalized_force(self, forces: Mapping[str, float]) -> np.ndarray:
        """``Q`` (r,) of point forces given by channel, e.g. ``{"tool.u": 50.0}`` (N).

        Parameters
        ----------
        forces : mapping of str to float
            Force per channel ``"point.direction"``, N.
        """
        Q = np.zeros(len(self.coordinates))
        for channel, value in forces.items():
            name, _, direction = channel.partition(".")
            if name not in self.points:
                raise ModelError(f"force channel {channel!r}: unknown point {name!r}; points are {sorted(self.points)}")
            marker_dirs = self.point_directions[name]
            if direction not in marker_dirs:
                raise ModelError(
                    f"force channel {channel!r}: unknown direction {direction!r}; expected {list(marker_dirs)}"
                )
            Q += self.points[name][marker_dirs.index(direction)] * float(value)
        return Q

    def p1(self, Q: np.ndarray) -> np.ndarray:
        """``p₁`` of eq. 14 at the operating point: the applied generalized force ``Q`` (r,).

        Parameters
        ----------
        Q : ndarray, shape (r,)
            Applied generalized force, in the coordinates' SI units (N, N·m).
        """
        return np.asarray(Q, dtype=float)

    def p2(self) -> np.ndarray:
        """``p₂`` of eq. 14 for constant linear constraints: zeros (s,)."""
        return np.zeros(self.J.shape[0])

    def accelerations(self, q, qd, Q) -> tuple[np.ndarray, np.ndarray]:
        """Solve eq. 12 for ``q̈`` (r,) and the multipliers ``λ`` (s,) (zero on redundant rows).

        Parameters
        ----------
        q, qd : array_like, shape (r,)
            Coordinates and their velocities, in their SI units (m, rad; m/s, rad/s).
        Q : array_like, shape (r,)
            Applied generalized force (N, N·m).
        """
        r = len(self.coordinates)
        keep = [k for k, label in enumerate(self.constraints) if label not in set(self.redundant)]
        Jk = self.J[keep]
        M = np.asarray(self.M.toarray() if isinstance(self.M, sp.csr_array) else self.M)  # the DAE is solved dense
        A = np.block([[M, -Jk.T], [Jk, np.zeros((len(keep), len(keep)))]])
        rhs = np.concatenate([self.p1(Q) - self.D @ np.asarray(qd) - self.K @ np.asarray(q), self.p2()[keep]])
        sol = np.linalg.solve(A, rhs)
        lam = np.zeros(self.J.shape[0])
        lam[keep] = sol[r:]
        return sol[:r], lam


@dataclass(frozen=True, eq=False)
class AssemblySummary:
    """What an assembly contains: bodies, elements, coordinates, constraints, mass, lowest modes.

    Parameters
    ----------
    bodies : tuple of (str, str, int)
        Name, kind (``"rigid"``, ``"flexible"``) and number of coordinates of each body.
    reductions : tuple of (str, str)
        Each flexible body and what its Craig–Bampton basis kept.
    elements : tuple of (str, str)
        Name and kind of each machine element.
    n_connectors, n_joints : int
        Numbers of connectors and joints (those of the elements included).
    n_coordinates : int
        Coordinates r before the constraints.
    n_constraints : int
        Constraint rows s (of J).
    redundant : tuple of str
        Labels of the redundant constraint rows.
    n_dof : int
        Independent DOFs i = r − rank J.
    total_mass : float
        Mass of all bodies, kg.
    lowest_freq_hz : tuple of float
        Lowest natural frequencies of the linearized assembly, Hz.
    n_rigid_body : int
        Number of rigid-body (zero-frequency) modes.
    """

    bodies: tuple[tuple[str, str, int], ...]  # (name, kind, n_coordinates)
    reductions: tuple[tuple[str, str], ...]  # (flexible body, what its Craig–Bampton basis kept)
    elements: tuple[tuple[str, str], ...]  # (name, kind)
    n_connectors: int
    n_joints: int
    n_coordinates: int  # r
    n_constraints: int  # rows of J
    redundant: tuple[str, ...]
    n_dof: int  # i = r - (independent constraints)
    total_mass: float  # kg
    lowest_freq_hz: tuple[float, ...]
    n_rigid_body: int

    def to_dict(self) -> dict:
        return {
            "bodies": [{"name": n, "kind": k, "coordinates": c} for n, k, c in self.bodies],
            "reductions": {n: text for n, text in self.reductions},
            "elements": [{"name": n, "kind": k} for n, k in self.elements],
            "connectors": self.n_connectors,
            "joints": self.n_joints,
            "coordinates": self.n_coordinates,
            "constraints": self.n_constraints,
            "redundant_constraints": list(self.redundant),
            "dof": self.n_dof,
            "total_mass_kg": self.total_mass,
            "lowest_freq_hz": list(self.lowest_freq_hz),
            "rigid_body_roots": self.n_rigid_body,
        }

    def format(self) -> str:
        """A plain-text report, one fact per line."""
        lines = [f"bodies: {len(self.bodies)}"]
        kept = dict(self.reductions)
        for n, k, c in self.bodies:
            lines.append(f"  {n:<24s} {k:<9s} {c:4d} coordinates")
            if n in kept:
                lines.append(f"    {kept[n]}")
        lines.append(f"elements: {len(self.elements)}")
        lines += [f"  {n:<24s} {k}" for n, k in self.elements]
        lines.append(f"connectors: {self.n_connectors}, joints: {self.n_joints}")
        independent = self.n_constraints - len(self.redundant)
        lines.append(
            f"coordinates r = {self.n_coordinates}, constraint rows {self.n_constraints} "
            f"({len(self.redundant)} redundant), independent s = {independent}, "
            f"DOF i = r - s = {self.n_dof}"
        )
        lines.append("redundant constraints: " + (", ".join(self.redundant) if self.redundant else "none"))
        lines.append(f"total mass: {self.total_mass:.6g} kg")
        lines.append("lowest natural frequencies [Hz]: " + ", ".join(f"{f:.4g}" for f in self.lowest_freq_hz))
        lines.append(f"rigid-body (zero) roots: {self.n_rigid_body}")
        return "\n".join(lines)


@dataclass(frozen=True, eq=False)
class ElementMatrices:
    """One body's or connector's share of the linearized ``M``, ``D``, ``K`` (see :meth:`Assembly.element_matrices`).

    Parameters
    ----------
    name : str
        The body or connector name (a machine element's parts are ``"<element>.<part>"``).
    kind : str
        ``"rigid body"``, ``"flexible body"`` or the connector class (``"SpringDamper"``, ``"Bushing"``…).
    element : str or None
        The machine element (:class:`BallScrew`, :class:`DovetailSlide`) the part belongs to, if any.
    dofs : tuple of str
        Labels of the rows and columns (the DOFs of :meth:`Assembly.linearize`).
    M, D, K : ndarray, shape (n_dof, n_dof)
        Its mass (kg), damping (N·s/m) and stiffness (N/m) in the DOFs of :meth:`Assembly.linearize`.
    """

    name: str
    kind: str
    element: str | None
    dofs: tuple[str, ...]
    M: np.ndarray
    D: np.ndarray
    K: np.ndarray


Body = RigidBody | FlexibleBody | Frame
_Connector = SpringDamper | TorsionSpring | Bushing


#: Above this many unconstrained coordinates an assembly keeps M, D, K and the constraint basis N
#: sparse (``scipy.sparse``) through the elimination, and its Structure is sparse (the band-limited
#: path then takes its modes); at or below it, dense — the numbers of every small model unchanged.
SPARSE_MIN_COORDINATES = 1000


def _congruence(N: sp.csr_array, A):
    """``Nᵀ A N`` (i × i) for a sparse basis ``N`` (r × i) and a symmetric ``A`` (r × r): dense for a
    dense ``A``, CSR for a sparse one."""
    if sp.issparse(A):
        return sp.csr_array(N.T @ (A @ N))
    AN = (N.T @ A).T  # = A N, as A is symmetric
    return np.asarray(N.T @ AN)


@dataclass(frozen=True, eq=False)
class Assembly:
    """A multibody model: bodies joined by connectors and joints, with machine elements and markers.

    Parameters
    ----------
    bodies : sequence of RigidBody or FlexibleBody
        The bodies (the ground ``"frame"`` is implicit).
    connectors : sequence
        :class:`SpringDamper`, :class:`Damper`, :class:`TorsionSpring`, :class:`Bushing`.
    joints : sequence of Joint
        Constraints (:class:`Rigid`, :class:`Prismatic`, :class:`Revolute`, :class:`Cylindrical`,
        :class:`Screw`).
    points : mapping of str to Marker
        Named points, e.g. ``{"tool": Marker("slide", (0, 0, 0.1))}``.
    elements : sequence
        Machine elements (:class:`BallScrew`, :class:`DovetailSlide`); each contributes its own
        bodies, connectors and joints, named ``"<element>.<part>"``.
    keep : sequence of str
        Coordinates to keep as DOFs of the linearized model where the joints allow a choice (e.g. a
        rotor angle a drive acts on); the ball screws' ``"<name>.rotor.rz"`` are added automatically.
    """

    bodies: Sequence[Body]
    connectors: Sequence = ()
    joints: Sequence[Joint] = ()
    points: Mapping[str, Marker] = field(default_factory=dict)
    elements: Sequence = ()
    keep: Sequence[str] = ()
    # Derived in __post_init__: every body (the frame and the elements' parts included), by name,
    # every connector and joint, each body's first column in q, and the labels of q.
    _all_bodies: tuple[Body, ...] = field(init=False, repr=False)
    _by_name: Mapping[str, Body] = field(init=False, repr=False)
    _all_connectors: tuple[_Connector, ...] = field(init=False, repr=False)
    _all_joints: tuple[Joint, ...] = field(init=False, repr=False)
    _offsets: Mapping[str, int] = field(init=False, repr=False)
    _labels: tuple[str, ...] = field(init=False, repr=False)
    _geometry_found: list = field(init=False, repr=False)  # [Geometry] once asked for (:meth:`_geometry`)

    def __post_init__(self) -> None:
        object.__setattr__(self, "bodies", tuple(self.bodies))
        object.__setattr__(self, "connectors", tuple(self.connectors))
        object.__setattr__(self, "joints", tuple(self.joints))
        object.__setattr__(self, "elements", tuple(self.elements))
        object.__setattr__(self, "points", MappingProxyType(dict(self.points)))
        bodies, connectors, joints = list(self.bodies), list(self.connectors), list(self.joints)
        for element in self.elements:
            b, c, j = element.parts()
            bodies += b
            connectors += c
            joints += j
        by_name: dict[str, Body] = {FRAME: Frame()}
        for body in bodies:
            if not isinstance(body, (RigidBody, FlexibleBody)):
                raise ModelError(f"bodies: expected RigidBody or FlexibleBody, got {type(body).__name__}")
            if body.name in by_name:
                raise ModelError(f"body {body.name!r}: the name is used twice (the ground is {FRAME!r})")
            by_name[body.name] = body
        for kind, items in (("connector", connectors), ("joint", joints)):
            names = [item.name for item in items]
            dup = sorted({n for n in names if names.count(n) > 1})
            if dup:
                raise ModelError(f"{kind} names must be unique, repeated: {dup}")
            for item in items:
                for side in ("body_a", "body_b"):
                    if getattr(item, side) not in by_name:
                        raise ModelError(
                            f"{kind} {item.name!r} {side}: unknown body {getattr(item, side)!r}; "
                            f"bodies are {sorted(by_name)}"
                        )
        for name, marker in self.points.items():
            if not isinstance(marker, Marker):
                raise ModelError(f"points[{name!r}]: expected a Marker, got {type(marker).__name__}")
            if marker.body not in by_name or marker.body == FRAME:
                raise ModelError(
                    f"point {name!r}: on unknown body {marker.body!r}; a point must move with one of "
                    f"{sorted(set(by_name) - {FRAME})}"
                )
        offsets, labels, start = {}, [], 0
        for body in by_name.values():
            offsets[body.name] = start
            labels += [f"{body.name}.{c}" for c in body.coordinates]
            start += len(body.coordinates)
        object.__setattr__(self, "_all_bodies", tuple(by_name.values()))
        object.__setattr__(self, "_by_name", MappingProxyType(by_name))
        object.__setattr__(self, "_all_connectors", tuple(connectors))
        object.__setattr__(self, "_all_joints", tuple(joints))
        object.__setattr__(self, "_offsets", MappingProxyType(offsets))
        object.__setattr__(self, "_labels", tuple(labels))
        keep = list(dict.fromkeys([str(k) for k in self.keep] + [k for e in self.elements for k in e.keep]))
        unknown = [k for k in keep if k not in set(labels)]
        if unknown:
            raise ModelError(f"keep: unknown coordinate(s) {unknown}; coordinates are '<body>.<coordinate>'")
        object.__setattr__(self, "keep", tuple(keep))
        object.__setattr__(self, "_geometry_found", [])

    # ------------------------------------------------------------------ assembly
    @property
    def coordinates(self) -> tuple[str, ...]:
        """Labels of the unconstrained coordinates ``q`` (length r)."""
        return self._labels

    def _attach(self, body: str, position, components, where: str) -> np.ndarray:
        b = self._by_name[body]
        local = b.attachment(position, components=components, where=where)
        out = np.zeros((6, len(self._labels)))
        start = self._offsets[body]
        out[:, start : start + local.shape[1]] = local
        return out

    def _geometry(self) -> Geometry:
        """``J``, the connector maps ``W``, the point maps and ``N`` of this geometry (:mod:`._geometry`)."""
        if not self._geometry_found:
            self._geometry_found.append(geometry(self, self._attach))
        return self._geometry_found[0]

    def _marker_matrix(self, marker: Marker) -> np.ndarray:
        return marker.axes @ self._attach(marker.body, marker.position, (0, 1, 2), f"marker on {marker.body!r}")[:3]

    def equations(self, *, sparse: bool | None = None) -> Equations:
        """The unconstrained matrices, the Jacobian and the point maps of eq. 12.

        Parameters
        ----------
        sparse : bool, optional
            ``M``, ``D``, ``K`` as ``scipy.sparse.csr_array`` (True) or dense (False); default: sparse
            above :data:`SPARSE_MIN_COORDINATES` coordinates.  ``J`` and the point maps are dense
            (a few rows each).
        """
        r = len(self._labels)
        if sparse is None:
            sparse = r > SPARSE_MIN_COORDINATES
        M: np.ndarray | sp.csr_array
        D: np.ndarray | sp.csr_array
        K: np.ndarray | sp.csr_array
        if sparse:  # the bodies' coordinates are consecutive blocks of q, in body order
            parts = [body.matrices() for body in self._all_bodies if body.coordinates]
            M, D, K = (sp.csr_array(sp.block_diag([p[k] for p in parts], format="csr")) for k in range(3))
        else:
            M, D, K = np.zeros((r, r)), np.zeros((r, r)), np.zeros((r, r))
            for body in self._all_bodies:
                s = slice(self._offsets[body.name], self._offsets[body.name] + len(body.coordinates))
                Mb, Db, Kb = body.matrices()
                M[s, s] += Mb
                D[s, s] += Db
                K[s, s] += Kb
        geo = self._geometry()
        if geo.W is not None:
            # One sparse product for all connectors: W stacks their deformation maps (kept per geometry).
            values = [connector.values() for connector in self._all_connectors]
            K_c = geo.connector_sum([k for k, _ in values])
            D_c = geo.connector_sum([d for _, d in values])
            K, D = (K + K_c, D + D_c) if sparse else (K + K_c.toarray(), D + D_c.toarray())
        labels = geo.constraints
        eq = Equations(
            0.5 * (M + M.T),
            0.5 * (D + D.T),
            0.5 * (K + K.T),
            geo.J,
            self._labels,
            labels,
            tuple(labels[k] for k in geo.redundant),
            MappingProxyType(dict(geo.points)),
            MappingProxyType({n: m.directions for n, m in self.points.items()}),
        )
        return eq

    def parts(self) -> tuple[tuple[Body, ...], tuple[_Connector, ...], tuple[Joint, ...]]:
        """Every body (the frame first), connector and joint, the machine elements' parts included."""
        return self._all_bodies, self._all_connectors, self._all_joints

    def body_columns(self, name: str) -> slice:
        """The columns of ``q`` (:attr:`coordinates`) that belong to body ``name``.

        Parameters
        ----------
        name : str
            A body of :meth:`parts`.
        """
        if name not in self._by_name:
            raise ModelError(f"unknown body {name!r}; bodies are {sorted(self._by_name)}")
        start = self._offsets[name]
        return slice(start, start + len(self._by_name[name].coordinates))

    def connector_terms(self) -> tuple[tuple[np.ndarray, np.ndarray, np.ndarray], ...]:
        """``(W, k, d)`` of every connector of :meth:`parts` in the coordinates ``q``: it adds
        ``Wᵀ k W`` to K and ``Wᵀ d W`` to D (``W`` of shape (n_rows, r))."""
        maps = self._geometry().connector_maps
        return tuple((W, *connector.values()) for W, connector in zip(maps, self._all_connectors))

    def basis(self) -> tuple[np.ndarray, tuple[str, ...]]:
        """The null-space basis ``N`` (r × i) of the joints, ``q = N q_r``, and the DOF labels of ``q_r``,
        as :meth:`linearize` uses them (``N`` has an identity row for each of those coordinates;
        computed once per geometry, read-only)."""
        with small_blas(len(self._labels)):
            elim = self._geometry().elimination(self._dependency_preference(), sparse=False)
        return elim.N, tuple(self._labels[k] for k in elim.independent)

    def joint_rows(self, joint: Joint) -> tuple[np.ndarray, tuple[str, ...]]:
        """The constraint rows (m, r) and labels of ``joint`` in this assembly's coordinates (eq. 13).

        Parameters
        ----------
        joint : Joint
            A joint between bodies of the assembly (e.g. one of :meth:`parts` with a changed lead).
        """
        return joint.rows(self._attach)

    def _dependency_preference(self) -> list[int]:
        """Coordinates in the order they should be eliminated: second bodies of joints first."""
        order: list[str] = []
        for side in ("body_b", "body_a"):
            for joint in self._all_joints:
                name = getattr(joint, side)
                if name not in order:
                    order.append(name)
        order += [b.name for b in self._all_bodies if b.name not in order]
        prefs: list[int] = []
        for name in order:
            start = self._offsets[name]
            prefs += list(range(start, start + len(self._by_name[name].coordinates)))
        kept = {self._labels.index(k) for k in self.keep}
        return [p for p in prefs if p not in kept] + [p for p in prefs if p in kept]

    def linearize(self) -> Structure:
        """The constrained model as a Structure of ``i = r − s`` DOFs with the markers as points."""
        with small_blas(len(self._labels)):  # SVD, QR and solves of the constraint Jacobian
            return self._reduce(self.equations())

    def _reduce(self, eq: Equations) -> Structure:
        sparse = sp.issparse(eq.M)
        elim = self._geometry().elimination(self._dependency_preference(), sparse=sparse)
        N = sp.csr_array(elim.N)  # identity rows for the kept coordinates: very sparse
        dofs = tuple(self._labels[k] for k in elim.independent)
        lost = [k for k in self.keep if k not in dofs]
        if lost:
            warnings.warn(
                f"assembly: coordinate(s) {lost} asked to be kept are fixed or determined by the joints; "
                "they are not DOFs of the linearized model",
                stacklevel=2,
            )
        if not dofs:
            raise ModelError("assembly: the joints leave no degree of freedom (everything is fixed to the frame)")
        Mr, Dr, Kr = (_congruence(N, A) for A in (eq.M, eq.D, eq.K))
        diag = Mr.diagonal() if sparse else np.diag(Mr)
        if np.min(diag) <= 1e-15 * np.max(diag):
            k = int(np.argmin(diag))
            raise ModelError(
                f"assembly: DOF {dofs[k]!r} has no inertia after the joints were applied "
                f"(mass matrix entry {diag[k]:.3g}); give that body mass/inertia or constrain the coordinate"
            )
        points = {
            name: Point(name, marker.directions, (N.T @ eq.points[name].T).T) for name, marker in self.points.items()
        }
        return Structure(Mr, Dr, Kr, dofs, points)

    def element_matrices(self) -> tuple[ElementMatrices, ...]:
        """Each body's and connector's ``Nᵀ M_e N``, ``Nᵀ D_e N``, ``Nᵀ K_e N``: they sum to :meth:`linearize`'s.

        Joints are ideal constraints (no stiffness, no work) and have no share.  For energy splits
        such as ``¼ q̂ᴴ K_e q̂`` per element (:mod:`chatterlab.why`).
        """
        with small_blas(len(self._labels)):
            elim = self._geometry().elimination(self._dependency_preference(), sparse=False)
        N, dofs = sp.csr_array(elim.N), tuple(self._labels[k] for k in elim.independent)
        r = len(self._labels)
        owner = {part.name: e.name for e in self.elements for group in e.parts() for part in group}
        out = []
        for body in self._all_bodies:
            if not body.coordinates:
                continue  # the frame
            start = self._offsets[body.name]
            s = slice(start, start + len(body.coordinates))
            full = [np.zeros((r, r)) for _ in range(3)]
            for target, local in zip(full, body.matrices()):
                target[s, s] = 0.5 * (local + local.T)
            kind = "flexible body" if isinstance(body, FlexibleBody) else "rigid body"
            out.append(ElementMatrices(body.name, kind, owner.get(body.name), dofs, *(_congruence(N, A) for A in full)))
        for connector, (W, k, d) in zip(self._all_connectors, self.connector_terms()):
            K_e, D_e = W.T @ k @ W, W.T @ d @ W
            reduced = [_congruence(N, A) for A in (np.zeros((r, r)), 0.5 * (D_e + D_e.T), 0.5 * (K_e + K_e.T))]
            out.append(
                ElementMatrices(connector.name, type(connector).__name__, owner.get(connector.name), dofs, *reduced)
            )
        return tuple(out)

    # ------------------------------------------------------------------ reporting
    def total_mass(self) -> float:
        """Sum of the body masses, kg."""
        return float(sum(b.mass for b in self._all_bodies))

    def summary(self, *, n_modes: int = 6) -> AssemblySummary:
        """Bodies, elements, DOFs, constraints (redundant ones named), mass and the lowest modes.

        Parameters
        ----------
        n_modes : int
            Number of lowest natural frequencies reported.
        """
        eq = self.equations()
        structure = self._reduce(eq)
        m = modes(structure)
        kinds = {RigidBody: "rigid", FlexibleBody: "flexible"}
        return AssemblySummary(
            bodies=tuple((b.name, kinds[type(b)], len(b.coordinates)) for b in self._all_bodies if b.name != FRAME),
            reductions=tuple(
                (b.name, f"{b.reduction.describe()}; damping {b.damping}")
                for b in self._all_bodies
                if isinstance(b, FlexibleBody)
            ),
            elements=tuple((e.name, type(e).__name__) for e in self.elements),
            n_connectors=len(self._all_connectors),
            n_joints=len(self._all_joints),
            n_coordinates=len(self._labels),
            n_constraints=eq.J.shape[0],
            redundant=eq.redundant,
            n_dof=structure.n_dof,
            total_mass=self.total_mass(),
            lowest_freq_hz=tuple(float(f) for f in m.freq_hz[:n_modes]),
            n_rigid_body=m.n_rigid_body,
        )

    def moved(self, rotation, translation=(0.0, 0.0, 0.0)) -> Assembly:
        """The same machine after the rigid motion ``x ↦ rotation @ x + translation`` of the world.

        Parameters
        ----------
        rotation : array_like, shape (3, 3)
            Rotation of the world (orthonormal, det = +1; dimensionless).
        translation : array_like, shape (3,)
            Translation after the rotation, m.
        """
        R = v.square_matrix(rotation, "rotation", 3)
        if not np.allclose(R.T @ R, np.eye(3), atol=1e-9) or np.linalg.det(R) < 0:
            raise ModelError("rotation: expected an orthonormal matrix with determinant +1")
        t = vector3(translation, "translation")
        return Assembly(
            bodies=[b.moved(R, t) for b in self.bodies],
            connectors=[c.moved(R, t) for c in self.connectors],
            joints=[j.moved(R, t) for j in self.joints],
            points={n: replace(m, position=R @ m.position + t, axes=m.axes @ R.T) for n, m in self.points.items()},
            elements=[e.moved(R, t) for e in self.elements],
            keep=[k for k in self.keep if k not in {k2 for e in self.elements for k2 in e.keep}],
        )
