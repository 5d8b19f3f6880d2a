"""Benchmark: time simulation of a large coupled model driven by the paper's chirp (issue 6, item 5).

The model is driven at the tool by the swept sine of eq. 26, ``F = 50 N · sin(π · 400 Hz/s · t²)``,
0–1000 Hz over 2.5 s.  chatterlab's exact discretisation (FOH of the sampled force, ``dt = 20 µs``,
lifted blocks) against, in the same run, scipy's ``solve_ivp`` on the same first-order equations
with the force evaluated exactly.  Prints both times, their ratio, the real-time factor and the
largest difference of the tool displacements relative to their peak.  Targets: ≥ 100× solve_ivp,
≥ 20× faster than real time.

* ``--system random`` (default): a random but physical 100-DOF structure (SPD mass and
  stiffness, non-proportional damping; 200 states), against RK45 (rtol 1e-8);
* ``--system cross-slide``: the built-in cross slide with its U and W drives
  (``chatterlab.models.cross_slide``), against BDF with the exact Jacobian (rtol 1e-6) — an
  explicit solver cannot take it: its fastest roots (dovetail dampers) are near −4·10⁸ 1/s.

    .venv/bin/python benchmarks/simulate.py [--system random|cross-slide] [--dof 100] [--dt 2e-5]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from _bench import random_structure
from scipy.integrate import solve_ivp

from chatterlab.dynamics import modes
from chatterlab.simulation import chirp, simulate


def main() -> None:
    from threadpoolctl import threadpool_limits

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--system", choices=("random", "cross-slide"), default="random")
    parser.add_argument("--dof", type=int, default=100, help="DOFs of the random structure")
    parser.add_argument("--dt", type=float, default=2e-5, help="chatterlab's step, s")
    args = parser.parse_args()
    if args.system == "random":
        s = random_structure(args.dof, seed=2, viscous=20.0, rayleigh_beta=2e-5)
        solver = dict(method="RK45", rtol=1e-8, atol=1e-14)
    else:
        from chatterlab.models import cross_slide

        s = cross_slide().system()
        solver = dict(method="BDF", rtol=1e-6, atol=1e-15, jac=np.asarray(s.A))
    m = modes(s)
    force = chirp(50.0, 400.0, 2.5)
    duration = 2.5
    n_states = s.n_states if hasattr(s, "n_states") else 2 * s.n_dof
    print(
        f"{args.system}: {n_states} states, modes {m.freq_hz[0]:.1f}–{m.freq_hz[-1]:.0f} Hz, "
        f"least damping ζ = {m.zeta.min():.4f}; chirp 0–{force.end_frequency_hz:.0f} Hz over {duration} s"
    )

    # One BLAS thread for both: the comparison is of algorithms, not of threading.
    with threadpool_limits(limits=1):
        best = np.inf
        for _ in range(3):
            t0 = time.perf_counter()
            ours = simulate(s, duration_s=duration, dt_s=args.dt, inputs={"tool.u": force}, outputs=["tool.u"])
            best = min(best, time.perf_counter() - t0)

        ss = s.to_state_space() if hasattr(s, "to_state_space") else s
        A = np.asarray(ss.A)
        b = np.asarray(ss.B[:, ss.input_index(["tool.u"])[0]])
        c = np.asarray(ss.C[ss.output_index(["tool.u"])[0]])
        t0 = time.perf_counter()
        ref = solve_ivp(
            lambda t, x: A @ x + b * force(t), (0.0, duration), np.zeros(ss.n_states), t_eval=ours.t, **solver
        )
        t_ivp = time.perf_counter() - t0
    y_ref = c @ ref.y
    diff = np.max(np.abs(ours["tool.u"] - y_ref)) / np.max(np.abs(y_ref))
    print(
        f"chatterlab simulate ({ours.info['method']}, dt = {args.dt:g} s, {ours.t.size} samples): {best * 1e3:8.1f} ms"
    )
    print(f"scipy solve_ivp ({solver['method']}, {ref.nfev} evaluations):            {t_ivp * 1e3:8.1f} ms")
    print(f"ratio solve_ivp / chatterlab: {t_ivp / best:.0f}x (target >= 100x)")
    print(f"real-time factor: {duration / best:.0f}x faster than real time (target >= 20x)")
    print(f"largest difference of the tool displacement: {diff:.2e} of its peak")


if __name__ == "__main__":
    main()
