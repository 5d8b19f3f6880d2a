"""Benchmark: ``chatterlab paper`` (= ``make run``) on one core, and its figure path against the former one.

1. Times ``chatterlab paper --out <tmp>`` in a fresh process pinned to one core with one BLAS thread
   (issue 17: ≤ 8 s; issue 11: ≤ 15 s for ``make run`` on an idle 2-core PC): wall and CPU time.
2. In the same run, on one set of results, what follows the analyses — figures and report.html:
   now (fixed layouts, each figure drawn once per file, the report interactive: Plotly.js figures,
   no PNG rendered for it) against the path before it (the same figures with the constrained
   layout, laid out by their PNG draw, and the PNG embedded in a static report).  With the time of
   the analyses measured alongside, it prints the whole command's time before and after, and the ratios.

    .venv/bin/python benchmarks/make_run.py [--skip-command] [--quick]

The former path is kept here only (a few lines), not in the library.  On a loaded machine the CPU
times are the steadier measure.
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

TARGET_ONE_CORE_S = 8.0


def _former_figure_path(results, folder: Path) -> None:
    """What ``chatterlab paper`` did before: constrained layouts, PNG and SVG files, the PNG in a static report."""
    from chatterlab.report import write_report
    from chatterlab.report.figures import all_figures, save_figures

    figures = all_figures(results)
    for fig in figures.values():
        fig.set_layout_engine("constrained")
    pngs = save_figures(figures, folder, workers=1)
    write_report(folder / "report.html", results, pngs=pngs, interactive_figures=False)


def _figure_path(results, folder: Path) -> None:
    """What ``chatterlab paper`` does now after the analyses (one process: the one-core case)."""
    from chatterlab.report import write_report
    from chatterlab.report.figures import all_figures, save_figures

    pngs = save_figures(all_figures(results), folder, workers=1)
    write_report(folder / "report.html", results, pngs=pngs, interactive_figures=True)


def _warm_up(results) -> None:
    """Load the fonts and both backends once, so that neither timed path pays for it."""
    import io

    from chatterlab.report.figures import table_v

    for fmt in ("png", "svg"):
        table_v(results).savefig(io.BytesIO(), format=fmt)


def _timed(fn, *args, **kwargs) -> tuple[float, float, object]:
    """Wall and CPU time of ``fn(*args, **kwargs)``, s, and its result."""
    wall, cpu = time.perf_counter(), time.process_time()
    out = fn(*args, **kwargs)
    return time.perf_counter() - wall, time.process_time() - cpu, out


def _command_on_one_core(out: Path) -> tuple[float, float]:
    """Wall and CPU time (user + system) of ``chatterlab paper --out out`` on one core, one BLAS thread, s."""
    env = dict(os.environ, MPLBACKEND="Agg", OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1", MKL_NUM_THREADS="1")
    core = min(os.sched_getaffinity(0))
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run(
        [sys.executable, "-m", "chatterlab.cli", "paper", "--out", str(out)],
        check=True,
        env=env,
        stdout=subprocess.DEVNULL,
        preexec_fn=lambda: os.sched_setaffinity(0, {core}),
    )
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--skip-command", action="store_true", help="only the figure comparison")
    parser.add_argument("--quick", action="store_true", help="the figure comparison on --quick sizes (default: full)")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        if not args.skip_command:
            wall, cpu = _command_on_one_core(Path(tmp) / "results")
            print(
                f"chatterlab paper on one core: {wall:.1f} s wall, {cpu:.1f} s CPU "
                f"(target {TARGET_ONE_CORE_S:.0f} s: {'met' if wall <= TARGET_ONE_CORE_S else 'missed'})"
            )

        import matplotlib

        matplotlib.use("Agg")
        from threadpoolctl import threadpool_limits

        from chatterlab.models.paper import paper_results
        from chatterlab.report import _drawn

        sizes = dict(n_freq=120, n_speeds=60, delta=np.logspace(9.0, 11.0, 3), n_stroke=3) if args.quick else {}
        with threadpool_limits(limits=1):
            _, analyses_cpu, results = _timed(paper_results, **sizes)
            _warm_up(results)
            times = {}
            for label, path in (("now", _figure_path), ("before", _former_figure_path)):
                folder = Path(tmp) / label
                folder.mkdir()
                _drawn._DRAWN.clear()  # both paths decimate the lobes, as both commands do
                times[label] = _timed(path, results, folder)[:2]
        (now_wall, now_cpu), (before_wall, before_cpu) = times["now"], times["before"]
        print(
            f"figures and report.html: {now_wall:.2f} s wall / {now_cpu:.2f} s CPU now (interactive report), "
            f"{before_wall:.2f} s / {before_cpu:.2f} s before — ratio {before_cpu / now_cpu:.2f}× (CPU)"
        )
        print(
            f"analyses {analyses_cpu:.2f} s CPU; analyses + figures + report: "
            f"{analyses_cpu + before_cpu:.2f} s before, {analyses_cpu + now_cpu:.2f} s now — ratio "
            f"{(analyses_cpu + before_cpu) / (analyses_cpu + now_cpu):.2f}× (CPU; imports not included)"
        )


if __name__ == "__main__":
    main()
