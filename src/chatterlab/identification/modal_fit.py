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
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Literal, NamedTuple

import numpy as np

from chatterlab import _repr
from chatterlab import _validation as v
from chatterlab.dynamics import FRF
from chatterlab.errors import ModelError
from chatterlab.identification import _lscf
from chatterlab.identification._lscf import PoleStatus, Stabilization, StabilizationCriteria
from chatterlab.identification.updating import ModeTarget

__all__ = ["ModalFit", "PoleStatus", "Stabilization", "StabilizationCriteria", "fit_modes"]

Residuals = Literal["standard", "extended", "none"]
_POWERS = {"standard": (-2, 0), "extended": (-3, -2, 0, 1, 2), "none": ()}  # residual terms (jω)^k
_DEFAULT_MAX_ORDER = 40  # poles of the highest order (order × inputs); ≥ 2× the modes expected in a band
_REAL_MODE_TOL = 0.1  # |Im A|/|A| above which a modal constant is reported as far from a real mode
_NEGLIGIBLE = 0.01  # share of a channel's misfit energy below which a mode counts as noise


@dataclass(frozen=True, eq=False)
class ModalFit:
    """Result of :func:`fit_modes`: the pole–residue model of the module docstring.

    Attributes
    ----------
    freq_hz : ndarray, shape (n_modes,)
        Undamped natural frequencies ``|λ_r|/2π``, Hz, ascending.
    damped_freq_hz : ndarray, shape (n_modes,)
        Damped natural frequencies ``Im λ_r/2π``, Hz.
    zeta : ndarray, shape (n_modes,)
        Damping ratios ``−Re λ_r/|λ_r|``.
    poles : ndarray, shape (n_modes,), complex
        ``λ_r`` (Im > 0), rad/s.
    residues : ndarray, shape (n_modes, n_outputs, n_inputs), complex
        ``R_r`` of the receptance, m/(N·s).
    residual_terms : mapping of int to ndarray (n_outputs, n_inputs)
        Real coefficients ``c_k`` of the residual terms ``c_k (jω)^k`` by power ``k``, SI
        (m/N·(rad/s)^−k); ``c_−2 = L`` and ``c_0 = U`` (see :attr:`lower_residual`).
    band_hz : tuple of float
        Lowest and highest frequency used, Hz.
    outputs, inputs : tuple of str
        Channel names of the fitted FRF.
    measured : FRF
        The receptance that was fitted (the band and channels used).
    relative_error : ndarray, shape (n_outputs, n_inputs)
        ``‖G − Ĝ‖/‖G‖`` over the band, per channel (dimensionless).
    max_order : int
        Highest LSCF model order.
    refined : bool
        Whether the poles are the refined ones (step 4) or the LSCF ones.
    stabilization : Stabilization
    """

    freq_hz: np.ndarray
    damped_freq_hz: np.ndarray
    zeta: np.ndarray
    poles: np.ndarray
    residues: np.ndarray
    residual_terms: Mapping[int, np.ndarray]
    band_hz: tuple[float, float]
    outputs: tuple[str, ...]
    inputs: tuple[str, ...]
    measured: FRF
    relative_error: np.ndarray
    max_order: int
    refined: bool
    stabilization: Stabilization = field(repr=False)

    def __repr__(self) -> str:
        return (
            f"ModalFit({self.freq_hz.size} modes {_repr.span(self.freq_hz, 'Hz')}, "
            f"ζ {_repr.span(self.zeta, '%', 100.0, '.3g')}; {_repr.channels(self.outputs, self.inputs)}, "
            f"band {_repr.span(self.band_hz, 'Hz')}, max relative error {100 * np.max(self.relative_error):.3g} %)"
        )

    def __len__(self) -> int:
        return self.freq_hz.size

    @property
    def lower_residual(self) -> np.ndarray:
        """``L`` of the term ``−L/ω²``, m/(N·s²), shape (n_outputs, n_inputs); zero if not fitted."""
        return self.residual_terms.get(-2, np.zeros(self.residues.shape[1:]))

    @property
    def upper_residual(self) -> np.ndarray:
        """``U``, m/N, shape (n_outputs, n_inputs); zero if not fitted."""
        return self.residual_terms.get(0, np.zeros(self.residues.shape[1:]))

    # ----------------------------------------------------------------- model
    def synthesize(self, freq_hz=None, *, residuals: bool = True) -> FRF:
        """The fitted receptance at ``freq_hz`` (default: the fitted frequencies), same channels.

        ``residuals=False`` leaves out the residual terms: the modes alone, as a modal model file
        of :meth:`to_model_data` describes them.

        Parameters
        ----------
        freq_hz : array_like, optional
            Frequencies, Hz, ≥ 0, strictly increasing; default: the fitted ones.
        residuals : bool
            Include the residual terms.
        """
        f = self.measured.freq_hz if freq_hz is None else v.increasing_grid(freq_hz, "freq_hz")
        if f[0] < 0:
            raise ModelError(f"freq_hz: frequencies must be >= 0 Hz, got {f[0]:.6g}")
        omega = 2.0 * np.pi * f
        jw = 1j * omega
        vals = np.zeros(self.residues.shape[1:] + (f.size,), dtype=complex)
        for lam, res in zip(self.poles, self.residues):
            vals += res[..., None] / (jw - lam) + res.conj()[..., None] / (jw - lam.conj())
        if residuals:
            for k, c in self.residual_terms.items():
                if k < 0 and f[0] == 0:
                    raise ModelError("freq_hz: the lower residual terms are infinite at 0 Hz; start above 0 Hz")
                vals += c[..., None] * jw**k
        return FRF(f, vals, "receptance", self.outputs, self.inputs)

    def modal_constants(self) -> np.ndarray:
        """``A_r = 2jω_d,r R_r``, shape (n_modes, n_outputs, n_inputs), complex, 1/kg.

        For a proportionally damped mode the receptance term is ``A_r/(ω_r² − ω² + 2jζ_r ω_r ω)``
        with ``A_r = φ_o φ_i`` (mass-normalised mode shape), real.
        """
        return 2j * self.poles.imag[:, None, None] * self.residues

    def driving_point(self, channel: str | None = None) -> tuple[int, int]:
        """Output and input index of a driving-point channel (same name as output and input).

        Default: the only driving point; a 1×1 FRF counts as one whatever its names.

        Parameters
        ----------
        channel : str, optional
            Driving-point channel (the same name as output and input); default: the only one.
        """
        if len(self.outputs) == len(self.inputs) == 1 and channel in (None, self.outputs[0], self.inputs[0]):
            return 0, 0
        if channel is None:
            common = [o for o in self.outputs if o in self.inputs]
            if len(common) != 1:
                raise ModelError(
                    f"channel: expected the name of a driving point (an output that is also an input), "
                    f"the fit has {common or 'none'}"
                )
            channel = common[0]
        if channel not in self.outputs or channel not in self.inputs:
            raise ModelError(
                f"channel: {channel!r} is not a driving point; outputs {list(self.outputs)}, inputs {list(self.inputs)}"
            )
        return self.outputs.index(channel), self.inputs.index(channel)

    def modal_stiffness(self, channel: str | None = None) -> np.ndarray:
        """Modal stiffness ``k_r = ω_r²/A_r`` at a driving point, N/m, shape (n_modes,).

        ``A_r`` is the modal constant (:meth:`modal_constants`) taken real as ``|A_r| sign(Re A_r)``
        (keeps the resonance peak of a slightly complex mode).  Warns when ``|Im A_r|/|A_r| > 0.1``
        (the mode is far from proportionally damped) or when ``A_r ≤ 0`` (not a driving point).

        Parameters
        ----------
        channel : str, optional
            Driving-point channel (the same name as output and input); default: the only one.
        """
        o, i = self.driving_point(channel)
        A = self.modal_constants()[:, o, i]
        mag = np.abs(A)
        name = f"{self.outputs[o]}/{self.inputs[i]}"
        complexity = np.abs(A.imag) / np.maximum(mag, np.finfo(float).tiny)
        for r in np.flatnonzero(complexity > _REAL_MODE_TOL):
            warnings.warn(
                f"modal_stiffness: mode {r + 1} ({self.freq_hz[r]:.4g} Hz) at {name} has a complex modal constant "
                f"(|Im A|/|A| = {complexity[r]:.2f}): not a proportionally damped mode; k uses |A|",
                stacklevel=2,
            )
        real = np.where(A.real < 0, -mag, mag)
        for r in np.flatnonzero(real <= 0):
            warnings.warn(
                f"modal_stiffness: mode {r + 1} ({self.freq_hz[r]:.4g} Hz) has a modal constant <= 0 at {name}: "
                "not a driving-point FRF (or the sign convention is e^(-jωt))",
                stacklevel=2,
            )
        omega_n = 2.0 * np.pi * self.freq_hz
        with np.errstate(divide="ignore"):
            return omega_n**2 / real

    def to_model_data(
        self,
        channel: str | None = None,
        *,
        point: str | None = None,
        direction: str | None = None,
        c0: float | None = None,
        factor: float = 1.0,
    ) -> dict:
        """Model-file data in the ``kind = "modal"`` schema (``docs/model-file.md``) at a driving point.

        One direction; each mode gets ``freq_hz``, ``zeta`` and ``k`` = :meth:`modal_stiffness`.
        ``point`` and ``direction`` default to the parts of a ``"point.direction"`` channel name
        (else ``"tool"`` and the channel name).  With ``c0`` (N/m²) a ``[cut]`` table is added along
        that direction (``normal = force = [1]``, directional ``factor``).  The residual terms are
        not part of a modal model: check ``synthesize(residuals=False)`` against the measurement.
        Build the model with ``io.model_from_dict``, write it with ``io.dump_model``.

        Parameters
        ----------
        channel : str, optional
            Driving-point channel (the same name as output and input); default: the only one.
        point, direction : str, optional
            Point and direction of the model; default: from the channel name.
        c0 : float, optional
            Cutting force constant, N/m², for a ``[cut]`` table.
        factor : float
            Directional factor of that cut (dimensionless).
        """
        o, i = self.driving_point(channel)
        name = self.outputs[o]
        if point is None or direction is None:
            p, _, d = name.rpartition(".")
            point = point if point is not None else (p or "tool")
            direction = direction if direction is not None else (d or name)
        k = self.modal_stiffness(channel)
        bad = np.flatnonzero(~(k > 0) | ~np.isfinite(k))
        if bad.size:
            raise ModelError(
                f"to_model_data: mode {int(bad[0]) + 1} ({self.freq_hz[bad[0]]:.4g} Hz) has no positive modal "
                f"stiffness at {name} (k = {k[bad[0]]:.4g} N/m); a modal model needs a driving-point FRF"
            )
        modes = [
            {"freq_hz": float(f), "zeta": float(z), "k": float(kr)} for f, z, kr in zip(self.freq_hz, self.zeta, k)
        ]
        data: dict = {"structure": {"kind": "modal", "point": point, "directions": [direction], "modes": modes}}
        if c0 is not None:
            data["cut"] = {"c0": float(c0), "normal": [1.0], "force": [1.0], "factor": float(factor)}
        return data

    def targets(self, *, shapes: bool = False, reference: str | None = None) -> list[ModeTarget]:
        """One :class:`~chatterlab.identification.ModeTarget` (f, ζ) per mode, for ``update_model``.

        ``shapes=True`` adds the mode shape at the outputs (the modal-constant column of input
        ``reference``, default the first) for pairing by MAC; the output names must then be
        channels of the model being updated.

        Parameters
        ----------
        shapes : bool
            Add each mode's shape at the outputs.
        reference : str, optional
            Input whose modal-constant column gives the shapes; default: the first.
        """
        i = 0 if reference is None else _index(self.inputs, reference, "reference")
        A = self.modal_constants()
        return [
            ModeTarget(
                float(self.freq_hz[r]),
                float(self.zeta[r]),
                label=f"mode {r + 1}",
                shape=A[r, :, i] if shapes else None,
                shape_channels=self.outputs if shapes else (),
            )
            for r in range(len(self))
        ]

    def to_dict(self) -> dict:
        """Plain-Python form (JSON-ready); complex arrays as ``{"real": …, "imag": …}``."""
        try:
            o, i = self.driving_point()
        except ModelError:
            stiffness = None
        else:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # the same doubts were raised where the fit was used
                stiffness = {"channel": self.outputs[o], "k_n_per_m": self.modal_stiffness().tolist()}
        return {
            "method": "LSCF poles, LSFD residues" + (", refined poles" if self.refined else ""),
            "band_hz": list(self.band_hz),
            "outputs": list(self.outputs),
            "inputs": list(self.inputs),
            "freq_hz": self.freq_hz.tolist(),
            "damped_freq_hz": self.damped_freq_hz.tolist(),
            "zeta": self.zeta.tolist(),
            "poles": {"real": self.poles.real.tolist(), "imag": self.poles.imag.tolist()},
            "residues": {"real": self.residues.real.tolist(), "imag": self.residues.imag.tolist()},
            "lower_residual": self.lower_residual.tolist(),
            "upper_residual": self.upper_residual.tolist(),
            "residual_terms": {str(k): c.tolist() for k, c in self.residual_terms.items()},
            "modal_stiffness": stiffness,
            "relative_error": self.relative_error.tolist(),
            "max_order": self.max_order,
            "stabilization": self.stabilization.to_dict(),
        }

    # ----------------------------------------------------------------- plots
    def plot(
        self, ax=None, *, kind: Literal["bode", "re_im"] = "bode", output: str | None = None, input: str | None = None
    ):
        """Measured and fitted FRF of one channel (``kind="bode"`` or ``"re_im"``); returns two axes.

        Parameters
        ----------
        ax : array of two matplotlib Axes, optional
            Axes to draw on; default: a new figure.
        kind : {"bode", "re_im"}
            Magnitude and phase, or real and imaginary parts.
        output, input : str, optional
            Channel drawn; default: the first output and input.
        """
        import matplotlib.pyplot as plt

        if kind not in ("bode", "re_im"):
            raise ModelError(f"kind: expected 'bode' or 're_im', got {kind!r}")
        if ax is None:
            _, ax = plt.subplots(2, 1, sharex=True, figsize=(8, 5.5))
        ax = np.atleast_1d(ax)
        o = _index(self.outputs, output, "output") if output else 0
        i = _index(self.inputs, input, "input") if input else 0
        f = self.measured.freq_hz
        for h, style, label in (
            (self.measured.values[o, i], "-", "measured"),
            (self.synthesize().values[o, i], "--", "fit"),
        ):
            if kind == "bode":
                ax[0].semilogy(f, np.abs(h), style, label=label)
                ax[1].plot(f, np.degrees(np.angle(h)), style, label=label)
            else:
                ax[0].plot(f, h.real, style, label=label)
                ax[1].plot(f, h.imag, style, label=label)
        ax[0].set_ylabel("|G| [m/N]" if kind == "bode" else "Re G [m/N]")
        ax[1].set_ylabel("phase [deg]" if kind == "bode" else "Im G [m/N]")
        ax[-1].set_xlabel("frequency [Hz]")
        for a in ax:
            for fr in self.freq_hz:
                a.axvline(fr, color="0.7", lw=0.8, zorder=0)
            a.grid(True, alpha=0.3)
        ax[0].set_title(f"{self.outputs[o]} / {self.inputs[i]}: {len(self)} modes")
        ax[0].legend(loc="best", fontsize="small")
        return ax

    def plot_stabilization(self, ax=None):
        """Stabilisation diagram over the FRF magnitude (sum of the normalised |G| of all channels).

        Parameters
        ----------
        ax : matplotlib Axes, optional
            Axes to draw on; default: a new figure.
        """
        ax = self.stabilization.plot(ax)
        g = np.abs(self.measured.values)
        norm = np.sqrt(np.mean(g**2, axis=-1, keepdims=True))
        twin = ax.twinx()
        ax.set_zorder(twin.get_zorder() + 1)  # the poles over the FRF curve
        ax.patch.set_visible(False)
        twin.semilogy(
            self.measured.freq_hz, np.sum(g / np.where(norm > 0, norm, 1.0), axis=(0, 1)), color="0.3", lw=0.8
        )
        twin.set_ylabel("Σ |G|/rms(|G|)")
        for fr in self.freq_hz:
            ax.axvline(fr, color="tab:green", lw=0.8, ls="--")
        ax.set_xlim(*self.band_hz)
        return ax


# --------------------------------------------------------------------- fitting
def _index(names: tuple[str, ...], name: str, argument: str) -> int:
    if name not in names:
        raise ModelError(f"{argument}: expected one of the fitted channels {list(names)}, got {name!r}")
    return names.index(name)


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
