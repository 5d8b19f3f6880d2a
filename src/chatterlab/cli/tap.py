"""``chatterlab tap``: the FRF of an impact (tap) test from its time records (UFF 58 type 1 or CSV).

Thin: reads the file with :func:`chatterlab.io.read_time_records`, processes it with
:func:`chatterlab.identification.process_tap_test`, prints the hits and the usable band, writes the FRF.
:func:`tap_frf` is shared with ``chatterlab lobes --tap``.
"""

from __future__ import annotations

import sys
from typing import TYPE_CHECKING, cast

from chatterlab import units
from chatterlab.cli._common import figure_writer, file_options

if TYPE_CHECKING:
    from chatterlab.dynamics.frf import Form
    from chatterlab.identification.estimate import Response

#: API names in messages → the flags that set them (docs/conventions.md, "Errors").
FLAGS = {
    "trigger_n": "--trigger",
    "pretrigger_s": "--pretrigger",
    "record_s": "--record",
    "exp_decay": "--exp-decay",
    "overload_n": "--overload",
    "min_coherence": "--min-coherence",
}


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "tap",
        help="FRF of a tap (impact hammer) test from its time records",
        description="Detect the hits, reject double hits and overloads, window, average and write the "
        "H1/H2 FRF (docs/tap-test.md).",
    )
    p.add_argument(
        "file", metavar="FILE", help="time records: UFF 58 function type 1 (.uff/.unv) or CSV (t_s,force_n,...)"
    )
    p.add_argument(
        "--out", required=True, metavar="FILE", help="FRF file written: .uff/.unv, .csv or .frf (one response)"
    )
    p.add_argument("--plot", metavar="OUT.png", help="figure: the hits, the force spectrum, the FRF with coherence")
    p.add_argument("--form", choices=("receptance", "mobility", "inertance"), default="receptance")
    add_processing_options(p)
    file_options(p, inputs=("file",), outputs={"--out": "binary", "--plot": "binary"})
    p.set_defaults(run=run)


def add_processing_options(p) -> None:
    """The hit detection and window options (defaults of :func:`~chatterlab.identification.process_tap_test`)."""
    p.add_argument(
        "--trigger",
        type=units.option(units.FORCE, "N", flag="--trigger"),
        metavar="FORCE",
        help="trigger level, N or with a unit (default: 10 %% of the largest force)",
    )
    p.add_argument(
        "--pretrigger",
        type=units.option(units.TIME, "s", flag="--pretrigger"),
        default=0.002,
        metavar="TIME",
        help="time kept before the trigger, s or with a unit (default 2ms)",
    )
    p.add_argument(
        "--record",
        type=units.option(units.TIME, "s", flag="--record"),
        default=0.25,
        metavar="TIME",
        help="record length per hit, s or with a unit (default 0.25 s: 4 Hz resolution)",
    )
    p.add_argument(
        "--exp-decay",
        type=float,
        default=1.0,
        metavar="W",
        help="exponential window's value at the record end, 0 < W < 1, or 1 for none (default 1: none, so the "
        "FRF keeps the structure's damping; use one only if the response still rings at the record end)",
    )
    p.add_argument(
        "--overload",
        type=units.option(units.FORCE, "N", flag="--overload"),
        metavar="FORCE",
        help="full scale of the force channel: hits reaching it are rejected",
    )
    p.add_argument(
        "--min-coherence",
        type=float,
        default=0.8,
        metavar="G2",
        help="keep only the usable band's frequencies where the coherence γ² >= G2 (default 0.8; 0: the whole band)",
    )
    p.add_argument(
        "--estimator", choices=("H1", "H2"), default="H1", help="H1: noise on the response (default); H2: on the force"
    )


def tap_frf(path: str, args, *, form: Form = "receptance", out=None):
    """The :class:`~chatterlab.identification.TapTestResult` of ``path``, the hits and band printed to ``out``."""
    from chatterlab.identification import process_tap_test
    from chatterlab.io import read_time_records

    out = out or sys.stdout  # looked up now: the stream may be replaced after import

    records = read_time_records(path)
    responses = records.responses
    result = process_tap_test(
        records.force.values,
        [c.values for c in responses],
        fs_hz=records.fs_hz,
        response_kind=[cast("Response", c.kind) for c in responses],
        trigger_n=args.trigger,
        pretrigger_s=args.pretrigger,
        record_s=args.record,
        exp_decay=args.exp_decay,
        overload_n=args.overload,
        estimator=args.estimator,
        form=form,
        outputs=[c.name for c in responses],
        input=records.force.name,
    )
    print(f"{path}: {records!r}", file=out)
    for hit in result.hits:
        print(f"  {hit}", file=out)
    lo, hi = result.usable_band_hz
    tau = "none" if result.exp_window_tau_s is None else f"τ = {result.exp_window_tau_s * 1e3:.4g} ms"
    print(
        f"{len(result.accepted)} of {len(result.hits)} hits averaged ({result.estimator}); usable band "
        f"{lo:.0f}–{hi:.0f} Hz; exponential window {tau}",
        file=out,
    )
    return result


def run(args) -> int:
    from chatterlab.io import write_frf

    result = tap_frf(args.file, args, form=args.form)
    kept = result.reliable_frf(args.min_coherence)
    mask = result.reliable(args.min_coherence)
    # A CSV of one response carries its coherence as a fourth column; other formats hold the FRF.
    coherence = result.coherence[0, mask] if args.out.lower().endswith(".csv") and kept.values.shape[0] == 1 else None
    args.outputs.write("--out", lambda path: write_frf(path, kept, coherence=coherence))
    print(f"{kept!r} (usable band, γ² >= {args.min_coherence:g}) → {args.out}")
    if args.plot:
        import matplotlib

        matplotlib.use("Agg")
        axes = result.plot()
        args.outputs.write("--plot", figure_writer(axes[0].figure))
    return 0
