"""Ziegler–Nichols ultimate-gain tuning of the cascade, loop by loop, on the coupled model.

The paper tuned its Table IV constants "by the Ziegler-Nichols method" (Chapter III, ref. [5]).
The ultimate-gain (closed-loop) method: with a P controller of gain K, the loop is marginally stable
at the ultimate gain K_u, oscillating with the period T_u.  On the Nyquist plot that is the first
crossing of the negative real axis, ``G(jω_u) e^{-jω_u τ} = -1/K_u``, ``T_u = 2π/ω_u`` (``τ``: an
optional loop delay, e.g. the sampling and computation delay of a digital drive).  The classic
table (Ziegler & Nichols 1942; Åström & Hägglund, *PID Controllers*, 1995, Table 4.3):

=====  ==========  =========  =========
type   K           T_i        T_d
=====  ==========  =========  =========
P      0.5 K_u
PI     0.45 K_u    T_u/1.2
PID    0.6 K_u     T_u/2      T_u/8
=====  ==========  =========  =========

Loops are tuned from the inside out (current, speed, position), each with the already tuned inner
loops closed and the outer ones open.  A loop whose phase never reaches −180° (the current loop of
an ideal motor: ``i/U`` has relative degree 1) has no finite K_u: ZN then needs the loop delay.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import Literal

import numpy as np

from chatterlab import _validation as v
from chatterlab.drive.cascade import LOOPS, Cascade
from chatterlab.drive.controllers import PI, PID, Controller, P
from chatterlab.drive.coupling import couple
from chatterlab.drive.loops import find_drive, loop_plant, siso_response
from chatterlab.dynamics import StateSpace, Structure, frf, modes
from chatterlab.errors import ModelError

__all__ = [
    "UltimateGain",
    "ultimate_gain",
    "ziegler_nichols",
    "ZieglerNicholsTuning",
    "tune_cascade",
    "compare_with_table_iv",
    "TABLE_IV_CONSTANTS",
]

ControllerKind = Literal["P", "PI", "PID"]

TABLE_IV_CONSTANTS: dict[str, dict[str, float]] = {
    "current": {"K": 0.8, "T_i": 0.004},
    "speed": {"K": 0.75, "T_i": 0.05},
    "position": {"K": 5.0},
}
"""Table IV controller constants: r_I (V/A), T_I (s); r_ω (A·s/rad), T_ω (s); r_θ (1/s)."""


@dataclass(frozen=True)
class UltimateGain:
    """Ultimate gain ``K_u`` (loop units) and period ``T_u_s`` (s) of a loop under P control.

    Parameters
    ----------
    K_u : float
        Ultimate gain, in the loop's units (V/A, A·s/rad, 1/s for current, speed, position).
    T_u_s : float
        Ultimate period, s.
    """

    K_u: float
    T_u_s: float

    @property
    def omega_u(self) -> float:
        """Ultimate angular frequency ``2π/T_u``, rad/s."""
        return 2.0 * np.pi / self.T_u_s

    def to_dict(self) -> dict:
        return {"K_u": self.K_u, "T_u_s": self.T_u_s}


def _frequency_span_hz(plant: StateSpace, delay_s: float) -> tuple[float, float]:
    """Search span: 10⁻³ of the slowest root to 10³ of the fastest one, in Hz.

    Real roots more than 10⁶ times faster than every oscillatory one (heavy dovetail dampers,
    ~10⁸ rad/s) add phase only where the loop gain is negligible and do not widen the span.
    """
    lam = np.linalg.eigvals(plant.A)
    lam = lam[np.abs(lam) > 1e-9 * max(float(np.abs(lam).max(initial=0.0)), 1.0)]  # drop zero roots
    size = np.abs(lam)
    if lam.size == 0:
        return 1e-3, 1e3
    oscillatory = np.abs(lam.imag) > 1e-3 * size
    hi_osc = float(size[oscillatory].max()) if np.any(oscillatory) else 0.0
    hi_real = float(size[~oscillatory].max()) if np.any(~oscillatory) else 0.0
    hi = hi_osc if hi_osc > 0 and hi_real > 1e6 * hi_osc else max(hi_osc, hi_real)
    if delay_s > 0:
        hi = max(hi, 1.0 / delay_s)
    return 1e-3 * float(size.min()) / (2 * np.pi), 1e3 * hi / (2 * np.pi)


def _closed_loop_max_real(plant: StateSpace, K: float) -> float:
    """Largest real part of the non-zero closed-loop roots with ``u = -K y`` (plus the reference)."""
    d = plant.D[0, 0]
    A = plant.A - K * np.outer(plant.B[:, 0], plant.C[0]) / (1.0 + K * d)
    lam = np.linalg.eigvals(A)
    keep = np.abs(lam) > 1e-9 * max(float(np.max(np.abs(lam))), 1.0)
    return float(np.max(lam[keep].real)) if np.any(keep) else -np.inf


def ultimate_gain(plant: StateSpace, *, delay_s: float = 0.0, n_freq: int = 4000) -> UltimateGain:
    """K_u and T_u of a one-input, one-output plant under P control (negative feedback).

    Parameters
    ----------
    plant : StateSpace
        SISO plant ``G``; the loop is ``K G(s) e^{-sτ}``.
    delay_s : float
        Loop delay τ, s (≥ 0), exact in the frequency domain.
    n_freq : int
        Points of the logarithmic search grid (the crossing is then refined by Brent's method).

    Raises
    ------
    ModelError
        If the loop's Nyquist curve never crosses the negative real axis (no finite K_u).
    """
    tau = v.nonnegative_scalar(delay_s, "delay_s", "s")
    if plant.B.shape[1] != 1 or plant.C.shape[0] != 1:
        raise ModelError(
            f"ultimate_gain: expected a one-input, one-output plant, got {plant.C.shape[0]}×{plant.B.shape[1]}"
        )
    f_lo, f_hi = _frequency_span_hz(plant, tau)
    f = np.logspace(np.log10(f_lo), np.log10(f_hi), int(n_freq))

    def loop(x):
        return siso_response(plant, 2j * np.pi * x) * np.exp(-2j * np.pi * x * tau)

    # Free rigid-body motion of an open axis is a defective root at 0: use the direct solve.
    L = frf(plant, f, method="direct").values[0, 0] * np.exp(-2j * np.pi * f * tau)
    crossings = np.flatnonzero((np.sign(L.imag[:-1]) != np.sign(L.imag[1:])) & (L.real[:-1] + L.real[1:] < 0))
    # Refine only crossings that may give the smallest K_u: with a delay the phase keeps turning and
    # the curve crosses the axis again and again at ever smaller |L| (ever larger K).
    estimate = -2.0 / (L.real[crossings] + L.real[crossings + 1])
    crossings = crossings[estimate <= 2.0 * estimate.min()] if crossings.size else crossings
    from scipy import optimize  # here: importing scipy.optimize costs ~0.3 s

    candidates = []
    for k in crossings:
        f_u = float(optimize.brentq(lambda x: complex(loop(x)).imag, f[k], f[k + 1], xtol=1e-13 * f[k + 1], rtol=1e-13))
        re = complex(loop(f_u)).real
        if re < 0:
            candidates.append((-1.0 / re, 1.0 / f_u))
    if not candidates:
        raise ModelError(
            f"ultimate_gain: the loop phase never reaches -180° between {f_lo:.3g} and {f_hi:.3g} Hz, so no "
            "P gain destabilises it (no finite K_u); give the loop delay delay_s (sampling and computation)"
        )
    K_u, T_u = min(candidates)
    if tau == 0 and not (_closed_loop_max_real(plant, 0.98 * K_u) < 0 < _closed_loop_max_real(plant, 1.02 * K_u)):
        warnings.warn(
            f"ultimate_gain: K_u = {K_u:.6g} from the Nyquist crossing does not separate stable from unstable "
            "closed loops (open-loop unstable or conditionally stable plant); check the result",
            stacklevel=2,
        )
    return UltimateGain(float(K_u), float(T_u))


def ziegler_nichols(ultimate: UltimateGain, kind: ControllerKind, *, N: float = 10.0) -> Controller:
    """The classic ZN controller from ``ultimate`` (module table); ``N`` filters a PID's derivative.

    Parameters
    ----------
    ultimate : UltimateGain
        K_u and T_u of the loop.
    kind : {"P", "PI", "PID"}
        Controller to return.
    N : float
        Derivative filter ratio of a PID (dimensionless, > 0).
    """
    K_u, T_u = ultimate.K_u, ultimate.T_u_s
    if kind == "P":
        return P(0.5 * K_u)
    if kind == "PI":
        return PI(0.45 * K_u, T_u / 1.2)
    if kind == "PID":
        return PID(0.6 * K_u, T_u / 2.0, T_u / 8.0, N)
    raise ModelError(f"kind: expected 'P', 'PI' or 'PID', got {kind!r}")


@dataclass(frozen=True)
class ZieglerNicholsTuning:
    """Result of :func:`tune_cascade`: the tuned cascade and each loop's ultimate gain and period.

    Parameters
    ----------
    drive : str
        Name of the drive tuned.
    cascade : Cascade
        The tuned cascade.
    ultimate : mapping of str to UltimateGain
        Ultimate gain and period per loop.
    delay_s : float
        Loop delay used in the search, s.
    stable : bool
        Whether the coupled model is stable with the tuned cascade.
    """

    drive: str
    cascade: Cascade
    ultimate: Mapping[str, UltimateGain]
    delay_s: float
    stable: bool

    def to_dict(self) -> dict:
        return {
            "drive": self.drive,
            "delay_s": self.delay_s,
            "stable": self.stable,
            "ultimate": {loop: u.to_dict() for loop, u in self.ultimate.items()},
            "cascade": self.cascade.to_dict(),
        }


_DEFAULT_KINDS: dict[str, ControllerKind] = {"current": "PI", "speed": "PI", "position": "P"}


def tune_cascade(
    structure: Structure,
    drives,
    drive: str,
    *,
    kinds: Mapping[str, ControllerKind] | None = None,
    delay_s: float = 0.0,
) -> ZieglerNicholsTuning:
    """ZN-tune the current, speed and position loops of ``drive`` on the coupled model, inside out.

    Other drives keep their cascades (they load the same structure).  ``kinds`` maps each loop to
    ``"P" | "PI" | "PID"`` (default PI, PI, P as in Table IV); ``delay_s`` is the delay of every loop,
    used in the ultimate-gain search only (the coupled model itself has no delay).  Warns if the
    tuned cascade is unstable on the delay-free model (ZN rules do not guarantee stability).

    Parameters
    ----------
    structure : Structure
        Linearized mechanics the drives act on.
    drives : sequence of FeedDrive
        All feed drives of the machine.
    drive : str
        Name of the drive tuned.
    kinds : mapping of str to {"P", "PI", "PID"}, optional
        Controller kind per loop; default PI, PI, P (Table IV).
    delay_s : float
        Delay of every loop, s (≥ 0), in the ultimate-gain search only.
    """
    kinds = dict(_DEFAULT_KINDS, **(kinds or {}))
    unknown = set(kinds) - set(LOOPS)
    if unknown:
        raise ModelError(f"kinds: unknown loops {sorted(unknown)}; expected {list(LOOPS)}")
    drives = tuple(drives)
    index, d = find_drive(drives, drive)
    cascade = Cascade(current=None, limits=d.cascade.limits)
    ultimate = {}
    for loop in LOOPS:
        trial = list(drives)
        trial[index] = replace(d, cascade=cascade)
        try:
            result = ultimate_gain(loop_plant(structure, trial, drive, loop), delay_s=delay_s)
        except ModelError as exc:
            raise ModelError(f"drive {drive!r} {loop} loop: {exc}") from None
        ultimate[loop] = result
        cascade = cascade.with_controller(loop, ziegler_nichols(result, kinds[loop]))
    tuned = list(drives)
    tuned[index] = replace(d, cascade=cascade)
    stable = modes(couple(structure, tuned)).max_real_part < 0
    if not stable:
        warnings.warn(f"drive {drive!r}: the Ziegler–Nichols cascade is unstable on this structure", stacklevel=2)
    return ZieglerNicholsTuning(drive, cascade, ultimate, float(delay_s), bool(stable))


def compare_with_table_iv(structure: Structure, drives, drive: str, *, delay_s: float = 0.0) -> list[dict]:
    """ZN constants of ``drive`` on ``structure`` next to Table IV's, one row per constant.

    Rows: ``{"loop", "constant", "unit", "ziegler_nichols", "table_iv", "ratio", "K_u", "T_u_s"}``.

    Parameters
    ----------
    structure : Structure
        Linearized mechanics the drives act on.
    drives : sequence of FeedDrive
        All feed drives of the machine.
    drive : str
        Name of the drive tuned.
    delay_s : float
        Delay of every loop, s (≥ 0).
    """
    tuning = tune_cascade(structure, drives, drive, delay_s=delay_s)
    units = {"current": "V/A", "speed": "A·s/rad", "position": "1/s"}
    rows = []
    for loop, reference in TABLE_IV_CONSTANTS.items():
        controller = tuning.cascade.controllers()[loop]
        assert controller is not None  # tune_cascade closes every loop
        tuned = controller.to_dict()
        for constant, value in reference.items():
            rows.append(
                {
                    "loop": loop,
                    "constant": constant,
                    "unit": "s" if constant == "T_i" else units[loop],
                    "ziegler_nichols": tuned.get(constant),
                    "table_iv": value,
                    "ratio": tuned[constant] / value if constant in tuned else None,
                    "K_u": tuning.ultimate[loop].K_u,
                    "T_u_s": tuning.ultimate[loop].T_u_s,
                }
            )
    return rows
