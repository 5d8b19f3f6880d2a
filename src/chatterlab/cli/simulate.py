"""``chatterlab simulate``: the regenerative cut in time from a small disturbance (eq. 4), or a milling cut.

A model whose ``[cut]`` has ``kind = "milling"`` runs :func:`chatterlab.simulation.simulate_milling`
from rest: ``--width-mm`` is then the axial depth of cut a, ``--feed-mm`` the feed per tooth (default
the model's ``feed_per_tooth``).
"""

from __future__ import annotations

from chatterlab import units
from chatterlab.cli._common import (
    add_drive_options,
    figure_writer,
    file_options,
    json_text,
    load_system,
    positive_option,
)
from chatterlab.errors import ConfigError

#: API names in messages → the flags that set them (docs/conventions.md, "Errors").
FLAGS = {
    "dt_s": "--dt",
    "resolve_hz": "--resolve-hz",
    "speed_rpm": "--speed-rpm",
    "width_m": "--width-mm",
    "duration_s": "--duration",
    "t": "--duration",
    "feed_m": "--feed-mm",
    "axial_depth_m": "--width-mm",
    "feed_per_tooth": "--feed-mm",
    "disturbance_m": "--disturbance-um",
    "on_coarse='substep'": "no --dt for the default step",
}


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "simulate",
        help="simulate a regenerative cut in time: does it chatter?",
        description="Time simulation of the cut (eq. 4) with loss of contact, from a small disturbance; "
        "reports the envelope growth rate, the chatter frequency and, with loss of contact, the bounded amplitude.",
    )
    p.add_argument("--model", required=True, metavar="FILE", help="model file (TOML) with a [cut] table")
    p.add_argument(
        "--speed-rpm",
        required=True,
        type=units.option(units.SPINDLE_SPEED, "rpm", flag="--speed-rpm"),
        metavar="N",
        help="spindle speed, rev/min",
    )
    p.add_argument(
        "--width-mm",
        required=True,
        type=units.option(units.CHIP_WIDTH, "mm", flag="--width-mm"),
        metavar="B",
        help="chip width b (milling: the axial depth of cut a), mm (a bare number), or with a unit: 1.2mm, 0.0012m",
    )
    p.add_argument(
        "--duration",
        type=units.option(units.TIME, "s", flag="--duration"),
        default=2.0,
        metavar="S",
        help="simulated time, s (default 2)",
    )
    p.add_argument(
        "--feed-mm",
        type=units.option(units.FEED, "mm", flag="--feed-mm"),
        default=None,
        metavar="F",
        help="feed per revolution, mm (default 0.1); milling: feed per tooth (default the model's feed_per_tooth)",
    )
    p.add_argument(
        "--no-loss-of-contact",
        dest="loss_of_contact",
        action="store_false",
        help="keep the tool in the cut: the linear delay equation",
    )
    p.add_argument(
        "--dt",
        type=units.option(units.TIME, "s", flag="--dt"),
        default=None,
        metavar="S",
        help="time step, s (default: 40 steps per period of the fastest mode)",
    )
    p.add_argument(
        "--resolve-hz",
        type=units.option(units.FREQUENCY, "Hz", flag="--resolve-hz"),
        default=None,
        metavar="HZ",
        help="modes above this natural frequency need not be resolved by the step",
    )
    p.add_argument(
        "--disturbance-um",
        type=units.option(units.DISPLACEMENT, "um", flag="--disturbance-um"),
        default=1.0,
        metavar="UM",
        help="initial displacement along the cut normal, µm (default 1)",
    )
    p.add_argument("--json", metavar="OUT", help="write the summary as JSON")
    p.add_argument("--plot", metavar="OUT.png", help="plot the vibration and its envelope")
    add_drive_options(p)
    file_options(p, inputs=("--model",), outputs={"--json": "text", "--plot": "binary"})
    p.set_defaults(run=run)


