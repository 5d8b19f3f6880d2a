"""The exact Jacobian of :func:`chatterlab.identification.update_model` for a Machine's linear element parameters.

With ``p`` linear element parameters (:func:`chatterlab.why.parameter_matrices`) the structure is
``(M, D, K) + Σ (p_j − p_j⁰)(dM_j, dD_j, dK_j)`` — exact, no rebuild.  A root λ of
``Z(λ) q = (λ²M + λD + K) q = 0`` with left vector ``lᵀ Z(λ) = 0`` moves by

    dλ/dp = −lᵀ (λ² dM + λ dD + dK) q / (lᵀ (2λM + D) q)

(l from the left eigenvector u = [u₁, u₂] of the first-order form: ``lᵀ = u₂ M⁻¹``), so
``f = |λ|/2π`` and ``ζ = −Re λ/|λ|`` move by ``df = Re(λ̄ dλ)/(2π|λ|)`` and
``dζ = −Re dλ/|λ| + Re λ · Re(λ̄ dλ)/|λ|³``; b_lim,min moves by ``∂b/∂p`` of
:func:`chatterlab.why.sensitivities` (exact for these parameters).  One Jacobian costs one eigen-solution
and one sensitivity evaluation instead of one model evaluation per parameter.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from scipy import linalg

from chatterlab.dynamics import Structure
from chatterlab.errors import ModelError
from chatterlab.machine import Machine
from chatterlab.why import parameter_matrices, sensitivities


class LinearModel:
    """A machine's structure as a function of chosen linear element parameters (module docstring)."""

    def __init__(self, machine: Machine, names: list[str]) -> None:
        if machine.drives:
            raise ModelError(
                "build: the machine has feed drives; the exact gradient fits its structure alone: pass "
                "dataclasses.replace(machine, drives=()) or a build function"
            )
        found = parameter_matrices(machine)
        missing = [name for name in names if name not in found]
        if missing:
            raise ModelError(
                f"parameters: {missing[0]!r} is not a linear element parameter of the machine (exact gradient); "
                f"expected one of {sorted(found)[:8]}… or pass a build function"
            )
        base = machine.system(with_drive=False)
        assert isinstance(base, Structure)
        self.machine, self.base = machine, base
        self.terms = [found[name] for name in names]

    def build(self, values: dict[str, float]) -> Structure:
        s = self.base
        M, D, K = s.M.copy(), s.D.copy(), s.K.copy()
        for t in self.terms:
            delta = values[t.name] - t.value
            M += delta * t.dM
            D += delta * t.dD
            K += delta * t.dK
        return Structure(M, D, K, s.dofs, dict(s.points))

    def mode_derivatives(self, structure: Structure, eigenvalues: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``∂f/∂p`` (Hz per unit) and ``∂ζ/∂p`` (per unit), shape (n_modes, n_parameters), of the given roots."""
        n = structure.n_dof
        M, D, K = structure.M, structure.D, structure.K
        Minv = np.linalg.inv(M)
        A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ K, -Minv @ D]])
        lam, vl, vr = linalg.eig(A, left=True, right=True)
        df = np.empty((eigenvalues.size, len(self.terms)))
        dz = np.empty_like(df)
        for i, target in enumerate(eigenvalues):
            k = int(np.argmin(np.abs(lam - target)))
            s, q = lam[k], vr[:n, k]
            left = np.linalg.solve(M.T, vl[n:, k].conj())
            scale = left @ (2 * s * M + D) @ q
            for j, t in enumerate(self.terms):
                d_lam = -(left @ (s**2 * t.dM + s * t.dD + t.dK) @ q) / scale
                d_abs = (np.conj(s) * d_lam).real / abs(s)
                df[i, j] = d_abs / (2 * np.pi)
                dz[i, j] = -d_lam.real / abs(s) + s.real * d_abs / abs(s) ** 2
        return df, dz

    def b_lim_derivative(self, structure: Structure, cut, point: str) -> tuple[float, np.ndarray]:
        """b_lim,min (m) and ``∂b_lim,min/∂p`` (m per unit), shape (n_parameters,)."""
        sens = sensitivities(replace(self.machine, structure=structure, point=point), cut=cut, with_drive=False)
        return sens.b_lim_m, np.array([sens.get(t.name).d_b_dp for t in self.terms])
