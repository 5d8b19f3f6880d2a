"""Choosing a variable pitch that raises the milling limit at a target speed (exact method).

A 4-tooth end mill, D = 20 mm, half immersion down-milling (a_e = 10 mm), K_t = 600 N/mm²,
K_r = 200 N/mm², on a tool tip with one mode along x (900 Hz, ζ = 0.02, k = 1.2e7 N/m) and one
along y (1000 Hz, ζ = 0.015, k = 1.0e7 N/m).  At the target speed of 18,000 rpm the uniform cutter
sits in a low pocket between lobes.  The alternating pitch (90 + Δ, 90 − Δ, 90 + Δ, 90 − Δ) deg
changes the regenerative phase between neighbouring teeth by ω_c·2Δ/Ω; the first estimate of the
best Δ cancels it, ω_c·2Δ/Ω = π, i.e. Δ = π·n/(2 f_c) rad (n in rev/s).  The exact limit
(``milling_stability``, spectral elements, several delays) is scanned over Δ at the target speed
and the best pitch is compared with the uniform one.

Run:  python examples/milling_variable_pitch.py
"""

import math
import sys

import numpy as np

from chatterlab.dynamics import Structure
from chatterlab.process.milling import MillingCut, MillingTool, milling_stability

TARGET_RPM = 18000.0


def cut_with_pitch_variation(delta_deg: float) -> MillingCut:
    """The cut with pitch angles (90 + Δ, 90 − Δ, 90 + Δ, 90 − Δ) deg."""
    tool = MillingTool(4, 0.020, [90.0 + delta_deg, 90.0 - delta_deg, 90.0 + delta_deg, 90.0 - delta_deg])
    return MillingCut(tool, kt=6.0e8, kr=2.0e8, radial_depth=0.010, mode="down")


def main() -> int:
    tip = Structure.from_modal(
        [900.0, 1000.0],
        [0.02, 0.015],
        k=[1.2e7, 1.0e7],
        mode_directions=[[1.0, 0.0], [0.0, 1.0]],
        directions=("x", "y"),
    )
    uniform = milling_stability(tip, cut_with_pitch_variation(0.0), [TARGET_RPM], point="tool")
    f_c = uniform.chatter_freq_hz[0]
    estimate_deg = math.degrees(math.pi * (TARGET_RPM / 60.0) / (2.0 * f_c))
    print(
        f"uniform pitch at {TARGET_RPM:.0f} rpm: a_lim = {1e3 * uniform.b_lim_m[0]:.3f} mm "
        f"({uniform.bifurcation[0]}, {f_c:.1f} Hz); phase-cancelling estimate Δ = {estimate_deg:.1f} deg"
    )
    deltas = np.arange(0.0, 40.1, 2.5)
    limits = []
    for delta in deltas:
        result = milling_stability(tip, cut_with_pitch_variation(delta), [TARGET_RPM], point="tool")
        limits.append(result.b_lim_m[0])
        print(
            f"  Δ = {delta:4.1f} deg: a_lim = {1e3 * result.b_lim_m[0]:6.3f} mm  "
            f"{result.bifurcation[0]:5s} {result.chatter_freq_hz[0]:7.1f} Hz"
        )
    best = int(np.argmax(limits))
    print(
        f"best pitch {90 + deltas[best]:.1f}/{90 - deltas[best]:.1f} deg: a_lim = {1e3 * limits[best]:.3f} mm, "
        f"{limits[best] / uniform.b_lim_m[0]:.2f}× the uniform pitch"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
