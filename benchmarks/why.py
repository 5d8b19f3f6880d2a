"""Benchmark: exact sensitivities of the cross slide's b_lim,min against finite differences of ``lobes`` (issue 14).

The exact path (``why.sensitivities``: one eigen-solution for the grid, a few solves per lobe
minimum, one product per parameter, two couplings per drive constant; best of 3) for *every* element
parameter of the built-in cross slide, with its feed drives coupled, against central differences
of ``process.lobes`` in the same run.  Two ``lobes`` runs per parameter over hundreds of parameters
would take many minutes, so the differences are run for ``--fd`` model-data values and their time
per parameter is scaled to the number of element parameters (printed as such).

The cross slide's two lowest lobe minima (248 Hz and 158 Hz) lie within 2e-6 of each other: the
global b_lim,min has a kink there, and a difference of it straddles the two branches.  The
differences therefore run ``lobes`` on the frequency band of the limiting mode (±10 %), which is
that branch's b_lim,min; the exact values are compared with them, for the same model-data values
(``paths=``), at a relative step of 1e-4.

    OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/why.py [--fd 4]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from _bench import best_of, single_blas_thread

from chatterlab.models import cross_slide
from chatterlab.process import lobes
from chatterlab.why import sensitivities

PATHS = (
    "tool_holder.bolt_stiffness.value",
    "ball_screw.U.lead.value",
    "tool_holder.mass.value",
    "seating.stiffness.value",
    "dovetail.U.delta.value",
    "drive.r_omega.value",
)
STEP = 1e-4


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fd", type=int, default=4, help="model-data values differenced with lobes (default 4)")
    args = parser.parse_args()
    paths = PATHS[: max(1, min(args.fd, len(PATHS)))]
    machine = cross_slide()

    sensitivities(machine)  # warm-up: imports, caches
    t_exact, exact = best_of(lambda: sensitivities(machine), 3)
    n = len(exact.parameters)
    print(
        f"exact: {n} element parameters in {t_exact:.3f} s (b_lim,min {1e3 * exact.b_lim_m:.4f} mm at "
        f"{exact.chatter_freq_hz:.2f} Hz; {len(exact.competing)} competing minimum within 2 %)"
    )

    by_path = sensitivities(machine, paths=paths)
    f0 = by_path.chatter_freq_hz
    band = np.linspace(0.9 * f0, 1.1 * f0, 801)

    def b_of(path: str, value: float) -> float:
        changed = machine.with_value(path, value)
        return lobes(changed.system(), changed.cut, speed_rpm=(300.0, 3000.0), n_speeds=200, freq_hz=band).b_lim_min_m

    worst = 0.0
    t0 = time.perf_counter()
    for path in paths:
        x = by_path.get(path).value
        fd = np.log(b_of(path, x * (1 + STEP)) / b_of(path, x * (1 - STEP))) / np.log((1 + STEP) / (1 - STEP))
        e = by_path.get(path).d_ln_b_d_ln_p
        diff = abs(e - fd) / max(abs(fd), 1e-3)
        worst = max(worst, diff)
        print(f"  {path:<36s} exact {e:+.6f}  lobes FD {fd:+.6f}  rel. diff {diff:.1e}")
    t_fd = (time.perf_counter() - t0) / len(paths)
    print(f"finite differences of lobes: {t_fd:.2f} s per parameter -> {t_fd * n:.0f} s for the {n} parameters")
    print(f"ratio (FD of lobes / exact, all parameters): {t_fd * n / t_exact:.0f}x")
    print(f"largest relative difference, exact vs FD of lobes: {worst:.1e}")
    delta = sum(p.d_ln_b_d_ln_p for p in exact.parameters if p.element == "U_dovetail" and p.kind == "damping")
    if "dovetail.U.delta.value" in paths:
        print(
            f"U dovetail: sum over its dampers {delta:+.6f} = d ln b/d ln δ_U {by_path.get('dovetail.U.delta.value').d_ln_b_d_ln_p:+.6f}"
        )
    print("top 5:")
    for p in exact.parameters[:5]:
        print(f"  {p.name:<28s} {p.d_ln_b_d_ln_p:+.4f}  ({p.value:.5g} {p.unit}, {p.method})")


if __name__ == "__main__":
    single_blas_thread(main)
