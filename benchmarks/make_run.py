"""Benchmark: ``make run`` (= ``chatterlab paper --out results``) against its 15 s target (issue 11, item 15).

1. Times ``chatterlab paper --out <tmp>`` in a fresh process, as ``make run`` runs it, and prints the
   time against the target of 15 s on an idle 2-core PC.
2. In the same run, the report's figure path on one set of results: the figures as the command
   writes them now (:func:`~chatterlab.report.figures.save_figures`: each laid out once, one PNG
   rendering written to the file and embedded in the report) against the former path (PNG and SVG
   each drawn with its own constrained layout, and every PNG rendered again for report.html).
   Both draw the same figures, so the ratio is that of the drawing alone.

    .venv/bin/python benchmarks/make_run.py [--skip-command] [--full]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

TARGET_S = 15.0


def _former_figure_path(results, folder: Path) -> None:
    """What ``chatterlab paper`` did before: 3 renderings per figure, each with its layout."""
    from chatterlab.report import write_report
    from chatterlab.report.figures import all_figures

    figures = all_figures(results)
    for name, fig in figures.items():
        fig.savefig(folder / f"{name}.png", dpi=110)
        fig.savefig(folder / f"{name}.svg")
    write_report(folder / "report.html", results, figures)


def _figure_path(results, folder: Path) -> None:
    from chatterlab.report import write_report
    from chatterlab.report.figures import all_figures, save_figures

    write_report(folder / "report.html", results, pngs=save_figures(all_figures(results), folder))


def _warm_up(results) -> None:
    """Load the fonts and both backends once, so that neither timed path pays for it."""
    import io

    from chatterlab.report.figures import table_v

    for fmt in ("png", "svg"):
        table_v(results).savefig(io.BytesIO(), format=fmt)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--skip-command", action="store_true", help="only the figure comparison")
    parser.add_argument("--full", action="store_true", help="figures of the full-size results (default: --quick sizes)")
    args = parser.parse_args()
    env = dict(os.environ, MPLBACKEND="Agg")
    with tempfile.TemporaryDirectory() as tmp:
        if not args.skip_command:
            t0 = time.perf_counter()
            subprocess.run(
                [sys.executable, "-m", "chatterlab.cli", "paper", "--out", str(Path(tmp) / "results")],
                check=True,
                env=env,
                stdout=subprocess.DEVNULL,
            )
            wall = time.perf_counter() - t0
            print(
                f"chatterlab paper --out <tmp>: {wall:.1f} s (target {TARGET_S:.0f} s: "
                f"{'met' if wall <= TARGET_S else 'missed'}, {wall / TARGET_S:.2f} of it)"
            )

        import matplotlib

        matplotlib.use("Agg")
        from chatterlab.models.paper import paper_results

        sizes = {} if args.full else dict(n_freq=120, n_speeds=60, delta=np.logspace(9.0, 11.0, 3), n_stroke=3)
        results = paper_results(**sizes)
        _warm_up(results)
        times = {}
        for label, path in (("now", _figure_path), ("former", _former_figure_path)):
            folder = Path(tmp) / label
            folder.mkdir()
            t0 = time.perf_counter()
            path(results, folder)
            times[label] = time.perf_counter() - t0
        print(
            f"figures and report.html: {times['now']:.1f} s, former path {times['former']:.1f} s "
            f"— ratio {times['former'] / times['now']:.2f}×"
        )


if __name__ == "__main__":
    main()
