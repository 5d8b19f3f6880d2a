"""``chatterlab lobes``: the stability lobe diagram of a measured FRF or a model (eqs. 7–8)."""

from __future__ import annotations

import sys

from chatterlab import units
from chatterlab.cli import _milling
from chatterlab.cli._common import (
    add_drive_options,
    figure_writer,
    file_options,
    integer_option,
    json_text,
    load_system,
    model_point,
    parse_range,
)
from chatterlab.cli._measured import cut_for_measured_frf, read_measured_frf
from chatterlab.cli.tap import add_processing_options, tap_frf
from chatterlab.errors import ConfigError

DEFAULT_SPEED_POINTS = 2000
#: API names in messages → the flags that set them (docs/conventions.md, "Errors").
FLAGS = {
    "c0": "--c0",
    "factor": "--factor",
    "speed_rpm": "--speed-rpm",
    "n_speeds": "--speed-points",
    "n_lobes": "--lobes",
    "point": "--point",
    "source": "--frf/--model",
    "system": "--model",
    "min_coherence": "--min-coherence",
    "; give freq_hz (the frequencies, Hz) to lobes(), or freq_max_hz here": " (a model without resonances has no lobes)",
    **_milling.FLAGS,
}


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "lobes",
        help="stability lobe diagram of an FRF file or a model",
        description="Limit width of cut b_lim (eq. 7) against spindle speed (eq. 8), with its lower envelope; "
        "for a milling cut the limit axial depth a_lim (docs/milling.md).",
    )
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--frf", metavar="FILE", help="measured receptance/mobility/inertance (.uff, .unv, .csv, .frf)")
    src.add_argument("--model", metavar="FILE", help="model file (TOML) with a [cut] table")
    src.add_argument(
        "--tap", metavar="FILE", help="tap-test time records (as `chatterlab tap FILE`), straight to the lobes"
    )
    add_processing_options(p)
    p.add_argument(
        "--convention",
        choices=("plus", "minus"),
        help="time convention of the --frf file: plus e^(+jωt) (as is), minus e^(-jωt) (conjugated); "
        "needed when a driving point looks like e^(-jωt)",
    )
    p.add_argument(
        "--c0",
        type=units.option(units.CUTTING_FORCE_CONSTANT, "N/m^2", flag="--c0"),
        metavar="C0",
        help="cutting force constant C0, N/m² or with a unit: 2e9, 2000N/mm^2, 2GPa (required with --frf)",
    )
    orient = p.add_mutually_exclusive_group()
    orient.add_argument("--factor", type=float, metavar="F", help="directional factor of a single FRF (default 1)")
    orient.add_argument(
        "--beta",
        type=units.option(units.ANGLE, "deg", flag="--beta"),
        metavar="DEG",
        help="force angle β from the tangent axis (paper, assumption 4): f = cos β·t + sin β·n; "
        "on a 1×1 FRF factor = sin β",
    )
    p.add_argument(
        "--normal",
        metavar="CHANNEL",
        help="channel of a 2×2/3×3 --frf along the chip-thickness normal n: its name (1.+X), "
        "position (1) or direction (X)",
    )
    p.add_argument(
        "--tangent",
        metavar="CHANNEL",
        help="channel of --frf along the cutting speed t, for --beta (default: the other one of a 2×2)",
    )
    p.add_argument(
        "--speed-rpm",
        required=True,
        metavar="MIN:MAX",
        type=units.range_option(units.SPINDLE_SPEED, "rpm", flag="--speed-rpm"),
        help="spindle-speed range, rpm (or with units: 1000rpm:50rps)",
    )
    p.add_argument(
        "--speed-points",
        type=int,
        metavar="N",
        help=f"points of the speed grid (default {DEFAULT_SPEED_POINTS}; {_milling.EXACT_SPEED_POINTS} for the exact "
        "milling methods)",
    )
    p.add_argument("--lobes", type=int, metavar="N", help="highest lobe number N (default: all lobes in the range)")
    p.add_argument("--point", metavar="NAME", help="tool point of the model (default: the model's)")
    add_drive_options(p)
    _milling.add_milling_options(p)
    p.add_argument("--json", metavar="OUT", help="write the diagram as JSON (the envelope, the lobes as drawn)")
    p.add_argument("--json-full", action="store_true", help="with --json: every lobe at every frequency")
    p.add_argument("--csv", metavar="OUT", help="write the envelope as CSV")
    p.add_argument("--plot", metavar="OUT.png", help="write the lobe diagram figure")
    file_options(
        p,
        inputs=("--frf", "--model", "--tap", "--frf-xy", "--frf-yx", "--frf-yy"),
        outputs={"--json": "text", "--csv": "text", "--plot": "binary"},
    )
    p.set_defaults(run=run)


