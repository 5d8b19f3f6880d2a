"""The runner's local workers: how they start, and a pool that is already broken when a batch is submitted."""

import importlib.util
import multiprocessing
import os
import platform
import subprocess
import sys
from concurrent.futures import Executor, Future
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path

import numpy as np
import pytest

from chatterlab.studies import _workers, execute
from chatterlab.studies.store import PointResult


class _Inline(Executor):
    """Runs each task at submission; ``broken`` makes every submit raise, as a broken process pool does."""

    def __init__(self, broken: bool) -> None:
        self.broken = broken

    def submit(self, fn, /, *args, **kwargs) -> Future:
        if self.broken:
            raise BrokenProcessPool("a child process terminated abruptly")
        future: Future = Future()
        future.set_result(fn(*args, **kwargs))
        return future


def test_a_pool_broken_before_submission_is_replaced_and_every_batch_stored(monkeypatch):
    monkeypatch.setattr(execute, "_evaluate_batch", lambda task: [PointResult(i, {}, "") for i in task])
    pools = []

    def fresh():
        pools.append(_Inline(broken=False))
        return pools[-1]

    stored: list[int] = []
    counts = {"computed": 0, "failed": 0, "warned": 0, "retried": 0}
    batches = [np.array([0, 1]), np.array([2, 3]), np.array([4])]
    execute._drive(
        _Inline(broken=True),
        fresh,
        batches,
        lambda batch: [int(i) for i in batch],
        lambda results: stored.extend(r.index for r in results),
        counts,
        max_in_flight=2,
        max_retries=3,
    )
    assert sorted(stored) == [0, 1, 2, 3, 4]
    assert len(pools) == 1 and counts["retried"] >= 1


def _stop_forkserver() -> None:
    """Stop this process's forkserver, if one runs: the next pool starts one with its own preload."""
    import multiprocessing.forkserver

    server = multiprocessing.forkserver._forkserver
    if server._forkserver_pid is not None:
        server._stop()  # multiprocessing's own stop (used by its tests)


@pytest.mark.skipif("forkserver" not in multiprocessing.get_all_start_methods(), reason="no forkserver here")
@pytest.mark.parametrize("n_points", [10, _workers.COMPILED_PRELOAD_POINTS, 2 * _workers.COMPILED_PRELOAD_POINTS])
def test_local_workers_are_forks_of_a_forkserver_that_imported_what_they_need(n_points):
    """Each local worker is forked from a server that imported the point's modules once (no spawn, no imports);
    numba's envelope kernel comes loaded and compiled where each worker's share of the run is long enough to pay
    its ~0.6 s, else not (two workers here: from twice ``COMPILED_PRELOAD_POINTS`` points)."""
    _stop_forkserver()
    pool = _workers._local_pool(2, n_points)
    try:
        parents = {pool.submit(os.getppid).result() for _ in range(4)}
        # eval is a builtin: unpickling it in the worker imports nothing of chatterlab
        loaded = pool.submit(
            eval, f"[m in __import__('sys').modules for m in {list(_workers.WORKER_MODULES)}]"
        ).result()
        kernel = f"__import__('sys').modules.get({_workers.COMPILED_ENVELOPE!r})"
        compiled = pool.submit(eval, f"{kernel} is not None and len({kernel}.envelope_kernel.signatures)").result()
        numba = pool.submit(eval, "'numba' in __import__('sys').modules").result()
    finally:
        pool.shutdown()
        _stop_forkserver()
    assert os.getpid() not in parents and len(parents) == 1  # their parent is the forkserver, not this process
    assert loaded == [True] * len(_workers.WORKER_MODULES)
    wanted = n_points >= 2 * _workers.COMPILED_PRELOAD_POINTS and importlib.util.find_spec("numba") is not None
    assert compiled == (1 if wanted else False)
    assert numba == wanted


_PAGE_FAULTS_OF_TEMPORARIES = """(lambda resource, np: (lambda before: [(np.ones(1 << 17) + np.ones(1 << 17) * np.ones(1 << 17)).sum() for _ in range(50)]
and resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before)(resource.getrusage(resource.RUSAGE_SELF).ru_minflt))(
__import__("resource"), __import__("numpy"))"""


@pytest.mark.skipif("forkserver" not in multiprocessing.get_all_start_methods(), reason="no forkserver here")
@pytest.mark.skipif(platform.libc_ver()[0] != "glibc", reason="glibc's allocator variables")
def test_local_workers_keep_the_memory_a_point_frees(monkeypatch):
    """A worker computes with three 1 MiB temporaries at once, 50 times: glibc's defaults give them back to the
    kernel each time and fault them in afresh (~24,500 page faults in all); with the workers' allocator
    variables only the first time (~700).  The caller's own environment is left as it was."""
    for name in _workers.ALLOCATOR_VARIABLES:
        monkeypatch.delenv(name, raising=False)
    _stop_forkserver()
    pool = _workers._local_pool(1, 10)
    try:
        environment = pool.submit(
            eval, f"{{n: __import__('os').environ.get(n) for n in {list(_workers.ALLOCATOR_VARIABLES)}}}"
        ).result()
        faults = pool.submit(eval, _PAGE_FAULTS_OF_TEMPORARIES).result()
    finally:
        pool.shutdown()
        _stop_forkserver()
    assert environment == _workers.ALLOCATOR_VARIABLES
    assert faults < 3000
    assert not any(name in os.environ for name in _workers.ALLOCATOR_VARIABLES)


_IN_PROCESS_LOADS = """
import sys
from chatterlab.studies import _workers
from chatterlab.studies.execute import _executor_for
_workers.COMPILED_PRELOAD_POINTS = 20
with _executor_for(0, None, {n_points}):
    print("numba" in sys.modules)
"""


@pytest.mark.skipif(importlib.util.find_spec("numba") is None, reason="numba not installed")
@pytest.mark.parametrize("n_points", [19, 20])
def test_an_in_process_run_loads_the_compiled_envelope_first_where_it_pays(n_points):
    """With ``workers=0`` the calling process is the one worker: a run of at least ``COMPILED_PRELOAD_POINTS``
    points loads numba's envelope before its first point (lowered to 20 here, in a fresh interpreter);
    a shorter one does not (it would pay the import for points it no longer has)."""
    out = subprocess.run(
        [sys.executable, "-c", _IN_PROCESS_LOADS.format(n_points=n_points)],
        capture_output=True,
        text=True,
        check=True,
        env={
            **os.environ,
            "PYTHONPATH": os.pathsep.join([str(Path(_workers.__file__).parents[2]), os.environ.get("PYTHONPATH", "")]),
        },
    )
    assert out.stdout.split() == [str(n_points >= 20)]
