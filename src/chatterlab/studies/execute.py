"""Running a study on any ``concurrent.futures.Executor``: local processes or a Dask cluster.

``run_sweep`` evaluates every unfinished point of a :class:`~chatterlab.studies.Sweep` and writes
each batch to the study's store as soon as it returns (see :mod:`chatterlab.studies.store`):

* **executor** — ``ProcessPoolExecutor`` by default, its workers forked from a forkserver that
  imported what a point needs (:data:`chatterlab.studies._workers.WORKER_MODULES`; spawned where the platform has no
  forkserver); ``workers=0`` evaluates in
  the calling process; ``scheduler="tcp://HOST:PORT"`` (or the environment variable
  ``DASK_SCHEDULER_ADDRESS`` when ``workers`` is not given) runs on an existing Dask cluster through
  ``distributed.Client(address).get_executor()``; or pass any ``executor=``.
* **batching** — the first pending points are evaluated in the calling process to measure the
  cost of a point; tasks then hold enough points for about ``target_task_s`` (1 s) each, but at
  most a quarter of each worker's share of the points left, down to ~50 ms of work at the end, so
  that no worker idles long while another finishes a large last batch.  Local workers get one
  point each before that measurement, submitted from a thread (the first submission to a forkserver
  waits until the server has imported its preload), so that their start-up (the forkserver's
  imports, first point) overlaps it instead of following it; their next batches are queued at once
  after it, and the calling process evaluates points from the study's end, in chunks of ~50 ms,
  until the first worker has answered (at most 1 s of CPU: see ``_WHILE_STARTING_MAX_S``).
* **compiled model** — each process compiles the study's base model once
  (:class:`~chatterlab.studies.evaluate.PointModels`, kept per study hash) and builds each point's
  model from it; a task carries only its points' values besides the small study data.
* **BLAS threads** — one per worker, so that N workers use N cores.  A worker process has
  already imported numpy when its initialiser runs (unpickling the initialiser imports
  chatterlab), and OpenBLAS/MKL read their thread count only when they load; therefore the
  forkserver, which loads numpy for all local workers, starts with ``OMP_NUM_THREADS=1`` etc. (set
  in ``os.environ`` only while it starts, so that other threads of the caller's process do not
  inherit them), and the initialiser also calls ``threadpoolctl.threadpool_limits(1)`` (which changes
  the loaded library) when threadpoolctl is installed.  Dask's nanny spawns its workers with these
  variables set to 1 already (config ``distributed.nanny.pre-spawn-environ``).  Points
  evaluated in the calling process run inside ``threadpool_limits(1)``, restored afterwards.
* **failures** — an exception of a point is stored as that point's error, the warnings of a
  point as its warning (the first one and their number); a lost worker
  (``BrokenProcessPool``, Dask's ``KilledWorker``) re-runs the batch, up to ``max_retries``
  times, on a fresh pool for local processes; Dask reschedules tasks of a lost worker itself.
* **progress** — a bar with rate and ETA on stderr when it is a terminal (``progress=None``).
"""

from __future__ import annotations

import contextlib
import importlib
import math
import os
import queue
import sys
import threading
import time
import warnings
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, CancelledError, Executor, Future, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from chatterlab.errors import ConfigError, ModelError
from chatterlab.studies._workers import (
    BLAS_THREAD_VARIABLES,
    COMPILED_ENVELOPE,
    _local_pool,
    _single_blas_thread_here,
    compiled_envelope_pays,
    pin_blas_threads,
    start_forkserver,
)
from chatterlab.studies.evaluate import PointModels, Record, evaluate_machine, evaluate_model
from chatterlab.studies.store import STORE_NAME, PointResult, SweepStore

__all__ = ["RunSummary", "run_sweep", "pin_blas_threads", "BLAS_THREAD_VARIABLES"]

