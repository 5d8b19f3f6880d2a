"""Impact (tap) test processing: hits → windows → averaged spectra → H1/H2 FRF with coherence.

The procedure of Schmitz & Smith, *Machining Dynamics* (2nd ed., ch. 2.6) and Ewins, *Modal
Testing* (2nd ed., §3.10 and §4.5):

1. **Hits.** In a continuous force record a hit starts where the force first reaches
   ``trigger_n``; its record runs from ``pretrigger_s`` before that sample for ``record_s``.
   (Force given as ``(n_hits, n_t)`` records: one record per hit, the trigger only checked.)
   A hit is rejected, with its reason, when
   * a second pulse reaches the trigger level in the record after the first pulse has ended
     (the force fell below 5 % of its peak): a *double hit*;
   * any force sample is at or over ``overload_n`` (the stated full scale), or a channel has a
     clipped flat top (three or more samples equal to the channel's extreme value): an *overload*;
   * the record runs past the end of the data: *incomplete*.
2. **Windows.** The force window keeps the pulse (the samples above 5 % of the peak, widened by
   half the pulse width on each side with a cosine taper) and zeroes the rest, removing the noise
   of the force channel between hits.  The exponential window ``w(t) = exp(−t/τ)``, ``t`` from
   the record start, is applied to the response *and* the force, so that
   ``(y·w) = (h·w) * (f·w)``: the windowed estimate is exactly the FRF of ``h(t)·e^{−t/τ}`` —
   every pole ``λ`` moves to ``λ − 1/τ``, i.e. ``ζ_meas ω_meas = ζ ω_n + 1/τ`` with the damped
   frequency unchanged.  :meth:`TapTestResult.corrected_modes` undoes this on a modal fit.
   ``τ`` is chosen by ``exp_decay``, the window's value at the record end: ``τ = T/ln(1/exp_decay)``.
3. **Spectra.** Over the accepted hits ``S_ff = Σ|F|²``, ``S_fx = Σ F̄ X``, ``S_xx = Σ|X|²``;
   ``H1 = S_fx/S_ff`` (unbiased by output noise), ``H2 = S_xx/S_xf`` (unbiased by input noise),
   ``γ² = |S_fx|²/(S_ff S_xx)``.
4. **Form.** The response kind (acceleration, velocity, displacement) sets the measured form
   (inertance, mobility, receptance); the FRF is converted by powers of ``jω`` to the ``form``
   asked.  The 0 Hz bin is never returned (it cannot be converted to receptance).
5. **Usable band.** From the lowest frequency to where the averaged force spectrum ``S_ff`` first
   falls ``usable_db`` below its peak (the hammer tip no longer excites the structure).
"""

from __future__ import annotations

import dataclasses
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np

from chatterlab import _validation as v
from chatterlab.dynamics import FRF
from chatterlab.dynamics.frf import Form
from chatterlab.errors import ModelError
from chatterlab.identification.estimate import _RESPONSE_FORM, Response

__all__ = ["Hit", "TapTestResult", "exponential_window_tau_s", "process_tap_test"]

_PULSE_FRACTION = 0.05  # the pulse is where the force exceeds this fraction of its peak
_FLAT_TOP_SAMPLES = 3  # this many samples at a channel's extreme value: a clipped channel


@dataclass(frozen=True)
class Hit:
    """One hit of a tap test.

    Attributes
    ----------
    start : int
        Index of the record's first sample in the force data (per-record input: the record number).
    time_s : float
        Time of the trigger sample from the start of the data, s.
    peak_n : float
        Peak force of the hit, N.
    accepted : bool
        Whether the hit is averaged.
    reason : str
        Why it was rejected ("" when accepted).
    """

    start: int
    time_s: float
    peak_n: float
    accepted: bool
    reason: str = ""

    def __str__(self) -> str:
        state = "accepted" if self.accepted else f"rejected: {self.reason}"
        return f"hit at {self.time_s:.4f} s, peak {self.peak_n:.4g} N: {state}"


