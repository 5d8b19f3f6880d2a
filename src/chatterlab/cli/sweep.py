"""``chatterlab sweep``: run a parameter study (local processes or a Dask cluster), or draw its figures."""

from __future__ import annotations

from pathlib import Path

from chatterlab.cli._common import save_figure, write_json
from chatterlab.errors import ConfigError


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "sweep",
        help="parameter study of a model: grid, one-at-a-time or Monte Carlo; resumable",
        description=(
            "Evaluate a study file (see docs/studies.md) into DIR/study.h5, resuming a previous run; "
            "or, with --report DIR, draw its sensitivity, tornado and stability-probability figures."
        ),
    )
    p.add_argument("study", nargs="?", metavar="STUDY.toml", help="study file")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, metavar="N",
                       help="local worker processes (default: CPU count; 0: in this process)")
    where.add_argument("--scheduler", metavar="ADDR",
                       help="Dask scheduler, e.g. tcp://host:8786 (default: $DASK_SCHEDULER_ADDRESS if set)")
    p.add_argument("--out", metavar="DIR", help="results folder (default: results/<study file name>)")
    p.add_argument("--batch-size", type=int, metavar="N", help="points per task (default: measured, ~1 s per task)")
    p.add_argument("--report", metavar="DIR", help="draw the figures of the study stored in DIR")
    p.set_defaults(run=run)


def _report(folder: str) -> int:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from chatterlab.studies import read_store
    from chatterlab.studies.figures import report_figures

    results = read_store(folder)
    summary = results.to_dict()
    for stem, figure in report_figures(results).items():
        print(f"wrote {save_figure(Path(folder) / f'{stem}.png', figure)}")
        plt.close(figure)
    print(f"wrote {write_json(Path(folder) / 'summary.json', summary)}")
    print(f"{summary['name']}: {summary['n_finished']} finished, {summary['n_failed']} failed, "
          f"{summary['n_pending']} pending of {summary['n_points']} points")
    return 0


def run(args) -> int:
    if args.report:
        if args.study:
            raise ConfigError("--report DIR: draws a stored study; give no STUDY.toml with it")
        return _report(args.report)
    if not args.study:
        raise ConfigError("STUDY.toml: give a study file to run (or --report DIR to draw one)")
    from chatterlab.studies import Sweep, read_store, run_sweep

    sweep = Sweep.from_toml(args.study)
    out = Path(args.out) if args.out else Path("results") / Path(args.study).stem
    summary = run_sweep(
        sweep, out, workers=args.workers, scheduler=args.scheduler, batch_size=args.batch_size,
        progress=False if args.quiet else None,
    )
    counts = read_store(out).to_dict()
    print(f"{sweep.name}: {summary.n_computed} points computed ({summary.n_failed} failed, "
          f"{summary.n_warned} with warnings), {summary.n_already} already done, in {summary.seconds:.1f} s "
          f"({summary.points_per_s:.1f} points/s)")
    print(f"store {summary.store}: {counts['n_finished']} finished, {counts['n_failed']} failed of {counts['n_points']}")
    return 0
