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
  on the states ``q, m + q``, then ``n_singles[p]`` 1 × 1, then ``n_blocks[p]`` larger ones
  (``blocks (2, n_b, 3)`` = ``start, size`` and the row of ``F`` of its first row; a dense form:
  one block), then the ``n_memoryless[p]`` states of the blocks whose ``Φ`` is zero to rounding
  (a fast overdamped damper): not stepped, their value after a step is that step's inputs' alone;
* ``columns (n_in + n_h + 6 = n_cols, n_s)``: ``G_now`` and ``G_next`` of the external channels,
  ``G_held`` of the drive-limit corrections, the five surface columns ``W_surface`` and a zero
  column (:func:`._compiled._input_columns`) — a held input on an external channel
  (``channels``: those with a signal or a friction force) adds to both of that channel's samples;
* ``Q = P·blockdiag(Φ) (n_p, n_s)`` and ``through = P·columns (2, n_p, n_cols)``: the probes of
  the next step are ``Q z + through · u`` (the pipelining of :func:`run_blocks`);
* the model of each form in one array ``F (2, n_rows, L)`` (:func:`._compiled._block_models`):
  the pairs' ``Φ`` (4 rows, row by row), the singles' (1), ``columns``, ``Q``, ``Q·columns``,
  the larger blocks' rows; rows and the state on 64-byte boundaries, the pairs padded with
  zero pairs to a multiple of four;
* the pairs and singles in the probes' coordinates (``rows_of_pairs`` None,
  :func:`._compiled._in_probe_coordinates`: their rows of ``Q`` are ``(1, 0), (0, 1)`` and
  ``1``, not read), else ``rows_of_pairs`` is ``F`` (both forms alike);
* ``switch (2, n_s, n_s)`` (``switching`` false: one form, no switch); ``form (1,)`` the form
  ``z`` is in, carried across calls.

A further force element is one more block of parameter rows, one more ``@njit`` function
evaluated per step like :func:`_friction_law`, written out in both loops with its logs — never a Python callback.
Milling's rotating teeth have their own loop (:mod:`._milling_kernel`): their force is coupled
implicitly through a 2 × 2 solve per step, not folded into two fixed propagators.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from chatterlab.simulation import _elementary

# The helpers are inlined into the loops (numba's own inlining).  In the per-step path they take
# scalars: an inlined helper passed arrays takes and drops a reference count per array and call,
# which per step costs more than its work (the cut's, as a helper: 28 ns a step).  Array helpers
# serve what runs rarely (a change of contact, the end of a call), the drive limits, and _read.
# _advance, the block forms' step, is compiled on its own with fastmath: its reassociated sums
# vectorise, which inlined into the strict loop they do not (1.5-2x slower).  Its call is dear: numba
# passes an array as its whole descriptor (7-9 words on the stack) and the loop's live values are
# spilled around it.  Hence few arrays (3: the state, the model in one array, the lag) and, where it
# can, one call for the passes of two steps (run_blocks).


