"""Modal parameters from measured FRFs: poles by LSCF with a stabilisation diagram, residues by LSFD.

:func:`fit_modes` takes any :class:`~chatterlab.dynamics.FRF` (receptance, mobility or inertance;
it works in receptance, m/N) and returns a :class:`ModalFit`, the pole–residue model

    G_oi(jω) = Σ_r [ R_r,oi/(jω − λ_r) + R*_r,oi/(jω − λ*_r) ] − L_oi/ω² + U_oi,

time convention ``e^{+jωt}``, ``λ_r = −ζ_r ω_r + jω_r√(1 − ζ_r²)``.  ``L`` (lower residual) stands
for the modes below the band, mass-like; ``U`` (upper residual) for those above it, stiffness-like
(Ewins).  ``residuals="extended"`` (the default) adds the next terms of both expansions,
``c_k (jω)^k`` for ``k = −3`` and ``k = 1, 2`` (real ``c_k``): a strong mode just outside the band
then biases the in-band poles and residues several times less (``docs/modal-fit.md``).  The lower
terms are fitted only when the band starts above 0 Hz.

1. Poles: the least-squares complex-frequency-domain estimator (LSCF; with several inputs the
   poly-reference form "PolyMAX"), a real-coefficient right matrix fraction in ``z = exp(jωΔt)``
   fitted at model orders 1 … ``max_order`` (:mod:`._lscf`).
2. Stabilisation: a pole of order ``q`` is *stable* when the nearest pole of order ``q − 1``
   differs by at most ``freq_tol`` in frequency and ``zeta_tol`` in damping (relative) and, with
   several inputs, its participation vector has ``MAC ≥ mac_min``.  Only *physical* poles count:
   ``0 < ζ < 1`` and ``f_n`` inside the band.  The stable poles of the upper orders are grouped in
   columns (within ``freq_tol``); kept is one pole per column that is stable at ``n_stable`` or more
   of those orders (:func:`._lscf.stable_columns`) — or, with ``n_modes``, the ``n_modes`` most
   significant columns (largest share of the measured FRF).  Without ``n_modes``, modes explaining
   less than 1 % of the misfit energy of every channel are dropped as noise poles.
3. Residues: linear least squares (LSFD) of the model above, channel by channel.
4. Refinement (``refine=True``): the poles are iterated to minimise ``Σ|G − Ĝ|²`` with the residues
   re-solved at every step (variable projection, Levenberg–Marquardt).  It removes the bias of the
   linearised LSCF error under noise; if it does not improve the fit, or moves a pole out of the
   band, the LSCF poles are kept with a warning.

References: P. Guillaume, P. Verboven, S. Vanlanduit, "Frequency-domain maximum likelihood
identification of modal parameters with confidence intervals", ISMA 23, 1998; B. Peeters et al.,
"The PolyMAX frequency-domain method: a new standard for modal parameter estimation?", Shock and
Vibration 11, 2004; D. J. Ewins, *Modal Testing: Theory, Practice and Application*, 2nd ed., 2000
(residual terms, modal constants).
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from types import MappingProxyType
from typing import Literal, NamedTuple

import numpy as np

from chatterlab import _validation as v
from chatterlab.dynamics import FRF
from chatterlab.errors import ModelError
from chatterlab.identification import _lscf
from chatterlab.identification._lscf import PoleStatus, Stabilization, StabilizationCriteria
from chatterlab.identification.modal_fit_result import ModalFit

__all__ = ["ModalFit", "PoleStatus", "Stabilization", "StabilizationCriteria", "fit_modes"]

Residuals = Literal["standard", "extended", "none"]
_POWERS = {"standard": (-2, 0), "extended": (-3, -2, 0, 1, 2), "none": ()}  # residual terms (jω)^k
_DEFAULT_MAX_ORDER = 40  # poles of the highest order (order × inputs); ≥ 2× the modes expected in a band
_NEGLIGIBLE = 0.01  # share of a channel's misfit energy below which a mode counts as noise


# --------------------------------------------------------------------- fitting
def _band(frf: FRF, freq_range_hz, outputs, inputs) -> FRF:
    """The receptance in the band, channels selected; the 0 Hz point of a mobility/inertance dropped."""
    if not isinstance(frf, FRF):
        raise ModelError(f"frf: expected a chatterlab.dynamics.FRF, got {type(frf).__name__}")
    g = frf.select(outputs=outputs, inputs=inputs)
    f = g.freq_hz
    if freq_range_hz is not None:
        try:
            lo, hi = (float(x) for x in freq_range_hz)
        except (TypeError, ValueError):
            raise ModelError(f"freq_range_hz: expected (min, max) in Hz, got {freq_range_hz!r}") from None
        if not (np.isfinite(lo) and np.isfinite(hi) and 0 <= lo < hi):
            raise ModelError(f"freq_range_hz: expected 0 <= min < max (Hz), got {freq_range_hz!r}")
        keep = (f >= lo) & (f <= hi)
    else:
        lo, hi = float(f[0]), float(f[-1])
        keep = np.ones(f.size, dtype=bool)
    if g.form != "receptance":
        keep &= f > 0  # a mobility or inertance says nothing of the receptance at 0 Hz
    if np.count_nonzero(keep) < 2:
        raise ModelError(
            f"freq_range_hz: the band {lo:g}–{hi:g} Hz holds {np.count_nonzero(keep)} frequencies of the FRF "
            f"({f[0]:g}–{f[-1]:g} Hz)"
        )
    cut = FRF(f[keep], g.values[..., keep], g.form, g.outputs, g.inputs)
    return cut.to("receptance")


def fit_modes(
    frf: FRF,
    *,
    freq_range_hz: tuple[float, float] | None = None,
    n_modes: int | None = None,
    max_order: int | None = None,
    outputs: Sequence[str] | None = None,
    inputs: Sequence[str] | None = None,
    residuals: Residuals = "extended",
    refine: bool = True,
    criteria: StabilizationCriteria = StabilizationCriteria(),
) -> ModalFit:
    """Fit a pole–residue modal model to an FRF (LSCF poles, LSFD residues; module docstring).

    Parameters
    ----------
    frf : FRF
        Measured (or computed) FRF, any form; shape (n_outputs, n_inputs, n_freq).
    freq_range_hz : (float, float), optional
        Band to fit, Hz (default: all frequencies).
    n_modes : int, optional
        Keep the ``n_modes`` most significant stable poles (default: every stable pole).
    max_order : int, optional
        Highest LSCF order (an order gives ``order × n_inputs`` poles); default
        ``40 // n_inputs`` (at least 8), lowered to fit the band: the band needs
        ``2·max_order + 1`` frequencies.
    outputs, inputs : sequence of str, optional
        Channels to fit (default: all).
    residuals : {"standard", "extended", "none"}
        ``"standard"``: the upper residual ``U`` and, when the band starts above 0 Hz, the lower
        ``−L/ω²``; ``"extended"`` (default): also ``(jω)^1, (jω)^2`` and ``(jω)^−3`` terms
        (module docstring); ``"none"``: modes only.
    refine : bool
        Refine the poles by variable-projection least squares (step 4).
    criteria : StabilizationCriteria

    Returns
    -------
    ModalFit

    Examples
    --------
    The modes of a synthesized SDOF receptance (500 Hz, ζ = 3 %, k = 2·10⁷ N/m) are recovered:

    >>> from chatterlab.dynamics import Structure, frf
    >>> g = frf(Structure.from_modal([500.0], [0.03], k=[2e7]), np.arange(0.0, 1500.0, 1.0))
    >>> fit = fit_modes(g)
    >>> print(f"{fit.freq_hz[0]:.2f} Hz, zeta {fit.zeta[0]:.4f}, k {fit.modal_stiffness()[0]:.4g} N/m")
    500.00 Hz, zeta 0.0300, k 2e+07 N/m
    """
    _check_options(criteria, n_modes, residuals)
    g = _band(frf, freq_range_hz, outputs, inputs)
    n_out, n_in, n_freq = g.values.shape
    max_order = _max_order(max_order, n_in, n_freq, criteria)
    f_lo, f_hi = float(g.freq_hz[0]), float(g.freq_hz[-1])
    s_out, s_in = _unit_rms_scales(g.values)
    Hs = g.values / s_out[:, None, None] / s_in[None, :, None]
    problem = _Problem(
        omega=g.omega,
        Hc=Hs.reshape(n_out * n_in, n_freq),
        powers=tuple(k for k in _POWERS[residuals] if k >= 0 or f_lo > 0),
        f_lo=f_lo,
        f_hi=f_hi,
    )
    per_order = _lscf.lscf_poles(problem.omega, Hs, range(1, max_order + 1))
    physical, status, chain, stabilization = _stabilization(per_order, f_lo, f_hi, criteria)
    chosen = _chosen_poles(
        per_order, physical, status, chain, problem, n_modes=n_modes, max_order=max_order, criteria=criteria
    )
    chosen, refined = _refined_and_pruned(chosen, problem, n_modes=n_modes, refine=refine)
    return _modal_fit(
        chosen,
        problem,
        g,
        s_out[:, None] * s_in[None, :],
        max_order=max_order,
        refined=refined,
        stabilization=stabilization,
    )


class _Problem(NamedTuple):
    """The scaled fitting problem the steps after the band's selection work on."""

    omega: np.ndarray  # (n_freq,), rad/s
    Hc: np.ndarray  # (n_outputs·n_inputs, n_freq): the receptance per channel, scaled to unit RMS
    powers: tuple[int, ...]  # exponents k of the residual terms c_k (jω)^k that are fitted
    f_lo: float  # band, Hz
    f_hi: float


