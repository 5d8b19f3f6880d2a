"""The characteristic function χ(λ) = 1 + k·G_y(λ)·(1 − e^{−λT}) from poles and residues, vectorised.

``G_y(λ) = Σ_i r_i / (λ − λ_i)`` (no feedthrough: the delay equation is retarded), ``k = C0·b``,
``T = 60/speed_rpm``.  Three tools for the exact roots of the delay equation, none of whose costs is
an eigenproblem growing with the delay:

* :meth:`Chi.newton` — Newton on χ from many starts at once;
* :meth:`Chi.phase_starts` — starts from the roots' phase condition on the imaginary axis: a root
  ``λ = σ + jω`` obeys ``e^{−λT} = w(λ)``, ``w = 1 + 1/(k G_y)``; with ``w(jω)`` for ``w(λ)``,
  ``ωT + arg w(jω) = 2πN`` and ``σ = −ln|w(jω)|/T`` (exact as σ → 0, i.e. at low speed or near the
  stability limit, where the collocation is dearest);
* :meth:`Chi.zeros_right_of` — the argument principle: the number of zeros of χ with ``Re λ > σ``
  is ``P − Φ/π``, P the poles λ_i right of the line and Φ the change of ``arg χ(σ + jω)`` for
  ω from 0 to ∞ (χ is real on the real axis, so the lower half-line gives the same).  The change
  is certified interval by interval: on ``[ω_a, ω_b]``, ``|χ'| ≤ L`` from the distances of the
  poles to the segment, and ``L·(ω_b − ω_a) < |χ(ω_b)|`` keeps χ in a disc that excludes 0, so the
  change there is the principal angle of ``χ_b/χ_a``; other intervals are split.  Beyond
  ``ω_top`` the bound ``|χ − 1| ≤ 1/2`` closes the count.
"""

from __future__ import annotations

import math

import numpy as np

_OVERFLOW = -700.0  # Re λ·T below this: e^{−λT} overflows; Newton started far left gives up
_MAX_EVALUATIONS = 400_000  # χ values the winding count may use before it declares the line uncertain
_CHUNK = 2048  # values per block of the (values, poles) temporaries