@njit(cache=True, inline="always")
def _friction_law(vel, f_c, dip, v_st, v_reg, c_v):  # pragma: no cover - compiled
    """The Stribeck friction force (N) at the velocity ``vel`` (m/s): ``GuidewayFriction.force_law``.

    Its exp and tanh are :mod:`._elementary`'s, libm's to 1–2 ulp without a call: a call into libm
    makes the loop around it spill its registers (15–25 ns a step of the cross slide's ~170 with libm).
    """
    return -(f_c + dip * _elementary.exp(-((vel / v_st) ** 2))) * _elementary.tanh(vel / v_reg) - c_v * vel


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
def _advance(
    z,
    F,
    rows_of_pairs,
    p,
    work,
    m,
    n_1,
    n_dynamic,
    n_cols,
    n_p,
    i0,
    c0,
    i1,
    c1,
    i2,
    c2,
    complete,
    n_steps,
    j0,
    d0,
    j1,
    d1,
):  # pragma: no cover
    """``n_steps`` (1 or 2) steps of the pairs and singles of a block form in place: ``z ← blockdiag(Φ) z +
    c0 col_i0 + c1 col_i1 (+ c2 col_i2)``, then (the second) with ``d0 col_j0 + d1 col_j1``;
    ``work[s n_p : s n_p + 2]`` the first two rows of ``Q z`` after step ``s``, with ``complete`` all
    ``n_p`` of them.  ``c2`` is None, or (one step: a cut's three surface columns) a number.

    ``F`` is the form's model (:func:`run_blocks` gives its rows), ``Q = P·blockdiag(Φ)``: the
    part of the *next* step's probes that does not depend on its inputs.  One pass a step over
    the ``m`` pairs (on the states ``q, m + q``) and the ``n_1`` 1 × 1 blocks applies them with
    the step's first two or three input columns and sums the first two rows of ``Q z``.  A form
    with larger blocks or a step with further inputs is not ``complete`` (then one step):
    :func:`_advance_rest` does the rest.  Compiled on its own, with fastmath: its sums reassociate
    and vectorise (inlined into the strict loop they do not).  On the cross slide a pass costs
    ~40 ns, its call about as much (the comment above the loops): hence two steps a call, and the
    rarer work in :func:`_advance_rest`, called only where there is some.
    """
    at_columns, at_Q = 5, 5 + n_cols
    first = 2 * m
    if first < 0:  # never: it tells LLVM that the singles' indices first + i are not negative, so their loop vectorises
        return
    for step in range(n_steps):
        if step == 1:  # the second step's columns
            i0, c0, i1, c1 = j0, d0, j1, d1
        _pass(
            z,
            F,
            rows_of_pairs,
            p,
            work,
            step * n_p,
            m,
            n_1,
            at_columns + i0,
            c0,
            at_columns + i1,
            c1,
            at_columns + i2,
            c2,
            at_Q,
            first,
        )
        if complete:
            _further_rows(z, F, work, step * n_p, n_dynamic, at_Q, n_p)


@njit(cache=True, inline="always")
def _pass(z, F, rows_of_pairs, p, work, at, m, n_1, c_0, c0, c_1, c1, c_2, c2, at_Q, first):  # pragma: no cover
    """:func:`_advance`'s pass of one step: pairs and singles, ``work[at : at + 2]`` the first two rows of ``Q z``.

    ``c2`` None: two input columns (``c_0``, ``c_1``); a number: a third, ``c_2`` (a cut's three surface
    columns).  None is a type of its own: the third column's terms are left out at compile time.
    """
    acc0, acc1 = 0.0, 0.0
    # Independent pairs, their two states m apart: the loops vectorise (for that, their bound must be
    # m, the distance of the states).  The loop is bound by its loads: in the probes' coordinates
    # (``rows_of_pairs`` None, :func:`._compiled._in_probe_coordinates`: the rows of Q of a pair are
    # (1, 0), (0, 1), of a single 1) a state is its part of the first two probes, four loads fewer
    # per pair.  None is a type of its own: the branch not taken is left out at compile time.
    if rows_of_pairs is None:
        for q in range(m):
            a, c = z[q], z[m + q]
            z_a = F[0, q] * a + F[1, q] * c + F[c_0, q] * c0 + F[c_1, q] * c1
            z_c = F[2, q] * a + F[3, q] * c + F[c_0, m + q] * c0 + F[c_1, m + q] * c1
            if c2 is not None:
                z_a += F[c_2, q] * c2
                z_c += F[c_2, m + q] * c2
            z[q], z[m + q] = z_a, z_c
            acc0 += z_a
            acc1 += z_c
        for i in range(n_1):
            q = first + i
            z_q = F[4, i] * z[q] + F[c_0, q] * c0 + F[c_1, q] * c1
            if c2 is not None:
                z_q += F[c_2, q] * c2
            z[q] = z_q
            acc0 += z_q
            acc1 += F[at_Q + 1, q] * z_q
    else:
        for q in range(m):
            a, c = z[q], z[m + q]
            z_a = F[0, q] * a + F[1, q] * c + F[c_0, q] * c0 + F[c_1, q] * c1
            z_c = F[2, q] * a + F[3, q] * c + F[c_0, m + q] * c0 + F[c_1, m + q] * c1
            if c2 is not None:
                z_a += F[c_2, q] * c2
                z_c += F[c_2, m + q] * c2
            z[q], z[m + q] = z_a, z_c
            acc0 += rows_of_pairs[p, at_Q, q] * z_a + rows_of_pairs[p, at_Q, m + q] * z_c
            acc1 += rows_of_pairs[p, at_Q + 1, q] * z_a + rows_of_pairs[p, at_Q + 1, m + q] * z_c
        for i in range(n_1):
            q = first + i
            z_q = F[4, i] * z[q] + F[c_0, q] * c0 + F[c_1, q] * c1
            if c2 is not None:
                z_q += F[c_2, q] * c2
            z[q] = z_q
            acc0 += F[at_Q, q] * z_q
            acc1 += F[at_Q + 1, q] * z_q
    work[at], work[at + 1] = acc0, acc1


