"""Benchmark: FRFs and lobes of FE-sized structures by the band-limited modal path (issue 16, items 1, 2, 4).

The model is a clamped steel cantilever of Timoshenko elements (``chatterlab.fe.beam_mesh``, sparse),
Rayleigh damping plus a viscous damper of ~7 × critical at a third of its length (non-proportional),
the response and force at the tip (uy, uz); 10,000 frequencies 0–2 kHz.  In the same run:

* the band-limited path (``frf(method="band")``, what ``method="auto"`` takes above 1,000 DOFs);
* today's dense path: the eigensolution of the 2n-state first-order form and the modal sum
  (``first_order`` + ``_modal``, i.e. ``frf(method="modal")`` without its six spot-check solves) —
  only up to ``--dense-max`` DOFs (n = 2,000 takes about a minute);
* the direct solve (``frf(method="direct")``: one sparse LU per frequency), timed on
  ``--direct-freqs`` frequencies and scaled linearly to 10,000 (its cost is per frequency);
* ``lobes`` of the 20,000-DOF model.

Prints times, ratios, the largest in-band difference (relative to the largest |H|) and the scaling
exponents of the band path (time ∝ n^a at 10,000 frequencies, ∝ n_freq^b at the largest n) and of
the dense path (time ∝ n^a).  Targets: ≥ 20× today's path at n = 2,000 agreeing to 1e-6 in band;
lobes of 20,000 DOFs in < 10 s.

    PYTHONPATH=src .venv/bin/python benchmarks/frf_scale.py [--sizes 2000 20000] [--dense-max 2000]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import scipy.sparse as sp
from _bench import single_blas_thread

from chatterlab import fe
from chatterlab.dynamics import Point, Structure, frf
from chatterlab.dynamics._eigen import first_order
from chatterlab.dynamics.frf import _modal
from chatterlab.process import OrthogonalCut, lobes

BAND_HZ = 2000.0


def cantilever(n_dof: int, damper: float = 2e4) -> Structure:
    """A clamped cantilever of about ``n_dof`` DOFs (sparse) with the tip point ``tool`` (y, z)."""
    n_elements = max(3, round(n_dof / 6))
    model = fe.beam_mesh(
        [0, 0, 0], [1.5, 0, 0], n_elements, fe.Section.rectangle(0.05, 0.08, nu=0.3), fe.Material.steel(), sparse=True
    )
    free = np.arange(6, model.n_dof)
    K, M = model.K[free][:, free], model.M[free][:, free]
    n = K.shape[0]
    row = 6 * (n_elements // 3) - 5
    D = 5.0 * M + 1e-5 * K + sp.csr_array(([damper], ([row], [row])), shape=(n, n))
    tip = np.zeros((2, n))
    tip[0, n - 5], tip[1, n - 4] = 1.0, 1.0
    return Structure(M, D, K, points={"tool": Point("tool", ("y", "z"), tip)})


def timed(fn):
    t0 = time.perf_counter()
    out = fn()
    return time.perf_counter() - t0, out


def slope(x, y) -> float:
    """Exponent a of y ∝ x^a (least squares in log–log)."""
    return float(np.polyfit(np.log(x), np.log(y), 1)[0])


def main() -> None:
    single_blas_thread(_run)


def _run() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[2000, 5000, 20000])
    parser.add_argument("--freqs", type=int, default=10_000)
    parser.add_argument("--dense-max", type=int, default=2000, help="largest n run on the dense path")
    parser.add_argument(
        "--dense-sizes", type=int, nargs="*", default=[500, 1000], help="extra n for the dense exponent"
    )
    parser.add_argument("--direct-freqs", type=int, default=20)
    args = parser.parse_args()
    f = np.linspace(0.0, BAND_HZ, args.freqs)
    channels = dict(outputs=["tool.y", "tool.z"], inputs=["tool.y"])
    print(f"cantilever, tip FRF 2 outputs × 1 input, {args.freqs} frequencies 0–{BAND_HZ:g} Hz, one BLAS thread")
    band_times, dense_times = {}, {}
    for n in sorted(set(args.sizes) | {d for d in args.dense_sizes if d <= args.dense_max}):
        s = cantilever(n)
        line = f"n = {s.n_dof:>7,}: "
        if n in args.sizes:
            t_band, band = timed(lambda s=s: frf(s, f, method="band", **channels))
            band_times[s.n_dof] = t_band
            line += f"band {t_band:7.2f} s ({band.accuracy.n_modes} modes, estimate {band.accuracy.estimate:.1e})"
        if n <= args.dense_max:
            dense_s = s.dense()
            Pin, Pout = dense_s.selection(channels["inputs"]), dense_s.selection(channels["outputs"])
            t_dense, dense = timed(lambda d=dense_s, i=Pin, o=Pout: _modal(first_order(d, i, o), 2 * np.pi * f))
            dense_times[s.n_dof] = t_dense
            line += f" | today's dense {t_dense:7.2f} s"
            if n in args.sizes:
                diff = np.max(np.abs(band.values - dense)) / np.max(np.abs(dense))
                line += (
                    f" ratio {t_dense / t_band:6.1f}x, largest in-band difference {diff:.1e} (targets >= 20x, <= 1e-6)"
                )
        print(line)
        if n in args.sizes:
            sub = f[np.linspace(0, f.size - 1, args.direct_freqs).astype(int)]
            t_direct, direct = timed(lambda s=s, sub=sub: frf(s, sub, method="direct", **channels))
            scaled = t_direct * f.size / sub.size
            idx = np.isin(f, sub)
            diff = np.max(np.abs(band.values[..., idx] - direct.values)) / np.max(np.abs(band.values))
            print(
                f"           direct (sparse LU per frequency): {t_direct:.2f} s for {sub.size} frequencies → "
                f"{scaled:8.1f} s for {f.size} (scaled linearly); ratio {scaled / t_band:7.1f}x; "
                f"largest difference {diff:.1e}"
            )
    if len(band_times) >= 2:
        print(
            f"band path: time ∝ n^{slope(list(band_times), list(band_times.values())):.2f} at {args.freqs} frequencies"
        )
    if len(dense_times) >= 2:
        print(f"today's dense path: time ∝ n^{slope(list(dense_times), list(dense_times.values())):.2f}")
    big = cantilever(max(args.sizes))
    counts = [1_000, 10_000, 100_000]
    t_freq = [timed(lambda m=m: frf(big, np.linspace(0.0, BAND_HZ, m), method="band", **channels))[0] for m in counts]
    print(
        f"band path at n = {big.n_dof:,}: {', '.join(f'{m:,} freqs {t:.2f} s' for m, t in zip(counts, t_freq))}; "
        f"time ∝ n_freq^{slope(counts, t_freq):.2f}"
    )
    cut = OrthogonalCut(2e9, normal=[1.0, 0.0], force=[0.8, 0.6], directions=("y", "z"))
    t_lobes, diagram = timed(lambda: lobes(big, cut, speed_rpm=(600.0, 6000.0), n_speeds=500))
    print(
        f"lobes at n = {big.n_dof:,}: {t_lobes:.2f} s (target < 10 s); b_lim,min {diagram.b_lim_min_m * 1e3:.4g} mm "
        f"at {diagram.speed_rpm_at_min:.0f} rpm"
    )


if __name__ == "__main__":
    main()
