"""Benchmark: the commands on a raw FE model read from Matrix Market files (issue 16, item 2).

The model is ``examples/fe_beam.toml`` — a steel bar 1.5 m long in ``--elements`` Timoshenko
elements, node 1 clamped, Rayleigh damping and a 10⁶ N·s/m damper — with its matrices written by
``examples/fe_beam_files.py`` into a temporary folder (the default 33,334 elements: 200,010 DOFs,
200,004 after clamping).  Each command runs as its own process (``python -m chatterlab.cli``), so
its wall time includes reading the files and its peak memory (max RSS, from ``wait4``) is its own:

* ``modes --count 6``; ``frf --freq-hz 0:1000:0.1`` (10,001 frequencies); ``lobes --speed-rpm
  1000:6000``; ``why``;
* the baseline in the same run: ``frf(method="direct")`` of the same structure (one sparse LU per
  frequency) on ``--direct-freqs`` frequencies, scaled linearly to 10,001.

Note: a 1.5 m bar in 45 µm elements is a badly conditioned FE model (cond K ~ 10¹⁵): the direct
solves themselves carry errors of ~1e-4 of max |H| there, which the band path's error estimate
(measured against them) then shows.

    PYTHONPATH=src .venv/bin/python benchmarks/fe_files_scale.py [--elements 33334] [--direct-freqs 5]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def _run(argv: list[str], cwd: Path) -> tuple[float, float, str]:
    """Wall time (s), peak memory (GB) and the summary lines of one child process's output."""
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1", MPLBACKEND="Agg")
    env["PYTHONPATH"] = str(ROOT / "src") + os.pathsep + env.get("PYTHONPATH", "")
    start = time.perf_counter()
    proc = subprocess.Popen(argv, cwd=cwd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    assert proc.stdout is not None
    out = proc.stdout.read()
    _, status, usage = os.wait4(proc.pid, 0)
    proc.returncode = os.waitstatus_to_exitcode(status)
    elapsed = time.perf_counter() - start
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(argv)} failed:\n{out}")
    lines = out.strip().splitlines()
    summary = [line for line in lines if line.startswith(("b_lim", "band-limited", "envelope", "model:", "wrote"))]
    return elapsed, usage.ru_maxrss / 1024**2, "\n    ".join(summary or lines[-3:])


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--elements", type=int, default=33_334)
    parser.add_argument("--direct-freqs", type=int, default=5)
    args = parser.parse_args()
    if 6 * args.elements <= 1000:  # below BAND_LIMITED_MIN_DOF the dense path runs: not what is measured
        parser.error("--elements: expected at least 167 (more than 1,000 DOFs, the band-limited path)")
    with tempfile.TemporaryDirectory(prefix="fe_files_scale_") as name:  # ~45 MB of matrix files at 200k DOFs
        return _measure(Path(name), args.elements, args.direct_freqs)


def _measure(folder: Path, elements: int, direct_freqs: int) -> int:
    tip = f"n{elements + 1}."
    text = (ROOT / "examples" / "fe_beam.toml").read_text(encoding="utf-8").replace("n251.", tip)
    (folder / "model.toml").write_text(text, encoding="utf-8")
    python = sys.executable
    t, gb, _ = _run([python, str(ROOT / "examples" / "fe_beam_files.py"), str(folder), str(elements)], folder)
    print(f"wrote the Matrix Market files ({6 * (elements + 1)} DOFs): {t:.1f} s, {gb:.2f} GB")
    commands = [
        ["modes", "--model", "model.toml", "--count", "6"],
        ["frf", "--model", "model.toml", "--freq-hz", "0:1000:0.1", "--out", "tip.csv"],
        ["lobes", "--model", "model.toml", "--speed-rpm", "1000:6000"],
        ["why", "--model", "model.toml"],
    ]
    frf_time = float("nan")
    for command in commands:
        t, gb, tail = _run([python, "-m", "chatterlab.cli", *command], folder)
        frf_time = t if command[0] == "frf" else frf_time
        print(f"chatterlab {' '.join(command)}: {t:.1f} s, peak {gb:.2f} GB\n    {tail}")

    sys.path.insert(0, str(ROOT / "src"))
    from chatterlab.dynamics import frf
    from chatterlab.io import load_model

    structure = load_model(folder / "model.toml").structure
    freq = np.linspace(1.0, 1000.0, direct_freqs)
    start = time.perf_counter()
    frf(structure, freq, outputs=["tool.y"], inputs=["tool.y"], method="direct")
    per_freq = (time.perf_counter() - start) / freq.size
    print(
        f"baseline frf(method='direct'): {per_freq:.2f} s per frequency → {per_freq * 10_001:.0f} s for 10,001 "
        f"(extrapolated); band path {frf_time:.1f} s: {per_freq * 10_001 / frf_time:.0f}× faster"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
