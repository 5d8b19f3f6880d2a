"""Helpers shared by the sub-commands: ranges, models, the declared input and output files, JSON."""

from __future__ import annotations

import json
import math
import re
import sys
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Literal, overload

from chatterlab._files import OutputKind, OutputSet
from chatterlab.errors import ConfigError

__all__ = [
    "add_frf_layout_option",
    "parse_range",
    "file_options",
    "json_text",
    "to_jsonable",
    "load_model_option",
    "load_system",
    "error_message",
    "in_flag_terms",
    "integer_option",
    "model_point",
    "check_channels",
    "positive_option",
]


def file_options(parser, *, inputs: tuple[str, ...] = (), outputs: dict[str, OutputKind] | None = None) -> None:
    """Declare which options of ``parser`` name input files and which name outputs (and of what kind).

    :func:`chatterlab.cli.main` checks every given output against the inputs and the other outputs
    before the command runs (see :class:`chatterlab._files.OutputSet`), hands the command the set as
    ``args.outputs``, and commits it only when the command succeeds.
    """
    parser.set_defaults(input_options=tuple(inputs), output_options=dict(outputs or {}))


def option_dest(flag: str) -> str:
    """The argparse destination of ``flag`` (``--model-out`` → ``model_out``; a positional is its name)."""
    return flag.lstrip("-").replace("-", "_")


def declared_outputs(args) -> OutputSet:
    """The :class:`OutputSet` of a parsed command line, every output checked against every input."""
    outputs = OutputSet(command=args.command)
    for flag in getattr(args, "input_options", ()):
        value = getattr(args, option_dest(flag), None)
        if value:
            outputs.add_input(flag, value)
    for flag, kind in getattr(args, "output_options", {}).items():
        value = getattr(args, option_dest(flag), None)
        if value is not None:
            outputs.declare(flag, value, kind=kind)
    return outputs


@overload
def parse_range(
    text: str | tuple[float, ...], option: str, *, with_step: Literal[False] = False
) -> tuple[float, float]: ...
@overload
def parse_range(
    text: str | tuple[float, ...], option: str, *, with_step: Literal[True]
) -> tuple[float, float, float]: ...
def parse_range(text: str | tuple[float, ...], option: str, *, with_step: bool = False) -> tuple[float, ...]:
    """``"MIN:MAX"`` (or ``"MIN:MAX:STEP"`` when ``with_step``) → floats; MIN < MAX, STEP > 0.

    A tuple was already read, with its units, by the option's ``type=`` (:func:`chatterlab.units.range_option`).
    """
    if isinstance(text, tuple):
        return text
    parts = text.split(":")
    want = 3 if with_step else 2
    form = "MIN:MAX:STEP" if with_step else "MIN:MAX"
    if len(parts) != want:
        raise ConfigError(f"{option}: expected {form}, got {text!r}")
    try:
        values = tuple(float(p) for p in parts)
    except ValueError:
        raise ConfigError(f"{option}: expected numbers in {form}, got {text!r}") from None
    if not all(math.isfinite(x) for x in values):
        raise ConfigError(f"{option}: expected finite numbers, got {text!r}")
    if values[0] < 0 or values[1] <= values[0]:
        raise ConfigError(f"{option}: expected 0 <= MIN < MAX, got {text!r}")
    if with_step and values[2] <= 0:
        raise ConfigError(f"{option}: expected STEP > 0, got {text!r}")
    return values


def to_jsonable(obj):
    """numpy scalars/arrays → Python numbers/lists, recursively; non-finite floats → None."""
    import numpy as np

    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist())
    if isinstance(obj, (np.bool_, bool)):
        return bool(obj)
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        x = float(obj)
        return x if math.isfinite(x) else None
    return obj


def json_text(data: dict) -> str:
    """``data`` as indented JSON text (numpy values converted, non-finite numbers as null)."""
    return json.dumps(to_jsonable(data), indent=2) + "\n"


def in_flag_terms(message: str, flags: Mapping[str, str]) -> str:
    """An API error message in the terms of the command line: API names replaced by their flags.

    ``flags`` is the command's ``FLAGS`` table, ``{API argument or phrase: what the user types}``,
    e.g. ``{"dt_s": "--dt"}``; it is the one place where API names meet flags (docs/conventions.md,
    "Errors").  The argument an API message starts with (``"c0: expected …"``) is replaced
    whatever it is; elsewhere in the message only names that cannot be English words — with an
    underscore, such as ``resolve_hz`` or ``on_coarse='substep'`` — so that "the directional
    factor" stays prose.  Names inside quotes (a channel ``'tool_x.u'``) are left alone.  A key
    with spaces is a phrase of API advice ("give freq_hz … to lobes()"), replaced as written.
    """
    for name in sorted(flags, key=len, reverse=True):
        flag = flags[name]
        if message.startswith(f"{name}:"):
            message = flag + message[len(name) :]
        if " " in name:  # a phrase of API advice, replaced as written
            message = message.replace(name, flag)
        elif "_" in name:
            # A function replacement: a flag's text is inserted as is, never read as a pattern.
            message = re.sub(rf"(?<![\w.'\"-]){re.escape(name)}(?![\w'\"])", _literal(flag), message)
    return message


