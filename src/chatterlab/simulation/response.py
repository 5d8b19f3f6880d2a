"""The result of a time simulation: named signals on a uniform time grid."""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType

import numpy as np

from chatterlab import _repr
from chatterlab import _validation as v
from chatterlab.errors import ModelError

__all__ = ["TimeResponse"]


@dataclass(frozen=True, eq=False)
class TimeResponse:
    """Signals of a simulation sampled at ``t``.

    Attributes
    ----------
    t : ndarray, shape (n_t,)
        Sample times, s (uniform step ``dt_s``).
    names : tuple of str
        Signal names: the system's output channels (displacements, m), and the force elements'
        signals such as ``"cut.force_n"`` or ``"friction[slide.u].velocity_m_s"``.
    values : ndarray, shape (n_signals, n_t)
        The signals, each in its unit of ``units``.
    units : tuple of str
        Unit of each signal.
    info : mapping
        Run facts: step, sub-steps, method, hold.
    """

    t: np.ndarray
    names: tuple[str, ...]
    values: np.ndarray
    units: tuple[str, ...]
    info: Mapping[str, object] = field(default_factory=dict)

    def __repr__(self) -> str:
        return (
            f"TimeResponse({len(self.names)} signals {_repr.names(self.names)}; {self.t.size} samples "
            f"{_repr.span(self.t, 's')})"
        )

    def __post_init__(self) -> None:
        t = v.increasing_grid(self.t, "t")
        vals = v.finite_array(self.values, "values", ndim=2)
        names = tuple(self.names)
        if vals.shape != (len(names), t.size):
            raise ModelError(f"values: expected shape ({len(names)}, {t.size}), got {vals.shape}")
        if len(tuple(self.units)) != len(names):
            raise ModelError(f"units: expected {len(names)} entries, got {len(tuple(self.units))}")
        object.__setattr__(self, "t", v.as_readonly(t))
        object.__setattr__(self, "values", v.as_readonly(vals))
        object.__setattr__(self, "names", names)
        object.__setattr__(self, "units", tuple(self.units))
        object.__setattr__(self, "info", MappingProxyType(dict(self.info)))

    @classmethod
    def _of_checked(cls, t, names: tuple[str, ...], values, units: tuple[str, ...], info) -> TimeResponse:
        """A response whose caller built it valid: ``t`` increasing, ``values (len(names), t.size)``
        finite (a simulation's breakdown check has scanned them), one unit per name — made read-only,
        not scanned again (a scan of a long run's values costs more than its bookkeeping)."""
        out = object.__new__(cls)
        object.__setattr__(out, "t", v.as_readonly(np.asarray(t, dtype=float)))
        object.__setattr__(out, "values", v.as_readonly(np.asarray(values, dtype=float)))
        object.__setattr__(out, "names", tuple(names))
        object.__setattr__(out, "units", tuple(units))
        object.__setattr__(out, "info", MappingProxyType(dict(info)))
        return out

    @property
    def dt_s(self) -> float:
        """Sample step, s."""
        return float(self.t[1] - self.t[0]) if self.t.size > 1 else 0.0

    def __getitem__(self, name: str) -> np.ndarray:
        """``response["tool.u"]`` → the signal, shape (n_t,)."""
        try:
            return self.values[self.names.index(name)]
        except ValueError:
            raise ModelError(f"unknown signal {name!r}; the response has {list(self.names)}") from None

    def to_dict(self) -> dict:
        """Plain-Python form (JSON-ready)."""
        return {
            "t_s": self.t.tolist(),
            "signals": {n: self.values[i].tolist() for i, n in enumerate(self.names)},
            "units": dict(zip(self.names, self.units)),
            "info": dict(self.info),
        }

    def to_csv(self, path: str | os.PathLike) -> Path:
        """Write ``t_s`` and every signal as columns (header ``name [unit]``).

        Parameters
        ----------
        path : str or os.PathLike
            The file written.
        """
        header = ",".join(["t [s]"] + [f"{n} [{u}]" for n, u in zip(self.names, self.units)])
        data = np.vstack([self.t[None, :], self.values]).T
        target = Path(path)
        np.savetxt(target, data, delimiter=",", header=header, comments="", fmt="%.10g")
        return target

    def plot(self, ax=None, *, signals: tuple[str, ...] | None = None):
        """Plot ``signals`` (default: all) against time, one axis each; returns the axes array.

        Parameters
        ----------
        ax : array of matplotlib Axes, optional
            One axis per signal; default: a new figure.
        signals : tuple of str, optional
            Names of the signals drawn; default all.
        """
        import matplotlib.pyplot as plt

        chosen = tuple(signals) if signals is not None else self.names
        if ax is None:
            _, ax = plt.subplots(len(chosen), 1, sharex=True, figsize=(7, 1.8 + 1.6 * len(chosen)), squeeze=False)
        axes = np.atleast_1d(ax).ravel()
        if axes.size != len(chosen):
            raise ModelError(f"ax: expected {len(chosen)} axes (one per signal), got {axes.size}")
        for a, name in zip(axes, chosen):
            a.plot(self.t, self[name], lw=0.8)
            a.set_ylabel(f"{name}\n[{self.units[self.names.index(name)]}]", fontsize="small")
            a.grid(True, alpha=0.3)
        axes[-1].set_xlabel("time [s]")
        return axes
