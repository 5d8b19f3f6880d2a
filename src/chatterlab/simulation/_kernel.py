"""The compiled step loop (numba): the scheme of :mod:`._stepping`, one machine-code loop per run.

Imported only by :mod:`._compiled` when a run with force elements uses ``engine="compiled"``
(numba's import costs about a second; ``cache=True`` keeps the compiled code on disk).  Every
argument is a float64/int64 array or a scalar of fixed type, so one signature serves every
model and every combination of force elements (an absent element is an array with zero rows):
one compilation, whatever is simulated.

Layout of the arrays (built by :func:`._compiled.pack`), ``n_s`` states, ``n_in`` external
inputs, ``n_h = n_in + n_corrections`` held inputs:

* propagators, stored *transposed* (a product is a sum of scaled rows, vectorised without
  reordering a sum): ``Phi (2, n_s, n_s)`` with ``Phi[p, i, r] = Φ_p[r, i]``, ``G_now, G_next
  (2, n_in, n_s)``, ``G_held (2, n_h, n_s)``; ``p = 0`` out of the cut, 1 in it;
  ``W_surface (5, n_s)`` the columns ``w_prev, w_now, w_next`` of the surface's second-order
  read (:func:`~.discretize.centred_quadratic_columns`, in the cut only) and ``w_full, w_part``
  of the jump of the surface at ``t = 0`` (``_CutStepper.start``);
* ``probes_t (n_s, n_p)``, transposed too: columns ``0..n_out−1`` the outputs, then (with a cut)
  the normal displacement, then one velocity per friction element;
* friction ``fr_par (n_fr, 5)`` = ``F_C, F_S − F_C, v_St, v_reg, c_v``; ``fr_idx (n_fr, 2)`` =
  probe row of its velocity, input column of its force;
* drive limits, one row each: ``sat_idx (n_sat, 6 + n_max)`` = state of the current, of the
  current integrator, of the speed integrator (−1: none), anti-windup (0 clamping, 1 back
  calculation), the number ``n_c`` of current-controller states, the first held column of its
  corrections, then the held columns of ``[i, integral, speed integral]`` and the ``n_c``
  controller states with their state indices (see :func:`_limit_drives`); ``sat_par (n_sat, 7)``
  = current limit (inf: none), voltage limit, tracking time, ``D_c``, ``K/T_i`` of the current
  and of the speed controller, ``L_s``; ``sat_vec (n_sat, n_s + n_in + n_max)`` = the voltage
  output's row of C, of D, and the current controller's ``B_c``;
* the cut ``cut_par (6,)`` = ``C0·b``, feed ``h``, keep contact (1: no loss of contact), the
  jump ``J`` (m), the samples ``n_before`` read through ``s − J`` and the steps ``n_full`` with
  the input ``−C0·b·J·w_full`` (the next one: ``w_part``);
  ``cut_taps (n_w,)`` the stencil of :func:`~.forces.delay_weights` with its ``lag``;
  ``surface`` the stored surface, ``surface[k + n_hist] = s(t_k)``; ``s_read (3,)`` the read
  ``s(t − T_d)`` at the previous, current and next sample, carried across calls.

A further force element (milling's rotating teeth: a time-periodic direction per tooth and
several delays) is one more block of parameter rows, one more ``@njit`` function evaluated per
step like :func:`_friction_forces`, and its logs — never a Python callback.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def _friction_forces(k, probed, fr_par, fr_idx, u_held, fr_force, fr_vel):  # pragma: no cover - compiled
    """Stribeck friction from the probed velocities into ``u_held``; logs force and velocity."""
    for i in range(fr_par.shape[0]):
        vel = probed[fr_idx[i, 0]]
        f_c, dip, v_st, v_reg, c_v = fr_par[i, 0], fr_par[i, 1], fr_par[i, 2], fr_par[i, 3], fr_par[i, 4]
        force = -(f_c + dip * math.exp(-((vel / v_st) ** 2))) * math.tanh(vel / v_reg) - c_v * vel
        fr_force[i, k] = force
        fr_vel[i, k] = vel
        u_held[fr_idx[i, 1]] += force


@njit(cache=True)
def _rate(j, x, u, A, B):  # pragma: no cover - compiled
    """d(state j)/dt of the linear system at the state ``x`` and inputs ``u``."""
    total = 0.0
    for i in range(x.size):
        total += A[j, i] * x[i]
    for i in range(u.size):
        total += B[j, i] * u[i]
    return total


@njit(cache=True)
def _windup(anti_windup, integrator_rate, unlimited, excess, tracking_time, gain):  # pragma: no cover - compiled
    """Correction of an integrator's derivative behind a saturated signal (as ``BoundSaturation``)."""
    if anti_windup == 0:
        return -integrator_rate if integrator_rate * unlimited > 0 else 0.0
    return excess / (tracking_time * gain)


