"""Benchmark: BLAS threads in the hot paths (issue 11, item 14).

The cross slide's 182-state eigensolution (``modes`` of the coupled system) and the paper's
main loop (``paper_results``, with the sizes of ``chatterlab paper --quick`` unless ``--full``),
each with :func:`chatterlab._threads.small_blas` on (one BLAS thread for small problems, the
default) and off (BLAS's own thread count), in the same run.  Prints the times, the ratio and the
BLAS libraries (threadpoolctl: version, kernel architecture, default thread count).

    .venv/bin/python benchmarks/blas_threads.py [--full] [--repeat 3]

Run it without OPENBLAS_NUM_THREADS (and, where the machine sets them, without
OPENBLAS_CORETYPE/OPENBLAS_L2_SIZE, which select an older kernel):
``env -u OPENBLAS_CORETYPE -u OPENBLAS_L2_SIZE .venv/bin/python benchmarks/blas_threads.py``.
"""

from __future__ import annotations

import argparse
import os

import numpy as np
from _bench import best_of
from threadpoolctl import threadpool_info

from chatterlab import _threads
from chatterlab.dynamics import modes
from chatterlab.models import cross_slide
from chatterlab.models.paper import paper_results


def _timed(fn, repeat: int) -> tuple[float, float]:
    """Best wall time, s, with the limit on and with it off."""
    on, _ = best_of(fn, repeat)
    default = _threads.SMALL_BLAS_MAX_SIZE
    _threads.SMALL_BLAS_MAX_SIZE = -1  # every small_blas block becomes a no-op
    try:
        off, _ = best_of(fn, repeat)
    finally:
        _threads.SMALL_BLAS_MAX_SIZE = default
    return on, off


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--full", action="store_true", help="the paper's full sizes (default: those of --quick)")
    parser.add_argument("--repeat", type=int, default=3, help="best of this many eigensolutions")
    args = parser.parse_args()

    for name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_CORETYPE", "OPENBLAS_L2_SIZE"):
        if name in os.environ:
            print(f"note: {name}={os.environ[name]} is set")
    model = cross_slide()
    system = model.system(with_drive=True)
    for lib in threadpool_info():
        if lib["user_api"] == "blas":
            print(
                f"BLAS: {lib['internal_api']} {lib['version']}, kernel {lib.get('architecture')}, "
                f"{lib['num_threads']} threads by default ({os.path.basename(lib['filepath'])})"
            )

    on, off = _timed(lambda: modes(system), args.repeat)
    print(
        f"eigensolution, {system.n_states} states: {1e3 * on:8.1f} ms with small_blas, "
        f"{1e3 * off:8.1f} ms without — ratio {off / on:.1f}×"
    )

    sizes = {} if args.full else dict(n_freq=120, n_speeds=60, delta=np.logspace(9.0, 11.0, 3), n_stroke=3)
    on, off = _timed(lambda: paper_results(model, **sizes), 1)
    print(
        f"paper_results ({'full' if args.full else 'quick'} sizes): {on:6.1f} s with small_blas, "
        f"{off:6.1f} s without — ratio {off / on:.1f}×"
    )


if __name__ == "__main__":
    main()
