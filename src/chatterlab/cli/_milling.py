"""``chatterlab lobes`` for a milling cut: its flags, the measured 2×2 tool-tip FRF, the methods.

A milling cut comes from a model file (``[cut] kind = "milling"``) or, with ``--frf``, from the
flags (``--kt`` selects milling).  Flags given with a model override its values.  The measured
tool tip is either one file holding the 2×2 FRF (UFF 58 records with directions X and Y — x the
feed, y the normal) or one file per channel: ``--frf`` the xx FRF, ``--frf-yy`` the yy FRF and,
optionally, ``--frf-xy`` / ``--frf-yx`` the cross terms (one of them: the other by reciprocity;
none: zero, said in one line).
"""

from __future__ import annotations

from dataclasses import replace
from typing import Literal

from chatterlab import units
from chatterlab.cli._measured import read_measured_frf
from chatterlab.errors import ConfigError

__all__ = [
    "EXACT",
    "METHODS",
    "add_milling_options",
    "measured_tool_tip",
    "method_for",
    "milling_cut",
    "milling_flags_given",
    "run_exact",
    "run_milling",
]

METHODS = ("zoa", "multi-frequency", "sdm", "spectral")
EXACT = ("sdm", "spectral")
DEFAULT_HARMONICS = 2
EXACT_SPEED_POINTS = 400

#: Milling API names in messages → the flags (merged into cli.lobes.FLAGS).
FLAGS = {
    "kt": "--kt",
    "kr": "--kr",
    "teeth": "--teeth",
    "diameter": "--diameter",
    "radial_depth": "--radial-depth",
    "pitch_deg": "--pitch-deg",
    "helix_deg": "--helix-deg",
    "harmonics": "--harmonics",
}

_CHANNEL_FLAGS = {"xy": "--frf-xy", "yx": "--frf-yx", "yy": "--frf-yy"}  # = chatterlab.io.tool_tip.CHANNEL_FLAGS
_MILLING_DESTS = ("kt", "kr", "teeth", "diameter", "radial_depth", "mode", "pitch_deg", "helix_deg")


def _pitch(text: str) -> tuple[float, ...]:
    try:
        return tuple(float(x) for x in text.split(","))
    except ValueError:
        raise ConfigError(f"--pitch-deg: expected angles in degrees separated by commas, got {text!r}") from None


def add_milling_options(parser) -> None:
    """The milling flags of ``lobes`` (units as users write them; bare numbers in N/m² and mm)."""
    g = parser.add_argument_group('milling (a [cut] kind = "milling" in --model, or --kt with --frf)')
    coefficient = units.CUTTING_COEFFICIENT
    g.add_argument(
        "--kt",
        type=units.option(coefficient, "N/m^2", flag="--kt"),
        metavar="KT",
        help="tangential cutting-force coefficient K_t, N/m² or with a unit: 6e8, 600N/mm^2, 600MPa",
    )
    g.add_argument(
        "--kr",
        type=units.option(coefficient, "N/m^2", flag="--kr"),
        metavar="KR",
        help="radial cutting-force coefficient K_r, N/m² or with a unit (required with --kt)",
    )
    g.add_argument("--teeth", type=int, metavar="N", help="number of teeth of the cutter")
    size = units.TOOL_SIZE
    g.add_argument(
        "--diameter",
        type=units.option(size, "mm", flag="--diameter"),
        metavar="D",
        help="cutter diameter, mm (20, 20mm)",
    )
    g.add_argument(
        "--radial-depth",
        type=units.option(size, "mm", flag="--radial-depth"),
        metavar="AE",
        help="radial depth of cut a_e, mm (2, 2mm), at most the diameter",
    )
    g.add_argument("--mode", choices=("down", "up", "slot"), help="down (climb) or up milling, or slotting")
    g.add_argument("--pitch-deg", type=_pitch, metavar="P1,P2,…", help="pitch angles, deg, summing to 360")
    g.add_argument("--helix-deg", type=float, metavar="DEG", help="helix angle, deg")
    g.add_argument(
        "--method",
        choices=METHODS,
        help="milling stability method: exact (sdm, spectral: default for a model) or frequency domain (zoa: "
        "default for a measured FRF; multi-frequency adds --harmonics tooth-passing harmonics)",
    )
    g.add_argument(
        "--harmonics",
        type=int,
        metavar="H",
        help=f"with --method multi-frequency: harmonics each side (default {DEFAULT_HARMONICS}; 0 is ZOA)",
    )
    for channel, flag in _CHANNEL_FLAGS.items():
        g.add_argument(flag, metavar="FILE", help=f"measured {channel} FRF of the tool tip (with --frf the xx one)")


