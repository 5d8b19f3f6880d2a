"""The compiled step loops (numba): the scheme of :mod:`._stepping`, one machine-code loop per run.

Imported only by :mod:`._compiled` when a run with force elements uses ``engine="compiled"``
(numba's import costs about a second; ``cache=True`` keeps the compiled code on disk).  Every
argument is a float64/int64 array or a scalar of fixed type, so one signature serves every
model and every combination of force elements (an absent element is an array with zero rows;
:func:`run_blocks` takes ``sat_idx=None`` without drive limits, which leaves their code out of
its loop: a second compilation, some 10 % faster steps).

Two loops, one per kind of coordinates (:mod:`._compiled` chooses):

* :func:`run` — every form dense (``S = I``: a small model, or one whose block form does not
  pay): ``x`` stepped by the dense propagators, its sums in the numpy loop's order, so the two
  loops agree nearly bit for bit (friction that sticks amplifies any rounding);
* :func:`run_blocks` — a large model in the block-diagonal coordinates of :mod:`._block_form`,
  ``x = S_p z`` in the form ``p`` (0 out of the cut, 1 in it): the state is read only through
  probe rows ``P S_p`` and written only through input columns ``S_p⁻¹ G``, so a step costs a
  few products per state, not ``n``.  When the cut's contact changes the form,
  ``z ← S_q⁻¹ S_p z`` (``switch[q]``, dense, only then).  Its sums are reassociated (fastmath,
  :func:`_advance`: they vectorise); the loops agree to rounding times the condition of ``S`` —
  on the cross slide within a few times the dense reference's own spread
  (``tests/simulation/test_block_form.py``).

Layout of the arrays (built by :func:`._compiled.pack`), ``n_s`` states, ``n_in`` external
inputs, ``n_h = n_in + n_corrections`` held inputs, ``n_p ≥ 2`` probe rows; index ``p`` is the form.
Both loops:

* ``probes (2, n_p, n_s)``: rows ``0..n_out−1`` the outputs, then (with a cut) the normal
  displacement, then one velocity per friction element, then four rows per drive limit (then a
  row of zeros, for two at least);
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
  ``s(t − T_d)`` at the previous, current and next sample, carried across calls.

:func:`run`: ``Phi (2, n_s²)`` the dense propagators, row by row; ``G_now, G_next (2, n_in, n_s)``
the columns of the external inputs (``ext_cols``: those that carry a signal), ``G_held (2, n_h,
n_s)`` those of all held inputs; ``W_surface (5, n_s)`` (form 1) the columns ``w_prev, w_now,
w_next`` of the surface's second-order read (:func:`~.discretize.centred_quadratic_columns`) and
``w_full, w_part`` of the jump of the surface at ``t = 0`` (``_CutStepper.start``).

:func:`run_blocks`:

* the blocks of ``S_p⁻¹ Φ_p S_p`` in the order of the states: ``m = n_pairs[p]`` 2 × 2 blocks
  on the states ``q, m + q`` (``Phi_2 (2, 4, n_2)``, row by row), then ``n_singles[p]`` 1 × 1
  (``Phi_1 (2, n_1)``), then ``n_blocks[p]`` larger ones, ``blocks (2, n_b, 3)`` = ``start,
  size, offset`` of its entries in ``Phi (2, n_entries)``, row by row (a dense form: one block),
  then the ``n_memoryless[p]`` states of the blocks whose ``Φ`` is zero to rounding (a fast
  overdamped damper): not stepped, their value after a step is that step's inputs' alone;
* ``columns (2, n_in + n_h + 6, n_s)``: ``G_now`` and ``G_next`` of the external channels,
  ``G_held`` of the drive-limit corrections, the five surface columns ``W_surface`` and a zero
  column (:func:`._compiled._input_columns`) — a held input on an external channel
  (``channels``: those with a signal or a friction force) adds to both of that channel's samples;
* ``Q = P·blockdiag(Φ) (2, n_p, n_s)``, ``through = P·columns`` and ``through_Q = Q·columns``
  ``(2, n_p, n_cols)``: the probes of the next step are ``Q z + through · u`` (the pipelining
  of :func:`run_blocks`); ``switch (2, n_s, n_s)`` (``switching`` false: one form, no switch);
  ``form (1,)`` the form ``z`` is in, carried across calls.

A further force element is one more block of parameter rows, one more ``@njit`` function
evaluated per step like :func:`_friction_forces`, and its logs — never a Python callback.
Milling's rotating teeth have their own loop (:mod:`._milling_kernel`): their force is coupled
implicitly through a 2 × 2 solve per step, not folded into two fixed propagators.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

# The small helpers are inlined into the loops (numba's own inlining).  Not _advance, the block
# forms' step: compiled on its own, with fastmath — its reassociated sums vectorise, which inlined
# into the loop (the loop's strict flags, arrays LLVM cannot tell apart) they do not: 1.5-2x slower.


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


@njit(cache=True, inline="always")
def _held_forces(
    k, probed, U, n_in, u_held, u_now, fr_par, fr_idx, fr_force, fr_vel, sat_idx, sat_par, sat_vec, sat_log
):  # pragma: no cover
    """The held inputs of step ``k`` into ``u_held``: the friction forces, then the drive limits' corrections."""
    for i in range(u_held.size):
        u_held[i] = 0.0
    if fr_par.shape[0] > 0:
        _friction_forces(k, probed, fr_par, fr_idx, u_held, fr_force, fr_vel)
    if sat_idx is not None:  # None: no drive limits, and their code is left out of the loop (pruned at compile time)
        for i in range(n_in):
            u_now[i] = U[i, k] + u_held[i]
        _limit_drives(k, probed, u_now, sat_idx, sat_par, sat_vec, u_held, sat_log)


