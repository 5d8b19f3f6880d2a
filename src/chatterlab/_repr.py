"""Pieces of the one-line ``repr`` of chatterlab's results: counts, ranges and channel lists, no arrays.

A result's ``repr`` says what it is and its key numbers (``FRF(receptance m/N, 1×1 channels
tool.u/tool.u, 2000 freqs 0–1999 Hz)``), so that printing one in a notebook or a log never dumps
its arrays; the arrays are its attributes.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

_MAX_NAMES = 3  # channel lists longer than this are cut: "a, b, c, … (12)"


def span(values, unit: str = "", scale: float = 1.0, fmt: str = ".4g") -> str:
    """``"0–1999 Hz"``: the smallest and largest of ``values`` (times ``scale``), ``"none"`` if empty."""
    arr = np.asarray(values, dtype=float).ravel()
    arr = arr[np.isfinite(arr)]
    suffix = f" {unit}" if unit else ""
    if arr.size == 0:
        return "none"
    lo, hi = scale * float(arr.min()), scale * float(arr.max())
    if lo == hi:
        return f"{lo:{fmt}}{suffix}"
    return f"{lo:{fmt}}–{hi:{fmt}}{suffix}"


def names(items: Sequence[str]) -> str:
    """``"tool.u, tool.v"``, cut to the first few and the count beyond :data:`_MAX_NAMES`."""
    items = list(items)
    if len(items) <= _MAX_NAMES:
        return ", ".join(items)
    return ", ".join(items[:_MAX_NAMES]) + f", … ({len(items)})"


def channels(outputs: Sequence[str], inputs: Sequence[str]) -> str:
    """``"1×1 channels tool.u/tool.u"``: outputs × inputs and their names."""
    return f"{len(outputs)}×{len(inputs)} channels {names(outputs)}/{names(inputs)}"
