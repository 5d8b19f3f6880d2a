"""The cross-slide model file: where it lives, its units and its ``{value, unit, source, note}`` entries.

A cross-slide file (``data/cross_slide.toml`` and its edited copies) writes every number as an
entry ``{value, unit, source, note}``; :func:`value` gives it in SI through the one unit table
(:mod:`chatterlab.units`), :func:`entries` walks them all (for the calibration and the report).
"""

from __future__ import annotations

import tomllib
from collections.abc import Mapping
from importlib import resources
from pathlib import Path

from chatterlab._config import quantity, unit_factor
from chatterlab._reading import MODEL_FILE, read_toml
from chatterlab.errors import ConfigError

__all__ = ["DATA_FILE", "FILE_UNITS", "entries", "load_data", "unit_scale", "value"]

DATA_FILE = "cross_slide.toml"
#: The units a cross-slide file may use; their factors to SI come from :mod:`chatterlab.units`.
FILE_UNITS = (
    "-",
    "%",
    "mm",
    "mH",
    "m",
    "kg",
    "s",
    "Pa",
    "Hz",
    "deg",
    "Ohm",
    "kg/m^3",
    "kg·m^2",
    "N/m",
    "N/m^2",
    "N·m/rad",
    "N·s/m",
    "N·s/m^3",
    "V·s/rad",
    "N·m/A",
    "V/A",
    "A·s/rad",
    "1/s",
)
#: Units whose values stay as written: the file's angles are named for their unit (``beta_deg``,
#: ``inclination_deg``) and converted where they are used.
_KEPT_AS_WRITTEN = frozenset({"deg"})


def load_data(path: str | Path | None = None) -> dict:
    """The parsed model file (default: the built-in ``data/cross_slide.toml``).

    Parameters
    ----------
    path : str or Path, optional
        The model file; default: the built-in ``data/cross_slide.toml``.
    """
    try:
        if path is None:
            text = resources.files("chatterlab.models").joinpath("data", DATA_FILE).read_text(encoding="utf-8")
            return tomllib.loads(text)
        return read_toml(path, MODEL_FILE)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"model file {str(path or DATA_FILE)!r}: {exc}") from None


def unit_scale(unit: str, where: str) -> float:
    """Factor from ``unit`` (one of :data:`FILE_UNITS`) to SI by :mod:`chatterlab.units` (mm, mH → 1e-3,
    % → 1e-2); ``"deg"`` → 1 (angles stay in degrees); ConfigError naming ``where`` for any other unit."""
    if unit in _SCALES:  # a build reads ~100 values in a handful of units: each parsed once
        return _SCALES[unit]
    factor = unit_factor(unit, where, units=FILE_UNITS)
    return _SCALES.setdefault(unit, 1.0 if unit in _KEPT_AS_WRITTEN else factor)


#: Factors of the units of :data:`FILE_UNITS` met so far (:func:`unit_scale`; unknown units raise, never kept).
_SCALES: dict[str, float] = {}


def value(entry, where: str):
    """SI value of a ``{value, unit}`` entry (mm, mH → ×1e-3, % → ×1e-2; see :func:`unit_scale`); arrays as ndarray."""
    return quantity(entry, where, scale=unit_scale)


def entries(data: Mapping, prefix: str = ""):
    """Every ``{value, …}`` entry of the model data as ``(path, entry)``, in file order."""
    if isinstance(data, Mapping) and "value" in data and "source" in data:
        yield prefix, data
        return
    if isinstance(data, Mapping):
        for key, item in data.items():
            yield from entries(item, f"{prefix}.{key}" if prefix else str(key))
    elif isinstance(data, list):
        for i, item in enumerate(data):
            yield from entries(item, f"{prefix}.{i}")
