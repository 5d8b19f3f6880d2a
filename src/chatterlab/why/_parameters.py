"""Every element parameter of a machine, with the derivative of its dynamic stiffness.

A machine's structure is ``M q'' + D q' + K q = f`` in the reduced DOFs ``q_r`` of
:meth:`chatterlab.mechanics.Assembly.linearize` (``q = N q_r``), or a modal / matrix structure
(``N = I``).  Two kinds of parameter:

* **linear** — the unreduced matrices are linear in p: a connector's ``k`` and ``d`` (``Wᵀ k W``),
  a bushing's diagonal stiffness and damping entries in its axes, a rigid body's mass and inertia
  (``M`` is linear in each, the other held), a flexible body's mass, damping and stiffness matrices
  (as scale factors, the others held), a modal DOF's ``m``, ``c``, ``k`` (or the whole M, D, K of a
  matrix structure, as scale factors).  Their derivative is the element's own contribution per unit
  p, ``dZ/dp = W_eᵀ (dK_e + jω dD_e − ω² dM_e) W_e`` — *analytic*, and the changed machine is the
  old matrices plus ``Δp · Nᵀ dZ N``, exact.
* **rebuilt** — the matrices depend on p otherwise: a screw joint's lead (it changes the null-space
  basis ``N``), the feed-drive constants (``couple`` builds the closed-loop A from them) and any
  value of the machine's model data (``Machine.with_value``).  Their derivative is a central
  difference of the state-space *matrices* (relative step 1e-5; not of lobes), the changed machine
  a rebuild.  The rebuilt machines are kept per base machine (:func:`rebuilt`), so sensitivities
  of two cuts of one machine (the cross slide's grooving and turning) share their rebuilds.

The cutting coefficient C0 is a parameter too (``b_lim ∝ 1/C0``: ∂ln b/∂ln C0 = −1 exactly).
"""

from __future__ import annotations

import threading
import weakref
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from chatterlab.drive import FeedDrive, couple
from chatterlab.dynamics import StateSpace, Structure
from chatterlab.errors import ModelError
from chatterlab.machine import Machine
from chatterlab.mechanics import Assembly, Bushing, FlexibleBody, Frame, RigidBody, Screw
from chatterlab.paths import get_path
from chatterlab.process import OrthogonalCut
from chatterlab.why._point import ChatterPoint, OrientedStateSpace

__all__ = ["MatrixTerm", "Parameter", "ModelContext", "same_cut"]

#: Relative step of the central differences of the matrices.
DIFFERENCE_STEP = 1e-5

_BUSHING_AXES = ("x", "y", "z", "rx", "ry", "rz")
_BUSHING_UNITS = {"K": ("N/m",) * 3 + ("N·m/rad",) * 3, "D": ("N·s/m",) * 3 + ("N·m·s/rad",) * 3}


@dataclass(frozen=True, eq=False)
class MatrixTerm:
    """``d(M, D, K)/dp = Wᵀ (dM, dD, dK) W`` in the unreduced coordinates; W (n_rows, r), blocks (n_rows, n_rows)."""

    W: np.ndarray
    dM: np.ndarray | None = None
    dD: np.ndarray | None = None
    dK: np.ndarray | None = None

    def dz(self, omega: float) -> np.ndarray:
        """``dK + jω dD − ω² dM`` of the block, (n_rows, n_rows) complex."""
        n = self.W.shape[0]
        out = np.zeros((n, n), dtype=complex)
        if self.dK is not None:
            out += self.dK
        if self.dD is not None:
            out += 1j * omega * self.dD
        if self.dM is not None:
            out -= omega**2 * self.dM
        return out


