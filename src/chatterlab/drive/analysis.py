"""Drive analysis: open-loop Bode data with margins, closed-loop bandwidths, step responses, servo stiffness.

Definitions (negative feedback, open loop ``L = C_X G_X`` of :mod:`chatterlab.drive.loops`):

* gain crossover ``|L(jω_c)| = 1``; phase margin ``PM = 180° + ∠L(jω_c)``;
* phase crossover ``∠L(jω_p) = -180°`` (``L`` on the negative real axis); gain margin
  ``GM = 1/|L(jω_p)|``.  With several crossovers the most critical is reported: the smallest PM,
  the GM closest to 1 (0 dB);
* closed-loop bandwidth: the lowest frequency where ``|T|`` falls 3 dB below its low-frequency value;
* static servo stiffness at the tool (:func:`static_stiffness`): see its docstring.

Step responses use the exact zero-order-hold discretisation ``exp([[A, B], [0, 0]] Δt)``.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, replace

import numpy as np
from scipy import linalg

from chatterlab.drive.controllers import P
from chatterlab.drive.coupling import FeedDrive, couple, position_row
from chatterlab.drive.loops import closed_drive_loop, find_drive, loop_plant, siso_response
from chatterlab.dynamics import StateSpace, Structure, frf, modes
from chatterlab.errors import ModelError

__all__ = [
    "LoopAnalysis",
    "StepResponse",
    "StaticStiffness",
    "analyze_loop",
    "step_response",
    "static_stiffness",
    "to_control",
]

_DEFAULT_GRID_HZ = np.logspace(-2, 4, 601)  # 100 points per decade; crossings are refined


@dataclass(frozen=True, eq=False)
class LoopAnalysis:
    """Open- and closed-loop frequency response of one loop, with margins and bandwidth.

    Attributes
    ----------
    drive, loop : str
    freq_hz : ndarray, shape (n_freq,)
    open_loop : ndarray, shape (n_freq,), complex — ``L(jω)``, dimensionless.
    closed_loop : ndarray, shape (n_freq,), complex — ``T(jω)`` from the coupled model, in the
        loop's units per unit of them (dimensionless).
    gain_margin : float — ``1/|L(jω_p)|``, dimensionless (``inf`` without a phase crossover).
    phase_crossover_hz : float — ω_p/2π (``nan`` if none).
    phase_margin_deg : float — ``180° + ∠L(jω_c)`` (``nan`` without a gain crossover).
    gain_crossover_hz : float — ω_c/2π (``nan`` if none).
    bandwidth_hz : float — −3 dB frequency of ``T`` (``nan`` if not reached in ``freq_hz``).
    stable : bool — the closed loop's eigenvalues all have negative real parts.
    """

    drive: str
    loop: str
    freq_hz: np.ndarray
    open_loop: np.ndarray
    closed_loop: np.ndarray
    gain_margin: float
    phase_crossover_hz: float
    phase_margin_deg: float
    gain_crossover_hz: float
    bandwidth_hz: float
    stable: bool

    def __repr__(self) -> str:
        return (
            f"LoopAnalysis({self.drive}.{self.loop}: {'stable' if self.stable else 'unstable'}, bandwidth "
            f"{self.bandwidth_hz:.4g} Hz, gain margin {self.gain_margin_db:.3g} dB at "
            f"{self.phase_crossover_hz:.4g} Hz, "
            f"phase margin {self.phase_margin_deg:.3g}° at {self.gain_crossover_hz:.4g} Hz)"
        )

    @property
    def gain_margin_db(self) -> float:
        return 20.0 * np.log10(self.gain_margin)

    def to_dict(self) -> dict:
        return {
            "drive": self.drive,
            "loop": self.loop,
            "gain_margin": self.gain_margin,
            "gain_margin_db": self.gain_margin_db,
            "phase_crossover_hz": self.phase_crossover_hz,
            "phase_margin_deg": self.phase_margin_deg,
            "gain_crossover_hz": self.gain_crossover_hz,
            "bandwidth_hz": self.bandwidth_hz,
            "stable": self.stable,
        }

    def plot(self, ax=None):
        """Bode plot of ``L`` (magnitude in dB, phase in degrees) with the margins and ``|T|``.

        Parameters
        ----------
        ax : array of two matplotlib Axes, optional
            Axes to draw on; default: a new figure.
        """
        import matplotlib.pyplot as plt

        if ax is None:
            _, ax = plt.subplots(2, 1, sharex=True, figsize=(7, 5))
        ax = np.atleast_1d(ax)
        ax[0].semilogx(self.freq_hz, 20 * np.log10(np.abs(self.open_loop)), label="open loop L")
        ax[0].semilogx(self.freq_hz, 20 * np.log10(np.abs(self.closed_loop)), "--", label="closed loop T")
        ax[0].axhline(0.0, color="k", lw=0.5)
        phase = np.degrees(np.unwrap(np.angle(self.open_loop)))
        phase -= 360.0 * np.ceil(phase[0] / 360.0)  # a low-pass loop starts in (-360°, 0]
        ax[1].semilogx(self.freq_hz, phase)
        ax[1].axhline(-180.0, color="k", lw=0.5)
        if np.isfinite(self.gain_crossover_hz):
            ax[1].axvline(self.gain_crossover_hz, color="C2", lw=0.8, label=f"PM {self.phase_margin_deg:.1f}°")
        if np.isfinite(self.phase_crossover_hz):
            ax[0].axvline(self.phase_crossover_hz, color="C3", lw=0.8, label=f"GM {self.gain_margin_db:.1f} dB")
        ax[0].set_ylabel("|L|, |T| [dB]")
        ax[1].set_ylabel("∠L [deg]")
        ax[1].set_xlabel("frequency [Hz]")
        ax[0].set_title(f"drive {self.drive}: {self.loop} loop")
        for a in ax:
            a.grid(True, which="both", alpha=0.3)
            a.legend(loc="best", fontsize="small")
        return ax


def _refine(fun, f_lo: float, f_hi: float) -> float:
    """Root of ``fun`` (a function of frequency in Hz) bracketed in [f_lo, f_hi], by Brent's method."""
    from scipy import optimize  # here: importing scipy.optimize costs ~0.3 s

    return float(optimize.brentq(fun, f_lo, f_hi, xtol=1e-12 * f_hi, rtol=1e-12))


