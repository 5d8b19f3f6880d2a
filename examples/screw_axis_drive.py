"""A feed axis with and without its drive: what the Table IV cascade does to its dynamics.

The model (examples/screw_axis.toml) is a carriage on a dovetail guide, moved by a ball screw,
carrying a flexible tool holder; a Table IV feed drive holds the screw's rotor.  Without the
drive the axis is free along the screw (two rigid-body roots); with it, the cascade adds a
servo mode and sets the low-frequency stiffness along w, while above the drive's bandwidth the
structure is unchanged (the script checks it).

    python examples/screw_axis_drive.py [OUTPUT_FOLDER]
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import numpy as np

from chatterlab.drive import analyze_loop
from chatterlab.dynamics import frf, modes
from chatterlab.io import load_model

HERE = Path(__file__).resolve().parent


def main(out: Path) -> None:
    model = load_model(HERE / "screw_axis.toml")
    coupled, alone = model.system(with_drive=True), model.system(with_drive=False)
    m_drive, m_alone = modes(coupled), modes(alone)
    print(f"without drive: {m_alone.n_rigid_body} rigid-body roots, first mode {m_alone.freq_hz[0]:.1f} Hz")
    print(
        f"with drive:    stable {m_drive.stable}, servo mode {m_drive.freq_hz[0]:.1f} Hz "
        f"(ζ = {100 * m_drive.zeta[0]:.1f} %), first structural mode {m_drive.freq_hz[1]:.1f} Hz"
    )
    speed = analyze_loop(model.structure, model.drives, "W", "speed")
    print(f"speed loop: bandwidth {speed.bandwidth_hz:.1f} Hz, phase margin {speed.phase_margin_deg:.1f}°")

    low = frf(coupled, [1.0], outputs=["tool.w"], inputs=["tool.w"]).values[0, 0, 0]
    print(f"servo stiffness along w at 1 Hz: {1 / abs(low):.3g} N/m")

    # Tool receptance along the feed: the drive acts below its bandwidth and not above it.
    f = np.logspace(0, np.log10(2000.0), 800)
    g_drive = frf(coupled, f, outputs=["tool.w"], inputs=["tool.w"]).values[0, 0]
    g_held = frf(model.structure, f, outputs=["tool.w"], inputs=["tool.w"]).values[0, 0]
    for f_show in (10.0, 100.0, m_drive.freq_hz[1]):
        k = int(np.argmin(np.abs(f - f_show)))
        print(f"|G_ww| at {f[k]:7.1f} Hz: with drive {abs(g_drive[k]):.3g} m/N, rotor free {abs(g_held[k]):.3g} m/N")
    ratio = abs(g_drive[-1]) / abs(g_held[-1])
    assert abs(ratio - 1.0) < 1e-2, "above the drive's bandwidth the drive must not change the structure"

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4))
    ax.loglog(f, np.abs(g_drive), label="with the Table IV drive")
    ax.loglog(f, np.abs(g_held), "--", label="rotor free (no drive)")
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel("|G_ww| at the tool [m/N]")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / "screw_axis_receptance.png", dpi=120)
    print(f"figure: {out / 'screw_axis_receptance.png'}")


if __name__ == "__main__":
    folder = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(tempfile.mkdtemp())
    main(folder)