Evaluator = Callable[..., dict]
_WHILE_STARTING_S = 0.05  # CPU time of a chunk this process evaluates while its local workers start, s
# At most this much CPU time in those chunks, s: only a slow start (a loaded machine) reaches it — the
# forkserver and its first worker answer after ~0.35 s of CPU.  It stays below what would make this process
# load the compiled envelope (process's rule: ~70 million lobe points in numpy, ~3 s of 2-mode points),
# which this one no longer needs once its workers run; on a core they need.
_WHILE_STARTING_MAX_S = 1.0
_LEAST_TASK_S = 0.05  # CPU time of the smallest batch at a run's end (its pickling and storing ~1 ms), s


@dataclass(frozen=True, eq=False)
class _Task:
    """A batch of points and everything a worker needs to evaluate them (pickled).

    ``study_key`` (the study's hash) names the compiled model of :func:`_point_models`, which each
    process builds from ``model_data`` at its first batch of the study and keeps.
    """

    study_key: str
    model_data: dict
    paths: tuple[str, ...]
    record: Record
    source: str
    builder: str
    evaluate: Evaluator
    indices: tuple[int, ...]
    values: np.ndarray  # (n_batch, n_parameters)


_POINT_MODELS: dict[str, PointModels] = {}  # per process: the compiled model of the last studies run here
_POINT_MODELS_KEPT = 2


def _point_models(task: _Task) -> PointModels:
    """The compiled base model of ``task``'s study, parsed and checked once per process."""
    models = _POINT_MODELS.get(task.study_key)
    if models is None:
        models = PointModels(task.model_data, task.paths, builder=task.builder, source=task.source)
        _POINT_MODELS[task.study_key] = models
        while len(_POINT_MODELS) > _POINT_MODELS_KEPT:
            _POINT_MODELS.pop(next(iter(_POINT_MODELS)))
    return models


def _checked(outputs: dict, record: Record) -> dict[str, np.ndarray]:
    """The outputs as float arrays of the record's shapes; ModelError if one is missing or misshapen."""
    checked = {}
    for column in record.columns():
        if column not in outputs:
            raise ModelError(f"evaluation: output {column!r} missing; got {sorted(outputs)}")
        value = np.asarray(outputs[column], dtype=float)
        if value.shape != record.shape(column):
            raise ModelError(f"evaluation: output {column!r} has shape {value.shape}, expected {record.shape(column)}")
        checked[column] = value
    return checked


def _evaluate_batch(task: _Task) -> list[PointResult]:
    """Evaluate the points of ``task``; an exception of one point becomes its error message.

    Warnings are caught per point and stored with it (the first one and their number) instead of
    being printed by every worker for every point.
    """
    results = []
    models = _point_models(task)
    for index, values in zip(task.indices, task.values):
        start = time.perf_counter()
        source = f"{task.source} [point {index}]"
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                if task.evaluate is evaluate_model:  # the library's chain: the model from the compiled template
                    outputs = evaluate_machine(models.build(values.tolist(), source=source), task.record, source=source)
                else:  # a caller's evaluation gets the point's data
                    data = models.data_at(values.tolist())
                    outputs = task.evaluate(data, task.record, builder=task.builder, source=source)
                outputs, error = _checked(outputs, task.record), ""
            except Exception as exc:  # noqa: BLE001 - any failure of one point is that point's result
                outputs, error = {}, f"{type(exc).__name__}: {exc}"
        warning = ""
        if caught:
            more = f" (+{len(caught) - 1} more)" if len(caught) > 1 else ""
            warning = f"{caught[0].category.__name__}: {caught[0].message}{more}"
        results.append(PointResult(index, outputs, error, time.perf_counter() - start, warning))
    return results


class _InlineExecutor(Executor):
    """Runs each task at submission, in the calling process (``workers=0``)."""

    def submit(self, fn, /, *args, **kwargs) -> Future:
        future: Future = Future()
        try:
            future.set_result(fn(*args, **kwargs))
        except BaseException as exc:  # noqa: BLE001 - delivered through the future
            future.set_exception(exc)
        return future


