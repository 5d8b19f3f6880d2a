"""A (sparse) structure bordered by a small first-order block: feed drives on an FE model.

The feed drives of :func:`chatterlab.drive.couple` add a few states ``z`` (currents, controller
integrals) that act on the structure through the screw/nut DOFs and measure it there::

    M q'' + D q' + K q = F_z z + B_q u          (structure, sparse n × n; F_z: drive torques)
                    z' = G_q q + G_v q' + A_z z + B_z u     (border, n_z ≪ n states)
                     y = C_q q + C_v q' + C_z z + D u

In first-order form ``E x' = A x + B u`` with ``x = [q, q', z]``, ``E = diag(I, M, I)`` and
``A = [[0, I, 0], [-K, -D, F_z], [G_q, G_v, A_z]]``: sparse, with a small dense corner.  Its dense
state space ``E⁻¹A`` has ``(2n + n_z)²`` entries (:meth:`BorderedStructure.to_state_space`, the
reference for mid-size models); the band-limited path of :mod:`chatterlab.dynamics.band_limited`
works on the sparse form instead — shift-invert with one sparse LU of the *static* bordered matrix
``[[-K, F_z], [G_q, A_z]]`` (non-singular whenever the coupled system has no zero root, even when
``K`` alone is singular along a feed axis that only the position loop holds).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from chatterlab import _repr
from chatterlab import _validation as v
from chatterlab.dynamics.statespace import StateSpace
from chatterlab.dynamics.structure import Point, Structure
from chatterlab.errors import ModelError

__all__ = ["BorderedStructure"]


def _sparse(mat, shape: tuple[int, int], name: str):
    import scipy.sparse as sp

    out = sp.csr_array(mat, dtype=float)
    if out.shape != shape:
        raise ModelError(f"{name}: expected shape {shape}, got {out.shape}")
    if not np.all(np.isfinite(out.data)):
        raise ModelError(f"{name}: contains NaN or infinite entries")
    return out


def _dense(mat, shape: tuple[int, int], name: str) -> np.ndarray:
    arr = v.finite_array(mat, name, ndim=2)
    if arr.shape != shape:
        raise ModelError(f"{name}: expected shape {shape}, got {arr.shape}")
    return v.as_readonly(arr)


@dataclass(frozen=True, eq=False)
class BorderedStructure:
    """A structure with a small first-order border (see the module docstring for the equations).

    Parameters
    ----------
    structure : Structure
        ``M`` (kg), ``D`` (N·s/m), ``K`` (N/m), dense or sparse, with its DOF labels and points.
    F_z : sparse or array, shape (n_dof, n_z)
        Generalized force per border state (e.g. N·m/A of a motor current on its rotor DOF).
    B_q : sparse or array, shape (n_dof, n_inputs)
        Generalized force per input (``Pᵀ`` of a force channel, N/N; 0 for a drive command).
    G_q, G_v : sparse or array, shape (n_z, n_dof)
        Border state derivative per displacement (1/s per m) and per velocity (per m/s).
    A_z : ndarray, shape (n_z, n_z)
        Border dynamics, 1/s.
    B_z : ndarray, shape (n_z, n_inputs)
        Border state derivative per input (e.g. a position command, per m·s).
    C_q, C_v : sparse or array, shape (n_outputs, n_dof)
        Output per displacement and per velocity (m/m, rad/s per rad/s, V per m ...).
    C_z : ndarray, shape (n_outputs, n_z)
        Output per border state (e.g. A/A for a current, V per integral state).
    D : ndarray, shape (n_outputs, n_inputs)
        Feedthrough, output per input (e.g. V/m of a position command to the motor voltage).
    inputs, outputs, border_states : tuple of str
        Names of the inputs, outputs and border states.
    """

    structure: Structure
    F_z: Any  # scipy.sparse.csr_array
    B_q: Any  # scipy.sparse.csr_array
    G_q: Any  # scipy.sparse.csr_array
    G_v: Any  # scipy.sparse.csr_array
    A_z: np.ndarray
    B_z: np.ndarray
    C_q: Any  # scipy.sparse.csr_array
    C_v: Any  # scipy.sparse.csr_array
    C_z: np.ndarray
    D: np.ndarray
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    border_states: tuple[str, ...]

    def __post_init__(self) -> None:
        if not isinstance(self.structure, Structure):
            raise ModelError(f"structure: expected a Structure, got {type(self.structure).__name__}")
        n = self.structure.n_dof
        n_z, n_u, n_y = len(self.border_states), len(self.inputs), len(self.outputs)
        for name, shape in (("F_z", (n, n_z)), ("B_q", (n, n_u)), ("G_q", (n_z, n)), ("G_v", (n_z, n))):
            object.__setattr__(self, name, _sparse(getattr(self, name), shape, name))
        for name, shape in (("C_q", (n_y, n)), ("C_v", (n_y, n))):
            object.__setattr__(self, name, _sparse(getattr(self, name), shape, name))
        for name, shape in (("A_z", (n_z, n_z)), ("B_z", (n_z, n_u)), ("C_z", (n_y, n_z)), ("D", (n_y, n_u))):
            object.__setattr__(self, name, _dense(getattr(self, name), shape, name))
        for what, names in (("inputs", self.inputs), ("outputs", self.outputs), ("border_states", self.border_states)):
            if len(set(names)) != len(names):
                raise ModelError(f"{what}: names must be unique, got {list(names)}")
            object.__setattr__(self, what, tuple(str(x) for x in names))

    def __repr__(self) -> str:
        return (
            f"BorderedStructure({self.structure.n_dof} DOFs + {len(self.border_states)} border states, "
            f"{len(self.inputs)} inputs {_repr.names(self.inputs)}, {len(self.outputs)} outputs {_repr.names(self.outputs)})"
        )

    @property
    def n_dof(self) -> int:
        return self.structure.n_dof

    @property
    def n_states(self) -> int:
        """``2 n_dof + n_z``: the first-order state ``[q, q', z]``."""
        return 2 * self.structure.n_dof + len(self.border_states)

    @property
    def states(self) -> tuple[str, ...]:
        """State names: ``"<dof>"``, ``"d(<dof>)/dt"``, then the border states."""
        dofs = self.structure.dofs
        return dofs + tuple(f"d({d})/dt" for d in dofs) + self.border_states

    def input_index(self, names: Sequence[str]) -> list[int]:
        """Indices of the named inputs.

        Parameters
        ----------
        names : sequence of str
            Input names.
        """
        return StateSpace.input_index(self, names)  # type: ignore[arg-type]  # the same lookup by name

    def output_index(self, names: Sequence[str]) -> list[int]:
        """Indices of the named outputs.

        Parameters
        ----------
        names : sequence of str
            Output names.
        """
        return StateSpace.output_index(self, names)  # type: ignore[arg-type]

    def select(self, *, inputs: Sequence[str] | None = None, outputs: Sequence[str] | None = None) -> BorderedStructure:
        """The same structure and border with a subset (or reordering) of inputs and outputs.

        Parameters
        ----------
        inputs, outputs : sequence of str, optional
            Ports to keep, in this order; default: all.
        """
        ii = self.input_index(inputs) if inputs is not None else list(range(len(self.inputs)))
        oo = self.output_index(outputs) if outputs is not None else list(range(len(self.outputs)))
        return BorderedStructure(
            self.structure,
            self.F_z,
            self.B_q[:, ii],
            self.G_q,
            self.G_v,
            self.A_z,
            self.B_z[:, ii],
            self.C_q[oo, :],
            self.C_v[oo, :],
            self.C_z[oo, :],
            self.D[np.ix_(oo, ii)],
            tuple(self.inputs[i] for i in ii),
            tuple(self.outputs[o] for o in oo),
            self.border_states,
        )

    def to_state_space(self) -> StateSpace:
        """The dense state space ``x' = E⁻¹A x + E⁻¹B u`` (``(2n + n_z)²`` entries: mid-size models only)."""
        structure = self.structure.dense()
        n = structure.n_dof
        M, D, K = structure.M, structure.D, structure.K
        F_z, B_q = self.F_z.toarray(), self.B_q.toarray()
        acceleration = np.linalg.solve(M, np.hstack([-K, -D, F_z, B_q]))
        n_z, n_u = F_z.shape[1], B_q.shape[1]
        zeros = np.zeros
        A = np.block(
            [
                [zeros((n, n)), np.eye(n), zeros((n, n_z))],
                [acceleration[:, : 2 * n + n_z]],
                [self.G_q.toarray(), self.G_v.toarray(), self.A_z],
            ]
        )
        B = np.vstack([zeros((n, n_u)), acceleration[:, 2 * n + n_z :], self.B_z])
        C = np.hstack([self.C_q.toarray(), self.C_v.toarray(), self.C_z])
        return StateSpace(A, B, C, self.D, inputs=self.inputs, outputs=self.outputs, states=self.states)

    def projected(self, basis: np.ndarray) -> BorderedStructure:
        """Galerkin projection ``q = Q q_r`` of the structure, the border kept: a small bordered structure.

        An eigenpair whose displacement part lies in the span of ``Q`` is an eigenpair of the
        projection, and so is a static response (``E``, ``A`` projected on ``diag(Q, Q, I)``).

        Parameters
        ----------
        basis : ndarray, shape (n_dof, n_reduced)
            Orthonormal basis ``Q`` (dimensionless).
        """
        Q = np.asarray(basis)
        s = self.structure
        reduced = [0.5 * (Q.T @ (A @ Q) + (Q.T @ (A @ Q)).T) for A in (s.M, s.D, s.K)]
        points = {name: Point(name, p.directions, p.matrix @ Q) for name, p in s.points.items()}
        dofs = tuple(f"ritz{i + 1}" for i in range(Q.shape[1]))
        small = Structure(reduced[0], reduced[1], reduced[2], dofs, points)
        return BorderedStructure(
            small,
            Q.T @ self.F_z,
            Q.T @ self.B_q,
            self.G_q @ Q,
            self.G_v @ Q,
            self.A_z,
            self.B_z,
            self.C_q @ Q,
            self.C_v @ Q,
            self.C_z,
            self.D,
            self.inputs,
            self.outputs,
            self.border_states,
        )

    def response(
        self, omega: float, input_index: Sequence[int] | np.ndarray, output_index: Sequence[int] | np.ndarray
    ) -> np.ndarray:
        """``C (jωE − A)⁻¹ B + D`` at one frequency by a sparse solve, shape (n_outputs, n_inputs).

        With ``q' = jω q`` the solve is of the ``n + n_z`` bordered dynamic stiffness
        ``[[K − ω²M + jωD, −F_z], [−(G_q + jωG_v), jωI − A_z]]``.

        Parameters
        ----------
        omega : float
            Angular frequency, rad/s.
        input_index, output_index : sequence of int
            Columns of ``B`` and rows of ``C`` (see :meth:`input_index`).
        """
        import scipy.sparse as sp
        from scipy.sparse.linalg import splu

        s = self.structure
        jw = 1j * omega
        n_z = len(self.border_states)
        stiffness = sp.csc_array(s.K) - omega**2 * sp.csc_array(s.M) + jw * sp.csc_array(s.D)
        matrix = sp.block_array(
            [[stiffness, -self.F_z], [-(self.G_q + jw * self.G_v), sp.csc_array(jw * np.eye(n_z) - self.A_z)]],
            format="csc",
        ).astype(complex)
        ii, oo = list(input_index), list(output_index)
        rhs = np.vstack([self.B_q[:, ii].toarray(), self.B_z[:, ii]]).astype(complex)
        x = splu(matrix).solve(rhs)
        q, z = x[: s.n_dof], x[s.n_dof :]
        C_q, C_v = self.C_q[oo, :], self.C_v[oo, :]
        return C_q @ q + jw * (C_v @ q) + self.C_z[oo] @ z + self.D[np.ix_(oo, ii)]
