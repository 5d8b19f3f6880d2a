"""The runner's local workers: how they start, and a pool that is already broken when a batch is submitted."""

import importlib.util
import multiprocessing
import os
from concurrent.futures import Executor, Future
from concurrent.futures.process import BrokenProcessPool

import numpy as np
import pytest

from chatterlab.studies import execute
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


@pytest.mark.skipif("forkserver" not in multiprocessing.get_all_start_methods(), reason="no forkserver here")
def test_local_workers_are_forks_of_a_forkserver_that_imported_what_they_need():
    """Each local worker is forked from a server that imported the point's modules once (no spawn, no imports)."""
    pool = execute._local_pool(2)
    try:
        parents = {pool.submit(os.getppid).result() for _ in range(4)}
        # eval is a builtin: unpickling it in the worker imports nothing of chatterlab
        loaded = pool.submit(eval, f"[m in __import__('sys').modules for m in {list(execute.WORKER_MODULES)}]").result()
        # numba's envelope kernel comes loaded, compiled (its first call cost each spawned worker ~0.3 s)
        kernel = "__import__('sys').modules.get('chatterlab.process._envelope_kernel')"
        compiled = pool.submit(eval, f"{kernel} is not None and len({kernel}.envelope_kernel.signatures)").result()
    finally:
        pool.shutdown()
    assert os.getpid() not in parents and len(parents) == 1  # their parent is the forkserver, not this process
    optional = {"chatterlab.process._envelope_kernel": importlib.util.find_spec("numba") is not None}
    assert loaded == [optional.get(name, True) for name in execute.WORKER_MODULES]
    assert compiled == (1 if optional["chatterlab.process._envelope_kernel"] else False)