@njit(cache=True)
def _limit_drives(k, x, u, A, B, sat_idx, sat_par, sat_vec, u_held, sat_log):  # pragma: no cover - compiled
    """Current/voltage limits of each drive (``BoundSaturation.corrections``) into ``u_held``.

    ``sat_idx[i, 6:9]`` are the held columns of the current, its integrator and the speed
    integrator (−1: none), ``sat_idx[i, 9 : 9 + n_c]`` those of the controller states and
    ``sat_idx[i, 9 + n_c : 9 + 2 n_c]`` their state indices.
    """
    n_s, n_in = x.size, u.size
    for i in range(sat_idx.shape[0]):
        i_state, integral, speed_integral, anti_windup, n_c = (
            sat_idx[i, 0],
            sat_idx[i, 1],
            sat_idx[i, 2],
            sat_idx[i, 3],
            sat_idx[i, 4],
        )
        col_i, col_integral, col_speed = sat_idx[i, 6], sat_idx[i, 7], sat_idx[i, 8]
        current_limit, voltage_limit, tracking_time = sat_par[i, 0], sat_par[i, 1], sat_par[i, 2]
        current_d, current_gain, speed_gain, l_s = sat_par[i, 3], sat_par[i, 4], sat_par[i, 5], sat_par[i, 6]
        e_current = _rate(integral, x, u, A, B)
        i_cmd = x[i_state] + e_current
        saturated = 0.0
        d_cmd = 0.0
        if abs(i_cmd) > current_limit:
            d_cmd = min(max(i_cmd, -current_limit), current_limit) - i_cmd
            saturated = 1.0
            for c in range(n_c):
                u_held[sat_idx[i, 9 + c]] += sat_vec[i, n_s + n_in + c] * d_cmd
            if speed_integral >= 0:
                u_held[col_speed] += _windup(
                    anti_windup, _rate(speed_integral, x, u, A, B), i_cmd, d_cmd, tracking_time, speed_gain
                )
        voltage = 0.0
        for j in range(n_s):
            voltage += sat_vec[i, j] * x[j]
        feed = 0.0
        for j in range(n_in):
            feed += sat_vec[i, n_s + j] * u[j]
        voltage = voltage + feed + current_d * d_cmd
        if abs(voltage) > voltage_limit:
            d_volt = min(max(voltage, -voltage_limit), voltage_limit) - voltage
            saturated = 1.0
            u_held[col_i] += d_volt / l_s
            u_held[col_integral] += _windup(
                anti_windup, e_current + d_cmd, voltage, d_volt, tracking_time, current_gain
            )
            voltage += d_volt
        sat_log[i, 0, k] = i_cmd + d_cmd
        sat_log[i, 1, k] = voltage
        sat_log[i, 2, k] = saturated


@njit(cache=True)
def _read(surface, base, cut_taps):  # pragma: no cover - compiled
    """``Σ_j w_j surface[base − j]``: the stored surface one delay back (see ``delay_weights``)."""
    total = 0.0
    for j in range(cut_taps.size):
        total += cut_taps[j] * surface[base - j]
    return total


