"""Benchmark: ZOA milling lobes on a 10,000-point measured 2×2 tool-tip FRF (issue 13, item 8: < 50 ms).

A two-mode tool tip with cross terms and 1 % complex noise, cut by a 3-tooth end mill at a/D = 0.3:
:func:`chatterlab.process.milling.zoa_lobes` (closed-form 2×2 eigenvalues for the whole grid, the
turning envelope) against, in the same run, the textbook loop written below (``np.linalg.eigvals``
per frequency, the limit and the speed of every lobe per eigenvalue in Python), on the same speed
grid.  Prints both times (and the ZOA stage alone: eigenvalues, depths and speeds of every lobe,
before the envelope), the ratio and the relative difference of the two minimum depths.

    .venv/bin/python benchmarks/milling_zoa.py [--freqs 10000] [--speeds 2000]
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np
from _bench import best_of, single_blas_thread

from chatterlab.dynamics import FRF
from chatterlab.process.milling import MillingCut, MillingTool, zoa_lobes
from chatterlab.process.milling._frequency import tool_tip
from chatterlab.process.milling.zoa import zoa_curves

MODES_HZ, ZETA, K = np.array([520.0, 690.0]), np.array([0.025, 0.03]), np.array([1.2e7, 1.8e7])
DIRECTIONS = np.array([[1.0, 0.25], [-0.2, 1.0]])  # mode shapes in (x, y): cross terms
CUT = MillingCut(MillingTool(3, 0.02), kt=6e8, kr=2e8, radial_depth=0.006, mode="down")
SPEEDS = (4000.0, 30000.0)


def measured(n_freq: int, seed: int = 3) -> FRF:
    f = np.linspace(1.0, 2000.0, n_freq)
    r = f[:, None] / MODES_HZ
    modal = 1.0 / (K * (1 - r**2 + 2j * ZETA * r))  # (n, modes)
    u = DIRECTIONS / np.linalg.norm(DIRECTIONS, axis=1, keepdims=True)
    g = np.einsum("nm,mi,mj->ijn", modal, u, u)
    rng = np.random.default_rng(seed)
    g = g * (1 + 0.01 * (rng.normal(size=g.shape) + 1j * rng.normal(size=g.shape)) / math.sqrt(2))
    return FRF(f, g, "receptance", ("x", "y"), ("x", "y"))


def textbook(frf: FRF, n_speeds: int) -> float:
    """The loop as usually written: eigenvalues per frequency, a_lim and the speeds per eigenvalue and lobe."""
    a0 = CUT.mean_directional_matrix()
    teeth = CUT.tool.teeth
    points = []  # (speed, depth)
    for i, f in enumerate(frf.freq_hz):
        for mu in np.linalg.eigvals(a0 @ frf.values[:, :, i]):
            if mu.real <= 0:
                continue
            depth = 1 / (2 * mu.real)
            eps = (math.pi + 2 * math.atan2(mu.imag, mu.real)) % (2 * math.pi)
            k = 0
            while True:
                speed = 60 * f / (teeth * (k + eps / (2 * math.pi)))
                if speed < SPEEDS[0]:
                    break
                if speed <= SPEEDS[1]:
                    points.append((speed, depth))
                k += 1
    grid = np.linspace(*SPEEDS, n_speeds)
    table = np.array(points)
    # the envelope as the lowest point in each speed bin (what such loops plot)
    bins = np.clip(np.searchsorted(grid, table[:, 0]), 0, n_speeds - 1)
    env = np.full(n_speeds, np.inf)
    np.minimum.at(env, bins, table[:, 1])
    return float(np.min(table[:, 1]))


def _best_cpu(fn, repeat: int) -> float:
    """The shortest CPU time of ``repeat`` calls, s."""
    best = math.inf
    for _ in range(repeat):
        t0 = time.process_time()
        fn()
        best = min(best, time.process_time() - t0)
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--freqs", type=int, default=10_000)
    parser.add_argument("--speeds", type=int, default=2000)
    args = parser.parse_args()
    frf = measured(args.freqs)

    def run() -> None:
        ours, diagram = best_of(lambda: zoa_lobes(frf, CUT, speed_rpm=SPEEDS, n_speeds=args.speeds, point=None), 7)
        cpu = _best_cpu(lambda: zoa_lobes(frf, CUT, speed_rpm=SPEEDS, n_speeds=args.speeds, point=None), 7)
        stage, _ = best_of(lambda: zoa_curves(tool_tip(frf, CUT, point=None, freq_hz=None), CUT, SPEEDS[0], None), 7)
        base, minimum = best_of(lambda: textbook(frf, args.speeds), 1)
        print(f"ZOA lobes, {args.freqs} frequencies x {args.speeds} speeds, {len(diagram.lobes)} lobe branches")
        print(
            f"  chatterlab.process.milling.zoa_lobes: {ours * 1e3:8.1f} ms  (a_lim,min {diagram.b_lim_min_m * 1e3:.4f} mm)"
        )
        print(f"    CPU time {cpu * 1e3:.1f} ms (the machine is shared: wall times vary with its load)")
        print(f"    of which the ZOA stage (eigenvalues, a_lim, speeds of every lobe): {stage * 1e3:.1f} ms")
        print(f"  textbook loop (eigvals per frequency): {base * 1e3:8.1f} ms  (a_lim,min {minimum * 1e3:.4f} mm)")
        print(f"  ratio {base / ours:.1f}x; minimum depths differ by {abs(diagram.b_lim_min_m / minimum - 1):.2e}")

    single_blas_thread(run)


if __name__ == "__main__":
    main()
