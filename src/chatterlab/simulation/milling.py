"""Milling in time: rotating tooth forces, per-tooth delays, loss of contact, runout, helix; SLE and a verdict.

:func:`simulate_milling` integrates the structure at the tool point under the milling forces of a
:class:`~chatterlab.process.milling.MillingCut` (scheme and surface model in
:mod:`._milling_stepping`): each tooth's chip ``h_j = ρ_j − σ_j`` from its edge ``ρ_j = r_j + u_rᵀ q``
and the surface ``σ_j`` the teeth before it left (the static feed chip ``Δ_j sin φ``, the runout
step ``r_j − r_{j−1}`` and the regeneration ``u_rᵀ (q(t) − q(t − τ_j))`` follow), a helical tool as
axial slices, and — with loss of contact — no force where ``h ≤ 0`` and the older surface kept.

The result (:class:`MillingRun`) carries the signals and two readings of them:

* the **Poincaré section**: the tool displacement sampled once per period of the cut (the tooth
  period; the revolution with variable pitch or runout).  A stable cut converges to its periodic
  forced motion: the deviations ``d_m = P_{m+1} − P_m`` decay like the critical Floquet multiplier
  μ, ``|d_m| ∝ |μ|^m``;
  μ is the dominant root of the two-term recurrence ``p_{m+2} = α p_{m+1} + β p_m`` fitted to the
  deviations along their principal direction over the second half (the growth rate is ``ln|μ|/T``) — complex: Hopf (quasi-periodic chatter), real and
  negative: flip (period doubling, alternating Poincaré points);
* the **surface-location error**: the position of the wall the teeth generate, the edge's radial
  position ``r_j + u_r(φ_w)ᵀ q`` when it passes the wall angle ``φ_w`` (π in down milling and slotting,
  0 in up milling: where the edge runs along the feed), positive beyond the nominal wall (overcut).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Literal

import numpy as np

from chatterlab import _limits
from chatterlab import _validation as v
from chatterlab._threads import small_blas
from chatterlab.dynamics import StateSpace, Structure
from chatterlab.errors import ModelError
from chatterlab.process.milling import MillingCut
from chatterlab.simulation._compiled import numba_available
from chatterlab.simulation._milling_stepping import MillingArrays, numpy_loop
from chatterlab.simulation.discretize import discretize
from chatterlab.simulation.forces import delay_weights
from chatterlab.simulation.response import TimeResponse

__all__ = ["MillingRun", "simulate_milling"]

_STEPS_PER_PERIOD = 40  # default steps per period of the fastest mode at the tool, in or out of the cut
_STEPS_PER_ENGAGEMENT = 40  # … and per passage of a tooth through the engagement
_FLOOR = 1e-11  # Poincaré deviations below this fraction of the peak displacement: converged (rounding)
_MIN_SECTIONS = 8
_MISFIT = 0.01  # relative residual of the recurrence below which the deviations are a linear decay


def _slices(cut: MillingCut, depth: float, axial_slices: int | None) -> tuple[np.ndarray, np.ndarray]:
    """Helix lag ψ_i (rad) and depth (m) of each axial slice (at its mid-height)."""
    if axial_slices is None:
        lag = cut.tool.lag_angle(depth)
        axial_slices = max(1, math.ceil(math.degrees(lag) / 2.0))  # a slice per 2° of helix lag
    elif isinstance(axial_slices, bool) or not isinstance(axial_slices, int | np.integer) or axial_slices < 1:
        raise ModelError(f"axial_slices: expected a whole number >= 1, got {axial_slices!r}")
    n = int(axial_slices)
    heights = (np.arange(n) + 0.5) * depth / n
    return np.array([cut.tool.lag_angle(z) for z in heights]), np.full(n, depth / n)


def _period_s(cut: MillingCut, omega: float) -> float:
    """The period of the cut: a tooth period, or the revolution with variable pitch or runout, s."""
    tool = cut.tool
    uniform = tool.uniform_pitch and np.ptp(np.asarray(tool.runout)) == 0.0
    return 2.0 * math.pi / omega / (tool.teeth if uniform else 1)


def _default_step(ss: StateSpace, cut: MillingCut, depth: float, omega: float) -> float:
    """Step resolving the fastest mode at the tool (free, or stiffened by the whole engagement) and the engagement."""
    start, exit_ = cut.engagement
    fastest = 0.0
    stiffness = depth * cut.integrated_matrix(start, exit_) / max(exit_ - start, 1e-12)  # mean H while in the cut
    for A in (ss.A, ss.A - ss.B @ (cut.tool.teeth * stiffness) @ ss.C):
        lam = np.linalg.eigvals(A)
        if lam.size:
            fastest = max(fastest, float(np.max(np.abs(lam.imag))))
    steps = [(exit_ - start) / omega / _STEPS_PER_ENGAGEMENT]
    if fastest > 0:
        steps.append(2.0 * math.pi / fastest / _STEPS_PER_PERIOD)
    return min(steps)


def _arrays(ss: StateSpace, cut: MillingCut, omega: float, h: float, psi, depth, loss_of_contact) -> MillingArrays:
    tool = cut.tool
    disc = discretize(ss.A, ss.B, h, hold="foh")
    C = np.ascontiguousarray(ss.C, dtype=float)
    delays = tool.pitch / omega
    if np.min(delays) < 2.0 * h:
        raise ModelError(
            f"dt_s: the step {h:.6g} s is longer than half the shortest tooth delay ({np.min(delays) / 2:.6g} s); "
            f"need dt_s <= {np.min(delays) / 2:.6g} s"
        )
    lags, taps = zip(*(delay_weights(d / h, "cubic") for d in delays))
    ring = max(lags) + 8
    start, exit_ = cut.engagement
    return MillingArrays(
        Phi=np.ascontiguousarray(disc.Phi),
        G_now=np.ascontiguousarray(disc.G_now),
        G_next=np.ascontiguousarray(disc.G_next),
        C=C,
        M=np.ascontiguousarray(C @ disc.G_next),
        theta=np.array(tool.tooth_angles, dtype=float),
        runout=np.array(tool.runout, dtype=float),
        previous=(np.arange(tool.teeth) - 1) % tool.teeth,
        lag=np.array(lags, dtype=np.int64),
        taps=np.ascontiguousarray(np.stack(taps)),
        feed_advance=cut.feed_advance,  # Δ_j of the static chip Δ_j sin φ (MillingCut.static_chip)
        psi=np.ascontiguousarray(psi, dtype=float),
        depth=np.ascontiguousarray(depth, dtype=float),
        coefficients=np.array([cut.kt, cut.kr, cut.ka]),
        window=np.array([start, exit_, 0.5 * omega * h]),
        omega_h=float(omega * h),
        loss_of_contact=bool(loss_of_contact),
        ring=int(ring),
    )


def _cubic_at(signal: np.ndarray, t: np.ndarray, h: float) -> np.ndarray:
    """``signal`` (…, n) sampled every ``h`` read at the times ``t`` (s) by cubic Lagrange interpolation."""
    n = signal.shape[-1]
    pos = t / h
    k = np.clip(np.floor(pos).astype(int), 1, n - 3)
    x = pos - k
    w = np.stack([-x * (x - 1) * (x - 2) / 6, (x + 1) * (x - 1) * (x - 2) / 2, -(x + 1) * x * (x - 2) / 2,
                  (x + 1) * x * (x - 1) / 6])  # fmt: skip
    return sum(w[m] * signal[..., k - 1 + m] for m in range(4))


@dataclass(frozen=True, eq=False)
class MillingRun:
    """A simulated milling cut: signals, Poincaré section, verdict and surface-location error.

    Attributes
    ----------
    response : TimeResponse
        ``<point>.<x>``, ``<point>.<y>`` tool displacement (m), ``mill.force_x_n``, ``mill.force_y_n``
        (force on the tool, N), ``mill.force_axial_n`` (Σ K_a a h, N), ``mill.teeth_in_cut``.
    speed_rpm, axial_depth_m, period_s : float
        Spindle speed (rpm), axial depth a (m), period of the Poincaré section (s).
    poincare_m : ndarray, shape (n_sections, 2)
        Tool displacement (x, y) once per period, m.
    growth_rate_per_s : float
        ``ln|μ| / period``, 1/s (−inf once converged to rounding).
    multiplier : complex
        Critical multiplier estimated from the section (dimensionless; nan when converged to rounding).
    bifurcation : {"hopf", "flip", "fold", "none"}
        Kind of the estimated multiplier.
    stable : bool
        The deviations from the periodic forced motion decay: the recurrence fits them (relative
        residual < 1 %: a linear decay, not a limit cycle), ``|μ|`` over the fitted second half
        shrinks them by more than half and the last is below half the largest of the first half
        (a cut near the limit needs a longer run to show it).
    sle_t_s, sle_m : ndarray, shape (n_passes,)
        Time (s) a tooth passes the wall angle and the wall position it generates (mean over the
        slices), m, positive beyond the nominal wall.
    surface_location_error_m : float
        SLE of the last revolution: the deepest pass (the tooth that generates the wall), m.
    mean_force_n : ndarray, shape (2,)
        Mean force (x, y) on the tool over the last period, N.
    info : mapping
        Run facts: step, engine, slices, loss of contact.
    """

    response: TimeResponse
    speed_rpm: float
    axial_depth_m: float
    period_s: float
    poincare_m: np.ndarray
    growth_rate_per_s: float
    multiplier: complex
    bifurcation: str
    stable: bool
    sle_t_s: np.ndarray
    sle_m: np.ndarray
    surface_location_error_m: float
    mean_force_n: np.ndarray
    info: MappingProxyType = field(default_factory=lambda: MappingProxyType({}))

    def __repr__(self) -> str:
        return f"MillingRun({self.speed_rpm:g} rpm, a = {self.axial_depth_m * 1e3:.4g} mm: {self.summary()})"

    def summary(self) -> str:
        """One line: verdict, multiplier, growth rate and SLE."""
        # a multiplier inside the unit circle on an unstable cut: bounded (nonlinear) chatter, no bifurcation read
        kind = self.bifurcation if abs(self.multiplier) > 1 else "bounded"
        if kind == "bounded" and self.bifurcation == "flip" and abs(self.multiplier) > 1 - 1e-3:
            kind = "bounded, period two"  # the flip's orbit: two Poincaré points, alternately
        verdict = "stable" if self.stable else f"chatter ({kind})"
        mu = "" if not np.isfinite(self.multiplier.real) else f"; |μ| {abs(self.multiplier):.4g} per period"
        rate = f"{self.growth_rate_per_s:.4g} 1/s" if np.isfinite(self.growth_rate_per_s) else "converged"
        return f"{verdict}{mu}, growth rate {rate}, SLE {self.surface_location_error_m * 1e6:.4g} µm"

    def to_dict(self) -> dict:
        """Plain-Python form (JSON-ready) of the readings (the signals: ``response.to_dict()``)."""

        def number(x: float) -> float | None:
            return float(x) if math.isfinite(x) else None

        return {
            "speed_rpm": self.speed_rpm,
            "axial_depth_m": self.axial_depth_m,
            "period_s": self.period_s,
            "stable": self.stable,
            "bifurcation": self.bifurcation,
            "growth_rate_per_s": number(self.growth_rate_per_s),
            "multiplier": [number(self.multiplier.real), number(self.multiplier.imag)],
            "surface_location_error_m": number(self.surface_location_error_m),
            "mean_force_n": self.mean_force_n.tolist(),
            "poincare_m": self.poincare_m.tolist(),
            "sle_t_s": self.sle_t_s.tolist(),
            "sle_m": self.sle_m.tolist(),
            "info": dict(self.info),
        }

    def plot(self, ax=None):
        """Tool displacement with its Poincaré points, and the SLE per pass; returns the two axes.

        Parameters
        ----------
        ax : sequence of two matplotlib Axes, optional
            Default: a new figure.
        """
        import matplotlib.pyplot as plt

        if ax is None:
            _, ax = plt.subplots(2, 1, figsize=(7, 5))
        top, bottom = ax[0], ax[1]
        names = self.response.names
        t_p = np.arange(self.poincare_m.shape[0]) * self.period_s
        for col, name in enumerate(names[:2]):
            top.plot(self.response.t, self.response[name] * 1e6, lw=0.7, label=name)
            top.plot(t_p, self.poincare_m[:, col] * 1e6, ".", ms=3)
        top.set_ylabel("displacement [µm]")
        top.legend(fontsize="small")
        bottom.plot(self.sle_t_s, self.sle_m * 1e6, ".", ms=3)
        bottom.set_ylabel("SLE [µm]")
        bottom.set_xlabel("time [s]")
        return ax


def _section(Q: np.ndarray, steps_per_period: int, period: float):
    """Poincaré points (n, 2), growth rate (1/s), multiplier and the stability of the deviations."""
    points = Q[:, ::steps_per_period].T
    if points.shape[0] < _MIN_SECTIONS + 1:
        raise ModelError(
            f"duration_s: the run holds {points.shape[0] - 1} periods of the cut ({period:.6g} s); "
            f"need at least {_MIN_SECTIONS} for the Poincaré verdict"
        )
    dev = np.diff(points, axis=0)
    norms = np.linalg.norm(dev, axis=1)
    # the forced motion's size: the first two periods (from rest), before any chatter grows
    scale = max(float(np.max(np.abs(Q[:, : 2 * steps_per_period + 1]))), np.finfo(float).tiny)
    floor = np.flatnonzero(norms < _FLOOR * scale)
    end = int(floor[0]) if floor.size else norms.size
    if end < _MIN_SECTIONS:
        return points, -math.inf, complex(math.nan, math.nan), True
    part = slice(end // 2, end)
    # the dominant root of p_{m+2} = α p_{m+1} + β p_m along the deviations' principal direction
    window = dev[part]
    direction = np.linalg.svd(window, full_matrices=False)[2][0]
    p = window @ direction
    basis = np.column_stack([p[1:-1], p[:-2]])
    (alpha, beta), *_ = np.linalg.lstsq(basis, p[2:], rcond=None)
    roots = np.roots([1.0, -alpha, -beta])
    mu = complex(roots[np.argmax(np.abs(roots))])
    misfit = float(np.linalg.norm(basis @ [alpha, beta] - p[2:]) / max(np.linalg.norm(p[2:]), np.finfo(float).tiny))
    # a linear decay follows the recurrence and falls, by the multiplier over the fitted half and in fact;
    # a limit cycle (loss of contact: a period-two orbit has μ = −1) does not
    fallen = abs(mu) ** (end - end // 2) < 0.5 and norms[end - 1] < 0.5 * np.max(norms[: end // 2])
    stable = bool(floor.size) or bool(misfit < _MISFIT and fallen)
    return points, math.log(abs(mu)) / period, mu, stable


def _mean_over(signal: np.ndarray, h: float, t_from: float, t_to: float) -> np.ndarray:
    """Mean of ``signal`` (…, n), linear between its samples (the force's FOH), over ``[t_from, t_to]`` s."""
    steps = 0.5 * h * (signal[..., 1:] + signal[..., :-1])
    cumulative = np.concatenate([np.zeros(signal.shape[:-1] + (1,)), np.cumsum(steps, axis=-1)], axis=-1)

    def integral(t: float) -> np.ndarray:
        k = min(int(t // h), signal.shape[-1] - 2)
        s = t / h - k
        # ∫ from t_k to t of the linear interpolant
        return cumulative[..., k] + h * (s * signal[..., k] + 0.5 * s * s * (signal[..., k + 1] - signal[..., k]))

    return (integral(t_to) - integral(t_from)) / (t_to - t_from)


def _kind(mu: complex) -> str:
    if not math.isfinite(mu.real):
        return "none"
    if abs(mu.imag) > 1e-9 * abs(mu):
        return "hopf"
    return "flip" if mu.real < 0 else "fold"


def _surface_location(Q, arr: MillingArrays, cut: MillingCut, omega: float, h: float, duration: float):
    """Time of each tooth's pass of the wall angle, and the wall it leaves (mean over slices), m."""
    wall = 0.0 if cut.mode == "up" else math.pi
    normal = np.array([math.sin(wall), math.cos(wall)])  # u_r at the wall angle
    first_t = ((wall - arr.theta[:, None] + arr.psi[None, :]) % (2 * math.pi)) / omega  # (N, S)
    revolution = 2 * math.pi / omega
    last = duration - 3 * h - float(np.max(first_t))
    if last < 0:
        return np.zeros(0), np.zeros(0)
    passes = np.arange(int(last // revolution) + 1)
    times = first_t[None] + passes[:, None, None] * revolution  # (P, N, S)
    edge = _cubic_at(normal @ Q, times.ravel(), h).reshape(times.shape)
    weights = arr.depth / arr.depth.sum()
    sle = arr.runout[None, :] + edge @ weights  # (P, N)
    t_pass = times @ weights
    order = np.argsort(t_pass.ravel(), kind="stable")
    return t_pass.ravel()[order], sle.ravel()[order]


def simulate_milling(
    model: Structure | StateSpace,
    cut: MillingCut,
    *,
    speed_rpm: float,
    axial_depth_m: float,
    duration_s: float,
    dt_s: float | None = None,
    point: str | None = "tool",
    loss_of_contact: bool = True,
    axial_slices: int | None = None,
    x0=None,
    engine: Literal["auto", "compiled", "numpy"] = "auto",
) -> MillingRun:
    """Simulate a milling cut in time from rest (scheme in :mod:`._milling_stepping`; module doc).

    Parameters
    ----------
    model : Structure or StateSpace
        The structure; its force inputs and displacement outputs at ``point`` in the cut's
        directions (feed x, normal y).
    cut : MillingCut
        Cutter (teeth, pitch, helix, runout), engagement, K_t, K_r, K_a and the feed per tooth f_z.
    speed_rpm : float
        Spindle speed, rpm (> 0).
    axial_depth_m : float
        Axial depth of cut a, m (> 0).
    duration_s : float
        Simulated time, s; at least 8 periods of the cut.
    dt_s : float, optional
        Largest step, s; default: 40 steps per period of the fastest mode at the tool (free or
        stiffened by the cut) and 40 per passage of a tooth through the engagement.  The step used
        divides the period of the cut into whole steps (the discrete cut is then exactly periodic,
        and the Poincaré points are samples); it must be at most half the shortest tooth delay.
    point : str or None
        Tool point of the channels ``point.x``, ``point.y`` (None: bare directions).
    loss_of_contact : bool
        True: a tooth with ``h ≤ 0`` cuts nothing and the older surface stays; False: the linear
        delay equation (the force may pull) of the exact methods.
    axial_slices : int, optional
        Slices along the depth of a helical tool (default: one per 2° of helix lag; 1 without helix).
    x0 : array_like, shape (n_states,), optional
        Initial state (SI units of the states); default rest.
    engine : {"auto", "compiled", "numpy"}
        The compiled step loop (numba, ``chatterlab[fast]``), the numpy reference, or the compiled
        one when numba is installed; the same results to rounding.

    Returns
    -------
    MillingRun
    """
    if not isinstance(cut, MillingCut):
        raise ModelError(f"cut: expected a MillingCut, got {type(cut).__name__}")
    if engine not in ("auto", "compiled", "numpy"):
        raise ModelError(f"engine: expected 'auto', 'compiled' or 'numpy', got {engine!r}")
    speed = v.positive_scalar(speed_rpm, "speed_rpm", "rpm")
    depth = v.positive_scalar(axial_depth_m, "axial_depth_m", "m")
    duration = v.positive_scalar(duration_s, "duration_s", "s")
    omega = speed * 2.0 * math.pi / 60.0
    ss = cut.tool_state_space(model, point=point)
    period = _period_s(cut, omega)
    h_max = _default_step(ss, cut, depth, omega) if dt_s is None else v.positive_scalar(dt_s, "dt_s", "s")
    # a whole number of steps per period: the discrete cut is exactly periodic, its section exact samples
    steps_per_period = math.ceil(period / h_max * (1 - 1e-12))
    h = period / steps_per_period
    psi, slice_depth = _slices(cut, depth, axial_slices)
    n = int(round(duration / h)) + 1
    # sized before anything is allocated: 6 signals and the time, twice (stacked at the end), and the surfaces
    _limits.check(
        f"simulate_milling: duration_s = {duration:g} s at dt_s = {h:.3g} s",
        memory_bytes=_limits.FLOAT_BYTES
        * (14.0 * n + cut.tool.teeth * psi.size * (np.max(cut.tool.pitch) / omega / h)),
        steps=n,
    )
    arr = _arrays(ss, cut, omega, h, psi, slice_depth, loss_of_contact)
    x = np.zeros(ss.n_states) if x0 is None else v.finite_array(x0, "x0", ndim=1).copy()
    if x.size != ss.n_states:
        raise ModelError(f"x0: expected {ss.n_states} states, got {x.size}")
    Q, F, engaged = np.zeros((2, n)), np.zeros((3, n)), np.zeros(n)
    used = "compiled" if engine == "compiled" or (engine == "auto" and numba_available()) else "numpy"
    with small_blas(ss.n_states):
        if used == "compiled":
            if not numba_available():
                raise ModelError("engine: 'compiled' needs numba (pip install 'chatterlab[fast]'); or engine='numpy'")
            from chatterlab.simulation._milling_kernel import run_milling

            run_milling(*arr, x, n, Q, F, engaged)
        else:
            numpy_loop(arr, x, n, Q, F, engaged)
    if not (np.all(np.isfinite(Q)) and np.all(np.isfinite(F))):
        raise ModelError(
            "simulate_milling: numerical breakdown (a signal is not finite); a shorter run or a finer step"
        )
    t = np.arange(n) * h
    points, rate, mu, stable = _section(Q, steps_per_period, period)
    sle_t, sle = _surface_location(Q, arr, cut, omega, h, t[-1])
    revolution = 2 * math.pi / omega
    recent = sle[sle_t > sle_t[-1] - revolution * (1 - 1e-9)] if sle.size else sle
    channels = cut.channels(point)
    info = {"dt_s": h, "engine": used, "axial_slices": int(psi.size), "loss_of_contact": bool(loss_of_contact)}
    response = TimeResponse(
        t,
        (*channels, "mill.force_x_n", "mill.force_y_n", "mill.force_axial_n", "mill.teeth_in_cut"),
        np.vstack([Q, F, engaged[None]]),
        ("m", "m", "N", "N", "N", "1"),
        info,
    )
    return MillingRun(
        response=response,
        speed_rpm=speed,
        axial_depth_m=depth,
        period_s=period,
        poincare_m=v.as_readonly(points),
        growth_rate_per_s=rate,
        multiplier=mu,
        bifurcation=_kind(mu),
        stable=stable,
        sle_t_s=v.as_readonly(sle_t),
        sle_m=v.as_readonly(sle),
        surface_location_error_m=float(np.max(recent)) if recent.size else math.nan,
        mean_force_n=v.as_readonly(_mean_over(F[:2], h, t[-1] - period, t[-1])),
        info=MappingProxyType(info),
    )
