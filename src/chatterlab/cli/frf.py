"""``chatterlab frf``: compute a model's FRF at its tool point and write it to a file (eq. 15)."""

from __future__ import annotations

from chatterlab import units
from chatterlab.cli._common import (
    add_drive_options,
    add_frf_layout_option,
    check_channels,
    file_options,
    load_system,
    parse_range,
)
from chatterlab.errors import ConfigError

#: API names in messages → the flags that set them (docs/conventions.md, "Errors").
FLAGS = {
    "freq_hz": "--freq-hz",
    "outputs": "--output",
    "inputs": "--input",
    "form": "--form",
    "layout": "--frf-layout",
}


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "frf",
        help="frequency response of a model, written to a file",
        description="Receptance, mobility or inertance at the model's points (eq. 15).",
    )
    p.add_argument("--model", required=True, metavar="FILE", help="model file (TOML)")
    p.add_argument(
        "--freq-hz",
        required=True,
        metavar="MIN:MAX:STEP",
        type=units.range_option(units.FREQUENCY, "Hz", flag="--freq-hz", with_step=True),
        help="frequency grid, Hz (or with units: 0:2kHz:0.5Hz)",
    )
    p.add_argument("--out", required=True, metavar="FILE", help="output file: .csv, .frf (one response) or .uff/.unv")
    p.add_argument("--form", choices=("receptance", "mobility", "inertance"), default="receptance")
    p.add_argument(
        "--output",
        metavar="CHANNEL",
        action="append",
        help="response channel, e.g. tool.u (repeatable; default: the cut's normal direction at the tool "
        "point, else its first direction; all its directions for UFF)",
    )
    p.add_argument("--input", metavar="CHANNEL", action="append", help="force channel (as --output)")
    add_frf_layout_option(p)
    add_drive_options(p)
    file_options(p, inputs=("--model",), outputs={"--out": "binary"})
    p.set_defaults(run=run)


def run(args) -> int:
    import numpy as np

    from chatterlab.dynamics import Structure, frf
    from chatterlab.io import write_frf

    lo, hi, step = parse_range(args.freq_hz, "--freq-hz", with_step=True)
    n = int(np.floor((hi - lo) / step + 1e-9)) + 1
    if n > 1_000_000:
        raise ConfigError(f"--freq-hz: {n} frequencies is too many (at most 1,000,000)")
    freq = lo + step * np.arange(n)
    model, system = load_system(args.model, with_drive=args.with_drive)
    structure = model.structure if isinstance(model.structure, Structure) else None
    point = structure.point(model.point) if structure is not None else None
    channels = tuple(f"{point.name}.{d}" for d in point.directions) if point else ()
    multi = args.out.lower().endswith((".uff", ".unv"))
    default = list(channels) if multi else list(channels[:1])
    from chatterlab.process import OrthogonalCut

    if not multi and isinstance(model.cut, OrthogonalCut) and point is not None:
        # one response: the direct FRF along the chip-thickness normal, what `lobes --frf` expects
        main = model.cut.directions[int(np.argmax(np.abs(model.cut.normal)))]
        if main in point.directions:
            default = [f"{point.name}.{main}"]
    outputs = args.output or default
    inputs = args.input or default
    if not outputs or not inputs:
        raise ConfigError("--output/--input: the model has no tool point; name the channels")
    if not multi and (len(outputs) > 1 or len(inputs) > 1):
        raise ConfigError(f"--out {args.out}: CSV and .frf files hold one response; give one --output and one --input")
    check_channels(system, outputs, "--output", side="outputs")
    check_channels(system, inputs, "--input", side="inputs")
    result = frf(system, freq, outputs=outputs, inputs=inputs, form=args.form)
    args.outputs.write("--out", lambda path: write_frf(path, result, layout=args.frf_layout))
    peak = np.unravel_index(np.argmax(np.abs(result.values)), result.values.shape)
    print(
        f"{result.form} {', '.join(outputs)} / {', '.join(inputs)}: {freq.size} frequencies "
        f"{lo:g}–{freq[-1]:g} Hz; largest |H| = {np.abs(result.values[peak]):.4g} {result.unit} "
        f"at {freq[peak[2]]:.2f} Hz → {args.out}"
    )
    if result.accuracy is not None:
        acc = result.accuracy
        print(
            f"band-limited ({system.n_dof} DOFs): {acc.n_modes} modes up to {acc.cutoff_hz:.6g} Hz plus residual "
            f"flexibility; error estimate {acc.estimate:.2g} of max |H| from {acc.freq_hz.size} direct solves"
        )
    return 0
