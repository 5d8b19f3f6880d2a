"""What a study records per point, and the evaluation of one point.

Evaluating a point is the library's own chain, nothing study-specific: build the model from its
parsed TOML (``io.model_from_dict`` for a model file; ``chatterlab.models.<name>(data=...)`` for
a built-in), take ``model.system(with_drive=...)``, then ``process.lobes`` for each cut (limit
width, eq. 7; speed equation, eq. 8; lower envelope) and ``dynamics.modes`` (eqs. 23–24).
Only what is recorded is computed: ``process.lobe_envelope`` (the envelope on ``speed_rpm`` and
b_lim,min, no lobe branches), and one modal analysis per point, shared by the modal outputs and
the lobes' stability check.

Recorded outputs (all SI; the unit is stored next to each one):

==================  ===========  =====  ===============================================
name                shape        unit   meaning
==================  ===========  =====  ===============================================
``b_lim_min``       ()           m      smallest limit width b_lim,min of the lobes
``chatter_freq_hz`` ()           Hz     chatter frequency at b_lim,min
``envelope``        (n_speed,)   m      lower envelope of the lobes at ``speed_rpm``
``natural_freq_hz`` (n_modes,)   Hz     lowest undamped natural frequencies (NaN-padded)
``damping_ratio``   (n_modes,)   1      their damping ratios ζ (NaN-padded)
==================  ===========  =====  ===============================================

The three lobe outputs are recorded for every cut of the model.  For a milling cut
(``[cut] kind = "milling"``) they are those of ``Record.method``: the exact limit of
``process.milling.milling_stability`` (``"spectral"``, the default, or ``"sdm"``; ``b_lim_min`` is
then the smallest a_lim over ``speed_rpm`` and ``envelope`` a_lim at each speed), or the lobes of
``zoa_lobes`` / ``multi_frequency_lobes`` (``"zoa"``, ``"multi-frequency"`` with ``harmonics``).  A model file has one cut
(``[cut]``), whose columns carry the bare names; a built-in model with named cuts (the cross
slide's ``grooving`` and ``turning``) gets one column per cut, ``"b_lim_min.grooving"``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Literal

import numpy as np

from chatterlab import _validation as v
from chatterlab.errors import ConfigError, ModelError

__all__ = [
    "OUTPUT_UNITS",
    "FILE_MODEL",
    "PointModels",
    "Record",
    "build_model",
    "model_cuts",
    "evaluate_machine",
    "evaluate_model",
]

OUTPUT_UNITS: dict[str, str] = {
    "b_lim_min": "m",
    "chatter_freq_hz": "Hz",
    "envelope": "m",
    "natural_freq_hz": "Hz",
    "damping_ratio": "1",
}
LOBE_OUTPUTS = ("b_lim_min", "chatter_freq_hz", "envelope")
MILLING_METHODS = ("spectral", "sdm", "zoa", "multi-frequency")
MODE_OUTPUTS = ("natural_freq_hz", "damping_ratio")
FILE_MODEL = "file"  # builder name of a model file read by chatterlab.io
SINGLE_CUT = "cut"  # the one cut of a model file


@dataclass(frozen=True, eq=False)
class Record:
    """What to record per point.

    Parameters
    ----------
    outputs : tuple of str
        Names from :data:`OUTPUT_UNITS`.
    speed_rpm : ndarray, shape (n_speed,), optional
        Spindle speeds of the lobes and of ``envelope``, rpm (strictly increasing, > 0);
        required when a lobe output is recorded.
    n_modes : int
        Number of modes kept in ``natural_freq_hz`` / ``damping_ratio`` (default 3).
    with_drive : bool
        Evaluate the structure coupled to its feed drives (default True; ``model.system``).
    cuts : tuple of str
        Names of the model's cuts evaluated for the lobe outputs (``("cut",)`` for a model file).
    method : {"spectral", "sdm", "zoa", "multi-frequency"}
        Stability method of a milling cut (module docstring; default the exact ``"spectral"``).
    harmonics : int
        Tooth-passing harmonics each side of ``method = "multi-frequency"`` (default 2), count.
    """

    outputs: tuple[str, ...] = ("b_lim_min", "chatter_freq_hz")
    speed_rpm: np.ndarray | None = None
    n_modes: int = 3
    with_drive: bool = True
    cuts: tuple[str, ...] = (SINGLE_CUT,)
    method: str = "spectral"
    harmonics: int = 2

    def __post_init__(self) -> None:
        outputs = tuple(self.outputs)
        unknown = [o for o in outputs if o not in OUTPUT_UNITS]
        if unknown or not outputs or len(set(outputs)) != len(outputs):
            raise ConfigError(f"record.outputs: expected distinct names from {list(OUTPUT_UNITS)}, got {list(outputs)}")
        speed = None
        if self.speed_rpm is not None:
            speed = v.as_readonly(v.increasing_grid(self.speed_rpm, "record.speed_rpm"))
            if speed[0] <= 0:
                raise ConfigError(f"record.speed_rpm: speeds must be > 0 rpm, got {speed[0]:.6g}")
        elif any(o in LOBE_OUTPUTS for o in outputs):
            raise ConfigError("record.speed_rpm: required to record lobe outputs, e.g. speed_rpm = [300, 3000, 541]")
        if isinstance(self.n_modes, bool) or not isinstance(self.n_modes, (int, np.integer)) or self.n_modes < 1:
            raise ConfigError(f"record.n_modes: expected an integer >= 1, got {self.n_modes!r}")
        cuts = tuple(str(c) for c in self.cuts)
        if any(o in LOBE_OUTPUTS for o in outputs) and not cuts:
            raise ConfigError("record.cuts: lobe outputs need at least one cut of the model")
        if self.method not in MILLING_METHODS:
            raise ConfigError(f"record.method: expected one of {list(MILLING_METHODS)}, got {self.method!r}")
        if isinstance(self.harmonics, bool) or not isinstance(self.harmonics, (int, np.integer)) or self.harmonics < 0:
            raise ConfigError(f"record.harmonics: expected an integer >= 0, got {self.harmonics!r}")
        object.__setattr__(self, "harmonics", int(self.harmonics))
        object.__setattr__(self, "outputs", outputs)
        object.__setattr__(self, "speed_rpm", speed)
        object.__setattr__(self, "n_modes", int(self.n_modes))
        object.__setattr__(self, "with_drive", bool(self.with_drive))
        object.__setattr__(self, "cuts", cuts)

    def columns(self) -> dict[str, tuple[str, str | None]]:
        """Stored column name → (output, cut or None), in a fixed order."""
        out: dict[str, tuple[str, str | None]] = {}
        for name in self.outputs:
            if name in LOBE_OUTPUTS:
                for cut in self.cuts:
                    out[name if self.cuts == (SINGLE_CUT,) else f"{name}.{cut}"] = (name, cut)
            else:
                out[name] = (name, None)
        return out

    def units(self) -> dict[str, str]:
        """Unit of each column."""
        return {column: OUTPUT_UNITS[name] for column, (name, _) in self.columns().items()}

    def shape(self, column: str) -> tuple[int, ...]:
        """Shape of a column at one point.

        Parameters
        ----------
        column : str
            A column name of :meth:`columns`.
        """
        name, _ = self.columns()[column]
        if name == "envelope":
            assert self.speed_rpm is not None  # __post_init__ requires it for lobe outputs
            return (self.speed_rpm.size,)
        if name in MODE_OUTPUTS:
            return (self.n_modes,)
        return ()

    def to_dict(self) -> dict:
        return {
            "outputs": list(self.outputs),
            "speed_rpm": None if self.speed_rpm is None else self.speed_rpm.tolist(),
            "n_modes": self.n_modes,
            "with_drive": self.with_drive,
            "cuts": list(self.cuts),
            "method": self.method,
            "harmonics": self.harmonics,
        }


def build_model(data: Mapping, *, builder: str = FILE_MODEL, source: str = "<study point>"):
    """The model of parsed ``data``: a MachineModel (``builder="file"``) or a built-in model.

    A built-in builder is a function of :mod:`chatterlab.models` called as ``builder(data=data)``;
    its result offers ``system(with_drive=...)``, ``point`` and ``cuts`` (or ``cut``).
    """
    if builder == FILE_MODEL:
        from chatterlab.io import model_from_dict

        return model_from_dict(data, source=source)
    import chatterlab.models as builtin

    return getattr(builtin, builder)(data=data)


class PointModels:
    """The model of every point of a study, its base parsed once (:class:`chatterlab.io.ModelTemplate`).

    ``PointModels(data, paths, builder=...).build(values)`` equals
    ``build_model(set_path(data, dict(zip(paths, values))), builder=...)``: a model file is
    compiled once and per point only the tables the swept numbers lie in are checked again; a
    built-in model is called with the substituted data.

    Parameters
    ----------
    data : mapping
        Parsed data of the base model.
    paths : sequence of str
        Dotted paths of the swept numbers.
    builder : str
        ``"file"`` or the name of a built-in model.
    source : str
        Named in errors.
    """

    def __init__(self, data: Mapping, paths, *, builder: str = FILE_MODEL, source: str = "<study point>") -> None:
        from chatterlab.paths import PathTemplate

        self.builder = builder
        self._paths = PathTemplate(data, paths)
        self._template = None
        if builder == FILE_MODEL:
            from chatterlab.io import ModelTemplate

            self._template = ModelTemplate(data, paths, source=source)

    def data_at(self, values) -> dict:
        """The data of a point (shares the tables no path lies in with the base data).

        Parameters
        ----------
        values : sequence of float
            One value per path, each in its own unit (the one the data uses at that path).
        """
        return self._paths.substitute(values)

    def build(self, values, *, source: str = "<study point>"):
        """The model of a point.

        Parameters
        ----------
        values : sequence of float
            One value per path, each in its own unit (the one the data uses at that path).
        source : str
            Named in errors.
        """
        if self._template is not None:
            return self._template.build(values, source=source)
        return build_model(self._paths.substitute(values), builder=self.builder, source=source)


def model_cuts(model) -> dict:
    """The named cuts of a model: its ``cuts`` mapping, or ``{"cut": model.cut}``."""
    cuts = getattr(model, "cuts", None)
    if cuts is not None:
        return dict(cuts)
    return {} if model.cut is None else {SINGLE_CUT: model.cut}


def _padded(values: np.ndarray, n: int) -> np.ndarray:
    out = np.full(n, np.nan)
    k = min(n, values.size)
    out[:k] = values[:k]
    return out


def evaluate_model(
    data: Mapping, record: Record, *, builder: str = FILE_MODEL, source: str = "<study point>"
) -> dict[str, np.ndarray]:
    """Build the model of ``data`` and return every column of ``record`` (shape :meth:`Record.shape`).

    The library's errors pass unchanged (the runner stores them as the point's error).

    Parameters
    ----------
    data : mapping
        Parsed model data of the point.
    record : Record
        What to compute.
    builder : str
        ``"file"`` or the name of a built-in model.
    source : str
        Named in errors.
    """
    return evaluate_machine(build_model(data, builder=builder, source=source), record, source=source)


def evaluate_machine(model, record: Record, *, source: str = "<study point>") -> dict[str, np.ndarray]:
    """Every column of ``record`` for a built model (:func:`evaluate_model` after the build).

    One eigensolution per point: with modal outputs recorded, ``dynamics.modes`` once, shared by
    those outputs and the lobes' stability check; without them, the oriented receptance's own
    poles decide the stability (``process.lobe_envelope``) and ``modes`` is not called.

    Parameters
    ----------
    model : Machine or a built-in model
        Offers ``system(with_drive=...)``, ``point`` and ``cuts`` (or ``cut``).
    record : Record
        What to compute.
    source : str
        Named in errors.
    """
    from chatterlab.dynamics import modes

    system = model.system(with_drive=record.with_drive)
    cuts = model_cuts(model)
    columns = record.columns()
    found_modes = modes(system) if any(name in MODE_OUTPUTS for name, _ in columns.values()) else None
    out: dict[str, np.ndarray] = {}
    lobe_outputs = {}
    if any(name in LOBE_OUTPUTS for name, _ in columns.values()):
        for cut in record.cuts:
            if cut not in cuts:
                raise ModelError(f"{source}: the model has no cut {cut!r}; its cuts are {sorted(cuts)}")
            lobe_outputs[cut] = _lobe_outputs(system, cuts[cut], record, model.point, found_modes)
    for column, (name, column_cut) in columns.items():
        if name in MODE_OUTPUTS:
            assert found_modes is not None  # computed above when a modal output is recorded
            values = found_modes.freq_hz if name == "natural_freq_hz" else found_modes.zeta
            out[column] = _padded(values, record.n_modes)
            continue
        assert column_cut is not None  # Record.columns() pairs every lobe output with a cut
        out[column] = lobe_outputs[column_cut][name]
    return out


def _lobe_outputs(system, cut, record: Record, point: str | None, system_modes) -> dict[str, np.ndarray]:
    """``b_lim_min``, ``chatter_freq_hz`` and ``envelope`` of one cut: ``process.lobe_envelope``, or the
    milling method of ``record.method``."""
    from chatterlab.process import MillingCut, lobe_envelope

    if not isinstance(cut, MillingCut):
        lobe = lobe_envelope(system, cut, speed_rpm=record.speed_rpm, point=point, system_modes=system_modes)
        return _outputs(lobe.b_lim_min_m, lobe.chatter_freq_hz_at_min, lobe.b_lim_envelope_m)
    from chatterlab.process.milling import milling_stability, multi_frequency_lobes, zoa_lobes

    if record.method in ("zoa", "multi-frequency"):
        if record.method == "zoa":
            diagram = zoa_lobes(system, cut, speed_rpm=record.speed_rpm, point=point)
        else:
            diagram = multi_frequency_lobes(
                system, cut, speed_rpm=record.speed_rpm, harmonics=record.harmonics, point=point
            )
        return _outputs(diagram.b_lim_min_m, diagram.chatter_freq_hz_at_min, diagram.envelope_at(record.speed_rpm))
    exact: Literal["sdm", "spectral"] = "sdm" if record.method == "sdm" else "spectral"
    limit = milling_stability(system, cut, record.speed_rpm, method=exact, point=point)  # at the record's speeds
    return _outputs(limit.b_lim_min_m, limit.chatter_freq_hz_at_min, limit.b_lim_m)


def _outputs(b_lim_min_m, chatter_freq_hz, envelope_m) -> dict[str, np.ndarray]:
    return {
        "b_lim_min": np.asarray(b_lim_min_m, dtype=float),
        "chatter_freq_hz": np.asarray(chatter_freq_hz, dtype=float),
        "envelope": np.asarray(envelope_m, dtype=float),
    }
