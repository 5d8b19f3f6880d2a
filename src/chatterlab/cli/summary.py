"""``chatterlab summary``: what a model contains — bodies, elements, DOFs, constraints, mass, lowest modes."""

from __future__ import annotations

from chatterlab.cli._common import file_options, json_text, load_model_option


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "summary",
        help="bodies, elements, DOFs, constraints, mass and lowest modes of a model",
        description="Model summary. For a multibody assembly: bodies, machine elements, coordinates, "
        "constraints (redundant ones by name), DOFs i = r - s, total mass and lowest modes.",
    )
    p.add_argument("--model", required=True, metavar="FILE", help="model file (TOML)")
    p.add_argument("--count", type=int, default=6, metavar="N", help="lowest natural frequencies to list (default 6)")
    p.add_argument("--json", metavar="OUT", help="write the summary as JSON")
    file_options(p, inputs=("--model",), outputs={"--json": "text"})
    p.set_defaults(run=run)


def run(args) -> int:
    from chatterlab.dynamics import modes
    from chatterlab.errors import ConfigError

    if args.count < 1:
        raise ConfigError(f"--count: expected an integer >= 1, got {args.count}")
    model = load_model_option(args.model)
    print(f"model: {model.source}")
    if model.assembly is not None:
        summary = model.assembly.summary(n_modes=args.count)
        print(summary.format())
        data = summary.to_dict()
    else:
        structure = model.structure
        result = modes(structure)
        lowest = [float(f) for f in result.freq_hz[: args.count]]
        print(f"structure: {structure.n_dof} DOFs, points {sorted(structure.points)}")
        print("lowest natural frequencies [Hz]: " + ", ".join(f"{f:.4g}" for f in lowest))
        print(f"rigid-body (zero) roots: {result.n_rigid_body}")
        data = {
            "dof": structure.n_dof,
            "points": sorted(structure.points),
            "lowest_freq_hz": lowest,
            "rigid_body_roots": result.n_rigid_body,
        }
    print(f"drives: {len(model.drives)}")
    data["drives"] = len(model.drives)
    if args.json:
        args.outputs.write_text("--json", json_text(data))
    return 0