@dataclass(frozen=True)
class RunSummary:
    """What one call of :func:`run_sweep` did.

    Attributes
    ----------
    store : Path — the study's HDF5 store
    n_points : int — points of the study
    n_already : int — points finished before this run (not recomputed)
    n_computed : int — points evaluated by this run (finished or failed)
    n_failed : int — points of this run that raised (their messages are in the store)
    n_warned : int — points of this run whose evaluation warned (the first warning is in the store)
    n_retried_batches : int — batches re-run after a lost worker
    batch_size : int — points per task
    seconds : float — wall time of the run, s
    """

    store: Path
    n_points: int
    n_already: int
    n_computed: int
    n_failed: int
    n_warned: int
    n_retried_batches: int
    batch_size: int
    seconds: float

    @property
    def points_per_s(self) -> float:
        return self.n_computed / self.seconds if self.seconds > 0 else math.nan

    def to_dict(self) -> dict:
        out = dict(vars(self))
        out["store"] = str(self.store)
        out["points_per_s"] = self.points_per_s
        return out


class _Progress:
    """``[#####.....] 1200/5000  85.3 pt/s  ETA 44 s`` on stderr, redrawn at most 10 times a second."""

    def __init__(self, total: int, done: int, enabled: bool) -> None:
        self.total, self.done, self.enabled = total, done, enabled
        self._start_done, self._start, self._last = done, time.perf_counter(), 0.0

    def advance(self, n: int) -> None:
        self.done += n
        now = time.perf_counter()
        if self.enabled and (now - self._last > 0.1 or self.done >= self.total):
            self._last = now
            rate = (self.done - self._start_done) / max(now - self._start, 1e-9)
            eta = (self.total - self.done) / rate if rate > 0 else math.inf
            filled = int(30 * self.done / max(self.total, 1))
            sys.stderr.write(
                f"\r[{'#' * filled}{'.' * (30 - filled)}] {self.done}/{self.total}  {rate:.1f} pt/s  ETA {_duration(eta)} "
            )
            sys.stderr.flush()

    def close(self) -> None:
        if self.enabled:
            sys.stderr.write("\n")
            sys.stderr.flush()


def _duration(seconds: float) -> str:
    if not math.isfinite(seconds):
        return "?"
    if seconds < 60:
        return f"{seconds:.0f} s"
    if seconds < 3600:
        return f"{seconds // 60:.0f} min {seconds % 60:02.0f} s"
    return f"{seconds // 3600:.0f} h {seconds % 3600 // 60:02.0f} min"


@contextlib.contextmanager
def _executor_for(
    workers: int | None, scheduler: str | None, n_points: int = 0
) -> Iterator[tuple[Executor, int, Callable | None]]:
    """(executor, number of workers, factory of a fresh executor or None) for the options and a run of
    ``n_points`` points."""
    if scheduler and workers is not None:
        raise ConfigError("--workers and --scheduler: give one (the cluster has its own workers)")
    # An explicit number of local workers wins over the environment's scheduler.
    address = scheduler or (os.environ.get("DASK_SCHEDULER_ADDRESS") if workers is None else None)
    if address:
        try:
            from distributed import Client
        except ImportError:
            raise ConfigError("--scheduler: needs dask.distributed: pip install 'chatterlab[cluster]'") from None
        try:  # the connect timeout is dask's (distributed.comm.timeouts.connect, 30 s by default)
            client = Client(address, set_as_default=False)
        except OSError as exc:
            raise ConfigError(f"--scheduler {address}: cannot reach the Dask scheduler ({exc})") from None
        with client:
            n = max(1, len(client.scheduler_info().get("workers", {})))
            yield client.get_executor(pure=False), n, None
        return
    n = (os.cpu_count() or 1) if workers is None else workers
    if isinstance(n, bool) or not isinstance(n, int) or n < 0:
        raise ConfigError(f"--workers: expected an integer >= 0 (0: in this process), got {workers!r}")
    if n == 0:
        # this process is the only worker: it loads the compiled envelope first where the whole run pays for it,
        # as a forkserver would (else process's own rule could load it near the run's end, when it no longer pays)
        if compiled_envelope_pays(n_points):
            importlib.import_module(COMPILED_ENVELOPE)
        with _single_blas_thread_here():
            yield _InlineExecutor(), 1, None
        return
    pool = _local_pool(n, n_points, start=False)  # run_sweep starts its forkserver when there is work
    holder = {"pool": pool}

    def fresh() -> Executor:
        holder["pool"].shutdown(wait=False, cancel_futures=True)
        holder["pool"] = _local_pool(n, n_points)
        return holder["pool"]

    try:
        yield pool, n, fresh
    finally:
        holder["pool"].shutdown(wait=True, cancel_futures=True)


