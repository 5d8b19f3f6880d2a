"""The force elements of a run packed into arrays for the compiled step loop (:mod:`._kernel`).

:func:`compiled_loop` is the drop-in twin of :func:`._stepping._step_loop`: it takes the same
resolved objects (:class:`~._stepping._HeldInputs`, :class:`~._stepping._CutStepper`, the
propagators), packs them (:func:`pack`, layout in :mod:`._kernel`), runs the kernel and writes the
results back into the same logs, so the rest of :func:`~.simulate.simulate` does not know which
loop ran.  numba is imported here only when a compiled run starts.

Each propagator is stepped in its own coordinates ``x = S z`` (:func:`coordinates`): for a model of
at least ``_MIN_STATES`` states the block-diagonal form of its continuous matrix
(:mod:`._block_form`), taken when it is well conditioned (``_MAX_CONDITION``) and pays
(its blocks hold at most a quarter of the dense entries); the dense propagator is transformed,
``S⁻¹ Φ S``, and the part outside the blocks must be rounding (``_OFF_BLOCK``), else — and for a
small model — the dense form (``S = I``) is kept.  For a run, the pairs and singles of a block
form are then taken in the coordinates of its probes (:func:`_in_probe_coordinates`), where the
loop, bound by its loads, reads four coefficients fewer per pair.  The numpy loop stays dense, in
the original coordinates: the reference the compiled loop is tested against.
"""

from __future__ import annotations

import functools
import importlib.util
from collections import OrderedDict
from collections.abc import Callable
from typing import NamedTuple

import numpy as np

from chatterlab.errors import ModelError
from chatterlab.simulation._block_form import block_diagonal_form
from chatterlab.simulation._memo import memoized, registered
from chatterlab.simulation._stepping import _OVERFLOW, _CutStepper, _HeldInputs, _Propagator, _raise_breakdown

_CHUNKS = 100  # calls of the kernel per run when progress is reported (one per percent)
_KEPT_MODELS = 8  # the arguments of the last few models kept (_model_arrays)
_MIN_STATES = 16  # below, the dense product is as cheap as the block form's bookkeeping
_MAX_CONDITION = 1e6  # of the balanced S: its rounding, ~1e-16·cond of the state, must stay far below 1e-12
_OFF_BLOCK = 1e-8  # largest part of S⁻¹ Φ S outside the blocks, relative to its largest entry
_MEMORYLESS = 2.0**-53  # largest entry of a block's propagator that keeps nothing of its state: below rounding
# The probes' coordinates (_in_probe_coordinates).  A pair's two rows, each scaled to unit length,
# of condition up to 30 are taken as its coordinates: its rounding is amplified at most as much,
# which keeps friction that sticks within the dense reference's own spread (at 1e3: 5 times it).
_MAX_PROBE_CONDITION = 30.0
_MIN_PROBE_SHARE = 1e-100  # a 1 × 1 block's first probe row, relative to the largest, taken as its scale
_MAX_OTHERS = 1 / 8  # share of the pairs and singles that may not take them (they join the larger blocks)
_UNSEEN = 1e-30  # a single's reach to the probes, relative to the largest state's, below which it is not stepped


@functools.cache
def numba_available() -> bool:
    """Whether numba can be imported (without importing it)."""
    return importlib.util.find_spec("numba") is not None


class Coordinates(NamedTuple):
    """One propagator in the coordinates ``x = S z`` of its form (:mod:`._kernel`'s layout)."""

    S: np.ndarray  # (n, n); the identity for the dense form
    S_inv: np.ndarray  # (n, n)
    Phi_2: np.ndarray  # (4, n_2): the 2 × 2 blocks of S⁻¹ Φ S on the states q, n_2 + q, row by row
    Phi_1: np.ndarray  # (n_1,): the 1 × 1 blocks on the next n_1 states
    blocks: np.ndarray  # (n_b, 3) int: start, size, offset in Phi of the larger blocks, on the rest
    Phi: np.ndarray  # (n_entries,): their entries, row by row
    G_now: np.ndarray  # (n_in, n): S⁻¹ G_now, transposed
    G_next: np.ndarray  # (n_in, n)
    G_held: np.ndarray  # (n_h, n)
    n_memoryless: int  # the last states: blocks whose propagator is zero to rounding (not stepped)
    dense: bool
    in_probe_coordinates: bool = False  # its pairs and singles: the rows (1, 0), (0, 1) and 1 of Q


