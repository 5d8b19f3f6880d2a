"""Regenerative chatter in time: a cut started from a small disturbance, and what became of it.

The run starts at the static equilibrium of the steady cut (nominal force ``C0·b·h`` along the
cut's force direction, the surface of the previous revolution at the same static deflection),
displaced by ``disturbance_m`` along the cut normal in the shape of the static response to a
force along f.  The run is judged over its later half:

* ``growth_rate_per_s`` — σ of the envelope (:func:`~chatterlab.simulation.fit_growth`) of the
  chip-thickness variation ``y_N + h = y(t) − s(t − T_d)``.  For a linear run it grows with every
  characteristic root as the vibration does (the factor ``1 − e^{−λT_d}`` changes amplitudes, not
  rates), but slow non-oscillating motions — a feed drive's position loop settling — hardly
  change the chip and so do not mask the chatter root;
* ``chatter_freq_hz`` — its dominant frequency;
* ``fraction_out_of_cut`` — the share of that window during which the tool left the cut;
* ``stable`` — the envelope decays and the tool never left the cut in that window.  With loss
  of contact an unstable cut does not grow without bound: it settles to a limit cycle whose
  amplitude (``chatter_amplitude_m``, half the peak-to-peak of the vibration ``y − y_static``
  along the normal over the last tenth of the run) is reported, with ``max_amplitude_m``, the
  largest ``|y − y_static|``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from chatterlab import _limits
from chatterlab import _validation as v
from chatterlab.dynamics import StateSpace, Structure
from chatterlab.errors import ModelError
from chatterlab.process.cut import OrthogonalCut
from chatterlab.simulation._stepping import _OVERFLOW, _Breakdown
from chatterlab.simulation.forces import RegenerativeCut
from chatterlab.simulation.growth import GrowthFit, fit_growth
from chatterlab.simulation.response import TimeResponse
from chatterlab.simulation.saturation import DriveSaturation
from chatterlab.simulation.simulate import (
    Engine,
    _fastest_pair,
    _force_column,
    _in_cut_matrix,
    linear_part,
    run_size,
    simulate,
    static_state,
)

__all__ = ["ChatterRun", "simulate_chatter", "default_step"]

_STEPS_PER_PERIOD = 40  # of the fastest resolved mode: keeps the delay-equation growth rate to ~0.01 1/s
_CHECKED_STEPS_PER_PERIOD = 10  # the least a given --dt must resolve (simulate's own default)
_DEAD_BELOW = 1e-9  # a vibration this far below its peak has died out (rounding noise remains)


@dataclass(frozen=True, eq=False)
class ChatterRun:
    """Result of :func:`simulate_chatter` (see the module doc for the quantities).

    Parameters
    ----------
    response : TimeResponse
        The simulated signals.
    vibration_m : ndarray, shape (n_t,)
        Tool vibration ``y − y_static`` along the cut normal, m.
    chip_variation_m : ndarray, shape (n_t,)
        Chip-thickness variation ``y(t) − s(t − T_d)``, m.
    growth : GrowthFit
        Envelope fit of the chip-thickness variation over the later half.
    speed_rpm, width_m, feed_m : float
        The cut: spindle speed (rpm), width (m) and feed per revolution (m).
    loss_of_contact : bool
        Whether the tool could leave the cut.
    stable : bool
        The envelope decays and the tool never left the cut in the judged window.
    max_amplitude_m, chatter_amplitude_m : float
        Largest ``|y − y_static|`` and half the peak-to-peak over the last tenth of the run, m.
    fraction_out_of_cut : float
        Share of the judged window with the tool out of the cut (dimensionless).
    """

    response: TimeResponse
    vibration_m: np.ndarray
    chip_variation_m: np.ndarray
    growth: GrowthFit
    speed_rpm: float
    width_m: float
    feed_m: float
    loss_of_contact: bool
    stable: bool
    max_amplitude_m: float
    chatter_amplitude_m: float
    fraction_out_of_cut: float

    def __repr__(self) -> str:
        state = "stable" if self.stable else "chatter"
        return (
            f"ChatterRun({self.speed_rpm:g} rpm, b {1e3 * self.width_m:.4g} mm: {state}, growth "
            f"{self.growth.growth_rate_per_s:.4g} 1/s at {self.growth.freq_hz:.1f} Hz, max amplitude "
            f"{1e6 * self.max_amplitude_m:.4g} µm, out of cut {100 * self.fraction_out_of_cut:.3g} %)"
        )

    def to_dict(self) -> dict:
        """The summary (JSON-ready), without the time signals."""
        return {
            "speed_rpm": self.speed_rpm,
            "width_m": self.width_m,
            "feed_m": self.feed_m,
            "loss_of_contact": self.loss_of_contact,
            "duration_s": float(self.response.t[-1]),
            "dt_s": self.response.dt_s,
            "growth_rate_per_s": self.growth.growth_rate_per_s,
            "chatter_freq_hz": self.growth.freq_hz,
            "stable": self.stable,
            "max_amplitude_m": self.max_amplitude_m,
            "chatter_amplitude_m": self.chatter_amplitude_m,
            "fraction_out_of_cut": self.fraction_out_of_cut,
            "fit_window_s": list(self.growth.window_s),
        }

    def plot(self, ax=None):
        """Tool vibration along the normal and chip-thickness variation with its fitted envelope (µm).

        Returns the two axes.

        Parameters
        ----------
        ax : array of two matplotlib Axes, optional
            Axes to draw on; default: a new figure.
        """
        import matplotlib.pyplot as plt

        if ax is None:
            _, ax = plt.subplots(2, 1, sharex=True, figsize=(7, 5))
        ax = np.atleast_1d(ax)
        t = self.response.t
        ax[0].plot(t, 1e6 * self.vibration_m, lw=0.6)
        ax[0].set_ylabel("y − y_static [µm]")
        ax[1].plot(t, 1e6 * self.chip_variation_m, lw=0.6, label="chip-thickness variation")
        t0, t1 = self.growth.window_s
        tw = np.linspace(t0, t1, 50)
        env = self.growth.envelope_start_m * np.exp(self.growth.growth_rate_per_s * (tw - t0))
        ax[1].plot(tw, 1e6 * env, "r--", lw=1.0, label=f"envelope, σ = {self.growth.growth_rate_per_s:.3g} 1/s")
        ax[1].plot(tw, -1e6 * env, "r--", lw=1.0)
        ax[1].set_ylabel("y_N + h [µm]")
        ax[1].set_xlabel("time [s]")
        state = "stable" if self.stable else "chatter"
        ax[0].set_title(
            f"{self.speed_rpm:g} rpm, b = {1e3 * self.width_m:g} mm: {state} at {self.growth.freq_hz:.1f} Hz",
            fontsize="medium",
        )
        for a in ax:
            a.grid(True, alpha=0.3)
        ax[1].legend(loc="best", fontsize="small")
        return ax


def _judge(t: np.ndarray, chip_variation: np.ndarray) -> GrowthFit:
    """Growth fit over the later half — or, when the vibration died out into rounding noise
    (nine decades below its peak) before that, over the later half of the part before it did."""
    floor = _DEAD_BELOW * float(np.max(np.abs(chip_variation)))
    alive = np.flatnonzero(np.abs(chip_variation) > floor)
    end = int(alive[-1]) + 1 if alive.size else t.size
    if end < t.size // 2:
        return fit_growth(t[:end], chip_variation[:end], start_fraction=0.5, floor=floor)
    return fit_growth(t, chip_variation, start_fraction=0.5, floor=floor)


def _check_step(ss: StateSpace, regen: RegenerativeCut, h: float, resolve_hz: float | None) -> None:
    """Refuse a ``--dt`` that does not resolve the modes in the cut (10 steps per period, as simulate asks)."""
    root = _fastest_pair(_in_cut_matrix(ss, regen), resolve_hz)
    if root is None:
        return
    f_d = root.imag / (2 * np.pi)
    need = 1.0 / (_CHECKED_STEPS_PER_PERIOD * f_d)
    if h > need * (1 + 1e-12):
        nyquist = (
            f", above the step's Nyquist frequency {0.5 / h:.4g} Hz: the stored surface would alias it"
            if h * f_d >= 0.5
            else ""
        )
        raise ModelError(
            f"--dt {h:g} s does not resolve the mode at {f_d:.4g} Hz in the cut (C0·b = {regen.stiffness_n_m:.3g} N/m "
            f"at --width-mm {1e3 * regen.width_m:g}){nyquist}; need --dt <= {need:.3g} s "
            f"({_CHECKED_STEPS_PER_PERIOD} steps per period), or leave --dt to its default"
        )


def _default_step(
    ss: StateSpace, speed_rpm: float, resolve_hz: float | None, cut: RegenerativeCut | None
) -> tuple[float, str]:
    """:func:`default_step` and what decided it, in the words of the command line."""
    delay = 60.0 / v.positive_scalar(speed_rpm, "speed_rpm", "rev/min")
    h, reason = delay / 2.0, f"2 steps per delay T_d = {delay:.3g} s at --speed-rpm {speed_rpm:g}"
    systems = [(ss.A, "")]
    if cut is not None:
        where = f" in the cut (C0·b = {cut.stiffness_n_m:.3g} N/m at --width-mm {1e3 * cut.width_m:g})"
        systems.append((_in_cut_matrix(ss, cut), where))
    for A, where in systems:
        root = _fastest_pair(A, resolve_hz)
        if root is not None and 2 * np.pi / (_STEPS_PER_PERIOD * root.imag) < h:
            h = 2 * np.pi / (_STEPS_PER_PERIOD * root.imag)
            reason = f"{_STEPS_PER_PERIOD} steps per period of the mode at {root.imag / (2 * np.pi):.4g} Hz{where}"
    return h, reason


def default_step(
    system: Structure | StateSpace,
    speed_rpm: float,
    *,
    resolve_hz: float | None = None,
    cut: RegenerativeCut | None = None,
) -> float:
    """A step with 40 steps per damped period of the fastest resolved mode and ≥ 2 per delay, s.

    With ``cut``, the modes of the system *in* the cut (its stiffness C0·b added) count too: a
    wide cut raises the frequency the step must resolve (docs/time-domain.md).
    """
    return _default_step(linear_part(system), speed_rpm, resolve_hz, cut)[0]


def simulate_chatter(
    system: Structure | StateSpace,
    cut: OrthogonalCut,
    *,
    speed_rpm: float,
    width_m: float,
    duration_s: float,
    point: str = "tool",
    feed_m: float = 1e-4,
    loss_of_contact: bool = True,
    disturbance_m: float = 1e-6,
    dt_s: float | None = None,
    resolve_hz: float | None = None,
    drives: tuple = (),
    progress: Callable[[str, int, int], None] | None = None,
    engine: Engine = "auto",
) -> ChatterRun:
    """Simulate the regenerative cut (eq. 4) from a small disturbance and judge its stability.

    Parameters
    ----------
    system : Structure or StateSpace
        The machine (with drives, if coupled) with the tool channels ``point.direction``.
    cut : OrthogonalCut
    speed_rpm : float
        Spindle speed, rev/min.
    width_m : float
        Chip width b, m.
    duration_s : float
        Simulated time, s.
    feed_m : float
        Feed per revolution h, m (default 0.1 mm).  Loss of contact needs a chip: the tool leaves
        the cut when the vibration exceeds it, so ``feed_m > 0`` is required with it.
    loss_of_contact : bool
        False: the linear delay equation.
    disturbance_m : float
        Initial displacement along the normal, m.
    dt_s : float, optional
        Step, s; default :func:`default_step`.
    resolve_hz : float, optional
        Modes above this natural frequency need not be resolved (see :func:`simulate`).
    drives : tuple of FeedDrive
        Drives coupled in ``system`` whose current/voltage limits apply (those with any limit set).
    progress : callable, optional
        ``progress(stage, done, total)`` as the time steps advance (see :func:`simulate`).
    point : str
        Tool point whose channels ``point.direction`` carry the cut.
    engine : {"auto", "compiled", "numpy"}
        The step loop (see :func:`simulate`): compiled with numba when installed, or numpy.
    """
    if loss_of_contact and not feed_m > 0:
        raise ModelError(f"feed_m: loss of contact needs a chip, expected a feed per revolution > 0 m, got {feed_m!r}")
    regen = RegenerativeCut(cut, width_m, speed_rpm, feed_m, point, loss_of_contact, "cubic")
    disturbance = v.positive_scalar(disturbance_m, "disturbance_m", "m")
    ss = linear_part(system)
    b_f, c_n = _force_column(ss, regen)
    unit = static_state(ss, b_f, 1.0)
    y_unit = float(c_n @ unit)
    if y_unit == 0.0:
        raise ModelError("cut: a static force along the cut's force direction does not move the tool along its normal")
    x_static = unit * (regen.stiffness_n_m * regen.feed_m)
    x0 = x_static + unit * (disturbance / y_unit)
    run_s = v.positive_scalar(duration_s, "duration_s", "s")
    if dt_s is None:
        h_default, why = _default_step(ss, regen.speed_rpm, resolve_hz, regen)
        n_steps = math.ceil(run_s / h_default)
        h = run_s / n_steps  # a whole number of steps: the run ends at duration_s
        step = f"the default step {h:.3g} s ({why})"
    else:
        h = v.positive_scalar(dt_s, "dt_s", "s")
        n_steps, step = round(run_s / h), f"--dt {h:g} s"
        _check_step(ss, regen, h, resolve_hz)
    limited = [
        DriveSaturation(d)
        for d in drives
        if d.saturation_limits().current_a is not None or d.saturation_limits().voltage_v is not None
    ]
    memory, steps = run_size(ss, n_steps + 1, h, n_outputs=len(ss.outputs), forces=[regen, *limited])
    what = f"--duration {run_s:g} s at {step}"
    if regen.delay_s / h > n_steps:  # the stored surface of one revolution outweighs the run
        what += f", with one revolution of surface (T_d = {regen.delay_s:.3g} s at --speed-rpm {regen.speed_rpm:g})"
    _limits.check(what, memory_bytes=memory, steps=steps)
    try:
        response = simulate(
            ss,
            duration_s=run_s,
            dt_s=h,
            forces=[regen, *limited],
            x0=x0,
            resolve_hz=resolve_hz,
            progress=progress,
            engine=engine,
        )
    except _Breakdown as exc:
        raise ModelError(
            f"--width-mm {1e3 * regen.width_m:g} at {step}: numerical breakdown at t = {exc.t_s:.4g} s "
            f"(the state overflowed {_OVERFLOW:.2g} or became NaN): no verdict; "
            + (
                "the linear cut grows without bound, shorten --duration"
                if not regen.loss_of_contact
                else "give a finer --dt"
            )
        ) from None
    normal = np.array([response[ch] for ch in regen.channels])
    vibration = cut.normal @ normal - float(c_n @ x_static)
    chip_variation = response["cut.chip_thickness_m"] + regen.feed_m
    growth = _judge(response.t, chip_variation)
    late = response.t >= growth.window_s[0]
    out_of_cut = float(np.mean(response["cut.in_cut"][late] < 0.5))
    last = response.t >= response.t[-1] - 0.1 * (response.t[-1] - response.t[0])
    return ChatterRun(
        response=response,
        vibration_m=vibration,
        chip_variation_m=chip_variation,
        growth=growth,
        speed_rpm=regen.speed_rpm,
        width_m=regen.width_m,
        feed_m=regen.feed_m,
        loss_of_contact=regen.loss_of_contact,
        stable=bool(growth.growth_rate_per_s < 0 and out_of_cut == 0.0),
        max_amplitude_m=float(np.max(np.abs(vibration))),
        chatter_amplitude_m=float(0.5 * np.ptp(vibration[last])),
        fraction_out_of_cut=out_of_cut,
    )