def _lost_worker(exc: BaseException) -> bool:
    """True for failures of the infrastructure, not of a point (those are caught in the batch)."""
    if isinstance(exc, (BrokenProcessPool, CancelledError)):
        return True
    return type(exc).__name__ in {"KilledWorker", "CommClosedError"}  # dask.distributed, not imported here


def run_sweep(
    sweep,
    out_dir: str | os.PathLike,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    executor: Executor | None = None,
    batch_size: int | None = None,
    target_task_s: float = 1.0,
    max_retries: int = 3,
    progress: bool | None = None,
    on_batch: Callable[[int, int], None] | None = None,
    evaluate: Evaluator = evaluate_model,
) -> RunSummary:
    """Evaluate every unfinished point of ``sweep``, storing results in ``out_dir/study.h5``.

    Parameters
    ----------
    sweep : Sweep
    out_dir : path — folder of the store (created if missing); re-running resumes.
    workers : int, optional — local worker processes (default: CPU count; 0: this process).
    scheduler : str, optional — Dask scheduler address (default ``$DASK_SCHEDULER_ADDRESS``).
    executor : Executor, optional — use this executor as is (then ``workers``/``scheduler`` unused).
    batch_size : int, optional — points per task (default: measured, see module docstring).
    target_task_s : float — aimed duration of one task, s.
    max_retries : int — re-runs of a batch whose worker was lost before its points count as failed.
    progress : bool, optional — draw the progress bar (default: when stderr is a terminal).
    on_batch : callable(n_done, n_points), optional — called after each stored batch (an
        exception raised there stops the run; the store stays consistent and resumable).
    evaluate : callable(data, record, *, builder, source) -> dict — a point's evaluation (picklable).
    """
    start = time.perf_counter()
    folder = Path(out_dir)
    if batch_size is not None and (isinstance(batch_size, bool) or not isinstance(batch_size, int) or batch_size < 1):
        raise ConfigError(f"batch_size: expected an integer >= 1, got {batch_size!r}")
    points = sweep.points()
    with contextlib.ExitStack() as stack:
        # The workers first: an unreachable scheduler or a bad --workers leaves no folder and no store.
        if executor is None:
            pool, n_workers, fresh = stack.enter_context(_executor_for(workers, scheduler, sweep.n_points))
        else:
            pool, n_workers, fresh = executor, max(1, workers or 1), None
        folder.mkdir(parents=True, exist_ok=True)
        store = stack.enter_context(SweepStore(folder / STORE_NAME, sweep))
        pending = store.pending()
        n_already = sweep.n_points - pending.size
        show = sys.stderr.isatty() if progress is None else bool(progress)
        bar = _Progress(sweep.n_points, n_already, show and pending.size > 0)
        counts = {"computed": 0, "failed": 0, "warned": 0, "retried": 0}

        def make_task(indices: Sequence[int]) -> _Task:
            idx = tuple(int(i) for i in indices)
            return _Task(
                f"{sweep.study_hash} {sweep.source}",
                dict(sweep.model_data),
                sweep.paths,
                sweep.record,
                sweep.source,
                sweep.builder,
                evaluate,
                idx,
                points[list(idx)],
            )

        def store_batch(results: list[PointResult]) -> None:
            store.write(results)
            counts["computed"] += len(results)
            counts["failed"] += sum(1 for r in results if r.error)
            counts["warned"] += sum(1 for r in results if r.warning)
            bar.advance(len(results))
            if on_batch is not None:
                on_batch(n_already + counts["computed"], sweep.n_points)

        max_in_flight = 2 * n_workers + 1
        size = batch_size or 1
        # Local workers start (forkserver's imports, fork, first point) while this process measures the
        # cost of a point: one single-point batch each, submitted from a thread before the probe.
        probe = pending[: min(2, pending.size)]
        first = [pending[k : k + 1] for k in range(probe.size, min(probe.size + n_workers, pending.size))]
        if fresh is not None and pending.size:
            start_forkserver()  # in the workers' environment (not the first submission, in the runner's)
        submitter = _Submitter(pool, make_task, first) if fresh is not None else None
        if submitter is None:
            first = []
        try:
            # Measure a point's cost in this process (the second point: the first pays for imports), in
            # CPU time: the workers starting meanwhile, or other jobs, must not make it look dearer.
            for i in probe:
                t0 = time.process_time()
                with _single_blas_thread_here():
                    results = _evaluate_batch(make_task([i]))
                cost = time.process_time() - t0
                store_batch(results)
            pending = pending[probe.size + len(first) :]
            if batch_size is None and pending.size:
                by_cost = max(1, round(target_task_s / max(cost, 1e-6)))
                size = max(1, min(by_cost, math.ceil(pending.size / (4 * n_workers))))
                least = max(1, round(_LEAST_TASK_S / max(cost, 1e-6)))
                batches = _guided_batches(pending, size, min(least, size), n_workers)
            else:
                batches = [pending[k : k + size] for k in range(0, pending.size, size)]
            started: dict[Future, tuple[np.ndarray, int]] = {}
            if submitter is not None:
                # The workers' next batches are queued now (as many as _drive keeps in flight), so that
                # they never wait on this process, whose next point may take long (e.g. its first one on
                # the compiled envelope, ~0.6 s); it evaluates points from the end of the study, in
                # chunks of ~50 ms, until a worker answers (its start: the forkserver's imports, ~0.3-1 s
                # of CPU, and its first point).
                submitter.submit(batches[:max_in_flight])
                batches = batches[max_in_flight:]
                chunk = max(1, round(_WHILE_STARTING_S / max(cost, 1e-6))) if batches else 1
                until = time.process_time() + _WHILE_STARTING_MAX_S
                with _single_blas_thread_here():
                    while batches and not submitter.any_done() and time.process_time() < until:
                        last = batches.pop()
                        if last.size > chunk:
                            batches.append(last[:-chunk])
                            last = last[-chunk:]
                        store_batch(_evaluate_batch(make_task(last.tolist())))
                started = submitter.close()
            if batches or started:
                _drive(pool, fresh, batches, make_task, store_batch, counts, max_in_flight, max_retries, started)
        finally:
            if submitter is not None:
                submitter.close()
            bar.close()
    return RunSummary(
        folder / STORE_NAME,
        sweep.n_points,
        int(n_already),
        counts["computed"],
        counts["failed"],
        counts["warned"],
        counts["retried"],
        int(size),
        time.perf_counter() - start,
    )