def _literal(text: str) -> Callable[[re.Match[str]], str]:
    """A :func:`re.sub` replacement that inserts ``text`` literally (no backslash escapes)."""
    return lambda _match: text


def error_message(exc: BaseException, args) -> str:
    """The one-line message of ``exc`` for the command ``args.run`` belongs to, in its flags' terms.

    A message about a file the user named (it starts with that path) is left as it is: it names
    the file's own tables and keys, which may look like API names (``[structure.modes][0].freq_hz``).
    """
    message = str(exc)
    files = [value for value in vars(args).values() if isinstance(value, str) and value]
    if any(message.startswith(f"{path}:") for path in files):
        return message
    return in_flag_terms(message, getattr(sys.modules[args.run.__module__], "FLAGS", {}))


def integer_option(value: int | None, flag: str, *, minimum: int) -> int | None:
    """Check an integer option before the API sees it, so that the message names the flag."""
    if value is not None and value < minimum:
        raise ConfigError(f"{flag}: expected an integer >= {minimum}, got {value}")
    return value


def model_point(model, name: str | None, flag: str = "--point") -> str:
    """The tool point ``name`` (default: the model's), checked against the model's points."""
    point = name or model.point
    points = getattr(model.structure, "points", None)
    if name is not None and points is not None and point not in points:
        raise ConfigError(f"{flag}: {point!r} is not a point of the model; expected one of {sorted(points)}")
    return point


def check_channels(system, channels, flag: str, *, side: str = "outputs") -> None:
    """Refuse a channel that ``system`` does not have, naming ``flag``.

    A state space has named ``side`` ports (``"outputs"`` or ``"inputs"``); a structure has the
    channels ``point.direction`` of its points.
    """
    points = getattr(system, "points", None)
    if points is not None:
        known = [f"{name}.{d}" for name, point in points.items() for d in point.directions]
    else:
        known = list(getattr(system, side, ()))
    for channel in channels:
        if known and channel not in known:
            raise ConfigError(f"{flag}: {channel!r} is not a channel of the model; expected one of {known}")


def positive_option(value: float | None, flag: str, unit: str, *, allow_zero: bool = False) -> float | None:
    """Check a numeric option before the API sees it, so that the message names the flag."""
    if value is None:
        return None
    ok = math.isfinite(value) and (value >= 0 if allow_zero else value > 0)
    if not ok:
        raise ConfigError(f"{flag}: expected a number {'>=' if allow_zero else '>'} 0 {unit}, got {value:g}")
    return value


def add_frf_layout_option(parser) -> None:
    """``--frf-layout clean|exporter``: the layout of a ``.frf`` file the command writes."""
    parser.add_argument(
        "--frf-layout",
        choices=("clean", "exporter"),
        default="clean",
        help="layout of a .frf --out: clean three columns (default) or as CutPro exporters write it "
        "(header after the first line's numbers, lines ending in a tab)",
    )


def add_drive_options(parser) -> None:
    """``--with-drive`` / ``--without-drive`` (default: with the drives when the model has any)."""
    group = parser.add_mutually_exclusive_group()
    group.add_argument(
        "--with-drive",
        dest="with_drive",
        action="store_true",
        default=True,
        help="couple the model's feed drives to the structure (default when it has drives)",
    )
    group.add_argument(
        "--without-drive", dest="with_drive", action="store_false", help="the structure alone, drives removed"
    )


def load_model_option(ref: str, flag: str = "--model"):
    """The model of ``--model``: a model file, or the name of a built-in machine (``cross_slide``)."""
    from chatterlab.io import load_model

    if Path(ref).suffix or Path(ref).exists():
        return load_model(ref)
    from chatterlab.models import built_in

    return built_in(ref, what=f"{flag} {ref}")


def load_system(ref: str, *, with_drive: bool):
    """The model of ``--model`` and its system with the drives coupled or not: ``(model, system)``."""
    model = load_model_option(ref)
    return model, model.system(with_drive=with_drive)


def figure_writer(figure, *, dpi: int = 150):
    """A writer of ``figure`` for :meth:`OutputSet.write`; the format follows the file's suffix."""

    def write(path: Path) -> None:
        figure.savefig(path, format=path.suffix.lstrip(".") or "png", dpi=dpi, bbox_inches="tight")

    return write