def milling_flags_given(args) -> bool:
    """Whether any milling flag was given."""
    return any(getattr(args, dest) is not None for dest in (*_MILLING_DESTS, "method", "harmonics")) or any(
        getattr(args, flag.lstrip("-").replace("-", "_")) is not None for flag in _CHANNEL_FLAGS.values()
    )


def measured_tool_tip(args):
    """The 2×2 receptance of ``--frf`` (and ``--frf-yy`` …) with channels ("x", "y") (:func:`chatterlab.io.tool_tip_frf`)."""
    from chatterlab.io import tool_tip_frf

    first = read_measured_frf(args.frf, convention=args.convention)
    channels = {}
    for channel, flag in _CHANNEL_FLAGS.items():
        path = getattr(args, flag.lstrip("-").replace("-", "_"))
        if path is not None:
            channels[channel] = (read_measured_frf(path, convention=args.convention), path)
    return tool_tip_frf(first, args.frf, channels)


def milling_cut(args, base=None):
    """The :class:`~chatterlab.process.MillingCut` of the flags, over ``base`` (a model's cut) if given."""
    from chatterlab.io import milling_cut_from_values

    if base is None:
        return milling_cut_from_values(
            kt=args.kt,
            kr=args.kr,
            teeth=args.teeth,
            diameter_m=None if args.diameter is None else args.diameter * 1e-3,
            radial_depth_m=None if args.radial_depth is None else args.radial_depth * 1e-3,
            mode=args.mode,
            pitch_deg=args.pitch_deg,
            helix_deg=args.helix_deg,
        )
    tool = base.tool
    changes = {"teeth": args.teeth, "diameter": None if args.diameter is None else args.diameter * 1e-3}
    changes.update(pitch_deg=args.pitch_deg, helix_deg=args.helix_deg)
    changes = {k: v for k, v in changes.items() if v is not None}
    if "teeth" in changes and "pitch_deg" not in changes:
        changes["pitch_deg"] = None  # a new number of teeth: uniform pitch unless given
        changes["runout"] = None
    if changes:
        tool = replace(tool, **changes)
    cut_changes = {"kt": args.kt, "kr": args.kr, "mode": args.mode}
    cut_changes["radial_depth"] = None if args.radial_depth is None else args.radial_depth * 1e-3
    return replace(base, tool=tool, **{k: v for k, v in cut_changes.items() if v is not None})


def method_for(args, source) -> str:
    """``--method``, or the default: the exact spectral method for a model, ZOA for a measured FRF."""
    from chatterlab.dynamics import FRF

    measured = isinstance(source, FRF)
    method = args.method or ("zoa" if measured else "spectral")
    if method in EXACT and measured:
        raise ConfigError(
            f"--method: {method} needs a model (the exact methods integrate its equations of motion); for a measured "
            "FRF use zoa or multi-frequency, or fit it first (chatterlab fit, docs/milling.md)"
        )
    if args.harmonics is not None and method != "multi-frequency":
        raise ConfigError("--harmonics: goes with --method multi-frequency")
    for flag, given in (("--lobes", args.lobes is not None), ("--json-full", args.json_full)):
        if method in EXACT and given:
            raise ConfigError(f"{flag}: applies to the lobe methods (zoa, multi-frequency), not to {method}")
    return method


def run_exact(args, method: str, source, cut, point, lo: float, hi: float):
    """The exact limit (:func:`chatterlab.process.milling.milling_stability`) on the speed grid."""
    import numpy as np

    from chatterlab.process.milling import milling_stability

    exact: Literal["sdm", "spectral"] = "sdm" if method == "sdm" else "spectral"
    return milling_stability(source, cut, np.linspace(lo, hi, args.speed_points), method=exact, point=point)


def run_milling(args, method: str, source, cut, point, lo: float, hi: float):
    """The milling lobe diagram of ``method`` (zoa or multi-frequency) on ``source``."""
    from chatterlab.process.milling import multi_frequency_lobes, zoa_lobes

    common = dict(speed_rpm=(lo, hi), n_speeds=args.speed_points, n_lobes=args.lobes, point=point)
    if method == "zoa":
        return zoa_lobes(source, cut, **common)
    harmonics = DEFAULT_HARMONICS if args.harmonics is None else args.harmonics
    return multi_frequency_lobes(source, cut, harmonics=harmonics, **common)
