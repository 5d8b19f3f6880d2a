"""A model file compiled once for a study: per point only the tables the swept numbers touch are parsed again.

A parameter study changes a few numbers of one model (:mod:`chatterlab.paths`) at every point.
:func:`~chatterlab.io.model_from_dict` of each point's data would parse and check the whole model
again — every table, every key, and the matrices of the structure.  A :class:`ModelTemplate`
parses and checks the base model once, and per point parses again only what a swept path lies in:

* a ``[[structure.modes]]`` table of a ``kind = "modal"`` structure (the modes not swept keep their
  parsed values; :meth:`Structure.from_modal <chatterlab.dynamics.Structure.from_modal>` builds the
  structure from them, as the file loader does);
* the ``[cut]`` table (turning or milling), checked against the tool point;
* the ``[[drives]]`` tables.

A section no path lies in is the base model's own object.  Where every swept number is a modal
frequency, damping ratio, stiffness or mass (``structure.modes[r].freq_hz`` / ``zeta`` / ``k`` /
``m``) or the C0 of a turning cut (``cut.c0``), not even those tables are parsed again: the
numbers are patched into the parsed modes (``Structure`` built from them as ``from_modal`` does,
without its checks of the unchanged ones) and into the base cut (:meth:`OrthogonalCut.with_c0
<chatterlab.process.OrthogonalCut.with_c0>`), after a check that each value lies within the
loader's bounds; a value outside them (or not a plain number) takes the table path above, whose
error names it.  Any other structure form
(``"matrices"``, ``"assembly"``) or a ``[model] format`` is rebuilt whole by
:func:`~chatterlab.io.model_from_dict` per point (the reference path).  Either way the machine of
a point equals the one its data would give when loaded — the same constructors on the same
numbers, so the same matrices, bit for bit — and a bad swept value gets the loader's own one-line
error naming the file, table and key.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence

import numpy as np

from chatterlab._config import Table
from chatterlab.dynamics import Structure
from chatterlab.errors import ConfigError, ModelError
from chatterlab.io.model_file import (
    _MODAL_KEYS,
    _MODE_KEYS,
    _ROOT_KEYS,
    _cut_section,
    _drives,
    _modal_structure,
    _mode,
    _stiffness_of_mass,
    _structure_of_modes,
    model_from_dict,
)
from chatterlab.machine import Machine
from chatterlab.paths import PathTemplate
from chatterlab.process import MillingCut, OrthogonalCut

__all__ = ["ModelTemplate"]

_PATCHED_MODE_KEYS = ("freq_hz", "zeta", "k", "m")  # the numbers of a mode patched in (module docstring)


def _is_modal_file(data: Mapping) -> bool:
    """A model file of the modal structure form, built by this module's loader (no ``[model] format``)."""
    header = data.get("model")
    structure = data.get("structure")
    return not (isinstance(header, Mapping) and "format" in header) and (
        isinstance(structure, Mapping) and structure.get("kind") == "modal"
    )


def _within_bounds(key: str, value) -> bool:
    """``value`` is a plain finite number within the loader's bounds for ``key``: ζ >= 0; f, k, m, C0 > 0."""
    if type(value) not in (float, int) or not math.isfinite(value):
        return False
    return value >= 0 if key == "zeta" else value > 0


