"""Benchmark: exact milling stability (issue 13, item 8).

1. The critical-depth curve of the 1-DOF benchmark of Insperger & Stépán (2004) — 922 Hz, ζ = 0.011,
   m = 0.03993 kg along y, K_t = 6·10⁸ N/m², K_n = 2·10⁸ N/m², 2 teeth, a_e/D = 0.05 down-milling —
   on 200 speeds 5,000–25,000 rpm, converged to 0.5 % (``milling_stability``, both methods), against
   the method as published, written out below: a straightforward batched-numpy first-order
   semi-discretisation with k = 40 intervals per tooth period on the full state
   (x, ẋ, y_{i−1} … y_{i−k}), the period map as a product of dense (k+2)² matrices for a 100-point
   depth grid at once, the limit where ρ crosses 1 on the grid (linear interpolation).  The baseline
   is timed on every ``--baseline-every``-th speed and scaled to all 200 (its cost per speed is
   constant); the ratio and the largest deviation of the baseline curve from the converged one are
   printed.
2. The 2-DOF version (the same mode along x and along y) on 400 speeds with the spectral method;
   target under 2 s on one core.

    OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/milling.py [--baseline-every 10]
"""

from __future__ import annotations

import argparse
import math
import time
from collections.abc import Callable

import numpy as np
from _bench import single_blas_thread
from scipy import linalg

from chatterlab.dynamics import Structure
from chatterlab.process.milling import MillingCut, MillingTool, milling_stability

FREQ_HZ, ZETA, MASS_KG = 922.0, 0.011, 0.03993
KT, KN = 6e8, 2e8
SPEEDS_1DOF = np.linspace(5000.0, 25000.0, 200)
SPEEDS_2DOF = np.linspace(5000.0, 25000.0, 400)
DEPTH_GRID_M = np.linspace(0.0, 25e-3, 101)[1:]  # 100 depths up to 25 mm, above the highest limit (21 mm)
BASELINE_INTERVALS = 40


def best_cpu(fn: Callable[[], object], repeat: int) -> tuple[float, float, object]:
    """The shortest CPU time (s, this process) and wall time (s) of ``repeat`` calls, and the result.

    The CPU time is the measure on a shared machine: there the wall time counts the other processes' turns.
    """
    cpu, wall, out = math.inf, math.inf, None
    for _ in range(repeat):
        c0, w0 = time.process_time(), time.perf_counter()
        out = fn()
        cpu, wall = min(cpu, time.process_time() - c0), min(wall, time.perf_counter() - w0)
    return cpu, wall, out


def benchmark_cut() -> MillingCut:
    return MillingCut(MillingTool(2, 0.02), KT, KN, 0.05 * 0.02, "down")


def one_dof() -> Structure:
    return Structure.from_modal([FREQ_HZ], [ZETA], m=[MASS_KG], directions=("x", "y"), mode_directions=[[0, 1]])


def two_dof() -> Structure:
    return Structure.from_modal(
        [FREQ_HZ, FREQ_HZ], [ZETA, ZETA], m=[MASS_KG, MASS_KG], directions=("x", "y"), mode_directions=[[1, 0], [0, 1]]
    )