@memoized
def _block_form_or_none(A):
    """The block-diagonal form of ``A`` when it serves the kernel (module doc), else None."""
    n = A.shape[0]
    if n < _MIN_STATES:
        return None
    form = block_diagonal_form(A)
    if form.condition > _MAX_CONDITION or np.sum(form.blocks[:, 1] ** 2) > n * n / 4:
        return None
    return form


def _dense(propagator: _Propagator) -> Coordinates:
    n = propagator.Phi.shape[0]
    eye = np.eye(n)
    return Coordinates(
        eye,
        eye,
        np.zeros((4, 0)),
        np.zeros(0),
        np.array([[0, n, 0]], dtype=np.int64),
        np.ascontiguousarray(propagator.Phi).ravel(),
        np.ascontiguousarray(propagator.G_now_ext.T),
        np.ascontiguousarray(propagator.G_next_ext.T),
        np.ascontiguousarray(propagator.G_held.T),
        0,
        True,
    )


@memoized
def coordinates(A, Phi, G_now, G_next, G_held, h) -> Coordinates:
    """The propagator ``Phi, G_now, G_next, G_held`` of ``x' = A x + …`` over the step ``h`` (s) in its form."""
    propagator = _Propagator(Phi, G_now, G_next, G_now + G_next, G_held)
    form = _block_form_or_none(A)
    if form is None:
        return _dense(propagator)
    Phi_z = form.S_inv @ Phi @ form.S
    sizes = form.blocks[:, 1]
    diagonal = [Phi_z[start : start + size, start : start + size] for start, size in form.blocks]
    # A block whose propagator is zero to rounding keeps nothing of its state over a step: its
    # states (last) are the step's inputs alone, which the kernel adds to the probes directly.
    memoryless = [np.max(np.abs(block)) <= _MEMORYLESS for block in diagonal]
    # the states reordered: the 2 × 2 blocks, then the 1 × 1, then the larger ones, then the memoryless
    kinds = [3 if memoryless[b] else 0 if size == 2 else 1 if size == 1 else 2 for b, size in enumerate(sizes)]
    order = sorted(range(sizes.size), key=lambda b: (kinds[b], b))
    starts = form.blocks[order, 0]
    n_pairs = kinds.count(0)
    perm = np.concatenate(  # the pairs' first states, their second states, then the others block by block
        [starts[:n_pairs], starts[:n_pairs] + 1]
        + [np.arange(start, start + sizes[b]) for b, start in zip(order[n_pairs:], starts[n_pairs:])]
    )
    S, S_inv = form.S[:, perm], form.S_inv[perm]
    Phi_z = Phi_z[np.ix_(perm, perm)]
    inside = np.zeros(Phi_z.shape, dtype=bool)
    pairs = np.zeros((4, n_pairs))
    singles: list[float] = []
    larger: list[tuple[int, int, int]] = []
    entries: list[np.ndarray] = []
    start = 2 * n_pairs
    for position, b in enumerate(order):
        size = int(sizes[b])
        if kinds[b] == 0:  # the states position and n_pairs + position
            rows = np.array([position, n_pairs + position])
        else:
            rows, start = np.arange(start, start + size), start + size
        inside[np.ix_(rows, rows)] = True
        block = Phi_z[np.ix_(rows, rows)].ravel()
        if kinds[b] == 0:
            pairs[:, position] = block
        elif kinds[b] == 1:
            singles.append(block[0])
        elif kinds[b] == 2:
            larger.append((rows[0], size, sum(e.size for e in entries)))
            entries.append(block)
    if np.max(np.abs(Phi_z[~inside]), initial=0.0) > _OFF_BLOCK * np.max(np.abs(Phi_z)):
        return _dense(propagator)
    return Coordinates(
        S,
        S_inv,
        pairs,
        np.array(singles, dtype=float),
        np.array(larger, dtype=np.int64).reshape(-1, 3),
        np.concatenate(entries) if entries else np.zeros(1),
        np.ascontiguousarray((S_inv @ G_now).T),
        np.ascontiguousarray((S_inv @ G_next).T),
        np.ascontiguousarray((S_inv @ G_held).T),
        int(sum(sizes[b] for b in range(sizes.size) if memoryless[b])),
        False,
    )