def _cut_for_frf(args, measured):
    if args.c0 is None:
        raise ConfigError("--c0: the cutting force constant (N/m²) is required with --frf and --tap")
    return cut_for_measured_frf(
        measured,
        c0=args.c0,
        factor=args.factor,
        beta_deg=args.beta,
        normal=args.normal,
        tangent=args.tangent,
        source=args.frf or args.tap,
    )


def _cut_for_model(args, model):
    from dataclasses import replace

    if model.cut is None:
        raise ConfigError(f"{args.model}: the model has no [cut] table; add one or give the cut on the command line")
    if args.beta is not None:
        raise ConfigError("--beta: applies to --frf; for a model set beta_deg in its [cut] table")
    if args.normal is not None or args.tangent is not None:
        raise ConfigError("--normal/--tangent: apply to --frf; for a model set the directions in its [cut] table")
    cut = model.cut
    if args.c0 is not None:
        cut = replace(cut, c0=args.c0)
    if args.factor is not None:
        cut = replace(cut, factor=args.factor)
    return cut


_TURNING_FLAGS = {"c0": "--c0", "factor": "--factor", "beta": "--beta", "normal": "--normal", "tangent": "--tangent"}


def _refuse_turning_flags(args, why: str) -> None:
    given = [flag for dest, flag in _TURNING_FLAGS.items() if getattr(args, dest) is not None]
    if given:
        raise ConfigError(f"{given[0]}: applies to a turning cut; {why}")


def _milling_source(args, model, system):
    """``(source, cut, point)`` of a milling cut, or None when the cut is a turning one.

    ``model`` and ``system``: those of ``--model`` (None with ``--frf`` or ``--tap``).
    """
    from chatterlab.process import MillingCut

    if args.tap:
        if _milling.milling_flags_given(args):
            raise ConfigError("--tap: a tap test gives one FRF; milling needs the 2×2 tool tip (--frf, --frf-yy …)")
        return None
    if args.frf:
        if not _milling.milling_flags_given(args):
            return None
        _refuse_turning_flags(args, "milling uses --kt and --kr")
        args.progress("reading the FRF")
        return _milling.measured_tool_tip(args), _milling.milling_cut(args), None
    if not isinstance(model.cut, MillingCut):
        if _milling.milling_flags_given(args):
            raise ConfigError(f'{args.model}: the model\'s [cut] is not a milling cut (kind = "milling")')
        return None
    _refuse_turning_flags(args, f"{args.model} has a milling cut (set K_t, K_r with --kt, --kr)")
    return system, _milling.milling_cut(args, model.cut), model_point(model, args.point)


def _run_milling(args, milling, lo: float, hi: float) -> int:
    import numpy as np

    source, cut, point = milling
    method = _milling.method_for(args, source)
    if args.speed_points is None:
        args.speed_points = _milling.EXACT_SPEED_POINTS if method in _milling.EXACT else DEFAULT_SPEED_POINTS
    args.progress("lobes")
    if method in _milling.EXACT:
        result = _milling.run_exact(args, method, source, cut, point, lo, hi)
        print(
            f"a_lim,min = {result.b_lim_min_m * 1e3:.3f} mm (axial depth) at {result.speed_rpm_at_min:.0f} rpm, "
            f"chatter at {result.chatter_freq_hz_at_min:.1f} Hz ({method}, {cut.tool.teeth} teeth, "
            f"a_e/D {cut.immersion:.3g}, {cut.mode})"
        )
        kinds = np.array(result.bifurcation)
        finite = result.b_lim_m[np.isfinite(result.b_lim_m)]
        # a variable pitch's period is the revolution: a multiplier at +1 (fold) is possible there
        counts = [f"{kind} at {np.sum(kinds == kind)}" for kind in ("hopf", "flip", "fold")]
        shown = counts if np.any(kinds == "fold") else counts[:2]
        print(
            f"limit over {lo:g}–{hi:g} rpm: {np.min(finite) * 1e3:.3f} … {np.max(finite) * 1e3:.3f} mm at "
            f"{result.speed_rpm.size} speeds ({', '.join(shown)})"
        )
        _write_exact(args, result)
        return 0
    diagram = _milling.run_milling(args, method, source, cut, point, lo, hi)
    if not diagram.lobes:
        raise ConfigError(f"--speed-rpm/--lobes: no lobe lies in {lo:g}–{hi:g} rpm; raise --lobes or widen --speed-rpm")
    print(
        f"a_lim,min = {diagram.b_lim_min_m * 1e3:.3f} mm (axial depth) at {diagram.speed_rpm_at_min:.0f} rpm, "
        f"chatter at {diagram.chatter_freq_hz_at_min:.1f} Hz ({method}, {cut.tool.teeth} teeth, "
        f"a_e/D {cut.immersion:.3g}, {cut.mode})"
    )
    _write(args, diagram, lo, hi, "k")
    return 0


