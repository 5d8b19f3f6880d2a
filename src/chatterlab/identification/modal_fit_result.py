"""The result of :func:`~chatterlab.identification.fit_modes`: :class:`ModalFit`, a pole–residue model.

``G_oi(jω) = Σ_r [R_r,oi/(jω − λ_r) + R*_r,oi/(jω − λ*_r)] − L_oi/ω² + U_oi`` (time convention
``e^{+jωt}``; the fitting steps and references are in :mod:`chatterlab.identification.modal_fit`):
its modes, modal constants and stiffnesses, the model file of a driving point, update targets and
the figures.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from chatterlab import _repr
from chatterlab import _validation as v
from chatterlab.dynamics import FRF
from chatterlab.errors import ModelError
from chatterlab.identification._lscf import Stabilization
from chatterlab.identification.updating import ModeTarget

__all__ = ["ModalFit"]

_REAL_MODE_TOL = 0.1  # |Im A|/|A| above which a modal constant is reported as far from a real mode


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


def _index(names: tuple[str, ...], name: str, argument: str) -> int:
    if name not in names:
        raise ModelError(f"{argument}: expected one of the fitted channels {list(names)}, got {name!r}")
    return names.index(name)
