"""How local workers start: the forkserver's preload and environment, a worker's initialiser (one BLAS thread, no
life beyond its runner's), and the calling process's own BLAS limit.  Used by :mod:`chatterlab.studies.execute`.

A local worker's start-up is on the critical path of every parallel run (issue 17): the calling process
evaluates points alone until a worker answers, so for W seconds of points and S of start-up two workers
give at most 2W/(W + S) of one.  Every worker is therefore a fork of one forkserver that imported what
a point needs once (:data:`WORKER_MODULES`, ~0.3 s of CPU), and heavier libraries are imported only
by the points that use them.
"""

from __future__ import annotations

import contextlib
import importlib.util
import multiprocessing
import multiprocessing.connection
import multiprocessing.context
import multiprocessing.forkserver
import os
import threading
from collections.abc import Iterator
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

BLAS_THREAD_VARIABLES = (
    "OMP_NUM_THREADS",
    "OPENBLAS_NUM_THREADS",
    "MKL_NUM_THREADS",
    "BLIS_NUM_THREADS",
    "VECLIB_MAXIMUM_THREADS",
    "NUMEXPR_NUM_THREADS",
)


#: glibc's allocator in the local workers (read once, at a process's start: the forkserver's, which its forks
#: keep).  By default it returns a freed block of more than 128 KiB to the kernel at once (its mmap and trim
#: thresholds), so every numpy temporary of that size — a point's lobe speeds (n_lobes × n_freq) and
#: their envelope — is mapped and zero-filled afresh, page by page, at every point: ~0.5 ms of a 2-mode
#: point's ~2 ms in numpy (``benchmarks/sweep.py``).  A worker evaluates the same kind of point thousands
#: of times, so it keeps up to 64 MiB of freed memory for the next one; a value the caller set is kept.
ALLOCATOR_VARIABLES = {"MALLOC_MMAP_THRESHOLD_": str(16 << 20), "MALLOC_TRIM_THRESHOLD_": str(64 << 20)}


def pin_blas_threads() -> None:
    """Limit this process's BLAS/OpenMP to one thread for good (the local workers' initialiser).

    The environment variables reach libraries loaded later and child processes; threadpoolctl,
    if installed, also limits the libraries already loaded.
    """
    for name in BLAS_THREAD_VARIABLES:
        os.environ[name] = "1"
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:
        return
    threadpool_limits(1)


def _exit_with_parent() -> None:
    """End this worker process as soon as the process that spawned it has died.

    A ``ProcessPoolExecutor`` worker waits for its next task on a pipe whose write end it holds
    itself, so a runner killed with ``kill -9`` (no chance to shut its pool down) would leave
    its workers waiting forever.  A daemon thread waits on the parent's sentinel, which becomes
    ready when the parent is gone, and exits at once (a task in progress is lost with its runner
    anyway; the store keeps only what the runner wrote).
    """
    parent = multiprocessing.parent_process()
    if parent is None:  # not a spawned child: nothing to watch
        return

    def watch() -> None:
        multiprocessing.connection.wait([parent.sentinel])
        os._exit(1)

    threading.Thread(target=watch, name="chatterlab-exit-with-parent", daemon=True).start()


def _init_local_worker() -> None:
    """Initialiser of the local workers: one BLAS thread, and no life beyond the runner's."""
    pin_blas_threads()
    _exit_with_parent()


@contextlib.contextmanager
def _single_blas_thread_here() -> Iterator[None]:
    """One BLAS thread in the calling process while the block runs (when threadpoolctl is installed)."""
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:
        yield
        return
    with threadpool_limits(1):
        yield


def _site_folders() -> set[str]:
    """The site-packages folders of this interpreter (resolved)."""
    import site

    folders = [*site.getsitepackages(), site.getusersitepackages()]
    return {str(Path(folder).resolve()) for folder in folders}


@contextlib.contextmanager
def _worker_environment() -> Iterator[None]:
    """The environment of the local workers' forkserver, in ``os.environ`` while it starts; restored after.

    The BLAS thread variables are 1 (numpy, loaded by the preload, reads them once); glibc's allocator
    keeps what a point frees (:data:`ALLOCATOR_VARIABLES`).  ``PYTHONPATH`` begins with the folder this
    process imported chatterlab from: the forkserver (:func:`_worker_context`) imports its preload
    before it learns this process's ``sys.path``, and must import the same chatterlab.
    """
    names = (*BLAS_THREAD_VARIABLES, *ALLOCATOR_VARIABLES, "PYTHONPATH")
    saved = {name: os.environ.get(name) for name in names}
    os.environ.update({name: "1" for name in BLAS_THREAD_VARIABLES})
    os.environ.update({name: value for name, value in ALLOCATOR_VARIABLES.items() if saved[name] is None})
    root = str(Path(__file__).resolve().parents[2])  # the folder holding the chatterlab package
    if root not in _site_folders():  # an installed chatterlab: the forkserver finds the same one
        os.environ["PYTHONPATH"] = os.pathsep.join([root, *([saved["PYTHONPATH"]] if saved["PYTHONPATH"] else [])])
    try:
        yield
    finally:
        for name, value in saved.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value


