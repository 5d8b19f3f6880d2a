"""The compiled step loop (numba): the scheme of :mod:`._stepping`, one machine-code loop per run.

Imported only by :mod:`._compiled` when a run with force elements uses ``engine="compiled"``
(numba's import costs about a second; ``cache=True`` keeps the compiled code on disk).  Every
argument is a float64/int64 array or a scalar of fixed type, so one signature serves every
model and every combination of force elements (an absent element is an array with zero rows):
one compilation, whatever is simulated.

The loop is **coordinate-free**: it advances ``z`` with ``x = S_p z`` in the coordinates of a
*form* ``p`` (0 out of the cut, 1 in it; :mod:`._compiled` builds them), reads the state only
through probe rows ``P S_p`` and writes into it only through input columns ``S_p⁻¹ G``.  For a
large model ``S_p⁻¹ Φ_p S_p`` is block diagonal (:mod:`._block_form`): a step costs a few
products per state, not ``n``.  A small model keeps its dense form (``S = I``, one block).
When the cut's contact changes the form, ``z ← S_q⁻¹ S_p z`` (``switch[q]``, dense, only then).

Layout of the arrays (built by :func:`._compiled.pack`), ``n_s`` states, ``n_in`` external
inputs, ``n_h = n_in + n_corrections`` held inputs; index ``p`` is the form:

* ``dense (2,)`` bool: the form is the dense one (``S = I``);
* the blocks of ``S_p⁻¹ Φ_p S_p`` in the order of the states: ``m = n_pairs[p]`` 2 × 2 blocks
  on the states ``q, m + q`` (``Phi_2 (2, 4, n_2)``, row by row), then ``n_singles[p]`` 1 × 1 (``Phi_1 (2, n_1)``), then
  ``n_blocks[p]`` larger ones, ``blocks (2, n_b, 3)`` = ``start, size, offset`` of its entries in
  ``Phi (2, n_entries)``, row by row (the dense form: one block).  A block whose ``Φ`` is zero
  to rounding (roots with ``e^{Re λ h} < 1e-300``: a fast overdamped damper) is stored as zero;
* ``G_now, G_next (2, n_in, n_s)`` the columns of the external inputs (``ext_cols``: those that
  carry a signal), ``G_held (2, n_h, n_s)`` those of all held inputs (the dense form's);
  ``columns (2, n_in + n_h + 6, n_s)`` the block form's: ``G_now``, ``G_next``, ``G_held`` of the
  drive-limit corrections, ``W_surface`` and a zero column (:func:`._compiled._input_columns`) —
  a held input on an external channel (``channels``: those with a signal or a friction force)
  adds to both of that channel's samples (``G_held = G_now + G_next`` there); ``switch (2, n_s, n_s)``
  (``switching`` false: one form, no switch); ``W_surface (5, n_s)`` (form 1) the columns
  ``w_prev, w_now, w_next`` of the surface's second-order read
  (:func:`~.discretize.centred_quadratic_columns`) and ``w_full, w_part`` of the jump of the
  surface at ``t = 0`` (``_CutStepper.start``);
* ``probes (2, n_p, n_s)``: rows ``0..n_out−1`` the outputs, then (with a cut) the normal
  displacement, then one velocity per friction element, then four rows per drive limit;
* friction ``fr_par (n_fr, 5)`` = ``F_C, F_S − F_C, v_St, v_reg, c_v``; ``fr_idx (n_fr, 2)`` =
  probe row of its velocity, input column of its force;
* drive limits, one row each: ``sat_idx (n_sat, 9 + n_max)`` = the probe rows of the current
  ``x_i``, of ``A[integral] x``, ``A[speed integral] x`` (−1: none) and of the voltage
  ``C_U x``, anti-windup (0 clamping, 1 back calculation), the number ``n_c`` of current-controller
  states, the held columns of ``[i, integral, speed integral]``, then those of the ``n_c``
  controller states (see :func:`_limit_drives`); ``sat_par (n_sat, 7)`` = current limit (inf:
  none), voltage limit, tracking time, ``D_c``, ``K/T_i`` of the current and of the speed
  controller, ``L_s``; ``sat_vec (n_sat, 3 n_in + n_max)`` = the input parts ``B[integral]``,
  ``B[speed integral]``, ``D_U`` of the same rates and voltage, and the controller's ``B_c``;
* the cut ``cut_par (6,)`` = ``C0·b``, feed ``h``, keep contact (1: no loss of contact), the
  jump ``J`` (m), the samples ``n_before`` read through ``s − J`` and the steps ``n_full`` with
  the input ``−C0·b·J·w_full`` (the next one: ``w_part``);
  ``cut_taps (n_w,)`` the stencil of :func:`~.forces.delay_weights` with its ``lag``;
  ``surface`` the stored surface, ``surface[k + n_hist] = s(t_k)``; ``s_read (3,)`` the read
  ``s(t − T_d)`` at the previous, current and next sample, carried across calls; ``form (1,)``
  the form ``z`` is in, carried across calls.

A dense form (``dense[p]``) sums in the numpy loop's order, so a small model's two loops agree
nearly bit for bit (friction that sticks amplifies any rounding).  A block form sums in its own
coordinates, its sums reassociated (fastmath: :func:`_probe`, :func:`_advance`; they vectorise): the loops agree to
rounding times the condition of ``S`` — on the cross slide within a few times the dense
reference's own spread (``tests/simulation/test_block_form.py``).
A further force element is one more block of parameter rows, one more ``@njit`` function
evaluated per step like :func:`_friction_forces`, and its logs — never a Python callback.
Milling's rotating teeth have their own loop (:mod:`._milling_kernel`): their force is coupled
implicitly through a 2 × 2 solve per step, not folded into two fixed propagators.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

# The small helpers are inlined into the loop (numba's own inlining): a call of a compiled function
# passes each array with a reference count taken and dropped, which per step costs more than their
# work.  Not _probe and _advance, the block forms' product: compiled on their own, with fastmath
# (reassociated sums vectorise; numba's inlining would compile them with the loop's strict flags).


@njit(cache=True, inline="always")
def _friction_forces(k, probed, fr_par, fr_idx, u_held, fr_force, fr_vel):  # pragma: no cover - compiled
    """Stribeck friction from the probed velocities into ``u_held``; logs force and velocity."""
    for i in range(fr_par.shape[0]):
        vel = probed[fr_idx[i, 0]]
        f_c, dip, v_st, v_reg, c_v = fr_par[i, 0], fr_par[i, 1], fr_par[i, 2], fr_par[i, 3], fr_par[i, 4]
        force = -(f_c + dip * math.exp(-((vel / v_st) ** 2))) * math.tanh(vel / v_reg) - c_v * vel
        fr_force[i, k] = force
        fr_vel[i, k] = vel
        u_held[fr_idx[i, 1]] += force


@njit(cache=True, inline="always")
def _feed(i, first, sat_vec, u):  # pragma: no cover - compiled
    """``sat_vec[i, first : first + n_in] · u``: the input part of a rate or of the voltage."""
    total = 0.0
    for j in range(u.size):
        total += sat_vec[i, first + j] * u[j]
    return total


@njit(cache=True, inline="always")
def _windup(anti_windup, integrator_rate, unlimited, excess, tracking_time, gain):  # pragma: no cover - compiled
    """Correction of an integrator's derivative behind a saturated signal (as ``BoundSaturation``)."""
    if anti_windup == 0:
        return -integrator_rate if integrator_rate * unlimited > 0 else 0.0
    return excess / (tracking_time * gain)


