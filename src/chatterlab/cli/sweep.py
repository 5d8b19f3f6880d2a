"""``chatterlab sweep``: run a parameter study (local processes or a Dask cluster), or draw its figures."""

from __future__ import annotations

from pathlib import Path

from chatterlab.cli._common import figure_writer, file_options, json_text
from chatterlab.errors import ConfigError

#: API names in messages → the flags that set them (docs/conventions.md, "Errors").
FLAGS = {"batch_size": "--batch-size"}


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
    where.add_argument(
        "--workers", type=int, metavar="N", help="local worker processes (default: CPU count; 0: in this process)"
    )
    where.add_argument(
        "--scheduler",
        metavar="ADDR",
        help="Dask scheduler, e.g. tcp://host:8786 (default: $DASK_SCHEDULER_ADDRESS if set)",
    )
    p.add_argument("--out", metavar="DIR", help="results folder (default: results/<study file name>)")
    p.add_argument("--batch-size", type=int, metavar="N", help="points per task (default: measured, ~1 s per task)")
    p.add_argument("--report", metavar="DIR", help="draw the figures of the study stored in DIR")
    file_options(p, inputs=("study",), outputs={"--out": "files", "--report": "files"})
    p.set_defaults(run=run)


def _report(folder: str, outputs) -> int:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from chatterlab.studies import read_store
    from chatterlab.studies.figures import report_figures

    results = read_store(folder)
    summary = results.to_dict()
    for stem, figure in report_figures(results).items():
        outputs.write("--report", figure_writer(figure), name=f"{stem}.png")
        print(f"wrote {Path(folder) / f'{stem}.png'}")
        plt.close(figure)
    outputs.write_text("--report", json_text(summary), name="summary.json")
    print(f"wrote {Path(folder) / 'summary.json'}")
    print(
        f"{summary['name']}: {summary['n_finished']} finished, {summary['n_failed']} failed, "
        f"{summary['n_pending']} pending of {summary['n_points']} points"
    )
    return 0


def run(args) -> int:
    if args.report:
        if args.study:
            raise ConfigError("--report DIR: draws a stored study; give no STUDY.toml with it")
        return _report(args.report, args.outputs)
    if not args.study:
        raise ConfigError("STUDY.toml: give a study file to run (or --report DIR to draw one)")
    from chatterlab.studies import Sweep, read_store, run_sweep

    sweep = Sweep.from_toml(args.study)
    out = Path(args.out) if args.out else Path("results") / Path(args.study).stem
    summary = run_sweep(
        sweep,
        out,
        workers=args.workers,
        scheduler=args.scheduler,
        batch_size=args.batch_size,
        progress=False if args.quiet else None,
    )
    counts = read_store(out).to_dict()
    print(
        f"{sweep.name}: {summary.n_computed} points computed ({summary.n_failed} failed, "
        f"{summary.n_warned} with warnings), {summary.n_already} already done, in {summary.seconds:.1f} s "
        f"({summary.points_per_s:.1f} points/s)"
    )
    print(
        f"store {summary.store}: {counts['n_finished']} finished, {counts['n_failed']} failed of {counts['n_points']}"
    )
    return 0
