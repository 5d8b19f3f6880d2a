"""Where the chatter vibration stores and loses its energy: per body, connector, guide, screw and drive.

The vibration is harmonic at the chatter frequency ω_c, ``q(t) = Re(q̂ e^{jω_c t})``, with q̂ one of

* ``"mode"`` (default) — the limiting mode's shape (its right eigenvector, the DOF part): the
  modal strain-energy distribution of the mode that sets the limit, the engineer's classic
  "where does this mode bend";
* ``"forced"`` — the response to a harmonic cutting force along f at ω_c, ``x̂ = (jω_cI − A)⁻¹ b``:
  at b = b_lim this *is* the chatter vibration (the closed loop has the root jω_c), all modes
  included, and the work the cut feeds in per cycle equals what the dampers and drives dissipate.

Both are scaled to 1 µm amplitude at the tool along the chip-thickness normal n.  Each element e
(its share ``M_e, D_e, K_e`` of the linearized matrices, :meth:`chatterlab.mechanics.Assembly.element_matrices`)
holds, averaged over a cycle,

    kinetic energy  T_e = ¼ ω_c² q̂ᴴ M_e q̂,    strain energy  V_e = ¼ q̂ᴴ K_e q̂     (J),

and dissipates ``W_e = π ω_c q̂ᴴ D_e q̂`` per cycle (J).  A feed drive acts on the structure with a
generalised force f̂_d (from the coupled state space: ``M · A[q'', drive states] · x̂_d``); it counts
as an element with ``V_d = −¼ Re(q̂ᴴ f̂_d)`` (its servo stiffness at ω_c) and ``W_d = −π Im(q̂ᴴ f̂_d)``,
the same formulas that give ``¼ q̂ᴴ K q̂`` and ``π ω q̂ᴴ D q̂`` for a spring and a damper.  Joints are
ideal constraints: they do no work and have no entry.  The entries sum to the totals
``¼ω²q̂ᴴMq̂``, ``¼q̂ᴴKq̂ + ΣV_d``, ``πωq̂ᴴDq̂ + ΣW_d``.

A model without elements (modal or matrices) is split per DOF: ``T_i = ¼ω² Re(q̄_i (M q̂)_i)`` and
likewise for K and D — per mode for a modal model, whose matrices are diagonal.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from chatterlab.dynamics import StateSpace, Structure

__all__ = ["EnergySplit", "Vibration", "energy_split"]

Vibration = Literal["mode", "forced"]
Quantity = Literal["kinetic", "strain", "dissipation"]

TOOL_AMPLITUDE_M = 1e-6  # the vibration is scaled to this amplitude at the tool along n


@dataclass(frozen=True, eq=False)
class EnergySplit:
    """Kinetic and strain energy and dissipation of the chatter vibration, per element (or per DOF).

    Attributes
    ----------
    names : tuple of str
        Element (body, connector, drive) or DOF names.
    kinds : tuple of str
        ``"rigid body"``, ``"flexible body"``, a connector class, ``"drive"`` or ``"dof"``.
    groups : tuple of str
        The machine element each entry belongs to (its name up to the first ``.`` when it has none).
    kinetic_j, strain_j : ndarray, shape (n,)
        Cycle-averaged kinetic and strain energy, J, at 1 µm tool amplitude along n.
    dissipation_j : ndarray, shape (n,)
        Energy dissipated per cycle, J (negative: the element feeds energy in).
    freq_hz : float
        Frequency of the vibration (the chatter frequency), Hz.
    vibration : {"mode", "forced"}
        The limiting mode's shape or the forced response to the cut (module docstring).
    basis : {"elements", "dofs"}
        Split over the model's elements, or per DOF for a model without elements.
    input_j : float or None
        Work of the cutting force per cycle, J (``"forced"`` only): equals the total dissipation.
    note : str
        What the split is over, in words (printed with it).
    group_kinds : mapping of str to str
        The kind of a group that is a machine element (``"BallScrew"``, ``"DovetailSlide"``).
    """

    names: tuple[str, ...]
    kinds: tuple[str, ...]
    groups: tuple[str, ...]
    kinetic_j: np.ndarray
    strain_j: np.ndarray
    dissipation_j: np.ndarray
    freq_hz: float
    vibration: Vibration
    basis: Literal["elements", "dofs"]
    input_j: float | None
    note: str
    group_kinds: Mapping[str, str] = field(default_factory=dict)

    def __repr__(self) -> str:
        return (
            f"EnergySplit({len(self.names)} {self.basis}, {self.vibration} at {self.freq_hz:.1f} Hz: "
            f"T {self.kinetic_j.sum():.4g} J, V {self.strain_j.sum():.4g} J, W {self.dissipation_j.sum():.4g} J/cycle)"
        )

    def share(self, quantity: Quantity) -> np.ndarray:
        """Each entry's fraction of the total ``quantity`` (dimensionless, sums to 1).

        Parameters
        ----------
        quantity : {"kinetic", "strain", "dissipation"}
            Which energy.
        """
        values = getattr(self, f"{quantity}_j")
        total = values.sum()
        return values / total if total != 0 else np.zeros_like(values)

    def grouped(self) -> EnergySplit:
        """The same split summed per group (machine element), in order of first appearance."""
        position: dict[str, int] = {}
        kinds_of: dict[str, dict[str, None]] = {}  # one pass: linear in the entries (10⁵ DOFs of an FE model)
        for kind, group in zip(self.kinds, self.groups):
            position.setdefault(group, len(position))
            kinds_of.setdefault(group, {})[kind] = None
        order = list(position)
        index = np.array([position[g] for g in self.groups], dtype=int)

        def summed(values: np.ndarray) -> np.ndarray:
            return np.bincount(index, weights=values, minlength=len(order))

        kinds = tuple(self.group_kinds.get(name) or "/".join(kinds_of[name]) for name in order)
        return EnergySplit(
            tuple(order),
            kinds,
            tuple(order),
            summed(self.kinetic_j),
            summed(self.strain_j),
            summed(self.dissipation_j),
            self.freq_hz,
            self.vibration,
            self.basis,
            self.input_j,
            self.note,
            self.group_kinds,
        )

    def top(self, quantity: Quantity, n: int = 5) -> list[int]:
        """Indices of the ``n`` largest entries of ``quantity``.

        Parameters
        ----------
        quantity : {"kinetic", "strain", "dissipation"}
            Which energy.
        n : int
            How many.
        """
        return [int(i) for i in np.argsort(-getattr(self, f"{quantity}_j"), kind="stable")[:n]]

    def to_dict(self) -> dict:
        """Plain-Python form (JSON-ready): one record per entry with energies and shares."""
        shares = {q: self.share(q) for q in ("kinetic", "strain", "dissipation")}
        return {
            "vibration": self.vibration,
            "basis": self.basis,
            "freq_hz": self.freq_hz,
            "tool_amplitude_m": TOOL_AMPLITUDE_M,
            "note": self.note,
            "input_j_per_cycle": self.input_j,
            "total": {
                "kinetic_j": float(self.kinetic_j.sum()),
                "strain_j": float(self.strain_j.sum()),
                "dissipation_j_per_cycle": float(self.dissipation_j.sum()),
            },
            "entries": [
                {
                    "name": name,
                    "kind": kind,
                    "group": group,
                    "kinetic_j": float(self.kinetic_j[i]),
                    "strain_j": float(self.strain_j[i]),
                    "dissipation_j_per_cycle": float(self.dissipation_j[i]),
                    "kinetic_share": float(shares["kinetic"][i]),
                    "strain_share": float(shares["strain"][i]),
                    "dissipation_share": float(shares["dissipation"][i]),
                }
                for i, (name, kind, group) in enumerate(zip(self.names, self.kinds, self.groups))
            ],
        }


def _quadratic(q: np.ndarray, A: np.ndarray) -> float:
    return float(np.real(np.conj(q) @ (A @ q)))


def _element_entries(structure: Structure, elements: Sequence) -> tuple | None:
    """(names, kinds, groups, M_e, D_e, K_e) on the structure's DOFs; None if they do not add up to it."""
    if not elements:
        return None
    labels = elements[0].dofs
    where = {d: i for i, d in enumerate(labels)}
    if not all(d in where for d in structure.dofs):
        return None
    ix = np.ix_(*(2 * ([where[d] for d in structure.dofs],)))
    mats = [[np.asarray(getattr(e, name))[ix] for e in elements] for name in ("M", "D", "K")]
    for name, parts in zip("MDK", mats):
        total = getattr(structure, name)
        if np.max(np.abs(sum(parts) - total)) > 1e-8 * max(np.max(np.abs(total)), np.finfo(float).tiny):
            return None
    groups = tuple(e.element or e.name.split(".")[0] for e in elements)
    return tuple(e.name for e in elements), tuple(e.kind for e in elements), groups, *mats


