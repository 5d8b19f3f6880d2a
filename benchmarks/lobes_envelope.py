"""Benchmark: lobe envelope of a noisy measured FRF, and the size of ``lobes --json`` (issue 11, item 13).

A two-mode receptance on 100,000 frequencies with 1 % complex noise: the envelope stage of
``process.lobes`` (envelope, crossings, envelope again) against, in the same run, the former
algorithm re-implemented below (one ``np.interp`` and two ``searchsorted`` calls per monotonic
piece; noise cuts the lobes into about a million pieces).  Prints both times, the ratio and the
largest relative difference of the two envelopes.  Then the JSON size of the diagram of an
8,000-point noisy FRF: ``to_dict(full=True)`` (every lobe at every frequency, the former output)
against ``to_dict()`` (lobes as drawn).

    .venv/bin/python benchmarks/lobes_envelope.py [--freqs 100000] [--json-freqs 8000]
"""

from __future__ import annotations

import argparse
import importlib
import json
import math
from dataclasses import dataclass

import numpy as np
from _bench import best_of, single_blas_thread

from chatterlab.dynamics import FRF
from chatterlab.process import OrthogonalCut, b_lim, lobe_speed_rpm, lobes
from chatterlab.process._envelope import LobeCurves, crossings, envelope

C0 = 1e9
MODES_HZ, ZETA, K = np.array([500.0, 820.0]), np.array([0.03, 0.04]), np.array([2.0e7, 6.0e7])
SPEED_RPM = np.linspace(3000.0, 12000.0, 2000)


def noisy_receptance(n_freq: int, seed: int = 1) -> tuple[np.ndarray, np.ndarray]:
    f = np.linspace(1.0, 2000.0, n_freq)
    r = f[:, None] / MODES_HZ
    g = np.sum(1.0 / (K * (1 - r**2 + 2j * ZETA * r)), axis=1)
    rng = np.random.default_rng(seed)
    return f, g * (1 + 0.01 * (rng.normal(size=n_freq) + 1j * rng.normal(size=n_freq)) / np.sqrt(2))


def lobe_curves(f: np.ndarray, g: np.ndarray) -> LobeCurves:
    """The lobes as ``process.lobes`` builds them (without the refined minima: noisy data have none)."""
    valid = g.real < 0
    idx = np.flatnonzero(valid)
    b = b_lim(g[idx], C0)
    highest = importlib.import_module("chatterlab.process.lobes")._highest_lobe
    numbers = np.arange(highest(None, f[idx], b, float(np.min(b)), SPEED_RPM[0]) + 1)
    return LobeCurves(numbers, lobe_speed_rpm(f[idx], g[idx], numbers[:, None]), b, f[idx], np.diff(idx) == 1)


def new_envelope(curves: LobeCurves):
    grid = np.union1d(SPEED_RPM, crossings(curves, SPEED_RPM, envelope(curves, SPEED_RPM)))
    return grid, envelope(curves, grid).b_lim_m


# --------------------------------------------------------------------------- the former algorithm
@dataclass(frozen=True)
class _Piece:
    lobe: int
    speed: np.ndarray
    b: np.ndarray

    def at(self, s):
        return np.interp(s, self.speed, self.b, left=np.inf, right=np.inf)


def _old_pieces(curves: LobeCurves) -> list[_Piece]:
    pieces = []
    for row, n in enumerate(curves.numbers):
        step = np.diff(curves.speed_rpm[row])
        key = np.where(curves.joined, np.where(step >= 0, 1, -1), 0)
        starts = np.flatnonzero((key != 0) & np.concatenate([[True], key[1:] != key[:-1]]))
        ends = np.flatnonzero((key != 0) & np.concatenate([key[1:] != key[:-1], [True]]))
        for t0, t1 in zip(starts, ends):
            sl = slice(t0, t1 + 2)
            s, bb = curves.speed_rpm[row, sl], curves.b_lim_m[sl]
            if key[t0] < 0:
                s, bb = s[::-1], bb[::-1]
            pieces.append(_Piece(int(n), s, bb))
    return pieces


