"""``chatterlab fit``: modal parameters of a measured FRF (LSCF poles, LSFD residues) → a modal model."""

from __future__ import annotations

from chatterlab import units
from chatterlab.cli._common import figure_writer, file_options, json_text, parse_range, positive_option
from chatterlab.cli._measured import read_measured_frf
from chatterlab.errors import ConfigError, ModelError

#: API names in messages → the flags that set them (docs/conventions.md, "Errors").
FLAGS = {
    "freq_range_hz": "--range-hz",
    "n_modes": "--modes",
    "max_order": "--max-order",
    "residuals": "--residuals",
    "channel": "--channel",
    "c0": "--c0",
    "factor": "--factor",
    "point": "--point",
    "direction": "--direction",
    "frf": "--frf",
}


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "fit",
        help="modal parameters (f, ζ, modal stiffness) of a measured FRF; writes a modal model file",
        description="Poles by the least-squares complex-frequency-domain method over increasing model orders "
        "with a stabilisation diagram, residues and residual terms by linear least squares "
        "(docs/modal-fit.md).",
    )
    p.add_argument(
        "--frf", required=True, metavar="FILE", help="measured receptance/mobility/inertance (.uff, .unv, .csv, .frf)"
    )
    p.add_argument(
        "--convention",
        choices=("plus", "minus"),
        help="time convention of the file: plus e^(+jωt) (as is), minus e^(-jωt) (conjugated); "
        "needed when a driving point looks like e^(-jωt)",
    )
    p.add_argument(
        "--range-hz",
        metavar="MIN:MAX",
        type=units.range_option(units.FREQUENCY, "Hz", flag="--range-hz"),
        help="frequency band to fit, Hz (default: the whole file)",
    )
    p.add_argument("--modes", type=int, metavar="N", help="keep the N most significant stable modes (default: all)")
    p.add_argument(
        "--max-order", type=int, metavar="N", help="highest model order (default 40 / number of inputs, at least 8)"
    )
    p.add_argument(
        "--residuals",
        choices=("extended", "standard", "none"),
        default="extended",
        help="residual terms for the modes outside the band (default extended)",
    )
    p.add_argument(
        "--no-refine", dest="refine", action="store_false", help="keep the LSCF poles (no least-squares refinement)"
    )
    p.add_argument(
        "--channel", metavar="NAME", help="driving-point channel for k and --model-out (default: the only one)"
    )
    p.add_argument("--json", metavar="OUT", help="write the fit (modes, residues, stabilisation diagram) as JSON")
    p.add_argument("--model-out", metavar="OUT.toml", help='write a kind = "modal" model file of the driving point')
    p.add_argument("--point", metavar="NAME", help="tool-point name in --model-out (default: from the channel name)")
    p.add_argument("--direction", metavar="NAME", help="direction name in --model-out (default: from the channel name)")
    p.add_argument(
        "--c0",
        type=units.option(units.CUTTING_FORCE_CONSTANT, "N/m^2", flag="--c0"),
        metavar="C0",
        help="cutting force constant C0, N/m² or with a unit (2000N/mm^2): adds a [cut] table to --model-out",
    )
    orient = p.add_mutually_exclusive_group()
    orient.add_argument("--factor", type=float, metavar="F", help="directional factor of the [cut] (default 1)")
    orient.add_argument(
        "--beta",
        type=units.option(units.ANGLE, "deg", flag="--beta"),
        metavar="DEG",
        help="force angle β from the tangent axis: factor = sin β",
    )
    p.add_argument("--plot", metavar="OUT.png", help="write the stabilisation diagram and measured vs fitted FRF")
    file_options(p, inputs=("--frf",), outputs={"--json": "text", "--model-out": "text", "--plot": "binary"})
    p.set_defaults(run=run)