@dataclass(frozen=True, eq=False)
class Parameter:
    """An element parameter: name, element, kind, unit, value and how it enters the model."""

    name: str
    element: str
    kind: str
    unit: str
    value: float
    term: MatrixTerm | None = None  # linear parameters
    rebuild: Callable[[float], tuple[Structure | StateSpace, OrthogonalCut]] | None = None
    is_c0: bool = False
    constraint: Screw | None = None  # a screw lead: analytic through the constraint rows
    #: How :func:`chatterlab.why.what_if` changes it: ("joint", joint), ("drive", name, modify(drive, x)), ("data",)
    change: tuple = ()

    @property
    def method(self) -> str:
        if self.is_c0:
            return "exact (C0)"
        return "analytic" if self.term is not None or self.constraint is not None else "matrix difference"


class ModelContext:
    """A machine as it is analysed: its structure, drives, cut and the basis ``N`` to the unreduced q.

    Parameters
    ----------
    machine : Machine
    cut : OrthogonalCut or MillingCut
        The cut; a milling cut's context holds no drives and no C0 (:mod:`chatterlab.why.milling`).
    with_drive : bool
        Couple the machine's feed drives (when it has any).
    """

    def __init__(
        self,
        machine: Machine,
        cut,
        *,
        with_drive: bool,
        drives: tuple[FeedDrive, ...] | None = None,
        assembly: Assembly | None = None,
    ) -> None:
        self.machine = machine
        self.cut = cut
        self.point = machine.point
        self.drives: tuple[FeedDrive, ...] = (tuple(machine.drives) if drives is None else drives) if with_drive else ()
        structure = machine.structure if self.drives else machine.system(with_drive=False)
        if not isinstance(structure, Structure):
            raise ModelError(f"machine: expected a Structure without drives, got {type(structure).__name__}")
        self.structure: Structure = structure
        self.assembly = machine.assembly if isinstance(machine.assembly, Assembly) else None
        if assembly is not None:  # a changed assembly (e.g. a screw lead): its own linearisation
            self.structure = self.restricted(assembly.linearize())
            self.assembly = assembly
        self.equations = None
        if self.assembly is not None:
            self.equations = self.assembly.equations()
            N, labels = self.assembly.basis()
            self.N_full = np.asarray(N)
            coordinates = {c: k for k, c in enumerate(self.assembly.coordinates)}
            kept = {coordinates[label] for label in labels}
            self.dependent = np.array([k for k in range(len(coordinates)) if k not in kept], dtype=int)
            index = {label: k for k, label in enumerate(labels)}
            missing = [d for d in structure.dofs if d not in index]
            if missing:
                raise ModelError(f"machine: DOFs {missing[:3]} of its structure are not DOFs of its assembly")
            self.columns = [index[d] for d in self.structure.dofs]
            self.N = np.asarray(N)[:, self.columns]
        else:
            self.N = np.eye(structure.n_dof)

    def system(self, structure: Structure | None = None, drives: tuple[FeedDrive, ...] | None = None):
        """The analysed system: ``structure`` (default the machine's) coupled with ``drives``."""
        structure = self.structure if structure is None else structure
        drives = self.drives if drives is None else drives
        return couple(structure, drives) if drives else structure

    def oriented(self, system=None) -> OrientedStateSpace:
        return OrientedStateSpace.of(self.system() if system is None else system, self.cut, self.point)

    # ------------------------------------------------------------------ derivatives of G_y
    def displacements(self, point: ChatterPoint) -> tuple[np.ndarray, np.ndarray]:
        """Right and left displacement fields in the reduced DOFs: ``dG_y = −q_lᵀ dZ_r q`` for a structural dZ_r.

        With state ``[q, q', …]`` the acceleration rows of A and b are ``M⁻¹(…)``, and at the resolvent
        they sum to ``−ω² q``, so ``u dA x + u db = −(M⁻¹ u_acc)ᵀ dZ q`` for any change of M, D, K.
        The unreduced fields are ``N q`` and ``N q_l``.
        """
        n = self.structure.n_dof
        return point.x[:n], np.linalg.solve(self.structure.M, point.u[n : 2 * n])

    def dgy_linear(self, term: MatrixTerm, omega: float, q: np.ndarray, ql: np.ndarray) -> complex:
        """``∂G_y/∂p`` at fixed ω of a linear parameter (see :meth:`displacements`), m/N per unit p."""
        return complex(-((term.W @ ql) @ term.dz(omega) @ (term.W @ q)))

    def dgy_constraint(self, joint: Screw, omega: float, q_r: np.ndarray, ql_r: np.ndarray) -> complex:
        """``∂G_y/∂lead`` of a screw joint at fixed ω, m/N per m, without re-linearising.

        The lead enters only the joint's rows of J (linearly).  The basis keeps its kept coordinates,
        so ``J dN = −dJ N`` with zero rows of ``dN`` there, and G_y = lᵀN H Nᵀr (H the reduced
        compliance; drives acting on and reading kept coordinates — a rotor with its encoder, not a
        linear scale, for which the lead is rebuilt instead) gives
        ``dG = (l − Z q_l)ᵀ dN q_r + (dN q_l,r)ᵀ (r − Z q)`` with the unreduced ``Z = K + jωD − ω²M``,
        ``r = Pᵀf`` and ``l = factor·Pᵀn`` — the constraint reactions working on the change of the
        admissible motions.
        """
        assert self.assembly is not None and self.equations is not None and joint.lead is not None
        eq = self.equations
        lead = float(joint.lead)
        h = DIFFERENCE_STEP * abs(lead)  # the rows are linear in the lead: exact
        plus, labels = self.assembly.joint_rows(replace(joint, lead=lead + h))
        minus, _ = self.assembly.joint_rows(replace(joint, lead=lead - h))
        rows = [eq.constraints.index(label) for label in labels]
        dJ_N = np.zeros((eq.J.shape[0], self.N_full.shape[1]))
        dJ_N[rows] = ((plus - minus) / (2 * h)) @ self.N_full
        dN = np.zeros_like(self.N_full)
        dN[self.dependent] = np.linalg.lstsq(eq.J[:, self.dependent], -dJ_N, rcond=None)[0]
        dN = dN[:, self.columns]
        q, ql = self.N @ q_r, self.N @ ql_r
        directions = eq.point_directions[self.point]
        P = eq.points[self.point][[directions.index(d) for d in self.cut.directions]]
        r_vec = P.T @ self.cut.force
        l_vec = self.cut.factor * (P.T @ self.cut.normal)
        Z = eq.K + 1j * omega * eq.D - omega**2 * eq.M
        return complex((l_vec - Z @ ql) @ (dN @ q_r) + (dN @ ql_r) @ (r_vec - Z @ q))

    def matrix_difference(self, parameter: Parameter, base: OrientedStateSpace) -> OrientedStateSpace:
        """``d(A, b, c, d)/dp`` of the oriented state space by central differences of the matrices."""
        assert parameter.rebuild is not None
        h = DIFFERENCE_STEP * (abs(parameter.value) if parameter.value != 0 else 1.0)
        plus, minus = (self.oriented_of(parameter.rebuild(parameter.value + s)) for s in (h, -h))
        if plus.A.shape != base.A.shape or minus.A.shape != base.A.shape:
            raise ModelError(f"{parameter.name}: the model changes its number of states when the value changes")
        return OrientedStateSpace(
            (plus.A - minus.A) / (2 * h),
            (plus.b - minus.b) / (2 * h),
            (plus.c - minus.c) / (2 * h),
            (plus.d - minus.d) / (2 * h),
        )

    @staticmethod
    def dgy_rebuilt(difference: OrientedStateSpace, point: ChatterPoint) -> complex:
        """``∂G_y/∂p`` at fixed ω from :meth:`matrix_difference`: ``u dA x + u db + dc x + dd``."""
        return complex(point.u @ (difference.A @ point.x + difference.b) + difference.c @ point.x + difference.d)

    def oriented_of(self, built: tuple[Structure | StateSpace, OrthogonalCut]) -> OrientedStateSpace:
        system, cut = built
        return OrientedStateSpace.of(system, cut, self.point)

    # ------------------------------------------------------------------ changed models
    def with_linear(self, term: MatrixTerm, delta: float) -> Structure:
        """The structure after ``p → p + delta`` of a linear parameter (exact)."""
        WN = term.W @ self.N
        s = self.structure
        change = [
            np.zeros_like(s.M) if blk is None else delta * (WN.T @ blk @ WN) for blk in (term.dM, term.dD, term.dK)
        ]
        return Structure(s.M + change[0], s.D + change[1], s.K + change[2], s.dofs, dict(s.points))

    def restricted(self, structure: Structure) -> Structure:
        """``structure`` with the DOFs of the analysed structure only (e.g. the rotors held)."""
        if structure.dofs == self.structure.dofs:
            return structure
        index = {d: k for k, d in enumerate(structure.dofs)}
        keep = [index[d] for d in self.structure.dofs]
        ix = np.ix_(keep, keep)
        points = {name: type(p)(name, p.directions, p.matrix[:, keep]) for name, p in structure.points.items()}
        return Structure(structure.M[ix], structure.D[ix], structure.K[ix], self.structure.dofs, points)

    # ------------------------------------------------------------------ enumeration
    def parameters(self, paths=()) -> list[Parameter]:
        """Every element parameter (module docstring), C0, then the model-data values at ``paths``."""
        out = self.element_parameters()
        out.append(Parameter("cut.c0", "cut", "cutting coefficient", "N/m²", self.cut.c0, is_c0=True))
        return out + self.data_parameters(paths)

    def data_parameters(self, paths) -> list[Parameter]:
        """The model-data values at ``paths`` (rebuilt), without the element parameters."""
        return [self._data_parameter(path) for path in paths]

    def element_parameters(self) -> list[Parameter]:
        """The structure's (or assembly's) and the drives' parameters, without the cut's: any cut uses them."""
        out: list[Parameter] = []
        if self.assembly is not None:
            out += self._assembly_parameters(self.assembly)
        else:
            out += self._structure_parameters(self.structure)
        for drive in self.drives:
            out += self._drive_parameters(drive)
        return out

    def _structure_parameters(self, s: Structure) -> list[Parameter]:
        n = s.n_dof
        diagonal = all(np.count_nonzero(A - np.diag(np.diag(A))) == 0 for A in (s.M, s.D, s.K))
        out = []
        if diagonal:
            for i, dof in enumerate(s.dofs):
                W = np.eye(n)[i : i + 1]
                one = np.ones((1, 1))
                for key, kind, unit, value, term in (
                    ("m", "mass", "kg", s.M[i, i], MatrixTerm(W, dM=one)),
                    ("c", "damping", "N·s/m", s.D[i, i], MatrixTerm(W, dD=one)),
                    ("k", "stiffness", "N/m", s.K[i, i], MatrixTerm(W, dK=one)),
                ):
                    if value != 0:
                        out.append(Parameter(f"{dof}.{key}", dof, kind, unit, float(value), term))
            return out
        eye = np.eye(n)
        for key, kind, matrix in (("M", "mass", s.M), ("D", "damping", s.D), ("K", "stiffness", s.K)):
            if np.any(matrix):
                term = MatrixTerm(eye, **{f"d{key}": np.asarray(matrix)})
                out.append(Parameter(f"structure.{key}", "structure", kind, "-", 1.0, term))
        return out

    def _assembly_parameters(self, asm: Assembly) -> list[Parameter]:
        bodies, connectors, joints = asm.parts()
        r = len(asm.coordinates)
        out: list[Parameter] = []
        for body in bodies:
            if isinstance(body, Frame):
                continue
            cols = asm.body_columns(body.name)
            W = np.eye(r)[cols]
            element = body.name.split(".")[0]
            if isinstance(body, RigidBody):
                rigid: RigidBody = body

                def with_mass(m: float, b: RigidBody = rigid) -> np.ndarray:
                    return replace(b, mass=m).matrices()[0]

                def with_inertia(x: float, b: RigidBody = rigid) -> np.ndarray:
                    return replace(b, inertia=b.inertia * x).matrices()[0]

                unit_mass = _difference(with_mass, body.mass)
                # The inertia tensor scaled as a whole; its parameter value is the mean principal moment.
                scale = float(np.trace(body.inertia) / 3.0)
                unit_inertia = _difference(with_inertia, 1.0)
                out.append(
                    Parameter(f"{body.name}.mass", element, "mass", "kg", body.mass, MatrixTerm(W, dM=unit_mass))
                )
                out.append(
                    Parameter(
                        f"{body.name}.inertia",
                        element,
                        "inertia",
                        "kg·m²",
                        scale,
                        MatrixTerm(W, dM=unit_inertia / scale),
                    )
                )
            elif isinstance(body, FlexibleBody):
                Mb, Db, Kb = body.matrices()
                for key, kind, blk in (("M", "mass", Mb), ("D", "damping", Db), ("K", "stiffness", Kb)):
                    if np.any(blk):
                        term = MatrixTerm(W, **{f"d{key}": np.asarray(blk)})
                        out.append(Parameter(f"{body.name}.{key}", element, kind, "-", 1.0, term))
        for connector, (W, k, d) in zip(connectors, asm.connector_terms()):
            element = connector.name.split(".")[0]
            if isinstance(connector, Bushing):
                for key, matrix in (("K", k), ("D", d)):
                    kind = "stiffness" if key == "K" else "damping"
                    for i in np.flatnonzero(np.diag(matrix)):
                        blk = np.zeros((6, 6))
                        blk[i, i] = 1.0
                        out.append(
                            Parameter(
                                f"{connector.name}.{key}.{_BUSHING_AXES[i]}",
                                element,
                                kind,
                                _BUSHING_UNITS[key][i],
                                float(matrix[i, i]),
                                MatrixTerm(W, **{f"d{key}": blk}),
                            )
                        )
                continue
            torsion = getattr(connector, "axis", None) is not None
            one = np.ones((1, 1))
            for key, kind, value, term, unit in (
                ("k", "stiffness", float(k[0, 0]), MatrixTerm(W, dK=one), "N·m/rad" if torsion else "N/m"),
                ("d", "damping", float(d[0, 0]), MatrixTerm(W, dD=one), "N·m·s/rad" if torsion else "N·s/m"),
            ):
                if value != 0:
                    out.append(Parameter(f"{connector.name}.{key}", element, kind, unit, value, term))
        for joint in joints:
            if isinstance(joint, Screw):
                assert joint.lead is not None  # Screw.__post_init__ requires it

                def rebuild(lead: float, j: Screw = joint):
                    return self._with_joint(replace(j, lead=lead))

                out.append(
                    Parameter(
                        f"{joint.name}.lead",
                        joint.name.split(".")[0],
                        "screw lead",
                        "m",
                        float(joint.lead),
                        rebuild=rebuild,
                        change=("joint", joint),
                        # A linear scale reads a point whose map P N changes with the lead: rebuild then.
                        constraint=None if any(d.position_channel for d in self.drives) else joint,
                    )
                )
        return out

    def with_joints(self, changed: dict) -> Assembly:
        """The assembly with the joints of ``changed`` (name → joint) replaced, the elements' parts flattened."""
        assert self.assembly is not None
        bodies, connectors, joints = self.assembly.parts()
        return Assembly(
            [b for b in bodies if not isinstance(b, Frame)],
            connectors,
            [changed.get(j.name, j) for j in joints],
            self.assembly.points,
            keep=self.assembly.keep,
        )

    def _with_joint(self, joint) -> tuple[Structure | StateSpace, OrthogonalCut]:
        return self.system(self.restricted(self.with_joints({joint.name: joint}).linearize())), self.cut

    def _drive_parameters(self, drive: FeedDrive) -> list[Parameter]:
        element = f"drive.{drive.name}"

        def parameter(name: str, kind: str, unit: str, value: float, modify) -> Parameter:
            def rebuild(x):
                return self.system(
                    drives=tuple(modify(d, x) if d.name == drive.name else d for d in self.drives)
                ), self.cut

            return Parameter(
                f"{element}.{name}",
                element,
                kind,
                unit,
                float(value),
                rebuild=rebuild,
                change=("drive", drive.name, modify),
            )

        out = [
            parameter(
                f"motor.{key}",
                "motor",
                unit,
                getattr(drive.motor, key),
                lambda d, x, key=key: replace(d, motor=replace(d.motor, **{key: x})),
            )
            for key, unit in (("R_s", "Ω"), ("L_s", "H"), ("K_E", "V·s/rad"), ("K_T", "N·m/A"))
        ]
        for loop, controller in drive.cascade.controllers().items():
            for key in ("K", "T_i", "T_d"):
                if controller is None or not hasattr(controller, key):
                    continue

                def modify(d, x, loop=loop, key=key):
                    changed = replace(d.cascade.controllers()[loop], **{key: x})
                    return replace(d, cascade=replace(d.cascade, **{loop: changed}))

                unit = "s" if key != "K" else _GAIN_UNITS[loop]
                out.append(parameter(f"{loop}.{key}", "drive gain", unit, getattr(controller, key), modify))
        out.append(parameter("lead_m", "screw lead", "m", drive.lead_m, lambda d, x: replace(d, lead_m=x)))
        return out

    def _data_parameter(self, path: str) -> Parameter:
        if self.machine.builder is None:
            raise ModelError(f"{path}: this machine was not built from model-file data; name an element parameter")
        value = float(get_path(self.machine.data, path))
        with_drive = bool(self.drives)

        def rebuild(x):
            changed = rebuilt(self.machine, path, x)
            return changed.system(with_drive=with_drive), same_cut(self.machine, changed, self.cut)

        return Parameter(
            path, path.split(".")[0], "model value", "model-file unit", value, rebuild=rebuild, change=("data",)
        )


