"""A small TOML writer for model files (the standard library reads TOML but does not write it).

Handles what model files hold: tables, arrays of tables, strings, booleans, integers, floats
(written with ``repr``, so they read back bit-for-bit), and arrays of those, nested (matrices
are written one row per line).  Within a table, plain keys come first, then sub-tables, then
arrays of tables, as TOML requires.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence

import numpy as np

from chatterlab.errors import ConfigError

__all__ = ["dumps"]

_BARE_KEY = re.compile(r"^[A-Za-z0-9_-]+$")
_ESCAPES = {'"': '\\"', "\\": "\\\\", "\b": "\\b", "\t": "\\t", "\n": "\\n", "\f": "\\f", "\r": "\\r"}


def _key(key) -> str:
    key = str(key)
    return key if _BARE_KEY.match(key) else _string(key)


def _string(text: str) -> str:
    out = []
    for ch in text:
        if ch in _ESCAPES:
            out.append(_ESCAPES[ch])
        elif ord(ch) < 0x20 or ord(ch) == 0x7F:
            out.append(f"\\u{ord(ch):04x}")
        else:
            out.append(ch)
    return '"' + "".join(out) + '"'


def _float(x: float) -> str:
    if math.isnan(x):
        return "nan"
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return repr(x)


def _is_table_array(value) -> bool:
    return isinstance(value, (list, tuple)) and bool(value) and all(isinstance(v, Mapping) for v in value)


def _value(value, path: str) -> str:
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if isinstance(value, (bool, np.bool_)):
        return "true" if value else "false"
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        return _float(float(value))
    if isinstance(value, str):
        return _string(value)
    if isinstance(value, Mapping):
        items = ", ".join(f"{_key(k)} = {_value(v, f'{path}.{k}')}" for k, v in value.items())
        return "{ " + items + " }" if items else "{}"
    if isinstance(value, Sequence):
        elements = [_value(v, f"{path}[{i}]") for i, v in enumerate(value)]
        if any(isinstance(v, (list, tuple, np.ndarray)) for v in value):
            return "[\n" + "".join(f"  {item},\n" for item in elements) + "]"
        return "[" + ", ".join(elements) + "]"
    raise ConfigError(f"{path}: cannot write a {type(value).__name__} to TOML")


def _table(lines: list[str], data: Mapping, path: Sequence[str]) -> None:
    name = ".".join(_key(p) for p in path)
    plain = [(k, v) for k, v in data.items() if not isinstance(v, Mapping) and not _is_table_array(v)]
    tables = [(k, v) for k, v in data.items() if isinstance(v, Mapping)]
    arrays = [(k, v) for k, v in data.items() if _is_table_array(v)]
    for key, value in plain:
        lines.append(f"{_key(key)} = {_value(value, '.'.join([*path, str(key)]) or str(key))}")
    for key, value in tables:
        # a table holding only sub-tables needs no header of its own (e.g. [structure.points])
        if not value or any(not isinstance(v, Mapping) and not _is_table_array(v) for v in value.values()):
            lines.append("")
            lines.append(f"[{name + '.' if name else ''}{_key(key)}]")
        _table(lines, value, [*path, str(key)])
    for key, value in arrays:
        for item in value:
            lines.append("")
            lines.append(f"[[{name + '.' if name else ''}{_key(key)}]]")
            _table(lines, item, [*path, str(key)])


def dumps(data: Mapping) -> str:
    """TOML text of the nested mapping ``data``."""
    if not isinstance(data, Mapping):
        raise ConfigError(f"expected a table (mapping) to write as TOML, got {type(data).__name__}")
    lines: list[str] = []
    _table(lines, data, [])
    return "\n".join(lines).lstrip("\n") + "\n"
