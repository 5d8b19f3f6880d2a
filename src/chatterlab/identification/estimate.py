"""FRF estimation from an input force and a measured response (paper eqs. 16–21, 26).

Two estimators of ``H(jω) = Y(jω)/U(jω)`` (eq. 16), time convention ``e^{+jωt}``:

* ``method="fft"`` — the paper's swept-sine procedure: both whole records are Fourier
  transformed and divided, ``H = FFT(y)/FFT(u)``.  Exact for a linear system when the record
  holds the whole response (the input has ended and the response has rung down, so that no
  leakage occurs); meaningful only where the input has energy — a chirp ``A·sin(π f₀ t²)`` of
  length ``T`` covers ``0 … f₀T`` Hz, well inside roughly ``[0.05, 0.9]·f₀T``.
* ``method="h1"`` — the H1 estimator ``H₁ = S_uy/S_uu`` from Welch-averaged cross and auto
  spectra (``scipy.signal.csd``/``welch``, segments of ``nperseg`` samples, ``window``,
  ``noverlap``), with the ordinary coherence ``γ² = |S_uy|²/(S_uu S_yy)`` (``scipy.signal.coherence``).
  H1 is unbiased by noise on the output; averaging reduces its variance.  For periodic
  excitation use ``window="boxcar"`` and ``nperseg`` = one period (after the transient): no leakage.

``response`` says what ``y`` is (displacement, velocity or acceleration); the estimate is returned
as the FRF ``form`` asked for (receptance m/N, mobility, inertance m/(s²·N)), converted by powers
of ``jω``.  The 0 Hz bin is never returned.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np

from chatterlab import _limits
from chatterlab import _validation as v
from chatterlab.dynamics import FRF
from chatterlab.dynamics.frf import Form
from chatterlab.errors import ModelError

__all__ = ["FRFEstimate", "estimate_frf", "identify_swept_sine"]

Response = Literal["displacement", "velocity", "acceleration"]
_RESPONSE_FORM: dict[Response, Form] = {
    "displacement": "receptance",
    "velocity": "mobility",
    "acceleration": "inertance",
}


@dataclass(frozen=True, eq=False)
class FRFEstimate:
    """Result of :func:`estimate_frf`.

    Attributes
    ----------
    frf : FRF
        The estimate, shape (1, 1, n_freq), in the form asked for.
    coherence : ndarray, shape (n_freq,) or None
        Ordinary coherence γ² (0…1) of the H1 estimate; None for the single-record FFT division.
    method : {"h1", "fft"}
    n_averages : int
        Number of Welch segments averaged (1 for the FFT division).
    """

    frf: FRF
    coherence: np.ndarray | None
    method: str
    n_averages: int

    def __repr__(self) -> str:
        averages = f", {self.n_averages} averages" if self.method == "h1" else ""
        return f"FRFEstimate({self.method}{averages}: {self.frf!r})"

    def to_dict(self) -> dict:
        out = {"method": self.method, "n_averages": self.n_averages, "frf": self.frf.to_dict()}
        out["coherence"] = None if self.coherence is None else self.coherence.tolist()
        return out

    def plot(self, ax=None):
        """Real and imaginary parts (and the coherence, for H1); returns the axes.

        Parameters
        ----------
        ax : matplotlib Axes, optional
            Axes to draw on; default: a new figure.
        """
        import matplotlib.pyplot as plt

        rows = 2 if self.coherence is None else 3
        if ax is None:
            _, ax = plt.subplots(rows, 1, sharex=True, figsize=(7, 2 + 1.6 * rows))
        ax = np.atleast_1d(ax)
        self.frf.plot(ax[:2])
        if self.coherence is not None:
            ax[2].plot(self.frf.freq_hz, self.coherence)
            ax[2].set_ylabel("coherence γ²")
            ax[2].set_ylim(0, 1.05)
            ax[2].grid(True, alpha=0.3)
            ax[2].set_xlabel("frequency [Hz]")
        return ax


def _sample_rate(fs_hz, t_s, n: int) -> float:
    """The sample rate, Hz, from exactly one of ``fs_hz`` (Hz) and ``t_s`` (``n`` uniform times, s)."""
    if (fs_hz is None) == (t_s is None):
        raise ModelError("estimate_frf: give exactly one of fs_hz= (sample rate, Hz) and t_s= (sample times, s)")
    if fs_hz is not None:
        return v.positive_scalar(fs_hz, "fs_hz", "Hz")
    t = v.increasing_grid(t_s, "t_s")
    if t.size != n:
        raise ModelError(f"t_s: expected {n} times (one per sample of u and y), got {t.size}")
    steps = np.diff(t)
    if np.max(np.abs(steps - steps.mean())) > 1e-6 * steps.mean():
        raise ModelError("t_s: the samples must be uniformly spaced")
    return 1.0 / float(steps.mean())


def estimate_frf(
    u,
    y,
    *,
    fs_hz: float | None = None,
    t_s=None,
    method: Literal["h1", "fft"] = "h1",
    nperseg: int | None = None,
    noverlap: int | None = None,
    window: str = "hann",
    response: Response = "displacement",
    form: Form = "receptance",
    band_hz: tuple[float, float] | None = None,
    output: str = "y",
    input: str = "u",
) -> FRFEstimate:
    """Estimate the FRF from ``u`` (force, N) to ``y`` (see the module doc).

    Parameters
    ----------
    u, y : array_like, shape (n_t,)
        Input force, N, and measured response: m, m/s or m/s² as ``response`` says.
    fs_hz : float, optional
        Sample rate, Hz.
    t_s : array_like, shape (n_t,), optional
        The uniform sample times, s.  Give exactly one of ``fs_hz`` and ``t_s``.
    method : {"h1", "fft"}
    nperseg, noverlap : int, optional
        Welch segment length and overlap (H1); default 1/8 of the record and half a segment.
    window : str
        Window of the Welch segments (H1), any ``scipy.signal.get_window`` name.
    response : {"displacement", "velocity", "acceleration"}
        What ``y`` measures.
    form : {"receptance", "mobility", "inertance"}
        Form of the returned FRF.
    band_hz : (float, float), optional
        Keep only frequencies in this closed band, Hz.
    output, input : str
        Channel names of the returned FRF.

    Examples
    --------
    A periodic random force (N) through a known SDOF receptance (500 Hz, ζ = 3 %, k = 2·10⁷ N/m),
    sampled at 8192 Hz for 1 s; the estimate recovers the FRF, 1/(2ζk) in magnitude at resonance:

    >>> from chatterlab.dynamics import Structure, frf
    >>> fs_hz, n = 8192.0, 8192
    >>> force = np.random.default_rng(0).standard_normal(n)
    >>> g = frf(Structure.from_modal([500.0], [0.03], k=[2e7]), np.fft.rfftfreq(n, 1.0 / fs_hz))
    >>> y = np.fft.irfft(np.fft.rfft(force) * g.values[0, 0], n)
    >>> est = estimate_frf(force, y, fs_hz=fs_hz, method="fft").frf
    >>> i = int(np.argmax(np.abs(est.values[0, 0])))
    >>> print(f"{est.freq_hz[i]:.0f} Hz, |G| * 2 zeta k = {abs(est.values[0, 0, i]) * 2 * 0.03 * 2e7:.4f}")
    500 Hz, |G| * 2 zeta k = 1.0000
    """
    u = v.finite_array(u, "u", ndim=1)
    y = v.finite_array(y, "y", ndim=1)
    if u.size != y.size:
        raise ModelError(f"u, y: expected the same number of samples, got {u.size} and {y.size}")
    if u.size < 8:
        raise ModelError(f"u: expected at least 8 samples, got {u.size}")
    if response not in _RESPONSE_FORM:
        raise ModelError(f"response: expected one of {list(_RESPONSE_FORM)}, got {response!r}")
    fs = _sample_rate(fs_hz, t_s, u.size)
    if method == "fft":
        f = np.fft.rfftfreq(u.size, 1.0 / fs)
        U, Y = np.fft.rfft(u), np.fft.rfft(y)
        with np.errstate(divide="ignore", invalid="ignore"):
            H = Y / U
        coherence, n_avg = None, 1
    elif method == "h1":
        from scipy import signal  # imported here: scipy.signal (with scipy.stats) costs ~1 s to import

        seg = int(nperseg) if nperseg is not None else max(u.size // 8, 8)
        if not 8 <= seg <= u.size:
            raise ModelError(f"nperseg: expected 8 <= nperseg <= {u.size} (the record length), got {nperseg!r}")
        over = seg // 2 if noverlap is None else int(noverlap)
        if not 0 <= over < seg:
            raise ModelError(f"noverlap: expected 0 <= noverlap < nperseg = {seg}, got {noverlap!r}")
        try:
            signal.get_window(window, seg)
        except (ValueError, TypeError) as exc:
            raise ModelError(f"window: not a window scipy.signal.get_window knows ({exc}), got {window!r}") from None
        opts = dict(fs=fs, window=window, nperseg=seg, noverlap=over, detrend=False)
        f, S_uy = signal.csd(u, y, **opts)
        _, S_uu = signal.welch(u, **opts)
        _, coherence = signal.coherence(u, y, **opts)
        with np.errstate(divide="ignore", invalid="ignore"):
            H = S_uy / S_uu
        n_avg = 1 + (u.size - seg) // (seg - over)
    else:
        raise ModelError(f"method: expected 'h1' or 'fft', got {method!r}")
    keep = f > 0
    if band_hz is not None:
        lo, hi = (float(b) for b in band_hz)
        if not 0 <= lo < hi:
            raise ModelError(f"band_hz: expected 0 <= low < high, got {band_hz!r}")
        keep &= (f >= lo) & (f <= hi)
    keep &= np.isfinite(H)
    if not np.any(keep):
        raise ModelError("estimate_frf: no frequency with input energy is left in the band")
    raw = FRF(f[keep], H[keep][None, None, :], _RESPONSE_FORM[response], (output,), (input,))
    return FRFEstimate(
        frf=raw.to(form),
        coherence=None if coherence is None else np.asarray(coherence)[keep],
        method=method,
        n_averages=int(n_avg),
    )


def _check_size(system, record_s: float, h: float, f_max: float, rate: float, default_step: bool, forces) -> None:
    """Refuse a record too long for memory before it is simulated (see :mod:`chatterlab._limits`).

    Besides the simulation's own arrays (:func:`~chatterlab.simulation.simulate`), the estimate
    holds the two records and their spectra: about 6 more rows of floats per sample.
    """
    from chatterlab.simulation.simulate import linear_part, run_size

    n_samples = record_s / h + 1
    memory, steps = run_size(linear_part(system), n_samples, h, n_outputs=1, forces=forces)
    step = f"the default step 1/(20·max freq) = {h:.3g} s" if default_step else f"--dt {h:g} s"
    _limits.check(
        f"--max-freq-hz {f_max:g} Hz at --rate {rate:g} Hz/s: a record of {record_s:.3g} s at {step}",
        memory_bytes=memory + 6 * _limits.FLOAT_BYTES * n_samples,
        steps=steps,
    )


def identify_swept_sine(
    system,
    *,
    channel: str,
    amplitude_n: float = 50.0,
    rate_hz_per_s: float = 400.0,
    max_freq_hz: float = 1000.0,
    forces: Sequence = (),
    dt_s: float | None = None,
    ring_down_s: float | None = None,
    method: Literal["h1", "fft"] = "fft",
    form: Form = "receptance",
    nperseg: int | None = None,
) -> FRFEstimate:
    """The paper's swept-sine identification (eqs. 20–21, 26) of the point FRF at ``channel``.

    A chirp ``A·sin(π f₀ t²)`` of force sweeps 0 … ``max_freq_hz`` at ``channel``; the displacement
    at the same channel is simulated (with the nonlinear ``forces``, if any — the estimate is then
    the linearisation around this excitation level) and the FRF estimated from both records
    (default: FFT division) over the band the chirp covers well, ``[0.05, 0.9]·max_freq_hz``.

    Parameters
    ----------
    system : Structure or StateSpace
    channel : str
        Force and response channel, e.g. ``"tool.u"``.
    amplitude_n : float
        A, N (paper: 50 N).
    rate_hz_per_s : float
        f₀, Hz/s (paper: 400 Hz/s).
    max_freq_hz : float
        End of the sweep, Hz; the sweep lasts ``max_freq_hz/rate_hz_per_s``.
    forces : sequence
        Nonlinear force elements for :func:`~chatterlab.simulation.simulate` (e.g. friction).
    dt_s : float, optional
        Step, s; default ``1/(20·max_freq_hz)`` (FOH error of the force below 0.5 % in the band).
    ring_down_s : float, optional
        Record length after the sweep, s; default 5 time constants ``5/(ζω_n)`` of the least-damped
        mode, at most 2 s and at least 0.2 s.
    method, form, nperseg
        As for :func:`estimate_frf`.
    """
    from chatterlab.dynamics import modes
    from chatterlab.simulation import chirp, simulate

    f_max = v.positive_scalar(max_freq_hz, "max_freq_hz", "Hz")
    sweep = chirp(amplitude_n, rate_hz_per_s, f_max / v.positive_scalar(rate_hz_per_s, "rate_hz_per_s", "Hz/s"))
    h = 1.0 / (20.0 * f_max) if dt_s is None else v.positive_scalar(dt_s, "dt_s", "s")
    if ring_down_s is None:
        m = modes(system)
        sigma = -m.eigenvalues.real
        slowest = float(np.min(sigma[sigma > 0])) if np.any(sigma > 0) else 1.0
        tail = float(np.clip(5.0 / slowest, 0.2, 2.0))
    else:
        tail = v.positive_scalar(ring_down_s, "ring_down_s", "s")
    _check_size(system, sweep.duration_s + tail, h, f_max, sweep.rate_hz_per_s, dt_s is None, forces)
    response = simulate(
        system,
        duration_s=sweep.duration_s + tail,
        dt_s=h,
        inputs={channel: sweep},
        forces=forces,
        outputs=[channel],
        on_coarse="substep",
    )
    return estimate_frf(
        sweep(response.t),
        response[channel],
        t_s=response.t,
        method=method,
        form=form,
        band_hz=(0.05 * f_max, 0.9 * f_max),
        nperseg=nperseg,
        output=channel,
        input=channel,
    )