def energy_split(
    structure: Structure,
    q_hat,
    omega: float,
    *,
    elements: Sequence = (),
    drive_forces: Sequence[tuple[str, np.ndarray]] = (),
    vibration: Vibration = "mode",
    input_j: float | None = None,
    group_kinds: Mapping[str, str] | None = None,
) -> EnergySplit:
    """The energies of the harmonic vibration ``Re(q̂ e^{jωt})`` per element (module docstring).

    Parameters
    ----------
    structure : Structure
        The mechanics (M in kg, D in N·s/m, K in N/m on its DOFs).
    q_hat : array_like, shape (n_dof,), complex
        Complex amplitude of the DOFs, m (rad for rotations).
    omega : float
        Angular frequency of the vibration, rad/s.
    elements : sequence of chatterlab.mechanics.ElementMatrices
        The assembly's per-element matrices (:meth:`~chatterlab.mechanics.Assembly.element_matrices`);
        empty, or not adding up to the structure's matrices: the split is per DOF.
    drive_forces : sequence of (str, ndarray)
        ``(drive name, f̂_d)``: complex generalised force of each drive on the DOFs, N (N·m).
    vibration : {"mode", "forced"}
        What ``q_hat`` is (recorded in the result).
    input_j : float, optional
        Work of the cutting force per cycle, J, for a forced vibration.
    group_kinds : mapping of str to str, optional
        Kind of each machine element by name (its parts are grouped under it).
    """
    q = np.asarray(q_hat, dtype=complex)
    entries = _element_entries(structure, elements)
    if entries is not None:
        names, kinds, groups, Ms, Ds, Ks = entries
        kinetic = [0.25 * omega**2 * _quadratic(q, M) for M in Ms]
        strain = [0.25 * _quadratic(q, K) for K in Ks]
        dissipation = [np.pi * omega * _quadratic(q, D) for D in Ds]
        basis: Literal["elements", "dofs"] = "elements"
        note = f"{len(names)} bodies and connectors of the assembly (joints are ideal constraints: no energy)"
    else:
        names, kinds, groups = structure.dofs, ("dof",) * structure.n_dof, structure.dofs
        kinetic = list(0.25 * omega**2 * np.real(np.conj(q) * (structure.M @ q)))
        strain = list(0.25 * np.real(np.conj(q) * (structure.K @ q)))
        dissipation = list(np.pi * omega * np.real(np.conj(q) * (structure.D @ q)))
        basis = "dofs"
        note = f"per DOF (q̄_i (K q)_i …): the model has no elements ({structure.n_dof} DOFs" + (
            ", one per mode)" if all(d.startswith("mode") for d in structure.dofs) else ")"
        )
    for name, force in drive_forces:
        qf = complex(np.conj(q) @ np.asarray(force, dtype=complex))
        names, kinds, groups = (*names, name), (*kinds, "drive"), (*groups, name)
        kinetic.append(0.0)
        strain.append(-0.25 * qf.real)
        dissipation.append(-np.pi * qf.imag)
    if drive_forces:
        note += f"; {len(drive_forces)} feed drive(s) as their servo stiffness and damping at the chatter frequency"
    return EnergySplit(
        tuple(names),
        tuple(kinds),
        tuple(groups),
        np.array(kinetic, dtype=float),
        np.array(strain, dtype=float),
        np.array(dissipation, dtype=float),
        omega / (2 * np.pi),
        vibration,
        basis,
        input_j,
        note,
        dict(group_kinds or {}),
    )


