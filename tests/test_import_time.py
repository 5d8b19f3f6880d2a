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
import multiprocessing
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


#: A study of a model file in a temporary folder, and one task of its points as a worker gets it (run in a
#: fresh interpreter after ``import`` of the worker's preload; ``MODEL`` and ``RECORD`` are filled in).
_STUDY_TASK = """
import sys, tempfile
from pathlib import Path
from chatterlab.studies import Sweep
from chatterlab.studies import _workers, execute
folder = Path(tempfile.mkdtemp())
(folder / "model.toml").write_text(MODEL)
(folder / "study.toml").write_text(
    '[study]\\nmodel = "model.toml"\\ncombination = "monte_carlo"\\nsamples = 4\\nseed = 1\\n'
    '[[parameters]]\\npath = "structure.modes[0].zeta"\\ndistribution = "lognormal"\\nmedian = 0.03\\nsigma = 0.2\\n'
    + RECORD
)
sweep = Sweep.from_toml(folder / "study.toml")
points = sweep.points()  # (Monte Carlo sampling imports numpy.random: the runner does it, not the worker)
def task(indices):
    return execute._Task(
        sweep.study_hash, dict(sweep.model_data), sweep.paths, sweep.record, sweep.source, sweep.builder,
        execute.evaluate_model, tuple(indices), points[list(indices)],
    )
"""
_TURNING = """
[structure]
kind = "modal"
point = "tool"
directions = ["u", "w"]
[[structure.modes]]
freq_hz = 118.0
zeta = 0.028
k = 4.0e7
direction = [1.0, 0.3]
[[structure.modes]]
freq_hz = 260.0
zeta = 0.026
k = 6.0e7
direction = [0.8, -0.6]
[cut]
c0 = 2.0e9
beta_deg = 22.5
normal = "u"
tangent = "w"
"""
_LOBES = 'outputs = ["b_lim_min", "chatter_freq_hz", "envelope"]\nspeed_rpm = [500, 5000, 60]\n'
_MODES = 'outputs = ["natural_freq_hz", "damping_ratio"]\nn_modes = 2\n'
_MILLING_LOBES = 'outputs = ["b_lim_min"]\nspeed_rpm = [9000, 15000, 3]\n'


def _study_code(model: str, record: str) -> str:
    return f"MODEL = {model!r}\nRECORD = {'[record]' + chr(10) + record!r}\n{_STUDY_TASK}"


def _preload_code(n_points: int = 10) -> str:
    return (
        f"from chatterlab.studies import _workers\nfor name in _workers._preload({n_points}):\n    __import__(name)\n"
    )


def _imported_after_preload(code: str) -> set[str]:
    """The modules ``code`` imports in a fresh interpreter that imported the worker preload (and a study)."""
    done = _python(
        "import json, sys\n"
        + _preload_code()
        + "before = set(sys.modules)\n"
        + code
        + "\nprint(json.dumps(sorted(set(sys.modules) - before)))\n"
    )
    assert done.returncode == 0, done.stderr
    return set(json.loads(done.stdout.strip().splitlines()[-1]))


@pytest.mark.parametrize(
    ("model", "record", "allowed"),
    [
        (_TURNING, _LOBES, ()),  # a model file's turning point: the benchmark's 2-mode model
        (_TURNING, _MODES, ("scipy.linalg",)),  # its modes: an eigensolution
        ("milling", _MILLING_LOBES, ("scipy.linalg",)),  # Floquet multipliers
    ],
    ids=["turning", "modes", "milling"],
)
def test_a_point_imports_nothing_beyond_the_worker_preload(model, record, allowed):
    """Whatever a point imports, each worker imports again (after its fork): a lobe point of a modal model
    file imports nothing beyond :data:`WORKER_MODULES`; an eigensolution or milling imports scipy.linalg (and
    what it imports), nothing else, at its first point — ~0.1 s once per worker of points that cost
    milliseconds to seconds each, which every worker of a lobe study is spared."""
    if model == "milling":
        sys.path.insert(0, str(Path(__file__).resolve().parent))
        from milling_models import TWO_MODE_3_TOOTH as model
    study = _study_code(model, record)
    by_point = _imported_after_preload(
        f"exec({study!r})\nresults = execute._evaluate_batch(task([0, 1, 2]))\n"
        "assert not any(r.error for r in results), [r.error for r in results]"
    )
    by_study = _imported_after_preload(f"exec({study!r})")  # the test's own set-up: not the point's
    by_allowed = _imported_after_preload("\n".join(f"import {name}" for name in allowed))
    assert sorted(by_point - by_study - by_allowed) == []
    assert set(allowed) <= by_point  # the preload does not hold them: the test sees what a point imports


def test_sweep_worker_starts_without_heavy_libraries():
    """A study worker of a short run, after its initialiser, has loaded none of the heavy libraries, nor
    scipy.linalg (no point of a modal turning model uses it) — nor numba, which runs of 1000 points or more
    preload (``_workers.COMPILED_PRELOAD_POINTS``: its ~0.6 s of CPU pays for itself over that many points)."""
    loaded = f"sorted(m for m in {(*HEAVY, 'scipy.linalg', 'scipy')!r} if m in __import__('sys').modules)"
    done = _python(
        "import json\nfrom chatterlab.studies._workers import _local_pool\npool = _local_pool(1, 10)\n"
        f"print(json.dumps(pool.submit(eval, {loaded!r}).result()))\npool.shutdown()"
    )
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout) == []


#: From asking for a pool to the first point answered: the forkserver's start-up (interpreter, preload) and
#: the worker's (fork, initialiser, the task's unpickling, the study's compiled model, its first point), CPU s.
_START_UP = """
import psutil
me = psutil.Process()
pool = _workers._local_pool(1, 10)
results = pool.submit(execute._evaluate_batch, task([0])).result()
assert not results[0].error, results[0].error
cpu = 0.0
for process in me.children(recursive=True):
    if "resource_tracker" not in " ".join(process.cmdline()):  # multiprocessing's, started with any pool
        times = process.cpu_times()
        cpu += times.user + times.system
print(cpu)
pool.shutdown()
"""


@pytest.mark.skipif("forkserver" not in multiprocessing.get_all_start_methods(), reason="no forkserver here")
def test_a_worker_starts_in_well_under_half_a_second_of_cpu():
    """The forkserver and its first worker until that worker's first point is answered: best of 2 fresh runs
    within 0.5 s of CPU (about 0.33 s now; 0.9 s when the forkserver also imported scipy.linalg and numba)."""
    pytest.importorskip("psutil")
    times = []
    for _ in range(2):
        done = _python(_study_code(_TURNING, _LOBES) + _START_UP)
        assert done.returncode == 0, done.stderr
        times.append(float(done.stdout.strip().splitlines()[-1]))
    assert min(times) <= 0.5, f"a worker's start-up took {min(times):.2f} s of CPU (best of 2)"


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


def test_a_lazy_module_is_imported_at_the_first_use_of_a_name():
    """``chatterlab._lazy.lazy_module``: nothing imported until a name is read; then the real module's
    names, patches of the real module included."""
    done = _python(
        "import sys\nfrom chatterlab._lazy import lazy_module\nlinalg = lazy_module('scipy.linalg')\n"
        "print('scipy.linalg' in sys.modules, repr(linalg))\n"
        "import scipy.linalg\nscipy.linalg.eig = 'patched'\n"
        "print('scipy.linalg' in sys.modules, linalg.eig, linalg.solve is sys.modules['scipy.linalg'].solve)"
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.splitlines() == [
        "False <lazy module 'scipy.linalg' (not imported yet)>",
        "True patched True",
    ]
