"""One BLAS thread for small dense problems: :func:`small_blas`.

OpenBLAS starts as many threads as there are cores and uses them even for a 182 × 182
eigenproblem, where starting and synchronising the threads costs far more than the arithmetic:
on a 2-core PC the cross slide's eigensolution was 7× slower than on one thread and
``chatterlab paper`` took 92 s instead of 24 s.  The library's hot paths (eigensolutions, FRFs,
delay-equation roots, drive coupling) therefore run inside ``small_blas(n)``, which limits every
BLAS library loaded in the process to one thread while ``n`` (the matrix dimension) is at most
:data:`SMALL_BLAS_MAX_SIZE`, and restores the previous counts on leaving.

It is cheap to enter: the :class:`threadpoolctl.ThreadpoolController` (≈ 4 ms to build, as much
as ``threadpool_limits()`` costs on each call) is built once, at the first use, and its library
controllers are set directly; nested uses only count their depth, and the outermost one sets and
restores the thread counts (≈ 35 µs; ≈ 2 µs when they are at one thread already).  The limit is
process-wide (BLAS has no per-thread setting), so concurrent Python threads share it until the
last of them leaves.
"""

from __future__ import annotations

import threading
from contextlib import ContextDecorator
from typing import Protocol

__all__ = ["small_blas", "SMALL_BLAS_MAX_SIZE"]

#: Largest matrix dimension run on one BLAS thread.  Below ~1000 the threads of OpenBLAS cost
#: more than they save on a PC's few cores: on 2 cores an eigensolution of n = 182 was 1.3× slower
#: with them when idle (7× in issue 11's measurement) and 8–100× slower at n = 182–1200 when the
#: cores were shared with other work.
#: −1 switches the limit off (benchmarks/blas_threads.py compares both).
SMALL_BLAS_MAX_SIZE = 1000


class _ThreadedLibrary(Protocol):
    """What is used of a threadpoolctl library controller."""

    def get_num_threads(self) -> int: ...

    def set_num_threads(self, num_threads: int) -> object: ...


_lock = threading.Lock()
_depth = 0
_restore: list[tuple[_ThreadedLibrary, int]] = []  # (library, its thread count) set to 1 by the outermost block
_libraries: tuple[_ThreadedLibrary, ...] | None = None


def _blas_libraries() -> tuple[_ThreadedLibrary, ...]:
    """threadpoolctl's controllers of the process's BLAS libraries (numpy's and scipy's OpenBLAS)."""
    global _libraries
    if _libraries is None:
        import numpy.linalg  # noqa: F401 - load the BLAS libraries before threadpoolctl looks for them
        import scipy.linalg  # noqa: F401
        from threadpoolctl import ThreadpoolController

        _libraries = tuple(ThreadpoolController().select(user_api="blas").lib_controllers)
    return _libraries


class small_blas(ContextDecorator):
    """Context manager and decorator: one BLAS thread inside, for matrices of dimension ≤ ``size``.

    ``size`` is the dimension of the largest dense matrix of the block (None: small by
    assumption); above :data:`SMALL_BLAS_MAX_SIZE` the block runs with the threads it has.
    Re-entrant: only the outermost block sets and restores the thread counts, and only of the
    libraries not at one thread already (with ``OPENBLAS_NUM_THREADS=1`` it costs ~2 µs).
    """

    def __init__(self, size: int | None = None) -> None:
        self.size = 0 if size is None else int(size)
        self.active = False

    def __enter__(self) -> small_blas:
        global _depth
        self.active = self.size <= SMALL_BLAS_MAX_SIZE
        if not self.active:
            return self
        with _lock:
            if _depth == 0:
                for lib in _blas_libraries():
                    threads = lib.get_num_threads()
                    if threads != 1:
                        lib.set_num_threads(1)
                        _restore.append((lib, threads))
            _depth += 1
        return self

    def __exit__(self, *exc) -> None:
        global _depth
        if not self.active:
            return
        with _lock:
            _depth -= 1
            if _depth == 0:
                while _restore:
                    lib, threads = _restore.pop()
                    lib.set_num_threads(threads)
