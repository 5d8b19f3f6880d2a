"""Why a milling cut chatters: the limiting mode, energy split and exact sensitivities of the ZOA limit.

The zero-order approximation (:mod:`chatterlab.process.milling.zoa`) takes an eigenvalue μ of
``A0 G(jω)`` (A0 the mean directional matrix, N/m²; G the 2×2 tool-tip receptance in the cut's
(x, y), m/N) and gives ``a_lim = 1/(2 Re μ)`` where Re μ > 0, ``ε = π + 2 arg μ`` and
``speed_rpm = 60 f/(N (k + ε/2π))``.  With the right and left eigenvectors ``A0 G v = μ v``,
``wᵀ A0 G = μ wᵀ``, everything here follows from

    μ = wᵀ A0 G v / (wᵀ v),      dμ = wᵀ (dA0 G + A0 dG) v / (wᵀ v),      dG = −G dZ G,

the first-order change of a simple eigenvalue:

* **limiting mode** — μ is linear in G, and G = Σ_modes G_r (the modal sum of the structure), so
  ``μ_r = wᵀ A0 G_r v/(wᵀ v)`` sum to μ exactly: each mode's share of Re μ (the milling analogue of
  the turning shares of Re G_y; ``LimitingMode.gy`` holds ``−μ`` and the contributions ``−μ_r``, the
  turning form with C0 = 1 that the ZOA code itself uses);
* **energy split** — the vibration under the tool force ``F̂ ∝ v`` (the critical eigenvector is the
  force direction of the self-sustained vibration: ``F = a (1 − e^{−jωτ}) A0 G F``);
* **sensitivities** — ``dG = −P Z⁻¹ dZ Z⁻¹ Pᵀ`` (Z = K + jωD − ω²M, P the tool point's (x, y) rows),
  so ``dμ = −q_lᵀ dZ q`` with ``q = Z⁻¹Pᵀv``, ``q_l = Z⁻ᵀPᵀA0ᵀw/(wᵀv)`` — the element derivatives of
  :mod:`chatterlab.why._parameters` as they are; the cut's K_t and K_r enter A0 linearly
  (analytic), a_e through the engagement angles (a central difference of A0).  At the ZOA minimum
  Re μ is stationary in ω, so the frequency's shift drops out; on the envelope at a speed the phase
  condition ``Φ = 60 f/(speed·N) − k − ε/2π = 0`` ties ω to the speed and
  ``dω = (Im(dμ/μ)/π)/(1/(2πnN) − Im(μ'/μ)/π)`` (n rev/s), ``μ' = −wᵀA0 G (jD − 2ωM) G v/(wᵀv)``.

This explains the ZOA limit, not the exact time-periodic one (:func:`chatterlab.process.milling_stability`):
ZOA averages the tooth-passing variation of the force and misses the flip lobes.  On the 3-tooth
model of docs/milling.md (spectral elements, 400 speeds, 5000–30000 rpm) the exact a_lim,min is
within 2.2 % of ZOA's in slotting (2.103 against 2.149 mm), but about half of it at a_e/D = 0.75
(2.259 against 4.817 mm) and 0.5 (3.205 against 6.649 mm): trust the ranking of the elements and
parameters more than the value below full immersion.  Structures (modal, matrices) and assemblies,
without coupled drives.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from types import MappingProxyType

import numpy as np
from scipy import linalg, optimize

from chatterlab.dynamics import Structure
from chatterlab.errors import ModelError
from chatterlab.machine import Machine
from chatterlab.mechanics import Assembly
from chatterlab.process import MillingCut
from chatterlab.process.milling import zoa_lobes
from chatterlab.why._parameters import DIFFERENCE_STEP, ModelContext, Parameter
from chatterlab.why.energy import TOOL_AMPLITUDE_M, EnergySplit, energy_split
from chatterlab.why.limiting_mode import LimitingMode
from chatterlab.why.sensitivity import ParameterSensitivity, Sensitivities

__all__ = ["MillingLimitingMode", "milling_why"]

#: The speed range the ZOA minimum is looked for over (it does not depend on it: every lobe reaches it).
_SEARCH_RPM = (1000.0, 100000.0)


@dataclass(frozen=True, eq=False)
class MillingLimitingMode(LimitingMode):
    """The ZOA limiting mode of a milling cut: a :class:`LimitingMode` in the turning form ``G_y = −μ``.

    ``b_lim_m`` is the axial depth a_lim = 1/(2 Re μ), m; ``gy`` is ``−μ`` (1/m) and ``contributions``
    the ``−μ_r`` of the modes, so :attr:`shares` are each mode's share of Re μ (they sum to 1).  The
    ``shapes`` are scaled to a unit tool motion along ``G v`` (its larger component real, positive).

    Attributes
    ----------
    mu : complex
        The critical eigenvalue μ of ``A0 G(jω_c)``, 1/m (Re μ > 0).
    right, left : ndarray, shape (2,), complex
        Its eigenvectors v (a force direction in (x, y), unit norm) and w (``wᵀ A0 G = μ wᵀ``).
    a0 : ndarray, shape (2, 2)
        The mean directional matrix A0 of the cut, N/m².
    """

    mu: complex = 0j
    right: np.ndarray = field(default_factory=lambda: np.zeros(2, complex))
    left: np.ndarray = field(default_factory=lambda: np.zeros(2, complex))
    a0: np.ndarray = field(default_factory=lambda: np.zeros((2, 2)))

    def to_dict(self) -> dict:
        """:meth:`LimitingMode.to_dict` plus μ, its eigenvectors, A0 and ``"method": "zoa"``."""
        out = super().to_dict()
        out.update(
            {
                "method": "zoa",
                "re_mu_per_m": self.mu.real,
                "im_mu_per_m": self.mu.imag,
                "right_eigenvector": [[z.real, z.imag] for z in self.right],
                "left_eigenvector": [[z.real, z.imag] for z in self.left],
                "a0_n_per_m2": self.a0.tolist(),
            }
        )
        return out


@dataclass(frozen=True, eq=False)
class _Tip:
    """The structure at the tool point: reduced M, D, K (n_dof²), the tool rows P (2, n_dof) and A0 (2, 2)."""

    structure: Structure
    point: str
    P: np.ndarray
    a0: np.ndarray

    @classmethod
    def of(cls, structure: Structure, cut: MillingCut, point: str) -> _Tip:
        if point not in structure.points:
            raise ModelError(f"point: the structure has no point {point!r}; it has {sorted(structure.points)}")
        p = structure.points[point]
        missing = [d for d in cut.directions if d not in p.directions]
        if missing:
            raise ModelError(f"cut: the point {point!r} has no direction {missing[0]!r} (it has {list(p.directions)})")
        rows = [p.directions.index(d) for d in cut.directions]
        return cls(structure, point, np.asarray(p.matrix)[rows], cut.mean_directional_matrix())

    def z(self, omega: float) -> np.ndarray:
        s = self.structure
        return s.K + 1j * omega * s.D - omega**2 * s.M

    def g(self, omega: float) -> np.ndarray:
        """``G(jω) = P Z⁻¹ Pᵀ``, (2, 2) m/N."""
        return self.P @ np.linalg.solve(self.z(omega), self.P.T.astype(complex))

    def eigen(self, omega: float, a0: np.ndarray | None = None):
        """Both eigenvalues of ``A0 G`` with right and left eigenvectors (columns; ``wᵀ A0 G = μ wᵀ``)."""
        mu, vl, vr = linalg.eig((self.a0 if a0 is None else a0) @ self.g(omega), left=True, right=True)
        return mu, vr, vl.conj()

    def critical_re(self, omega: float) -> float:
        return float(np.max(self.eigen(omega)[0].real))


def _critical(tip: _Tip, omega: float, near: complex | None = None) -> tuple[complex, np.ndarray, np.ndarray]:
    """μ (the largest Re μ, or the one nearest ``near``) and its v, w at ω."""
    mu, v, w = tip.eigen(omega)
    i = int(np.argmax(mu.real)) if near is None else int(np.argmin(np.abs(mu - near)))
    return complex(mu[i]), v[:, i], w[:, i]


def _minimum(tip: _Tip, f0: float) -> float:
    """ω_c of the largest Re μ near the ZOA minimum's frequency f0 (Hz), to rounding of Brent's method."""
    fit = optimize.minimize_scalar(
        lambda f: -tip.critical_re(2 * math.pi * f),
        bounds=(f0 * (1 - 2e-3), f0 * (1 + 2e-3)),
        method="bounded",
        options={"xatol": 1e-11 * f0},
    )
    return 2 * math.pi * float(fit.x)


def _phase(mu: complex, f: float, speed_rpm: float, teeth: int, lobe: int) -> float:
    """``Φ = 60 f/(speed·N) − k − ε/2π`` with ``ε = π + 2 arg μ``: zero on lobe k at that speed."""
    epsilon = math.pi + 2 * math.atan2(mu.imag, mu.real)
    return 60.0 * f / (speed_rpm * teeth) - lobe - epsilon / (2 * math.pi)


def _on_lobe(tip: _Tip, f0: float, mu0: complex, speed_rpm: float, teeth: int, lobe: int) -> float:
    """ω_c where lobe k of the branch of μ0 passes exactly through ``speed_rpm`` (near f0 Hz)."""

    def residual(f: float) -> float:
        return _phase(_critical(tip, 2 * math.pi * f, mu0)[0], f, speed_rpm, teeth, lobe)

    for width in (1e-5, 1e-4, 1e-3, 1e-2):
        lo, hi = f0 * (1 - width), f0 * (1 + width)
        if residual(lo) * residual(hi) <= 0:
            return 2 * math.pi * float(optimize.brentq(residual, lo, hi, xtol=1e-13 * f0, rtol=1e-15))
    raise ModelError(f"speed_rpm: lobe k = {lobe} does not pass through {speed_rpm:g} rpm near {f0:.6g} Hz")


def _modal_terms(tip: _Tip, cut: MillingCut, point: str, omega: float, mu, v, w, direction):
    """Per mode: pole, −μ_r and the shape scaled to a unit tool motion along ``direction`` (2,)."""
    structure = tip.structure
    channels = cut.channels(point)
    ss = structure.to_state_space(inputs=channels, outputs=channels)
    A, B, C = np.asarray(ss.A), np.asarray(ss.B), np.asarray(ss.C)
    lam, V = linalg.eig(A, check_finite=False)
    keep = lam.imag >= 0  # LAPACK's conjugate pairs: the partner's terms are the conjugates
    left = np.linalg.solve(V, B.astype(complex))[keep]
    lam, V = lam[keep], V[:, keep]
    order = np.argsort(np.abs(lam), kind="stable")
    lam, V, left = lam[order], V[:, order], left[order]
    tool = C @ V  # (2, n_modes)
    s = 1j * omega
    scale = complex(w @ v)
    terms = np.empty(lam.size, dtype=complex)
    for k in range(lam.size):
        g_k = np.outer(tool[:, k], left[k]) / (s - lam[k])
        if lam[k].imag > 0:
            g_k = g_k + np.conj(np.outer(tool[:, k], left[k])) / (s - np.conj(lam[k]))
        terms[k] = w @ tip.a0 @ g_k @ v / scale
    along = np.conj(direction) @ tool
    shapes = V[: structure.n_dof] / np.where(np.abs(along) > 1e-300, along, 1.0)
    feed = complex(w @ tip.a0 @ np.asarray(ss.D) @ v / scale)
    return lam, -terms, shapes, -feed.real


def _limiting(tip, cut, point, omega, mu, v, w, speed_rpm, lobe) -> MillingLimitingMode:
    response = tip.g(omega) @ v
    # the tool's motion under the force v, its larger component made real and positive (the phase reference)
    direction = response / np.linalg.norm(response)
    direction = direction * np.exp(-1j * np.angle(direction[int(np.argmax(np.abs(direction)))]))
    lam, contributions, shapes, feed = _modal_terms(tip, cut, point, omega, mu, v, w, direction)
    structure = tip.structure
    point_shapes = {name: p.matrix @ shapes for name, p in structure.points.items()}
    for array in (shapes, *point_shapes.values()):
        array.setflags(write=False)
    return MillingLimitingMode(
        at="minimum" if speed_rpm is None else "speed",
        speed_rpm=None if speed_rpm is None else float(speed_rpm),
        lobe=lobe,
        b_lim_m=1.0 / (2.0 * mu.real),
        chatter_freq_hz=omega / (2 * math.pi),
        gy=-mu,
        feedthrough=feed,
        freq_hz=np.abs(lam) / (2 * math.pi),
        zeta=-lam.real / np.abs(lam),
        eigenvalues=lam,
        contributions=contributions,
        coordinates=tuple(structure.dofs),
        shapes=shapes,
        point_shapes=MappingProxyType(point_shapes),
        point_directions=MappingProxyType({name: p.directions for name, p in structure.points.items()}),
        mu=mu,
        right=v,
        left=w,
        a0=tip.a0,
    )


def _energy(tip: _Tip, omega: float, v: np.ndarray, assembly) -> EnergySplit:
    """The vibration under the tool force along v, scaled to TOOL_AMPLITUDE_M at the tool."""
    force_dofs = tip.P.T @ v
    q_unit = np.linalg.solve(tip.z(omega), force_dofs.astype(complex))
    scale = TOOL_AMPLITUDE_M / float(np.linalg.norm(tip.P @ q_unit))
    q_hat, force = scale * q_unit, scale * force_dofs
    elements = assembly.element_matrices() if isinstance(assembly, Assembly) else ()
    kinds = {e.name: type(e).__name__ for e in assembly.elements} if isinstance(assembly, Assembly) else {}
    return energy_split(
        tip.structure,
        q_hat,
        omega,
        elements=elements,
        vibration="forced",
        input_j=float(math.pi * np.imag(np.conj(q_hat) @ force)),
        group_kinds=kinds,
    )


def _cut_parameters(cut: MillingCut) -> list[tuple[Parameter, np.ndarray, str]]:
    """K_t, K_r (A0 is linear in them: analytic) and a_e (a central difference of A0), with dA0/dp."""
    per_kt = replace(cut, kt=1.0, kr=0.0).mean_directional_matrix()
    per_kr = replace(cut, kt=1.0, kr=1.0).mean_directional_matrix() - per_kt
    out = [
        (Parameter("cut.kt", "cut", "cutting coefficient", "N/m²", cut.kt), per_kt, "analytic"),
        (Parameter("cut.kr", "cut", "cutting coefficient", "N/m²", cut.kr), per_kr, "analytic"),
    ]
    ae, diameter = cut.radial_depth, cut.tool.diameter
    h = DIFFERENCE_STEP * ae
    if cut.mode != "slot" and ae + h <= diameter:  # slotting fixes a_e = D
        plus, minus = (replace(cut, radial_depth=ae + s).mean_directional_matrix() for s in (h, -h))
        out.append(
            (Parameter("cut.radial_depth", "cut", "engagement", "m", ae), (plus - minus) / (2 * h), "matrix difference")
        )
    return out


def _rebuilt(parameter: Parameter, value: float, cut: MillingCut, point: str) -> _Tip:
    """The tool tip of the structure rebuilt with ``parameter = value`` (its own tool rows)."""
    assert parameter.rebuild is not None
    system = parameter.rebuild(value)[0]
    if not isinstance(system, Structure):
        raise ModelError(f"{parameter.name}: the rebuilt model is not a structure ({type(system).__name__})")
    return _Tip.of(system, cut, point)


def _sensitivities(context: ModelContext, tip: _Tip, omega, mu, v, w, speed_rpm, lobe, teeth) -> Sensitivities:
    a = 1.0 / (2.0 * mu.real)
    wv = complex(w @ v)
    z = tip.z(omega)
    q_r = np.linalg.solve(z, (tip.P.T @ v).astype(complex))
    ql_r = np.linalg.solve(z.T, (tip.P.T @ (tip.a0.T @ w)).astype(complex)) / wv
    q, ql = context.N @ q_r, context.N @ ql_r
    g = tip.g(omega)
    s = tip.structure
    mu_prime = complex(-(ql_r @ (1j * s.D - 2 * omega * s.M) @ q_r))
    n_rev_s = None if speed_rpm is None else speed_rpm / 60.0

    def d_re(d_mu: complex) -> float:
        if n_rev_s is None:  # Re μ stationary at the minimum: the frequency's shift drops out
            return d_mu.real
        phi_omega = 1.0 / (2 * math.pi * n_rev_s * teeth) - (mu_prime / mu).imag / math.pi
        d_omega = (d_mu / mu).imag / math.pi / phi_omega
        return d_mu.real + mu_prime.real * d_omega

    rows: list[tuple[Parameter, complex, str]] = []
    for p in context.element_parameters():
        if p.term is not None:
            rows.append((p, context.dgy_linear(p.term, omega, q, ql), p.method))
        elif p.rebuild is not None:  # a screw lead: G of the rebuilt structure, central difference
            h = DIFFERENCE_STEP * (abs(p.value) if p.value != 0 else 1.0)
            plus, minus = (_rebuilt(p, p.value + t, context.cut, tip.point).g(omega) for t in (h, -h))
            rows.append((p, complex(w @ tip.a0 @ ((plus - minus) / (2 * h)) @ v / wv), "matrix difference"))
    for p, d_a0, method in _cut_parameters(context.cut):
        rows.append((p, complex(w @ d_a0 @ g @ v / wv), method))
    out = []
    for p, d_mu, method in rows:
        d_a = -a * d_re(d_mu) / mu.real
        out.append(ParameterSensitivity(p.name, p.element, p.kind, p.unit, p.value, d_a, p.value * d_a / a, method))
    out.sort(key=lambda r: -abs(r.d_ln_b_d_ln_p))
    return Sensitivities(a, omega / (2 * math.pi), speed_rpm, lobe, tuple(out), limit="a_lim")


def milling_sensitivities(machine: Machine, cut: MillingCut, *, speed_rpm, with_drive: bool, paths) -> Sensitivities:
    """:func:`chatterlab.why.sensitivities` of a milling cut (refuses coupled drives and data paths)."""
    if with_drive and machine.drives:
        raise ModelError(
            "with_drive: why explains the ZOA limit of a milling cut on the structure alone, without its feed drives"
        )
    if paths:
        raise ModelError(
            f"paths: model-data values are not parameters of a milling cut's sensitivities, got {list(paths)}"
        )
    sens = milling_why(machine, cut, speed_rpm=speed_rpm).sensitivity
    assert sens is not None
    return sens


@dataclass(frozen=True, eq=False)
class MillingWhy:
    """What :func:`milling_why` gives: the limiting mode, its energy split and the sensitivities."""

    limiting: MillingLimitingMode
    energy: EnergySplit
    sensitivity: Sensitivities | None


def milling_why(
    machine: Machine, cut: MillingCut, *, speed_rpm: float | None = None, sensitivity: bool = True
) -> MillingWhy:
    """The ZOA limit of ``cut`` on ``machine`` explained (module docstring); used by :func:`chatterlab.why.why`.

    Parameters
    ----------
    machine : Machine
        The model (its structure or assembly, tool point); its drives are not coupled.
    cut : MillingCut
        The milling cut (uniform pitch; K_t, K_r in N/m², a_e in m).
    speed_rpm : float, optional
        Spindle speed, rpm: the ZOA envelope there (default: a_lim,min).
    sensitivity : bool
        Add ∂a_lim/∂p for every element parameter and K_t, K_r, a_e.
    """
    point = machine.point if machine.point is not None else "tool"
    context = ModelContext(machine, cut, with_drive=False)
    structure = context.structure
    tip = _Tip.of(structure, cut, point)
    teeth = cut.tool.teeth
    if speed_rpm is None:
        diagram = zoa_lobes(structure, cut, speed_rpm=_SEARCH_RPM, n_speeds=16, n_lobes=0, point=point)
        omega = _minimum(tip, float(diagram.chatter_freq_hz_at_min))
        mu, v, w = _critical(tip, omega)
        lobe = None
    else:
        s = float(speed_rpm)
        if not (math.isfinite(s) and s > 0):
            raise ModelError(f"speed_rpm: expected a spindle speed > 0 rpm, got {speed_rpm!r}")
        diagram = zoa_lobes(structure, cut, speed_rpm=[s], point=point)
        b_env, f0 = float(diagram.b_lim_envelope_m[0]), float(diagram.chatter_freq_hz_envelope[0])
        if not math.isfinite(b_env):
            raise ModelError(f"speed_rpm: no ZOA lobe reaches {s:g} rpm (the cut is stable at any depth there)")
        lobe = int(diagram.lobe_envelope[0])
        candidates = tip.eigen(2 * math.pi * f0)[0]
        mu0 = complex(candidates[int(np.argmin(np.abs(1.0 / (2.0 * candidates.real) - b_env)))])
        omega = _on_lobe(tip, f0, mu0, s, teeth, lobe)
        mu, v, w = _critical(tip, omega, mu0)
    if not mu.real > 0:
        raise ModelError("cut: Re μ <= 0 at the chatter frequency, so no axial depth chatters")
    limiting = _limiting(tip, cut, point, omega, mu, v, w, speed_rpm, lobe)
    energy = _energy(tip, omega, v, context.assembly)
    sens = _sensitivities(context, tip, omega, mu, v, w, speed_rpm, lobe, teeth) if sensitivity else None
    return MillingWhy(limiting, energy, sens)