def _check_options(criteria, n_modes, residuals) -> None:
    """Refuse a ``criteria`` of the wrong type, an ``n_modes`` that is no integer >= 1, an unknown ``residuals``."""
    if not isinstance(criteria, StabilizationCriteria):
        raise ModelError(f"criteria: expected a StabilizationCriteria, got {type(criteria).__name__}")
    if n_modes is not None and (isinstance(n_modes, bool) or not isinstance(n_modes, (int, np.integer)) or n_modes < 1):
        raise ModelError(f"n_modes: expected an integer >= 1, got {n_modes!r}")
    if residuals not in _POWERS:
        raise ModelError(f"residuals: expected one of {list(_POWERS)}, got {residuals!r}")


def _max_order(max_order, n_in: int, n_freq: int, criteria: StabilizationCriteria) -> int:
    """The highest LSCF order: given, or ``40 // n_in`` (at least 8) lowered to the band.

    An order ``q`` needs ``2q + 1`` frequencies (the real-coefficient normal equations of
    :mod:`._lscf`), and the diagram needs more orders than ``criteria.n_stable``.
    """
    limit = (n_freq - 1) // 2
    if max_order is None:
        max_order = min(max(8, _DEFAULT_MAX_ORDER // n_in), limit)
        if max_order < max(2, criteria.n_stable + 1):
            raise ModelError(
                f"freq_range_hz: the band holds {n_freq} frequencies, too few for a stabilisation diagram "
                f"(at least {2 * (criteria.n_stable + 1) + 1} needed)"
            )
    elif isinstance(max_order, bool) or not isinstance(max_order, (int, np.integer)) or max_order < 2:
        raise ModelError(f"max_order: expected an integer >= 2, got {max_order!r}")
    elif max_order > limit:
        raise ModelError(
            f"max_order: {max_order} needs at least {2 * max_order + 1} frequencies in the band, "
            f"freq_range_hz holds {n_freq}"
        )
    if max_order <= criteria.n_stable:
        raise ModelError(f"max_order: expected more than criteria.n_stable = {criteria.n_stable}, got {max_order}")
    return max_order


def _unit_rms_scales(H: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Output and input scales (m/N), shapes (n_outputs,) and (n_inputs,), of ``H`` (n_out, n_in, n_freq).

    ``H / s_out / s_in`` has unit RMS per output and per input: every channel weighs alike in the
    least squares, and the poles do not change.
    """
    s_out = np.sqrt(np.mean(np.abs(H) ** 2, axis=(1, 2)))
    s_in = np.sqrt(np.mean(np.abs(H / s_out[:, None, None]) ** 2, axis=(0, 2)))
    if np.any(s_out == 0) or np.any(s_in == 0):
        raise ModelError("frf: a channel is zero over the whole band; select the channels to fit")
    return s_out, s_in


def _stabilization(per_order, f_lo: float, f_hi: float, criteria: StabilizationCriteria):
    """Step 2: the physical poles of every order (``0 < ζ < 1``, ``f_n`` in the band, Hz), tracked.

    Returns the physical masks (one per order), the stability status and chain lengths of those
    poles (:func:`._lscf.track`), and the :class:`Stabilization` diagram they make.
    """
    physical = []
    for op in per_order:
        fn = np.abs(op.poles) / (2 * np.pi)
        z = -op.poles.real / np.abs(op.poles)
        physical.append((z > 0) & (z < 1) & (fn >= f_lo) & (fn <= f_hi))
    status, chain = _lscf.track(
        per_order, physical, freq_tol=criteria.freq_tol, zeta_tol=criteria.zeta_tol, mac_min=criteria.mac_min
    )
    stabilization = Stabilization(
        order=v.as_readonly(np.concatenate([np.full(s.size, op.order) for op, s in zip(per_order, status)])),
        freq_hz=v.as_readonly(
            np.concatenate([np.abs(op.poles[p]) / (2 * np.pi) for op, p in zip(per_order, physical)])
        ),
        zeta=v.as_readonly(
            np.concatenate([-op.poles[p].real / np.abs(op.poles[p]) for op, p in zip(per_order, physical)])
        ),
        status=v.as_readonly(np.concatenate(status)),
        criteria=criteria,
    )
    return physical, status, chain, stabilization


def _chosen_poles(
    per_order,
    physical,
    status,
    chain,
    problem: _Problem,
    *,
    n_modes: int | None,
    max_order: int,
    criteria: StabilizationCriteria,
) -> np.ndarray:
    """Step 2's choice: one pole (rad/s, Im > 0) per stable column, or the ``n_modes`` most significant; by |λ|."""
    stable_poles = _lscf.stable_columns(
        per_order, physical, status, freq_tol=criteria.freq_tol, n_stable=criteria.n_stable
    )
    if n_modes is None:
        chosen = stable_poles
        if chosen.size == 0:
            raise ModelError(
                f"fit_modes: no pole was stable over {criteria.n_stable} consecutive orders near max_order = "
                f"{max_order} in {problem.f_lo:g}–{problem.f_hi:g} Hz; raise max_order, loosen criteria or give n_modes"
            )
    else:
        # the longest chains of the highest order back the stable poles up
        last = per_order[-1].poles[physical[-1]][np.argsort(-chain[-1], kind="stable")]
        chosen = _most_significant(stable_poles, last, problem, n_modes=n_modes, max_order=max_order, criteria=criteria)
    return chosen[np.argsort(np.abs(chosen))]


def _most_significant(
    stable_poles, last, problem: _Problem, *, n_modes: int, max_order: int, criteria: StabilizationCriteria
) -> np.ndarray:
    """The ``n_modes`` candidates (stable poles first, then ``last``) with the largest share of the FRF.

    The share is the energy of a mode's term summed over the channels (:func:`._lscf.shares`);
    warns when a mode kept was not stable.
    """
    candidates = np.concatenate([stable_poles, last])
    candidates = _lscf.distinct(candidates, freq_tol=criteria.freq_tol, zeta_tol=criteria.zeta_tol)
    candidates = candidates[: max(n_modes, stable_poles.size)]
    if candidates.size < n_modes:
        raise ModelError(
            f"n_modes: asked for {n_modes} modes, the order-{max_order} model has {candidates.size} physical "
            f"poles in {problem.f_lo:g}–{problem.f_hi:g} Hz; raise max_order or ask for fewer modes"
        )
    share = np.sum(_lscf.shares(candidates, problem.omega, problem.Hc, problem.powers)[0], axis=1)
    pick = np.sort(np.argsort(-share, kind="stable")[:n_modes])
    unstable = pick[pick >= stable_poles.size]
    if unstable.size:
        warnings.warn(
            f"fit_modes: {unstable.size} of the {n_modes} modes kept were not stable over "
            f"{criteria.n_stable} orders (at {', '.join(f'{abs(x) / (2 * np.pi):.4g}' for x in candidates[unstable])} Hz)",
            stacklevel=4,  # here ← _chosen_poles ← fit_modes ← its caller
        )
    return candidates[pick]


def _refined_and_pruned(chosen, problem: _Problem, *, n_modes: int | None, refine: bool) -> tuple[np.ndarray, bool]:
    """Step 4 and, without ``n_modes``, the noise poles dropped: the poles (rad/s) and whether refined."""
    refined = False
    if refine:
        chosen, refined = _refined(chosen, problem.omega, problem.Hc, problem.powers, problem.f_lo, problem.f_hi)
    if n_modes is None and (refined or not refine):
        # pruning needs an adequate model: with a mode missing the misfit is no noise level
        energy, noise = _lscf.shares(chosen, problem.omega, problem.Hc, problem.powers)
        # a mode explaining less than 1 % of the misfit energy of every channel fits noise
        weak = np.all(energy < _NEGLIGIBLE * noise[None, :], axis=1)
        if weak.any() and not weak.all():
            chosen = chosen[~weak]
            if refine:
                chosen, refined = _refined(
                    chosen, problem.omega, problem.Hc, problem.powers, problem.f_lo, problem.f_hi
                )
    return chosen, refined


def _modal_fit(
    chosen, problem: _Problem, g: FRF, scale: np.ndarray, *, max_order: int, refined: bool, stabilization: Stabilization
) -> ModalFit:
    """Step 3: residues and residual terms by LSFD for the poles ``chosen``, unscaled, as a :class:`ModalFit`.

    ``scale`` (n_outputs, n_inputs), m/N: the channel scales ``s_out s_in`` of :func:`_unit_rms_scales`.
    """
    n_out, n_in = scale.shape
    res_s, coef_s, misfit = _lscf.lsfd(chosen, problem.omega, problem.Hc, problem.powers)
    scale = scale.ravel()
    residues = (res_s * scale[None, :]).reshape(chosen.size, n_out, n_in)
    err_norm = np.sqrt(np.sum(misfit**2, axis=0))
    rel = (err_norm / np.sqrt(np.sum(np.abs(problem.Hc) ** 2, axis=1))).reshape(n_out, n_in)
    omega_n = np.abs(chosen)
    return ModalFit(
        freq_hz=v.as_readonly(omega_n / (2 * np.pi)),
        damped_freq_hz=v.as_readonly(chosen.imag / (2 * np.pi)),
        zeta=v.as_readonly(-chosen.real / omega_n),
        poles=v.as_readonly(chosen),
        residues=v.as_readonly(residues),
        residual_terms=MappingProxyType(
            {k: v.as_readonly((c * scale).reshape(n_out, n_in)) for k, c in zip(problem.powers, coef_s)}
        ),
        band_hz=(problem.f_lo, problem.f_hi),
        outputs=g.outputs,
        inputs=g.inputs,
        measured=g,
        relative_error=v.as_readonly(rel),
        max_order=int(max_order),
        refined=refined,
        stabilization=stabilization,
    )


def _refined(lam, omega, Hc, powers, f_lo, f_hi) -> tuple[np.ndarray, bool]:
    """Step 4, kept only if it lowers the misfit and leaves every pole in the band and within 10 %
    of its LSCF frequency (else a mode is likely missing, e.g. two closer than ``freq_tol``)."""
    lam_r, r0, r1 = _lscf.refine(lam, omega, Hc, powers)
    fn = np.abs(lam_r) / (2 * np.pi)
    moved = np.abs(np.abs(lam_r) - np.abs(lam)) / np.abs(lam)
    if r1 > r0:
        why = "did not lower the misfit"
    elif np.any((fn < f_lo) | (fn > f_hi)):
        why = f"moved a pole out of the band (to {fn[(fn < f_lo) | (fn > f_hi)][0]:.4g} Hz)"
    elif np.any(moved >= 0.1):
        k = int(np.argmax(moved))
        why = f"moved the pole at {abs(lam[k]) / (2 * np.pi):.4g} Hz to {fn[k]:.4g} Hz"
    else:
        return lam_r[np.argsort(np.abs(lam_r))], True
    warnings.warn(
        f"fit_modes: the pole refinement {why}, a sign of a mode missing from the model; the LSCF poles "
        "are kept (check the stabilisation diagram, give n_modes or a narrower band)",
        stacklevel=4,  # here ← _refined_and_pruned ← fit_modes ← its caller
    )
    return lam, False
