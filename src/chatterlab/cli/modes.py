"""``chatterlab modes``: natural frequencies and damping ratios of a model (eqs. 23–24)."""

from __future__ import annotations

from chatterlab.cli._common import add_drive_options, file_options, integer_option, json_text, load_system


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "modes",
        help="natural frequencies and damping ratios of a model",
        description="Modal analysis for any viscous damping (paper eqs. 23–24).",
    )
    p.add_argument("--model", required=True, metavar="FILE", help="model file (TOML)")
    p.add_argument("--count", type=int, default=20, metavar="N", help="modes to print (default 20)")
    add_drive_options(p)
    p.add_argument("--json", metavar="OUT", help="write the modes as JSON")
    file_options(p, inputs=("--model",), outputs={"--json": "text"})
    p.set_defaults(run=run)


def run(args) -> int:
    from chatterlab.dynamics import modes

    integer_option(args.count, "--count", minimum=0)
    _, system = load_system(args.model, with_drive=args.with_drive)
    result = modes(system, n_modes=max(args.count, 1))  # a band-limited model (> 1000 DOFs): the lowest --count
    print(f"{'mode':>4}  {'f_n [Hz]':>10}  {'f_d [Hz]':>10}  {'zeta [%]':>8}")
    for i in range(min(args.count, len(result))):
        print(
            f"{i + 1:>4}  {result.freq_hz[i]:>10.2f}  {result.damped_freq_hz[i]:>10.2f}  {100 * result.zeta[i]:>8.3f}"
        )
    if len(result) > args.count:
        print(f"… {len(result) - args.count} more under-damped modes")
    if result.freq_max_hz < float("inf"):
        print(f"band-limited ({system.n_dof} DOFs): every root up to {result.freq_max_hz:.6g} Hz")
    print(
        f"over-damped roots: {result.overdamped_roots.size}, rigid-body roots: {result.n_rigid_body}, "
        f"stable: {'yes' if result.stable else 'NO'}"
    )
    if args.json:
        args.outputs.write_text("--json", json_text(result.to_dict()))
    return 0