@njit(cache=True, fastmath={"reassoc", "contract"})
def _advance_rest(
    z, F, blocks, act, coef, work, m, n_1, n_b, n_dynamic, n_cols, n_p, i0, c0, i1, c1, b, n_act
):  # pragma: no cover
    """The rest of a step after :func:`_advance` (not ``complete``): the ``n_b`` larger blocks, the further
    input columns ``act[b, 2:n_act]`` and ``work[:n_p] = Q z``.

    A larger block steps its states ``start, …`` from their values before the step (through
    ``work[n_p:]``); a further column adds in a pass of its own and to the first two probes
    through ``Q·columns``.
    """
    at_columns, at_Q = 5, 5 + n_cols
    at_through = at_Q + n_p
    c_0, c_1 = at_columns + i0, at_columns + i1
    acc0, acc1 = work[0], work[1]
    for block in range(n_b):  # not b: the row of act, coef of this step's inputs, read below
        start, size, row = blocks[block, 0], blocks[block, 1], blocks[block, 2]  # its rows in F from row
        for r in range(size):
            total = 0.0
            for c in range(size):
                total += F[row + r, c] * z[start + c]
            work[n_p + r] = total
        for r in range(size):
            q = start + r
            z_q = work[n_p + r] + F[c_0, q] * c0 + F[c_1, q] * c1
            z[q] = z_q
            acc0 += F[at_Q, q] * z_q
            acc1 += F[at_Q + 1, q] * z_q
    for j in range(2, n_act):
        column, c_j = at_columns + act[b, j], coef[b, j]
        for q in range(n_dynamic):
            z[q] += F[column, q] * c_j
        acc0 += F[at_through, column - at_columns] * c_j
        acc1 += F[at_through + 1, column - at_columns] * c_j
    work[0], work[1] = acc0, acc1
    _further_rows(z, F, work, 0, n_dynamic, at_Q, n_p)


