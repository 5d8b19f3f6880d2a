"""``chatterlab drive``: bandwidths, stability margins and static servo stiffness of a model's feed drives."""

from __future__ import annotations

from chatterlab import units
from chatterlab.cli._common import figure_writer, file_options, json_text, load_model_option
from chatterlab.errors import ConfigError

#: API names in messages → the flags that set them (docs/conventions.md, "Errors").
FLAGS = {"low_freq_hz": "--low-freq"}


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "drive",
        help="feed-drive loops: bandwidths, margins, static stiffness, plots",
        description="Analyse every closed loop of every feed drive of a model (paper Chapter III, Fig. 3): "
        "open-loop margins, closed-loop bandwidth, step response, static servo stiffness along the feed axis.",
    )
    p.add_argument("--model", required=True, metavar="FILE", help="model file (TOML) with [[drives]]")
    p.add_argument("--out", metavar="DIR", help="folder for the Bode and step-response plots (PNG; created if missing)")
    p.add_argument(
        "--low-freq",
        type=units.option(units.FREQUENCY, "Hz", flag="--low-freq"),
        default=0.01,
        metavar="HZ",
        help="frequency of the low-frequency stiffness, Hz or with a unit (default 0.01)",
    )
    p.add_argument("--json", metavar="OUT", help="write the results as JSON")
    file_options(p, inputs=("--model",), outputs={"--out": "files", "--json": "text"})
    p.set_defaults(run=run)


def run(args) -> int:
    from chatterlab.drive import analyze_loop, static_stiffness, step_response

    model = load_model_option(args.model)
    if not model.drives:
        raise ConfigError(f"{args.model}: the model has no [[drives]]")
    if not args.low_freq > 0:
        raise ConfigError(f"--low-freq: expected a frequency > 0 Hz, got {args.low_freq}")
    structure, drives = model.structure, model.drives
    results: dict[str, list[dict]] = {"loops": [], "static_stiffness": []}
    n_loops = sum(c is not None for drive in drives for c in drive.cascade.controllers().values())
    print(
        f"{'drive':>6} {'loop':>9} {'bandwidth [Hz]':>15} {'crossover [Hz]':>15} {'PM [deg]':>9} "
        f"{'GM [dB]':>8} {'stable':>7}"
    )
    for drive in drives:
        for loop, controller in drive.cascade.controllers().items():
            if controller is None:
                continue
            args.progress("control loops", len(results["loops"]), n_loops)
            a = analyze_loop(structure, drives, drive.name, loop)
            results["loops"].append(a.to_dict())
            print(
                f"{drive.name:>6} {loop:>9} {a.bandwidth_hz:>15.3f} {a.gain_crossover_hz:>15.3f} "
                f"{a.phase_margin_deg:>9.1f} {a.gain_margin_db:>8.1f} {'yes' if a.stable else 'NO':>7}"
            )
            if args.out:
                args.outputs.write("--out", figure_writer(a.plot()[0].figure), name=f"{drive.name}_{loop}_bode.png")
                if a.stable and a.bandwidth_hz > 0:
                    step = step_response(structure, drives, drive.name, loop, t_end_s=5.0 / a.bandwidth_hz)
                    args.outputs.write("--out", figure_writer(step.plot().figure), name=f"{drive.name}_{loop}_step.png")
    print()
    print(
        f"{'drive':>6} {'axis':>10} {'k(f_low) [N/m]':>15} {'k DC [N/m]':>12} {'k P-loop [N/m]':>15} {'servo [N/m]':>12}"
    )
    for drive in drives:
        k = static_stiffness(structure, drives, drive.axis, low_freq_hz=args.low_freq)
        results["static_stiffness"].append(k.to_dict())
        print(
            f"{drive.name:>6} {drive.axis:>10} {k.at_low_freq:>15.4g} {k.formula:>12.4g} "
            f"{k.proportional_formula:>15.4g} {k.servo[drive.name]:>12.4g}"
        )
    print(
        "k DC: with the controllers' integral actions (inf servo stiffness: the measured position is held); "
        "k P-loop: speed and position controllers reduced to their proportional gains."
    )
    if args.json:
        args.outputs.write_text("--json", json_text(results))
    if args.out:
        import matplotlib.pyplot as plt

        plt.close("all")
    return 0
