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
with their feed drives coupled: G is then ``C (jωI − A)⁻¹ B + D`` of the coupled state space, and
``dμ = −q_lᵀ dZ q`` takes q, q_l from its resolvent vectors (:meth:`_Tip.fields`).

**Mode switches** — a_lim,min is the lowest of the maxima of Re μ over the two eigenvalue branches;
every branch maximum (a ZOA lobe minimum) is found on a grid around the modes and refined, and those
within ``switch_tolerance`` of a_lim,min are given with their own limits and sensitivities
(``Sensitivities.competing``; at a speed: the other lobes of both branches through it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from types import MappingProxyType

import numpy as np
from scipy import linalg

from chatterlab.dynamics import StateSpace, Structure
from chatterlab.errors import ModelError
from chatterlab.machine import Machine
from chatterlab.mechanics import Assembly
from chatterlab.process import MillingCut
from chatterlab.process.milling import zoa_eigenvalues, zoa_lobes
from chatterlab.why._parameters import DIFFERENCE_STEP, ModelContext, Parameter
from chatterlab.why.energy import TOOL_AMPLITUDE_M, EnergySplit, drive_forces, energy_split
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
    """The machine at the tool point: its structure, tool rows P (2, n_dof), A0 (2, 2) and, with
    coupled drives, the state space ``ss`` of the cut's two channels (None: the structure alone)."""

    structure: Structure
    point: str
    P: np.ndarray
    a0: np.ndarray
    ss: StateSpace | None = None

    @classmethod
    def of(
        cls, structure: Structure, cut: MillingCut, point: str, system: Structure | StateSpace | None = None
    ) -> _Tip:
        """The tip of ``structure``, or of ``system`` (a Structure, or a StateSpace with drives) on it."""
        if isinstance(system, Structure):
            structure, system = system, None
        if point not in structure.points:
            raise ModelError(f"point: the structure has no point {point!r}; it has {sorted(structure.points)}")
        p = structure.points[point]
        missing = [d for d in cut.directions if d not in p.directions]
        if missing:
            raise ModelError(f"cut: the point {point!r} has no direction {missing[0]!r} (it has {list(p.directions)})")
        rows = [p.directions.index(d) for d in cut.directions]
        channels = list(cut.channels(point))
        ss = None if system is None else system.select(inputs=channels, outputs=channels)
        return cls(structure, point, np.asarray(p.matrix)[rows], cut.mean_directional_matrix(), ss)

    def z(self, omega: float) -> np.ndarray:
        s = self.structure
        return s.K + 1j * omega * s.D - omega**2 * s.M

    def resolvent(self, omega: float) -> np.ndarray:
        """``jωI − A`` of the coupled state space."""
        assert self.ss is not None
        A = np.asarray(self.ss.A)
        return 1j * omega * np.eye(A.shape[0]) - A

    def g(self, omega: float) -> np.ndarray:
        """``G(jω) = P Z⁻¹ Pᵀ`` (with drives ``C (jωI − A)⁻¹ B + D``), (2, 2) m/N."""
        if self.ss is None:
            return self.P @ np.linalg.solve(self.z(omega), self.P.T.astype(complex))
        ss = self.ss
        return np.asarray(ss.C) @ np.linalg.solve(self.resolvent(omega), np.asarray(ss.B, dtype=complex)) + ss.D

    def g_many(self, omega: np.ndarray) -> np.ndarray:
        """:meth:`g` at many ω (rad/s), (n, 2, 2): batched solves in chunks that bound the temporaries."""
        out = np.empty((omega.size, 2, 2), dtype=complex)
        if self.ss is None:
            s = self.structure
            blocks, rhs, lhs = (s.M, s.D, s.K), self.P.T.astype(complex), self.P
        else:
            A = np.asarray(self.ss.A)
            blocks, rhs, lhs = None, np.asarray(self.ss.B, dtype=complex), np.asarray(self.ss.C)
        n = rhs.shape[0]
        chunk = max(1, 2_000_000 // (n * n))
        for start in range(0, omega.size, chunk):
            w = omega[start : start + chunk, None, None]
            if blocks is None:
                z = 1j * w * np.eye(n) - A
            else:
                z = blocks[2] + 1j * w * blocks[1] - w**2 * blocks[0]
            out[start : start + chunk] = lhs @ np.linalg.solve(z, np.broadcast_to(rhs, (w.shape[0], *rhs.shape)))
        if self.ss is not None:
            out += np.asarray(self.ss.D)
        return out

    def fields(self, omega: float, v: np.ndarray, w: np.ndarray) -> tuple[np.ndarray, np.ndarray, complex]:
        """q_r, q_l,r (reduced DOFs) with ``dμ = −q_lᵀ dZ q`` for a structural dZ, and ``μ' = dμ/dω`` (v, w held).

        The structure alone: ``q = Z⁻¹Pᵀv``, ``q_l = Z⁻ᵀPᵀA0ᵀw/(wᵀv)``, ``μ' = −q_lᵀ(jD − 2ωM)q``.  With
        drives μ is ``c (jωI − A)⁻¹ b`` with ``b = B v``, ``c = wᵀA0 C/(wᵀv)``: its resolvent vectors
        ``x``, ``u`` give q = x[:n], q_l = M⁻¹ u[n:2n] (the turning form, ``ModelContext.displacements``)
        and ``μ' = −j u x``.
        """
        wv = complex(w @ v)
        s = self.structure
        if self.ss is None:
            z = self.z(omega)
            q = np.linalg.solve(z, (self.P.T @ v).astype(complex))
            ql = np.linalg.solve(z.T, (self.P.T @ (self.a0.T @ w)).astype(complex)) / wv
            return q, ql, complex(-(ql @ (1j * s.D - 2 * omega * s.M) @ q))
        r = self.resolvent(omega)
        x = np.linalg.solve(r, np.asarray(self.ss.B) @ v)
        u = np.linalg.solve(r.T, np.asarray(self.ss.C).T @ (self.a0.T @ w)) / wv
        n = s.n_dof
        return x[:n], np.linalg.solve(s.M, u[n : 2 * n]), complex(-1j * (u @ x))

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
    from scipy import optimize  # ~0.3 s with scipy.special and scipy.fft: where it is used (issue 17)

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
    from scipy import optimize  # ~0.3 s with scipy.special and scipy.fft: where it is used (issue 17)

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
    ss = structure.to_state_space(inputs=channels, outputs=channels) if tip.ss is None else tip.ss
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
    """The vibration under the tool force along v, scaled to TOOL_AMPLITUDE_M at the tool (drives: their forces)."""
    force_dofs = tip.P.T @ v
    drives: list = []
    if tip.ss is None:
        q_unit = np.linalg.solve(tip.z(omega), force_dofs.astype(complex))
    else:
        x_unit = np.linalg.solve(tip.resolvent(omega), np.asarray(tip.ss.B) @ v)
        q_unit = x_unit[: tip.structure.n_dof]
    scale = TOOL_AMPLITUDE_M / float(np.linalg.norm(tip.P @ q_unit))
    q_hat, force = scale * q_unit, scale * force_dofs
    if tip.ss is not None:
        drives = drive_forces(tip.ss, tip.structure, scale * x_unit)
    elements = assembly.element_matrices() if isinstance(assembly, Assembly) else ()
    kinds = {e.name: type(e).__name__ for e in assembly.elements} if isinstance(assembly, Assembly) else {}
    return energy_split(
        tip.structure,
        q_hat,
        omega,
        elements=elements,
        drive_forces=drives,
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


def _rebuilt(parameter: Parameter, value: float, cut: MillingCut, tip: _Tip) -> _Tip:
    """The tool tip of the machine rebuilt with ``parameter = value`` (a structure, or coupled drives on it)."""
    assert parameter.rebuild is not None
    return _Tip.of(tip.structure, cut, tip.point, system=parameter.rebuild(value)[0])


def _sensitivities(
    context: ModelContext, tip: _Tip, omega, mu, v, w, speed_rpm, lobe, teeth, tolerance: float = 0.02
) -> Sensitivities:
    a = 1.0 / (2.0 * mu.real)
    wv = complex(w @ v)
    q_r, ql_r, mu_prime = tip.fields(omega, v, w)
    q, ql = context.N @ q_r, context.N @ ql_r
    g = tip.g(omega)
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
        elif p.rebuild is not None:  # a screw lead, a drive constant: G of the rebuilt machine, central difference
            h = DIFFERENCE_STEP * (abs(p.value) if p.value != 0 else 1.0)
            plus, minus = (_rebuilt(p, p.value + t, context.cut, tip).g(omega) for t in (h, -h))
            rows.append((p, complex(w @ tip.a0 @ ((plus - minus) / (2 * h)) @ v / wv), "matrix difference"))
    for p, d_a0, method in _cut_parameters(context.cut):
        rows.append((p, complex(w @ d_a0 @ g @ v / wv), method))
    out = []
    for p, d_mu, method in rows:
        d_a = -a * d_re(d_mu) / mu.real
        out.append(ParameterSensitivity(p.name, p.element, p.kind, p.unit, p.value, d_a, p.value * d_a / a, method))
    out.sort(key=lambda r: -abs(r.d_ln_b_d_ln_p))
    return Sensitivities(
        a, omega / (2 * math.pi), speed_rpm, lobe, tuple(out), switch_tolerance=tolerance, limit="a_lim"
    )


def _grid_hz(tip: _Tip, cut: MillingCut) -> np.ndarray:
    """Frequencies (Hz) around every oscillating root of the tip: 400 to 2.5 × the highest, 161 over ±40
    half-power bandwidths of each (they only locate the branch maxima, refined after)."""
    channels = cut.channels(tip.point)
    ss = tip.structure.to_state_space(inputs=channels, outputs=channels) if tip.ss is None else tip.ss
    lam = linalg.eigvals(np.asarray(ss.A), check_finite=False)
    lam = lam[lam.imag > 0]
    fn = np.abs(lam) / (2 * math.pi)
    bandwidth = np.maximum(-2.0 * lam.real / np.abs(lam), 1e-5) * fn
    top = 2.5 * float(np.max(fn))
    parts = [np.linspace(top / 400, top, 400), (fn[:, None] + bandwidth[:, None] * np.linspace(-40, 40, 161)).ravel()]
    f = np.unique(np.concatenate(parts))
    return f[(f > 0) & (f <= top)]


#: A grid maximum of Re μ is refined when its a_lim is below this factor times the depth asked for:
#: on a grid of half a bandwidth a resonance's peak is underestimated by at most ~25 %.
_GRID_MARGIN = 2.0


def _branch_maxima(tip: _Tip, cut: MillingCut, below_m: float = math.inf) -> list[tuple[float, complex]]:
    """``(ω, μ)`` of the local maxima of Re μ > 0 of each eigenvalue branch of A0·G (the ZOA lobe minima)
    whose a_lim may be below ``below_m`` (m; all: inf).

    The branches are tracked by continuity on :func:`_grid_hz` (:func:`chatterlab.process.milling.zoa_eigenvalues`)
    and each maximum refined between its grid neighbours on the eigenvalue nearest the branch's.
    """
    from scipy import optimize  # ~0.3 s with scipy.special and scipy.fft: where it is used (issue 17)

    f = _grid_hz(tip, cut)
    mu = zoa_eigenvalues(tip.g_many(2 * math.pi * f), cut)
    out = []
    for branch in mu.T:
        re = branch.real
        peaks = (re[1:-1] > 0) & (re[1:-1] >= re[:-2]) & (re[1:-1] > re[2:])
        peaks &= 1.0 / (2.0 * np.where(re[1:-1] > 0, re[1:-1], np.inf)) <= _GRID_MARGIN * below_m
        for i in np.flatnonzero(peaks) + 1:
            near = complex(branch[i])

            def minus_re(x: float, near: complex = near) -> float:
                return -_critical(tip, 2 * math.pi * x, near)[0].real

            fit = optimize.minimize_scalar(
                minus_re, bounds=(f[i - 1], f[i + 1]), method="bounded", options={"xatol": 1e-11 * f[i]}
            )
            omega = 2 * math.pi * float(fit.x)
            out.append((omega, _critical(tip, omega, near)[0]))
    return out


def _lobe_roots(tip: _Tip, cut: MillingCut, speed_rpm: float, below_m: float) -> list[tuple[float, complex, int]]:
    """``(ω, μ, k)`` of every lobe k of each branch that passes through ``speed_rpm`` with a_lim below
    :data:`_GRID_MARGIN` × ``below_m``: the roots of Φ (:func:`_phase`) between grid neighbours where Re μ > 0
    (ε = π + 2 arg μ is continuous there), solved on the eigenvalue nearest the branch's."""
    from scipy import optimize  # ~0.3 s with scipy.special and scipy.fft: where it is used (issue 17)

    f = _grid_hz(tip, cut)
    mu = zoa_eigenvalues(tip.g_many(2 * math.pi * f), cut)
    teeth = cut.tool.teeth
    out = []
    for branch in mu.T:
        valid = branch.real > 0
        h = 60.0 * f / (speed_rpm * teeth) - (math.pi + 2 * np.angle(branch)) / (2 * math.pi)  # = k on lobe k
        for i in np.flatnonzero(valid[:-1] & valid[1:]):
            if 1.0 / (2.0 * max(branch[i].real, branch[i + 1].real)) > _GRID_MARGIN * below_m:
                continue
            lo_k, hi_k = sorted((h[i], h[i + 1]))
            for lobe in range(max(0, math.ceil(lo_k)), math.floor(hi_k) + 1):
                near = complex(branch[i])

                def residual(x: float, lobe: int = lobe, near: complex = near) -> float:
                    return _phase(_critical(tip, 2 * math.pi * x, near)[0], x, speed_rpm, teeth, lobe)

                if residual(f[i]) * residual(f[i + 1]) > 0:
                    continue  # the nearest eigenvalue left the branch between the grid points
                x = float(optimize.brentq(residual, f[i], f[i + 1], xtol=1e-13 * f[i + 1], rtol=1e-15))
                out.append((2 * math.pi * x, _critical(tip, 2 * math.pi * x, near)[0], lobe))
    return out


def _competing(
    context: ModelContext, tip: _Tip, omega_c: float, mu_c: complex, teeth: int, tolerance: float, speed_rpm=None
):
    """The sensitivities at the other branch maxima (at a speed: the other lobes through it) whose a_lim is
    within ``tolerance`` of the limit."""
    a_c = 1.0 / (2.0 * mu_c.real)
    below = a_c * (1.0 + tolerance)
    if speed_rpm is None:
        points: list[tuple[float, complex, int | None]] = [
            (omega, mu, None) for omega, mu in _branch_maxima(tip, context.cut, below)
        ]
    else:
        points = list(_lobe_roots(tip, context.cut, float(speed_rpm), below))
    out = []
    for omega, mu, lobe in sorted(points, key=lambda p: -p[1].real):
        if abs(omega - omega_c) <= 1e-5 * omega_c and abs(mu - mu_c) <= 1e-3 * abs(mu_c):
            continue  # the limit itself (Im μ moves fast with ω at a sharp peak)
        if 1.0 / (2.0 * mu.real) <= below:
            m, v, w = _critical(tip, omega, mu)
            out.append(_sensitivities(context, tip, omega, m, v, w, speed_rpm, lobe, teeth, tolerance))
    return tuple(out)


def milling_sensitivities(
    machine: Machine, cut: MillingCut, *, speed_rpm, with_drive: bool, paths, switch_tolerance: float = 0.02
) -> Sensitivities:
    """:func:`chatterlab.why.sensitivities` of a milling cut (refuses model-data paths)."""
    if paths:
        raise ModelError(
            f"paths: model-data values are not parameters of a milling cut's sensitivities, got {list(paths)}"
        )
    sens = milling_why(
        machine, cut, speed_rpm=speed_rpm, with_drive=with_drive, switch_tolerance=switch_tolerance
    ).sensitivity
    assert sens is not None
    return sens


@dataclass(frozen=True, eq=False)
class MillingWhy:
    """What :func:`milling_why` gives: the limiting mode, its energy split and the sensitivities."""

    limiting: MillingLimitingMode
    energy: EnergySplit
    sensitivity: Sensitivities | None


def _critical_point(tip: _Tip, cut: MillingCut, speed_rpm: float | None):
    """``(ω_c, μ, v, w, lobe)`` of the ZOA limit: at a_lim,min, or on the envelope's lobe at ``speed_rpm``."""
    system = tip.structure if tip.ss is None else tip.ss
    if speed_rpm is None:
        diagram = zoa_lobes(system, cut, speed_rpm=_SEARCH_RPM, n_speeds=16, n_lobes=0, point=tip.point)
        omega = _minimum(tip, float(diagram.chatter_freq_hz_at_min))
        mu, v, w = _critical(tip, omega)
        lobe = None
    else:
        s = float(speed_rpm)
        if not (math.isfinite(s) and s > 0):
            raise ModelError(f"speed_rpm: expected a spindle speed > 0 rpm, got {speed_rpm!r}")
        diagram = zoa_lobes(system, cut, speed_rpm=[s], point=tip.point)
        b_env, f0 = float(diagram.b_lim_envelope_m[0]), float(diagram.chatter_freq_hz_envelope[0])
        if not math.isfinite(b_env):
            raise ModelError(f"speed_rpm: no ZOA lobe reaches {s:g} rpm (the cut is stable at any depth there)")
        lobe = int(diagram.lobe_envelope[0])
        candidates = tip.eigen(2 * math.pi * f0)[0]
        mu0 = complex(candidates[int(np.argmin(np.abs(1.0 / (2.0 * candidates.real) - b_env)))])
        omega = _on_lobe(tip, f0, mu0, s, cut.tool.teeth, lobe)
        mu, v, w = _critical(tip, omega, mu0)
    if not mu.real > 0:
        raise ModelError("cut: Re μ <= 0 at the chatter frequency, so no axial depth chatters")
    return omega, mu, v, w, lobe


def milling_limit(
    structure: Structure, system: Structure | StateSpace, cut: MillingCut, point: str, speed_rpm: float | None
) -> tuple[float, float]:
    """``(a_lim m, f_c Hz)`` of the ZOA limit of ``system`` (on ``structure``): the exact side of a what-if."""
    omega, mu, _, _, _ = _critical_point(_Tip.of(structure, cut, point, system=system), cut, speed_rpm)
    return 1.0 / (2.0 * mu.real), omega / (2 * math.pi)


def milling_why(
    machine: Machine,
    cut: MillingCut,
    *,
    speed_rpm: float | None = None,
    sensitivity: bool = True,
    with_drive: bool = True,
    switch_tolerance: float = 0.02,
) -> MillingWhy:
    """The ZOA limit of ``cut`` on ``machine`` explained (module docstring); used by :func:`chatterlab.why.why`.

    Parameters
    ----------
    machine : Machine
        The model (its structure or assembly, tool point, feed drives).
    cut : MillingCut
        The milling cut (uniform pitch; K_t, K_r in N/m², a_e in m).
    speed_rpm : float, optional
        Spindle speed, rpm: the ZOA envelope there (default: a_lim,min).
    sensitivity : bool
        Add ∂a_lim/∂p for every element parameter (drive constants too) and K_t, K_r, a_e.
    with_drive : bool
        Couple the machine's feed drives (their closed loops are part of G at the tool).
    switch_tolerance : float
        Relative gap of a_lim below which another branch maximum of Re μ (at a speed: another lobe) competes,
        dimensionless.
    """
    if not 0.0 <= float(switch_tolerance) < 1.0:
        raise ModelError(f"switch_tolerance: expected a relative gap in [0, 1), got {switch_tolerance!r}")
    point = machine.point if machine.point is not None else "tool"
    context = ModelContext(machine, cut, with_drive=with_drive)
    tip = _Tip.of(context.structure, cut, point, system=context.system())
    teeth = cut.tool.teeth
    omega, mu, v, w, lobe = _critical_point(tip, cut, speed_rpm)
    limiting = _limiting(tip, cut, point, omega, mu, v, w, speed_rpm, lobe)
    energy = _energy(tip, omega, v, context.assembly)
    sens = None
    if sensitivity:
        sens = _sensitivities(context, tip, omega, mu, v, w, speed_rpm, lobe, teeth, switch_tolerance)
        sens = replace(sens, competing=_competing(context, tip, omega, mu, teeth, switch_tolerance, speed_rpm))
    return MillingWhy(limiting, energy, sens)
