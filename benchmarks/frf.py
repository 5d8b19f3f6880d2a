"""Benchmark: FRF of a 200-DOF structure with non-proportional damping (issue 2, item 9).

10,000 frequencies, one input, three outputs.  chatterlab's modal path against, in the same run,
(a) a batched direct solve of (K − ω²M + jωD) X = Pᵀ and (b) python-control's
``frequency_response`` of the same state space.  Prints times, ratios and the largest relative
difference.  Targets: ≥ 50× the direct solve, ≥ 300× python-control, same answer to 1e-8.

    .venv/bin/python benchmarks/frf.py [--dof 200] [--freqs 10000]
"""

from __future__ import annotations

import argparse

import numpy as np
from _bench import best_of, random_structure, single_blas_thread

from chatterlab.dynamics import frf


def main() -> None:
    single_blas_thread(_run)


def _run() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dof", type=int, default=200)
    parser.add_argument("--freqs", type=int, default=10_000)
    args = parser.parse_args()

    s = random_structure(args.dof, seed=1, heavy_dampers=((0, 3e5), (10, 1e5)))
    f = np.linspace(0.0, 2000.0, args.freqs)
    outputs, inputs = ["tool.u", "tool.v", "tool.w"], ["tool.u"]

    t_ours, ours = best_of(lambda: frf(s, f, outputs=outputs, inputs=inputs), 3)
    t_direct, direct = best_of(lambda: frf(s, f, outputs=outputs, inputs=inputs, method="direct"), 1)
    ref = direct.values
    scale = np.max(np.abs(ref))
    err_direct = np.max(np.abs(ours.values - ref) / np.maximum(np.abs(ref), 1e-12 * scale))
    print(f"structure: {args.dof} DOF, non-proportional damping; {args.freqs} frequencies, 1 input, 3 outputs")
    print(f"chatterlab modal   : {t_ours * 1e3:9.1f} ms")
    print(f"batched direct     : {t_direct * 1e3:9.1f} ms   ratio {t_direct / t_ours:7.1f}x  (target >= 50x)")
    print(f"  largest relative difference to direct: {err_direct:.2e}  (target <= 1e-8)")

    try:
        import control
    except ImportError:
        print("python-control not installed: pip install 'chatterlab[control]'")
        return
    ss = s.to_state_space(inputs=inputs, outputs=outputs)
    sys_c = control.ss(ss.A, ss.B, ss.C, ss.D)
    omega = 2 * np.pi * f

    def with_control():
        return control.frequency_response(sys_c, omega)

    t_ctrl, resp = best_of(with_control, 1)
    h_ctrl = np.asarray(resp.complex).reshape(len(outputs), len(inputs), -1)
    err_ctrl = np.max(np.abs(ours.values - h_ctrl) / np.maximum(np.abs(h_ctrl), 1e-12 * scale))
    print(f"python-control     : {t_ctrl * 1e3:9.1f} ms   ratio {t_ctrl / t_ours:7.1f}x  (target >= 300x)")
    print(f"  largest relative difference to python-control: {err_ctrl:.2e}")


if __name__ == "__main__":
    main()