def _open_loop_at(plant: StateSpace, controller, f_hz: float) -> complex:
    s = 2j * np.pi * f_hz
    return complex(controller.response(s) * siso_response(plant, s))


def _margins(plant, controller, f: np.ndarray, L: np.ndarray) -> tuple[float, float, float, float]:
    """(gain_margin, phase_crossover_hz, phase_margin_deg, gain_crossover_hz) from a grid, refined."""
    pm, f_c = np.nan, np.nan
    mag = np.log(np.abs(L))
    for k in np.flatnonzero(np.sign(mag[:-1]) != np.sign(mag[1:])):
        fc = _refine(lambda x: np.log(abs(_open_loop_at(plant, controller, x))), f[k], f[k + 1])
        margin = float(np.degrees(np.angle(-_open_loop_at(plant, controller, fc))))
        if np.isnan(pm) or margin < pm:
            pm, f_c = margin, fc
    gm, f_p = np.inf, np.nan
    im = L.imag
    for k in np.flatnonzero((np.sign(im[:-1]) != np.sign(im[1:])) & (L.real[:-1] + L.real[1:] < 0)):
        fp = _refine(lambda x: _open_loop_at(plant, controller, x).imag, f[k], f[k + 1])
        value = _open_loop_at(plant, controller, fp).real
        if value >= 0:
            continue
        margin = -1.0 / value
        if not np.isfinite(f_p) or abs(np.log(margin)) < abs(np.log(gm)):
            gm, f_p = margin, fp
    return gm, f_p, pm, f_c


def _bandwidth(system: StateSpace, f: np.ndarray, T: np.ndarray) -> float:
    reference = abs(T[0]) / np.sqrt(2.0)
    below = np.flatnonzero(np.abs(T) < reference)
    if below.size == 0 or below[0] == 0:
        return float("nan")
    k = int(below[0])
    return _refine(lambda x: abs(siso_response(system, 2j * np.pi * x)) - reference, f[k - 1], f[k])