def _in_probe_coordinates(c: Coordinates, probe_rows: np.ndarray, *, unseen_rest: bool = False) -> Coordinates:
    """``c`` with the coordinates of its pairs and singles changed to what each adds to the first two probes a step on.

    The block loop sums the probes of the next step as ``Q z + …``, ``Q = P·blockdiag(Φ)``
    (:func:`._kernel.run_blocks`).  In the coordinates ``z̃_b = Q_b z_b`` of a pair whose two
    rows ``Q_b = Q[0:2, b]`` are independent, those rows are ``(1, 0), (0, 1)``: the loop adds the
    two states and loads four coefficients fewer per pair, the largest share of its loads; a
    single is scaled so that its first row is 1 (one load fewer).  A pair whose rows are nearly
    parallel (condition of the row-scaled ``Q_b`` above ``_MAX_PROBE_CONDITION``: its new
    coordinates would amplify rounding), or a single the first probe does not see, joins the
    larger blocks, which the loop steps with their rows of ``Q``.  Where the second probe row is
    the padding of zeros (one probe), ``Q``'s second row is taken as the first one's change over a
    step, ``Q[0]·(blockdiag(Φ) − I)`` (~ ``h`` times its rate, in quadrature with it for a lightly
    damped pair): that row's sum is never read.
    With ``unseen_rest`` (a run of one form: no change of coordinates ever reads them), a single
    whose reach to every probe, ``max |Q[:, q]|·max |G[:, q]|/(1 − |Φ_q|)`` over its input columns
    ``G``, is below ``_UNSEEN`` of the largest state's ``max |Q|·max |G|`` is not stepped: it joins
    the memoryless states (on the cross slide 7 of its 41, fast dampers the probes see at ~1e-35).
    ``probe_rows`` (``n_p ≥ 2``, ``n``) act on ``x``.  Returns ``c`` itself when it is dense or
    when more than ``_MAX_OTHERS`` of its pairs and singles would join the larger blocks (which the
    loop steps one by one: then the loop over every pair with its rows of ``Q`` is faster).
    """
    if c.dense:
        return c
    m, n_1, n = c.Phi_2.shape[1], c.Phi_1.size, c.S.shape[0]
    Q = _times_blocks(probe_rows[:2] @ c.S, c)
    if not np.any(probe_rows[1]):
        Q[1] = _times_blocks(Q[:1], c)[0] - Q[0]  # ~ h·(its rate): across the first row, for every pair
    # the pairs: z̃ = Q_b z, Φ̃ = Q_b Φ_b Q_b⁻¹ (the 2 × 2 blocks as an array of shape (m, 2, 2))
    Q_b = np.stack([Q[:, :m], Q[:, m : 2 * m]], axis=-1).transpose(1, 0, 2)
    row_norms = np.linalg.norm(Q_b, axis=2, keepdims=True)
    unit = np.all(row_norms[:, :, 0] > 0.0, axis=1)
    if m:
        with np.errstate(divide="ignore", invalid="ignore"):
            unit &= np.linalg.cond(Q_b / np.where(row_norms > 0.0, row_norms, 1.0)) <= _MAX_PROBE_CONDITION
    T_inv = np.where(unit[:, None, None], Q_b, np.eye(2))
    T = np.linalg.inv(T_inv)
    Phi_b = T_inv @ c.Phi_2.T.reshape(m, 2, 2) @ T
    # the singles: z̃ = Q[0, q] z
    q_1 = Q[0, 2 * m : 2 * m + n_1]
    unit_1 = np.abs(q_1) > _MIN_PROBE_SHARE * np.max(np.abs(Q[0]), initial=0.0)
    scale = np.where(unit_1, q_1, 1.0)
    if np.count_nonzero(~unit) + np.count_nonzero(~unit_1) > _MAX_OTHERS * (m + n_1):
        return c
    unseen = np.zeros(n_1, dtype=bool)
    if unseen_rest and n_1:
        seen = np.max(np.abs(_times_blocks(probe_rows @ c.S, c)), axis=0)  # every probe row
        fed = np.max(np.abs(np.vstack([c.G_now, c.G_next, c.G_held, np.zeros((1, n))])), axis=0)
        single = slice(2 * m, 2 * m + n_1)
        reach = seen[single] * fed[single] / np.maximum(1.0 - np.abs(c.Phi_1), 2.0**-52)
        unseen = reach < _UNSEEN * np.max((seen * fed)[: 2 * m + n_1])
        unit_1 &= ~unseen
    # the new order: unit pairs (first states, second states), unit singles, then the larger blocks —
    # the other pairs and singles, then c's own — then the memoryless states.  The pairs are padded
    # with pairs of zero states (index n: a zero) to a multiple of four, so that the second states
    # start on a 32-byte boundary like the first: the loop's 256-bit loads then never straddle it
    pairs, others = np.flatnonzero(unit), np.flatnonzero(~unit)
    singles, other_singles = np.flatnonzero(unit_1), np.flatnonzero(~unit_1 & ~unseen)
    padding = np.full(-pairs.size % 4, n)
    n_memoryless_start = n - c.n_memoryless
    larger_states = np.arange(2 * m + n_1, n_memoryless_start)
    perm = np.concatenate(
        [pairs, padding, m + pairs, padding, 2 * m + singles]
        + [np.array([q, m + q]) for q in others]
        + [2 * m + other_singles, larger_states, 2 * m + np.flatnonzero(unseen), np.arange(n_memoryless_start, n)]
    ).astype(np.int64)
    start = 2 * (pairs.size + padding.size) + singles.size
    blocks: list[tuple[int, int, int]] = []
    entries: list[np.ndarray] = []
    for q in others:
        blocks.append((start, 2, sum(e.size for e in entries)))
        entries.append(Phi_b[q].ravel())
        start += 2
    for q in other_singles:
        blocks.append((start, 1, sum(e.size for e in entries)))
        entries.append(c.Phi_1[q : q + 1])
        start += 1
    shift = start - (2 * m + n_1)  # the padding, less the unseen singles (moved after the larger blocks)
    for block_start, size, at in c.blocks:
        blocks.append((block_start + shift, size, sum(e.size for e in entries)))
        entries.append(c.Phi[at : at + size * size])

    def states(matrix: np.ndarray, M: np.ndarray, single: np.ndarray) -> np.ndarray:
        """``matrix`` (the states along its last axis) in the new coordinates and order: a pair's state
        ``i`` is ``M[q, i, 0]·first + M[q, i, 1]·second``, a single's ``single[q]·state``."""
        out = np.array(matrix, dtype=float)
        first, second = out[..., :m].copy(), out[..., m : 2 * m].copy()
        out[..., :m] = first * M[:, 0, 0] + second * M[:, 0, 1]
        out[..., m : 2 * m] = first * M[:, 1, 0] + second * M[:, 1, 1]
        out[..., 2 * m : 2 * m + n_1] *= single
        out = np.concatenate([out, np.zeros((*out.shape[:-1], 1))], axis=-1)  # the padding's zero
        return np.ascontiguousarray(out[..., perm])

    return c._replace(
        S=states(c.S, T.transpose(0, 2, 1), 1.0 / scale),  # x = S T z̃: S's columns times T, (n, n + padding)
        S_inv=states(c.S_inv.T, T_inv, scale).T.copy(),  # z̃ = T⁻¹ S⁻¹ x: its rows
        Phi_2=np.ascontiguousarray(np.vstack([Phi_b[pairs].reshape(-1, 4), np.zeros((padding.size, 4))]).T),
        Phi_1=np.ascontiguousarray(c.Phi_1[singles]),
        blocks=np.array(blocks, dtype=np.int64).reshape(-1, 3),
        Phi=np.concatenate(entries) if entries else np.zeros(1),
        G_now=states(c.G_now, T_inv, scale),  # (n_in, n): the columns' states along the last axis
        G_next=states(c.G_next, T_inv, scale),
        G_held=states(c.G_held, T_inv, scale),
        n_memoryless=c.n_memoryless + int(np.count_nonzero(unseen)),
        in_probe_coordinates=True,
    )


