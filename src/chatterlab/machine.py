"""One machine type: a structure with its tool point, cut and feed drives, and the model-file formats.

:class:`Machine` is what every model file and every built-in model becomes: the linear(ised)
:class:`~chatterlab.dynamics.Structure`, the tool point, the :class:`~chatterlab.process.OrthogonalCut`
and the feed drives, with the data it was built from.  ``machine.system(with_drive=True)`` couples the
drives to the structure (:func:`chatterlab.drive.couple`); ``machine.with_value(path, x)`` rebuilds it
with one value of its data changed, through the *builder* that made it.

Model-file formats register here: ``[model] format = "NAME"`` in a model file is built by the builder
registered as ``register_format("NAME", builder)``.  A builder is called as
``builder(data, source=..., base_dir=...)`` and returns a :class:`Machine` whose ``builder`` is itself.
The built-in formats are registered by the modules of :data:`BUILT_IN_FORMAT_PROVIDERS` when they are
imported (``chatterlab.models`` registers ``"cross-slide"``); :func:`format_builder` imports them the
first time an unknown format is asked for, so the loader in :mod:`chatterlab.io` knows no model.

Layer: above ``dynamics``, ``mechanics``, ``drive`` and ``process`` (imports ``dynamics`` and
``process``; ``drive`` when coupling); below ``io`` and ``models``, which build machines.  It never
imports ``io`` or ``models``: the rebuild goes through the machine's builder, the built-in formats
through :func:`importlib.import_module` of the provider names.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

from chatterlab.dynamics import BorderedStructure, StateSpace, Structure
from chatterlab.errors import ConfigError, ModelError
from chatterlab.paths import set_path
from chatterlab.process import MillingCut, OrthogonalCut

__all__ = ["BUILT_IN_FORMAT_PROVIDERS", "Builder", "Machine", "format_builder", "formats", "register_format"]

#: ``builder(data, *, source, base_dir) -> Machine``: builds a machine from parsed model-file data.
Builder = Callable[..., "Machine"]

#: Modules that register the built-in model-file formats when imported.
BUILT_IN_FORMAT_PROVIDERS = ("chatterlab.models",)

_FORMATS: dict[str, Builder] = {}


@dataclass(frozen=True, eq=False)
class Machine:
    """A machine: structure, tool point, cut and feed drives, and the data and builder it came from.

    Parameters
    ----------
    structure : Structure
        The linear(ised) mechanical system (M, D, K and points).
    cut : OrthogonalCut, MillingCut or None
        The cut (turning, or milling with its tool); its directions are directions of the tool point.
    point : str
        Name of the tool point (default ``"tool"``); FRF channels ``"tool.<direction>"``.
    drives : tuple
        Feed drives (:class:`chatterlab.drive.FeedDrive`), possibly empty.
    assembly : chatterlab.mechanics.Assembly or None
        The multibody assembly the structure was linearised from, if any.
    data : mapping
        The parsed model-file data the machine was built from (treat it as read-only — change a
        value with :meth:`with_value`, which rebuilds the machine).
    source : str
        The file name, or ``"<dict>"``; it starts the builder's error messages.
    base_dir : str or None
        Folder that relative file names in the data refer to (None: the current folder).
    builder : callable or None
        The builder that made the machine from ``data`` (see the module docstring); None for a
        machine put together by hand, which :meth:`with_value` cannot rebuild.
    """

    structure: Structure
    cut: OrthogonalCut | MillingCut | None = None
    point: str = "tool"
    drives: tuple = ()
    assembly: object | None = None
    data: Mapping = field(default_factory=dict)
    source: str = "<dict>"
    base_dir: str | None = None
    builder: Builder | None = field(default=None, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not isinstance(self.structure, Structure):
            raise ModelError(f"structure: expected a Structure, got {type(self.structure).__name__}")
        tool = self.structure.point(self.point)
        if self.cut is not None:
            missing = [d for d in self.cut.directions if d not in tool.directions]
            if missing:
                raise ModelError(
                    f"cut: directions {missing} are not directions of point {self.point!r} {list(tool.directions)}"
                )
        object.__setattr__(self, "drives", tuple(self.drives))

    def __repr__(self) -> str:
        if self.cut is None:
            cut = "none"
        elif isinstance(self.cut, MillingCut):
            cut = f"milling K_t {self.cut.kt:.4g} N/m²"
        else:
            cut = f"C0 {self.cut.c0:.4g} N/m²"
        return (
            f"{type(self).__name__}(source={self.source!r}, point={self.point!r}, "
            f"n_dof={self.structure.n_dof}, cut={cut}, drives={[d.name for d in self.drives]})"
        )

    def system(self, *, with_drive: bool = True) -> Structure | StateSpace | BorderedStructure:
        """The structure, or — when the machine has drives and ``with_drive`` — the coupled state space
        (a :class:`~chatterlab.dynamics.BorderedStructure` for a large sparse FE structure).

        The coupled system (:func:`chatterlab.drive.couple`) keeps the structure's point channels
        as force inputs and displacement outputs, so ``frf(machine.system(), f, outputs=["tool.u"],
        inputs=["tool.u"])`` is the total dynamic compliance of the paper's Chapter III.

        Parameters
        ----------
        with_drive : bool
            Couple the feed drives (when the machine has any).
        """
        if with_drive and self.drives:
            from chatterlab.drive import couple

            return couple(self.structure, self.drives)
        return self.structure

    def with_value(self, path: str, value) -> Machine:
        """A new machine with one value of its data changed, e.g. ``"structure.modes[0].freq_hz"``.

        Rebuilt by the machine's :attr:`builder` (the same checks and messages as the file had).

        Parameters
        ----------
        path : str
            Path of the value in the machine's data (:func:`chatterlab.paths.parse_path`).
        value : object
            New value, in the unit the data uses at that path.
        """
        if self.builder is None:
            raise ModelError("with_value: this machine was not built from model-file data (it has no builder)")
        return self.builder(set_path(self.data, {path: value}), source=self.source, base_dir=self.base_dir)


def register_format(name: str, builder: Builder) -> None:
    """Make ``[model] format = name`` in a model file build with ``builder`` (see the module docstring).

    A name belongs to one builder: registering it again with another one is a ``ValueError``.

    Parameters
    ----------
    name : str
        The format name of ``[model] format``.
    builder : callable
        ``builder(data, *, source, base_dir) -> Machine``.
    """
    if not isinstance(name, str) or not name:
        raise ValueError(f"register_format: expected a non-empty format name, got {name!r}")
    if not callable(builder):
        raise ValueError(f"register_format: the builder of {name!r} is not callable")
    if _FORMATS.setdefault(name, builder) is not builder:
        raise ValueError(f"register_format: format {name!r} is already built by {_FORMATS[name]!r}")


def formats() -> tuple[str, ...]:
    """The names of the registered model-file formats, sorted (the built-in ones once imported)."""
    return tuple(sorted(_FORMATS))


def format_builder(name, *, where: str = "[model].format") -> Builder:
    """The builder registered for format ``name``; ConfigError naming ``where`` for an unknown one.

    An unknown name first imports the modules of :data:`BUILT_IN_FORMAT_PROVIDERS` (which register
    the built-in formats), so a built-in format is found without its module having been imported.

    Parameters
    ----------
    name : str
        The format name.
    where : str
        File and key named in the error.
    """
    if isinstance(name, str) and name not in _FORMATS:
        for module in BUILT_IN_FORMAT_PROVIDERS:
            importlib.import_module(module)
    try:
        return _FORMATS[name]
    except (KeyError, TypeError):
        expected = " or ".join(repr(n) for n in formats())
        raise ConfigError(f"{where}: expected {expected}, got {name!r:.60}") from None