class Chi:
    """χ and the tools above for poles ``poles`` (1/s), residues ``residues`` (m/(N·s)), k (N/m), T (s).

    ``coupled`` marks the poles that G_y sees (the others, of negligible residue, are no poles of χ).
    """

    def __init__(self, poles: np.ndarray, residues: np.ndarray, coupled: np.ndarray, k: float, T: float) -> None:
        self.poles, self.residues, self.coupled, self.k, self.T = poles, residues, coupled, k, T

    def at(self, delay_s: float, k: float) -> Chi:
        """The same system at another delay (s) and gain k (N/m)."""
        return Chi(self.poles, self.residues, self.coupled, k, delay_s)

    def values(self, lam: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``χ(λ)``, ``χ'(λ)``, ``G_y(λ)`` and ``G_y'(λ)`` for a 1-D array ``lam``."""
        g = np.empty(lam.shape, dtype=complex)
        dg = np.empty(lam.shape, dtype=complex)
        for start in range(0, lam.size, _CHUNK):
            inv = 1.0 / (lam[start : start + _CHUNK, None] - self.poles)
            term = self.residues * inv
            g[start : start + _CHUNK] = term.sum(axis=1)
            dg[start : start + _CHUNK] = -(term * inv).sum(axis=1)
        e = np.exp(-lam * self.T)
        return 1.0 + self.k * g * (1.0 - e), self.k * (dg * (1.0 - e) + g * self.T * e), g, dg

    def gain(self, lam: np.ndarray) -> np.ndarray:
        """``G_y(λ)`` alone for a 1-D array ``lam``, m/N."""
        g = np.empty(lam.shape, dtype=complex)
        for start in range(0, lam.size, _CHUNK):
            g[start : start + _CHUNK] = (self.residues / (lam[start : start + _CHUNK, None] - self.poles)).sum(axis=1)
        return g

    def chi(self, lam: np.ndarray) -> np.ndarray:
        """``χ(λ)`` alone for a 1-D array ``lam`` (half the work of :meth:`values`)."""
        return 1.0 + self.k * self.gain(lam) * (1.0 - np.exp(-lam * self.T))

    def newton(self, starts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Roots polished from ``starts`` (Im ≥ 0, distinct, unsorted) and their |χ|.

        Starts that run off into the far left half-plane or do not reach |χ| < 1e-8 are dropped.
        """
        z = np.asarray(starts, dtype=complex).copy()
        active = np.ones(z.size, dtype=bool)
        lost = np.zeros(z.size, dtype=bool)
        with np.errstate(all="ignore"):
            for iteration in range(60):
                idx = np.flatnonzero(active)
                if idx.size == 0:
                    break
                chi, dchi, _, _ = self.values(z[idx])
                step = chi / dchi
                bad = ~np.isfinite(step) | ((z[idx] - step).real * self.T < _OVERFLOW)
                # From a start in its basin Newton converges in 4–8 steps (slower next to a nearly
                # double root); after 25 only those close to a root go on.
                bad |= (iteration >= 25) & ~(np.abs(chi) < 1e-4)
                lost[idx[bad]] = True
                active[idx[bad]] = False
                good = idx[~bad]
                z[good] -= step[~bad]
                done = np.abs(step[~bad]) <= 1e-14 * np.maximum(np.abs(z[good]), 1.0)
                active[good[done]] = False
            keep = np.flatnonzero(~lost)
            residual = np.abs(self.values(z[keep])[0])
        ok = residual < 1e-8
        roots, residual = z[keep][ok], residual[ok]
        roots = np.where(roots.imag < 0, roots.conj(), roots)
        order = np.argsort(-roots.real, kind="stable")
        roots, residual = roots[order], residual[order]
        # Drop repeats of a root reached from several starts (keep the first, rightmost).
        close = np.abs(roots[:, None] - roots[None, :]) <= 1e-8 * np.maximum(np.abs(roots), 1.0)[:, None]
        distinct = ~np.any(np.triu(close, 1), axis=0)
        return roots[distinct], residual[distinct]

    def followed(self, before: Chi, roots: np.ndarray) -> np.ndarray:
        """Starts for this χ from ``roots`` of χ at another delay and gain (``before``).

        A root obeys ``h(λ) = λT + Log w(λ) + 2πjN = 0``, ``w = 1 + 1/(k G_y)``, with an integer N
        (its member of the family).  N is read at the old root; Newton on h — nearly linear in λ,
        ``h' = T + w'/w``, so it converges where Newton on χ, sharp near lightly damped modes,
        runs off — then follows that member and its neighbours N ± 1 (a root may enter between
        two tracked ones) to this T and k.  The results are roots of χ up to Newton's last step.
        """
        if roots.size == 0:
            return roots
        with np.errstate(all="ignore"):
            log_w = np.log(1.0 + 1.0 / (before.k * before.gain(roots)))
            family = np.round((-roots.imag * before.T - log_w.imag) / (2 * np.pi))
            n = (family[:, None] + np.array([0.0, -1.0, 1.0])).ravel()
            z = np.repeat(roots, 3)
            active = np.arange(z.size)
            for _ in range(12):  # a followed member converges in 3–6 steps; others are left to the count
                _, _, g, dg = self.values(z[active])
                w = 1.0 + 1.0 / (self.k * g)
                step = (z[active] * self.T + np.log(w) + 2j * np.pi * n[active]) / (self.T - dg / (self.k * g * g * w))
                finite = np.isfinite(step)
                z[active[~finite]] = np.nan
                z[active[finite]] -= step[finite]
                small = np.abs(step[finite]) <= 1e-12 * np.maximum(np.abs(z[active[finite]]), 1.0)
                active = active[finite][~small]
                if active.size == 0:
                    break
        return z[np.isfinite(z) & (z.real * self.T > _OVERFLOW)]

    def near_pole_starts(self) -> np.ndarray:
        """First-order zero of χ next to each coupled pole with Im ≥ 0 (a start for Newton)."""
        upper = self.poles[self.coupled].imag >= 0
        starts = self.near_pole_zeros()[upper]
        return starts[np.isfinite(starts)]

    def near_pole_zeros(self) -> np.ndarray:
        """First-order zero of χ next to each coupled pole (in the order of ``poles[coupled]``).

        With ``G_y = r_p/(λ − λ_p) + G_rest``: ``λ − λ_p ≈ −k r_p ℓ / (1 + k ℓ G_rest(λ_p))``, ℓ = 1 − e^{−λ_p T}.
        """
        idx = np.flatnonzero(self.coupled)
        lam_p, r_p = self.poles[idx], self.residues[idx]
        with np.errstate(all="ignore"):
            diff = lam_p[:, None] - self.poles
            diff[np.arange(idx.size), idx] = np.inf  # leaves λ_p's own term out of G_rest
            g_rest = (self.residues / diff).sum(axis=1)
            lag = 1.0 - np.exp(-lam_p * self.T)
            return lam_p - self.k * r_p * lag / (1.0 + self.k * lag * g_rest)

    def unresolved_poles(self, roots: np.ndarray) -> np.ndarray:
        """Coupled poles whose zero of χ lies closer than rounding lets Newton see, and is not in ``roots``.

        Such a pole (a residue ~1e-15 of the largest: a drive or a mode the cut barely sees) and its
        zero, within ``1e-8·|λ_p|`` of each other, are one pair for the winding count; the pair
        counts as a zero where the pole lies.  ``roots`` (Im ≥ 0) are the zeros found.
        """
        poles = self.poles[self.coupled]
        zeros = self.near_pole_zeros()
        shift = np.abs(zeros - poles)
        tiny = np.flatnonzero(~(shift > 1e-8 * np.maximum(np.abs(poles), 1.0)))
        if tiny.size == 0:
            return poles[tiny]
        every = np.concatenate([roots, roots.conj()])
        if every.size == 0:
            return poles[tiny]
        near = np.min(np.abs(every[None, :] - zeros[tiny, None]), axis=1)
        found = near <= np.maximum(10.0 * shift[tiny], 1e-12 * np.maximum(np.abs(poles[tiny]), 1.0))
        return poles[tiny[~found]]

    def phase_starts(self, count: int, sigma: float = 0.0) -> np.ndarray:
        """The ``count`` rightmost root estimates from the phase condition on the line Re λ = ``sigma``.

        ``w`` is taken at ``sigma + jω`` (1/s): the estimates are best for roots near that line.  The
        grid spans 0…2.5× the largest |λ_i| of the poles with the largest peaks (or further, where
        |k G_y| is still ≥ 0.02), 8 points per 2π/T
        (one turn of e^{−jωT}) and 13 across each resonance (±6 |Re λ_i − σ|).  Real roots, which
        the phase condition does not see, start from the sign changes of χ on the real axis.
        """
        peak = np.abs(self.residues) / np.maximum(np.abs(self.poles.real), 1e-12 * np.maximum(np.abs(self.poles), 1.0))
        strong = self.coupled & (peak >= 1e-3 * np.max(peak, initial=0.0))
        if not np.any(strong):
            return np.empty(0, dtype=complex)
        top = 2.5 * float(np.max(np.abs(self.poles[strong])))
        # A wide cut has roots far above the modes, up to where |k G_y| ~ 1 ("the cut's mode"):
        # the grid reaches 1.5× the last frequency where |k G_y(jω)| ≥ 0.02 (on a log grid).
        probe = np.geomspace(top, max(top, 4 * self.k * float(np.abs(self.residues).sum()) + top), 48)
        with np.errstate(all="ignore"):
            loud = probe[np.abs(self.k * self.gain(1j * probe)) >= 0.02]
        top = max(top, 1.5 * float(np.max(loud, initial=0.0)))
        n_uniform = min(int(math.ceil(top * self.T * 8 / (2 * np.pi))) + 64, _MAX_EVALUATIONS // 4)
        resonant = self.poles[strong & (self.poles.imag > 0)]
        width = np.maximum(np.abs(resonant.real - sigma), 1e-9 * np.abs(resonant))
        local = resonant.imag[:, None] + width[:, None] * np.linspace(-6.0, 6.0, 13)
        omega = np.unique(np.concatenate([np.linspace(0.0, top, n_uniform), local.ravel()]))
        omega = omega[(omega > 0) & (omega <= top)]
        with np.errstate(all="ignore"):
            w = 1.0 + 1.0 / (self.k * self.gain(sigma + 1j * omega))
            phase = (omega * self.T + np.unwrap(np.angle(w))) / (2 * np.pi)
            log_w = np.log(np.abs(w))
        turns = np.floor(phase)
        cross = np.flatnonzero(np.isfinite(phase[:-1]) & np.isfinite(phase[1:]) & (turns[1:] != turns[:-1]))
        # Every multiple of 2π between two samples (rarely more than one): interpolate ω and ln|w|.
        lo, hi = np.minimum(turns[cross], turns[cross + 1]), np.maximum(turns[cross], turns[cross + 1])
        per = (hi - lo).astype(int)
        i = np.repeat(cross, per)
        level = np.repeat(lo, per) + 1 + (np.arange(i.size) - np.repeat(np.cumsum(per) - per, per))
        t = (level - phase[i]) / (phase[i + 1] - phase[i])
        om = omega[i] + t * (omega[i + 1] - omega[i])
        est = -(log_w[i] + t * (log_w[i + 1] - log_w[i])) / self.T + 1j * om
        est = est[np.isfinite(est) & (est.real * self.T > _OVERFLOW)]
        return np.concatenate([est[np.argsort(-est.real)][:count], self._real_axis_starts(top)])

    def _real_axis_starts(self, top: float) -> np.ndarray:
        """Sign changes of χ (real there) on the real axis from −top (bounded by the overflow) to right of every pole."""
        right = max(float(np.max(self.poles.real, initial=0.0)), 0.0) + 10.0 / self.T
        x = np.linspace(max(-top, 0.5 * _OVERFLOW / self.T), right, 200)
        with np.errstate(all="ignore"):
            value = self.chi(x.astype(complex)).real
        change = np.flatnonzero(np.isfinite(value[:-1]) & np.isfinite(value[1:]) & (value[:-1] * value[1:] < 0))
        t = value[change] / (value[change] - value[change + 1])
        return (x[change] + t * (x[change + 1] - x[change])).astype(complex)

    def zeros_right_of(self, sigma: float) -> int | None:
        """Number of zeros of χ with Re λ > ``sigma`` (1/s), conjugates and multiplicities counted.

        None when the count cannot be certified within the evaluation budget (a zero or a pole
        too close to the line, or e^{−σT} overflowing).
        """
        T, k = self.T, self.k
        if sigma * T < _OVERFLOW:
            return None
        decay = math.exp(-sigma * T)  # |e^{−λT}| on the line
        abs_r = np.abs(self.residues)
        imag = self.poles.imag
        # Beyond ω_top every |λ − λ_i| ≥ ω − max Im λ_i ≥ 2kΣ|r|(1 + e^{−σT}), so |χ − 1| ≤ 1/2.
        omega_top = max(float(np.max(imag, initial=0.0)), 0.0) + 2 * k * float(abs_r.sum()) * (1 + decay) + 1.0
        n0 = int(min(max(16, math.ceil(omega_top * T / np.pi)), _MAX_EVALUATIONS // 4))
        # Around each pole the segments must shrink to about its distance to the line: start
        # with a geometric cluster there.
        near = self.coupled & (imag >= 0) & (imag <= omega_top)
        spread = np.abs(self.poles.real[near] - sigma)[:, None] * np.array(
            [-8.0, -4.0, -2.0, -1.0, -0.5, 0.0, 0.5, 1.0, 2.0, 4.0, 8.0]
        )
        cluster = (imag[near][:, None] + spread).ravel()
        nodes = np.unique(
            np.concatenate([np.linspace(0.0, omega_top, n0 + 1), cluster[(cluster > 0) & (cluster < omega_top)]])
        )
        chi_nodes = self.chi(sigma + 1j * nodes)
        a, b, chi_a, chi_b = nodes[:-1], nodes[1:], chi_nodes[:-1], chi_nodes[1:]
        evaluations, phase = nodes.size, 0.0
        dx2 = (self.poles.real - sigma) ** 2
        r_sum = float(abs_r.sum())
        while a.size:
            # On each segment, ψ = χ·(λ − λ_p), λ_p the nearest pole, is free of that pole's blow-up:
            # ψ' = 1 + k[T e^{−λT}(r_p + u G_rest) + (1 − e^{−λT})(G_rest + u G_rest')], u = λ − λ_p,
            # with |G_rest'| ≤ Σ'|r_i|/d_i² = s2, |G_rest| ≤ √(Σ'|r_i|·s2) (Cauchy–Schwarz), d_i the
            # distance of pole i to the segment, |u| ≤ U (its largest at an end), |e^{−λT}| = e^{−σT}.
            # Where ψ stays in a disc without 0, arg χ changes by Δarg ψ − Δarg u, each below π; else
            # where χ itself does (the bound on χ'), by the principal angle of χ_b/χ_a.
            s2, nearest, d_near = np.empty(a.size), np.empty(a.size, dtype=int), np.empty(a.size)
            for start in range(0, a.size, _CHUNK):
                sl = slice(start, start + _CHUNK)
                dy = np.maximum(0.0, np.maximum(a[sl, None] - imag, imag - b[sl, None]))
                dist2 = dy * dy + dx2
                nearest[sl] = np.argmin(dist2, axis=1)
                d_near[sl] = dist2[np.arange(dist2.shape[0]), nearest[sl]]
                dist2[np.arange(dist2.shape[0]), nearest[sl]] = np.inf
                with np.errstate(divide="ignore"):
                    s2[sl] = (1.0 / dist2) @ abs_r
            pole, r_near = self.poles[nearest], abs_r[nearest]
            u_a, u_b = sigma + 1j * a - pole, sigma + 1j * b - pole
            big_u = np.maximum(np.abs(u_a), np.abs(u_b))
            s1 = np.sqrt(np.maximum(r_sum - r_near, 0.0) * s2)
            psi_a, psi_b = chi_a * u_a, chi_b * u_b
            with np.errstate(divide="ignore", invalid="ignore"):
                bound_psi = 1.0 + k * (T * decay * (r_near + big_u * s1) + (1 + decay) * (s1 + big_u * s2))
                need_psi = np.where(d_near > 0, bound_psi * (b - a) / np.maximum(np.abs(psi_a), np.abs(psi_b)), np.inf)
                # The plain bound on χ' (all poles, s2 + r_p/d_p²) is the better one on long segments.
                s2_all = s2 + r_near / d_near
                bound_chi = k * (s2_all * (1 + decay) + np.sqrt(r_sum * s2_all) * T * decay)
                need_chi = bound_chi * (b - a) / np.maximum(np.abs(chi_a), np.abs(chi_b))
            by_psi = need_psi < need_chi
            need = np.where(by_psi, need_psi, need_chi)
            ok = need < 1.0
            turn = np.where(by_psi, np.angle(psi_b / psi_a) - np.angle(u_b / u_a), np.angle(chi_b / chi_a))
            phase += float(np.sum(turn[ok]))
            a, b, chi_a, chi_b, need = a[~ok], b[~ok], chi_a[~ok], chi_b[~ok], need[~ok]
            if a.size == 0:
                break
            # Split each interval into about as many pieces as the bound asks for: 2…16, or 8…64 when
            # few are left (near a zero or a pole, where each level gains little; levels cost more).
            low, high = (2, 16) if a.size > 64 else (8, 64)
            pieces = np.where(need < high, np.ceil(2.0 * need), high).clip(low, high).astype(int)  # nan: high
            evaluations += int(np.sum(pieces - 1))
            if evaluations > _MAX_EVALUATIONS or np.any(b - a < 1e-13 * omega_top):
                return None
            owner = np.repeat(np.arange(a.size), pieces)
            j = np.arange(owner.size) - np.repeat(np.cumsum(pieces) - pieces, pieces)  # 0 … pieces − 1
            last = j == pieces[owner] - 1
            left = a[owner] + (b - a)[owner] * (j / pieces[owner])
            chi_left = chi_a[owner]
            inner = j > 0
            chi_left[inner] = self.chi(sigma + 1j * left[inner])
            right = np.where(last, b[owner], np.append(left[1:], 0.0))
            chi_right = np.where(last, chi_b[owner], np.append(chi_left[1:], 0.0))
            a, b, chi_a, chi_b = left, right, chi_left, chi_right
        phase -= float(np.angle(chi_nodes[-1]))  # from ω_top to ∞, where χ → 1 inside |χ − 1| ≤ 1/2
        poles_right = int(np.count_nonzero(self.coupled & (self.poles.real > sigma)))
        zeros = poles_right - phase / np.pi
        if not np.isfinite(zeros) or abs(zeros - round(zeros)) > 1e-6:
            return None
        return int(round(zeros))


def conjugate_count(roots: np.ndarray) -> int:
    """Zeros in the whole plane that ``roots`` (Im ≥ 0) stand for: 2 for a complex root, 1 for a real one."""
    real = np.abs(roots.imag) <= 1e-8 * np.maximum(np.abs(roots), 1.0)
    return int(2 * roots.size - np.count_nonzero(real))
