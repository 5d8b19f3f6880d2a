"""Benchmark: ``chatterlab paper`` (= ``make run``) on one core, and its figure path against the former one.

1. Times ``chatterlab paper --out <tmp>`` in a fresh process pinned to one core with one BLAS thread
   (issue 17: ≤ 8 s; issue 11: ≤ 15 s for ``make run`` on an idle 2-core PC): wall and CPU time.
2. In the same run, on one set of results, what follows the analyses — figures and report.html:
   now (fixed layouts, each figure's PNG and SVG from one drawing, the lobes decimated in one pass
   over the points in sight, plain-text decade labels, the report interactive: Plotly.js figures,
   no PNG rendered for it) against the path before it (the same figures with the constrained
   layout, drawn once per file, the lobes decimated branch by branch over every point, mathtext
   decade labels, and the PNG embedded in a static report).  With the time of the analyses measured
   alongside, it prints the whole command's time before and after, and the ratios.
3. In the same run, the analyses (``paper_results`` and the report's exact sensitivities of the
   assumptions that matter most) now against the same without what they now keep or skip (every
   eigendecomposition of A, FE body, assembly geometry (J, connector maps, constraint basis) and
   model-data rebuild computed afresh, the envelope over every lobe, the report's sensitivities of
   every element parameter), and checks that both give the same numbers.

    .venv/bin/python benchmarks/make_run.py [--skip-command] [--quick] [--repeat N]

The former paths are kept here only (a few lines), not in the library.  On a loaded machine the CPU
times are the steadier measure; ``--repeat`` runs the command N times and reports the least CPU time.
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from chatterlab.process.diagram import DRAWN_TOLERANCE, Lobe, _simplified

TARGET_ONE_CORE_S = 8.0


def _former_drawn_lobes(self, tolerance: float = DRAWN_TOLERANCE) -> tuple:
    """``LobeDiagram.drawn_lobes`` as it was: one simplification per branch, over every point of it."""
    top = self.plot_top_m()
    width = float(self.speed_rpm[-1] - self.speed_rpm[0]) or 1.0
    out = []
    for lobe in self.lobes:
        if lobe.speed_rpm.size <= 2:
            out.append(lobe)
            continue
        above = lobe.b_lim_m >= top
        crossing = np.flatnonzero(above[1:] != above[:-1])
        keep = np.concatenate([[int(np.argmin(lobe.b_lim_m))], crossing, crossing + 1])
        x, y = (lobe.speed_rpm - self.speed_rpm[0]) / width, np.minimum(lobe.b_lim_m, top) / top
        i = _simplified(x, y, tolerance, keep)
        out.append(Lobe(lobe.N, lobe.speed_rpm[i], lobe.b_lim_m[i], lobe.chatter_freq_hz[i]))
    return tuple(out)


def _former_figure_path(results, folder: Path) -> None:
    """What ``chatterlab paper`` did before: constrained layouts, mathtext decade labels, the lobes
    decimated branch by branch, each figure drawn once per file (PNG, then SVG), the PNG in a static report."""
    from matplotlib.ticker import LogFormatterSciNotation

    from chatterlab.process import LobeDiagram
    from chatterlab.report import write_report
    from chatterlab.report.figures import all_figures, png_bytes

    drawn_lobes = LobeDiagram.drawn_lobes
    LobeDiagram.drawn_lobes = _former_drawn_lobes
    try:
        figures = all_figures(results)
        figures["delta_sensitivity"].axes[0].xaxis.set_major_formatter(LogFormatterSciNotation())
        pngs = {}
        for name, fig in figures.items():
            fig.set_layout_engine("constrained")
            pngs[name] = png_bytes(fig, dpi=110)
            (folder / f"{name}.png").write_bytes(pngs[name])
            fig.set_layout_engine("none")
            fig.savefig(folder / f"{name}.svg")
        write_report(folder / "report.html", results, pngs=pngs, interactive_figures=False)
    finally:
        LobeDiagram.drawn_lobes = drawn_lobes


def _figure_path(results, folder: Path) -> None:
    """What ``chatterlab paper`` does now after the analyses (one process: the one-core case)."""
    from chatterlab.report import write_report
    from chatterlab.report.figures import all_figures, save_figures

    pngs = save_figures(all_figures(results), folder, workers=1)
    write_report(folder / "report.html", results, pngs=pngs, interactive_figures=True)


@contextmanager
def _nothing_kept():
    """The analyses as before: every eigendecomposition of A, FE body, assembly geometry and model-data
    rebuild afresh, the envelope over every lobe, and the report's sensitivities of every element parameter too."""
    import importlib

    import chatterlab.why
    from chatterlab.mechanics import _geometry
    from chatterlab.models import paper
    from chatterlab.paths import set_path
    from chatterlab.process import _envelope, _oriented
    from chatterlab.why import _parameters

    cs = importlib.import_module("chatterlab.models.cross_slide")
    saved = (
        _oriented._EIGEN_CACHE_MAX_STATES,
        cs._FE_CACHE_SIZE,
        _parameters.rebuilt,
        paper._with,
        _envelope._row_floors,
        chatterlab.why.sensitivities,
        _geometry.CACHE_SIZE,
    )
    every_parameter = chatterlab.why.sensitivities
    chatterlab.why.sensitivities = lambda *args, only_paths=False, **kwargs: every_parameter(*args, **kwargs)
    _envelope._row_floors = lambda curves, lo, hi: np.full(curves.numbers.size, -np.inf)
    _oriented._EIGEN_CACHE_MAX_STATES, cs._FE_CACHE_SIZE = -1, 0
    _oriented._EIGEN.clear()
    cs._FE_BODIES.clear()
    _geometry.CACHE_SIZE = 0  # each assembly computes its own J, W, P and N
    _geometry._CACHE.clear()
    _parameters.rebuilt = lambda machine, path, value: machine.with_value(path, value)
    paper._with = lambda model, changes: cs.cross_slide(data=set_path(model.data, changes))
    try:
        yield
    finally:
        (
            _oriented._EIGEN_CACHE_MAX_STATES,
            cs._FE_CACHE_SIZE,
            _parameters.rebuilt,
            paper._with,
            _envelope._row_floors,
            chatterlab.why.sensitivities,
            _geometry.CACHE_SIZE,
        ) = saved