def analyze_loop(structure: Structure, drives, drive: str, loop: str, *, freq_hz=None) -> LoopAnalysis:
    """Bode data, margins and bandwidth of ``loop`` of ``drive`` in the coupled model.

    The loops inside ``loop`` are closed, those outside open (the classic cascade view).  Warns
    when the closed loop is unstable.

    Parameters
    ----------
    structure : Structure
    drives : sequence of FeedDrive
    drive : str
        Name of the drive.
    loop : {"current", "speed", "position"}
    freq_hz : array_like, optional
        Strictly increasing grid, Hz (> 0); default 0.01 Hz … 10 kHz, 100 points per decade.
    """
    f = _DEFAULT_GRID_HZ if freq_hz is None else np.asarray(freq_hz, dtype=float)
    if f.ndim != 1 or f.size < 2 or f[0] <= 0:
        raise ModelError("freq_hz: expected at least two frequencies > 0 Hz")
    drives = tuple(drives)
    plant = loop_plant(structure, drives, drive, loop)
    controller = find_drive(drives, drive)[1].cascade.controllers()[loop]
    closed = closed_drive_loop(structure, drives, drive, loop)
    assert controller is not None  # an open loop was rejected just above
    # With its outer loops open the axis is free: a double (defective) root at 0, where the modal
    # superposition of ``frf`` cannot be used.
    L = controller.response(2j * np.pi * f) * frf(plant, f, method="direct").values[0, 0]
    T = L / (1.0 + L)  # the closed loop, as couple() builds it (checked against it in the tests)
    gm, f_p, pm, f_c = _margins(plant, controller, f, L)
    stable = modes(closed).max_real_part < 0
    if not stable:
        warnings.warn(f"drive {drive!r}: the closed {loop} loop is unstable", stacklevel=2)
    return LoopAnalysis(drive, loop, f, L, T, gm, f_p, pm, f_c, _bandwidth(closed, f, T), stable)


@dataclass(frozen=True, eq=False)
class StepResponse:
    """Unit-step response of a closed loop (reference → measured quantity).

    Attributes
    ----------
    drive, loop : str
    t_s : ndarray, shape (n,) — time, s.
    y : ndarray, shape (n,) — response per unit step (A/A, (rad/s)/(rad/s) or m/m).
    overshoot_percent : float — ``100 (max y - y_end)/y_end``.
    rise_time_s : float — 10 % → 90 % of ``y_end``.
    settling_time_s : float — last time ``|y - y_end| > 2 % y_end``.
    """

    drive: str
    loop: str
    t_s: np.ndarray
    y: np.ndarray
    overshoot_percent: float
    rise_time_s: float
    settling_time_s: float

    def __repr__(self) -> str:
        return (
            f"StepResponse({self.drive}.{self.loop}: overshoot {self.overshoot_percent:.3g} %, rise "
            f"{1e3 * self.rise_time_s:.4g} ms, settling {1e3 * self.settling_time_s:.4g} ms; "
            f"{self.t_s.size} samples)"
        )

    def to_dict(self) -> dict:
        return {
            "drive": self.drive,
            "loop": self.loop,
            "overshoot_percent": self.overshoot_percent,
            "rise_time_s": self.rise_time_s,
            "settling_time_s": self.settling_time_s,
        }

    def plot(self, ax=None):
        """The response against time, with the unit step; returns the axes.

        Parameters
        ----------
        ax : matplotlib Axes, optional
            Axes to draw on; default: a new figure.
        """
        import matplotlib.pyplot as plt

        if ax is None:
            _, ax = plt.subplots(figsize=(7, 3.5))
        ax.plot(self.t_s, self.y, label=f"{self.drive} {self.loop} loop")
        ax.axhline(1.0, color="k", lw=0.5)
        ax.set_xlabel("time [s]")
        ax.set_ylabel("response to a unit step")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize="small")
        return ax


def simulate_step(system: StateSpace, t_s: np.ndarray) -> np.ndarray:
    """Unit-step response of a one-input system from rest on a uniform grid, shape (n_out, n)."""
    dt = float(t_s[1] - t_s[0])
    n, m = system.n_states, system.B.shape[1]
    block = np.zeros((n + m, n + m))
    block[:n, :n] = system.A
    block[:n, n:] = system.B
    phi = linalg.expm(block * dt)
    Phi, Gamma = phi[:n, :n], phi[:n, n:].sum(axis=1)
    x = np.zeros(n)
    states = np.empty((t_s.size, n))
    for k in range(t_s.size):
        states[k] = x
        x = Phi @ x + Gamma
    return system.C @ states.T + system.D.sum(axis=1)[:, None]


