"""Benchmark: the Stribeck law with libm's exp/tanh against ``simulation._elementary`` (issue 17).

``F(v) = −(F_C + (F_S − F_C)·exp(−(v/v_St)²))·tanh(v/v_reg) − c_v·v`` over 50 001 velocities
of a sine (amplitude 0.024 m/s, ``v_St = v_reg = 1e-3 m/s``, ``F_C = 100 N``, ``F_S = 130 N``,
``c_v = 50 N·s/m``), summed in one numba loop: once with ``math.exp``/``math.tanh`` (calls into
libm), once with the inline functions.  Each twice: with independent evaluations (throughput: the
CPU overlaps them) and chained, each velocity waiting on the previous force (latency: as in the
step loop, where the force moves the next state).  Prints ns per evaluation (best of ``--repeat``
runs of ``--passes`` sweeps each; compile excluded), their ratios, and the largest difference of
the forces in ulps.

    .venv/bin/python benchmarks/elementary.py [--repeat 7] [--passes 20]
"""

from __future__ import annotations

import argparse
import math

import numpy as np
from _bench import best_of
from numba import njit

from chatterlab.simulation import _elementary

F_C, F_S, V_ST, V_REG, C_V = 100.0, 130.0, 1e-3, 1e-3, 50.0
N_VELOCITIES = 50_001
AMPLITUDE_M_S = 0.024


@njit(cache=False)
def friction_libm(v, force, passes):
    total = 0.0
    for _ in range(passes):
        for i in range(v.size):
            f = -(F_C + (F_S - F_C) * math.exp(-((v[i] / V_ST) ** 2))) * math.tanh(v[i] / V_REG) - C_V * v[i]
            force[i] = f
            total += f
    return total


@njit(cache=False)  # a cache would not see a change of _elementary (inlined)
def friction_inline(v, force, passes):
    total = 0.0
    for _ in range(passes):
        for i in range(v.size):
            f = (
                -(F_C + (F_S - F_C) * _elementary.exp(-((v[i] / V_ST) ** 2))) * _elementary.tanh(v[i] / V_REG)
                - C_V * v[i]
            )
            force[i] = f
            total += f
    return total


@njit(cache=False)
def chained_libm(v, passes):
    f = 0.0
    for _ in range(passes):
        for i in range(v.size):
            vel = v[i] + 1e-30 * f  # waits on the previous force (and moves v by less than an ulp)
            f = -(F_C + (F_S - F_C) * math.exp(-((vel / V_ST) ** 2))) * math.tanh(vel / V_REG) - C_V * vel
    return f


@njit(cache=False)
def chained_inline(v, passes):
    f = 0.0
    for _ in range(passes):
        for i in range(v.size):
            vel = v[i] + 1e-30 * f
            f = -(F_C + (F_S - F_C) * _elementary.exp(-((vel / V_ST) ** 2))) * _elementary.tanh(vel / V_REG) - C_V * vel
    return f


def ulp_distance(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Number of floats between ``a`` and ``b`` elementwise."""

    def ordered(x: np.ndarray) -> np.ndarray:
        bits = x.view(np.int64)
        return np.where(bits < 0, np.int64(-(2**63)) - bits, bits)

    return np.abs(ordered(a) - ordered(b))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=7, help="timed runs, the best is printed")
    parser.add_argument("--passes", type=int, default=20, help="sweeps over the velocities per run")
    args = parser.parse_args()
    v = AMPLITUDE_M_S * np.sin(np.linspace(0.0, 2.0 * np.pi, N_VELOCITIES))
    f_libm, f_inline = np.empty_like(v), np.empty_like(v)
    friction_libm(v, f_libm, 1)  # compile (or load the cache)
    friction_inline(v, f_inline, 1)
    chained_libm(v, 1)
    chained_inline(v, 1)
    n_eval = N_VELOCITIES * args.passes
    t_libm, _ = best_of(lambda: friction_libm(v, f_libm, args.passes), args.repeat)
    t_inline, _ = best_of(lambda: friction_inline(v, f_inline, args.passes), args.repeat)
    t_chained_libm, _ = best_of(lambda: chained_libm(v, args.passes), args.repeat)
    t_chained_inline, _ = best_of(lambda: chained_inline(v, args.passes), args.repeat)
    ns_libm, ns_inline = 1e9 * t_libm / n_eval, 1e9 * t_inline / n_eval
    ns_chained_libm, ns_chained_inline = 1e9 * t_chained_libm / n_eval, 1e9 * t_chained_inline / n_eval
    ulps = ulp_distance(f_inline, f_libm)
    print(f"Stribeck law, {N_VELOCITIES} velocities × {args.passes} passes, best of {args.repeat}:")
    print("                             independent   chained (ns per evaluation)")
    print(f"  math.exp/math.tanh (libm): {ns_libm:8.2f} {ns_chained_libm:12.2f}")
    print(f"  _elementary (inline):      {ns_inline:8.2f} {ns_chained_inline:12.2f}")
    print(f"  ratio libm/inline:         {ns_libm / ns_inline:7.2f}× {ns_chained_libm / ns_chained_inline:11.2f}×")
    print(f"  forces: max {ulps.max()} ulp apart, {np.mean(ulps == 0):.1%} bit-equal")


if __name__ == "__main__":
    main()
