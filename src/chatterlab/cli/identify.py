"""``chatterlab identify``: the paper's swept-sine identification of a model's point FRF (eqs. 20–21, 26)."""

from __future__ import annotations

from chatterlab import units
from chatterlab.cli._common import (
    add_drive_options,
    add_frf_layout_option,
    check_channels,
    file_options,
    load_system,
    model_point,
)

#: API names in messages → the flags that set them (docs/conventions.md, "Errors").
FLAGS = {
    "amplitude_n": "--amplitude",
    "rate_hz_per_s": "--rate",
    "max_freq_hz": "--max-freq-hz",
    "dt_s": "--dt",
    "method": "--method",
    "form": "--form",
    "layout": "--frf-layout",
    "channel": "--point/--direction",
}


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "identify",
        help="swept-sine identification of a point FRF, simulated in time",
        description="Excite the model with A·sin(π f0 t²) (eq. 26) at a point and direction, simulate the response "
        "and estimate the FRF by FFT division or the H1 estimator.",
    )
    p.add_argument("--model", required=True, metavar="FILE", help="model file (TOML)")
    p.add_argument("--point", default=None, help="point name (default: the model's tool point)")
    p.add_argument("--direction", required=True, help="direction of force and response, e.g. u")
    p.add_argument(
        "--amplitude",
        type=units.option(units.FORCE, "N", flag="--amplitude"),
        default=50.0,
        metavar="N",
        help="chirp amplitude A, N (default 50)",
    )
    p.add_argument(
        "--rate",
        type=units.option(units.SWEEP_RATE, "Hz/s", flag="--rate"),
        default=400.0,
        metavar="HZ_PER_S",
        help="sweep rate f0, Hz/s (default 400)",
    )
    p.add_argument(
        "--max-freq-hz",
        type=units.option(units.FREQUENCY, "Hz", flag="--max-freq-hz"),
        default=1000.0,
        metavar="HZ",
        help="end of the sweep, Hz (default 1000)",
    )
    p.add_argument("--method", choices=("fft", "h1"), default="fft", help="FFT division (default) or H1")
    p.add_argument(
        "--form",
        choices=("receptance", "mobility", "inertance"),
        default="inertance",
        help="form of the estimate (default inertance, as the paper's Figs. 6–8)",
    )
    p.add_argument(
        "--dt",
        type=units.option(units.TIME, "s", flag="--dt"),
        default=None,
        metavar="S",
        help="time step, s (default 1/(20·max freq))",
    )
    p.add_argument("--out", metavar="FILE", help="write the estimated FRF (.csv, .frf, .uff)")
    add_frf_layout_option(p)
    add_drive_options(p)
    file_options(p, inputs=("--model",), outputs={"--out": "binary"})
    p.set_defaults(run=run)


def run(args) -> int:
    import numpy as np

    from chatterlab.identification import identify_swept_sine
    from chatterlab.io import write_frf

    model, system = load_system(args.model, with_drive=args.with_drive)
    channel = f"{model_point(model, args.point)}.{args.direction}"
    check_channels(system, [channel], "--direction")
    estimate = identify_swept_sine(
        system,
        channel=channel,
        amplitude_n=args.amplitude,
        rate_hz_per_s=args.rate,
        max_freq_hz=args.max_freq_hz,
        dt_s=args.dt,
        method=args.method,
        form=args.form,
    )
    result = estimate.frf
    if args.out:
        args.outputs.write("--out", lambda path: write_frf(path, result, layout=args.frf_layout))
    h = result.values[0, 0]
    peak = int(np.argmax(np.abs(h)))
    print(
        f"{result.form} {channel}/{channel} by {estimate.method}: {result.freq_hz.size} frequencies "
        f"{result.freq_hz[0]:.4g}–{result.freq_hz[-1]:.4g} Hz; largest |H| = {np.abs(h[peak]):.4g} {result.unit} "
        f"at {result.freq_hz[peak]:.2f} Hz" + (f" → {args.out}" if args.out else "")
    )
    return 0
