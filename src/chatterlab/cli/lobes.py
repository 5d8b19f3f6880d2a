"""``chatterlab lobes``: the stability lobe diagram of a measured FRF or a model (eqs. 7–8)."""

from __future__ import annotations

import numpy as np

from chatterlab.cli._common import add_drive_options, atomic_write, load_system, parse_range, save_figure, write_json
from chatterlab.errors import ConfigError

DEFAULT_SPEED_POINTS = 2000


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "lobes",
        help="stability lobe diagram of an FRF file or a model",
        description="Limit width of cut b_lim (eq. 7) against spindle speed (eq. 8), with its lower envelope.",
    )
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--frf", metavar="FILE", help="measured receptance/mobility/inertance (.uff, .unv, .csv, .frf)")
    src.add_argument("--model", metavar="FILE", help="model file (TOML) with a [cut] table")
    p.add_argument("--c0", type=float, metavar="N_PER_M2", help="cutting force constant C0, N/m² (required with --frf)")
    orient = p.add_mutually_exclusive_group()
    orient.add_argument("--factor", type=float, metavar="F", help="directional factor of a single FRF (default 1)")
    orient.add_argument("--beta", type=float, metavar="DEG",
                        help="force angle β from the tangent axis (paper, assumption 4): factor = sin β")
    p.add_argument("--speed-rpm", required=True, metavar="MIN:MAX", help="spindle-speed range, rpm")
    p.add_argument("--speed-points", type=int, default=DEFAULT_SPEED_POINTS, metavar="N",
                   help=f"points of the speed grid (default {DEFAULT_SPEED_POINTS})")
    p.add_argument("--lobes", type=int, metavar="N", help="highest lobe number N (default: all lobes in the range)")
    p.add_argument("--point", metavar="NAME", help="tool point of the model (default: the model's)")
    add_drive_options(p)
    p.add_argument("--json", metavar="OUT", help="write the diagram as JSON")
    p.add_argument("--csv", metavar="OUT", help="write the envelope as CSV")
    p.add_argument("--plot", metavar="OUT.png", help="write the lobe diagram figure")
    p.set_defaults(run=run)


def _cut_for_frf(args):
    from chatterlab.process import OrthogonalCut

    if args.c0 is None:
        raise ConfigError("--c0: the cutting force constant (N/m²) is required with --frf")
    factor = 1.0 if args.factor is None and args.beta is None else args.factor
    if args.beta is not None:
        if not 0.0 < args.beta < 180.0:
            raise ConfigError(f"--beta: expected an angle strictly between 0 and 180 degrees, got {args.beta:g}")
        factor = float(np.sin(np.radians(args.beta)))
    return OrthogonalCut.single(args.c0, factor=factor)


def _cut_for_model(args, model):
    from dataclasses import replace

    if model.cut is None:
        raise ConfigError(f"{args.model}: the model has no [cut] table; add one or give the cut on the command line")
    if args.beta is not None:
        raise ConfigError("--beta: applies to --frf; for a model set beta_deg in its [cut] table")
    cut = model.cut
    if args.c0 is not None:
        cut = replace(cut, c0=args.c0)
    if args.factor is not None:
        cut = replace(cut, factor=args.factor)
    return cut


def run(args) -> int:
    from chatterlab.process import lobes

    lo, hi = parse_range(args.speed_rpm, "--speed-rpm")
    if lo <= 0:
        raise ConfigError(f"--speed-rpm: spindle speeds must be > 0 rpm, got {args.speed_rpm!r}")
    if args.speed_points < 2:
        raise ConfigError(f"--speed-points: expected an integer >= 2, got {args.speed_points}")
    if args.lobes is not None and args.lobes < 0:
        raise ConfigError(f"--lobes: expected an integer >= 0, got {args.lobes}")
    speed = np.linspace(lo, hi, args.speed_points)
    if args.frf:
        from chatterlab.io import read_frf

        args.progress("reading the FRF")
        source = read_frf(args.frf)
        if source.values.shape[:2] != (1, 1):
            raise ConfigError(
                f"{args.frf}: holds {source.values.shape[0]}×{source.values.shape[1]} responses; "
                "--frf takes one (the direct FRF along the chip-thickness normal)"
            )
        cut, point = _cut_for_frf(args), None
    else:
        args.progress("building the model")
        model, source = load_system(args.model, with_drive=args.with_drive)
        cut, point = _cut_for_model(args, model), args.point or model.point
    args.progress("lobes")
    diagram = lobes(source, cut, speed_rpm=speed, n_lobes=args.lobes, point=point)
    print(f"b_lim,min = {diagram.b_lim_min_m * 1e3:.3f} mm at {diagram.speed_rpm_at_min:.0f} rpm, "
          f"chatter at {diagram.chatter_freq_hz_at_min:.1f} Hz")
    env = diagram.b_lim_envelope_m
    ns = [lobe.N for lobe in diagram.lobes]
    print(f"envelope over {lo:g}–{hi:g} rpm: {np.min(env) * 1e3:.3f} … {np.max(env) * 1e3:.3f} mm "
          f"(lobes N = {min(ns)}…{max(ns)})")
    if args.json:
        write_json(args.json, diagram.to_dict())
    if args.csv:
        atomic_write(args.csv, diagram.to_csv)
    if args.plot:
        import matplotlib

        matplotlib.use("Agg")
        ax = diagram.plot()
        save_figure(args.plot, ax.figure)
    return 0