def run(args) -> int:
    from chatterlab.process import MillingCut
    from chatterlab.simulation.chatter import simulate_chatter

    positive_option(args.speed_rpm, "--speed-rpm", "rpm")
    positive_option(args.width_mm, "--width-mm", "mm")
    positive_option(args.duration, "--duration", "s")
    if args.feed_mm is not None:
        positive_option(args.feed_mm, "--feed-mm", "mm", allow_zero=True)
    positive_option(args.disturbance_um, "--disturbance-um", "µm")
    positive_option(args.dt, "--dt", "s")
    positive_option(args.resolve_hz, "--resolve-hz", "Hz")
    args.progress("building the model")
    model, system = load_system(args.model, with_drive=args.with_drive)
    if model.cut is None:
        raise ConfigError(f"--model {args.model}: the model has no [cut] table")
    if isinstance(model.cut, MillingCut):
        return _run_milling(args, model, system)
    if args.feed_mm is None:
        args.feed_mm = 0.1
    result = simulate_chatter(
        system,
        model.cut,
        point=model.point,
        speed_rpm=args.speed_rpm,
        width_m=1e-3 * args.width_mm,
        feed_m=1e-3 * args.feed_mm,
        duration_s=args.duration,
        loss_of_contact=args.loss_of_contact,
        disturbance_m=1e-6 * args.disturbance_um,
        dt_s=args.dt,
        resolve_hz=args.resolve_hz,
        drives=model.drives if args.with_drive else (),
        progress=args.progress,
    )
    summary = result.to_dict()
    if args.json:
        args.outputs.write_text("--json", json_text(summary))
    if args.plot:
        import matplotlib.pyplot as plt

        axes = result.plot()
        args.outputs.write("--plot", figure_writer(axes[0].figure))
        plt.close(axes[0].figure)
    verdict = "stable" if result.stable else "chatter"
    line = (
        f"{args.speed_rpm:g} rpm, b = {args.width_mm:g} mm: {verdict}; growth rate "
        f"{summary['growth_rate_per_s']:.4g} 1/s at {summary['chatter_freq_hz']:.2f} Hz, "
        f"max amplitude {1e6 * summary['max_amplitude_m']:.4g} µm"
    )
    if result.loss_of_contact and summary["fraction_out_of_cut"] > 0:
        line += (
            f", bounded chatter {1e6 * summary['chatter_amplitude_m']:.4g} µm, "
            f"out of cut {100 * summary['fraction_out_of_cut']:.1f} % of the time"
        )
    print(line)
    return 0


def _run_milling(args, model, system) -> int:
    """A ``[cut] kind = "milling"``: :func:`~chatterlab.simulation.simulate_milling` from rest; verdict and SLE."""
    from dataclasses import replace

    from chatterlab.simulation import simulate_milling

    cut = model.cut if args.feed_mm is None else replace(model.cut, feed_per_tooth=1e-3 * args.feed_mm)
    args.progress("time steps")
    result = simulate_milling(
        system,
        cut,
        point=model.point,
        speed_rpm=args.speed_rpm,
        axial_depth_m=1e-3 * args.width_mm,
        duration_s=args.duration,
        dt_s=args.dt,
        loss_of_contact=args.loss_of_contact,
    )
    if args.json:
        args.outputs.write_text("--json", json_text(result.to_dict()))
    if args.plot:
        import matplotlib.pyplot as plt

        axes = result.plot()
        args.outputs.write("--plot", figure_writer(axes[0].figure))
        plt.close(axes[0].figure)
    force = result.mean_force_n
    print(
        f"{args.speed_rpm:g} rpm, a = {args.width_mm:g} mm ({cut.tool.teeth} teeth, a_e/D {cut.immersion:.3g}, "
        f"{cut.mode}): {result.summary()}; mean force ({force[0]:.4g}, {force[1]:.4g}) N"
    )
    return 0
