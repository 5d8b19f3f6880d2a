"""The one checker of TOML tables: known and required keys, types, ranges and units, located in messages.

Every table of a file chatterlab reads — model files (:mod:`chatterlab.io.model_file`, the
assembly of :mod:`chatterlab.mechanics.model_file`, the drives of :mod:`chatterlab.drive.model_file`,
the cross slide of :mod:`chatterlab.models.cross_slide`) and study files
(:mod:`chatterlab.studies.definition`) — is read through a :class:`Table`.  A table knows where it
sits in the file and which keys it allows, so every error is one
:class:`~chatterlab.errors.ConfigError` line naming the file, the table, the key and what was
expected (``model.toml: [structure.modes][2].freq_hz: expected a number > 0 Hz, got -5``), and a
misspelt key is refused rather than ignored.  Indices of arrays of tables count from 0, as in the
parsed data.

Numbers written with their unit (``{ value = 13.3, unit = "mH" }``) are read by :func:`quantity`
with the one unit table of :mod:`chatterlab.units`.

This is a private module of the package itself (``chatterlab._config``): every part may use it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

from chatterlab.errors import ConfigError
from chatterlab.units import parse_unit

__all__ = ["Table", "describe", "finite_number", "quantity", "unit_factor"]

_REQUIRED = object()


def describe(value) -> str:
    """A short rendering of a TOML value for an error message."""
    if isinstance(value, Mapping):
        return "a table"
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _is_number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _finite(value) -> bool:
    return _is_number(value) and math.isfinite(value)


def finite_number(value, where: str, expected: str = "a finite number") -> float:
    """``value`` as a float if it is a finite number (not a bool); else ``where: expected …, got …``."""
    if not _finite(value):
        raise ConfigError(f"{where}: expected {expected}, got {describe(value)}")
    return float(value)


class Table:
    """One TOML table, read with the keys it allows.

    Parameters
    ----------
    data : mapping
        The parsed table.
    source : str
        The file name (or ``"<dict>"``) that messages start with.
    name : str
        Dotted table name, e.g. ``"structure.modes"``; ``""`` for the root.  Messages say
        ``source: [name][index].key`` (the root: ``source: key``).
    allowed : sequence of str
        Every key the table may hold.
    index : int, optional
        Position in an array of tables.
    where : str, optional
        Name the table in messages with this text instead (e.g. ``"m.toml: [structure] bodies[2]
        ('carriage')"``); its keys are then ``where.key`` and its sub-tables ``where.key``.
    all_unknown : bool
        Name every unknown key, sorted (``unknown key(s) [...]``), rather than the first one.
    """

    def __init__(
        self,
        data,
        source: str,
        name: str,
        allowed: Sequence[str],
        *,
        index: int | None = None,
        where: str | None = None,
        all_unknown: bool = False,
    ):
        self.source, self.name, self.index, self._where = source, name, index, where
        self.all_unknown = all_unknown
        if not isinstance(data, Mapping):
            raise ConfigError(f"{self.where}: expected a table, got {describe(data)}")
        unknown = [k for k in data if k not in allowed]
        if unknown and all_unknown:
            raise ConfigError(f"{self.where}: unknown key(s) {sorted(unknown)}; allowed keys are {sorted(allowed)}")
        if unknown:
            raise ConfigError(f"{self.where}: unknown key {unknown[0]!r}; allowed keys are {list(allowed)}")
        self.data = data

    @classmethod
    def at_location(cls, data, where: str, allowed: Sequence[str], *, all_unknown: bool = False) -> Table:
        """A table named in messages by ``where`` (keys ``where.key``)."""
        return cls(data, where, "", allowed, where=where, all_unknown=all_unknown)

    @property
    def where(self) -> str:
        """``"file: [table][i]"`` (or just ``"file"`` for the root, or the ``where`` given)."""
        if self._where is not None:
            return self._where
        if not self.name:
            return self.source
        return f"{self.source}: [{self.name}]" + (f"[{self.index}]" if self.index is not None else "")

    def at(self, key: str) -> str:
        """Where ``key`` of this table is, for messages."""
        if self._where is None and not self.name:
            return f"{self.source}: {key}"
        return f"{self.where}.{key}"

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
    def number(
        self, key: str, *, minimum: float | None = None, strict: bool = True, unit: str = "", default=_REQUIRED
    ) -> float:
        """A finite number, ``> minimum`` (``strict``) or ``>= minimum``; ``unit`` labels the message."""
        if key not in self.data and default is not _REQUIRED:
            return default
        value = self.raw(key)
        bound = "a finite number" if minimum is None else f"a number {'>' if strict else '>='} {minimum:g}"
        expected = f"{bound}{' ' + unit if unit else ''}"
        if not _finite(value):
            raise self.fail(key, expected, value)
        if minimum is not None and (value <= minimum if strict else value < minimum):
            raise self.fail(key, expected, value)
        return float(value)

    def integer(self, key: str, *, minimum: int | None = None, default=_REQUIRED) -> int:
        """An integer (not a bool), ``>= minimum`` if given."""
        if key not in self.data and default is not _REQUIRED:
            return default
        value = self.raw(key)
        expected = "an integer" if minimum is None else f"an integer >= {minimum}"
        if isinstance(value, bool) or not isinstance(value, int) or (minimum is not None and value < minimum):
            raise self.fail(key, expected, value)
        return value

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
    def vector(
        self, key: str, n: int = 3, *, nonzero: bool = False, labels: Sequence[str] = (), default=_REQUIRED
    ) -> np.ndarray:
        """A list of ``n`` finite numbers (not all zero, if ``nonzero``)."""
        if key not in self.data and default is not _REQUIRED:
            return default
        value = self.raw(key)
        expected = f"a list of {n} numbers" + (f" (in {list(labels)})" if labels else "")
        if not isinstance(value, list) or len(value) != n or not all(_finite(x) for x in value):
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
            if not isinstance(row, list) or len(row) != cols or not all(_finite(x) for x in row):
                raise ConfigError(f"{self.at(key)}[{r}]: expected a row of {cols} numbers, got {describe(row)}")
        return np.array(value, dtype=float).reshape(rows, cols)

    def array(self, key: str, shape: tuple[int, ...] | None = None, *, default=_REQUIRED) -> np.ndarray:
        """Numbers in nested lists of any ``shape`` (None: any), as a float array."""
        if key not in self.data and default is not _REQUIRED:
            return default
        value = self.raw(key)
        try:
            arr = np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            raise self.fail(key, f"an array of numbers{f' of shape {shape}' if shape else ''}", value) from None
        if shape is not None and arr.shape != shape:
            raise self.fail(key, f"an array of shape {shape}", value)
        return arr

    # ------------------------------------------------------------------ sub-tables
    def _child(self, key: str) -> tuple[str, str | None]:
        if self._where is not None:
            return "", f"{self._where}.{key}"
        return (f"{self.name}.{key}" if self.name else key), None

    def table(self, key: str, allowed: Sequence[str], *, default=_REQUIRED) -> Table:
        """The sub-table ``key`` (an empty one if missing and ``default`` is given, e.g. ``{}``)."""
        name, where = self._child(key)
        return Table(self.raw(key, default), self.source, name, allowed, where=where, all_unknown=self.all_unknown)

    def table_list(self, key: str) -> list:
        """The array of tables ``key`` as parsed (``[]`` if missing), for tables read one by one."""
        value = self.raw(key, [])
        if not isinstance(value, list) or not all(isinstance(t, Mapping) for t in value):
            raise self.fail(key, f"an array of tables [[{key}]]", value)
        return value

    def tables(self, key: str, allowed: Sequence[str]) -> list[Table]:
        """The non-empty array of tables ``key`` (``[[name.key]]`` in the file)."""
        value = self.raw(key)
        name, where = self._child(key)
        if not isinstance(value, list) or not value:
            located = where or f"{self.source}: [[{name}]]"
            raise ConfigError(f"{located}: expected at least one table, got {describe(value)}")
        return [
            Table(
                item,
                self.source,
                name,
                allowed,
                index=i,
                where=None if where is None else f"{where}[{i}]",
                all_unknown=self.all_unknown,
            )
            for i, item in enumerate(value)
        ]


def unit_factor(unit: str, where: str, *, units: Sequence[str] | None = None) -> float:
    """Factor from ``unit`` to SI by the unit table of :mod:`chatterlab.units` (``"mH"`` → 1e-3).

    ``units``, if given, is the vocabulary a file may use; any other unit (or one the table does not
    know) is a ConfigError naming ``where``.
    """
    if units is not None and unit not in units:
        raise ConfigError(f"{where}: unit {unit!r} is not one of {list(units)}")
    try:
        return parse_unit(unit)[0]
    except KeyError:
        raise ConfigError(f"{where}: unknown unit {unit!r}") from None


def quantity(entry, where: str, *, units: Sequence[str] | None = None, scale=None):
    """SI value of a ``{value = ..., unit = ...}`` entry (unit default ``"-"``); arrays as ndarray.

    ``units`` is the vocabulary allowed (see :func:`unit_factor`); ``scale(unit, where)``, if given,
    replaces :func:`unit_factor` (a file with its own convention for one unit).
    """
    if not isinstance(entry, Mapping) or "value" not in entry:
        raise ConfigError(f"{where}: expected a table {{value = ..., unit = ..., source = ...}}, got {entry!r:.60}")
    raw = entry["value"]
    unit = entry.get("unit", "-")
    factor = scale(unit, where) if scale is not None else unit_factor(unit, where, units=units)
    try:
        arr = np.asarray(raw, dtype=float) * factor
    except (TypeError, ValueError):
        raise ConfigError(f"{where}: value must be a number or an array of numbers, got {raw!r:.60}") from None
    if not np.all(np.isfinite(arr)):
        raise ConfigError(f"{where}: value must be finite, got {raw!r:.60}")
    return float(arr) if arr.ndim == 0 else arr