@njit(cache=True, inline="always")
def _cut_sample(
    k, n, y_n, overflow, cut_par, cut_taps, lag, n_hist, surface, s_read, chip, cut_force, in_cut
):  # pragma: no cover
    """The cut at sample ``k`` from the tool's normal displacement ``y_n`` (m): chip, force, contact, surface.

    Stores ``s(t_k)``, shifts the delayed reads ``s_read`` and reads ``s(t_{k+1} − T_d)``.
    Returns 1 in contact, 0 out of it, −1 when ``|y_n|`` reached ``overflow`` (the run stops).
    """
    if not abs(y_n) < overflow:
        return -1
    k_c, feed, jump = cut_par[0], cut_par[1], cut_par[3]
    s_del = s_read[2]  # of the continuous stored surface
    s_true = s_del - jump if k < cut_par[4] else s_del
    y_chip = y_n - s_true - feed
    contact = cut_par[2] > 0.5 or y_chip < 0.0
    chip[k] = y_chip
    cut_force[k] = -k_c * y_chip if contact else 0.0
    in_cut[k] = contact
    surface[k + n_hist] = y_n if contact else s_true + feed
    s_read[0], s_read[1] = s_read[1], s_del
    if k + 1 < n:  # s(t_{k+1} − T_d): both ends of the step are stored (T_d ≥ 2h)
        s_read[2] = _read(surface, k + 1 + n_hist - lag, cut_taps)
    return 1 if contact else 0


@njit(cache=True, inline="always")
def _block_inputs(
    k, U, foh, u_held, channels, n_in, in_cut, cut_par, s_read, act, coef, b, zero_column
):  # pragma: no cover
    """The inputs of step ``k`` of a block form as ``(column, coefficient)`` in the row ``b`` of ``act, coef``.

    A held input on an external channel adds to both of that channel's samples; in the cut
    (``in_cut``) the delayed surface's input ``C0·b·(s(t − T_d) + h)`` at ``t_{k−1}, t_k, t_{k+1}``
    and, for the first revolution, the jump of the surface at ``t = 0``.  Two zero columns follow
    the last.  Returns their number and the first two (column, coefficient) — the pass
    (:func:`_advance`) takes those as scalars, which keeps them out of memory on the critical path.
    """
    n_act = 0
    for c_i in range(channels.size):  # by index: iterating over an array costs reference counts
        i = channels[c_i]
        u_k = U[i, k] + u_held[i]
        u_next = (U[i, k + 1] if foh else U[i, k]) + u_held[i]
        if u_k != 0.0:
            act[b, n_act], coef[b, n_act], n_act = i, u_k, n_act + 1
        if u_next != 0.0:
            act[b, n_act], coef[b, n_act], n_act = n_in + i, u_next, n_act + 1
    n_h = u_held.size
    for i in range(n_in, n_h):
        if u_held[i] != 0.0:
            act[b, n_act], coef[b, n_act], n_act = n_in + i, u_held[i], n_act + 1
    if in_cut:
        k_c, feed, jump, n_full = cut_par[0], cut_par[1], cut_par[3], cut_par[5]
        first_w = n_in + n_h
        for j in range(3):
            act[b, n_act], coef[b, n_act], n_act = first_w + j, k_c * (s_read[j] + feed), n_act + 1
        if k <= n_full:  # the jump of the surface at t = 0, read exactly
            act[b, n_act], coef[b, n_act] = first_w + (3 if k < n_full else 4), -(k_c * jump)
            n_act += 1
    act[b, n_act], coef[b, n_act] = zero_column, 0.0
    act[b, n_act + 1], coef[b, n_act + 1] = zero_column, 0.0
    return n_act, act[b, 0], coef[b, 0], act[b, 1], coef[b, 1]