def _forms(free_matrix, free: _Propagator, cut_matrix, cutting: _Propagator | None, h: float):
    """The coordinates of the free propagator and of the one in the cut (the free one again without a cut)."""
    first = coordinates(free_matrix, free.Phi, free.G_now_ext, free.G_next_ext, free.G_held, h)
    if cutting is None:
        return first, first
    second = coordinates(cut_matrix, cutting.Phi, cutting.G_now_ext, cutting.G_next_ext, cutting.G_held, h)
    return first, second


def _stack(pair, name: str) -> np.ndarray:
    """``name`` of both forms as one (2, …) array, zero-padded to one shape."""
    arrays = [getattr(c, name) for c in pair]
    shape = tuple(max(a.shape[d] for a in arrays) for d in range(arrays[0].ndim))
    out = np.zeros((2, *shape), dtype=arrays[0].dtype)
    for p, a in enumerate(arrays):
        out[p][tuple(slice(0, s) for s in a.shape)] = a
    return out


def _times_blocks(rows: np.ndarray, c: Coordinates) -> np.ndarray:
    """``rows · blockdiag(Φ)`` of the block form ``c`` (its memoryless states' columns zero), shape of ``rows``."""
    m, n_1 = c.Phi_2.shape[1], c.Phi_1.size
    out = np.zeros_like(rows)
    first, second = rows[:, :m], rows[:, m : 2 * m]
    out[:, :m] = first * c.Phi_2[0] + second * c.Phi_2[2]
    out[:, m : 2 * m] = first * c.Phi_2[1] + second * c.Phi_2[3]
    out[:, 2 * m : 2 * m + n_1] = rows[:, 2 * m : 2 * m + n_1] * c.Phi_1
    for start, size, at in c.blocks:
        block = c.Phi[at : at + size * size].reshape(size, size)
        out[:, start : start + size] = rows[:, start : start + size] @ block
    return out