class _Submitter:
    """Submits batches to a pool from a thread, in order: the first submission to a forkserver pool starts
    its worker and waits until the server has imported its preload (~0.3 s, ~0.9 s with the compiled
    envelope), which the calling process spends evaluating points instead.

    A submission that fails gives a future holding the exception (:func:`_drive` repairs a broken
    pool, and raises anything else).
    """

    def __init__(self, pool: Executor, make_task: Callable[[Sequence[int]], _Task], batches: list[np.ndarray]) -> None:
        self._pool, self._make_task = pool, make_task
        self._queue: queue.SimpleQueue[np.ndarray | None] = queue.SimpleQueue()
        self._started: dict[Future, tuple[np.ndarray, int]] = {}
        self._thread = threading.Thread(target=self._run, name="chatterlab-submit", daemon=True)
        self.submit(batches)
        self._thread.start()

    def submit(self, batches: list[np.ndarray]) -> None:
        """Submit ``batches`` after those given before."""
        for batch in batches:
            self._queue.put(batch)

    def any_done(self) -> bool:
        """Whether a submitted batch has finished (its worker has started)."""
        return any(future.done() for future in list(self._started))

    def close(self) -> dict[Future, tuple[np.ndarray, int]]:
        """Wait until every batch is submitted: ``{future: (batch, tries)}`` of all of them."""
        if self._thread.is_alive():
            self._queue.put(None)
            self._thread.join()
        return self._started

    def _run(self) -> None:
        while (batch := self._queue.get()) is not None:
            try:
                future = self._pool.submit(_evaluate_batch, self._make_task(batch.tolist()))
            except Exception as exc:  # noqa: BLE001 - delivered through the future
                future = Future()
                future.set_exception(exc)
            self._started[future] = (batch, 0)


