"""Benchmark: tool FRF of a ≥ 200-DOF structure coupled with two Table IV feed drives (issue 4, item 8).

The structure: a random, physical 200-DOF frame (SPD mass and stiffness, non-proportional damping)
carrying two feed axes U and W, each a motor rotor with a ball-screw nut spring to its slide; the
tool point sees both slides and the frame.  ``chatterlab.drive.couple`` closes both cascades
(current, speed, position); then, at 10,000 frequencies, chatterlab's ``frf`` against python-control's
``frequency_response`` of the same state space, in the same run.  Prints both times, the ratio
(target ≥ 300×) and the largest relative difference (target ≤ 1e-8).

    .venv/bin/python benchmarks/coupled_frf.py [--frame-dof 200] [--freqs 10000]
"""

from __future__ import annotations

import argparse

import numpy as np
from _bench import best_of, random_matrices, single_blas_thread

from chatterlab.drive import PMSM, Cascade, FeedDrive, couple, to_control
from chatterlab.dynamics import Point, Structure, frf, modes

LEAD_M = 0.005
K_NUT = 4.0e8  # N/m
K_GUIDE = 2.0e8  # N/m, slide to frame


def structure(frame_dof: int, seed: int = 4) -> Structure:
    """Frame (random SPD) + two axes: DOFs ``U.rotor.rz, U.slide, W.rotor.rz, W.slide, f1 … fn``."""
    n = frame_dof + 4
    M = np.zeros((n, n))
    K = np.zeros((n, n))
    D = np.zeros((n, n))
    M[4:, 4:], D[4:, 4:], K[4:, 4:] = random_matrices(frame_dof, seed=seed, mass=50.0, stiffness=5e8, viscous=2e3)
    a = LEAD_M / (2 * np.pi)
    for rotor, slide, frame in ((0, 1, 4), (2, 3, 5)):
        M[rotor, rotor] = 1.2e-3
        M[slide, slide] = 40.0
        nut = np.zeros(n)
        nut[[rotor, slide]] = [-a, 1.0]
        K += K_NUT * np.outer(nut, nut)
        D += 2.5e-6 * K_NUT * np.outer(nut, nut)
        guide = np.zeros(n)
        guide[[slide, frame]] = [1.0, -1.0]
        K += K_GUIDE * np.outer(guide, guide)
        D += 5e3 * np.outer(guide, guide)
    tool = np.zeros((2, n))
    tool[0, [1, 6]] = 1.0  # u: U slide + frame deflection
    tool[1, [3, 7]] = 1.0  # w: W slide + frame deflection
    dofs = ("U.rotor.rz", "U.slide", "W.rotor.rz", "W.slide") + tuple(f"f{i + 1}" for i in range(frame_dof))
    return Structure(M, D, K, dofs, {"tool": Point("tool", ("u", "w"), tool)})


def drives() -> tuple[FeedDrive, ...]:
    return tuple(
        FeedDrive(name, PMSM.paper_table_iv(), Cascade.paper_table_iv(), f"{name}.rotor.rz", f"tool.{axis}", LEAD_M)
        for name, axis in (("U", "u"), ("W", "w"))
    )


def main() -> None:
    single_blas_thread(_run)


def _run() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frame-dof", type=int, default=200)
    parser.add_argument("--freqs", type=int, default=10_000)
    args = parser.parse_args()

    s = structure(args.frame_dof)
    outputs, inputs = ["tool.u", "tool.w"], ["tool.u", "tool.w"]
    coupled = couple(s, drives(), inputs=inputs, outputs=outputs)
    f = np.linspace(0.0, 2000.0, args.freqs)
    m = modes(coupled)
    print(f"structure: {s.n_dof} DOF + 2 Table IV drives -> {coupled.n_states} states; closed loop stable: {m.stable}")
    print(f"{args.freqs} frequencies 0-2000 Hz, {len(outputs)} outputs x {len(inputs)} inputs")

    t_ours, ours = best_of(lambda: frf(coupled, f, outputs=outputs, inputs=inputs), 3)
    import control

    sys_c = to_control(coupled)
    omega = 2 * np.pi * f
    t_ctrl, resp = best_of(lambda: control.frequency_response(sys_c, omega, squeeze=False), 1)
    ref = np.asarray(resp.complex)
    scale = np.max(np.abs(ref))
    err = np.max(np.abs(ours.values - ref) / np.maximum(np.abs(ref), 1e-12 * scale))
    print(f"chatterlab frf (modal)      : {t_ours * 1e3:9.1f} ms")
    print(f"python-control freq.response: {t_ctrl * 1e3:9.1f} ms   ratio {t_ctrl / t_ours:7.1f}x  (target >= 300x)")
    print(f"largest relative difference : {err:.2e}  (target <= 1e-8)")


if __name__ == "__main__":
    main()