def _aligned_zeros(shape: tuple[int, ...]) -> np.ndarray:
    """``np.zeros(shape)`` whose data starts on a 64-byte boundary (a cache line)."""
    size = int(np.prod(shape))
    buffer = np.zeros(size + 8)
    first = (-buffer.ctypes.data % 64) // 8
    return buffer[first : first + size].reshape(shape)


def _block_models(pair, columns: np.ndarray, Q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The model of each block form as one array ``F (2, n_rows, L)`` and its larger blocks ``(2, n_b, 3)``.

    Rows of ``F[p]`` (:func:`._kernel._advance` reads them; one array, not six: numba passes each
    array's whole descriptor to a call): ``0–3`` the pairs' ``Φ`` (``Phi_2``), ``4`` the singles' (``Phi_1``), then
    the ``n_cols`` input ``columns``, the ``n_p`` rows of ``Q``, the ``n_p`` rows of ``Q·columns``,
    then each larger block's rows of ``Φ``; a larger block is ``start, size`` and its first row in
    ``F``.  ``L = max(n_s, n_cols)`` rounded up to 8, the rest zeros; rows on 64-byte boundaries.
    """
    n_cols, (n_p, n_s) = columns.shape[1], Q.shape[1:]
    first_block_row = 5 + n_cols + 2 * n_p
    n_rows = first_block_row + max(int(np.sum(c.blocks[:, 1])) for c in pair)
    F = _aligned_zeros((2, n_rows, -(-max(n_s, n_cols) // 8) * 8))  # rows on 64-byte boundaries
    blocks = np.zeros((2, max(c.blocks.shape[0] for c in pair), 3), dtype=np.int64)
    for p, c in enumerate(pair):
        m, n_1 = c.Phi_2.shape[1], c.Phi_1.size
        F[p, 0:4, :m], F[p, 4, :n_1] = c.Phi_2, c.Phi_1
        F[p, 5 : 5 + n_cols, :n_s] = columns[p]
        F[p, 5 + n_cols : 5 + n_cols + n_p, :n_s] = Q[p]
        F[p, 5 + n_cols + n_p : first_block_row, :n_cols] = Q[p] @ columns[p].T
        row = first_block_row
        for b, (start, size, at) in enumerate(c.blocks):
            F[p, row : row + size, :size] = c.Phi[at : at + size * size].reshape(size, size)
            blocks[p, b] = start, size, row
            row += size
    return F, blocks


def _input_columns(pair, W_surface: np.ndarray, n_in: int) -> np.ndarray:
    """Every input column of both forms, one (2, n_in + n_h + 6, n_s) array: the block form's inputs.

    Rows: ``G_now`` and ``G_next`` of the external channels, ``G_held`` of the drive-limit
    corrections (the held inputs after the channels), the surface's five columns ``W_surface``
    (form 1; zero in form 0), and a zero column (:func:`._kernel._advance` adds two at least).
    """
    out = []
    for p, c in enumerate(pair):
        n_s = c.G_now.shape[1]
        out.append(np.vstack([c.G_now, c.G_next, c.G_held[n_in:], W_surface * p, np.zeros((1, n_s))]))
    return np.ascontiguousarray(np.stack(out))


def _saturation_arrays(held: _HeldInputs, first_probe: int, n_in: int):
    """``sat_idx, sat_par, sat_vec`` of :mod:`._kernel` and the drive limits' probe rows (4 per drive, x coordinates)."""
    sats = held.saturations
    n_max = max((len(s.current_states) for s in sats), default=0)
    sat_idx = np.full((len(sats), 9 + n_max), -1, dtype=np.int64)
    sat_par = np.zeros((len(sats), 7))
    sat_vec = np.zeros((len(sats), 3 * n_in + n_max))
    rows = []
    column = n_in
    for i, sat in enumerate(sats):
        where = {state: column + pos for pos, state in enumerate(sat.targets)}
        n_c = len(sat.current_states)
        speed = sat.speed_integral
        probe = first_probe + 4 * i
        sat_idx[i, :9] = (
            probe,
            probe + 1,
            probe + 2 if speed is not None else -1,
            probe + 3,
            0 if sat.anti_windup == "clamping" else 1,
            n_c,
            where[sat.i_state],
            where[sat.current_integral],
            where[speed] if speed is not None else -1,
        )
        sat_idx[i, 9 : 9 + n_c] = [where[j] for j in sat.current_states]
        unit = np.zeros(sat.A_rows.shape[1])
        unit[sat.i_state] = 1.0
        speed_row = sat.A_rows[speed] if speed is not None else np.zeros_like(unit)
        rows += [unit, sat.A_rows[sat.current_integral], speed_row, sat.voltage_row]
        sat_par[i] = (
            np.inf if sat.current_limit is None else sat.current_limit,
            np.inf if sat.voltage_limit is None else sat.voltage_limit,
            sat.tracking_time if sat.tracking_time is not None else 1.0,
            sat.current_D,
            sat.current_gain,
            sat.speed_gain if sat.speed_gain is not None else 1.0,
            sat.L_s,
        )
        sat_vec[i, :n_in] = sat.B_rows[sat.current_integral]
        if speed is not None:
            sat_vec[i, n_in : 2 * n_in] = sat.B_rows[speed]
        sat_vec[i, 2 * n_in : 3 * n_in] = sat.voltage_feed
        sat_vec[i, 3 * n_in : 3 * n_in + n_c] = sat.current_B
        column += len(sat.targets)
    return sat_idx, sat_par, sat_vec, rows


def pack(
    x, U, Y, probes, free_matrix, free, cutting, held: _HeldInputs, cutter: _CutStepper | None, foh: bool, hs: float
) -> tuple[str, dict]:
    """The kernel of a run and its keyword arguments: :func:`._kernel.run` when every form is dense, else
    :func:`._kernel.run_blocks` (the module doc of :mod:`._kernel` gives the layout).

    ``free_matrix`` is the continuous ``A`` of ``free`` (the cut's comes with ``cutter``), ``hs``
    the step (s).  The kernel writes straight into ``Y`` and the logs of ``held`` and ``cutter``.
    """
    n_s, n_out = x.size, Y.shape[0]
    n_in = held.n_inputs
    ports = held.ports
    fr_par = np.array(
        [
            [
                p.element.coulomb_force_n,
                p.element.static_force_n - p.element.coulomb_force_n,
                p.element.stribeck_velocity_m_s,
                p.element.regularization_velocity_m_s,
                p.element.viscous_n_s_m,
            ]
            for p in ports
        ]
    ).reshape(len(ports), 5)
    first_velocity = n_out + (1 if cutter is not None else 0)
    fr_idx = np.array([[first_velocity + i, p.input_index] for i, p in enumerate(ports)], dtype=np.int64)
    sat_idx, sat_par, sat_vec, sat_rows = _saturation_arrays(held, probes.shape[0], n_in)
    probe_rows = np.vstack([probes, *sat_rows]) if sat_rows else np.asarray(probes, dtype=float)
    pair = _forms(free_matrix, free, cutter.cutting_matrix if cutter else None, cutting, hs)
    used = np.flatnonzero(np.any(U != 0.0, axis=1)).astype(np.int64)
    W_surface = np.zeros((5, n_s))
    if cutter is not None:
        columns = np.stack([cutter.w_prev, cutter.w_now, cutter.w_next, cutter.w_full, cutter.w_part])
        W_surface[:] = columns  # of x; _model_arrays takes them into the coordinates of the form in the cut
        cut = cutter.cut
        keep = 0.0 if cut.loss_of_contact else 1.0
        cut_par = np.array([cut.stiffness_n_m, cut.feed_m, keep, cutter.jump, cutter.n_before, cutter.n_full])
        taps = np.asarray(cutter.w_list, dtype=float)
        base = cutter.n_hist - cutter.lag
        surface = cutter.surface
        s_read = np.array(
            [
                0.0,
                float(taps @ surface[base - 1 - np.arange(taps.size)]),
                float(taps @ surface[base - np.arange(taps.size)]),
            ]
        )
        lag, n_hist = cutter.lag, cutter.n_hist
    else:
        cut_par, taps, surface, s_read, lag, n_hist = np.zeros(6), np.zeros(1), np.zeros(1), np.zeros(3), 0, 0
    common = dict(
        U=np.ascontiguousarray(U, dtype=float),
        foh=bool(foh),
        n_out=int(n_out),
        u_held=np.zeros(held.u_held.size),
        n_in=int(n_in),
        fr_par=np.ascontiguousarray(fr_par, dtype=float),
        fr_idx=fr_idx.reshape(len(ports), 2),
        sat_idx=sat_idx,
        sat_par=sat_par,
        sat_vec=sat_vec,
        has_cut=cutter is not None,
        cut_par=cut_par,
        lag=int(lag),
        cut_taps=taps,
        n_hist=int(n_hist),
        surface=surface,
        s_read=s_read,
        Y=Y,
        fr_force=held.fr_force,
        fr_vel=held.fr_vel,
        sat_log=held.sat_log,
        chip=cutter.chip if cutter is not None else np.zeros(0),
        cut_force=cutter.cut_force if cutter is not None else np.zeros(0),
        in_cut=cutter.in_cut if cutter is not None else np.zeros(0, dtype=bool),
        overflow=_OVERFLOW,
    )
    kernel, model, S_inv = _model_arrays(pair, probe_rows, W_surface, n_in)
    z_io = S_inv @ np.asarray(x, dtype=float)  # a new array: the kernel advances it in place
    if kernel == "run":
        return kernel, dict(z_io=z_io, ext_cols=used, **model, **common)
    if sat_idx.shape[0] == 0:
        common["sat_idx"] = None  # no drive limits: their code is left out of the loop
    channels = np.union1d(used, fr_idx.reshape(-1, 2)[:, 1]).astype(np.int64)
    return kernel, dict(z_io=z_io, form=np.zeros(1, dtype=np.int64), channels=channels, **model, **common)


_MODEL_ARRAYS: OrderedDict[tuple, tuple] = registered(OrderedDict())  # key: (pair, kernel, arrays), the last few


def _model_arrays(pair, probe_rows: np.ndarray, W_surface: np.ndarray, n_in: int) -> tuple[str, dict, np.ndarray]:
    """The kernel of a run, the arguments that depend only on its model and probes (the module doc of
    :mod:`._kernel`) and the ``S⁻¹`` of its first form (the coordinates it starts in).

    The block forms are taken in the coordinates of the probes (:func:`_in_probe_coordinates`).
    Kept for the next run of the same propagators (``coordinates`` returns the same objects),
    probe rows and surface columns: building them (stacks, ``Q``, ``through``, the switch) costs
    about as much as 2,000 steps of the 182-state cross slide.  The kernels only read them.
    """
    key = (id(pair[0]), id(pair[1]), probe_rows.tobytes(), probe_rows.shape, W_surface.tobytes(), n_in)
    if key in _MODEL_ARRAYS:
        _MODEL_ARRAYS.move_to_end(key)
        return _MODEL_ARRAYS[key][1:]  # type: ignore[return-value]
    n_s = W_surface.shape[1]
    n_p = max(probe_rows.shape[0], 2)  # a block form sums two probe rows in its step: one of zeros at least
    probe_rows = np.vstack([probe_rows, np.zeros((n_p - probe_rows.shape[0], n_s))])
    one_form = pair[1] is pair[0]  # no change of coordinates: the unseen singles may rest
    key_pair, first = pair, _in_probe_coordinates(pair[0], probe_rows, unseen_rest=one_form)
    new = (first, first) if one_form else (first, _in_probe_coordinates(pair[1], probe_rows))
    if new[0].in_probe_coordinates and new[1].in_probe_coordinates:  # both forms or neither: one loop
        pair = new
    W_surface = W_surface @ pair[1].S_inv.T  # the surface's columns, of x, in the coordinates of the cut
    probes = np.stack([probe_rows @ c.S for c in pair])
    arrays: dict[str, object]
    if all(c.dense for c in pair):
        kernel, arrays = (
            "run",
            dict(
                probes=probes,
                Phi=_stack(pair, "Phi"),
                G_now=_stack(pair, "G_now"),
                G_next=_stack(pair, "G_next"),
                G_held=_stack(pair, "G_held"),
                W_surface=W_surface,
            ),
        )
    else:
        switching = pair[0] is not pair[1]
        switch = np.stack([pair[0].S_inv @ pair[1].S, pair[1].S_inv @ pair[0].S]) if switching else np.zeros((2, 1, 1))
        columns = _input_columns(pair, W_surface, n_in)
        Q = np.stack([_times_blocks(rows, c) for rows, c in zip(probes, pair)])
        F, blocks = _block_models(pair, columns, Q)
        kernel, arrays = (
            "run_blocks",
            dict(
                probes=probes,
                n_pairs=np.array([c.Phi_2.shape[1] for c in pair], dtype=np.int64),
                rows_of_pairs=None if pair[0].in_probe_coordinates else F,  # None: no rows of Q read for them
                n_singles=np.array([c.Phi_1.size for c in pair], dtype=np.int64),
                blocks=blocks,
                n_blocks=np.array([c.blocks.shape[0] for c in pair], dtype=np.int64),
                n_memoryless=np.array([c.n_memoryless for c in pair], dtype=np.int64),
                F=F,
                n_cols=columns.shape[1],
                through=np.einsum("prs,pcs->prc", probes, columns),  # each column's part of the probes
                switching=switching,
                switch=np.ascontiguousarray(switch),
            ),
        )
    _MODEL_ARRAYS[key] = (key_pair, kernel, arrays, pair[0].S_inv)  # the pair kept: its ids stay its own
    if len(_MODEL_ARRAYS) > _KEPT_MODELS:
        _MODEL_ARRAYS.popitem(last=False)
    return kernel, arrays, pair[0].S_inv


def compiled_loop(
    x,
    U,
    Y,
    probes,
    free_matrix,
    free: _Propagator,
    cutting: _Propagator | None,
    *,
    held: _HeldInputs,
    cutter: _CutStepper | None,
    foh: bool,
    hs: float,
    progress: Callable[[str, int, int], None] | None,
) -> str:
    """:func:`._stepping._step_loop` in compiled code: fills ``Y`` and the logs of ``held`` and ``cutter``.

    Returns the coordinates stepped: "block-diagonal" when a propagator has the block form, else "dense".

    ``free_matrix`` is the continuous ``A`` whose step ``hs`` (s) is ``free``.  With ``progress`` the kernel
    runs in 100 chunks, reporting between them.
    """
    if not numba_available():
        raise ModelError("engine: 'compiled' needs numba (pip install 'chatterlab[fast]'); or engine='numpy'")
    from chatterlab.simulation import _kernel

    n = U.shape[1]
    kernel, args = pack(x, U, Y, probes, free_matrix, free, cutting, held, cutter, foh, hs)
    step = getattr(_kernel, kernel)
    bounds = np.linspace(0, n, _CHUNKS + 1).astype(int) if progress is not None else np.array([0, n])
    for k_start, k_end in zip(bounds[:-1], bounds[1:]):
        if progress is not None:
            progress("time steps", int(k_start), n)
        stopped = step(int(k_start), int(k_end), **args)
        if stopped >= 0:
            assert cutter is not None  # only the cut stops the loop
            form = int(args["form"][0]) if "form" in args else 0
            y_n = float(args["probes"][form, Y.shape[0]] @ args["z_io"])
            _raise_breakdown(
                stopped * cutter.hs, "the tool's displacement along the cut normal", y_n, cutter.hs, cutter.cut
            )
    return "dense" if kernel == "run" else "block-diagonal"
