"""Model updating: fit chosen model parameters to measured natural frequencies and damping ratios.

Bounded non-linear least squares (``scipy.optimize.least_squares``, trust-region reflective) on
the residual vector

* ``w_f · (f_r − f_t)/f_t`` for every target natural frequency ``f_t`` (Hz),
* ``w_ζ · (ζ_r − ζ_t)/ζ_t`` for every target damping ratio ``ζ_t`` (fraction of critical),
* ``w_b · (b − b_t)/b_t`` for an optional target limit width ``b_t`` (m), with
  ``b = −1/(2 C0 min_ω Re G_y(jω))`` (paper eq. 7, :func:`chatterlab.process.b_lim_min`) of the
  oriented FRF of an :class:`OrthogonalCut`,

where ``r`` is the computed mode paired with the target, by MAC with a given target shape, by the
dominant direction of the mode at a point, or by the nearest frequency (see :func:`pair_modes`).
Parameters are optimised as ``ln p`` (``log=True``) or as ``p/|p₀|``, so that stiffnesses spanning
decades and lengths in millimetres are equally well conditioned.  The reported sensitivities are
``∂r_i/∂ln p_j`` (the change of each residual per relative change of each parameter).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np

from chatterlab import _repr
from chatterlab import _validation as v
from chatterlab.dynamics import Structure, modes
from chatterlab.errors import ModelError
from chatterlab.machine import Machine
from chatterlab.paths import set_path
from chatterlab.process.cut import OrthogonalCut
from chatterlab.process.minimum import System, b_lim_min

__all__ = [
    "UpdateParameter",
    "ModeTarget",
    "BLimTarget",
    "UpdateResult",
    "update_model",
    "pair_modes",
    "builder_from_data",
]

Pairing = Literal["auto", "mac", "direction", "frequency"]


@dataclass(frozen=True)
class UpdateParameter:
    """A model parameter to fit.

    Parameters
    ----------
    name : str
        Name passed to the build function (for :func:`builder_from_data`: a dotted path into
        the model data, e.g. ``"structure.seating.k"``; integers index lists).
    initial, lower, upper : float
        Start value and bounds, ``lower <= initial <= upper``, in the parameter's own unit.
    log : bool
        Optimise ``ln p`` (requires ``lower > 0``); use it for stiffnesses, masses, dampings.
    """

    name: str
    initial: float
    lower: float
    upper: float
    log: bool = False

    def __post_init__(self) -> None:
        for attr in ("initial", "lower", "upper"):
            value = getattr(self, attr)
            if not np.isfinite(float(value)):
                raise ModelError(f"parameter {self.name!r}: {attr} must be finite, got {value!r}")
            object.__setattr__(self, attr, float(value))
        if not self.lower < self.upper:
            raise ModelError(f"parameter {self.name!r}: expected lower < upper, got [{self.lower}, {self.upper}]")
        if not self.lower <= self.initial <= self.upper:
            raise ModelError(
                f"parameter {self.name!r}: initial {self.initial:g} is outside its bounds [{self.lower:g}, {self.upper:g}]"
            )
        if self.log and self.lower <= 0:
            raise ModelError(f"parameter {self.name!r}: log scaling needs lower > 0, got {self.lower:g}")
        if not self.log and self.initial == 0:
            raise ModelError(f"parameter {self.name!r}: initial must be non-zero (it sets the scale), or use log=True")

    def to_internal(self, value: float) -> float:
        """The optimiser's variable ``ln p`` or ``p/|p₀|`` of a physical value.

        Parameters
        ----------
        value : float
            Value of the parameter, in its own unit.
        """
        return float(np.log(value)) if self.log else value / abs(self.initial)

    def to_physical(self, x: float) -> float:
        """Inverse of :meth:`to_internal`: the physical value (the parameter's own unit) of ``x``.

        Parameters
        ----------
        x : float
            The optimiser's variable (dimensionless).
        """
        return float(np.exp(x)) if self.log else x * abs(self.initial)


@dataclass(frozen=True)
class ModeTarget:
    """A target mode: natural frequency (Hz), optionally damping ratio, shape or direction.

    Parameters
    ----------
    freq_hz : float
        Target undamped natural frequency, Hz.
    zeta : float, optional
        Target damping ratio (fraction of critical, e.g. 0.026 for 2.6 %).
    freq_weight, zeta_weight : float
        Weights of the two residuals (>= 0, dimensionless).
    shape : array_like, shape (n_channels,), optional
        Target mode shape at ``shape_channels`` (pairing by MAC, so its scale and unit do not
        matter: dimensionless).
    shape_channels : tuple of str
        Channels (``"point.direction"`` or DOF labels) of ``shape``.
    direction : str, optional
        The direction in which the mode dominates at the point of :func:`update_model`.
    label : str
        Name of the mode in tables.
    """

    freq_hz: float
    zeta: float | None = None
    freq_weight: float = 1.0
    zeta_weight: float = 1.0
    shape: np.ndarray | None = None
    shape_channels: tuple[str, ...] = ()
    direction: str | None = None
    label: str = ""

    def __post_init__(self) -> None:
        v.positive_scalar(self.freq_hz, f"target {self.label or self.freq_hz}: freq_hz", "Hz")
        if self.zeta is not None:
            v.positive_scalar(self.zeta, f"target {self.label or self.freq_hz}: zeta")
        v.nonnegative_scalar(self.freq_weight, "freq_weight")
        v.nonnegative_scalar(self.zeta_weight, "zeta_weight")
        if self.shape is not None:
            shape = np.asarray(self.shape, dtype=complex).ravel()
            if shape.size != len(self.shape_channels) or shape.size == 0:
                raise ModelError(
                    f"target {self.label or self.freq_hz}: shape has {shape.size} entries but "
                    f"{len(self.shape_channels)} shape_channels"
                )
            object.__setattr__(self, "shape", shape)


@dataclass(frozen=True)
class BLimTarget:
    """Target minimum limit width b_lim,min (m) of a cut at a point (paper eq. 7).

    ``freq_hz`` is the frequency grid (Hz) on which ``min Re G_y`` is searched (minima refined);
    None: the grid of :func:`chatterlab.process.frequency_grid` around every mode G_y sees.

    Parameters
    ----------
    b_lim_m : float
        Target b_lim,min, m (> 0).
    cut : OrthogonalCut
        The cut whose oriented FRF G_y gives b_lim (eq. 7).
    freq_hz : array_like, optional
        Frequency grid, Hz, on which ``min Re G_y`` is searched.
    point : str
        Tool point of the cut's channels.
    weight : float
        Weight w_b of the residual (≥ 0, dimensionless).
    """

    b_lim_m: float
    cut: OrthogonalCut
    freq_hz: np.ndarray | None = None
    point: str = "tool"
    weight: float = 1.0

    def __post_init__(self) -> None:
        v.positive_scalar(self.b_lim_m, "b_lim_m", "m")
        v.nonnegative_scalar(self.weight, "weight")
        if self.freq_hz is not None:
            object.__setattr__(self, "freq_hz", v.as_readonly(v.increasing_grid(self.freq_hz, "freq_hz")))


@dataclass(frozen=True, eq=False)
class UpdateResult:
    """Outcome of :func:`update_model`.

    Parameters
    ----------
    targets : tuple of ModeTarget
        The mode targets fitted.
    b_lim_target_m : float or None
        Target b_lim,min, m (None without a :class:`BLimTarget`).

    Attributes
    ----------
    parameters : tuple of UpdateParameter
    values : dict of str to float
        Fitted parameter values.
    initial_residuals, residuals : ndarray, shape (n_residuals,)
        Weighted relative residuals at the start and at the optimum (see the module docstring),
        dimensionless.
    residual_names : tuple of str
        What each residual measures, e.g. ``"mode 1 f"``.
    sensitivity : ndarray, shape (n_residuals, n_parameters)
        ``∂r_i/∂ln p_j`` at the optimum, dimensionless.
    freq_hz, zeta : ndarray, shape (n_targets,)
        Paired computed natural frequencies (Hz) and damping ratios at the optimum.
    mode_index : ndarray of int, shape (n_targets,)
        Index of the paired mode in ``modes(system)``.
    b_lim_m : float or None
        Computed b_lim,min at the optimum, m (when a target was given).
    n_evaluations : int
        Number of model evaluations (including the finite-difference Jacobians; an exact Jacobian
        counts one).
    success : bool
    message : str
    """

    parameters: tuple[UpdateParameter, ...]
    values: dict[str, float]
    targets: tuple[ModeTarget, ...]
    initial_residuals: np.ndarray
    residuals: np.ndarray
    residual_names: tuple[str, ...]
    sensitivity: np.ndarray
    freq_hz: np.ndarray
    zeta: np.ndarray
    mode_index: np.ndarray
    b_lim_m: float | None
    b_lim_target_m: float | None
    n_evaluations: int
    success: bool
    message: str

    def __repr__(self) -> str:
        values = ", ".join(f"{k}={x:.4g}" for k, x in list(self.values.items())[:3])
        more = f", … ({len(self.values)})" if len(self.values) > 3 else ""
        return (
            f"UpdateResult({'success' if self.success else 'failed'}: {values}{more}; {self.freq_hz.size} modes "
            f"{_repr.span(self.freq_hz, 'Hz')}, max |residual| {np.max(np.abs(self.residuals), initial=0.0):.3g}, "
            f"{self.n_evaluations} evaluations)"
        )

    @property
    def active_bounds(self) -> dict[str, str]:
        """``{name: "lower" | "upper"}`` for parameters that ended on a bound (to 1e-6 relative)."""
        out = {}
        for p in self.parameters:
            x = self.values[p.name]
            tol = 1e-6 * max(abs(p.upper - p.lower), abs(x))
            if abs(x - p.lower) <= tol:
                out[p.name] = "lower"
            elif abs(x - p.upper) <= tol:
                out[p.name] = "upper"
        return out

    def to_dict(self) -> dict:
        """Plain-Python summary (JSON-ready)."""
        active = self.active_bounds
        return {
            "parameters": [
                {
                    "name": p.name,
                    "initial": p.initial,
                    "value": self.values[p.name],
                    "lower": p.lower,
                    "upper": p.upper,
                    "log": p.log,
                    "active_bound": active.get(p.name),
                }
                for p in self.parameters
            ],
            "modes": [
                {
                    "label": t.label or f"mode {i + 1}",
                    "target_freq_hz": t.freq_hz,
                    "freq_hz": float(self.freq_hz[i]),
                    "target_zeta": t.zeta,
                    "zeta": float(self.zeta[i]),
                    "mode_index": int(self.mode_index[i]),
                }
                for i, t in enumerate(self.targets)
            ],
            "b_lim_target_m": self.b_lim_target_m,
            "b_lim_m": self.b_lim_m,
            "residual_names": list(self.residual_names),
            "initial_residuals": self.initial_residuals.tolist(),
            "residuals": self.residuals.tolist(),
            "sensitivity": self.sensitivity.tolist(),
            "n_evaluations": self.n_evaluations,
            "success": self.success,
            "message": self.message,
        }

    def table(self) -> str:
        """A readable plain-text summary: parameters, then targets against computed values."""
        active = self.active_bounds
        lines = [f"{'parameter':<40} {'initial':>12} {'fitted':>12} {'lower':>12} {'upper':>12}  bound"]
        for p in self.parameters:
            lines.append(
                f"{p.name:<40} {p.initial:>12.5g} {self.values[p.name]:>12.5g} {p.lower:>12.5g} "
                f"{p.upper:>12.5g}  {active.get(p.name, '')}"
            )
        lines.append("")
        lines.append(f"{'mode':<12} {'target f':>10} {'f [Hz]':>10} {'target ζ':>10} {'ζ [%]':>8}")
        for i, t in enumerate(self.targets):
            tz = f"{100 * t.zeta:.2f}" if t.zeta is not None else "-"
            lines.append(
                f"{t.label or f'mode {i + 1}':<12} {t.freq_hz:>10.2f} {self.freq_hz[i]:>10.2f} {tz:>10} "
                f"{100 * self.zeta[i]:>8.2f}"
            )
        if self.b_lim_target_m is not None and self.b_lim_m is not None:
            lines.append(f"b_lim,min: target {1e3 * self.b_lim_target_m:.2f} mm, fitted {1e3 * self.b_lim_m:.2f} mm")
        lines.append(f"{self.n_evaluations} model evaluations; {self.message}")
        return "\n".join(lines)


# --------------------------------------------------------------------------- helpers
def builder_from_data(data: Mapping, make_system: Callable[[dict], System]) -> Callable[[Mapping[str, float]], System]:
    """A build function for :func:`update_model` that sets parameters by path in ``data``.

    ``make_system(data)`` builds the system from the (modified) nested data, e.g. a parsed model
    file; the parameter names are paths (see :mod:`chatterlab.paths`).
    """

    def build(values: Mapping[str, float]) -> System:
        return make_system(set_path(data, values))

    return build


def _mac(a: np.ndarray, b: np.ndarray) -> float:
    """Modal assurance criterion |aᴴb|²/((aᴴa)(bᴴb))."""
    den = np.vdot(a, a).real * np.vdot(b, b).real
    return float(abs(np.vdot(a, b)) ** 2 / den) if den > 0 else 0.0


def _shapes_at(system: System, mds, channels: Sequence[str]) -> np.ndarray:
    """Mode shapes at ``channels``, shape (len(channels), n_modes)."""
    if isinstance(system, Structure):
        return system.selection(channels) @ mds.shapes
    idx = [mds.coordinates.index(c) if c in mds.coordinates else -1 for c in channels]
    if min(idx) < 0:
        missing = [c for c, i in zip(channels, idx) if i < 0]
        raise ModelError(f"channels {missing} are not outputs of the state space {list(mds.coordinates)}")
    return mds.shapes[idx]


def _point_channels(system: System, point: str) -> tuple[str, ...]:
    if isinstance(system, Structure):
        return tuple(f"{point}.{d}" for d in system.point(point).directions)
    chans = tuple(c for c in system.outputs if c.startswith(point + "."))
    if not chans:
        raise ModelError(f"point {point!r}: the state space has no outputs {point}.<direction>")
    return chans


def pair_modes(
    system: System,
    targets: Sequence[ModeTarget],
    *,
    point: str = "tool",
    pairing: Pairing = "auto",
    mds=None,
) -> np.ndarray:
    """Index of the computed mode paired with each target (no mode is used twice).

    ``pairing``: ``"mac"`` — largest MAC with the target shape; ``"direction"`` — among modes whose
    largest displacement at ``point`` is in the target's direction, the nearest in frequency;
    ``"frequency"`` — nearest in ``|ln(f/f_t)|``; ``"auto"`` — per target, MAC if it has a shape,
    direction if it has a direction, else frequency.
    """
    mds = modes(system) if mds is None else mds
    if len(mds) < len(targets):
        raise ModelError(f"the system has {len(mds)} under-damped modes, fewer than the {len(targets)} targets")
    logf = np.log(mds.freq_hz)
    taken: set[int] = set()
    # found at the first 'direction' pairing: the directions at ``point`` and, per mode, the index
    # of its largest displacement among them
    dirs: list[str] | None = None
    dominant: np.ndarray | None = None
    out = []
    for t in targets:
        how = pairing
        if how == "auto":
            how = "mac" if t.shape is not None else "direction" if t.direction else "frequency"
        distance = np.abs(logf - np.log(t.freq_hz))
        if how == "mac":
            if t.shape is None:
                raise ModelError(f"pairing 'mac': target {t.label or t.freq_hz} has no shape")
            shapes = _shapes_at(system, mds, t.shape_channels)
            score = -np.array([_mac(t.shape, shapes[:, r]) for r in range(len(mds))])
        elif how == "direction":
            if not t.direction:
                raise ModelError(f"pairing 'direction': target {t.label or t.freq_hz} has no direction")
            if dirs is None or dominant is None:
                chans = _point_channels(system, point)
                dirs = [c.split(".", 1)[1] for c in chans]
                dominant = np.argmax(np.abs(_shapes_at(system, mds, chans)), axis=0)
            if t.direction not in dirs:
                raise ModelError(f"target {t.label or t.freq_hz}: direction {t.direction!r} is not one of {dirs}")
            score = distance + np.where(dominant == dirs.index(t.direction), 0.0, np.inf)
        elif how == "frequency":
            score = distance
        else:
            raise ModelError(f"pairing: expected 'auto', 'mac', 'direction' or 'frequency', got {pairing!r}")
        score = np.where([r in taken for r in range(len(mds))], np.inf, score)
        if not np.isfinite(score).any():
            raise ModelError(f"target {t.label or t.freq_hz}: no computed mode is left to pair with ({how})")
        r = int(np.argmin(score))
        taken.add(r)
        out.append(r)
    return np.array(out, dtype=int)


# --------------------------------------------------------------------------- the fit
def update_model(
    build: Callable[[Mapping[str, float]], System] | Machine,
    parameters: Sequence[UpdateParameter],
    targets: Sequence[ModeTarget],
    *,
    b_lim: BLimTarget | None = None,
    point: str = "tool",
    pairing: Pairing = "auto",
    max_evaluations: int = 400,
    tolerance: float = 1e-10,
) -> UpdateResult:
    """Fit ``parameters`` so that the modes of ``build(values)`` match ``targets``.

    Parameters
    ----------
    build : callable
        ``build({name: value}) -> Structure | StateSpace``; see :func:`builder_from_data` to set
        values by path in a model file's data.  Or a :class:`~chatterlab.machine.Machine` without
        feed drives whose linear element parameters are fitted by name
        (``"kx.k"``, ``"mode1.c"``: :func:`chatterlab.why.parameter_matrices`): the matrices are
        changed exactly, no rebuild, and the Jacobian is exact (eigenvalue derivatives and
        ``∂b_lim/∂p``), one model evaluation per Jacobian instead of one per parameter
        (:mod:`chatterlab.identification._exact_gradient`).
    parameters : sequence of UpdateParameter
        The parameters to fit, with bounds.
    targets : sequence of ModeTarget
        Target modes (natural frequency, damping ratio, shape or direction).
    b_lim : BLimTarget, optional
        A target b_lim,min (eq. 7) of a cut.
    point : str
        Point used by direction pairing.
    pairing : {"auto", "mac", "direction", "frequency"}
        How computed modes are paired with targets (re-done at every evaluation).
    max_evaluations : int
        Budget of residual evaluations of ``least_squares``.
    tolerance : float
        ``ftol`` = ``xtol`` = ``gtol`` of ``least_squares`` (relative, dimensionless).

    Returns
    -------
    UpdateResult
    """
    params = tuple(parameters)
    tgts = tuple(targets)
    if not params:
        raise ModelError("parameters: give at least one parameter to fit")
    if not tgts and b_lim is None:
        raise ModelError("targets: give at least one mode target or a b_lim target")
    names = [p.name for p in params]
    if len(set(names)) != len(names):
        raise ModelError(f"parameters: names must be unique, got {names}")
    residual_names = []
    for i, t in enumerate(tgts):
        label = t.label or f"mode {i + 1}"
        residual_names.append(f"{label} f")
        if t.zeta is not None:
            residual_names.append(f"{label} zeta")
    if b_lim is not None:
        residual_names.append("b_lim,min")
    n_res = len(residual_names)
    if n_res < 1:
        raise ModelError("targets: nothing to fit")
    evaluations = 0
    linear = None
    if isinstance(build, Machine):
        from chatterlab.identification._exact_gradient import LinearModel

        linear = LinearModel(build, names)
    make: Callable[[Mapping[str, float]], System] = build if linear is None else linear.build  # type: ignore[assignment]

    def values_of(x: np.ndarray) -> dict[str, float]:
        return {p.name: float(np.clip(p.to_physical(xi), p.lower, p.upper)) for p, xi in zip(params, x)}

    def evaluate(x: np.ndarray):
        nonlocal evaluations
        evaluations += 1
        system = make(values_of(x))
        mds = modes(system)
        index = pair_modes(system, tgts, point=point, pairing=pairing, mds=mds) if tgts else np.zeros(0, int)
        f, z = mds.freq_hz[index], mds.zeta[index]
        res = []
        for t, fi, zi in zip(tgts, f, z):
            res.append(t.freq_weight * (fi - t.freq_hz) / t.freq_hz)
            if t.zeta is not None:
                res.append(t.zeta_weight * (zi - t.zeta) / t.zeta)
        b = None
        if b_lim is not None:
            b = b_lim_min(system, b_lim.cut, b_lim.freq_hz, point=b_lim.point)
            # An unconditionally stable model gets a large finite residual, so the fit can recover.
            res.append(b_lim.weight * (min(b, 1e3 * b_lim.b_lim_m) - b_lim.b_lim_m) / b_lim.b_lim_m)
        return np.array(res), f, z, index, b

    x0 = np.array([p.to_internal(p.initial) for p in params])
    lo = np.array([p.to_internal(p.lower) for p in params])
    hi = np.array([p.to_internal(p.upper) for p in params])
    r0 = evaluate(x0)[0]
    from scipy import optimize  # here: importing scipy.optimize costs ~0.3 s

    def jacobian(x: np.ndarray) -> np.ndarray:
        """∂r/∂x of the residuals, exact (one evaluation; module docstring of ``_exact_gradient``)."""
        nonlocal evaluations
        assert linear is not None
        evaluations += 1
        values = values_of(x)
        system = linear.build(values)
        mds = modes(system)
        index = pair_modes(system, tgts, point=point, pairing=pairing, mds=mds) if tgts else np.zeros(0, int)
        df, dz = linear.mode_derivatives(system, mds.eigenvalues[index])
        rows = []
        for i, t in enumerate(tgts):
            rows.append(t.freq_weight * df[i] / t.freq_hz)
            if t.zeta is not None:
                rows.append(t.zeta_weight * dz[i] / t.zeta)
        if b_lim is not None:
            b, db = linear.b_lim_derivative(system, b_lim.cut, b_lim.point)
            rows.append(b_lim.weight * db / b_lim.b_lim_m if b < 1e3 * b_lim.b_lim_m else np.zeros(len(params)))
        dp_dx = np.array([values[p.name] if p.log else abs(p.initial) for p in params])
        return np.array(rows) * dp_dx[None, :]

    fit = optimize.least_squares(
        lambda x: evaluate(x)[0],
        x0,
        jac="2-point" if linear is None else jacobian,
        bounds=(lo, hi),
        method="trf",
        x_scale=1.0,
        diff_step=1e-6,
        ftol=tolerance,
        xtol=tolerance,
        gtol=tolerance,
        max_nfev=max_evaluations,
    )
    values = values_of(fit.x)
    res, f, z, index, b = evaluate(fit.x)
    # ∂r/∂ln p = ∂r/∂x · ∂x/∂ln p, with ∂x/∂ln p = 1 (log) or p/|p₀| (linear).
    dx_dlnp = np.array([1.0 if p.log else values[p.name] / abs(p.initial) for p in params])
    return UpdateResult(
        parameters=params,
        values=values,
        targets=tgts,
        initial_residuals=r0,
        residuals=res,
        residual_names=tuple(residual_names),
        sensitivity=np.asarray(fit.jac) * dx_dlnp[None, :],
        freq_hz=f,
        zeta=z,
        mode_index=index,
        b_lim_m=b,
        b_lim_target_m=None if b_lim is None else b_lim.b_lim_m,
        n_evaluations=evaluations,
        success=bool(fit.success),
        message=str(fit.message),
    )