@njit(cache=True)
def run(  # pragma: no cover - compiled
    k_start,
    k_end,
    x,
    U,
    foh,
    probes_t,
    n_out,
    Phi,
    G_now,
    G_next,
    G_held,
    W_surface,
    u_held,
    n_in,
    A,
    B,
    fr_par,
    fr_idx,
    sat_idx,
    sat_par,
    sat_vec,
    has_cut,
    cut_par,
    lag,
    cut_taps,
    n_hist,
    surface,
    s_read,
    Y,
    fr_force,
    fr_vel,
    sat_log,
    chip,
    cut_force,
    in_cut,
    overflow,
):
    """Advance ``x`` (in place) over the samples ``k_start ≤ k < k_end`` of ``U`` (n_in, n).

    Writes the outputs into ``Y`` (n_out, n) and the elements' logs: friction force and velocity
    ``(n_fr, n)``, the drive limits' ``(n_sat, 3, n)`` (limited current command, voltage,
    saturated), the cut's chip thickness, force and contact ``(n,)`` (bool).  Returns −1, or the sample at which the tool's normal displacement
    reached ``overflow`` (the run stops there, as the numpy loop raises there).
    """
    n_s, n = x.size, U.shape[1]
    n_p, n_h = probes_t.shape[1], u_held.size
    has_ext = False
    for i in range(U.shape[0]):
        for j in range(n):
            if U[i, j] != 0.0:
                has_ext = True
                break
    has_held = u_held.size > n_in or fr_par.shape[0] > 0 or sat_idx.shape[0] > 0
    probed = np.empty(n_p)
    x_new = np.empty(n_s)
    u_now = np.empty(n_in)
    k_c, feed, keep_contact, jump = cut_par[0], cut_par[1], cut_par[2] > 0.5, cut_par[3]
    n_before, n_full = int(cut_par[4]), int(cut_par[5])
    surface_input = np.zeros(3)
    # Products as sums of scaled columns (the matrices are stored transposed): the inner loop runs
    # over independent elements, which the compiler vectorises without reordering any sum.  The
    # loops are written out: an array view (a column, ``x[:]``) would cost a reference count per step.
    for k in range(k_start, k_end):
        for r in range(n_p):
            probed[r] = 0.0
        for i in range(n_s):
            for r in range(n_p):
                probed[r] += probes_t[i, r] * x[i]
        for r in range(n_out):
            Y[r, k] = probed[r]
        if has_held:
            for i in range(n_h):
                u_held[i] = 0.0
            _friction_forces(k, probed, fr_par, fr_idx, u_held, fr_force, fr_vel)
            for i in range(n_in):
                u_now[i] = U[i, k] + u_held[i]
            _limit_drives(k, x, u_now, A, B, sat_idx, sat_par, sat_vec, u_held, sat_log)
        p = 0
        if has_cut:
            y_n = probed[n_out]
            if not abs(y_n) < overflow:
                return k
            s_del = s_read[2]  # of the continuous stored surface
            s_true = s_del - jump if k < n_before else s_del
            y_chip = y_n - s_true - feed
            contact = keep_contact or y_chip < 0.0
            chip[k] = y_chip
            cut_force[k] = -k_c * y_chip if contact else 0.0
            in_cut[k] = contact
            surface[k + n_hist] = y_n if contact else s_true + feed
            s_read[0], s_read[1] = s_read[1], s_del
            if k + 1 < n:  # s(t_{k+1} − T_d): both ends of the step are stored (T_d ≥ 2h)
                s_read[2] = _read(surface, k + 1 + n_hist - lag, cut_taps)
            if contact:
                p = 1
        if k + 1 == n:
            break
        for r in range(n_s):
            x_new[r] = 0.0
        for i in range(n_s):
            x_i = x[i]
            for r in range(n_s):
                x_new[r] += Phi[p, i, r] * x_i
        if has_ext:
            for i in range(n_in):
                u_k, u_next = U[i, k], U[i, k + 1] if foh else U[i, k]
                for r in range(n_s):
                    x_new[r] += G_now[p, i, r] * u_k + G_next[p, i, r] * u_next
        if has_held:
            for i in range(n_h):
                u_i = u_held[i]
                for r in range(n_s):
                    x_new[r] += G_held[p, i, r] * u_i
        if p == 1:
            for j in range(3):
                surface_input[j] = k_c * (s_read[j] + feed)
            for r in range(n_s):
                x_new[r] += (
                    W_surface[0, r] * surface_input[0]
                    + W_surface[1, r] * surface_input[1]
                    + W_surface[2, r] * surface_input[2]
                )
            if k <= n_full:  # the jump of the surface at t = 0, read exactly
                row = 3 if k < n_full else 4
                for r in range(n_s):
                    x_new[r] -= W_surface[row, r] * (k_c * jump)
        for r in range(n_s):
            x[r] = x_new[r]
    return -1