def velocity_rows(system: Structure | StateSpace, structure: Structure) -> np.ndarray | None:
    """State indices of the structure's velocities q' (``"d(<dof>)/dt"``), None if not all are states."""
    if isinstance(system, Structure):
        return np.arange(structure.n_dof, 2 * structure.n_dof)
    where = {name: i for i, name in enumerate(system.states)}
    rows = [where.get(f"d({d})/dt") for d in structure.dofs]
    return None if any(r is None for r in rows) else np.array(rows, dtype=int)


def drive_forces(system: StateSpace, structure: Structure, x_hat: np.ndarray) -> list[tuple[str, np.ndarray]]:
    """``(name, f̂)``: the generalised force on the DOFs of each group of non-structural states.

    The structure's accelerations in the coupled system are ``q'' = A[q'', :] x``; what the
    structure's own ``−M⁻¹(K q + D q')`` does not explain is the force of the other states
    (named ``"<drive>.<state>"`` by :func:`chatterlab.drive.couple`), ``M · A[q'', states] · x̂``.
    A remainder on the structure's own states (a drive feeding back q or q' directly) is kept as
    ``"<coupling>"``.
    """
    where = {name: i for i, name in enumerate(system.states)}
    q_rows = [where[d] for d in structure.dofs]
    velocity = velocity_rows(system, structure)
    if velocity is None:
        return []
    v_rows = velocity.tolist()
    acc = np.asarray(system.A)[v_rows]
    own = set(q_rows) | set(v_rows)
    groups: dict[str, list[int]] = {}
    for i, name in enumerate(system.states):
        if i not in own:
            groups.setdefault(name.split(".")[0], []).append(i)
    out = [(name, structure.M @ (acc[:, cols] @ x_hat[cols])) for name, cols in groups.items()]
    both = q_rows + v_rows
    remainder = structure.M @ acc[:, both] + np.hstack([structure.K, structure.D])
    scale = max(float(np.max(np.abs(np.hstack([structure.K, structure.D])))), np.finfo(float).tiny)
    if np.max(np.abs(remainder)) > 1e-9 * scale:
        out.append(("<coupling>", remainder @ x_hat[both]))
    return out
