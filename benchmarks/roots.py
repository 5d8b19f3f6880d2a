"""Benchmark: exact delay-equation roots of a 20-mode system at 500…20,000 rpm (issue 16, items 3–4).

A random 20-DOF structure (20 modes, 80–750 Hz, non-proportional damping) cut at its lobe envelope
(the rightmost root on the imaginary axis), at each speed:

* **baseline** — a plain Chebyshev collocation written below: the output-history generator of the
  rank-one delay (``process.output_history_generator``, n + M rows; the n(M+1) generator of the
  literature is far slower still), M = ⌈|λ_max|·T⌉ from the fastest pole of the system, doubled
  until the rightmost roots at M and 2M agree to 1e-8 — the roots of the last collocation;
* **before** — ``characteristic_roots(method="full")``: the package's collocation with node doubling
  and Newton polishing, as it was;
* **now** — ``characteristic_roots()`` (``method="auto"``): Newton from the phase-condition starts,
  certified by the winding count.

Prints the times, the ratio baseline/now and the largest relative difference of the rightmost
roots.  Then the lobe envelope followed over 500–3000 and 5000–20,000 rpm by
``characteristic_roots_along`` (continuation) against the baseline on a subsample of the speeds.

    .venv/bin/python benchmarks/roots.py [--modes 20] [--path-speeds 200] [--repeat 3]
"""

from __future__ import annotations

import argparse
import math
import time
from functools import partial

import numpy as np
from _bench import random_structure, single_blas_thread

from chatterlab.process import (
    OrthogonalCut,
    characteristic_roots,
    characteristic_roots_along,
    lobes,
    output_history_generator,
)

SPEEDS_RPM = (500.0, 750.0, 1000.0, 1500.0, 2000.0, 3000.0, 5000.0, 10000.0, 20000.0)
N_ROOTS = 6
CUT = OrthogonalCut.from_beta(1e9, 22.5, normal="u", tangent="v", directions=("u", "v", "w"))


def plain_collocation(structure, cut: OrthogonalCut, speed_rpm: float, width_m: float) -> tuple[np.ndarray, int]:
    """The N_ROOTS rightmost roots (Im ≥ 0) by collocation alone, and the final M."""
    channels = cut.channels("tool")
    ss = structure.to_state_space(inputs=channels, outputs=channels)
    b, c = ss.B @ cut.force, cut.factor * (cut.normal @ ss.C)
    k, T = cut.c0 * width_m, 60.0 / speed_rpm
    A0 = ss.A - k * np.outer(b, c)
    m = math.ceil(float(np.max(np.abs(np.linalg.eigvals(ss.A)))) * T)

    def rightmost(nodes: int) -> np.ndarray:
        lam = np.linalg.eigvals(output_history_generator(A0, k * b, c, T, nodes))
        lam = lam[lam.imag >= 0]
        return lam[np.argsort(-lam.real)][:N_ROOTS]

    coarse = rightmost(m)
    while True:
        m *= 2
        fine = rightmost(m)
        if all(np.min(np.abs(coarse - z)) <= 1e-8 * abs(z) for z in fine):
            return fine, m
        coarse = fine


def cpu_best_of(fn, repeat: int):
    """The shortest CPU time of this process over ``repeat`` calls, s, and the last result.

    CPU time, not wall time: on the shared machine other sessions' load would otherwise dominate
    (every solver here runs on one BLAS thread, so CPU time is the time on an idle core).
    """
    best, out = math.inf, None
    for _ in range(repeat):
        t0 = time.process_time()
        out = fn()
        best = min(best, time.process_time() - t0)
    return best, out


def largest_difference(a: np.ndarray, b: np.ndarray) -> float:
    """Largest |a_i − nearest b| / |a_i|."""
    return max(float(np.min(np.abs(b - z)) / abs(z)) for z in a)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--modes", type=int, default=20, help="DOFs (= modes) of the random structure")
    parser.add_argument("--path-speeds", type=int, default=200, help="speeds of each followed stretch of the lobe")
    parser.add_argument("--repeat", type=int, default=3, help="timings: best of this many runs")
    args = parser.parse_args()
    structure = random_structure(args.modes, seed=3)
    diagram = lobes(structure, CUT, speed_rpm=(400.0, 25000.0), n_speeds=400)
    print(f"{args.modes}-mode structure, rightmost {N_ROOTS} roots at the lobe envelope b_env(speed)")
    print(
        f"{'speed rpm':>9} {'b_env mm':>8} {'M':>5} {'baseline s':>10} {'before s':>9} {'now s':>8} "
        f"{'ratio':>6} {'vs before':>9} {'how':>7} {'max |Δλ|/|λ|':>12}"
    )
    for speed in SPEEDS_RPM:
        width = float(diagram.envelope_at(speed))
        repeat = 1 if speed < 1000 else args.repeat
        t_base, (base, m) = cpu_best_of(partial(plain_collocation, structure, CUT, speed, width), repeat)
        roots_at = partial(characteristic_roots, structure, CUT, speed_rpm=speed, width_m=width)
        t_before, before = cpu_best_of(partial(roots_at, method="full"), repeat)
        t_now, now = cpu_best_of(roots_at, args.repeat)
        diff = max(largest_difference(now.roots, base), largest_difference(now.roots, before.roots))
        print(
            f"{speed:9.0f} {1e3 * width:8.4f} {m:5d} {t_base:10.4f} {t_before:9.4f} {t_now:8.4f} "
            f"{t_base / t_now:6.1f} {t_before / t_now:9.1f} {now.method:>7} {diff:12.1e}"
        )

    print()
    for low, high in ((500.0, 3000.0), (5000.0, 20000.0)):
        follow_a_lobe(structure, diagram, np.linspace(low, high, args.path_speeds))


def follow_a_lobe(structure, diagram, path: np.ndarray) -> None:
    """``characteristic_roots_along`` at b_env over ``path`` (rpm) against the baseline at 10 of its speeds."""
    widths = diagram.envelope_at(path)
    t0 = time.process_time()
    followed = characteristic_roots_along(structure, CUT, speed_rpm=path, width_m=widths)
    t_path = time.process_time() - t0
    continued = sum(r.method == "continued" for r in followed)
    sample = np.arange(0, path.size, max(1, path.size // 10))
    t0 = time.process_time()
    diff = 0.0
    for i in sample:
        base, _ = plain_collocation(structure, CUT, float(path[i]), float(widths[i]))
        diff = max(diff, largest_difference(followed[i].roots, base))
    t_base = (time.process_time() - t0) / sample.size
    print(
        f"lobe followed over {path.size} speeds {path[0]:.0f}-{path[-1]:.0f} rpm: {t_path:.3f} s, "
        f"{1e3 * t_path / path.size:.2f} ms per speed ({continued} continued); baseline {1e3 * t_base:.1f} ms per "
        f"speed (mean of {sample.size}); ratio {t_base * path.size / t_path:.1f}; max |Δλ|/|λ| {diff:.1e}"
    )


if __name__ == "__main__":
    single_blas_thread(main)