def _guided_batches(pending: np.ndarray, size: int, least: int, n_workers: int) -> list[np.ndarray]:
    """``pending`` in batches of ``size`` points that shrink, towards the end, to ``least``.

    A batch holds at most a quarter of each worker's share of the points left (guided
    self-scheduling), so that the last batches are small: when the first worker runs out of work,
    the others have about ``least`` points left each, instead of up to a whole batch (a quarter of
    a worker's share of the run) while it idles.  Each batch costs the calling process ~1–3 ms
    (pickling, the store's write), taken from the workers' cores: ~25 batches for 2 workers.
    """
    batches, k = [], 0
    while k < pending.size:
        left = pending.size - k
        n = max(least, min(size, math.ceil(left / (4 * n_workers))))
        batches.append(pending[k : k + n])
        k += n
    return batches


def _drive(
    pool, fresh, batches, make_task, store_batch, counts, max_in_flight: int, max_retries: int, started=None
) -> None:
    """Keep up to ``max_in_flight`` batches submitted; store each as it completes.

    ``started``: batches already submitted, ``{future: (point indices, tries)}``.
    """
    queue = list(reversed(batches))
    in_flight: dict[Future, tuple[np.ndarray, int]] = dict(started or {})

    def submit(batch: np.ndarray, tries: int) -> None:
        try:
            future = pool.submit(_evaluate_batch, make_task(batch))
        except BrokenProcessPool as exc:  # the pool broke before this batch went out: a failure of it, below
            future = Future()
            future.set_exception(exc)
        in_flight[future] = (batch, tries)

    try:
        while queue or in_flight:
            while queue and len(in_flight) < max_in_flight:
                submit(queue.pop(), 0)
            done, _ = wait(in_flight, return_when=FIRST_COMPLETED)
            for future in done:
                if future not in in_flight:  # already resubmitted after a broken pool
                    continue
                batch, tries = in_flight.pop(future)
                try:
                    exc = future.exception()
                except CancelledError as cancelled:  # e.g. Dask cancelled it: run it again
                    exc = cancelled
                if exc is None:
                    store_batch(future.result())
                    continue
                if not _lost_worker(exc):
                    raise exc
                if isinstance(exc, BrokenProcessPool):
                    if fresh is None:  # a caller's executor: the caller owns its repair
                        raise exc
                    # Every batch of a broken pool fails; resubmit them all to a fresh pool.
                    pool = fresh()
                    resubmit = [(b, t) for b, t in in_flight.values()] + [(batch, tries)]
                    in_flight.clear()
                else:
                    resubmit = [(batch, tries)]
                for b, t in resubmit:
                    counts["retried"] += 1
                    if t + 1 > max_retries:
                        message = f"{type(exc).__name__}: worker lost {max_retries + 1} times on this batch"
                        store_batch([PointResult(int(i), {}, message) for i in b])
                    else:
                        submit(b, t + 1)
    finally:
        for future in in_flight:
            future.cancel()
