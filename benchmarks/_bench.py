"""Shared pieces of the benchmarks: reproducible random structures and timing."""

from __future__ import annotations

import contextlib
import os
import subprocess
import tempfile
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np

from chatterlab.dynamics import Point, Structure


def random_matrices(n: int, *, seed: int, mass: float = 1.0, stiffness: float = 1e7, viscous: float = 40.0):
    """Random but physical ``(M, D, K)`` of size n: SPD mass and stiffness, non-proportional damping.

    ``M = mass·(AAᵀ/n + I)``, ``K = stiffness·(BBᵀ/n + 0.05 I)``, ``D = viscous·CCᵀ/n``.
    """
    rng = np.random.default_rng(seed)
    A, B, C = (rng.normal(size=(n, n)) for _ in range(3))
    M = mass * (A @ A.T / n + np.eye(n))
    K = stiffness * (B @ B.T / n + 0.05 * np.eye(n))
    D = viscous * (C @ C.T / n)
    return M, D, K


def random_structure(
    n_dof: int,
    *,
    seed: int,
    viscous: float = 40.0,
    rayleigh_beta: float = 0.0,
    heavy_dampers: tuple[tuple[int, float], ...] = (),
) -> Structure:
    """A random structure with a tool point (u, v, w on DOFs 1, 2, 3) and optional heavy dampers.

    ``D = viscous·CCᵀ/n + rayleigh_beta·K``, plus ``d`` on the diagonal at each ``(dof, d)``.
    """
    M, D, K = random_matrices(n_dof, seed=seed, viscous=viscous)
    D = D + rayleigh_beta * K
    for dof, d in heavy_dampers:
        D[dof, dof] += d
    P = np.zeros((3, n_dof))
    P[0, 1] = P[1, 2] = P[2, 3] = 1.0
    return Structure(M, D, K, points={"tool": Point("tool", ("u", "v", "w"), P)})


def best_of(fn: Callable[[], object], repeat: int) -> tuple[float, object]:
    """The shortest wall time of ``repeat`` calls, s, and the last result."""
    best, out = np.inf, None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def single_blas_thread(run: Callable[[], None]) -> None:
    """Run with one BLAS thread: on a shared 2-core machine threads only add noise, and the
    comparison is of algorithms, not of threading."""
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1):
        run()


REPO = Path(__file__).resolve().parents[1]
#: main before issue 17's sweep and import work (items 2 and 4): the baseline of benchmarks/sweep.py
#: and benchmarks/imports.py, run in the same run from its own sources.
BASELINE_COMMIT = "0eeb32b"


@contextlib.contextmanager
def baseline_sources(commit: str) -> Iterator[Path]:
    """The ``src`` folder of ``commit``, exported with ``git archive`` into a temporary folder."""
    with tempfile.TemporaryDirectory() as tmp:
        archive = subprocess.run(["git", "-C", str(REPO), "archive", commit, "src"], capture_output=True, check=True)
        subprocess.run(["tar", "-x", "-C", tmp], input=archive.stdout, check=True)
        yield Path(tmp) / "src"


def python_env(src: Path | str) -> dict:
    """The environment of a child interpreter that imports chatterlab from ``src``, one BLAS thread."""
    env = {**os.environ, "PYTHONPATH": str(src)}
    env.update({name: "1" for name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")})
    return env
