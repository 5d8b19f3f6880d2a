"""``chatterlab why``: which mode and which elements limit the cut (the limiting mode and its energy split)."""

from __future__ import annotations

import re

from chatterlab import units
from chatterlab.cli._common import add_drive_options, figure_writer, file_options, json_text, load_model_option
from chatterlab.errors import ConfigError

#: API names in messages → the flags that set them (docs/conventions.md, "Errors").
FLAGS = {
    "speed_rpm": "--speed-rpm",
    "vibration": "--vibration",
    "point": "--point",
    "cut": "--model",
    "system": "--model",
    "model": "--model",
    "changes": "--what-if",
    "with_drive": "--without-drive",
}


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "why",
        help="which mode and which elements limit the cut",
        description="The limiting mode at b_lim,min (or at --speed-rpm): its share of Re G_y at the chatter "
        "frequency, its shape, and the strain energy and dissipation of the chatter vibration per element.",
    )
    p.add_argument("--model", required=True, metavar="FILE", help="model file (TOML) with a [cut], or cross_slide")
    p.add_argument(
        "--speed-rpm",
        type=units.option(units.SPINDLE_SPEED, "rpm", flag="--speed-rpm"),
        metavar="N",
        help="spindle speed, rpm (or with a unit: 50rps): the limit on the lobe envelope there (default: at b_lim,min)",
    )
    p.add_argument(
        "--vibration",
        choices=("mode", "forced"),
        default="mode",
        help="energies of the limiting mode's shape (default) or of the forced response to the cut at the "
        "chatter frequency (the chatter vibration itself, all modes)",
    )
    p.add_argument("--top", type=int, default=5, metavar="N", help="elements listed per table (default 5)")
    p.add_argument("--point", metavar="NAME", help="tool point of the model (default: the model's)")
    p.add_argument(
        "--what-if",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="predict b_lim after setting a parameter (a name of the sensitivity table, or a model-data path) "
        "to VALUE in its unit, or with a unit (5e8N/m); repeatable: all changes together, first order and exact",
    )
    p.add_argument(
        "--no-sensitivity", action="store_true", help="skip the exact sensitivities of b_lim to every element parameter"
    )
    add_drive_options(p)
    p.add_argument("--json", metavar="OUT", help="write the result as JSON")
    p.add_argument("--plot", metavar="DIR", help="write the figures (mode_shape.png, energy.png) into DIR")
    file_options(p, inputs=("--model",), outputs={"--json": "text", "--plot": "files"})
    p.set_defaults(run=run)


def run(args) -> int:
    from chatterlab.cli._common import integer_option, model_point
    from chatterlab.why import Sensitivities, why

    integer_option(args.top, "--top", minimum=1)
    args.progress("building the model")
    model = load_model_option(args.model)
    if model.cut is None:
        raise ConfigError(f"{args.model}: the model has no [cut] table; add one")
    args.progress("limiting mode")
    result = why(
        model,
        speed_rpm=args.speed_rpm,
        point=model_point(model, args.point),
        with_drive=args.with_drive,
        vibration=args.vibration,
        sensitivity=not args.no_sensitivity,
    )
    print(result.format(args.top))
    if args.what_if:
        from chatterlab.why import what_if

        args.progress("what if")
        sens = result.sensitivity if isinstance(result.sensitivity, Sensitivities) else None
        known = {} if sens is None else {p.name: p.unit for p in sens.parameters}
        changes = dict(_change(text, known) for text in args.what_if)
        predicted = what_if(model, changes, speed_rpm=args.speed_rpm, with_drive=args.with_drive, sensitivity=sens)
        print()
        print(predicted.table())
    if args.json:
        out = result.to_dict()
        if args.what_if:
            out["what_if"] = predicted.to_dict()
        args.outputs.write_text("--json", json_text(out))
    if args.plot:
        import matplotlib

        matplotlib.use("Agg")
        for name, figure in result.figures().items():
            args.outputs.write("--plot", figure_writer(figure), name=name)
    return 0


def _change(text: str, known_units: dict) -> tuple[str, float]:
    """``NAME=VALUE`` of ``--what-if``: VALUE a number in the parameter's unit, or a number with a unit of
    the same dimension (converted by :mod:`chatterlab.units`)."""
    name, sep, value = text.partition("=")
    if not sep or not name.strip() or not value.strip():
        raise ConfigError(f"--what-if: expected NAME=VALUE (e.g. U_support.k=5e8), got {text!r}")
    match = re.fullmatch(r"\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*(\S*)\s*", value)
    if match is None:
        raise ConfigError(f"--what-if {name}: expected a number (optionally with a unit), got {value!r}")
    number, unit = float(match.group(1)), match.group(2)
    if unit:
        try:
            factor, dimension = units.parse_unit(unit)
        except ValueError as exc:
            raise ConfigError(f"--what-if {name}: {exc}") from None
        expected = known_units.get(name.strip())
        if expected is not None and units.parse_unit(expected)[1] != dimension:
            raise ConfigError(f"--what-if {name}: expected a value in {expected}, got the unit {unit!r}")
        number *= factor
    return name.strip(), number
