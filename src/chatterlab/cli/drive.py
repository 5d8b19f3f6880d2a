"""``chatterlab drive``: bandwidths, stability margins and static servo stiffness of a model's feed drives."""

from __future__ import annotations

from pathlib import Path

from chatterlab.cli._common import save_figure, write_json
from chatterlab.errors import ConfigError


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "drive",
        help="feed-drive loops: bandwidths, margins, static stiffness, plots",
        description="Analyse every closed loop of every feed drive of a model (paper Chapter III, Fig. 3): "
        "open-loop margins, closed-loop bandwidth, step response, static servo stiffness along the feed axis.",
    )
    p.add_argument("--model", required=True, metavar="FILE", help="model file (TOML) with [[drives]]")
    p.add_argument("--out", metavar="DIR", help="folder for the Bode and step-response plots (PNG)")
    p.add_argument("--low-freq", type=float, default=0.01, metavar="HZ",
                   help="frequency of the low-frequency stiffness, Hz (default 0.01)")
    p.add_argument("--json", metavar="OUT", help="write the results as JSON")
    p.set_defaults(run=run)


def run(args) -> int:
    from chatterlab.drive import analyze_loop, static_stiffness, step_response
    from chatterlab.io import load_model

    model = load_model(args.model)
    if not model.drives:
        raise ConfigError(f"{args.model}: the model has no [[drives]]")
    if not args.low_freq > 0:
        raise ConfigError(f"--low-freq: expected a frequency > 0 Hz, got {args.low_freq}")
    out = Path(args.out) if args.out else None
    if out is not None and not out.is_dir():
        raise ConfigError(f"--out: {str(out)!r} is not an existing folder")
    structure, drives = model.structure, model.drives
    results = {"loops": [], "static_stiffness": []}
    n_loops = sum(c is not None for drive in drives for c in drive.cascade.controllers().values())
    print(f"{'drive':>6} {'loop':>9} {'bandwidth [Hz]':>15} {'crossover [Hz]':>15} {'PM [deg]':>9} "
          f"{'GM [dB]':>8} {'stable':>7}")
    for drive in drives:
        for loop, controller in drive.cascade.controllers().items():
            if controller is None:
                continue
            args.progress("control loops", len(results["loops"]), n_loops)
            a = analyze_loop(structure, drives, drive.name, loop)
            results["loops"].append(a.to_dict())
            print(f"{drive.name:>6} {loop:>9} {a.bandwidth_hz:>15.3f} {a.gain_crossover_hz:>15.3f} "
                  f"{a.phase_margin_deg:>9.1f} {a.gain_margin_db:>8.1f} {'yes' if a.stable else 'NO':>7}")
            if out is not None:
                save_figure(out / f"{drive.name}_{loop}_bode.png", a.plot()[0].figure)
                if a.stable and a.bandwidth_hz > 0:
                    step = step_response(structure, drives, drive.name, loop, t_end_s=5.0 / a.bandwidth_hz)
                    save_figure(out / f"{drive.name}_{loop}_step.png", step.plot().figure)
    print()
    print(f"{'drive':>6} {'axis':>10} {'k(f_low) [N/m]':>15} {'k DC [N/m]':>12} {'k P-loop [N/m]':>15} {'servo [N/m]':>12}")
    for drive in drives:
        k = static_stiffness(structure, drives, drive.axis, low_freq_hz=args.low_freq)
        results["static_stiffness"].append(k.to_dict())
        print(f"{drive.name:>6} {drive.axis:>10} {k.at_low_freq:>15.4g} {k.formula:>12.4g} "
              f"{k.proportional_formula:>15.4g} {k.servo[drive.name]:>12.4g}")
    print("k DC: with the controllers' integral actions (inf servo stiffness: the measured position is held); "
          "k P-loop: speed and position controllers reduced to their proportional gains.")
    if args.json:
        write_json(args.json, results)
    if out is not None:
        import matplotlib.pyplot as plt

        plt.close("all")
    return 0