def _write_exact(args, result) -> None:
    """--json, --csv (speed_rpm,b_lim_m,chatter_freq_hz,bifurcation) and --plot of an exact milling result."""
    if args.json:
        args.outputs.write_text("--json", json_text(result.to_dict()))
    if args.csv:
        rows = zip(result.speed_rpm, result.b_lim_m, result.chatter_freq_hz, result.bifurcation)
        text = "speed_rpm,b_lim_m,chatter_freq_hz,bifurcation\n" + "".join(
            f"{s:.9g},{b:.9g},{f:.9g},{kind}\n" for s, b, f, kind in rows
        )
        args.outputs.write_text("--csv", text)
    if args.plot:
        import matplotlib

        matplotlib.use("Agg")
        ax = result.plot()
        args.outputs.write("--plot", figure_writer(ax.figure))


def _write(args, diagram, lo: float, hi: float, lobe_name: str) -> None:
    import numpy as np

    env = diagram.b_lim_envelope_m
    ns = [lobe.N for lobe in diagram.lobes]
    print(
        f"envelope over {lo:g}–{hi:g} rpm: {np.min(env) * 1e3:.3f} … {np.max(env) * 1e3:.3f} mm "
        f"(lobes {lobe_name} = {min(ns)}…{max(ns)})"
    )
    if args.json:
        args.outputs.write_text("--json", json_text(diagram.to_dict(full=args.json_full)))
    if args.csv:
        args.outputs.write("--csv", diagram.to_csv)
    if args.plot:
        import matplotlib

        matplotlib.use("Agg")
        ax = diagram.plot()
        args.outputs.write("--plot", figure_writer(ax.figure))


def run(args) -> int:

    from chatterlab.process import lobes

    lo, hi = parse_range(args.speed_rpm, "--speed-rpm")
    if lo <= 0:
        raise ConfigError(f"--speed-rpm: spindle speeds must be > 0 rpm, got {lo:g}:{hi:g}")
    integer_option(args.speed_points, "--speed-points", minimum=2)
    integer_option(args.lobes, "--lobes", minimum=0)
    if args.json_full and not args.json:
        raise ConfigError("--json-full: goes with --json FILE (it says how much the JSON holds)")
    model = system = None
    if args.model:
        args.progress("building the model")
        model, system = load_system(args.model, with_drive=args.with_drive)
    milling = _milling_source(args, model, system)
    if milling is not None:
        return _run_milling(args, milling, lo, hi)
    if args.speed_points is None:
        args.speed_points = DEFAULT_SPEED_POINTS
    if args.frf:
        args.progress("reading the FRF")
        source = read_measured_frf(args.frf, convention=args.convention)
        cut, point = _cut_for_frf(args, source), None
    elif args.tap:
        args.progress("processing the tap test")
        source = tap_frf(args.tap, args, out=sys.stderr).reliable_frf(args.min_coherence)
        cut, point = _cut_for_frf(args, source), None
    else:
        source = system
        cut, point = _cut_for_model(args, model), model_point(model, args.point)
    args.progress("lobes")
    diagram = lobes(source, cut, speed_rpm=(lo, hi), n_speeds=args.speed_points, n_lobes=args.lobes, point=point)
    if not diagram.lobes:
        upto = "" if args.lobes is None else f" N <= {args.lobes}"
        raise ConfigError(
            f"--speed-rpm/--lobes: no lobe{upto} lies in {lo:g}–{hi:g} rpm; raise --lobes or widen --speed-rpm"
        )
    print(
        f"b_lim,min = {diagram.b_lim_min_m * 1e3:.3f} mm at {diagram.speed_rpm_at_min:.0f} rpm, "
        f"chatter at {diagram.chatter_freq_hz_at_min:.1f} Hz"
    )
    _write(args, diagram, lo, hi, "N")
    return 0
