"""Import costs stay small (issue 17): nothing heavy at import time, ``chatterlab --help`` fast.

Every check runs in a fresh interpreter (this test process has imported everything already).
Which modules an import loads is deterministic, so those checks are exact; the one timed check
measures the CPU time of ``chatterlab --help`` (not the wall time, which follows the machine's
load) against a margin that only a regression to seconds can exceed.

Heavy libraries are imported by the functions that use them: scipy.optimize (~0.3 s, with
scipy.special and scipy.fft) by the bounded minimisations, scipy.signal/scipy.stats (~1 s) by
the filters, matplotlib by the figures, numba by the compiled kernel, plotly/starlette by the
web page, h5py by the study store.
"""

from __future__ import annotations

import json
import os
import resource
import subprocess
import sys
from pathlib import Path

import pytest

SRC = str(Path(__file__).resolve().parents[1] / "src")
HEAVY = ("scipy.optimize", "scipy.signal", "scipy.stats", "matplotlib", "numba", "plotly", "starlette", "h5py")
_REPORT = f"import json, sys; print(json.dumps(sorted(m for m in {HEAVY!r} if m in sys.modules)))"


def _python(code: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": SRC + os.pathsep + os.environ.get("PYTHONPATH", "")}
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=120)


def _heavy_after(code: str) -> list[str]:
    done = _python(f"{code}\n{_REPORT}")
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize(
    "module",
    [
        "chatterlab.cli",
        "chatterlab.simulation",
        "chatterlab.process",
        "chatterlab.studies",
        "chatterlab.web",
        "chatterlab.why",
        "chatterlab.models",
    ],
)
def test_import_loads_no_heavy_library(module):
    assert _heavy_after(f"import {module}") == []


def test_help_parser_imports_no_numpy():
    """Every command's options are registered without numpy (``chatterlab --help`` needs none)."""
    done = _python(
        "import sys\nfrom chatterlab.cli import build_parser\nbuild_parser()\n"
        "print(sorted(m for m in ('numpy', 'scipy') if m in sys.modules))"
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "[]"


def test_sweep_worker_starts_without_heavy_libraries():
    """A study worker, after its initialiser, has loaded none of the heavy libraries — but numba where its
    forkserver preloaded the compiled envelope: imported once for every worker, which is a fork of it."""
    import importlib.util
    import multiprocessing

    loaded = f"sorted(m for m in {HEAVY!r} if m in __import__('sys').modules)"  # evaluated in the worker
    done = _python(
        "import json\nfrom chatterlab.studies.execute import _local_pool\npool = _local_pool(1)\n"
        f"print(json.dumps(pool.submit(eval, {loaded!r}).result()))\npool.shutdown()"
    )
    assert done.returncode == 0, done.stderr
    forked = "forkserver" in multiprocessing.get_all_start_methods()
    assert json.loads(done.stdout) == (["numba"] if forked and importlib.util.find_spec("numba") else [])


def test_help_costs_well_under_a_second_of_cpu():
    """``chatterlab --help``: best of 3 child CPU times (user + system) within 0.6 s (about 0.1 s now)."""
    env = {**os.environ, "PYTHONPATH": SRC + os.pathsep + os.environ.get("PYTHONPATH", "")}
    times = []
    for _ in range(3):
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        done = subprocess.run(
            [sys.executable, "-m", "chatterlab.cli", "--help"], capture_output=True, text=True, env=env, timeout=60
        )
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        assert done.returncode == 0 and "sweep" in done.stdout, done.stderr
        times.append(after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime)
    assert min(times) <= 0.6, f"chatterlab --help took {min(times):.2f} s of CPU (best of 3)"