@njit(cache=True, inline="always")
def _limit_drives(k, probed, u, sat_idx, sat_par, sat_vec, u_held, sat_log):  # pragma: no cover - compiled
    """Current/voltage limits of each drive (``BoundSaturation.corrections``) into ``u_held``.

    The state enters only through the probes (``sat_idx[i, 0:4]``), the inputs ``u`` through
    ``sat_vec``; ``sat_idx[i, 6:9]`` are the held columns of the current, its integrator and the
    speed integrator (−1: none), ``sat_idx[i, 9 : 9 + n_c]`` those of the controller states.
    """
    n_in = u.size
    for i in range(sat_idx.shape[0]):
        p_current, p_integral, p_speed, p_voltage = sat_idx[i, 0], sat_idx[i, 1], sat_idx[i, 2], sat_idx[i, 3]
        anti_windup, n_c = sat_idx[i, 4], sat_idx[i, 5]
        col_i, col_integral, col_speed = sat_idx[i, 6], sat_idx[i, 7], sat_idx[i, 8]
        current_limit, voltage_limit, tracking_time = sat_par[i, 0], sat_par[i, 1], sat_par[i, 2]
        current_d, current_gain, speed_gain, l_s = sat_par[i, 3], sat_par[i, 4], sat_par[i, 5], sat_par[i, 6]
        e_current = probed[p_integral] + _feed(i, 0, sat_vec, u)
        i_cmd = probed[p_current] + e_current
        saturated = 0.0
        d_cmd = 0.0
        if abs(i_cmd) > current_limit:
            d_cmd = min(max(i_cmd, -current_limit), current_limit) - i_cmd
            saturated = 1.0
            for c in range(n_c):
                u_held[sat_idx[i, 9 + c]] += sat_vec[i, 3 * n_in + c] * d_cmd
            if p_speed >= 0:
                speed_rate = probed[p_speed] + _feed(i, n_in, sat_vec, u)
                u_held[col_speed] += _windup(anti_windup, speed_rate, i_cmd, d_cmd, tracking_time, speed_gain)
        voltage = probed[p_voltage] + _feed(i, 2 * n_in, sat_vec, u) + current_d * d_cmd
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


