"""Typed, strict access to the tables of a parsed model file.

A :class:`Table` knows where it sits in the file (``model.toml: [structure.modes][2]``) and
which keys it allows, so every error names the file, the table, the key and what was expected,
and a misspelt key is refused rather than ignored.  Indices of arrays of tables count from 0, as
in the parsed data (``data["structure"]["modes"][2]``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

from chatterlab.errors import ConfigError

__all__ = ["Table", "describe"]

_REQUIRED = object()


def describe(value) -> str:
    """A short rendering of a TOML value for an error message."""
    if isinstance(value, Mapping):
        return "a table"
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _is_number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


class Table:
    """One TOML table of a model file, read with the keys it allows.

    Parameters
    ----------
    data : mapping
        The parsed table.
    source : str
        The file name (or ``"<dict>"``) that messages start with.
    name : str
        Dotted table name, e.g. ``"structure.modes"``; ``""`` for the root.
    allowed : sequence of str
        Every key the table may hold.
    index : int, optional
        Position in an array of tables.
    """

    def __init__(self, data, source: str, name: str, allowed: Sequence[str], *, index: int | None = None):
        self.source, self.name, self.index = source, name, index
        if not isinstance(data, Mapping):
            raise ConfigError(f"{self.where}: expected a table, got {describe(data)}")
        unknown = [k for k in data if k not in allowed]
        if unknown:
            raise ConfigError(f"{self.where}: unknown key {unknown[0]!r}; allowed keys are {list(allowed)}")
        self.data = data

    @property
    def where(self) -> str:
        """``"file: [table][i]"`` (or just ``"file"`` for the root)."""
        if not self.name:
            return self.source
        return f"{self.source}: [{self.name}]" + (f"[{self.index}]" if self.index is not None else "")

    def at(self, key: str) -> str:
        """Where ``key`` of this table is, for messages."""
        return f"{self.where}.{key}" if self.name else f"{self.source}: {key}"

    def __contains__(self, key: str) -> bool:
        return key in self.data

    def keys(self):
        return self.data.keys()

    def raw(self, key: str, default=_REQUIRED):
        """The value of ``key`` as parsed; a missing required key is an error."""
        if key in self.data:
            return self.data[key]
        if default is _REQUIRED:
            raise ConfigError(f"{self.where}: missing required key {key!r}")
        return default

    def fail(self, key: str, expected: str, value) -> ConfigError:
        """The error for a bad ``key``: ``where.key: expected …, got …``."""
        return ConfigError(f"{self.at(key)}: expected {expected}, got {describe(value)}")

    # ------------------------------------------------------------------ scalars
    def number(self, key: str, *, minimum: float | None = None, strict: bool = True, unit: str = "", default=_REQUIRED) -> float:
        """A finite number, ``> minimum`` (``strict``) or ``>= minimum``."""
        if key not in self.data and default is not _REQUIRED:
            return default
        value = self.raw(key)
        bound = ""
        if minimum is not None:
            bound = f" {'>' if strict else '>='} {minimum:g}"
        expected = f"a number{bound}{' ' + unit if unit else ''}"
        if not _is_number(value) or not math.isfinite(value):
            raise self.fail(key, expected, value)
        if minimum is not None and (value <= minimum if strict else value < minimum):
            raise self.fail(key, expected, value)
        return float(value)

    def string(self, key: str, *, choices: Sequence[str] | None = None, default=_REQUIRED) -> str:
        """A non-empty string, one of ``choices`` if given."""
        if key not in self.data and default is not _REQUIRED:
            return default
        value = self.raw(key)
        expected = f"one of {list(choices)}" if choices else "a non-empty string"
        if not isinstance(value, str) or not value or (choices and value not in choices):
            raise self.fail(key, expected, value)
        return value

    def names(self, key: str) -> tuple[str, ...]:
        """A non-empty list of unique, non-empty strings."""
        value = self.raw(key)
        expected = "a non-empty list of unique names"
        if not isinstance(value, list) or not value or not all(isinstance(x, str) and x for x in value):
            raise self.fail(key, expected, value)
        if len(set(value)) != len(value):
            raise ConfigError(f"{self.at(key)}: expected unique names, got {describe(value)}")
        return tuple(value)

    # ------------------------------------------------------------------ arrays
    def vector(self, key: str, n: int, *, nonzero: bool = True, labels: Sequence[str] = ()) -> np.ndarray:
        """A list of ``n`` finite numbers (not all zero, if ``nonzero``)."""
        value = self.raw(key)
        expected = f"a list of {n} numbers" + (f" (in {list(labels)})" if labels else "")
        if not isinstance(value, list) or len(value) != n or not all(_is_number(x) and math.isfinite(x) for x in value):
            raise self.fail(key, expected, value)
        vec = np.array(value, dtype=float)
        if nonzero and not np.any(vec):
            raise self.fail(key, "a vector that is not zero", value)
        return vec

    def matrix(self, key: str, shape: tuple[int, int]) -> np.ndarray:
        """A nested list of finite numbers of ``shape`` (rows, columns)."""
        value = self.raw(key)
        rows, cols = shape
        if not isinstance(value, list) or len(value) != rows:
            raise self.fail(key, f"a list of {rows} rows of {cols} numbers", value)
        for r, row in enumerate(value):
            if not isinstance(row, list) or len(row) != cols or not all(_is_number(x) and math.isfinite(x) for x in row):
                raise ConfigError(f"{self.at(key)}[{r}]: expected a row of {cols} numbers, got {describe(row)}")
        return np.array(value, dtype=float).reshape(rows, cols)

    # ------------------------------------------------------------------ sub-tables
    def table(self, key: str, allowed: Sequence[str]) -> "Table":
        """The sub-table ``key``."""
        child = f"{self.name}.{key}" if self.name else key
        return Table(self.raw(key), self.source, child, allowed)

    def tables(self, key: str, allowed: Sequence[str]) -> list["Table"]:
        """The non-empty array of tables ``key`` (``[[name.key]]`` in the file)."""
        value = self.raw(key)
        child = f"{self.name}.{key}" if self.name else key
        if not isinstance(value, list) or not value:
            raise ConfigError(f"{self.source}: [[{child}]]: expected at least one table, got {describe(value)}")
        return [Table(item, self.source, child, allowed, index=i) for i, item in enumerate(value)]
