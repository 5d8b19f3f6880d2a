"""Benchmark: the Stribeck law with libm's exp/tanh against ``simulation._elementary`` (issue 17).

``F(v) = −(F_C + (F_S − F_C)·exp(−(v/v_St)²))·tanh(v/v_reg) − c_v·v`` over 50 001 velocities
of a sine (amplitude 0.024 m/s, ``v_St = v_reg = 1e-3 m/s``, ``F_C = 100 N``, ``F_S = 130 N``,
``c_v = 50 N·s/m``), summed in one numba loop: once with ``math.exp``/``math.tanh`` (calls into
libm), once with the inline functions.  Prints ns per evaluation (best of ``--repeat`` runs of
``--passes`` sweeps each; compile excluded), their ratio, and the largest difference of the
forces in ulps.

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
    n_eval = N_VELOCITIES * args.passes
    t_libm, _ = best_of(lambda: friction_libm(v, f_libm, args.passes), args.repeat)
    t_inline, _ = best_of(lambda: friction_inline(v, f_inline, args.passes), args.repeat)
    ns_libm, ns_inline = 1e9 * t_libm / n_eval, 1e9 * t_inline / n_eval
    ulps = ulp_distance(f_inline, f_libm)
    print(f"Stribeck law, {N_VELOCITIES} velocities × {args.passes} passes, best of {args.repeat}:")
    print(f"  math.exp/math.tanh (libm): {ns_libm:6.2f} ns per evaluation")
    print(f"  _elementary (inline):      {ns_inline:6.2f} ns per evaluation")
    print(f"  ratio libm/inline: {ns_libm / ns_inline:.2f}×")
    print(f"  forces: max {ulps.max()} ulp apart, {np.mean(ulps == 0):.1%} bit-equal")


if __name__ == "__main__":
    main()