def _cut_options(args) -> tuple[float | None, float]:
    import numpy as np

    if args.c0 is None:
        if args.factor is not None or args.beta is not None:
            raise ConfigError("--factor/--beta: give --c0 too (they describe the [cut] of --model-out)")
        return None, 1.0
    if not args.model_out:
        raise ConfigError("--c0: goes with --model-out (it adds a [cut] table to the model file)")
    positive_option(args.c0, "--c0", "N/m²")
    if args.beta is not None:
        if not 0.0 < args.beta < 180.0:
            raise ConfigError(f"--beta: expected an angle strictly between 0 and 180 degrees, got {args.beta:g}")
        return args.c0, float(np.sin(np.radians(args.beta)))
    return args.c0, 1.0 if args.factor is None else args.factor


_RESIDUALS = {"extended": "extended residuals", "standard": "standard residuals", "none": "no residual terms"}


def _count(n: int, noun: str) -> str:
    return f"{n} {noun}{'s' if n != 1 else ''}"


def run(args) -> int:
    import numpy as np

    from chatterlab.identification import fit_modes
    from chatterlab.io import dump_model, model_from_dict

    band = parse_range(args.range_hz, "--range-hz") if args.range_hz else None
    if args.modes is not None and args.modes < 1:
        raise ConfigError(f"--modes: expected an integer >= 1, got {args.modes}")
    if args.max_order is not None and args.max_order < 2:
        raise ConfigError(f"--max-order: expected an integer >= 2, got {args.max_order}")
    if (args.point or args.direction) and not args.model_out:
        raise ConfigError("--point/--direction: go with --model-out")
    c0, factor = _cut_options(args)
    args.progress("reading the FRF")
    measured = read_measured_frf(args.frf, convention=args.convention)
    args.progress("fitting the modes")
    fit = fit_modes(
        measured,
        freq_range_hz=band,
        n_modes=args.modes,
        max_order=args.max_order,
        residuals=args.residuals,
        refine=args.refine,
    )
    try:
        o, i = fit.driving_point(args.channel)
    except ModelError:  # no driving point: the fit has no modal stiffness
        if args.channel or args.model_out:
            raise
        stiffness = None
    else:
        stiffness = fit.modal_stiffness(args.channel)
    lo, hi = fit.band_hz
    channels = (
        f"{fit.outputs[0]}/{fit.inputs[0]}"
        if fit.residues.shape[1:] == (1, 1)
        else f"{_count(len(fit.outputs), 'output')} × {_count(len(fit.inputs), 'input')}"
    )
    print(
        f"{channels}, {lo:g}–{hi:g} Hz: {_count(len(fit), 'mode')} (model orders up to {fit.max_order}, "
        f"{'refined' if fit.refined else 'LSCF'} poles, {_RESIDUALS[args.residuals]}), "
        f"relative error {np.max(fit.relative_error):.2g}"
    )
    head = f"{'mode':>4}  {'f_n [Hz]':>10}  {'f_d [Hz]':>10}  {'zeta [%]':>8}"
    if stiffness is not None:
        head += f"  {'k [N/m] at ' + fit.outputs[o]:>20}"
    print(head)
    for r in range(len(fit)):
        line = f"{r + 1:>4}  {fit.freq_hz[r]:>10.3f}  {fit.damped_freq_hz[r]:>10.3f}  {100 * fit.zeta[r]:>8.3f}"
        if stiffness is not None:
            line += f"  {stiffness[r]:>20.4e}"
        print(line)
    if args.json:
        args.outputs.write_text("--json", json_text(fit.to_dict()))
    if args.model_out:
        data = fit.to_model_data(args.channel, point=args.point, direction=args.direction, c0=c0, factor=factor)
        model = model_from_dict(data, source=args.model_out)
        args.outputs.write("--model-out", lambda path: dump_model(path, model))
    if args.plot:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        figure, axes = plt.subplots(3, 1, figsize=(8, 9), sharex=True, gridspec_kw={"height_ratios": [3, 2, 1.4]})
        fit.plot_stabilization(axes[0]).set_xlabel("")
        fit.plot(
            axes[1:],
            output=fit.outputs[o] if stiffness is not None else None,
            input=fit.inputs[i] if stiffness is not None else None,
        )
        args.outputs.write("--plot", figure_writer(figure))
        plt.close(figure)
    return 0
