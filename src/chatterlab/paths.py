"""Parameter paths: the address of one number in a model's parsed TOML.

A path is a dotted sequence of table keys with optional list indices, as the TOML reads:
``"cut.c0"``, ``"structure.modes[0].zeta"``, ``"structure.elements[2].delta"``,
``"structure.freq_hz[1]"`` (the second entry of an array).  A part made of digits alone is an
index too (``"fe_bodies.1.mass"`` = ``"fe_bodies[1].mass"``).  Every layer may use this module: it
depends on nothing but :mod:`chatterlab.errors`.  A study or a model update changes the value at a path
in a copy of the model data and rebuilds the model from it; the base data is never modified.
Many points of one study change the same paths: :class:`PathTemplate` resolves them once and
copies only the tables and lists on the way to each changed number.
"""

from __future__ import annotations

import copy
import re
from collections.abc import Mapping
from typing import Any

from chatterlab.errors import ConfigError

__all__ = ["PathTemplate", "parse_path", "get_path", "set_path"]

_TOKEN = re.compile(r"([A-Za-z_][A-Za-z0-9_\-]*)((?:\[\d+\])*)")
_INDEX = re.compile(r"\[(\d+)\]")


def parse_path(path: str) -> tuple[str | int, ...]:
    """Split ``"a.b[2].c"`` into ``("a", "b", 2, "c")``; raise ConfigError if malformed.

    Parameters
    ----------
    path : str
        Dotted path with indices, e.g. ``"structure.modes[0].freq_hz"``.
    """
    if not isinstance(path, str) or not path:
        raise ConfigError(f"parameter path: expected a string such as 'cut.c0', got {path!r}")
    steps: list[str | int] = []
    for part in path.split("."):
        if part.isdigit():
            steps.append(int(part))
            continue
        match = _TOKEN.fullmatch(part)
        if match is None:
            raise ConfigError(
                f"parameter path {path!r}: bad part {part!r}; expected key or key[index], e.g. 'modes[0]'"
            )
        steps.append(match.group(1))
        steps.extend(int(i) for i in _INDEX.findall(match.group(2)))
    return tuple(steps)


def _format(steps: tuple[str | int, ...]) -> str:
    text = ""
    for step in steps:
        text += f"[{step}]" if isinstance(step, int) else (f".{step}" if text else step)
    return text


def _descend(node, step: str | int, done: tuple, path: str):
    where = _format(done) or "the model"
    if isinstance(step, int):
        if not isinstance(node, list):
            raise ConfigError(f"parameter path {path!r}: {where} is not a list, cannot take [{step}]")
        if step >= len(node):
            raise ConfigError(f"parameter path {path!r}: {where} has {len(node)} entries, no index {step}")
        return node[step]
    if not isinstance(node, Mapping):
        raise ConfigError(f"parameter path {path!r}: {where} is not a table, cannot take key {step!r}")
    if step not in node:
        raise ConfigError(f"parameter path {path!r}: {where} has no key {step!r}; keys are {sorted(node)}")
    return node[step]


def get_path(data: Mapping, path: str) -> float:
    """The number at ``path`` in ``data``; ConfigError if it is missing or not a number.

    Parameters
    ----------
    data : mapping
        Model-file data.
    path : str
        Dotted path of a number (:func:`parse_path`).
    """
    steps = parse_path(path)
    node = data
    for i, step in enumerate(steps):
        node = _descend(node, step, steps[:i], path)
    if isinstance(node, bool) or not isinstance(node, (int, float)):
        raise ConfigError(f"parameter path {path!r}: expected a number in the model, found {node!r:.60}")
    return float(node)


def _as_stored(old, value):
    """``value`` as the data holds the number it replaces: a whole float stays an integer where one was."""
    if isinstance(old, int) and not isinstance(old, bool) and isinstance(value, float) and value.is_integer():
        return int(value)
    return value


def set_path(data: Mapping, assignments: Mapping[str, object]) -> dict:
    """A deep copy of ``data`` with each ``path: value`` of ``assignments`` set (data untouched).

    Every path must already exist in the data: a typo is an error, never a new key.  A whole
    number written where the data holds an integer stays an integer (a study's values are
    floats; a cutter's ``teeth = 4`` must read back as 4, not 4.0); :class:`PathTemplate` does the same.

    Parameters
    ----------
    data : mapping
        Model-file data (not changed).
    assignments : mapping of str to object
        Value per dotted path, each in the unit the data uses there.
    """
    out = copy.deepcopy(dict(data))
    for path, value in assignments.items():
        steps = parse_path(path)
        node = out
        for i, step in enumerate(steps[:-1]):
            node = _descend(node, step, steps[:i], path)
        node[steps[-1]] = _as_stored(_descend(node, steps[-1], steps[:-1], path), value)
    return out


class PathTemplate:
    """Model data whose numbers at ``paths`` are substituted point after point, paths resolved once.

    ``PathTemplate(data, paths).substitute(values)`` equals
    ``set_path(data, dict(zip(paths, values)))``, but instead of a deep copy of the whole data it
    copies only the tables and lists on the way to each path (a handful of containers); every other
    part is shared with ``data``.  The model builders only read their data
    (:func:`chatterlab.io.model_from_dict` and the built-in models deep-copy what they keep), so
    sharing is safe for them; a caller that modifies a substituted tree in place must copy it first.

    Parameters
    ----------
    data : mapping
        Model-file data (never modified).
    paths : sequence of str
        Dotted paths (:func:`parse_path`); each must exist in ``data``.
    """

    def __init__(self, data: Mapping, paths) -> None:
        self.data = data
        self.paths = tuple(paths)
        self._steps = tuple(parse_path(path) for path in self.paths)
        for path, steps in zip(self.paths, self._steps):  # a typo is an error here, not at every point
            node = data
            for i, step in enumerate(steps):
                node = _descend(node, step, steps[:i], path)

    @property
    def steps(self) -> tuple[tuple[str | int, ...], ...]:
        """The parsed steps of each path (:func:`parse_path`), in the order of :attr:`paths`."""
        return self._steps

    def substitute(self, values) -> dict:
        """The data with the number at ``paths[j]`` set to ``values[j]``; ``data`` untouched.

        Parameters
        ----------
        values : sequence
            One value per path, each in the unit the data uses there.
        """
        if len(values) != len(self.paths):
            raise ConfigError(f"PathTemplate.substitute: expected {len(self.paths)} values, got {len(values)}")
        out = dict(self.data)
        copied: dict[tuple, dict | list] = {(): out}  # path prefix -> its container's copy in `out`
        for steps, value in zip(self._steps, values):
            node: Any = out  # a table or a list, indexed by the path's keys and indices
            for i, step in enumerate(steps[:-1]):
                child = copied.get(steps[: i + 1])
                if child is None:
                    original = node[step]
                    child = dict(original) if isinstance(original, Mapping) else list(original)
                    node[step] = child
                    copied[steps[: i + 1]] = child
                node = child
            node[steps[-1]] = _as_stored(node[steps[-1]], value)
        return out
