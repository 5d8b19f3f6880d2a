"""Linear P, PI and PID controllers of the cascade (paper Fig. 3), each as a small state space.

Textbook (parallel, "ideal" with a filtered derivative) forms, error ``e`` in, command ``u`` out::

    P:    u = K e
    PI:   u = K (1 + 1/(T_i s)) e
    PID:  u = K (1 + 1/(T_i s) + T_d s / (1 + T_d s / N)) e

State spaces ``z' = A z + B e``, ``u = C z + D e``:

* PI — ``z`` is the integral of the error: ``A = 0, B = 1, C = K/T_i, D = K``;
* PID — ``z = [∫e, e_f]`` with the derivative filter ``e_f = e / (1 + s T_d/N)``; since
  ``T_d s/(1 + T_d s/N) = N (1 - 1/(1 + T_d s/N))`` the derivative term is ``K N (e - e_f)``:
  ``A = diag(0, -N/T_d), B = [1, N/T_d], C = [K/T_i, -K N], D = K (1 + N)``.

Units follow the loop: e.g. the speed controller of Table IV maps rad/s to A (``K`` in A·s/rad).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from chatterlab import _validation as v

__all__ = ["Controller", "P", "PI", "PID"]


class Controller(ABC):
    """Common interface of P, PI and PID; ``state_names`` label the states of ``state_space()``."""

    state_names: ClassVar[tuple[str, ...]] = ()
    #: Proportional gain, in the loop's units (every controller has one).
    K: float

    @abstractmethod
    def state_space(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(A, B, C, D)`` with shapes (n, n), (n, 1), (1, n), (1, 1)."""

    @abstractmethod
    def response(self, s) -> np.ndarray:
        """Transfer function ``u/e`` at complex frequencies ``s`` (rad/s), shape of ``s``.

        Parameters
        ----------
        s : array_like, complex
            Laplace variable, rad/s (``s = jω`` for a frequency response).
        """

    @property
    @abstractmethod
    def dc_gain(self) -> float:
        """``u/e`` at s → 0: ``K`` for P, ``inf`` with integral action."""

    @abstractmethod
    def to_dict(self) -> dict:
        """Plain-Python form, ``{"kind": "PI", "K": ..., "T_i": ...}``."""


@dataclass(frozen=True)
class P(Controller):
    """Proportional controller ``u = K e``.

    Parameters
    ----------
    K : float
        Proportional gain (> 0), in the loop's units (V/A, A·s/rad, 1/s).
    """

    K: float

    state_names: ClassVar[tuple[str, ...]] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "K", v.positive_scalar(self.K, "P.K"))

    def state_space(self):
        return np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), np.array([[self.K]])

    def response(self, s) -> np.ndarray:
        return np.full(np.shape(s), self.K, dtype=complex)

    @property
    def dc_gain(self) -> float:
        return self.K

    def to_dict(self) -> dict:
        return {"kind": "P", "K": self.K}


@dataclass(frozen=True)
class PI(Controller):
    """Proportional-integral controller ``u = K (1 + 1/(T_i s)) e``.

    Parameters
    ----------
    K : float
        Proportional gain (> 0), in the loop's units (V/A, A·s/rad, 1/s).
    T_i : float
        Integral time, s (> 0).
    """

    K: float
    T_i: float

    state_names: ClassVar[tuple[str, ...]] = ("integral",)

    def __post_init__(self) -> None:
        object.__setattr__(self, "K", v.positive_scalar(self.K, "PI.K"))
        object.__setattr__(self, "T_i", v.positive_scalar(self.T_i, "PI.T_i", "s"))

    def state_space(self):
        return np.zeros((1, 1)), np.ones((1, 1)), np.array([[self.K / self.T_i]]), np.array([[self.K]])

    def response(self, s) -> np.ndarray:
        s = np.asarray(s, dtype=complex)
        return self.K * (1.0 + 1.0 / (self.T_i * s))

    @property
    def dc_gain(self) -> float:
        return float("inf")

    def to_dict(self) -> dict:
        return {"kind": "PI", "K": self.K, "T_i": self.T_i}


@dataclass(frozen=True)
class PID(Controller):
    """PID with a first-order filtered derivative ``K (1 + 1/(T_i s) + T_d s/(1 + T_d s/N))``.

    Parameters
    ----------
    K : float
        Proportional gain (> 0), in the loop's units (V/A, A·s/rad, 1/s).
    T_i : float
        Integral time, s (> 0).
    T_d : float
        Derivative time, s (> 0).
    N : float
        Derivative filter ratio (> 0): the filter time constant is ``T_d/N``; 5…20 is usual.
    """

    K: float
    T_i: float
    T_d: float
    N: float = 10.0

    state_names: ClassVar[tuple[str, ...]] = ("integral", "derivative_filter")

    def __post_init__(self) -> None:
        object.__setattr__(self, "K", v.positive_scalar(self.K, "PID.K"))
        object.__setattr__(self, "T_i", v.positive_scalar(self.T_i, "PID.T_i", "s"))
        object.__setattr__(self, "T_d", v.positive_scalar(self.T_d, "PID.T_d", "s"))
        object.__setattr__(self, "N", v.positive_scalar(self.N, "PID.N"))

    def state_space(self):
        a = self.N / self.T_d
        A = np.array([[0.0, 0.0], [0.0, -a]])
        B = np.array([[1.0], [a]])
        C = np.array([[self.K / self.T_i, -self.K * self.N]])
        D = np.array([[self.K * (1.0 + self.N)]])
        return A, B, C, D

    def response(self, s) -> np.ndarray:
        s = np.asarray(s, dtype=complex)
        return self.K * (1.0 + 1.0 / (self.T_i * s) + self.T_d * s / (1.0 + self.T_d * s / self.N))

    @property
    def dc_gain(self) -> float:
        return float("inf")

    def to_dict(self) -> dict:
        return {"kind": "PID", "K": self.K, "T_i": self.T_i, "T_d": self.T_d, "N": self.N}
