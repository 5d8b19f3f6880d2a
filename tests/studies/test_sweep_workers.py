"""The runner's handling of a pool that is already broken when a batch is submitted."""

from concurrent.futures import Executor, Future
from concurrent.futures.process import BrokenProcessPool

import numpy as np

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