def _analyses(sizes: dict):
    """``paper_results`` and the exact sensitivities the report shows, as ``chatterlab paper`` runs them."""
    from chatterlab.models import cross_slide
    from chatterlab.models.paper import paper_results
    from chatterlab.report import html

    results = paper_results(cross_slide(), **sizes)
    text = html._calibration_html(results.model.data, results.summary(), results.exact_sensitivities)
    return results, text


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


def _command_on_one_core(out: Path, repeat: int = 1) -> tuple[float, float]:
    """Wall and CPU time (user + system) of ``chatterlab paper --out out`` on one core, one BLAS thread, s:
    of the run with the least CPU time of ``repeat`` runs."""
    env = dict(os.environ, MPLBACKEND="Agg", OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1", MKL_NUM_THREADS="1")
    core = min(os.sched_getaffinity(0))
    runs = []
    for _ in range(repeat):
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
        runs.append((wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)))
    return min(runs, key=lambda run: run[1])


def _json_equal(a: dict, b: dict) -> bool:
    """Whether two summaries are the same, number for number (as summary.json writes them)."""
    import json

    return json.dumps(a, sort_keys=True) == json.dumps(b, sort_keys=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--skip-command", action="store_true", help="only the figure comparison")
    parser.add_argument("--quick", action="store_true", help="the figure comparison on --quick sizes (default: full)")
    parser.add_argument("--repeat", type=int, default=1, help="runs of the command; the least CPU time counts")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        if not args.skip_command:
            load = os.getloadavg()[0]
            wall, cpu = _command_on_one_core(Path(tmp) / "results", max(1, args.repeat))
            # Pinned to one core, wall = CPU + the time the core served other jobs: on a shared machine
            # the CPU time is what the command costs.
            print(
                f"chatterlab paper on one core: {wall:.1f} s wall, {cpu:.1f} s CPU "
                f"(target {TARGET_ONE_CORE_S:.0f} s: {'met' if cpu <= TARGET_ONE_CORE_S else 'missed'} in CPU time, "
                f"{'met' if wall <= TARGET_ONE_CORE_S else 'missed'} in wall time at load average {load:.1f})"
            )

        import matplotlib

        matplotlib.use("Agg")
        from threadpoolctl import threadpool_limits

        from chatterlab.report import _drawn

        sizes = dict(n_freq=120, n_speeds=60, delta=np.logspace(9.0, 11.0, 3), n_stroke=3) if args.quick else {}
        with threadpool_limits(limits=1):
            import chatterlab.why  # noqa: F401  (imported before either timed run)

            # Now first: any first-call cost left falls on it, not on the former path.
            _, analyses_cpu, (results, text) = _timed(_analyses, sizes)
            with _nothing_kept():
                _, former_cpu, (former, former_text) = _timed(_analyses, sizes)
            same = text == former_text and _json_equal(results.summary(), former.summary())
            print(
                f"analyses (paper_results + the report's exact sensitivities): {analyses_cpu:.2f} s CPU now, "
                f"{former_cpu:.2f} s with nothing kept — ratio {former_cpu / analyses_cpu:.2f}× "
                f"({'the same numbers' if same else 'NUMBERS DIFFER'})"
            )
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
        # The report's exact sensitivities are computed with the analyses (kept on the results), not in the figures.
        print(
            f"analyses + figures + report: {former_cpu + before_cpu:.2f} s before (nothing kept, former figures), "
            f"{analyses_cpu + now_cpu:.2f} s now — ratio "
            f"{(former_cpu + before_cpu) / (analyses_cpu + now_cpu):.2f}× (CPU; imports not included)"
        )


if __name__ == "__main__":
    main()