def step_response(
    structure: Structure, drives, drive: str, loop: str, *, t_end_s: float | None = None, n_steps: int = 4000
) -> StepResponse:
    """Unit-step response of the closed ``loop`` (outer loops open), exact ZOH discretisation.

    ``t_end_s`` defaults to ``5/bandwidth`` of the loop.

    Parameters
    ----------
    structure : Structure
        Linearized mechanics the drives act on.
    drives : sequence of FeedDrive
        All feed drives of the machine.
    drive : str
        Name of the drive.
    loop : {"current", "speed", "position"}
        The loop.
    t_end_s : float, optional
        Duration, s; default: 5/bandwidth of the loop.
    n_steps : int
        Number of time steps.
    """
    system = closed_drive_loop(structure, drives, drive, loop)
    if t_end_s is None:
        bw = analyze_loop(structure, drives, drive, loop).bandwidth_hz
        if not np.isfinite(bw):
            raise ModelError(f"drive {drive!r} {loop} loop: no bandwidth found; give t_end_s")
        t_end_s = 5.0 / bw
    if not np.isfinite(t_end_s) or t_end_s <= 0:
        raise ModelError(f"t_end_s: expected a time > 0 s, got {t_end_s!r}")
    t = np.linspace(0.0, float(t_end_s), int(n_steps) + 1)
    y = simulate_step(system, t)[0]
    y_end = float(y[-1])
    if y_end == 0:
        raise ModelError(f"drive {drive!r} {loop} loop: the step response ends at 0")
    overshoot = 100.0 * max(float(np.max(y)) - y_end, 0.0) / abs(y_end)

    def first_reaching(level: float) -> float:
        return float(t[int(np.argmax(y / y_end >= level))])

    outside = np.flatnonzero(np.abs(y - y_end) > 0.02 * abs(y_end))
    settling = float(t[outside[-1] + 1]) if outside.size and outside[-1] + 1 < t.size else 0.0
    return StepResponse(drive, loop, t, y, overshoot, first_reaching(0.9) - first_reaching(0.1), settling)


# ---------------------------------------------------------------------- static stiffness
@dataclass(frozen=True)
class StaticStiffness:
    """Static stiffness at a channel of the coupled structure, N/m.

    Attributes
    ----------
    channel : str
    low_freq_hz : float
    at_low_freq : float — ``1/|G(j2πf)|`` of the coupled model at ``low_freq_hz``, N/m.
    formula : float — DC value from the controllers' DC gains, N/m (see :func:`static_stiffness`).
    proportional_formula : float — DC value, N/m, with the speed and position controllers reduced to
        their proportional gains K (no integral action): the finite servo stiffness of a P loop.
    servo : dict of str to float — per drive, ``K_Tcelk·C_ω(0)·C_θ(0)·(2π/p)²`` (proportional
        gains), the drive's own stiffness referred to the feed axis.
    """

    channel: str
    low_freq_hz: float
    at_low_freq: float
    formula: float
    proportional_formula: float
    servo: dict

    def to_dict(self) -> dict:
        return {
            "channel": self.channel,
            "low_freq_hz": self.low_freq_hz,
            "at_low_freq_n_per_m": self.at_low_freq,
            "formula_n_per_m": self.formula,
            "proportional_formula_n_per_m": self.proportional_formula,
            "servo_n_per_m": dict(self.servo),
        }


def _proportional(drive: FeedDrive) -> FeedDrive:
    loops = drive.cascade.controllers()
    cascade = drive.cascade
    for loop in ("speed", "position"):
        controller = loops[loop]
        if controller is not None:
            cascade = cascade.with_controller(loop, P(controller.K))
    return replace(drive, cascade=cascade)


def _dc_compliance(structure: Structure, drives, channel: str) -> float:
    """``sᵀ (K + Σ g e_r cᵀ)⁻¹ s`` with ``cᵀq = 0`` imposed where ``g`` is infinite; m/N."""
    K = np.array(structure.K, dtype=float)
    held = []
    for d in drives:
        row = position_row(structure, d)
        torsional = d.servo_torsional_stiffness  # N·m/rad of rotor-angle error
        gain = torsional * 2.0 * np.pi / d.lead_m  # N·m per m of measured position
        if np.isinf(gain):
            held.append(row)
        elif gain > 0:
            K[structure.dofs.index(d.rotor_dof)] += gain * row
    sel = structure.selection([channel])[0]
    basis = linalg.null_space(np.array(held)) if held else np.eye(structure.n_dof)
    reduced = basis.T @ K @ basis
    if np.linalg.matrix_rank(reduced) < reduced.shape[0]:
        raise ModelError(
            f"static stiffness at {channel!r}: the structure with its drives still has a free "
            "rigid-body motion (a DOF held by no drive or support)"
        )
    x = basis @ np.linalg.solve(reduced, basis.T @ sel)
    return float(sel @ x)