#: Units of the proportional gains of the cascade's loops (the paper's Table IV).
_GAIN_UNITS = {"current": "V/A", "speed": "A·s/rad", "position": "1/s"}


#: Machines rebuilt with one value of their data changed, per base machine while it lives:
#: ``machine → {(path, value as hex): machine.with_value(path, value)}`` (:func:`rebuilt`).
_REBUILT: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
_REBUILT_LOCK = threading.Lock()


def rebuilt(machine: Machine, path: str, value: float) -> Machine:
    """``machine.with_value(path, value)``, built once per machine, path and value (then kept).

    A machine is frozen and its builder deterministic, so the kept machine is the one a new rebuild
    would give; the entries go with ``machine`` (a weak key), and a rebuilt machine holds no
    reference to it.
    """
    key = (path, float(value).hex())  # exact: -0.0 and 0.0 apart
    with _REBUILT_LOCK:
        kept = _REBUILT.setdefault(machine, {})
        if key in kept:
            return kept[key]
    changed = machine.with_value(path, value)
    with _REBUILT_LOCK:
        return kept.setdefault(key, changed)


def same_cut(before: Machine, after: Machine, cut: OrthogonalCut) -> OrthogonalCut:
    """The cut of the rebuilt machine ``after`` that ``cut`` was of ``before`` (so a changed C0 follows):
    its own cut, or the same one of its ``cuts`` (the cross slide's grooving and turning); else ``cut``."""
    if cut is before.cut and isinstance(after.cut, OrthogonalCut):
        return after.cut
    for name, own in getattr(before, "cuts", {}).items():
        if own is cut and name in getattr(after, "cuts", {}):
            return after.cuts[name]  # type: ignore[attr-defined]
    return cut


def _difference(matrix_of: Callable[[float], np.ndarray], value: float) -> np.ndarray:
    """``d matrix/dp`` by a central difference — exact for the matrices linear in p it is used on."""
    h = DIFFERENCE_STEP * value if value != 0 else DIFFERENCE_STEP
    return (matrix_of(value + h) - matrix_of(value - h)) / (2 * h)