def _old_envelope_on(pieces, grid):
    env = np.full(grid.size, np.inf)
    active = np.full(grid.size, -1)
    for k, p in enumerate(pieces):
        i0 = np.searchsorted(grid, p.speed[0], side="left")
        i1 = np.searchsorted(grid, p.speed[-1], side="right")
        if i1 <= i0:
            continue
        vals = np.interp(grid[i0:i1], p.speed, p.b)
        lower = vals < env[i0:i1]
        env[i0:i1][lower] = vals[lower]
        active[i0:i1][lower] = k
    return env, active


def _old_crossings(pieces, grid, active):
    out = []
    for i in np.flatnonzero((active[:-1] != active[1:]) & (active[:-1] >= 0) & (active[1:] >= 0)):
        a, b = pieces[active[i]], pieces[active[i + 1]]
        lo, hi = grid[i], grid[i + 1]
        inside = [p.speed[(p.speed > lo) & (p.speed < hi)] for p in (a, b)]
        s = np.unique(np.concatenate([[lo, hi], *inside]))
        diff = a.at(s) - b.at(s)
        j = int(np.argmax(diff > 0))
        if j == 0:
            continue
        d0, d1 = diff[j - 1], diff[j]
        if math.isfinite(d0) and math.isfinite(d1):
            out.append(s[j - 1] + (s[j] - s[j - 1]) * (-d0) / (d1 - d0))
        else:
            out.append(s[j] if not math.isfinite(d0) else s[j - 1])
    return np.asarray(out, dtype=float)


def old_envelope(curves: LobeCurves):
    pieces = _old_pieces(curves)
    _, active = _old_envelope_on(pieces, SPEED_RPM)
    grid = np.union1d(SPEED_RPM, _old_crossings(pieces, SPEED_RPM, active))
    return grid, _old_envelope_on(pieces, grid)[0], len(pieces)


# --------------------------------------------------------------------------- run
def main() -> None:
    single_blas_thread(_run)


def _run() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--freqs", type=int, default=100_000)
    parser.add_argument("--json-freqs", type=int, default=8_000)
    args = parser.parse_args()

    curves = lobe_curves(*noisy_receptance(args.freqs))
    t_new, (grid_new, env_new) = best_of(lambda: new_envelope(curves), 3)
    t_old, (grid_old, env_old, n_pieces) = best_of(lambda: old_envelope(curves), 1)
    common = np.isin(grid_old, grid_new)
    on_new = np.interp(grid_old[common], grid_new, env_new)
    finite = np.isfinite(env_old[common])
    diff = np.max(np.abs(on_new[finite] / env_old[common][finite] - 1))
    print(
        f"noisy FRF: {args.freqs} frequencies, 1 % noise; lobes N = 0…{curves.numbers[-1]}, "
        f"{n_pieces} monotonic pieces; {SPEED_RPM.size} speeds"
    )
    print(f"envelope, new (segments)  : {t_new * 1e3:9.1f} ms")
    print(f"envelope, former (pieces) : {t_old * 1e3:9.1f} ms   ratio {t_old / t_new:7.1f}x")
    print(f"  largest relative difference of the envelopes on the common speeds: {diff:.1e}")

    f, g = noisy_receptance(args.json_freqs)
    t_lobes, d = best_of(
        lambda: lobes(FRF(f, g[None, None, :]), OrthogonalCut.single(C0), speed_rpm=SPEED_RPM, point=None), 1
    )
    full = len(json.dumps(d.to_dict(full=True)))
    drawn = len(json.dumps(d.to_dict()))
    print(
        f"lobes() of a {args.json_freqs}-point noisy FRF: {t_lobes:.2f} s; JSON: full {full / 1e6:.2f} MB "
        f"(every lobe point, the former format), as drawn {drawn / 1e6:.3f} MB  ({full / drawn:.0f}x smaller)"
    )


if __name__ == "__main__":
    main()