def static_stiffness(structure: Structure, drives, channel: str, *, low_freq_hz: float = 0.01) -> StaticStiffness:
    """Static stiffness ``k = F/u`` along ``channel`` (e.g. the feed direction ``"tool.u"``), N/m.

    At DC each drive acts as a stiffness from its measured position ``x_m = cᵀq`` to the rotor
    torque: ``τ = -g x_m`` with ``g = K_Tcelk · (i/i*)(0) · C_ω(0) · C_θ(0) · 2π/p`` (``(i/i*)(0) =
    1`` with an integrating current controller).  So ``u = sᵀ (K + Σ g e_r cᵀ)⁻¹ s F``.

    With integral action in the speed (or position) controller ``g = ∞``: the drive holds its
    measured position exactly at DC (the servo stiffness is infinite) and the tool deflects only
    by the structure between that measurement and the tool — the rotor-clamped structure for a
    semi-closed loop.  That limit is ``formula``; the coupled model's value at ``low_freq_hz`` tends
    to it as f → 0.  ``proportional_formula`` drops the integral actions to give the finite stiffness
    of a P position loop, for a rigid screw ``k = K_Tcelk r_ω r_θ (2π/p)²`` (in series with the
    mechanics).  Raises ModelError if the coupled system is unstable (no static equilibrium).

    Parameters
    ----------
    structure : Structure
        Linearized mechanics the drives act on.
    drives : sequence of FeedDrive
        All feed drives of the machine.
    channel : str
        Channel ``"point.direction"`` (or a DOF label) of the force and the displacement.
    low_freq_hz : float
        Low frequency at which the coupled model's dynamic stiffness is reported, Hz (> 0).
    """
    drives = tuple(drives)
    system = couple(structure, drives, inputs=[channel], outputs=[channel])
    if modes(system).max_real_part >= 0:
        raise ModelError("static stiffness: the coupled system is unstable, it has no static equilibrium")
    g = frf(system, [float(low_freq_hz)], method="direct").values[0, 0, 0]
    servo = {}
    for d in drives:
        gain = _proportional(d).servo_torsional_stiffness
        servo[d.name] = gain * (2.0 * np.pi / d.lead_m) ** 2
    return StaticStiffness(
        channel=channel,
        low_freq_hz=float(low_freq_hz),
        at_low_freq=float(1.0 / abs(g)),
        formula=_inverse(_dc_compliance(structure, drives, channel)),
        proportional_formula=_inverse(_dc_compliance(structure, tuple(_proportional(d) for d in drives), channel)),
        servo=servo,
    )


def _inverse(compliance: float) -> float:
    return float("inf") if compliance == 0 else 1.0 / compliance


def to_control(system: StateSpace):
    """The state space as a python-control ``StateSpace`` (needs the ``control`` extra).

    python-control reserves ``'.'`` in signal names (``"system.signal"``), so every ``'.'`` of a
    port or state name becomes ``'_'``: ``"tool.u"`` → ``"tool_u"``, ``"U.position_ref"`` →
    ``"U_position_ref"``.  Names that would then collide raise ModelError.

    Parameters
    ----------
    system : StateSpace
        The state space to convert.
    """
    try:
        import control
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise ModelError("to_control: python-control is not installed (pip install 'chatterlab[control]')") from exc

    def renamed(names, what):
        out = [name.replace(".", "_") for name in names]
        if len(set(out)) != len(out):
            raise ModelError(f"to_control: {what} names collide once '.' becomes '_': {list(names)}")
        return out

    return control.ss(
        np.array(system.A),
        np.array(system.B),
        np.array(system.C),
        np.array(system.D),
        inputs=renamed(system.inputs, "input"),
        outputs=renamed(system.outputs, "output"),
        states=renamed(system.states, "state"),
    )