def exponential_window_tau_s(record_s: float, exp_decay: float) -> float:
    """Time constant τ, s, of the exponential window ``exp(−t/τ)`` ending at ``exp_decay``.

    Parameters
    ----------
    record_s : float
        Record length T, s.
    exp_decay : float
        Window value at the record end, dimensionless, in (0, 1); ``τ = T/ln(1/exp_decay)``.
    """
    record_s = v.positive_scalar(record_s, "record_s", "s")
    if not 0.0 < exp_decay < 1.0:
        raise ModelError(f"exp_decay: expected 0 < exp_decay < 1 (a window that decays), got {exp_decay!r}")
    return record_s / float(np.log(1.0 / exp_decay))


@dataclass(frozen=True, eq=False)
class TapTestResult:
    """Result of :func:`process_tap_test`.

    Attributes
    ----------
    frf : FRF
        The estimate, shape (n_outputs, 1, n_freq), in the form asked (0 Hz dropped).
    coherence : ndarray, shape (n_outputs, n_freq)
        Ordinary coherence γ², dimensionless (1 for a single hit).
    hits : tuple of Hit
        Every hit found, accepted or rejected with its reason.
    usable_band_hz : (float, float)
        Band where the averaged force spectrum is within ``usable_db`` of its peak, Hz.
    force_spectrum : ndarray, shape (n_freq,)
        Averaged force auto spectrum ``S_ff/n_hits`` (of the windowed force DFT), N²; on ``frf.freq_hz``.
    estimator : {"H1", "H2"}
    exp_window_tau_s : float or None
        Time constant τ of the exponential window, s (None: no exponential window).
    force_window_s : (float, float)
        Kept part of the first accepted record (taper included), s from the record start.
    record_s, pretrigger_s : float
        Record length and pre-trigger time, s.
    fs_hz : float
        Sample rate, Hz.
    force_n : ndarray, shape (n_t,) or (n_records, n_t)
        The force data as given, N (for :meth:`plot`).
    """

    frf: FRF
    coherence: np.ndarray
    hits: tuple[Hit, ...]
    usable_band_hz: tuple[float, float]
    force_spectrum: np.ndarray
    estimator: str
    exp_window_tau_s: float | None
    force_window_s: tuple[float, float]
    record_s: float
    pretrigger_s: float
    fs_hz: float
    force_n: np.ndarray

    @property
    def accepted(self) -> tuple[Hit, ...]:
        """The hits averaged."""
        return tuple(h for h in self.hits if h.accepted)

    @property
    def rejected(self) -> tuple[Hit, ...]:
        """The hits left out, each with its reason."""
        return tuple(h for h in self.hits if not h.accepted)

    def __repr__(self) -> str:
        lo, hi = self.usable_band_hz
        return (
            f"TapTestResult({self.estimator}, {len(self.accepted)}/{len(self.hits)} hits accepted, "
            f"usable {lo:.0f}–{hi:.0f} Hz: {self.frf!r})"
        )

    def corrected_modes(self, fit):
        """A modal fit of :attr:`frf` with the damping the exponential window added removed.

        Each pole ``λ`` becomes ``λ + 1/τ`` (module docstring, step 2): the damped frequency is
        kept, ``ζ ω_n = ζ_meas ω_meas − 1/τ``; residues are unchanged (``h·w`` has the same residues).

        Parameters
        ----------
        fit : ModalFit
            Result of :func:`~chatterlab.identification.fit_modes` on :attr:`frf`.

        Returns
        -------
        ModalFit
            ``fit`` with ``poles``, ``freq_hz`` and ``zeta`` corrected (itself without a window).
        """
        if self.exp_window_tau_s is None:
            return fit
        poles = np.asarray(fit.poles) + 1.0 / self.exp_window_tau_s
        if np.any(poles.real >= 0):
            raise ModelError(
                f"corrected_modes: a mode is less damped than the exponential window adds "
                f"(1/τ = {1.0 / self.exp_window_tau_s:.4g} rad/s): use a larger exp_decay"
            )
        return dataclasses.replace(
            fit, poles=poles, freq_hz=np.abs(poles) / (2 * np.pi), zeta=-poles.real / np.abs(poles)
        )

    def reliable_frf(self, min_coherence: float = 0.8) -> FRF:
        """:attr:`frf` within the usable band, at the frequencies where every channel's γ² ≥ ``min_coherence``.

        Parameters
        ----------
        min_coherence : float
            Lowest coherence γ² kept, dimensionless in [0, 1]; 0 keeps the whole usable band.
        """
        keep = self.reliable(min_coherence)
        f = self.frf.freq_hz
        return FRF(f[keep], self.frf.values[..., keep], self.frf.form, self.frf.outputs, self.frf.inputs)

    def reliable(self, min_coherence: float = 0.8) -> np.ndarray:
        """Mask, shape (n_freq,), of the frequencies of :meth:`reliable_frf` (usable band, γ² ≥ ``min_coherence``).

        Parameters
        ----------
        min_coherence : float
            Lowest coherence γ² kept, dimensionless in [0, 1]; 0 keeps the whole usable band.
        """
        if not 0.0 <= min_coherence <= 1.0:
            raise ModelError(f"min_coherence: expected a coherence 0 … 1, got {min_coherence!r}")
        f = self.frf.freq_hz
        lo, hi = self.usable_band_hz
        keep = (f >= lo) & (f <= hi) & np.all(self.coherence >= min_coherence, axis=0)
        if np.count_nonzero(keep) < 2:
            raise ModelError(
                f"reliable_frf: fewer than 2 frequencies in the usable band {lo:.0f}–{hi:.0f} Hz have coherence "
                f">= {min_coherence:g}"
            )
        return keep

    def to_dict(self) -> dict:
        """Plain-data form (JSON-ready)."""
        return {
            "estimator": self.estimator,
            "frf": self.frf.to_dict(),
            "coherence": self.coherence.tolist(),
            "hits": [dataclasses.asdict(h) for h in self.hits],
            "usable_band_hz": list(self.usable_band_hz),
            "exp_window_tau_s": self.exp_window_tau_s,
            "force_window_s": list(self.force_window_s),
            "record_s": self.record_s,
            "pretrigger_s": self.pretrigger_s,
            "fs_hz": self.fs_hz,
        }

    def plot(self, ax=None):
        """Three panels: the hits, the force spectrum with the usable band, |FRF| with coherence.

        Parameters
        ----------
        ax : sequence of 3 matplotlib Axes, optional
            Axes to draw on; default: a new figure.

        Returns
        -------
        ndarray of Axes
        """
        import matplotlib.pyplot as plt

        if ax is None:
            _, ax = plt.subplots(3, 1, figsize=(8, 9))
        ax = np.atleast_1d(ax)
        force = np.atleast_2d(self.force_n)
        if force.shape[0] == 1:
            t = np.arange(force.shape[1]) / self.fs_hz
            ax[0].plot(t, force[0], lw=0.7, color="k")
            n_rec = round(self.record_s * self.fs_hz)
            for hit in self.hits:
                t0 = hit.start / self.fs_hz
                ax[0].axvspan(t0, t0 + n_rec / self.fs_hz, color="g" if hit.accepted else "r", alpha=0.15)
        else:
            t = np.arange(force.shape[1]) / self.fs_hz
            for hit in self.hits:
                ax[0].plot(t, force[hit.start], lw=0.7, color="g" if hit.accepted else "r")
        ax[0].set(xlabel="time [s]", ylabel="force [N]", title="hits (green accepted, red rejected)")
        f = self.frf.freq_hz
        ax[1].semilogy(f, self.force_spectrum, color="k")
        ax[1].axvspan(*self.usable_band_hz, color="g", alpha=0.15, label="usable band")
        ax[1].set(xlabel="frequency [Hz]", ylabel="force spectrum [N²]")
        ax[1].legend()
        for i, name in enumerate(self.frf.outputs):
            ax[2].semilogy(f, np.abs(self.frf.values[i, 0]), label=name)
        ax[2].set(xlabel="frequency [Hz]", ylabel=f"|{self.frf.form}| [{self.frf.unit}]")
        ax[2].legend(loc="upper left")
        coh = ax[2].twinx()
        for i in range(self.coherence.shape[0]):
            coh.plot(f, self.coherence[i], lw=0.7, ls="--")
        coh.set(ylim=(0, 1.05), ylabel="coherence γ²")
        for a in ax:
            a.grid(True, alpha=0.3)
        return ax