#: What every point imports (the forkserver imports them once, every local worker is a fork of it):
#: the runner, the model loader, lobes and milling.  ``tests/test_import_time.py`` checks that a point of
#: each study kind imports nothing else and that the forkserver's start-up stays cheap (~0.3 s of CPU).
#: Heavier libraries are imported by the points that use them: scipy.linalg (~0.1 s) by milling and
#: by eigensolutions, a built-in model (``chatterlab.models``, ~0.1 s) by its points, which cost far more.
WORKER_MODULES = (
    "chatterlab.studies.execute",
    "chatterlab.io",
    "chatterlab.process",
    "chatterlab.process.milling",
    "threadpoolctl",
)
#: The compiled envelope (numba; its import and first call from numba's cache ~0.6 s of CPU, twice the
#: rest of the preload, on the path to the first worker's answer), preloaded where each worker's share of
#: the run is at least :data:`COMPILED_PRELOAD_POINTS` points: the numpy envelope costs the cheapest
#: recorded point (a 2-mode model, ~22,000 lobe points on 60 speeds) ~0.2 ms more (1.11 against 0.92 ms
#: a point, best of 12 loops), so the load pays for itself from ~3,000 points a worker (~4,500 where a
#: loaded machine makes it ~0.9 s) — ``process``'s own rule takes it in a process that has enveloped
#: ~70 million lobe points in numpy.  Smaller shares start without it: a 3,000-point run, with one worker too.
COMPILED_ENVELOPE = "chatterlab.process._envelope_kernel"
COMPILED_PRELOAD_POINTS = 4000


def compiled_envelope_pays(points_per_worker: int) -> bool:
    """Whether a process that evaluates ``points_per_worker`` points should load the compiled envelope first
    (numba installed, and the share at least :data:`COMPILED_PRELOAD_POINTS`)."""
    return points_per_worker >= COMPILED_PRELOAD_POINTS and importlib.util.find_spec("numba") is not None


def _preload(points_per_worker: int) -> list[str]:
    """What the forkserver imports when each worker evaluates ``points_per_worker`` points: :data:`WORKER_MODULES`,
    and the compiled envelope where it pays (:func:`compiled_envelope_pays`)."""
    return [*WORKER_MODULES, *([COMPILED_ENVELOPE] if compiled_envelope_pays(points_per_worker) else [])]


def _worker_context(points_per_worker: int = 0, *, start: bool = True) -> multiprocessing.context.BaseContext:
    """``forkserver`` with :func:`_preload` (Linux), started now unless ``start`` is false (then
    :func:`start_forkserver` or the pool's first submission starts it); else ``spawn``.

    A spawned worker starts a fresh interpreter and imports chatterlab, numpy and more itself,
    ~0.5 s of CPU per worker and per fresh pool; a forkserver pays that once, and each worker is a
    fork of it, ready in milliseconds.  A plain ``fork`` of the runner is not safe: the runner has
    threads (the pool's own manager thread, BLAS), the forkserver has none.  The forkserver is
    started here, in :func:`_worker_environment`, so that only it (and its forks) see that
    environment; a server started earlier keeps its own preload and environment.  Spawned workers get
    their BLAS limit from their initialiser (:func:`pin_blas_threads`) and their path from the runner.
    """
    if "forkserver" not in multiprocessing.get_all_start_methods():
        return multiprocessing.get_context("spawn")
    context = multiprocessing.get_context("forkserver")
    context.set_forkserver_preload(_preload(points_per_worker))
    if start:
        start_forkserver()
    return context


def start_forkserver() -> None:
    """Start this process's forkserver, in :func:`_worker_environment`, unless it runs (or the platform has
    none).  It does not wait for the server's preload: the pool's first submission does."""
    if "forkserver" in multiprocessing.get_all_start_methods():
        with _worker_environment():
            multiprocessing.forkserver.ensure_running()


def _local_pool(workers: int, n_points: int = 0, *, start: bool = True) -> ProcessPoolExecutor:
    """``workers`` local processes for a run of ``n_points`` points (:func:`_worker_context`)."""
    context = _worker_context(-(-n_points // max(workers, 1)), start=start)
    return ProcessPoolExecutor(workers, mp_context=context, initializer=_init_local_worker)
