"""Exact milling lobes of the 1-DOF benchmark (Insperger & Stépán 2004), flip and Hopf lobes marked.

One mode along y (922 Hz, ζ = 0.011, 0.03993 kg), a 2-tooth cutter, K_t = 600 N/mm², K_n = 200 N/mm²,
a_e/D = 0.05 down-milling.  Computes the limit depth on 200 speeds by spectral elements and by
semi-discretisation, prints the lowest limit, a few speeds with their bifurcation type and chatter
frequency, and the largest difference of the two methods; writes ``milling_exact.png`` into the
folder given as argv[1] (a temporary folder otherwise).

Run:  python examples/milling_exact.py [OUT_DIR]
"""

import sys
import tempfile
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402

from chatterlab.dynamics import Structure  # noqa: E402
from chatterlab.process.milling import MillingCut, MillingTool, milling_stability  # noqa: E402


def main(out_dir: Path) -> int:
    structure = Structure.from_modal([922.0], [0.011], m=[0.03993], directions=("x", "y"), mode_directions=[[0.0, 1.0]])
    cut = MillingCut(MillingTool(2, 0.02), 6e8, 2e8, 0.05 * 0.02, "down")
    speeds = np.linspace(5000.0, 25000.0, 200)
    spectral = milling_stability(structure, cut, speeds, point="tool", method="spectral")
    sdm = milling_stability(structure, cut, speeds, point="tool", method="sdm")
    print(
        f"lowest limit {1e3 * spectral.b_lim_min_m:.3f} mm at {spectral.speed_rpm_at_min:.0f} rpm "
        f"({spectral.bifurcation[int(np.argmin(spectral.b_lim_m))]}, {spectral.chatter_freq_hz_at_min:.1f} Hz)"
    )
    for speed in (6000.0, 9000.0, 12000.0, 15000.0):
        i = int(np.argmin(np.abs(speeds - speed)))
        print(
            f"{speeds[i]:7.0f} rpm: {1e3 * spectral.b_lim_m[i]:.3f} mm, {spectral.bifurcation[i]}, "
            f"{spectral.chatter_freq_hz[i]:.1f} Hz"
        )
    flips = sum(kind == "flip" for kind in spectral.bifurcation)
    difference = np.max(np.abs(sdm.b_lim_m / spectral.b_lim_m - 1))
    print(f"flip at {flips} of {speeds.size} speeds; sdm vs spectral: {100 * difference:.2f} % at most")
    ax = spectral.plot()
    ax.figure.savefig(out_dir / "milling_exact.png", dpi=120)
    return 0


if __name__ == "__main__":
    sys.exit(main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path(tempfile.mkdtemp())))
