"""The step loop of :func:`.simulate.simulate` with force elements: propagators, held inputs, the split cut.

One step from ``t_k`` to ``t_{k+1}`` (the scheme of :mod:`.simulate`): the probes ``P x_k`` give
the outputs, the cut's normal displacement and the friction velocities; friction forces and
drive-limit corrections are evaluated at ``t_k`` and held (:class:`_HeldInputs`); the cut
(:class:`_CutStepper`) decides contact at ``t_k`` and selects the propagator in or out of the cut;
then ``x_{k+1} = Φ x_k + G u + G_held u_held + (the delayed surface's input)``
(:func:`_step_loop`).  A signal that overflows ends the run (:class:`_Breakdown`).

This Python loop is the reference (``engine="numpy"``); :mod:`._compiled` packs the same objects
for the compiled twin of :func:`_step_loop` (:mod:`._kernel`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import NamedTuple

import numpy as np
from scipy import linalg

from chatterlab.dynamics import StateSpace
from chatterlab.errors import ModelError
from chatterlab.simulation._memo import memoized
from chatterlab.simulation.discretize import Discretization, centred_quadratic_columns, discretize
from chatterlab.simulation.forces import GuidewayFriction, RegenerativeCut, delay_weights
from chatterlab.simulation.saturation import BoundSaturation

# A signal beyond sqrt(float max) ≈ 1.3e154 overflows when squared (norms, energies, the growth
# fit's least squares): what the run computes past it is rounding, not the model.
_OVERFLOW = float(np.sqrt(np.finfo(float).max))


class _Breakdown(ModelError):
    """The run overflowed: no result (the message says where and with which step)."""

    def __init__(self, message: str, t_s: float) -> None:
        super().__init__(message)
        self.t_s = t_s


def _breakdown(values: np.ndarray, names: Sequence[str], hs: float, cut: RegenerativeCut | None) -> None:
    """Raise :class:`_Breakdown` at the first sample where a signal is not finite or overflows."""
    if values.size == 0 or (values.max() < _OVERFLOW and values.min() > -_OVERFLOW):  # NaN fails both
        return
    bad = ~(np.abs(values) < _OVERFLOW)  # NaN compares False: caught too
    k = int(np.argmax(bad.any(axis=0)))
    row = int(np.argmax(bad[:, k]))
    _raise_breakdown(k * hs, names[row], float(values[row, k]), hs, cut)


def _raise_breakdown(t_s: float, name: str, value: float, hs: float, cut: RegenerativeCut | None) -> None:
    with_cut = f" of the cut at width b = {cut.width_m:.6g} m (C0·b = {cut.stiffness_n_m:.3g} N/m)" if cut else ""
    raise _Breakdown(
        f"simulate: numerical breakdown{with_cut}: {name} = {value:.3g} at t = {t_s:.4g} s with the step "
        f"{hs:.3g} s (beyond {_OVERFLOW:.2g} or not finite): no result; a step that resolves the system, "
        "or a shorter run of an unstable linear cut, avoids it",
        t_s,
    )


class _FrictionPort(NamedTuple):
    """A friction element resolved against the state space."""

    element: GuidewayFriction
    velocity_row: np.ndarray  # c A: velocity of the channel per state
    input_index: int  # where its force enters
    inverse_mass: float  # |c A b|: velocity change per unit force and second


def _force_column(ss: StateSpace, cut: RegenerativeCut) -> tuple[np.ndarray, np.ndarray]:
    """Input column ``b_f`` of a unit cutting force and the normal-displacement row ``c_n``."""
    chans = cut.channels
    b_f = ss.B[:, ss.input_index(chans)] @ (cut.cut.factor * cut.cut.force)
    c_n = cut.cut.normal @ ss.C[ss.output_index(chans)]
    return b_f, c_n


def static_state(ss: StateSpace, force_column: np.ndarray, force_n: float) -> np.ndarray:
    """Equilibrium ``x = −A⁻¹ b F`` under a constant force F (N) through the input column ``b``."""
    try:
        return -np.linalg.solve(ss.A, force_column * force_n)
    except np.linalg.LinAlgError:
        raise ModelError("the system has no static equilibrium (A is singular: a free rigid-body motion)") from None


class _Propagator(NamedTuple):
    """One step ``x_{k+1} = Φ x_k + G_now u_k + G_next u_{k+1}`` of an exact FOH discretisation (:mod:`.discretize`).

    The external inputs (the first ``n_inputs`` columns) are sliced once here, not at every step;
    an input held constant (ZOH) uses ``G_held = G_now + G_next``.
    """

    Phi: np.ndarray  # (n_states, n_states)
    G_now_ext: np.ndarray  # (n_states, n_inputs)
    G_next_ext: np.ndarray  # (n_states, n_inputs)
    G_held_ext: np.ndarray  # (n_states, n_inputs)
    G_held: np.ndarray  # (n_states, n_inputs + n_corrections): all held inputs


@memoized
def foh_step(A, B, hs) -> Discretization:
    """``discretize(A, B, hs, hold="foh")``, kept for the next run of the same model (:mod:`._memo`).

    Its arrays own their data (they are views of one exponential otherwise), so that the next
    memoized step keys ``Phi`` by identity instead of hashing it.
    """
    d = discretize(A, B, float(hs), hold="foh")
    return Discretization(d.dt_s, d.hold, np.array(d.Phi), np.array(d.G_now), np.array(d.G_next))


def _propagator(disc, n_in: int, n_held: int) -> _Propagator:
    """The step of ``disc`` with its first ``n_in`` columns external and its first ``n_held`` held."""
    return _Propagator(
        disc.Phi, disc.G_now[:, :n_in], disc.G_next[:, :n_in], disc.G_held[:, :n_in], disc.G_held[:, :n_held]
    )


class _HeldInputs:
    """Friction forces and drive-limit corrections, evaluated at ``t_k`` and held over the step.

    ``u_held``, shape (n_inputs + n_corrections,): a friction force ``F(v)`` (N) adds at its
    channel's input; a drive limit corrects the derivatives of a few states (its ``targets``)
    through unit input columns ``B_corr`` (n_states, n_corrections) appended to ``B``.  The logs
    hold, per sample, each friction's force (N) and velocity (m/s) and each drive's limited
    current command (A), voltage (V) and saturated flag.
    """

    def __init__(
        self, ss: StateSpace, friction_ports: Sequence[_FrictionPort], saturations: Sequence[BoundSaturation], n: int
    ) -> None:
        targets = [j for sat in saturations for j in sat.targets]
        self.B_corr = np.zeros((ss.n_states, len(targets)))
        self.B_corr[targets, np.arange(len(targets))] = 1.0
        self.n_inputs = len(ss.inputs)
        self.u_held = np.zeros(self.n_inputs + len(targets))
        self.ports, self.saturations = friction_ports, saturations
        self.fr_force = np.zeros((len(friction_ports), n))
        self.fr_vel = np.zeros((len(friction_ports), n))
        self.sat_log = np.zeros((len(saturations), 3, n))  # limited current command, voltage, saturated flag

    def __bool__(self) -> bool:
        return bool(self.ports or self.saturations)

    def step_function(self, U: np.ndarray) -> Callable[[int, np.ndarray, np.ndarray], None]:
        """``update(k, probed, x)``: fill ``u_held`` at step k from the state ``x`` and the probes.

        ``probed`` ends with the friction channels' velocities ``c A x`` (m/s); ``U`` (n_inputs, n)
        are the external inputs.  A closure over locals: it runs once per step.
        """
        u_held, n_in, n_fr = self.u_held, self.n_inputs, len(self.ports)
        fr_force, fr_vel, sat_log, saturations = self.fr_force, self.fr_vel, self.sat_log, self.saturations
        fr_laws = [(p.element.force_law(), p.input_index) for p in self.ports]
        sat_cols = np.cumsum([0] + [len(sat.targets) for sat in saturations])

        def update(k: int, probed: np.ndarray, x: np.ndarray) -> None:
            u_held[:] = 0.0
            for i, (law, j) in enumerate(fr_laws):
                vel = probed[-n_fr + i]
                force = law(vel)
                fr_vel[i, k], fr_force[i, k] = vel, force
                u_held[j] += force
            for i, sat in enumerate(saturations):
                delta, i_cmd, volt, hit = sat.corrections(x, U[:, k] + u_held[:n_in])
                u_held[n_in + sat_cols[i] : n_in + sat_cols[i + 1]] = delta
                sat_log[i, :, k] = i_cmd, volt, hit

        return update

    def logged(self) -> tuple[list[str], list[str], list[np.ndarray]]:
        """Names, units and rows (each (rows, n)) of the logged friction and drive-limit signals."""
        names, units, rows = [], [], []
        for i, port in enumerate(self.ports):
            channel = port.element.channel
            names += [f"friction[{channel}].force_n", f"friction[{channel}].velocity_m_s"]
            units += ["N", "m/s"]
            rows += [self.fr_force[i : i + 1], self.fr_vel[i : i + 1]]
        for i, sat in enumerate(self.saturations):
            names += [f"{sat.name}.current_command_limited", f"{sat.name}.voltage_limited", f"{sat.name}.saturated"]
            units += ["A", "V", "1"]
            rows += [self.sat_log[i]]
        return names, units, rows


class _CutStepper:
    """The split regenerative cut (eq. 4; module doc): two propagators and the stored surface.

    In the cut the instantaneous part ``−C0·b·c_nᵀx`` is folded into ``A − C0·b·b_f c_nᵀ``; the
    delayed surface ``s(t − T_d)`` (m) is an input through ``b_f``, read between stored samples by
    :func:`~.forces.delay_weights` and over the step at second order (``w_prev, w_now, w_next``
    of :func:`~.discretize.centred_quadratic_columns`: a parabola through three samples).
    ``surface[k + n_hist]`` is ``s(t_k)``; before ``t = 0`` the surface is the steady one of the
    previous revolutions, ``s_hist = c_nᵀ x_static`` with ``x_static = −A⁻¹ b_f C0·b·h`` (zero
    without feed).  An initial state off it makes ``s`` jump by ``J = s(0) − s_hist`` at ``t = 0``
    (:meth:`start`): the stored prefix is then ``s(0)`` — continuous, so the second-order read
    holds across it — and the jump is added exactly, a step of ``−C0·b·J`` in the input while
    ``t < T_d``.  The logs hold, per sample, the chip thickness ``y_n − s(t − T_d) − h`` (m), the
    cutting force (N) and whether the tool is in the cut.
    """

    def __init__(self, ss: StateSpace, cut: RegenerativeCut, B_ext: np.ndarray, hs: float, n: int) -> None:
        n_held = B_ext.shape[1]
        n_in = len(ss.inputs)
        b_f, self.c_n = _force_column(ss, cut)
        self.cut, self.hs, self.n = cut, hs, n
        k_c = cut.stiffness_n_m
        free = foh_step(ss.A, B_ext, hs)
        cutting_matrix = ss.A - k_c * np.outer(b_f, self.c_n)
        cutting = foh_step(cutting_matrix, B_ext, hs)
        self.free, self.cutting = _propagator(free, n_in, n_held), _propagator(cutting, n_in, n_held)
        # the surface's input read at second order: a parabola through s(t_{k−1,k,k+1} − T_d)
        self.w_prev, self.w_now, self.w_next = centred_quadratic_columns(cutting_matrix, b_f, hs)
        self.cutting_matrix, self.b_f = cutting_matrix, b_f
        self.lag, weights = delay_weights(cut.delay_s / hs, cut.interpolation)
        self.w_list = weights.tolist()
        self.n_hist = self.lag + weights.size + 1
        self.x_static = static_state(ss, b_f, k_c * cut.feed_m) if cut.feed_m > 0 else np.zeros(ss.n_states)
        self.surface = np.full(n + self.n_hist, float(self.c_n @ self.x_static))
        self.chip = np.empty(n)
        self.cut_force = np.empty(n)
        self.in_cut = np.empty(n, dtype=bool)
        self.jump, self.n_before, self.n_full = 0.0, 0, 0
        self.w_full, self.w_part = np.zeros(ss.n_states), np.zeros(ss.n_states)

    def start(self, x: np.ndarray) -> None:
        """Take the initial state ``x``: the jump ``J`` of the surface at ``t = 0`` and its exact input.

        The delayed input ``C0·b·(s(t − T_d) + h)`` is the continuous one of the stored surface
        minus ``C0·b·J`` while ``t < T_d``: over the ``n_full`` steps before ``T_d`` that is
        ``Γ₀ = w_prev + w_now + w_next`` (a constant read), over the step holding ``T_d`` the
        partial ``e^{A(h − θh)} Γ₀(θh)`` (``T_d = t_p + θh``); the first ``n_before`` samples
        (``t_k < T_d``) read ``s_hist`` through ``s − J``.
        """
        cut, hs = self.cut, self.hs
        s_hist = float(self.surface[0])
        y_n = float(self.c_n @ x)
        contact = not cut.loss_of_contact or y_n - s_hist - cut.feed_m < 0.0
        s_start = y_n if contact else s_hist + cut.feed_m
        self.jump = s_start - s_hist
        if self.jump == 0.0:
            return
        self.surface[: self.n_hist] = s_start
        steps = cut.delay_s / hs
        p = int(np.floor(steps))  # as delay_weights: T_d = t_p + θh
        theta = steps - p
        self.n_full, self.n_before = p, p + 1 if theta > 0 else p
        self.w_full = self.w_prev + self.w_now + self.w_next
        if theta > 0:
            gamma = discretize(self.cutting_matrix, self.b_f[:, None], theta * hs, hold="zoh").G_now[:, 0]
            self.w_part = linalg.expm(self.cutting_matrix * ((1.0 - theta) * hs)) @ gamma

    def step_function(self) -> Callable[[int, float], np.ndarray | None]:
        """``step(k, y_n)``: the cut at ``t_k`` from the normal displacement ``y_n`` (m).

        Logs the chip, force and contact, stores ``s(t_k)`` (the tool path in the cut, else the
        surface left one revolution earlier) and returns the surface's input to the step from
        ``t_k`` (``C0·b·(s(t − T_d) + h)`` at ``t_{k−1}, t_k, t_{k+1}`` through ``w_prev, w_now,
        w_next``, less the jump's step while ``t < T_d``), or None when
        the tool is out of the cut (the free propagator, no cutting force).  A closure over
        locals: it runs once per step.
        """
        cut, hs, n, n_hist, lag = self.cut, self.hs, self.n, self.n_hist, self.lag
        surface, chip, cut_force, in_cut = self.surface, self.chip, self.cut_force, self.in_cut
        w_prev, w_now, w_next, w_list = self.w_prev, self.w_now, self.w_next, self.w_list
        k_c, feed, keep_contact = cut.stiffness_n_m, cut.feed_m, not cut.loss_of_contact
        jump, n_before, n_full, w_full, w_part = self.jump, self.n_before, self.n_full, self.w_full, self.w_part
        taps = range(len(w_list))
        s_del_prev = sum(w_list[j] * surface[n_hist - 1 - lag - j] for j in taps)  # s(t_{−1} − T_d)
        s_del_next = sum(w_list[j] * surface[n_hist - lag - j] for j in taps)  # s(t_0 − T_d)

        def step(k: int, y_n: float) -> np.ndarray | None:
            nonlocal s_del_prev, s_del_next
            s_del = s_del_next  # of the continuous stored surface
            if not abs(y_n) < _OVERFLOW:  # stop at once: the rest would be overflow and NaN
                _raise_breakdown(k * hs, "the tool's displacement along the cut normal", y_n, hs, cut)
            s_true = s_del - jump if k < n_before else s_del
            y_chip = y_n - s_true - feed
            contact = keep_contact or y_chip < 0.0
            chip[k], in_cut[k] = y_chip, contact
            cut_force[k] = -k_c * y_chip if contact else 0.0
            surface[k + n_hist] = y_n if contact else s_true + feed
            if k + 1 < n:  # s(t_{k+1} − T_d): both ends of the step are stored (T_d ≥ 2h)
                base = k + 1 + n_hist - lag
                s_del_next = sum(w_list[j] * surface[base - j] for j in taps)
            before, s_del_prev = s_del_prev, s_del
            if not contact:
                return None
            surface_input = (
                w_prev * (k_c * (before + feed)) + w_now * (k_c * (s_del + feed)) + w_next * (k_c * (s_del_next + feed))
            )
            if k < n_full:
                surface_input -= w_full * (k_c * jump)
            elif k == n_full:
                surface_input -= w_part * (k_c * jump)
            return surface_input

        return step

    def logged(self) -> tuple[list[str], list[str], list[np.ndarray]]:
        """Names, units and rows (each (1, n)) of the cut's logged signals."""
        names = ["cut.chip_thickness_m", "cut.force_n", "cut.in_cut", "cut.surface_m"]
        surface = self.surface[None, self.n_hist :]  # from t_0 on
        rows = [self.chip[None], self.cut_force[None], self.in_cut[None].astype(float), surface]
        return names, ["m", "N", "1", "m"], rows


def _step_loop(
    x,
    U,
    Y,
    probes,
    free: _Propagator,
    cutting: _Propagator | None,
    *,
    held_update,
    u_held,
    cut_step,
    foh: bool,
    progress,
) -> None:
    """Advance ``x`` over the ``n`` samples of ``U`` (n_inputs, n), writing the outputs into ``Y``.

    Per step: the probes ``probes @ x`` (outputs first, then the cut's normal displacement, then
    the friction velocities); the held inputs ``u_held`` by ``held_update``; the cut by
    ``cut_step``, whose contact selects the propagator ``cutting`` over ``free``; then
    ``x_{k+1} = Φ x_k + G u + G_held u_held + (surface input)``.  The hot loop: everything is a
    local, and a part without its force element costs one test.
    """
    n, n_out = U.shape[1], Y.shape[0]
    has_ext = bool(np.any(U))
    report_every = max(1, n // 100)
    contact = free if cutting is None else cutting  # without a cut, cut_step is None: never in contact
    for k in range(n):
        if progress is not None and k % report_every == 0:
            progress("time steps", k, n)
        probed = probes @ x
        Y[:, k] = probed[:n_out]
        if held_update is not None:
            held_update(k, probed, x)
        Phi, G_now, G_next, G_ext, G_held = free
        surface_input = None
        if cut_step is not None:
            surface_input = cut_step(k, probed[n_out])
            if surface_input is not None:
                Phi, G_now, G_next, G_ext, G_held = contact
        if k + 1 == n:
            break
        x_new = Phi @ x
        if has_ext and foh:
            x_new += G_now @ U[:, k] + G_next @ U[:, k + 1]
        elif has_ext:
            x_new += G_ext @ U[:, k]
        if held_update is not None:
            x_new += G_held @ u_held
        if surface_input is not None:
            x_new += surface_input
        x = x_new