class ModelTemplate:
    """A model file's data parsed once; :meth:`build` makes the machine of one set of swept values.

    ``ModelTemplate(data, paths).build(values)`` equals
    ``model_from_dict(set_path(data, dict(zip(paths, values))))`` (module docstring).

    Parameters
    ----------
    data : mapping
        Parsed model-file data of the base model (never modified).
    paths : sequence of str
        Dotted paths of the swept numbers (:func:`chatterlab.paths.parse_path`); each must exist.
    source : str
        Start of every error message (the file name).
    base_dir : str or os.PathLike, optional
        Folder that relative file names in the data refer to.
    """

    def __init__(
        self,
        data: Mapping,
        paths: Sequence[str],
        *,
        source: str = "<dict>",
        base_dir: str | os.PathLike | None = None,
    ) -> None:
        self.source = source
        self.base_dir = os.fspath(base_dir) if base_dir is not None else None
        self.base = model_from_dict(data, source=source, base_dir=self.base_dir)  # every check, once
        self._paths = PathTemplate(data, paths)
        sections = {steps[0] for steps in self._paths.steps}
        self._whole = not _is_modal_file(data) or not sections <= set(_ROOT_KEYS)
        self._cut_swept = "cut" in sections
        self._drives_swept = "drives" in sections
        self._structure_swept = "structure" in sections
        # The modes a path lies in; any other structure path (point, directions) rebuilds the structure.
        mode_steps = [s for s in self._paths.steps if s[0] == "structure"]
        self._swept_modes = sorted({int(s[2]) for s in mode_steps if len(s) > 2 and s[1] == "modes"})
        self._structure_whole = any(len(s) <= 3 or s[1] != "modes" for s in mode_steps)
        if not self._whole:
            table = Table(data, source, "", _ROOT_KEYS).table("structure", _MODAL_KEYS)
            self._point = table.string("point", default="tool")
            self._directions = table.names("directions")
            self._modes = [_mode(mode, self._directions) for mode in table.tables("modes", _MODE_KEYS)]
        self._patches = None if self._whole else self._patchable(data)

    def _patchable(self, data: Mapping) -> tuple[tuple[str, int], ...] | None:
        """Per path ``(key, mode index)`` when every swept number can be patched in (module docstring), else None."""
        patches = []
        for steps in self._paths.steps:
            if len(steps) == 4 and steps[:2] == ("structure", "modes") and steps[3] in _PATCHED_MODE_KEYS:
                patches.append((str(steps[3]), int(steps[2])))
            elif steps == ("cut", "c0") and isinstance(self.base.cut, OrthogonalCut):
                patches.append(("c0", -1))
            else:
                return None
        modes = Table(data, self.source, "", _ROOT_KEYS).table("structure", _MODAL_KEYS).raw("modes")
        # The mass each mode was given (NaN for a stiffness): its stiffness follows a swept f or m.
        self._mass = np.array([float(mode["m"]) if "m" in mode else math.nan for mode in modes])
        self._freq, self._zeta, self._stiffness = (np.array([mode[j] for mode in self._modes]) for j in range(3))
        return tuple(patches)

    def _patched(self, values) -> tuple[Structure, OrthogonalCut | MillingCut | None] | None:
        """The structure and cut with ``values`` patched in; None if one lies outside the loader's bounds.

        A path exists in the data (:class:`PathTemplate` checked it), so a swept ``k`` or ``m`` is the
        one its mode gives; a mode given by its mass gets the stiffness of a swept ``freq_hz`` or ``m``.
        """
        assert self._patches is not None  # only called with patches
        freq, zeta, stiffness, mass = self._freq.copy(), self._zeta.copy(), self._stiffness.copy(), self._mass.copy()
        cut = self.base.cut
        for (key, r), value in zip(self._patches, values):
            if not _within_bounds(key, value):
                return None
            if key == "c0":
                assert isinstance(cut, OrthogonalCut)  # _patchable patches the C0 of a turning cut only
                cut = cut.with_c0(value)
            elif key == "zeta":
                zeta[r] = value
            elif key == "k":
                stiffness[r] = value
            elif key == "m":
                mass[r] = value
            else:
                freq[r] = value
        structure = self.base.structure
        if any(key != "c0" for key, _ in self._patches):
            for r in np.flatnonzero(~np.isnan(mass)).tolist():
                stiffness[r] = _stiffness_of_mass(float(mass[r]), float(freq[r]))
            omega = 2.0 * np.pi * freq
            structure = Structure._of_valid_modes(stiffness, stiffness / omega**2, zeta, structure.point(self._point))
        return structure, cut

    @property
    def paths(self) -> tuple[str, ...]:
        return self._paths.paths

    def data_at(self, values) -> dict:
        """The model data with the number at ``paths[j]`` set to ``values[j]`` (the base data untouched).

        Parameters
        ----------
        values : sequence of float
            One value per path, each in its own unit (the one the data uses at that path).
        """
        return self._paths.substitute(values)

    def build(self, values, *, source: str | None = None) -> Machine:
        """The machine of the base model with the swept numbers set to ``values``.

        Parameters
        ----------
        values : sequence of float
            One value per path, each in its own unit (the one the data uses at that path).
        source : str, optional
            Start of this machine's error messages and its :attr:`~chatterlab.machine.Machine.source`
            (default the template's), e.g. ``"study.toml [point 12]"``.
        """
        source = self.source if source is None else source
        data = self._paths.substitute(values)
        if self._whole:
            return model_from_dict(data, source=source, base_dir=self.base_dir)
        patched = None if self._patches is None else self._patched(values)
        if patched is not None:
            return Machine(*patched, self._point, self.base.drives, None, data, source, self.base_dir, model_from_dict)
        root = Table(data, source, "", _ROOT_KEYS)
        structure = self.base.structure
        if self._structure_swept:
            try:
                structure = self._structure(root)
            except ConfigError:
                raise
            except ModelError as exc:
                raise ConfigError(f"{source}: [structure]: {exc}") from exc
        cut = _cut_section(root, structure.point(self._point)) if self._cut_swept else self.base.cut
        drives = _drives(root.raw("drives"), source) if self._drives_swept else self.base.drives
        return Machine(structure, cut, self._point, drives, None, data, source, self.base_dir, model_from_dict)

    def _structure(self, root: Table):
        table = root.table("structure", _MODAL_KEYS)
        if self._structure_whole:
            return _modal_structure(table)[0]
        modes = list(self._modes)
        raw = table.raw("modes")
        for r in self._swept_modes:  # the tables the swept numbers lie in, checked as the loader does
            mode = Table(raw[r], root.source, "structure.modes", _MODE_KEYS, index=r)
            modes[r] = _mode(mode, self._directions)
        return _structure_of_modes(modes, self._directions, self._point)