@njit(cache=True, inline="always")
def _read(surface, base, cut_taps):  # pragma: no cover - compiled
    """``Σ_j w_j surface[base − j]``: the stored surface one delay back (see ``delay_weights``)."""
    total = 0.0
    for j in range(cut_taps.size):
        total += cut_taps[j] * surface[base - j]
    return total


@njit(cache=True, fastmath={"reassoc", "contract"})
def _probe(probes, z, probed):  # pragma: no cover - compiled
    """``probed = P z`` of a block form, each row's sum reassociated (fastmath: it vectorises)."""
    for r in range(probes.shape[0]):
        total = 0.0
        for i in range(z.size):
            total += probes[r, i] * z[i]
        probed[r] = total


@njit(cache=True, fastmath={"reassoc", "contract"})
def _advance(z, m, Phi_2, n_1, Phi_1, blocks, n_blocks, Phi, columns, act, coef, n_act, tmp):  # pragma: no cover
    """``z ← blockdiag(Φ) z + Σ_j coef[j] columns[act[j]]``, in place: one step of a block form.

    The 2 × 2 blocks (``m`` pairs on the states ``q, m + q``, ``Phi_2[:, q]`` row by row), then
    the ``n_1`` 1 × 1 blocks, then the larger ones (``tmp`` holds a block's new rows).  The first
    two input columns are added in the same pass over the states (a run's usual inputs: one
    channel's two FOH samples, or its sample and a held force), further ones in a pass each;
    ``act`` ends with the zero column, so fewer than two inputs add zeros.  Sums are reassociated
    (fastmath): they vectorise, and differ from the dense reference by rounding only.
    """
    g0, c0 = columns[act[0]], coef[0]
    g1, c1 = columns[act[1]], coef[1]
    for q in range(m):  # independent pairs, their two states m apart: the loop vectorises
        a, c = z[q], z[m + q]
        z[q] = Phi_2[0, q] * a + Phi_2[1, q] * c + g0[q] * c0 + g1[q] * c1
        z[m + q] = Phi_2[2, q] * a + Phi_2[3, q] * c + g0[m + q] * c0 + g1[m + q] * c1
    first = 2 * m
    for q in range(first, first + n_1):
        z[q] = Phi_1[q - first] * z[q] + g0[q] * c0 + g1[q] * c1
    for b in range(n_blocks):
        start, size, at = blocks[b, 0], blocks[b, 1], blocks[b, 2]
        for r in range(size):
            total = 0.0
            row = at + r * size
            for c in range(size):
                total += Phi[row + c] * z[start + c]
            tmp[r] = total
        for r in range(size):
            q = start + r
            z[q] = tmp[r] + g0[q] * c0 + g1[q] * c1
    for j in range(2, n_act):
        g, c_j = columns[act[j]], coef[j]
        for q in range(z.size):
            z[q] += g[q] * c_j