def published_sdm(speed_rpm: float, cut: MillingCut, depths: np.ndarray, k: int = BASELINE_INTERVALS) -> float:
    """Limit depth at one speed by first-order SDM (Insperger & Stépán 2004) on a depth grid, m."""
    omega_n = 2 * math.pi * FREQ_HZ
    a = np.array([[0.0, 1.0], [-(omega_n**2), -2 * ZETA * omega_n]])
    spindle = speed_rpm * 2 * math.pi / 60
    period = 2 * math.pi / cut.tool.teeth / spindle
    h = period / k
    # h_i: exact average of H_yy over each interval (the teeth summed)
    edges = np.linspace(0.0, 2 * math.pi / cut.tool.teeth, k + 1)
    ints = cut.integrated_matrix(edges[:-1, None] + cut.tool.tooth_angles, edges[1:, None] + cut.tool.tooth_angles)
    h_yy = ints[..., 1, 1].sum(axis=1) / (edges[1] - edges[0])
    dim = k + 2
    phi = np.broadcast_to(np.eye(dim), (depths.size, dim, dim)).copy()
    for i in range(k):
        coef = depths * h_yy[i] / MASS_KG  # force per displacement / mass, 1/s²
        aug = np.zeros((depths.size, 6, 6))
        aug[:, :2, :2] = a
        aug[:, 1, 0] += coef
        aug[:, :2, 2:4] = np.eye(2)
        aug[:, 2:4, 4:6] = np.eye(2)
        big = linalg.expm(aug * h)
        p, g0, g1 = big[:, :2, :2], big[:, :2, 2:4], big[:, :2, 4:6] / h
        bd = np.zeros((depths.size, 2))
        bd[:, 1] = -coef  # the delayed term −coef·y(t − τ) in the velocity equation
        step = np.zeros((depths.size, dim, dim))
        step[:, :2, :2] = p
        step[:, :2, dim - 2] = np.einsum("cij,cj->ci", g1, bd)  # y_{i−k+1}
        step[:, :2, dim - 1] = np.einsum("cij,cj->ci", g0 - g1, bd)  # y_{i−k}
        step[:, 2, 0] = 1.0
        step[:, 3:, 2:-1] = np.eye(k - 1)
        phi = step @ phi
    rho = np.max(np.abs(np.linalg.eigvals(phi)), axis=-1)
    unstable = np.flatnonzero(rho >= 1.0)
    if unstable.size == 0:
        return math.inf
    j = unstable[0]
    if j == 0:
        return float(depths[0])
    r0, r1 = rho[j - 1], rho[j]
    return float(depths[j - 1] + (1.0 - r0) / (r1 - r0) * (depths[j] - depths[j - 1]))


def run(baseline_every: int) -> None:
    cut = benchmark_cut()
    model = one_dof()
    print("1-DOF benchmark (Insperger & Stépán 2004), 200 speeds 5000-25000 rpm, a_e/D = 0.05 down-milling")
    results = {}
    for method in ("sdm", "spectral"):
        t, wall, r = best_cpu(lambda m=method: milling_stability(model, cut, SPEEDS_1DOF, point="tool", method=m), 2)
        results[method] = (t, r)
        flips = sum(b == "flip" for b in r.bifurcation)
        print(
            f"  milling_stability {method:8s}: {t:7.3f} s CPU ({wall:.3f} s wall)   largest estimated error "
            f"{100 * np.max(r.estimated_error):.2f} %"
            f"   min {1e3 * r.b_lim_min_m:.4f} mm at {r.speed_rpm_at_min:.0f} rpm, {flips} flip speeds"
        )
    ref = results["spectral"][1].b_lim_m
    sdm = results["sdm"][1].b_lim_m
    print(f"  sdm vs spectral: largest relative difference {100 * np.max(np.abs(sdm / ref - 1)):.3f} %")
    subset = np.arange(0, SPEEDS_1DOF.size, baseline_every)
    t_base, wall_base, base = best_cpu(
        lambda: np.array([published_sdm(s, cut, DEPTH_GRID_M) for s in SPEEDS_1DOF[subset]]), 1
    )
    t_base_all = t_base * SPEEDS_1DOF.size / subset.size
    dev = np.abs(base / ref[subset] - 1)
    print(
        f"  baseline (published SDM, k = {BASELINE_INTERVALS}, 100 depths): {t_base:.3f} s CPU ({wall_base:.3f} s wall)"
        f" on {subset.size} speeds -> {t_base_all:.2f} s CPU for 200; deviation from the converged curve up to "
        f"{100 * np.max(dev):.1f} %"
    )
    for method in ("sdm", "spectral"):
        print(f"  speed-up {method:8s}: {t_base_all / results[method][0]:6.1f}x CPU time (target >= 20x)")
    print("2-DOF (the same mode along x and y), 400 speeds, spectral elements")
    model2 = two_dof()
    t2, wall2, r2 = best_cpu(lambda: milling_stability(model2, cut, SPEEDS_2DOF, point="tool", method="spectral"), 2)
    flips = sum(b == "flip" for b in r2.bifurcation)
    print(
        f"  milling_stability spectral: {t2:.3f} s CPU ({wall2:.3f} s wall; target < 2 s)   min {1e3 * r2.b_lim_min_m:.4f} mm at "
        f"{r2.speed_rpm_at_min:.0f} rpm, {flips} flip speeds, largest estimated error {100 * np.max(r2.estimated_error):.2f} %"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline-every", type=int, default=10, help="time the baseline on every n-th speed")
    args = parser.parse_args()
    single_blas_thread(lambda: run(args.baseline_every))


if __name__ == "__main__":
    main()