def _find_hits(force: np.ndarray, trigger_n: float, n_pre: int, n_rec: int) -> list[int]:
    """Record starts in a continuous force record: each trigger crossing outside a previous record."""
    above = np.flatnonzero(force >= trigger_n)
    starts, next_free = [], 0
    for i in above:
        if i >= next_free:
            starts.append(int(i) - n_pre)
            next_free = int(i) - n_pre + n_rec
    return starts


def _pulse(force: np.ndarray) -> tuple[int, int]:
    """Start and end (exclusive) of the pulse around the force peak (above 5 % of it)."""
    peak = int(np.argmax(force))
    low = force < _PULSE_FRACTION * force[peak]
    before = np.flatnonzero(low[:peak])
    after = np.flatnonzero(low[peak:])
    start = int(before[-1]) + 1 if before.size else 0
    end = peak + int(after[0]) if after.size else force.size
    return start, end


def _flat_top(x: np.ndarray) -> bool:
    """Whether ``x`` holds a run of ≥ 3 samples at its extreme absolute value (a clipped channel)."""
    extreme = np.max(np.abs(x))
    if extreme == 0:
        return False
    at = np.abs(x) >= extreme * (1 - 1e-9)
    runs = np.diff(np.flatnonzero(np.diff(np.concatenate(([0], at.astype(int), [0])))))[::2]
    return bool(runs.size and runs.max() >= _FLAT_TOP_SAMPLES)


