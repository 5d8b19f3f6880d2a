"""Benchmark: FRF of a 200-DOF structure with non-proportional damping (issue 2, item 9).

10,000 frequencies, one input, three outputs.  chatterlab's modal path against, in the same run,
(a) a batched direct solve of (K − ω²M + jωD) X = Pᵀ and (b) python-control's
``frequency_response`` of the same state space.  Prints times, ratios and the largest relative
difference.  Targets: ≥ 50× the direct solve, ≥ 300× python-control, same answer to 1e-8.

    .venv/bin/python benchmarks/frf.py [--dof 200] [--freqs 10000]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from chatterlab.dynamics import Point, Structure, frf


def structure(n_dof: int, seed: int = 1) -> Structure:
    """A random but physical structure: SPD M and K, non-proportional D with two heavy dampers."""
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(n_dof, n_dof))
    M = A @ A.T / n_dof + np.eye(n_dof)
    B = rng.normal(size=(n_dof, n_dof))
    K = 1e7 * (B @ B.T / n_dof + 0.05 * np.eye(n_dof))
    C = rng.normal(size=(n_dof, n_dof))
    D = 40.0 * (C @ C.T / n_dof)
    D[0, 0] += 3e5
    D[10, 10] += 1e5
    P = np.zeros((3, n_dof))
    P[0, 1] = P[1, 2] = P[2, 3] = 1.0
    return Structure(M, D, K, points={"tool": Point("tool", ("u", "v", "w"), P)})


def best_of(fn, repeat: int) -> tuple[float, object]:
    best, out = np.inf, None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def main() -> None:
    # One BLAS thread for every method: timings on a shared 2-core machine are otherwise dominated
    # by thread oversubscription, and the comparison is of algorithms, not of threading.
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1):
        _run()


def _run() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dof", type=int, default=200)
    parser.add_argument("--freqs", type=int, default=10_000)
    args = parser.parse_args()

    s = structure(args.dof)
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
