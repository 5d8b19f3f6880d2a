"""Helpers shared by the sub-commands: ranges, atomic writes, JSON."""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import numpy as np

from chatterlab._files import atomic_write
from chatterlab.errors import ConfigError

__all__ = ["parse_range", "atomic_write", "write_json", "to_jsonable"]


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


def write_json(path: str | os.PathLike, data: dict) -> Path:
    """Write ``data`` as indented JSON, atomically."""
    text = json.dumps(to_jsonable(data), indent=2)
    return atomic_write(path, lambda p: p.write_text(text + "\n", encoding="utf-8"))


def positive_option(value: float | None, flag: str, unit: str, *, allow_zero: bool = False) -> float | None:
    """Check a numeric option before the API sees it, so that the message names the flag."""
    if value is None:
        return None
    ok = math.isfinite(value) and (value >= 0 if allow_zero else value > 0)
    if not ok:
        raise ConfigError(f"{flag}: expected a number {'>=' if allow_zero else '>'} 0 {unit}, got {value:g}")
    return value


def add_drive_options(parser) -> None:
    """``--with-drive`` / ``--without-drive`` (default: with the drives when the model has any)."""
    group = parser.add_mutually_exclusive_group()
    group.add_argument("--with-drive", dest="with_drive", action="store_true", default=True,
                       help="couple the model's feed drives to the structure (default when it has drives)")
    group.add_argument("--without-drive", dest="with_drive", action="store_false",
                       help="the structure alone, drives removed")


def load_system(path: str, *, with_drive: bool):
    """Load a model file; returns ``(model, system)`` with the drives coupled or not."""
    from chatterlab.io import load_model

    model = load_model(path)
    return model, model.system(with_drive=with_drive)


def save_figure(path: str | os.PathLike, figure) -> Path:
    """Save a matplotlib figure atomically; the format follows the suffix."""
    fmt = Path(path).suffix.lstrip(".") or "png"
    return atomic_write(path, lambda p: figure.savefig(p, format=fmt, dpi=150, bbox_inches="tight"))