@njit(cache=True)
def _switch(q, z, z_new, switch):  # pragma: no cover - compiled
    """``z ← S_q⁻¹ S_p z``: the state into the coordinates of the form ``q`` (a contact change)."""
    for r in range(z.size):
        total = 0.0
        for c in range(z.size):
            total += switch[q, r, c] * z[c]
        z_new[r] = total
    for r in range(z.size):
        z[r] = z_new[r]


@njit(cache=True)
def run(  # pragma: no cover - compiled
    k_start,
    k_end,
    z_io,
    form,
    U,
    foh,
    probes,
    n_out,
    dense,
    n_pairs,
    n_singles,
    Phi_2,
    Phi_1,
    blocks,
    n_blocks,
    Phi,
    ext_cols,
    channels,
    G_now,
    G_next,
    G_held,
    columns,
    switching,
    switch,
    W_surface,
    u_held,
    n_in,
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
    """Advance the state ``z_io`` (in place, in the form ``form[0]``) over the samples ``k_start ≤ k < k_end`` of ``U`` (n_in, n).

    Writes the outputs into ``Y`` (n_out, n) and the elements' logs: friction force and velocity
    ``(n_fr, n)``, the drive limits' ``(n_sat, 3, n)`` (limited current command, voltage,
    saturated), the cut's chip thickness, force and contact ``(n,)`` (bool).  Returns −1, or the
    sample at which the tool's normal displacement reached ``overflow`` (the run stops there, as
    the numpy loop raises there).
    """
    n_s, n = z_io.size, U.shape[1]
    n_p, n_h = probes.shape[1], u_held.size
    has_ext = ext_cols.size > 0  # the external inputs that carry a signal
    has_friction, has_limits = fr_par.shape[0] > 0, sat_idx.shape[0] > 0
    has_held = u_held.size > n_in or has_friction or has_limits
    probed = np.empty(n_p)
    z_new = np.empty(n_s)
    u_now = np.empty(n_in)
    k_c, feed, keep_contact, jump = cut_par[0], cut_par[1], cut_par[2] > 0.5, cut_par[3]
    n_before, n_full = int(cut_par[4]), int(cut_par[5])
    surface_input = np.zeros(3)
    zero_column = columns.shape[1] - 1
    act = np.empty(columns.shape[1] + 2, dtype=np.int64)  # the block form's inputs of a step
    coef = np.empty(columns.shape[1] + 2)
    tmp = np.empty(n_s)
    p = form[0]
    stopped = -1
    z = z_io.copy()  # the state ends in z_io
    # the arrays of the form p, taken once (a view costs a reference count: not per step)
    P, Phi_2p, Phi_1p, blocks_p, Phi_p = probes[p], Phi_2[p], Phi_1[p], blocks[p], Phi[p]
    G_now_p, G_next_p, G_held_p, columns_p = G_now[p], G_next[p], G_held[p], columns[p]
    # The loops are written out (a view per step would cost a reference count); the inner loops
    # over the states are independent, or reassociable sums: they vectorise.
    for k in range(k_start, k_end):
        if dense[p]:  # in the numpy loop's order of the sums: the dense reference's rounding exactly
            for r in range(n_p):
                probed[r] = 0.0
            for i in range(n_s):
                for r in range(n_p):
                    probed[r] += P[r, i] * z[i]
        else:
            _probe(P, z, probed)
        for r in range(n_out):
            Y[r, k] = probed[r]
        if has_held:
            for i in range(n_h):
                u_held[i] = 0.0
            if has_friction:
                _friction_forces(k, probed, fr_par, fr_idx, u_held, fr_force, fr_vel)
            if has_limits:
                for i in range(n_in):
                    u_now[i] = U[i, k] + u_held[i]
                _limit_drives(k, probed, u_now, sat_idx, sat_par, sat_vec, u_held, sat_log)
        step_form = 0
        if has_cut:
            y_n = probed[n_out]
            if not abs(y_n) < overflow:
                stopped = k
                break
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
                step_form = 1
        if k + 1 == n:
            break
        if step_form != p:
            if switching:
                _switch(step_form, z, z_new, switch)
            p = step_form
            P, Phi_2p, Phi_1p, blocks_p, Phi_p = probes[p], Phi_2[p], Phi_1[p], blocks[p], Phi[p]
            G_now_p, G_next_p, G_held_p, columns_p = G_now[p], G_next[p], G_held[p], columns[p]
        if p == 1:  # the delayed surface's input, C0·b·(s(t − T_d) + h) at t_{k−1}, t_k, t_{k+1}
            for j in range(3):
                surface_input[j] = k_c * (s_read[j] + feed)
        if not dense[p]:  # the block form: the inputs that carry a value, as (column, coefficient)
            n_act = 0
            for i in channels:  # a held input on an external channel adds to both of its samples
                u_k = U[i, k] + u_held[i]
                u_next = (U[i, k + 1] if foh else U[i, k]) + u_held[i]
                if u_k != 0.0:
                    act[n_act], coef[n_act], n_act = i, u_k, n_act + 1
                if u_next != 0.0:
                    act[n_act], coef[n_act], n_act = n_in + i, u_next, n_act + 1
            for i in range(n_in, n_h):
                if u_held[i] != 0.0:
                    act[n_act], coef[n_act], n_act = n_in + i, u_held[i], n_act + 1
            if p == 1:
                first_w = n_in + n_h
                for j in range(3):
                    act[n_act], coef[n_act], n_act = first_w + j, surface_input[j], n_act + 1
                if k <= n_full:  # the jump of the surface at t = 0, read exactly
                    act[n_act], coef[n_act] = first_w + (3 if k < n_full else 4), -(k_c * jump)
                    n_act += 1
            act[n_act], coef[n_act] = zero_column, 0.0  # _advance adds two columns in its first pass
            act[n_act + 1], coef[n_act + 1] = zero_column, 0.0
            _advance(
                z,
                n_pairs[p],
                Phi_2p,
                n_singles[p],
                Phi_1p,
                blocks_p,
                n_blocks[p],
                Phi_p,
                columns_p,
                act,
                coef,
                n_act,
                tmp,
            )
            continue
        # the dense form: Φ z row by row, then the external inputs, then every held one (the numpy loop's order)
        for r in range(n_s):
            total = 0.0
            row = r * n_s
            for c in range(n_s):
                total += Phi_p[row + c] * z[c]
            z_new[r] = total
        if has_ext:
            for i in ext_cols:
                u_k, u_next = U[i, k], U[i, k + 1] if foh else U[i, k]
                for r in range(n_s):
                    z_new[r] += G_now_p[i, r] * u_k + G_next_p[i, r] * u_next
        if has_held:
            for i in range(n_h):
                u_i = u_held[i]
                if u_i != 0.0:
                    for r in range(n_s):
                        z_new[r] += G_held_p[i, r] * u_i
        if p == 1:
            for r in range(n_s):
                z_new[r] += (
                    W_surface[0, r] * surface_input[0]
                    + W_surface[1, r] * surface_input[1]
                    + W_surface[2, r] * surface_input[2]
                )
            if k <= n_full:  # the jump of the surface at t = 0, read exactly
                row = 3 if k < n_full else 4
                for r in range(n_s):
                    z_new[r] -= W_surface[row, r] * (k_c * jump)
        for r in range(n_s):  # a copy, not a swap of the two arrays: a swap costs reference counts
            z[r] = z_new[r]
    form[0] = p
    for r in range(n_s):
        z_io[r] = z[r]
    return stopped
