"""The force elements of a run packed into arrays for the compiled step loop (:mod:`._kernel`).

:func:`compiled_loop` is the drop-in twin of :func:`._stepping._step_loop`: it takes the same
resolved objects (:class:`~._stepping._HeldInputs`, :class:`~._stepping._CutStepper`, the
propagators), packs them (:func:`pack`, layout in :mod:`._kernel`), runs the kernel and writes the
results back into the same logs, so the rest of :func:`~.simulate.simulate` does not know which
loop ran.  numba is imported here only when a compiled run starts.
"""

from __future__ import annotations

import functools
import importlib.util
from collections.abc import Callable

import numpy as np

from chatterlab.errors import ModelError
from chatterlab.simulation._stepping import _OVERFLOW, _CutStepper, _HeldInputs, _Propagator, _raise_breakdown

_CHUNKS = 100  # calls of the kernel per run when progress is reported (one per percent)


@functools.cache
def numba_available() -> bool:
    """Whether numba can be imported (without importing it)."""
    return importlib.util.find_spec("numba") is not None


def _stack(free: _Propagator, cutting: _Propagator | None) -> tuple[np.ndarray, ...]:
    """``Phi, G_now, G_next, G_held`` of the two propagators (index 0 free, 1 in the cut), transposed."""
    pair = (free, cutting if cutting is not None else free)
    names = ("Phi", "G_now_ext", "G_next_ext", "G_held")
    return tuple(np.ascontiguousarray(np.stack([getattr(p, name).T for p in pair])) for name in names)


def _saturation_arrays(held: _HeldInputs, n_s: int, n_in: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``sat_idx, sat_par, sat_vec`` of :mod:`._kernel` from the bound drive limits."""
    sats = held.saturations
    n_max = max((len(s.current_states) for s in sats), default=0)
    sat_idx = np.full((len(sats), 9 + 2 * n_max), -1, dtype=np.int64)
    sat_par = np.zeros((len(sats), 7))
    sat_vec = np.zeros((len(sats), n_s + n_in + n_max))
    first = n_in
    for i, sat in enumerate(sats):
        column = {state: first + pos for pos, state in enumerate(sat.targets)}
        n_c = len(sat.current_states)
        speed = -1 if sat.speed_integral is None else sat.speed_integral
        sat_idx[i, :9] = (
            sat.i_state,
            sat.current_integral,
            speed,
            0 if sat.anti_windup == "clamping" else 1,
            n_c,
            first,
            column[sat.i_state],
            column[sat.current_integral],
            column[speed] if speed >= 0 else -1,
        )
        sat_idx[i, 9 : 9 + n_c] = [column[j] for j in sat.current_states]
        sat_idx[i, 9 + n_c : 9 + 2 * n_c] = sat.current_states
        sat_par[i] = (
            np.inf if sat.current_limit is None else sat.current_limit,
            np.inf if sat.voltage_limit is None else sat.voltage_limit,
            sat.tracking_time if sat.tracking_time is not None else 1.0,
            sat.current_D,
            sat.current_gain,
            sat.speed_gain if sat.speed_gain is not None else 1.0,
            sat.L_s,
        )
        sat_vec[i, :n_s], sat_vec[i, n_s : n_s + n_in] = sat.voltage_row, sat.voltage_feed
        sat_vec[i, n_s + n_in : n_s + n_in + n_c] = sat.current_B
        first += len(sat.targets)
    return sat_idx, sat_par, sat_vec


def pack(x, U, Y, probes, free, cutting, held: _HeldInputs, cutter: _CutStepper | None, foh: bool) -> dict:
    """The keyword arguments of :func:`._kernel.run` (its module doc gives the layout).

    The kernel writes straight into ``Y`` and the logs of ``held`` and ``cutter``.
    """
    n_s, n_out = x.size, Y.shape[0]
    n_in = held.n_inputs
    Phi, G_now, G_next, G_held = _stack(free, cutting)
    W_surface = np.zeros((5, n_s))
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
    sat_idx, sat_par, sat_vec = _saturation_arrays(held, n_s, n_in)
    if cutter is not None:
        W_surface[:] = cutter.w_prev, cutter.w_now, cutter.w_next, cutter.w_full, cutter.w_part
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
    return dict(
        x=np.array(x, dtype=float),  # a copy: the kernel advances it in place
        U=np.ascontiguousarray(U, dtype=float),
        foh=bool(foh),
        probes_t=np.ascontiguousarray(np.asarray(probes, dtype=float).T),
        n_out=int(n_out),
        Phi=Phi,
        G_now=G_now,
        G_next=G_next,
        G_held=G_held,
        W_surface=W_surface,
        u_held=np.zeros(held.u_held.size),
        n_in=int(n_in),
        A=np.ascontiguousarray(held_matrix(held, "A_rows", n_s, n_s)),
        B=np.ascontiguousarray(held_matrix(held, "B_rows", n_s, n_in)),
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


def held_matrix(held: _HeldInputs, name: str, rows: int, cols: int) -> np.ndarray:
    """``A`` or ``B`` of the drive limits' rates (a zero placeholder of the right shape without drives).

    A writable copy: numba compiles a read-only array as another type (a second signature).
    """
    return np.array(getattr(held.saturations[0], name), dtype=float) if held.saturations else np.zeros((rows, cols))


def compiled_loop(
    x,
    U,
    Y,
    probes,
    free: _Propagator,
    cutting: _Propagator | None,
    *,
    held: _HeldInputs,
    cutter: _CutStepper | None,
    foh: bool,
    progress: Callable[[str, int, int], None] | None,
) -> None:
    """:func:`._stepping._step_loop` in compiled code: fills ``Y`` and the logs of ``held`` and ``cutter``.

    With ``progress`` the kernel runs in 100 chunks, reporting between them.
    """
    if not numba_available():
        raise ModelError("engine: 'compiled' needs numba (pip install 'chatterlab[fast]'); or engine='numpy'")
    from chatterlab.simulation import _kernel

    n = U.shape[1]
    args = pack(x, U, Y, probes, free, cutting, held, cutter, foh)
    bounds = np.linspace(0, n, _CHUNKS + 1).astype(int) if progress is not None else np.array([0, n])
    for k_start, k_end in zip(bounds[:-1], bounds[1:]):
        if progress is not None:
            progress("time steps", int(k_start), n)
        stopped = _kernel.run(int(k_start), int(k_end), **args)
        if stopped >= 0:
            assert cutter is not None  # only the cut stops the loop
            y_n = float(args["probes_t"][:, Y.shape[0]] @ args["x"])
            _raise_breakdown(
                stopped * cutter.hs, "the tool's displacement along the cut normal", y_n, cutter.hs, cutter.cut
            )