@njit(cache=True, inline="always")
def _further_rows(z, F, work, at, n_dynamic, at_Q, n_p):  # pragma: no cover - compiled
    """``work[at + r] = Q[r] · z`` for the probe rows ``r ≥ 2`` (the first two come with the pass)."""
    for r in range(2, n_p):
        total = 0.0
        for q in range(n_dynamic):
            total += F[at_Q + r, q] * z[q]
        work[at + r] = total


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
    rows_of_pairs,
    n_singles,
    blocks,
    n_blocks,
    n_memoryless,
    channels,
    F,
    n_cols,
    through,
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

    The same outputs and logs as :func:`run`, in a pipelined order: the probes of step ``k`` are
    ``Q z_{k−1} + through · u_{k−1}`` (``lagged = Q z_{k−1}`` from the pass of step ``k − 2``), so
    the force elements of step ``k`` are evaluated *before* the pass of step ``k − 1``
    (:func:`_advance`), which does not need them — the processor overlaps the two.  Where the
    form stays, it has no larger blocks and neither step has further inputs, the pass of step
    ``k − 1`` waits for step ``k``'s inputs and both are made in one call (``ahead``: the state is
    then at step ``k + 1`` and the lag of step ``k + 1``'s probes is the call's second).  A form
    without a block form (a dense one, beside a block one) is one large block.  The force
    elements are written out in the loop, not in helpers: an inlined helper takes and drops a
    reference count per array it is passed, which per step costs more than its work.
    """
    n_s, n = z_io.size, U.shape[1]
    n_p, n_h, n_fr = probes.shape[1], u_held.size, fr_par.shape[0]
    has_held = n_h > n_in or n_fr > 0 or sat_idx is not None
    probed = np.empty(n_p)
    # the next step's lag (Q z) and the one after, or room for a larger block's new states
    work = np.empty(n_p + max(n_p, n_s))
    lagged = work[:n_p]
    z_new = np.empty(n_s)
    u_now = np.empty(n_in)
    zero_column = n_cols - 1
    # the inputs of two steps, (column, coefficient): step k's are formed while step k − 1's wait for its pass
    act = np.empty((2, n_cols + 2), dtype=np.int64)
    coef = np.empty((2, n_cols + 2))
    k_c, feed, jump = cut_par[0], cut_par[1], cut_par[3]
    keep_contact, n_before, n_full = cut_par[2] > 0.5, int(cut_par[4]), int(cut_par[5])
    first_w = n_in + n_h
    p = form[0]
    stopped = -1
    buffer = np.empty(n_s + 8)  # the state on a 64-byte boundary, as the model's rows (_compiled._block_models)
    z = buffer[(-buffer.ctypes.data % 64) // 8 :][:n_s]
    z[:] = z_io  # the state ends in z_io
    # the arrays of the form p, taken once (a view costs a reference count: not per step)
    P, F_p, blocks_p, through_p = probes[p], F[p], blocks[p], through[p]
    columns_p, Q_p = F_p[5 : 5 + n_cols], F_p[5 + n_cols : 5 + n_cols + n_p]
    n_dynamic = n_s - n_memoryless[p]
    _rows_times(Q_p, z, n_dynamic, lagged)
    b = 0  # the row of act, coef of the current step; 1 − b: the previous step's
    n_act, i0, c0, i1, c1 = 0, zero_column, 0.0, zero_column, 0.0
    pending = False  # the previous step's pass waits
    ahead = False  # the previous step's pass was made with the one before: the state is at step k
    passed = False  # a pass was made: the memoryless states are its inputs'
    for k in range(k_start, k_end):
        if pending or ahead:  # the probes of step k from the lag and the inputs of step k − 1
            for r in range(n_p):
                total = lagged[r] + through_p[r, i0] * c0 + through_p[r, i1] * c1
                for j in range(2, n_act):
                    total += through_p[r, act[1 - b, j]] * coef[1 - b, j]
                probed[r] = total
        else:  # the first step of a call: from the whole state
            _rows_times(P, z, n_s, probed)
        for r in range(n_out):
            Y[r, k] = probed[r]
        if has_held:  # the held inputs of step k: friction forces, then the drive limits' corrections
            for i in range(n_h):
                u_held[i] = 0.0
            for i in range(n_fr):
                vel = probed[fr_idx[i, 0]]
                force = _friction_law(vel, fr_par[i, 0], fr_par[i, 1], fr_par[i, 2], fr_par[i, 3], fr_par[i, 4])
                fr_force[i, k] = force
                fr_vel[i, k] = vel
                u_held[fr_idx[i, 1]] += force
            if sat_idx is not None:  # None: no drive limits, their code left out (pruned at compile time)
                for i in range(n_in):
                    u_now[i] = U[i, k] + u_held[i]
                _limit_drives(k, probed, u_now, sat_idx, sat_par, sat_vec, u_held, sat_log)
        step_form = 0
        if has_cut:
            y_n = probed[n_out]
            if abs(y_n) < overflow:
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
                step_form = 1 if contact else 0
            else:
                stopped = k
        # The pass of step k − 1 waits to be made with step k's, in one call of _advance (a call costs
        # more than a pass), where it can: the form stays, it has no larger blocks, step k − 1 no further inputs.
        deferred = pending and step_form == p and stopped < 0 and k + 1 < n and n_blocks[p] == 0 and n_act <= 2
        if pending and not deferred:  # the pass of step k − 1, after step k's force elements: the two overlap
            # a cut's step (three surface columns) is one pass; more inputs, or larger blocks: a pass and the rest
            three = n_blocks[p] == 0 and n_act == 3
            complete = three or (n_blocks[p] == 0 and n_act <= 2)
            if three:
                _advance(
                    z,
                    F_p,
                    rows_of_pairs,
                    p,
                    work,
                    n_pairs[p],
                    n_singles[p],
                    n_dynamic,
                    n_cols,
                    n_p,
                    i0,
                    c0,
                    i1,
                    c1,
                    act[1 - b, 2],
                    coef[1 - b, 2],
                    True,
                    1,
                    i0,
                    c0,
                    i1,
                    c1,
                )
            else:
                _advance(
                    z,
                    F_p,
                    rows_of_pairs,
                    p,
                    work,
                    n_pairs[p],
                    n_singles[p],
                    n_dynamic,
                    n_cols,
                    n_p,
                    i0,
                    c0,
                    i1,
                    c1,
                    i0,
                    None,
                    complete,
                    1,
                    i0,
                    c0,
                    i1,
                    c1,
                )
            if not complete:  # larger blocks, further inputs
                _advance_rest(
                    z,
                    F_p,
                    blocks_p,
                    act,
                    coef,
                    work,
                    n_pairs[p],
                    n_singles[p],
                    n_blocks[p],
                    n_dynamic,
                    n_cols,
                    n_p,
                    i0,
                    c0,
                    i1,
                    c1,
                    1 - b,
                    n_act,
                )
            pending, passed = False, True
        if stopped >= 0 or k + 1 == n:
            break
        if ahead:  # the lag of step k + 1: the second of the last call's
            for r in range(n_p):
                lagged[r] = work[n_p + r]
            ahead = False
        if step_form != p:
            if passed:  # the memoryless states: the inputs of the last pass
                _memoryless_states(z, n_dynamic, columns_p, act, coef, 1 - b, n_act)
            if switching:
                _switch(step_form, z, z_new, switch)
            p = step_form
            P, F_p, blocks_p, through_p = probes[p], F[p], blocks[p], through[p]
            columns_p, Q_p = F_p[5 : 5 + n_cols], F_p[5 + n_cols : 5 + n_cols + n_p]
            n_dynamic = n_s - n_memoryless[p]
            _rows_times(Q_p, z, n_dynamic, lagged)
        # the inputs of step k as (column, coefficient): a held input on an external channel adds to
        # both of its samples; in the cut the delayed surface's C0·b·(s(t − T_d) + h) at t_{k−1}, t_k,
        # t_{k+1} and, in the first revolution, the jump of the surface at t = 0; two zero columns last
        i0_before, c0_before, i1_before, c1_before = i0, c0, i1, c1  # step k − 1's first two inputs
        n_act = 0
        for c_i in range(channels.size):  # by index: iterating over an array costs reference counts
            i = channels[c_i]
            u_k = U[i, k] + u_held[i]
            u_next = (U[i, k + 1] if foh else U[i, k]) + u_held[i]
            if u_k != 0.0:
                act[b, n_act], coef[b, n_act], n_act = i, u_k, n_act + 1
            if u_next != 0.0:
                act[b, n_act], coef[b, n_act], n_act = n_in + i, u_next, n_act + 1
        for i in range(n_in, n_h):
            if u_held[i] != 0.0:
                act[b, n_act], coef[b, n_act], n_act = n_in + i, u_held[i], n_act + 1
        if p == 1:
            for j in range(3):
                act[b, n_act], coef[b, n_act], n_act = first_w + j, k_c * (s_read[j] + feed), n_act + 1
            if k <= n_full:  # the jump of the surface at t = 0, read exactly
                act[b, n_act], coef[b, n_act] = first_w + (3 if k < n_full else 4), -(k_c * jump)
                n_act += 1
        act[b, n_act], coef[b, n_act] = zero_column, 0.0
        act[b, n_act + 1], coef[b, n_act + 1] = zero_column, 0.0
        i0, c0, i1, c1 = act[b, 0], coef[b, 0], act[b, 1], coef[b, 1]
        pending = True
        if deferred:  # steps k − 1 and k in one call (k alone has further inputs: k − 1 alone, k waits)
            both = n_act <= 2
            _advance(
                z,
                F_p,
                rows_of_pairs,
                p,
                work,
                n_pairs[p],
                n_singles[p],
                n_dynamic,
                n_cols,
                n_p,
                i0_before,
                c0_before,
                i1_before,
                c1_before,
                i0_before,
                None,
                True,
                2 if both else 1,
                i0,
                c0,
                i1,
                c1,
            )
            pending, ahead, passed = not both, both, True
        b = 1 - b
    if pending:  # the pass of the last step: the state ends at step k_end (a second call site: folding it into
        # the loop, whose last turn would then only pass, costs 3 % of the step; one inlined helper for both
        # sites takes a reference count per array and step: cuts 8-16 % slower, measured)
        # a cut's step (three surface columns) is one pass; more inputs, or larger blocks: a pass and the rest
        three = n_blocks[p] == 0 and n_act == 3
        complete = three or (n_blocks[p] == 0 and n_act <= 2)
        if three:
            _advance(
                z,
                F_p,
                rows_of_pairs,
                p,
                work,
                n_pairs[p],
                n_singles[p],
                n_dynamic,
                n_cols,
                n_p,
                i0,
                c0,
                i1,
                c1,
                act[1 - b, 2],
                coef[1 - b, 2],
                True,
                1,
                i0,
                c0,
                i1,
                c1,
            )
        else:
            _advance(
                z,
                F_p,
                rows_of_pairs,
                p,
                work,
                n_pairs[p],
                n_singles[p],
                n_dynamic,
                n_cols,
                n_p,
                i0,
                c0,
                i1,
                c1,
                i0,
                None,
                complete,
                1,
                i0,
                c0,
                i1,
                c1,
            )
        if not complete:  # larger blocks, further inputs
            _advance_rest(
                z,
                F_p,
                blocks_p,
                act,
                coef,
                work,
                n_pairs[p],
                n_singles[p],
                n_blocks[p],
                n_dynamic,
                n_cols,
                n_p,
                i0,
                c0,
                i1,
                c1,
                1 - b,
                n_act,
            )
        passed = True
    if passed:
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
    keep_contact, n_before = cut_par[2] > 0.5, int(cut_par[4])
    stopped = -1
    z = z_io.copy()  # the state ends in z_io
    P, Phi_p, G_now_p, G_next_p, G_held_p = probes[0], Phi[0], G_now[0], G_next[0], G_held[0]
    p_now = 0
    has_ext = ext_cols.size > 0  # the external inputs that carry a signal
    has_held = u_held.size > n_in or fr_par.shape[0] > 0 or sat_idx.shape[0] > 0
    for k in range(k_start, k_end):
        for r in range(n_p):
            probed[r] = 0.0
        for i in range(n_s):
            for r in range(n_p):
                probed[r] += P[r, i] * z[i]
        for r in range(n_out):
            Y[r, k] = probed[r]
        if has_held:  # friction forces, then the drive limits' corrections (written out: see run_blocks)
            for i in range(u_held.size):
                u_held[i] = 0.0
            for i in range(fr_par.shape[0]):
                vel = probed[fr_idx[i, 0]]
                force = _friction_law(vel, fr_par[i, 0], fr_par[i, 1], fr_par[i, 2], fr_par[i, 3], fr_par[i, 4])
                fr_force[i, k] = force
                fr_vel[i, k] = vel
                u_held[fr_idx[i, 1]] += force
            if sat_idx.shape[0] > 0:
                for i in range(n_in):
                    u_now[i] = U[i, k] + u_held[i]
                _limit_drives(k, probed, u_now, sat_idx, sat_par, sat_vec, u_held, sat_log)
        p = 0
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
                p = 1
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
        if has_ext:
            for i in ext_cols:
                u_k, u_next = U[i, k], U[i, k + 1] if foh else U[i, k]
                for r in range(n_s):
                    z_new[r] += G_now_p[i, r] * u_k + G_next_p[i, r] * u_next
        if has_held:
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
