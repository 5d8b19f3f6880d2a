"""Frequency response functions (paper eq. 15) and the :class:`FRF` result.

Time convention ``e^{+jωt}``: an SDOF receptance is ``1/(k - mω² + jcω)`` and its imaginary part
is negative at resonance.  FRF arrays are always 3-D, ``(n_outputs, n_inputs, n_freq)``.

Forms (``u`` displacement, ``F`` force):

* ``receptance`` ``G = u/F`` in m/N,
* ``mobility``  ``jω G`` in m/(s·N),
* ``inertance`` ``-ω² G`` in m/(s²·N) (the paper's Figs. 6–8).

Three paths compute ``C (jωI - A)⁻¹ B + D``:

* ``method="modal"`` (default): superposition of the complex modes of the first-order form,
  ``Σ_k (C v_k)(w_kᵀ B)/(jω - λ_k)`` — one eigen-decomposition, then O(n) work per frequency;
* ``method="band"``: the band-limited model of :mod:`chatterlab.dynamics.band_limited` — the
  modes up to ``mode_cutoff`` × the highest frequency by sparse Arnoldi, plus residual
  flexibility — for large (sparse) structures; its error, measured by direct sparse solves, is
  reported as :attr:`FRF.accuracy`.  ``method="auto"`` (default) takes it above
  :data:`~chatterlab.dynamics.band_limited.BAND_LIMITED_MIN_DOF` DOFs, ``"modal"`` below;
* ``method="direct"``: a linear solve of ``(K - ω²M + jωD) X = Pᵀ`` (or ``(jωI - A) X = B``)
  at every frequency — slow, obvious, the reference of the tests.

The modal path checks itself against a direct solve at six frequencies.  When they differ by
more than 1e-9 (a nearly defective system: a free rigid-body axis, a critically damped mode) the
ill-conditioned eigenvalues are split off into a small block solved directly
(:func:`_split_modal`); only if that fails too does it fall back to the direct path, with a warning.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Literal

import numpy as np

from chatterlab import _repr
from chatterlab import _validation as v
from chatterlab._lazy import lazy_module
from chatterlab._threads import small_blas
from chatterlab.dynamics._eigen import eig, first_order, state_count
from chatterlab.dynamics._rigid import elastic_static_receptance, free_motion
from chatterlab.dynamics.band_limited import (
    DEFAULT_MODE_CUTOFF,
    BandAccuracy,
    band_limited_model,
    check_accuracy,
    takes_band,
)
from chatterlab.dynamics.bordered import BorderedStructure
from chatterlab.dynamics.statespace import StateSpace
from chatterlab.dynamics.structure import Structure
from chatterlab.errors import ModelError

linalg = lazy_module("scipy.linalg")  # imported at first use (chatterlab._lazy)

__all__ = ["FRF", "Form", "frf", "FORM_UNITS"]

Form = Literal["receptance", "mobility", "inertance"]
FORM_UNITS: dict[str, str] = {"receptance": "m/N", "mobility": "m/(s·N)", "inertance": "m/(s²·N)"}
_POWER = {"receptance": 0, "mobility": 1, "inertance": 2}  # power of jω relative to receptance
# A dimensionless transfer (e.g. y/y0 of the regenerative loop, eq. 6): no force input, so it has no
# receptance/mobility/inertance form to convert to and no FRF file format holds it.
RATIO: Literal["ratio"] = "ratio"


@dataclass(frozen=True, eq=False)
class FRF:
    """Frequency response data.

    Parameters
    ----------
    freq_hz : ndarray, shape (n_freq,)
        Strictly increasing frequencies, Hz (≥ 0).
    values : ndarray, shape (n_outputs, n_inputs, n_freq), complex
        Response per unit input, in the unit of ``form``.
    form : {"receptance", "mobility", "inertance", "ratio"}
        ``"ratio"``: a dimensionless transfer (unit ``"1"``), e.g. :func:`~chatterlab.process.regenerative_loop`.
    outputs, inputs : tuple of str
        Channel names, e.g. ``("tool.u",)``.
    accuracy : BandAccuracy or None
        For a band-limited FRF (``frf(method="band")``): its error measured by direct solves,
        ``accuracy.estimate`` relative to the largest ``|H|`` (dimensionless); None otherwise.
    """

    freq_hz: np.ndarray
    values: np.ndarray
    form: Form | Literal["ratio"] = "receptance"
    outputs: tuple[str, ...] = ()
    inputs: tuple[str, ...] = ()
    accuracy: BandAccuracy | None = None

    def __repr__(self) -> str:
        band = f"; band-limited, error {self.accuracy.estimate:.2g} of max |H|" if self.accuracy else ""
        return (
            f"FRF({self.form} {self.unit}, {_repr.channels(self.outputs, self.inputs)}, "
            f"{self.freq_hz.size} freqs {_repr.span(self.freq_hz, 'Hz')}{band})"
        )

    def __post_init__(self) -> None:
        f = v.increasing_grid(self.freq_hz, "freq_hz")
        if f[0] < 0:
            raise ModelError(f"freq_hz: frequencies must be >= 0 Hz, got {f[0]:.6g}")
        vals = np.asarray(self.values, dtype=complex)
        if vals.ndim != 3:
            raise ModelError(f"values: expected shape (n_outputs, n_inputs, n_freq), got {vals.shape}")
        if vals.shape[2] != f.size:
            raise ModelError(f"values: last axis must match freq_hz ({f.size}), got {vals.shape}")
        if not np.all(np.isfinite(vals)):
            raise ModelError("values: contains NaN or infinite entries")
        if self.form not in _POWER and self.form != RATIO:
            raise ModelError(f"form: expected one of {[*_POWER, RATIO]}, got {self.form!r}")
        outs = tuple(self.outputs) or tuple(f"y{i + 1}" for i in range(vals.shape[0]))
        ins = tuple(self.inputs) or tuple(f"u{i + 1}" for i in range(vals.shape[1]))
        if len(set(outs)) != len(outs) or len(set(ins)) != len(ins):
            raise ModelError(f"outputs/inputs: names must be unique, got {list(outs)} and {list(ins)}")
        if len(outs) != vals.shape[0] or len(ins) != vals.shape[1]:
            raise ModelError(
                f"outputs/inputs: expected {vals.shape[0]} output and {vals.shape[1]} input names, "
                f"got {len(outs)} and {len(ins)}"
            )
        object.__setattr__(self, "freq_hz", v.as_readonly(f))
        object.__setattr__(self, "values", v.as_readonly(vals))
        object.__setattr__(self, "outputs", outs)
        object.__setattr__(self, "inputs", ins)

    # ----------------------------------------------------------------- properties
    @property
    def omega(self) -> np.ndarray:
        """Angular frequencies, rad/s."""
        return 2.0 * np.pi * self.freq_hz

    @property
    def unit(self) -> str:
        """Unit of ``values``: ``FORM_UNITS[form]``, ``"1"`` for a ratio."""
        return "1" if self.form == RATIO else FORM_UNITS[self.form]

    def __getitem__(self, key: tuple[str, str]) -> np.ndarray:
        """``frf["tool.u", "tool.u"]`` → the complex response, shape (n_freq,)."""
        out, inp = key
        return self.values[self._index(self.outputs, out, "output"), self._index(self.inputs, inp, "input")]

    @staticmethod
    def _index(names: tuple[str, ...], name: str, what: str) -> int:
        try:
            return names.index(name)
        except ValueError:
            raise ModelError(f"unknown FRF {what} {name!r}; expected one of {list(names)}") from None

    # ----------------------------------------------------------------- conversions
    def to(self, form: Form) -> FRF:
        """The same data as ``form``; multiplies by ``(jω)^Δ``.

        Converting mobility or inertance *to* receptance divides by ``jω`` or ``-ω²``, undefined at
        0 Hz: frequencies at 0 Hz are dropped with a warning.

        Parameters
        ----------
        form : {"receptance", "mobility", "inertance"}
            Form of the returned FRF (m/N, m/(s·N), m/(s²·N)).
        """
        if form not in _POWER:
            raise ModelError(f"form: expected one of {list(_POWER)}, got {form!r}")
        if self.form == RATIO:
            raise ModelError(f"FRF.to({form!r}): a dimensionless ratio has no {form} form")
        delta = _POWER[form] - _POWER[self.form]
        if delta == 0:
            return self
        f = self.freq_hz
        vals = self.values
        if delta < 0 and f[0] == 0.0:
            warnings.warn(f"FRF.to({form!r}): the 0 Hz point cannot be converted and is dropped", stacklevel=2)
            f, vals = f[1:], vals[..., 1:]
            if f.size == 0:
                raise ModelError("FRF.to: no frequencies left above 0 Hz")
        jw = 2j * np.pi * f
        converted = vals * jw**delta
        accuracy = self.accuracy
        if accuracy is not None:  # the same direct-solve errors, in the new form
            gain = np.abs(2j * np.pi * accuracy.freq_hz) ** delta
            accuracy = replace(
                accuracy,
                abs_error=v.as_readonly(accuracy.abs_error * gain),
                reference_peak=float(np.max(np.abs(converted))),
            )
        return replace(self, freq_hz=f, values=converted, form=form, accuracy=accuracy)

    def select(self, *, outputs: Sequence[str] | None = None, inputs: Sequence[str] | None = None) -> FRF:
        """A subset of outputs and inputs.

        Parameters
        ----------
        outputs, inputs : sequence of str, optional
            Channel names to keep, in this order; default: all.
        """
        oo = (
            [self._index(self.outputs, o, "output") for o in outputs]
            if outputs is not None
            else list(range(len(self.outputs)))
        )
        ii = (
            [self._index(self.inputs, i, "input") for i in inputs]
            if inputs is not None
            else list(range(len(self.inputs)))
        )
        return replace(
            self,
            values=self.values[np.ix_(oo, ii)],
            outputs=tuple(self.outputs[o] for o in oo),
            inputs=tuple(self.inputs[i] for i in ii),
        )

    def to_dict(self) -> dict:
        """Plain-Python form: frequencies and real/imaginary parts as nested lists."""
        return {
            "form": self.form,
            "unit": self.unit,
            "outputs": list(self.outputs),
            "inputs": list(self.inputs),
            "freq_hz": self.freq_hz.tolist(),
            "real": self.values.real.tolist(),
            "imag": self.values.imag.tolist(),
        }

    # ----------------------------------------------------------------- plotting
    def plot(
        self, ax=None, *, kind: Literal["re_im", "bode"] = "re_im", output: str | None = None, input: str | None = None
    ):
        """Plot one response: real and imaginary parts (as the paper's Figs. 6–8) or magnitude/phase.

        Returns an array of two axes.

        Parameters
        ----------
        ax : array of two matplotlib Axes, optional
            Axes to draw on; default: a new figure.
        kind : {"re_im", "bode"}
            Real and imaginary parts, or magnitude and phase.
        output, input : str, optional
            Channel of the response drawn; default: the first output and input.
        """
        import matplotlib.pyplot as plt

        o = self._index(self.outputs, output, "output") if output else 0
        i = self._index(self.inputs, input, "input") if input else 0
        h = self.values[o, i]
        if ax is None:
            _, ax = plt.subplots(2, 1, sharex=True, figsize=(7, 5))
        ax = np.atleast_1d(ax)
        label = f"{self.outputs[o]} / {self.inputs[i]}"
        if kind == "re_im":
            ax[0].plot(self.freq_hz, h.real, label=label)
            ax[0].set_ylabel(f"Re [{self.unit}]")
            ax[1].plot(self.freq_hz, h.imag, label=label)
            ax[1].set_ylabel(f"Im [{self.unit}]")
        elif kind == "bode":
            ax[0].semilogy(self.freq_hz, np.abs(h), label=label)
            ax[0].set_ylabel(f"|H| [{self.unit}]")
            ax[1].plot(self.freq_hz, np.degrees(np.angle(h)), label=label)
            ax[1].set_ylabel("phase [deg]")
        else:
            raise ModelError(f"kind: expected 're_im' or 'bode', got {kind!r}")
        ax[-1].set_xlabel("frequency [Hz]")
        for a in ax:
            a.grid(True, alpha=0.3)
        ax[0].legend(loc="best", fontsize="small")
        return ax


# --------------------------------------------------------------------- computation
_CHUNK = 256  # frequencies per batched solve: bounds memory at 256·n² complex numbers
# The modal sum of a band-limited coupled model is accepted to this relative error: well below the
# 1e-6 it is built for and, with ROUNDING_FLOOR, within what BandAccuracy reports.
_BAND_MODAL_TOL = 1e-7


def _ports(system, outputs, inputs):
    """Channel names and the selection used by :func:`first_order`."""
    if isinstance(system, Structure):
        outs = tuple(outputs) if outputs is not None else system.default_channels()
        ins = tuple(inputs) if inputs is not None else system.default_channels()
        return outs, ins, system.selection(ins), system.selection(outs)
    if isinstance(system, (StateSpace, BorderedStructure)):
        outs = tuple(outputs) if outputs is not None else system.outputs
        ins = tuple(inputs) if inputs is not None else system.inputs
        return outs, ins, np.array(system.input_index(ins), dtype=int), np.array(system.output_index(outs), dtype=int)
    raise ModelError(f"system: expected a Structure, StateSpace or BorderedStructure, got {type(system).__name__}")


def _direct(system, Pin, Pout, omega: np.ndarray) -> np.ndarray:
    """Reference: one linear solve per frequency, shape (n_out, n_in, n_freq)."""
    out = np.empty((len(Pout), len(Pin), omega.size), dtype=complex)
    if isinstance(system, BorderedStructure):  # one sparse LU of the bordered dynamic stiffness per frequency
        for k, w in enumerate(omega):
            out[..., k] = system.response(w, Pin, Pout)
        return out
    if isinstance(system, Structure) and system.is_sparse:
        import scipy.sparse as sp
        from scipy.sparse.linalg import splu

        M, D, K = (sp.csc_array(mat) for mat in (system.M, system.D, system.K))
        rhs = np.ascontiguousarray(Pin.T, dtype=complex)
        for k, w in enumerate(omega):  # one sparse LU per frequency
            try:
                out[..., k] = Pout @ splu((K - w**2 * M + 1j * w * D).astype(complex).tocsc()).solve(rhs)
            except RuntimeError:  # SuperLU: "Factor is exactly singular"
                raise _singular_at(w) from None
            if not np.all(np.isfinite(out[..., k])):
                raise _singular_at(w)
        return out
    if isinstance(system, Structure):
        M, D, K = system.M, system.D, system.K
        rhs = Pin.T.astype(complex)
        for s in range(0, omega.size, _CHUNK):
            w = omega[s : s + _CHUNK, None, None]
            Z = K[None] - w**2 * M[None] + 1j * w * D[None]
            try:
                X = np.linalg.solve(Z, np.broadcast_to(rhs, (Z.shape[0],) + rhs.shape))
            except np.linalg.LinAlgError:
                raise _singular_at(_first_singular(Z, omega[s : s + _CHUNK])) from None
            out[..., s : s + _CHUNK] = np.einsum("on,fni->oif", Pout, X)
        return out
    A, B, C, Dd = system.A, system.B[:, Pin], system.C[Pout], system.D[np.ix_(Pout, Pin)]
    eye = np.eye(A.shape[0])
    for s in range(0, omega.size, _CHUNK):
        w = omega[s : s + _CHUNK, None, None]
        X = np.linalg.solve(1j * w * eye[None] - A[None], np.broadcast_to(B.astype(complex), (w.shape[0],) + B.shape))
        out[..., s : s + _CHUNK] = np.einsum("on,fni->oif", C, X) + Dd[..., None]
    return out


def _singular_at(omega: float) -> ModelError:
    """The error for a frequency ω (rad/s) at which the dynamic stiffness ``K − ω²M + jωD`` is singular."""
    return ModelError(
        f"freq_hz: {omega / (2 * np.pi):g} Hz: the dynamic stiffness K − ω²M + jωD is singular there "
        "(a free structure at 0 Hz, or an undamped mode at exactly this frequency); choose frequencies off it"
    )


def _first_singular(Z: np.ndarray, omega: np.ndarray) -> float:
    """The first ω of ``omega`` (rad/s) whose matrix ``Z[i]`` (n, n) is singular to rounding."""
    for Z_k, w in zip(Z, omega):
        if np.linalg.cond(Z_k) > 1.0 / np.finfo(float).eps:
            return float(w)
    return float(omega[0])


def _pole_sum(residues: np.ndarray, lam: np.ndarray, omega: np.ndarray) -> np.ndarray:
    """``Σ_k residues[..., k] / (jω - λ_k)``, shape ``residues.shape[:-1] + (n_freq,)``.

    ``1/(jω - λ)`` is formed from real arrays (``(x - jy)/(x² + y²)``, ``x = -Re λ``,
    ``y = ω - Im λ``) in blocks of frequencies that stay in cache: numpy's complex division and
    large temporaries are each several times slower.
    """
    flat = residues.reshape(-1, lam.size)
    c_re, c_im = np.ascontiguousarray(flat.real), np.ascontiguousarray(flat.imag)
    x = -lam.real[:, None]
    x2 = x * x
    out = np.empty((flat.shape[0], omega.size), dtype=complex)
    for s in range(0, omega.size, _CHUNK):
        y = omega[None, s : s + _CHUNK] - lam.imag[:, None]
        inv = y * y
        inv += x2
        np.reciprocal(inv, out=inv)
        re = x * inv
        im = y * inv
        im *= -1.0
        out[:, s : s + _CHUNK] = (c_re @ re - c_im @ im) + 1j * (c_re @ im + c_im @ re)
    return out.reshape(residues.shape[:-1] + (omega.size,))


def _modal(fo, omega: np.ndarray) -> np.ndarray:
    """Complex-mode superposition ``C V (jωI - Λ)⁻¹ V⁻¹ B + D``, shape (n_out, n_in, n_freq)."""
    lam, V = eig(fo.A)
    V = V / np.linalg.norm(V, axis=0)
    left = np.linalg.solve(V, fo.B.astype(complex))  # (n, n_in) = V⁻¹ B
    right = fo.C @ V  # (n_out, n)
    residues = right[:, None, :] * left.T[None, :, :]  # (n_out, n_in, n)
    return _pole_sum(residues, lam, omega) + fo.D[..., None]


def _split_modal(fo, omega: np.ndarray) -> np.ndarray | None:
    """Modal sum with the ill-conditioned eigenvalues split off into a small block solved directly.

    A nearly defective system (a free rigid-body axis: a double root at 0; a critically damped
    mode) spoils the eigenvector sum.  The complex Schur form ``A = Z T Zᴴ`` is reordered so that
    the ill-conditioned cluster comes first, ``T = [[T11, T12], [0, T22]]``, and decoupled by the
    Sylvester solve ``T11 X − X T22 = −T12`` (Bartels–Stewart): ``(sI − T)⁻¹`` becomes
    block-diagonal, the small ``T11`` block is solved at every frequency, the well-conditioned
    ``T22`` block is summed over its modes.  Returns None when there is no such cluster.
    """
    lam, left_vec, right_vec = linalg.eig(fo.A, left=True, right=True, check_finite=False)
    right_vec = right_vec / np.linalg.norm(right_vec, axis=0)
    left_vec = left_vec / np.linalg.norm(left_vec, axis=0)
    # |yᴴx| is the reciprocal condition number of each eigenvalue (x, y unit right/left vectors)
    sensitivity = np.abs(np.sum(left_vec.conj() * right_vec, axis=0))
    bad = lam[sensitivity < 1e-6]
    if bad.size == 0 or bad.size > 64:
        return None
    # a perturbed defective cluster is found only to ~sqrt(eps)·|λ|max: catch all of it
    radius = 1e-6 * float(np.max(np.abs(lam))) + np.max(np.abs(bad - np.mean(bad)))
    T, Z, k = linalg.schur(fo.A.astype(complex), output="complex", sort=lambda x: np.min(np.abs(x - bad)) <= radius)
    T11, T12, T22 = T[:k, :k], T[:k, k:], T[k:, k:]
    X = linalg.solve_sylvester(T11, -T22, -T12)
    ZB, CZ = Z.conj().T @ fo.B, fo.C @ Z
    B1, B2 = ZB[:k] - X @ ZB[k:], ZB[k:]
    C1, C2 = CZ[:, :k], CZ[:, :k] @ X + CZ[:, k:]
    out = np.empty((C1.shape[0], B1.shape[1], omega.size), dtype=complex)
    eye = np.eye(k)
    for s in range(0, omega.size, _CHUNK):
        w = omega[s : s + _CHUNK, None, None]
        Y = np.linalg.solve(1j * w * eye[None] - T11[None], np.broadcast_to(B1, (w.shape[0],) + B1.shape))
        out[..., s : s + _CHUNK] = np.einsum("ok,fki->oif", C1, Y)
    if k == T.shape[0]:
        return out + fo.D[..., None]
    lam2, V2 = linalg.eig(T22, check_finite=False)
    V2 = V2 / np.linalg.norm(V2, axis=0)
    residues = (C2 @ V2)[:, None, :] * np.linalg.solve(V2, B2).T[None, :, :]
    return out + _pole_sum(residues, lam2, omega) + fo.D[..., None]


def _relative_error(vals: np.ndarray, ref: np.ndarray) -> float:
    return float(np.max(np.abs(vals - ref)) / max(np.max(np.abs(ref)), np.finfo(float).tiny))


def _spot_check_indices(omega: np.ndarray, n: int = 6) -> np.ndarray:
    return np.unique(np.linspace(0, omega.size - 1, min(n, omega.size)).astype(int))


def frf(
    system: Structure | StateSpace | BorderedStructure,
    freq_hz,
    *,
    outputs: Sequence[str] | None = None,
    inputs: Sequence[str] | None = None,
    form: Form = "receptance",
    method: Literal["auto", "modal", "band", "direct"] = "auto",
    mode_cutoff: float = DEFAULT_MODE_CUTOFF,
) -> FRF:
    """Frequency response of ``system`` (eq. 15) at ``freq_hz``.

    Parameters
    ----------
    system : Structure, StateSpace or BorderedStructure
        A BorderedStructure (a large FE model with feed drives, :func:`chatterlab.drive.couple`)
        takes ``"band"`` by default; ``"modal"`` forms its dense state space.
    freq_hz : array_like, shape (n_freq,)
        Strictly increasing frequencies, Hz, ≥ 0.
    outputs, inputs : sequence of str, optional
        Channels (``"tool.u"`` or DOF labels for a Structure; port names for a StateSpace).
        Default: every point channel (Structure) or every port (StateSpace).
    form : {"receptance", "mobility", "inertance"}
    method : {"auto", "modal", "band", "direct"}
        ``"modal"``: complex-mode superposition of the dense first-order form; ``"band"``: the
        band-limited model of a large (sparse) Structure, its measured error in
        :attr:`FRF.accuracy`; ``"direct"``: the direct-solve reference; ``"auto"``: ``"band"`` for a
        Structure of more than :data:`~chatterlab.dynamics.band_limited.BAND_LIMITED_MIN_DOF` DOFs,
        else ``"modal"``.
    mode_cutoff : float
        ``"band"``: modes are kept up to this multiple of the highest frequency (dimensionless, ≥ 1).

    Returns
    -------
    FRF
        ``values`` of shape (n_outputs, n_inputs, n_freq).

    Examples
    --------
    An SDOF oscillator of 500 Hz, ζ = 3 %, k = 2·10⁷ N/m: static compliance 1/k, and −1/(2ζk)
    at resonance.

    >>> s = Structure.from_modal([500.0], [0.03], k=[2e7])
    >>> g = frf(s, [0.0, 500.0])
    >>> print(f"{g.values[0, 0, 0].real:.4g} m/N, {g.values[0, 0, 1].imag:.4g} m/N")
    5e-08 m/N, -8.333e-07 m/N
    """
    f = v.increasing_grid(freq_hz, "freq_hz")
    if f[0] < 0:
        raise ModelError(f"freq_hz: frequencies must be >= 0 Hz, got {f[0]:.6g}")
    if form not in _POWER:
        raise ModelError(f"form: expected one of {list(_POWER)}, got {form!r}")
    outs, ins, Pin, Pout = _ports(system, outputs, inputs)
    omega = 2.0 * np.pi * f
    if method not in ("auto", "modal", "band", "direct"):
        raise ModelError(f"method: expected 'auto', 'modal', 'band' or 'direct', got {method!r}")
    if method == "auto":
        method = "band" if takes_band(system) else "modal"
    accuracy = None
    if method == "band":
        if isinstance(system, BorderedStructure):
            ported = system.select(inputs=ins, outputs=outs)
            coupled = band_limited_model(ported, freq_max_hz=f[-1], mode_cutoff=mode_cutoff)
            every_input, every_output = np.arange(len(ins)), np.arange(len(outs))
            # The coupled state space's modal sum is good to ~1e-8 (its eigenvectors mix metres, volts and
            # amperes); the band model is checked against direct sparse solves of the full model anyway.
            with small_blas(coupled.reduced.n_states):
                vals = _values(coupled.reduced, every_input, every_output, omega, "modal", tolerance=_BAND_MODAL_TOL)
            accuracy = check_accuracy(ported, coupled, every_input, every_output, f, vals)
        elif isinstance(system, Structure):
            model = band_limited_model(
                system, freq_max_hz=f[-1], channels=tuple(dict.fromkeys(outs + ins)), mode_cutoff=mode_cutoff
            )
            basis = model.basis
            static = None
            if model.n_rigid_body and f[0] == 0.0:
                # 0 Hz: refused where the channels see a free motion (its term grows as 1/ω²), else the
                # static receptance less the rigid term they do not see
                inputs_r, outputs_r = (Pin @ basis).T, (Pout @ basis).T
                if model.reduced.rigid_motions_seen(inputs_r, outputs_r).shape[1]:
                    raise ModelError(
                        "freq_hz: 0 Hz: a free structure has no static receptance (a rigid-body motion of "
                        f"{free_motion(system.dofs, model.rigid_shapes)}); start above 0 Hz, or support it"
                    )
                static = elastic_static_receptance(model.reduced, inputs_r, outputs_r)
            # the near-zero roots of a free structure spoil the modal sum of its reduced model (cond(V)
            # ~1e6): solve the small reduced structure at each frequency instead (100 DOFs: cheap)
            reduced_method = "direct" if model.n_rigid_body else "modal"
            dynamic = omega if static is None else omega[1:]
            with small_blas(state_count(model.reduced)):
                vals = _values(model.reduced, Pin @ basis, Pout @ basis, dynamic, reduced_method)
            if static is not None:
                vals = np.concatenate([static[..., None].astype(complex), vals], axis=-1)
            accuracy = check_accuracy(system, model, Pin, Pout, f, vals)
        else:
            raise ModelError(f"method='band': applies to a Structure, got a {type(system).__name__}")
    elif isinstance(system, BorderedStructure) and method == "direct":
        vals = _direct(system, Pin, Pout, omega)
    else:
        if isinstance(system, BorderedStructure):  # "modal": its dense state space
            system = system.to_state_space()
        if isinstance(system, Structure) and system.is_sparse and method == "modal":
            system = system.dense()
        with small_blas(state_count(system)):
            vals = _values(system, Pin, Pout, omega, method)
    result = FRF(f, vals, "receptance", outs, ins, accuracy)
    return result.to(form) if form != "receptance" else result


def _values(system, Pin, Pout, omega: np.ndarray, method: str, *, tolerance: float = 1e-9) -> np.ndarray:
    """Receptances (n_outputs, n_inputs, n_freq) by ``method``, checked and repaired (see :func:`frf`).

    ``tolerance``: largest relative error of the modal sum at the spot checks (dimensionless).
    """
    if method == "direct":
        vals = _direct(system, Pin, Pout, omega)
    else:
        fo = first_order(system, Pin, Pout)
        vals = _modal(fo, omega)
        # The modal sum loses accuracy as cond(V) grows (nearly defective systems); its error is
        # global, so a direct solve at a few frequencies measures it.
        idx = _spot_check_indices(omega)
        ref = _direct(system, Pin, Pout, omega[idx])
        err = _relative_error(vals[..., idx], ref)
        if err > tolerance:
            split = _split_modal(fo, omega)
            if split is not None and _relative_error(split[..., idx], ref) <= tolerance:
                vals = split
            else:
                warnings.warn(
                    f"frf: the modal superposition is inaccurate here (relative error {err:.2g}, "
                    "nearly defective eigenvectors); using the direct solve",
                    stacklevel=3,
                )
                vals = _direct(system, Pin, Pout, omega)
    return vals
