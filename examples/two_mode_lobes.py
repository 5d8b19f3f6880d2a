"""Stability lobes of a two-mode tool point, checked against the exact delay-equation roots.

Two modes at the tool point, in the plane of the chip-thickness normal x and the cutting-speed
axis y; the cut's force is at β = 22.5° from y (the paper's cross slide, C0 = 2·10⁹ N/m²).
Writes ``two_mode_lobes.png`` and ``two_mode_lobes.csv`` into the folder given as argv[1] (a
temporary folder otherwise) and prints b_lim,min, its chatter frequency and the exact check:
10 % below the envelope the rightmost characteristic root has a negative real part, 10 % above
it a positive one.

Run:  python examples/two_mode_lobes.py [OUT_DIR]
"""

import sys
import tempfile
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402

from chatterlab.dynamics import Structure  # noqa: E402
from chatterlab.process import OrthogonalCut, characteristic_roots, lobes  # noqa: E402


def main(out_dir: Path) -> int:
    structure = Structure.from_modal(
        [180.0, 260.0],  # natural frequencies, Hz
        [0.03, 0.026],  # damping ratios
        k=[4.0e7, 3.0e7],  # modal stiffness along each mode direction, N/m
        mode_directions=[
            [np.cos(np.radians(30)), np.sin(np.radians(30))],
            [np.cos(np.radians(110)), np.sin(np.radians(110))],
        ],
        directions=("x", "y"),
    )
    cut = OrthogonalCut.from_beta(2.0e9, 22.5, normal="x", tangent="y", directions=("x", "y"))
    diagram = lobes(structure, cut, speed_rpm=(1500.0, 12000.0), n_speeds=800)
    print(
        f"b_lim,min = {diagram.b_lim_min_m * 1e3:.3f} mm at {diagram.chatter_freq_hz_at_min:.1f} Hz "
        f"(envelope touches it at {diagram.speed_rpm_at_min:.0f} rpm)"
    )

    failures = 0
    for speed in (2500.0, 4700.0, 8000.0):
        b_env = float(diagram.envelope_at(speed))
        below = characteristic_roots(structure, cut, speed_rpm=speed, width_m=0.9 * b_env)
        above = characteristic_roots(structure, cut, speed_rpm=speed, width_m=1.1 * b_env)
        ok = below.rightmost_real < 0 < above.rightmost_real
        failures += not ok
        print(
            f"{speed:6.0f} rpm: b_env = {b_env * 1e3:.3f} mm, rightmost Re λ = "
            f"{below.rightmost_real:+.3f} (0.9 b_env), {above.rightmost_real:+.3f} 1/s (1.1 b_env)"
            f"{'' if ok else '  <-- does not flip'}"
        )

    ax = diagram.plot()
    ax.set_title("two-mode tool point, β = 22.5°, C0 = 2·10⁹ N/m²")
    ax.figure.savefig(out_dir / "two_mode_lobes.png", dpi=120, bbox_inches="tight")
    diagram.to_csv(out_dir / "two_mode_lobes.csv")
    print(f"wrote {out_dir / 'two_mode_lobes.png'} and {out_dir / 'two_mode_lobes.csv'}")
    return 1 if failures else 0


if __name__ == "__main__":
    folder = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(tempfile.mkdtemp(prefix="chatterlab-"))
    folder.mkdir(parents=True, exist_ok=True)
    sys.exit(main(folder))
