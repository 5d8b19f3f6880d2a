"""Time simulation of a linear system with delay and nonlinear forces at named channels.

Scheme (one step ``h`` from ``t_k`` to ``t_{k+1}``):

* the linear part ``x' = A x + B u`` advances *exactly* (:mod:`.discretize`); external inputs are
  held (ZOH) or interpolated (FOH) between their samples;
* every friction force is evaluated from the state at ``t_k`` and held over the step — an
  explicit coupling, first order in ``h``.  It is stable while the friction's steepest slope
  ``c = dF/dv`` (``F_S/v_reg`` near ``v = 0``) changes the velocity by less than itself in one
  step: ``c · h · |c_v B_f| ≤ 1`` (``c_v B_f`` the reciprocal apparent mass at the channel);
* a drive's current and voltage limits (:mod:`.saturation`) likewise correct a few state
  derivatives, evaluated at ``t_k`` and held;
* the regenerative cut (eq. 4) is split: its instantaneous part ``−C0·b·y(t)`` is a stiffness
  folded into the exact propagator (two propagators, in and out of the cut), and only the
  delayed surface ``s(t − T_d)`` is an input, read at second order: over the step it is the
  parabola through its values at ``t_{k−1}, t_k, t_{k+1}`` (all stored, since ``T_d ≥ 2h``),
  integrated exactly (:func:`~.discretize.centred_quadratic_columns`), and a jump of the surface
  at ``t = 0`` (an initial state off the steady history) is added exactly.  The linear delay
  equation is therefore integrated to third order in ``h`` per step; with loss of contact the
  in/out decision is taken at ``t_k`` for the whole step (first order at the instants of contact
  change).

The step loop runs compiled (numba, :mod:`._kernel`, ``engine="compiled"``) or in Python over
numpy products (:mod:`._stepping`, ``engine="numpy"``, the reference): the same scheme, the same
results to rounding.

The exponential is unconditionally stable: the step limit comes only from what must be
*resolved* when force elements couple explicitly (a linear run is exact for any step; only the
hold of its inputs approximates).  An under-damped mode must be resolved when its natural
frequency is at most ``resolve_hz`` (default: every under-damped mode); it needs
``steps_per_period`` steps per damped period.  Over-damped real roots, however fast, are
integrated exactly anyway.  A step too coarse for a resolved mode, for the friction coupling, for
a drive limit or for the delay is refused (``ModelError``, ``on_coarse="raise"``) or divided into
sub-steps with a warning (``on_coarse="substep"``).  With a cut, the modes *in* the cut — of
``A − C0·b·b_f c_nᵀ`` — count as well: the stored surface carries their vibration and aliases it
beyond the step's Nyquist frequency (docs/time-domain.md, "the cut's stiffness").

Before it starts a run is sized (:mod:`chatterlab._limits`); a signal that overflows (beyond
``√(float max)``) or is not finite ends it with a ``ModelError``: a numerical breakdown, no result.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Mapping, Sequence
from typing import Literal

import numpy as np

from chatterlab import _limits
from chatterlab import _validation as v
from chatterlab._threads import small_blas
from chatterlab.dynamics import StateSpace, Structure
from chatterlab.errors import ModelError
from chatterlab.simulation._compiled import compiled_loop, numba_available
from chatterlab.simulation._memo import memoized
from chatterlab.simulation._stepping import (
    _breakdown,
    _CutStepper,
    _force_column,
    _FrictionPort,
    _HeldInputs,
    _propagator,
    _step_loop,
    foh_step,
    static_state,
)
from chatterlab.simulation.discretize import Hold, discretize, lifted_response, modal_discretize, modal_response
from chatterlab.simulation.forces import GuidewayFriction, RegenerativeCut
from chatterlab.simulation.response import TimeResponse
from chatterlab.simulation.saturation import BoundSaturation, DriveSaturation

__all__ = ["simulate", "linear_part", "static_state"]

Signal = np.ndarray | Callable[[np.ndarray], np.ndarray]
Engine = Literal["auto", "compiled", "numpy"]
ForceElement = GuidewayFriction | RegenerativeCut | DriveSaturation


def linear_part(system: Structure | StateSpace) -> StateSpace:
    """The state space that is simulated: forces at every point channel in, displacements out."""
    if isinstance(system, Structure):
        return system.to_state_space()
    if isinstance(system, StateSpace):
        return system
    raise ModelError(f"system: expected a Structure or StateSpace, got {type(system).__name__}")


def _friction_port(ss: StateSpace, friction: GuidewayFriction) -> _FrictionPort:
    """The velocity ``c A x`` of a displacement output ``c x`` (requires ``c B = 0``) and its input."""
    channel = friction.channel
    c = ss.C[ss.output_index([channel])[0]]
    j = ss.input_index([channel])[0]
    cb = c @ ss.B
    if np.max(np.abs(cb)) > 1e-9 * max(np.max(np.abs(c)) * np.max(np.abs(ss.B)), np.finfo(float).tiny):
        raise ModelError(f"output {channel!r} responds to the inputs without delay (C B ≠ 0): not a displacement")
    velocity = c @ ss.A
    return _FrictionPort(friction, velocity, j, abs(float(velocity @ ss.B[:, j])))


_roots = memoized(np.linalg.eigvals)  # the step limits of repeated runs of one model: one eigensolution


def _fastest_pair(A, resolve_hz: float | None) -> complex | None:
    """The under-damped root of ``A`` with the largest damped frequency among those to resolve.

    Roots ``λ`` with ``Im λ > 0`` whose natural frequency ``|λ|/2π`` is at most ``resolve_hz``
    (all when None); None when there is none.
    """
    lam = _roots(A)
    pairs = lam[lam.imag > 0]
    if resolve_hz is not None:
        pairs = pairs[np.abs(pairs) / (2 * np.pi) <= resolve_hz]
    return complex(pairs[np.argmax(pairs.imag)]) if pairs.size else None


def _in_cut_matrix(ss: StateSpace, cut: RegenerativeCut) -> np.ndarray:
    """``A − C0·b·b_f c_nᵀ``: the system while the tool cuts (the cut's stiffness folded in)."""
    b_f, c_n = _force_column(ss, cut)
    return ss.A - cut.stiffness_n_m * np.outer(b_f, c_n)


def _mode_reason(root: complex, steps_per_period: float, h: float, cut: RegenerativeCut | None = None) -> str:
    """What a step must resolve for the root, in words; says so when ``h`` is beyond its Nyquist bound."""
    f_d = root.imag / (2 * np.pi)
    zeta = -root.real / abs(root) + 0.0  # + 0.0: an undamped mode prints ζ = 0, not -0
    where = ""
    if cut is not None:
        where = f" in the cut (C0·b = {cut.stiffness_n_m:.3g} N/m at width b = {cut.width_m:.6g} m)"
    text = f"the mode at {f_d:.6g} Hz (ζ = {zeta:.3g}){where} with {steps_per_period:g} steps per period"
    if h * f_d >= 0.5:
        text += f", above the step's Nyquist frequency {0.5 / h:.4g} Hz (the stored surface would alias it)"
    return text


def _step_limits(
    ss: StateSpace,
    h: float,
    *,
    resolve_hz: float | None,
    steps_per_period: float,
    frictions: Sequence[tuple[GuidewayFriction, float]],
    cut: RegenerativeCut | None,
    saturations: Sequence[DriveSaturation] = (),
) -> list[tuple[float, str]]:
    """Largest admissible step for each thing that must be resolved, with the reason.

    With a cut, the modes *in* the cut count as well as the free ones: its stiffness C0·b raises
    the frequencies the delayed surface carries (see docs/time-domain.md, "the cut's stiffness").
    """
    limits = []
    systems = [(ss.A, None)] + ([(_in_cut_matrix(ss, cut), cut)] if cut is not None else [])
    for A, which in systems:
        root = _fastest_pair(A, resolve_hz)
        if root is not None:
            limits.append((2 * np.pi / (steps_per_period * root.imag), _mode_reason(root, steps_per_period, h, which)))
    for fr, inv_mass in frictions:
        if inv_mass > 0:
            limits.append(
                (
                    1.0 / (fr.max_damping_n_s_m * inv_mass),
                    f"the explicit friction at {fr.channel!r} (slope {fr.max_damping_n_s_m:.3g} N·s/m)",
                )
            )
    if cut is not None:
        limits.append((cut.delay_s / 2.0, f"the delay T_d = {cut.delay_s:.6g} s (at least 2 steps)"))
    for sat in saturations:
        limits.append((sat.max_step_s(), f"the explicit voltage limit of drive {sat.name!r} (L_s/K_I)"))
    return limits


def run_size(
    ss: StateSpace, n_samples: float, step_s: float, *, n_outputs: int, forces: Sequence = (), dense: bool = False
) -> tuple[float, float]:
    """Estimated memory (bytes) and Python-loop steps of a run of ``n_samples`` internal samples of ``step_s``.

    Counted: the rows of ``n_samples`` floats held at once — the inputs (twice: a function's
    samples, then the array; the lifted path's blocks once more), the outputs and, with force
    elements, the signals each element logs (stacked into one array at the end: twice) — and a
    cut's surface of the previous revolution, ``T_d/step_s`` floats (a slow spindle's is long).
    A run with force elements, or ``method="dense"``, steps in Python once per sample.
    """
    n_in = len(ss.inputs)
    if not forces:
        rows = 4 * n_in + 3 * n_outputs + 2 + (ss.n_states if dense else 0)
        return _limits.FLOAT_BYTES * rows * float(n_samples), float(n_samples) if dense else 0.0
    logged = sum(4 if isinstance(f, RegenerativeCut) else 2 if isinstance(f, GuidewayFriction) else 3 for f in forces)
    rows = 2 * n_in + 2 * (n_outputs + logged) + 2
    history = sum(f.delay_s / step_s for f in forces if isinstance(f, RegenerativeCut))
    return _limits.FLOAT_BYTES * (rows * float(n_samples) + history), float(n_samples)


def _samples(inputs: Mapping[str, Signal], ss: StateSpace, t_out: np.ndarray, t_int: np.ndarray) -> np.ndarray:
    """External inputs on the internal grid, shape (n_inputs, n_internal)."""
    U = np.zeros((len(ss.inputs), t_int.size))
    for channel, sig in inputs.items():
        idx = ss.input_index([channel])[0]
        if callable(sig):
            vals = np.asarray(sig(t_int), dtype=float)
            if vals.shape != t_int.shape:
                raise ModelError(
                    f"inputs[{channel!r}]: the function returned shape {vals.shape}, expected {t_int.shape}"
                )
        else:
            arr = v.finite_array(sig, f"inputs[{channel!r}]", ndim=1)
            if arr.size != t_out.size:
                raise ModelError(
                    f"inputs[{channel!r}]: expected {t_out.size} samples (one per output step), got {arr.size}"
                )
            vals = arr if t_int.size == t_out.size else np.interp(t_int, t_out, arr)
        if not np.all(np.isfinite(vals)):
            raise ModelError(f"inputs[{channel!r}]: contains NaN or infinite values")
        U[idx] += vals
    return U


def _check_choices(hold, method, on_coarse, engine) -> None:
    """Refuse an option string of :func:`simulate` that is not one of its choices."""
    if hold not in ("zoh", "foh"):
        raise ModelError(f"hold: expected 'zoh' or 'foh', got {hold!r}")
    if method not in ("auto", "lifted", "modal", "dense"):
        raise ModelError(f"method: expected 'auto', 'lifted', 'modal' or 'dense', got {method!r}")
    if on_coarse not in ("raise", "substep"):
        raise ModelError(f"on_coarse: expected 'raise' or 'substep', got {on_coarse!r}")
    if engine not in ("auto", "compiled", "numpy"):
        raise ModelError(f"engine: expected 'auto', 'compiled' or 'numpy', got {engine!r}")


def _force_elements(forces: Sequence, ss: StateSpace):
    """The force elements resolved against ``ss``: the cut (or None), the friction ports, the bound drive limits."""
    cuts = [f for f in forces if isinstance(f, RegenerativeCut)]
    frictions = [f for f in forces if isinstance(f, GuidewayFriction)]
    for f in forces:
        if not isinstance(f, (RegenerativeCut, GuidewayFriction, DriveSaturation)):
            raise ModelError(
                f"forces: expected GuidewayFriction, RegenerativeCut or DriveSaturation elements, got {type(f).__name__}"
            )
    saturations = [f.bind(ss) for f in forces if isinstance(f, DriveSaturation)]
    if len(cuts) > 1:
        raise ModelError(f"forces: at most one RegenerativeCut, got {len(cuts)}")
    return (cuts[0] if cuts else None), [_friction_port(ss, fr) for fr in frictions], saturations


def _substeps(
    ss: StateSpace,
    h: float,
    forces: Sequence,
    friction_ports: Sequence[_FrictionPort],
    cut: RegenerativeCut | None,
    *,
    resolve_hz: float | None,
    steps_per_period: float,
    on_coarse: str,
) -> int:
    """Sub-steps per step ``h`` (s) for the tightest of :func:`_step_limits`: 1, or refuse / warn (``on_coarse``)."""
    limits = _step_limits(
        ss,
        h,
        resolve_hz=resolve_hz,
        steps_per_period=steps_per_period,
        frictions=[(p.element, p.inverse_mass) for p in friction_ports],
        cut=cut,
        saturations=[f for f in forces if isinstance(f, DriveSaturation)],
    )
    if not limits:
        return 1
    h_max, reason = min(limits)
    if h <= h_max * (1 + 1e-12):
        return 1
    if on_coarse == "raise":
        raise ModelError(
            f"dt_s: the step {h:.6g} s is too coarse for {reason}: need dt_s <= {h_max:.6g} s "
            "(or on_coarse='substep', or resolve_hz to leave fast modes unresolved)"
        )
    n_sub = int(np.ceil(h / h_max))
    # stacklevel 3: here ← simulate ← its caller
    warnings.warn(f"simulate: dt_s = {h:.6g} s is too coarse for {reason}; using {n_sub} sub-steps", stacklevel=3)
    return n_sub


def simulate(
    system: Structure | StateSpace,
    *,
    duration_s: float,
    dt_s: float,
    inputs: Mapping[str, Signal] | None = None,
    forces: Sequence[ForceElement] = (),
    x0=None,
    outputs: Sequence[str] | None = None,
    hold: Hold = "foh",
    method: Literal["auto", "lifted", "modal", "dense"] = "auto",
    resolve_hz: float | None = None,
    steps_per_period: float = 10.0,
    on_coarse: Literal["raise", "substep"] = "raise",
    progress: Callable[[str, int, int], None] | None = None,
    engine: Engine = "auto",
) -> TimeResponse:
    """Simulate ``system`` for ``duration_s`` with step ``dt_s`` (see the module doc for the scheme).

    Parameters
    ----------
    system : Structure or StateSpace
        A Structure is simulated with forces at, and displacements of, all its point channels;
        a StateSpace (e.g. structure coupled with feed drives) with its own inputs and outputs.
    duration_s, dt_s : float
        Simulated time and output step, s (> 0).
    inputs : mapping of channel to signal
        External forces (N): an array of ``round(duration_s/dt_s) + 1`` samples at the output
        times, or a function of the time array (s), e.g. :func:`~chatterlab.simulation.chirp`.
    forces : sequence of GuidewayFriction / RegenerativeCut / DriveSaturation
        Nonlinear elements (at most one cut; drive limits need the coupled system).
    x0 : array_like, shape (n_states,), optional
        Initial state, in the SI units of the states (m, m/s, rad, A …); default rest, or the
        static equilibrium of the steady cut when a cut with feed is present.  The cut's surface
        of the previous revolution is that steady surface.
    outputs : sequence of str, optional
        Output channels to record (default all).
    hold : {"zoh", "foh"}
        How external inputs vary between samples.
    method : {"auto", "lifted", "modal", "dense"}
        Without force elements: "lifted" (= "auto") computes blocks of samples by matrix
        products (:func:`~.discretize.lifted_response`, the fast path), "modal" filters the complex
        modes one by one, "dense" steps the full exponential (the reference).  All three are the
        same exact recursion.  With force elements the dense propagator is stepped.
    resolve_hz : float, optional
        Under-damped modes above this natural frequency need not be resolved (default: all).
    steps_per_period : float
        Number of steps per damped period of the fastest resolved mode (default 10).
    on_coarse : {"raise", "substep"}
        What to do with a step too coarse: refuse, or divide it into sub-steps with a warning.
    progress : callable, optional
        ``progress("time steps", done, total)``, called about 100 times by the step loop of the
        force elements (the linear recursion without them is fast).
    engine : {"auto", "compiled", "numpy"}
        The step loop of a run with force elements: "compiled" (numba, ``chatterlab[fast]``;
        compiled once, then cached on disk), "numpy" (the reference, a Python loop over numpy
        products, 100–1000× slower) or "auto" (= "compiled" when numba is installed).  Both
        give the same results to rounding.  Without force elements it is not used.

    Returns
    -------
    TimeResponse
    """
    T = v.positive_scalar(duration_s, "duration_s", "s")
    h = v.positive_scalar(dt_s, "dt_s", "s")
    if h > T:
        raise ModelError(f"dt_s: the step {h:g} s is longer than duration_s = {T:g} s")
    _check_choices(hold, method, on_coarse, engine)
    steps = v.positive_scalar(steps_per_period, "steps_per_period")
    f_res = None if resolve_hz is None else v.positive_scalar(resolve_hz, "resolve_hz", "Hz")
    ss = linear_part(system)
    out_names = tuple(outputs) if outputs is not None else ss.outputs
    out_idx = ss.output_index(out_names)

    cut, friction_ports, saturations = _force_elements(forces, ss)

    n_sub = (
        _substeps(ss, h, forces, friction_ports, cut, resolve_hz=f_res, steps_per_period=steps, on_coarse=on_coarse)
        if forces
        else 1  # without force elements the recursion is exact whatever the step: only the input hold errs
    )
    n_t = int(round(T / h)) + 1
    memory, loop_steps = run_size(
        ss, (n_t - 1) * n_sub + 1, h / n_sub, n_outputs=len(out_idx), forces=forces, dense=method == "dense"
    )
    what = f"simulate: duration_s = {T:g} s at dt_s = {h:.3g} s" + (f" in {n_sub} sub-steps each" if n_sub > 1 else "")
    if cut is not None and cut.delay_s > T:
        what += f", with one revolution of surface (T_d = {cut.delay_s:.3g} s)"
    _limits.check(what, memory_bytes=memory, steps=loop_steps)
    hs = h / n_sub
    t_out = np.arange(n_t) * h
    t_out.setflags(write=False)  # handed to the response uncopied
    t_int = t_out if n_sub == 1 else np.arange((n_t - 1) * n_sub + 1) * hs
    U = _samples(dict(inputs or {}), ss, t_out, t_int)

    info: dict[str, object] = {"dt_s": h, "substeps": n_sub, "hold": hold}
    # a Structure's outputs are displacements; a state space's outputs carry their own units
    out_units = ("m" if isinstance(system, Structure) else "",) * len(out_names)
    if not forces:
        x_init = np.zeros(ss.n_states) if x0 is None else _initial(x0, ss)
        with small_blas(ss.n_states):
            Y, used = _linear(ss, out_idx, x_init, U, hs, hold, method)
        _breakdown(Y, out_names, hs, None)
        info["method"] = used
        return TimeResponse._of_checked(t_out, out_names, _handed_over(Y, n_sub), out_units, info)

    info["method"] = "dense"
    info["engine"] = used_engine = (
        "compiled" if engine == "compiled" or (engine == "auto" and numba_available()) else "numpy"
    )
    with small_blas(ss.n_states):  # a time loop of products of small matrices: BLAS threads only cost
        names, units, values, info["coordinates"] = _nonlinear(
            ss, out_idx, x0, U, hs, hold, friction_ports, cut, saturations, progress, used_engine
        )
    _breakdown(values, out_names + names, hs, cut)  # every value finite: the response need not scan them again
    return TimeResponse._of_checked(t_out, out_names + names, _handed_over(values, n_sub), out_units + units, info)


def _handed_over(values: np.ndarray, n_sub: int) -> np.ndarray:
    """Every ``n_sub``-th column of a run's fresh ``values``, read-only (TimeResponse takes it uncopied)."""
    out = values if n_sub == 1 and values.flags.c_contiguous and values.flags.owndata else values[:, ::n_sub].copy()
    out.setflags(write=False)
    return out


def _initial(x0, ss: StateSpace) -> np.ndarray:
    x = v.finite_array(x0, "x0", ndim=1)
    if x.size != ss.n_states:
        raise ModelError(f"x0: expected {ss.n_states} states ({list(ss.states[:4])}...), got {x.size}")
    return x


def _linear(ss, out_idx, x_init, U, hs, hold, method) -> tuple[np.ndarray, str]:
    """Linear run with known inputs: lifted blocks, modal filtering, or dense stepping (reference)."""
    # inputs that carry no signal need neither discretising nor lifting
    used = np.flatnonzero(np.any(U != 0.0, axis=1))
    if used.size == 0:
        used = np.array([0])
    U = U[used]
    B = ss.B[:, used]
    C = ss.C[out_idx]
    Dff = ss.D[np.ix_(out_idx, used)]
    if method == "modal":
        modal = modal_discretize(ss.A, B, hs, hold=hold)
        return modal_response(modal, C, x_init, U) + Dff @ U, "modal"
    disc = discretize(ss.A, B, hs, hold=hold)
    if method in ("auto", "lifted"):
        return lifted_response(disc, C, Dff, x_init, U), "lifted"
    n = U.shape[1]
    X = np.empty((ss.n_states, n))
    X[:, 0] = x_init
    drive = disc.G_now @ U[:, :-1] + disc.G_next @ U[:, 1:]
    x = x_init.copy()
    for k in range(n - 1):
        x = disc.Phi @ x + drive[:, k]
        X[:, k + 1] = x
    return C @ X + Dff @ U, "dense"


def _nonlinear(
    ss,
    out_idx,
    x0,
    U,
    hs,
    hold,
    friction_ports: Sequence[_FrictionPort],
    cut,
    saturations: Sequence[BoundSaturation],
    progress=None,
    engine: str = "numpy",
):
    """Step loop with explicit friction and drive limits, and the split regenerative cut (module doc).

    Returns the names, units and values (n_signals, n) of the outputs ``out_idx`` followed by the
    signals the force elements log, and the coordinates stepped ("dense" or "block-diagonal").
    """
    n = U.shape[1]
    held = _HeldInputs(ss, friction_ports, saturations, n)
    B_ext = np.hstack([np.asarray(ss.B), held.B_corr])
    cutter = _CutStepper(ss, cut, B_ext, hs, n) if cut is not None else None
    if cutter is not None:
        free, cutting = cutter.free, cutter.cutting
        x = cutter.x_static.copy() if x0 is None else _initial(x0, ss)
        cutter.start(x)
    else:
        free, cutting = _propagator(foh_step(ss.A, B_ext, hs), len(ss.inputs), B_ext.shape[1]), None
        x = np.zeros(ss.n_states) if x0 is None else _initial(x0, ss)
    # one product per step gives every probed quantity: outputs, normal displacement, velocities
    C = ss.C[out_idx]
    probe_rows = [C] + ([cutter.c_n[None]] if cutter else []) + [p.velocity_row[None] for p in friction_ports]
    Y = np.empty((len(out_idx), n))
    probes = np.vstack(probe_rows)
    coordinates = "dense"
    if engine == "compiled":
        coordinates = compiled_loop(
            x, U, Y, probes, ss.A, free, cutting, held=held, cutter=cutter, foh=hold == "foh", hs=hs, progress=progress
        )
    else:
        _step_loop(
            x,
            U,
            Y,
            probes,
            free,
            cutting,
            held_update=held.step_function(U) if held else None,
            u_held=held.u_held,
            cut_step=cutter.step_function() if cutter else None,
            foh=hold == "foh",
            progress=progress,
        )
    names, units, rows = held.logged()
    if cutter is not None:
        cut_names, cut_units, cut_rows = cutter.logged()
        names, units, rows = names + cut_names, units + cut_units, rows + cut_rows
    return tuple(names), tuple(units), np.vstack([Y] + rows), coordinates