@njit(cache=True, fastmath={"reassoc", "contract"})
def _advance(
    z,
    m,
    n_1,
    Phi_2,
    Phi_1,
    blocks,
    n_b,
    Phi,
    n_dynamic,
    columns,
    i0,
    c0,
    i1,
    c1,
    act,
    coef,
    b,
    n_act,
    tmp,
    Q,
    through_Q,
    lagged,
):  # pragma: no cover
    """One step of a block form in place, ``z ← blockdiag(Φ) z + Σ_j coef_j columns[act_j]``, and ``lagged = Q z``.

    ``Q = P·blockdiag(Φ)``: ``lagged`` is the part of the *next* step's probes that does not
    depend on its inputs (:func:`run_blocks`).  One pass over the dynamic states applies the
    blocks (``m`` pairs on the states ``q, m + q``, ``n_1`` 1 × 1, then the ``n_b`` larger ones
    through ``tmp``) with the first two input columns ``i0, i1`` and sums the first two rows of
    ``Q z``; a further column (``act[b, 2:n_act]``) adds in a pass of its own and to those rows
    through ``through_Q = Q·columns``; further rows are summed after.  The memoryless states
    (from ``n_dynamic`` on) are not stepped.  Compiled on its own, with fastmath: its sums
    reassociate and vectorise (inlined into the loop it would not vectorise).
    """
    acc0, acc1 = 0.0, 0.0
    for q in range(m):  # independent pairs, their two states m apart: the loop vectorises
        a, c = z[q], z[m + q]
        z_a = Phi_2[0, q] * a + Phi_2[1, q] * c + columns[i0, q] * c0 + columns[i1, q] * c1
        z_c = Phi_2[2, q] * a + Phi_2[3, q] * c + columns[i0, m + q] * c0 + columns[i1, m + q] * c1
        z[q], z[m + q] = z_a, z_c
        acc0 += Q[0, q] * z_a + Q[0, m + q] * z_c
        acc1 += Q[1, q] * z_a + Q[1, m + q] * z_c
    first = 2 * m
    for q in range(first, first + n_1):
        z_q = Phi_1[q - first] * z[q] + columns[i0, q] * c0 + columns[i1, q] * c1
        z[q] = z_q
        acc0 += Q[0, q] * z_q
        acc1 += Q[1, q] * z_q
    for b in range(n_b):
        start, size, at = blocks[b, 0], blocks[b, 1], blocks[b, 2]
        for r in range(size):
            total = 0.0
            row = at + r * size
            for c in range(size):
                total += Phi[row + c] * z[start + c]
            tmp[r] = total
        for r in range(size):
            q = start + r
            z_q = tmp[r] + columns[i0, q] * c0 + columns[i1, q] * c1
            z[q] = z_q
            acc0 += Q[0, q] * z_q
            acc1 += Q[1, q] * z_q
    for j in range(2, n_act):
        column, c_j = act[b, j], coef[b, j]
        for q in range(n_dynamic):
            z[q] += columns[column, q] * c_j
        acc0 += through_Q[0, column] * c_j
        acc1 += through_Q[1, column] * c_j
    lagged[0], lagged[1] = acc0, acc1
    for r in range(2, Q.shape[0]):
        total = 0.0
        for q in range(n_dynamic):
            total += Q[r, q] * z[q]
        lagged[r] = total


@njit(cache=True, inline="always")
def _memoryless_states(z, n_dynamic, columns, act, coef, b, n_act):  # pragma: no cover - compiled
    """The memoryless states ``z[n_dynamic:]`` after a step (inputs in the row ``b``): its inputs' part alone."""
    for q in range(n_dynamic, z.size):
        z[q] = 0.0
    for j in range(n_act):
        column, c_j = act[b, j], coef[b, j]
        for q in range(n_dynamic, z.size):
            z[q] += columns[column, q] * c_j


@njit(cache=True, inline="always")
def _rows_times(rows, z, n, out):  # pragma: no cover - compiled
    """``out = rows[:, :n] · z[:n]``."""
    for r in range(rows.shape[0]):
        total = 0.0
        for i in range(n):
            total += rows[r, i] * z[i]
        out[r] = total