def _rejection(force: np.ndarray, responses: np.ndarray, trigger_n: float, overload_n: float | None, fs: float) -> str:
    """Why a hit record is rejected ("" when it is good)."""
    if force.max() < trigger_n:
        return f"no hit: the force stays below the trigger level {trigger_n:.4g} N"
    if overload_n is not None and np.max(np.abs(force)) >= overload_n:
        return f"overload: force {np.max(np.abs(force)):.4g} N at/over the full scale {overload_n:.4g} N"
    if _flat_top(force):
        return "overload: the force channel is clipped (flat top)"
    for i, channel in enumerate(responses):
        if _flat_top(channel):
            return f"overload: response channel {i + 1} is clipped (flat top)"
    _, end = _pulse(force)
    again = np.flatnonzero(force[end:] >= trigger_n)
    if again.size:
        after_ms = (again[0] + end - int(np.argmax(force))) / fs * 1e3
        return f"double hit: a second pulse reaches the trigger level {after_ms:.3g} ms after the first peak"
    return ""


def _force_window(force: np.ndarray) -> np.ndarray:
    """Ones over the pulse, cosine tapers of half the pulse width each side, zeros elsewhere."""
    start, end = _pulse(force)
    taper = max((end - start) // 2, 1)
    w = np.zeros(force.size)
    w[start:end] = 1.0
    ramp = 0.5 * (1 - np.cos(np.pi * np.arange(1, taper + 1) / (taper + 1)))
    lo = np.arange(start - taper, start)
    hi = np.arange(end, end + taper)
    w[lo[lo >= 0]] = ramp[lo >= 0]
    w[hi[hi < force.size]] = ramp[::-1][hi < force.size]
    return w


def _usable_band(freq_hz: np.ndarray, s_ff: np.ndarray, usable_db: float) -> tuple[float, float]:
    level = 10 * np.log10(np.maximum(s_ff, 1e-300) / s_ff.max())
    below = np.flatnonzero(level < -usable_db)
    last = int(below[0]) - 1 if below.size else freq_hz.size - 1
    return float(freq_hz[0]), float(freq_hz[max(last, 0)])


#: Share of a response's peak still there in the last 5 % of the record above which the FRF leaks.
_LEAKAGE_LEVEL = 0.05


def _warn_if_leaking(records: list[np.ndarray], *, record_s: float) -> None:
    """Warn when a response (n_outputs, n_t) has not died out by the record end: its FFT then leaks."""
    worst = 0.0
    for x in records:
        tail = np.max(np.abs(x[:, -max(1, x.shape[1] // 20) :]), axis=1)
        peak = np.max(np.abs(x), axis=1)
        worst = max(worst, float(np.max(tail / np.where(peak > 0, peak, np.inf))))
    if worst > _LEAKAGE_LEVEL:
        warnings.warn(
            f"the response still rings at the end of the {record_s:g} s record ({100 * worst:.0f} % of its peak): "
            "the FRF leaks; lengthen the record, or use an exponential window (exp_decay; its added damping is "
            "taken out of a modal fit by corrected_modes)",
            stacklevel=3,
        )


def process_tap_test(
    force,
    responses,
    *,
    fs_hz: float,
    response_kind: Response | Sequence[Response] = "acceleration",
    trigger_n: float | None = None,
    pretrigger_s: float = 0.002,
    record_s: float = 0.25,
    exp_decay: float | None = None,
    overload_n: float | None = None,
    estimator: Literal["H1", "H2"] = "H1",
    form: Form = "receptance",
    usable_db: float = 20.0,
    outputs: Sequence[str] | None = None,
    input: str = "hammer",
) -> TapTestResult:
    """The FRF of an impact test from the hammer force and the responses (see the module doc).

    Parameters
    ----------
    force : array_like, shape (n_t,) or (n_records, n_t)
        Hammer force, N: one continuous record with several hits, or one record per hit.
    responses : array_like, shape (n_outputs, n_t) or (n_outputs, n_records, n_t)
        Response channels, in m, m/s or m/s² as ``response_kind`` says; a 1-D array is one channel.
    fs_hz : float
        Sample rate, Hz.
    response_kind : {"acceleration", "velocity", "displacement"} or sequence of them
        What each response channel measures (one for all, or one per channel).
    trigger_n : float, optional
        Trigger level, N (default: 10 % of the largest force).
    pretrigger_s : float
        Time kept before the trigger sample, s (continuous record only).
    record_s : float
        Record length per hit, s (continuous record only; records given per hit keep their length).
        The frequency resolution is ``1/record_s`` Hz.
    exp_decay : float or None
        Exponential-window value at the record end, dimensionless in (0, 1]; 1 or None (the default): no
        exponential window, so the FRF keeps the structure's own damping. Use one only when the response
        still rings at the record end (a warning says so); the damping it adds is then taken out of a
        modal fit by :meth:`TapTestResult.corrected_modes`.
    overload_n : float, optional
        Full scale of the force channel, N: a hit reaching it is rejected.
    estimator : {"H1", "H2"}
        ``H1 = S_fx/S_ff`` (noise on the response) or ``H2 = S_xx/S_xf`` (noise on the force).
    form : {"receptance", "mobility", "inertance"}
        Form of the returned FRF (m/N, m/(s·N), m/(s²·N)).
    usable_db : float
        Drop of the force spectrum from its peak that ends the usable band: a dimensionless level in dB (power).
    outputs : sequence of str, optional
        Names of the response channels (default ``y1, y2, …``).
    input : str
        Name of the force channel.

    Returns
    -------
    TapTestResult

    Raises
    ------
    ModelError
        Bad shapes or options, or no hit accepted (the message lists every hit and its reason).
    """
    fs = v.positive_scalar(fs_hz, "fs_hz", "Hz")
    f_data = v.finite_array(force, "force")
    x_data = v.finite_array(responses, "responses")
    if x_data.ndim == f_data.ndim:
        x_data = x_data[None]
    if f_data.ndim not in (1, 2) or x_data.shape[1:] != f_data.shape:
        raise ModelError(
            f"responses: expected shape (n_outputs, *{f_data.shape}) to match force {f_data.shape}, got {x_data.shape}"
        )
    n_out = x_data.shape[0]
    kinds = [response_kind] * n_out if isinstance(response_kind, str) else list(response_kind)
    if len(kinds) != n_out or any(k not in _RESPONSE_FORM for k in kinds):
        raise ModelError(
            f"response_kind: expected one of {list(_RESPONSE_FORM)} (or {n_out} of them), got {response_kind!r}"
        )
    if estimator not in ("H1", "H2"):
        raise ModelError(f"estimator: expected 'H1' or 'H2', got {estimator!r}")
    trigger = 0.1 * float(f_data.max()) if trigger_n is None else v.positive_scalar(trigger_n, "trigger_n", "N")
    if trigger <= 0:
        raise ModelError("force: no positive force in the data: is this the force channel?")

    if f_data.ndim == 1:
        n_pre, n_rec = round(pretrigger_s * fs), round(v.positive_scalar(record_s, "record_s", "s") * fs)
        if not 0 <= n_pre < n_rec:
            raise ModelError(
                f"pretrigger_s: expected 0 <= pretrigger_s < record_s = {record_s:g} s, got {pretrigger_s!r}"
            )
        starts = _find_hits(f_data, trigger, n_pre, n_rec)
        segments: list[tuple[int, slice | int]] = [(s, slice(max(s, 0), s + n_rec)) for s in starts]
    else:
        n_pre, n_rec = 0, f_data.shape[1]
        segments = [(i, i) for i in range(f_data.shape[0])]
    if exp_decay is not None and not 0.0 < exp_decay <= 1.0:
        raise ModelError(f"exp_decay: expected 0 < exp_decay <= 1 (1: no exponential window), got {exp_decay!r}")
    tau = None if exp_decay in (None, 1.0) else exponential_window_tau_s(n_rec / fs, float(exp_decay))
    exp_window = np.ones(n_rec) if tau is None else np.exp(-np.arange(n_rec) / fs / tau)

    hits: list[Hit] = []
    spectra: list[tuple[np.ndarray, np.ndarray]] = []
    accepted_records: list[tuple[np.ndarray, np.ndarray]] = []  # unwindowed
    force_window_s = (0.0, 0.0)
    for start, where in segments:
        f_rec, x_rec = f_data[where], x_data[:, where]
        trig_at = start + n_pre if f_data.ndim == 1 else int(np.argmax(f_rec >= trigger))
        if f_data.ndim == 1 and (start < 0 or f_rec.size < n_rec):
            reason = "incomplete: the record runs past the " + ("start" if start < 0 else "end") + " of the data"
        else:
            reason = _rejection(f_rec, x_rec, trigger, overload_n, fs)
        hits.append(Hit(int(start), trig_at / fs, float(f_rec.max()), not reason, reason))
        if reason:
            continue
        w_force = _force_window(f_rec)
        if not spectra:
            kept = np.flatnonzero(w_force)
            force_window_s = (kept[0] / fs, (kept[-1] + 1) / fs)
        F = np.fft.rfft(f_rec * w_force * exp_window)
        X = np.fft.rfft(x_rec * exp_window, axis=-1)
        spectra.append((F, X))
        accepted_records.append((f_rec, x_rec))
    if tau is None:
        _warn_if_leaking([x for _, x in accepted_records], record_s=n_rec / fs)
    if not spectra:
        listing = "; ".join(str(h) for h in hits) or f"no sample reaches the trigger level {trigger:.4g} N"
        raise ModelError(f"process_tap_test: no hit accepted ({listing})")

    F_all = np.array([F for F, _ in spectra])
    X_all = np.array([X for _, X in spectra])  # (n_hits, n_out, n_freq)
    s_ff = np.sum(np.abs(F_all) ** 2, axis=0)
    s_fx = np.sum(np.conj(F_all)[:, None, :] * X_all, axis=0)
    s_xx = np.sum(np.abs(X_all) ** 2, axis=0)
    freq = np.fft.rfftfreq(n_rec, 1.0 / fs)
    keep = freq > 0
    with np.errstate(divide="ignore", invalid="ignore"):
        H = s_fx / s_ff if estimator == "H1" else s_xx / np.conj(s_fx)
        coherence = np.abs(s_fx) ** 2 / (s_ff * s_xx)
    keep &= np.all(np.isfinite(H), axis=0)
    names = tuple(outputs) if outputs is not None else tuple(f"y{i + 1}" for i in range(n_out))
    if len(names) != n_out:
        raise ModelError(f"outputs: expected {n_out} names (one per response channel), got {len(names)}")
    rows = []
    for i, kind in enumerate(kinds):
        measured = FRF(freq[keep], H[i, keep][None, None, :], _RESPONSE_FORM[kind], (names[i],), (input,))
        rows.append(measured.to(form).values[0])
    frf = FRF(freq[keep], np.array(rows), form, names, (input,))
    s_avg = s_ff[keep] / len(spectra)
    return TapTestResult(
        frf=frf,
        coherence=np.clip(coherence[:, keep], 0.0, 1.0),
        hits=tuple(hits),
        usable_band_hz=_usable_band(freq[keep], s_avg, float(usable_db)),
        force_spectrum=s_avg,
        estimator=estimator,
        exp_window_tau_s=tau,
        force_window_s=force_window_s,
        record_s=n_rec / fs,
        pretrigger_s=n_pre / fs,
        fs_hz=fs,
        force_n=f_data,
    )
