"""Linear time-invariant state space ``x' = A x + B u``, ``y = C x + D u`` with named ports.

The structure, feed drives and their coupling all meet here: modes and FRFs work on any
``StateSpace`` as on a :class:`~chatterlab.dynamics.Structure`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from chatterlab import _repr
from chatterlab import _validation as v
from chatterlab.errors import ModelError

__all__ = ["StateSpace"]


def _names(names: Sequence[str] | None, n: int, prefix: str, what: str) -> tuple[str, ...]:
    out = tuple(str(x) for x in names) if names else tuple(f"{prefix}{i + 1}" for i in range(n))
    if len(out) != n:
        raise ModelError(f"{what}: expected {n} names, got {len(out)}")
    if len(set(out)) != n:
        raise ModelError(f"{what}: names must be unique, got {list(out)}")
    return out


@dataclass(frozen=True, eq=False)
class StateSpace:
    """``x' = A x + B u``, ``y = C x + D u``.

    Parameters
    ----------
    A, B, C, D : ndarray
        ``x' = A x + B u``, ``y = C x + D u``; shapes (n_states, n_states), (n_states, n_inputs),
        (n_outputs, n_states), (n_outputs, n_inputs), in the SI units of the states, inputs and
        outputs (e.g. m and m/s for ``[q, q']``, N in, m out).
    inputs, outputs, states : tuple of str
        Port and state names; inputs and outputs are channels such as ``"tool.u"``.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    inputs: tuple[str, ...] = ()
    outputs: tuple[str, ...] = ()
    states: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        A = v.square_matrix(self.A, "A")
        n = A.shape[0]
        B = v.finite_array(self.B, "B", ndim=2)
        C = v.finite_array(self.C, "C", ndim=2)
        if B.shape[0] != n:
            raise ModelError(f"B: expected {n} rows (one per state), got shape {B.shape}")
        if C.shape[1] != n:
            raise ModelError(f"C: expected {n} columns (one per state), got shape {C.shape}")
        D = v.finite_array(self.D, "D", ndim=2)
        if D.shape != (C.shape[0], B.shape[1]):
            raise ModelError(f"D: expected shape {(C.shape[0], B.shape[1])}, got {D.shape}")
        object.__setattr__(self, "A", v.as_readonly(A))
        object.__setattr__(self, "B", v.as_readonly(B))
        object.__setattr__(self, "C", v.as_readonly(C))
        object.__setattr__(self, "D", v.as_readonly(D))
        object.__setattr__(self, "inputs", _names(self.inputs, B.shape[1], "u", "inputs"))
        object.__setattr__(self, "outputs", _names(self.outputs, C.shape[0], "y", "outputs"))
        object.__setattr__(self, "states", _names(self.states, n, "x", "states"))

    def __repr__(self) -> str:
        return (
            f"StateSpace({self.n_states} states, {len(self.inputs)} inputs {_repr.names(self.inputs)}, "
            f"{len(self.outputs)} outputs {_repr.names(self.outputs)})"
        )

    @property
    def n_states(self) -> int:
        return self.A.shape[0]

    def input_index(self, names: Sequence[str]) -> list[int]:
        """Indices of the named inputs.

        Parameters
        ----------
        names : sequence of str
            Input names.
        """
        return [_index(self.inputs, name, "input") for name in names]

    def output_index(self, names: Sequence[str]) -> list[int]:
        """Indices of the named outputs.

        Parameters
        ----------
        names : sequence of str
            Output names.
        """
        return [_index(self.outputs, name, "output") for name in names]

    def select(self, *, inputs: Sequence[str] | None = None, outputs: Sequence[str] | None = None) -> StateSpace:
        """The same states with a subset (or reordering) of inputs and outputs.

        Parameters
        ----------
        inputs, outputs : sequence of str, optional
            Ports to keep, in this order; default: all.
        """
        ii = self.input_index(inputs) if inputs is not None else list(range(len(self.inputs)))
        oo = self.output_index(outputs) if outputs is not None else list(range(len(self.outputs)))
        return StateSpace(
            self.A,
            self.B[:, ii],
            self.C[oo, :],
            self.D[np.ix_(oo, ii)],
            inputs=tuple(self.inputs[i] for i in ii),
            outputs=tuple(self.outputs[o] for o in oo),
            states=self.states,
        )


def _index(names: tuple[str, ...], name: str, what: str) -> int:
    try:
        return names.index(name)
    except ValueError:
        raise ModelError(f"unknown {what} {name!r}; expected one of {list(names)}") from None