@njit(cache=True, inline="always")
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
def run_blocks(  # pragma: no cover - compiled
    k_start,
    k_end,
    z_io,
    form,
    U,
    foh,
    probes,
    n_out,
    n_pairs,
    n_singles,
    Phi_2,
    Phi_1,
    blocks,
    n_blocks,
    Phi,
    n_memoryless,
    channels,
    columns,
    Q,
    through,
    through_Q,
    switching,
    switch,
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
    """:func:`run` for block forms: advance ``z_io`` (in place, in the form ``form[0]``) over ``k_start ≤ k < k_end``.

    The same outputs and logs as :func:`run`, in a pipelined order: the probes of step ``k + 1``
    are ``Q z_k + through · u_k`` (``lagged = Q z_k`` from the pass of step ``k − 1``), so the
    force elements of step ``k + 1`` are evaluated *before* the pass of step ``k`` (:func:`_advance`),
    which does not need them — the processor overlaps the two.  A form without a block form (a
    dense one, beside a block one) is one large block.
    """
    n_s, n = z_io.size, U.shape[1]
    n_p = probes.shape[1]
    probed = np.empty(n_p)
    lagged = np.empty(n_p)
    z_new = np.empty(n_s)
    u_now = np.empty(n_in)
    zero_column = columns.shape[1] - 1
    # the inputs of two steps, (column, coefficient): those of step k wait for its pass while step k + 1's are formed
    act = np.empty((2, columns.shape[1] + 2), dtype=np.int64)
    coef = np.empty((2, columns.shape[1] + 2))
    tmp = np.empty(n_s)
    p = form[0]
    stopped = -1
    z = z_io.copy()  # the state ends in z_io
    # the arrays of the form p, taken once (a view costs a reference count: not per step)
    P, Q_p, Phi_2p, Phi_1p, blocks_p, Phi_p = probes[p], Q[p], Phi_2[p], Phi_1[p], blocks[p], Phi[p]
    columns_p, through_p, through_Qp = columns[p], through[p], through_Q[p]
    n_dynamic = n_s - n_memoryless[p]
    _rows_times(P, z, n_s, probed)  # step k_start from the whole state, then from the lag
    _rows_times(Q_p, z, n_dynamic, lagged)
    b = 0  # the row of act, coef of the current step
    n_act = 0
    advanced = False  # a pass was made: the memoryless states are its inputs
    k = k_start
    # step k_start's force elements (the later steps' are evaluated one step ahead, below)
    for r in range(n_out):
        Y[r, k] = probed[r]
    _held_forces(
        k, probed, U, n_in, u_held, u_now, fr_par, fr_idx, fr_force, fr_vel, sat_idx, sat_par, sat_vec, sat_log
    )
    next_form = 0
    if has_cut:
        next_form = _cut_sample(
            k, n, probed[n_out], overflow, cut_par, cut_taps, lag, n_hist, surface, s_read, chip, cut_force, in_cut
        )
    while next_form >= 0 and k + 1 < n:
        # step k's form and inputs
        if next_form != p:
            if advanced:
                _memoryless_states(z, n_dynamic, columns_p, act, coef, 1 - b, n_act)
            if switching:
                _switch(next_form, z, z_new, switch)
            p = next_form
            P, Q_p, Phi_2p, Phi_1p, blocks_p, Phi_p = probes[p], Q[p], Phi_2[p], Phi_1[p], blocks[p], Phi[p]
            columns_p, through_p, through_Qp = columns[p], through[p], through_Q[p]
            n_dynamic = n_s - n_memoryless[p]
            _rows_times(Q_p, z, n_dynamic, lagged)
        n_act, i0, c0, i1, c1 = _block_inputs(
            k, U, foh, u_held, channels, n_in, p == 1, cut_par, s_read, act, coef, b, zero_column
        )
        if k + 1 < k_end:  # step k + 1's probes (z_{k+1} = Φ z_k + Σ u_k columns) and force elements
            for r in range(n_p):
                total = lagged[r] + through_p[r, i0] * c0 + through_p[r, i1] * c1
                for j in range(2, n_act):
                    total += through_p[r, act[b, j]] * coef[b, j]
                probed[r] = total
            for r in range(n_out):
                Y[r, k + 1] = probed[r]
            _held_forces(
                k + 1,
                probed,
                U,
                n_in,
                u_held,
                u_now,
                fr_par,
                fr_idx,
                fr_force,
                fr_vel,
                sat_idx,
                sat_par,
                sat_vec,
                sat_log,
            )
            if has_cut:
                next_form = _cut_sample(
                    k + 1,
                    n,
                    probed[n_out],
                    overflow,
                    cut_par,
                    cut_taps,
                    lag,
                    n_hist,
                    surface,
                    s_read,
                    chip,
                    cut_force,
                    in_cut,
                )
                if next_form < 0:
                    stopped = k + 1
        _advance(
            z,
            n_pairs[p],
            n_singles[p],
            Phi_2p,
            Phi_1p,
            blocks_p,
            n_blocks[p],
            Phi_p,
            n_dynamic,
            columns_p,
            i0,
            c0,
            i1,
            c1,
            act,
            coef,
            b,
            n_act,
            tmp,
            Q_p,
            through_Qp,
            lagged,
        )
        advanced = True
        b = 1 - b
        k += 1
        if k == k_end:
            break
    if advanced:
        _memoryless_states(z, n_dynamic, columns_p, act, coef, 1 - b, n_act)
    form[0] = p
    for r in range(n_s):
        z_io[r] = z[r]
    return stopped


@njit(cache=True)
def run(  # pragma: no cover - compiled
    k_start,
    k_end,
    z_io,
    U,
    foh,
    probes,
    n_out,
    Phi,
    ext_cols,
    G_now,
    G_next,
    G_held,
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
    """Advance the dense state ``z_io`` (in place) over the samples ``k_start ≤ k < k_end`` of ``U`` (n_in, n).

    ``Phi (2, n_s²)`` the propagators of both forms (out of the cut, in it), row by row.
    Writes the outputs into ``Y`` (n_out, n) and the elements' logs: friction force and velocity
    ``(n_fr, n)``, the drive limits' ``(n_sat, 3, n)`` (limited current command, voltage,
    saturated), the cut's chip thickness, force and contact ``(n,)`` (bool).  Returns −1, or the
    sample at which the tool's normal displacement reached ``overflow`` (the run stops there, as
    the numpy loop raises there).  Sums run in the numpy loop's order: a small model's two loops
    agree nearly bit for bit (friction that sticks amplifies any rounding).
    """
    n_s, n = z_io.size, U.shape[1]
    n_p = probes.shape[1]
    probed = np.empty(n_p)
    z_new = np.empty(n_s)
    u_now = np.empty(n_in)
    surface_input = np.zeros(3)
    k_c, feed, jump, n_full = cut_par[0], cut_par[1], cut_par[3], cut_par[5]
    stopped = -1
    z = z_io.copy()  # the state ends in z_io
    P, Phi_p, G_now_p, G_next_p, G_held_p = probes[0], Phi[0], G_now[0], G_next[0], G_held[0]
    p_now = 0
    for k in range(k_start, k_end):
        for r in range(n_p):
            probed[r] = 0.0
        for i in range(n_s):
            for r in range(n_p):
                probed[r] += P[r, i] * z[i]
        for r in range(n_out):
            Y[r, k] = probed[r]
        _held_forces(
            k, probed, U, n_in, u_held, u_now, fr_par, fr_idx, fr_force, fr_vel, sat_idx, sat_par, sat_vec, sat_log
        )
        p = 0
        if has_cut:
            p = _cut_sample(
                k, n, probed[n_out], overflow, cut_par, cut_taps, lag, n_hist, surface, s_read, chip, cut_force, in_cut
            )
            if p < 0:
                stopped = k
                break
        if k + 1 == n:
            break
        if p != p_now:  # the arrays of the form p (a view costs a reference count: only when it changes)
            P, Phi_p, G_now_p, G_next_p, G_held_p = probes[p], Phi[p], G_now[p], G_next[p], G_held[p]
            p_now = p
        for r in range(n_s):  # Φ z row by row, then the external inputs, then every held one (the numpy loop's order)
            total = 0.0
            row = r * n_s
            for c in range(n_s):
                total += Phi_p[row + c] * z[c]
            z_new[r] = total
        for i in ext_cols:
            u_k, u_next = U[i, k], U[i, k + 1] if foh else U[i, k]
            for r in range(n_s):
                z_new[r] += G_now_p[i, r] * u_k + G_next_p[i, r] * u_next
        for i in range(u_held.size):
            u_i = u_held[i]
            if u_i != 0.0:
                for r in range(n_s):
                    z_new[r] += G_held_p[i, r] * u_i
        if p == 1:
            for j in range(3):
                surface_input[j] = k_c * (s_read[j] + feed)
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
    for r in range(n_s):
        z_io[r] = z[r]
    return stopped
