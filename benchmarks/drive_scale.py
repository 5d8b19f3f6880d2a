"""Benchmark: feed drives on FE-sized structures — the sparse bordered coupling vs the dense coupled state space.

The model is the FE feed axis of ``examples/fe_axis_files.py``: a steel bar (Timoshenko elements,
sparse) as the slide, free along x but for its ball screw, a motor rotor DOF, Rayleigh damping plus
a viscous damper of ~350 × critical; a Table IV drive (eq. 9 motor, cascade of Fig. 3) holds the
axis.  ``drive.couple`` gives above 1,000 DOFs a ``BorderedStructure`` (the sparse structure and
the drive's few states as a border), which ``frf``, ``modes`` and ``lobes`` take by the band-limited
path; ``couple(form="dense")`` the dense state space of ``2n + 3`` states.  In the same run, per size:

* the sparse coupled path: ``couple`` + ``frf`` (10,000 frequencies 0–2 kHz at the tool, x and y),
  ``modes`` (every root up to 2 kHz) and ``lobes`` (the cut along the feed axis, 500–5,000 rpm);
* the dense coupled path (only up to ``--dense-max`` DOFs): ``couple(form="dense")``, its FRF by the
  modal sum of one eigensolution (``first_order`` + ``_modal``, no spot checks) and ``modes``; its
  lobes from that FRF (``lobes(dense)`` itself falls back to dense solves per frequency at 4,000 states).

Prints the times, their ratios, the largest FRF difference relative to max |H|, the largest
relative difference of the roots in band and of b_lim,min.

    PYTHONPATH=src .venv/bin/python benchmarks/drive_scale.py [--sizes 2000 20000] [--dense-max 2000]
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np
import scipy.sparse as sp
from _bench import single_blas_thread

from chatterlab import fe
from chatterlab.drive import PMSM, Cascade, FeedDrive, couple
from chatterlab.dynamics import FRF, Point, Structure, frf, modes
from chatterlab.dynamics._eigen import first_order
from chatterlab.dynamics.frf import _modal
from chatterlab.process import OrthogonalCut, lobes

BAND_HZ = 2000.0
LEAD_M = 0.005
CHANNELS = ["tool.x", "tool.y"]
CUT = OrthogonalCut(2e9, normal=[1.0, 0.0], force=[0.8, 0.6], directions=("x", "y"))


def fe_axis(n_dof: int) -> Structure:
    """The FE bar of about ``n_dof`` DOFs on its ball screw (rotor DOF ``"rotor.rz"`` first), sparse."""
    n_elements = max(3, round(n_dof / 6))
    bar = fe.beam_mesh(
        [0, 0, 0], [1.5, 0, 0], n_elements, fe.Section.rectangle(0.05, 0.08, nu=0.3), fe.Material.steel(), sparse=True
    )
    keep = np.r_[0, np.arange(6, bar.n_dof)]  # node 1 free along x only
    M, K = bar.M[keep][:, keep], bar.K[keep][:, keep]
    n = M.shape[0] + 1
    a = LEAD_M / (2 * math.pi)
    nut = sp.csr_array(([a * a, -a, -a, 1.0], ([0, 0, 1, 1], [0, 1, 0, 1])), shape=(n, n))

    def with_rotor(A, entry):
        return sp.block_diag([sp.csr_array([[entry]]), A], format="csr")

    row = 1 + 6 * (n_elements // 3) - 4
    D = with_rotor(5.0 * M + 1e-5 * K, 0.0) + 2e3 * nut + sp.csr_array(([1e6], ([row], [row])), shape=(n, n))
    tip = np.zeros((2, n))
    tip[0, n - 6], tip[1, n - 5] = 1.0, 1.0
    dofs = ("rotor.rz",) + tuple(f"q{i}" for i in range(1, n))
    return Structure(
        with_rotor(M, 1.2e-3), D, with_rotor(K, 0.0) + 4e8 * nut, dofs, {"tool": Point("tool", ("x", "y"), tip)}
    )


DRIVE = FeedDrive("X", PMSM.paper_table_iv(), Cascade.paper_table_iv(), "rotor.rz", "tool.x", LEAD_M)


def timed(fn):
    t0 = time.perf_counter()
    out = fn()
    return time.perf_counter() - t0, out


def run(sizes: list[int], dense_max: int, n_freq: int) -> None:
    freq = np.linspace(0.0, BAND_HZ, n_freq)
    for size in sizes:
        compare(fe_axis(size), freq, dense=size <= dense_max)


def compare(structure: Structure, freq: np.ndarray, *, dense: bool) -> None:
    speeds = dict(speed_rpm=(500.0, 5000.0), n_speeds=500)
    t_couple, bordered = timed(lambda: couple(structure, [DRIVE]))
    t_frf, band = timed(lambda: frf(bordered, freq, outputs=CHANNELS, inputs=CHANNELS))
    t_modes, roots = timed(lambda: modes(bordered, freq_max_hz=BAND_HZ))
    t_lobes, diagram = timed(lambda: lobes(bordered, CUT, freq_hz=freq, **speeds))
    print(
        f"n = {structure.n_dof:6d} DOFs, sparse coupled ({type(bordered).__name__}): couple {t_couple:6.2f} s, "
        f"frf {t_frf:6.2f} s (error estimate {band.accuracy.estimate:.1e}), modes {t_modes:6.2f} s "
        f"({len(roots)} in band), lobes {t_lobes:6.2f} s (b_lim,min {1e3 * diagram.b_lim_min_m:.5f} mm)",
        flush=True,
    )
    if not dense:
        return
    t_dcouple, coupled = timed(lambda: couple(structure, [DRIVE], form="dense"))
    ports = np.array(coupled.input_index(CHANNELS)), np.array(coupled.output_index(CHANNELS))
    t_dfrf, dense_values = timed(lambda: _modal(first_order(coupled, *ports), 2 * np.pi * freq))
    frf_diff = np.max(np.abs(band.values - dense_values)) / np.max(np.abs(dense_values))
    print(
        f"           dense coupled ({coupled.n_states} states): couple {t_dcouple:6.2f} s, frf {t_dfrf:6.2f} s; "
        f"ratio {(t_dcouple + t_dfrf) / (t_couple + t_frf):.1f}×, FRF difference {frf_diff:.1e} of max |H|",
        flush=True,
    )
    t_dmodes, dense_roots = timed(lambda: modes(coupled))
    in_band = dense_roots.freq_hz <= BAND_HZ
    root_diff = np.max(np.abs(roots.eigenvalues / dense_roots.eigenvalues[in_band] - 1.0))
    print(
        f"           modes {t_dmodes:6.2f} s; ratio {t_dmodes / t_modes:.1f}×, roots in band {root_diff:.1e}",
        flush=True,
    )
    # lobes(coupled) at this size evaluates G_y by dense solves (its pole–residue form is found inaccurate
    # to 1e-6): hours.  The dense reference is the lobes of the dense FRF on the same grid, against those
    # of the band FRF and the sparse path's own (exact G_y) b_lim,min.
    dense_frf = FRF(freq, dense_values, "receptance", tuple(CHANNELS), tuple(CHANNELS))
    t_dlobes, dense_diagram = timed(lambda: lobes(dense_frf, CUT, **speeds))
    band_diagram = lobes(band, CUT, **speeds)
    print(
        f"           lobes of the dense FRF {t_dlobes:6.2f} s (+ its frf); b_lim,min differences: of the band FRF "
        f"{abs(band_diagram.b_lim_min_m / dense_diagram.b_lim_min_m - 1.0):.1e}, of the sparse lobes "
        f"{abs(diagram.b_lim_min_m / dense_diagram.b_lim_min_m - 1.0):.1e} (grid of {freq.size} frequencies)",
        flush=True,
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[2000, 20000])
    parser.add_argument("--dense-max", type=int, default=2000, help="largest n (DOFs) run by the dense path too")
    parser.add_argument("--freqs", type=int, default=10000, help="frequencies 0–2 kHz")
    args = parser.parse_args()
    single_blas_thread(lambda: run(args.sizes, args.dense_max, args.freqs))


if __name__ == "__main__":
    main()
