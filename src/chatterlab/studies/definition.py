"""A parameter study (``Sweep``) defined in TOML: base model, varied parameters, what to record.

Format (see ``docs/studies.md`` for a worked example)::

    [study]
    name = "sdof damping"
    model = "sdof_model.toml"        # file relative to this study file, or a built-in name
    combination = "grid"             # "grid" (full factorial) | "one_at_a_time" | "monte_carlo"
    samples = 1000                   # monte_carlo only
    seed = 7                         # monte_carlo only (required: results must reproduce)

    [[parameters]]
    path = "cut.c0"                  # a number in the model's TOML (see chatterlab.paths)
    unit = "N/m^2"                   # label for tables and figures (optional)
    linspace = [1e9, 3e9, 5]         # or values = [...], logspace = [first, last, n] (geometric)
                                     # or distribution = "uniform" (low, high) | "normal" (mean, std)
                                     #    | "lognormal" (median, sigma of ln x)
    [record]
    outputs = ["b_lim_min", "chatter_freq_hz", "envelope", "natural_freq_hz", "damping_ratio"]
    speed_rpm = [300, 3000, 541]     # linspace of the lobe / envelope speeds, rpm
    n_modes = 3

Point order is deterministic: C order over the grids (last parameter fastest) for ``grid``; the
parameters one after the other, the others at their base value, for ``one_at_a_time``; for
``monte_carlo``, parameter j draws from its own stream, ``SeedSequence(seed).spawn(n)[j]``, so a
study with more samples begins with the same points.
"""

from __future__ import annotations

import hashlib
import itertools
import json
from collections.abc import Mapping
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Literal, cast

import numpy as np

from chatterlab import _limits
from chatterlab._config import Table, finite_number
from chatterlab._reading import STUDY_FILE, read_toml
from chatterlab.errors import ConfigError, ModelError
from chatterlab.paths import get_path, set_path
from chatterlab.studies.evaluate import FILE_MODEL, LOBE_OUTPUTS, OUTPUT_UNITS, Record, build_model, model_cuts
from chatterlab.studies.store import ERROR_BYTES

__all__ = ["Combination", "Distribution", "Sweep", "SweepParameter"]

Combination = Literal["grid", "one_at_a_time", "monte_carlo"]
_COMBINATIONS = ("grid", "one_at_a_time", "monte_carlo")
_DISTRIBUTION_ARGS = {"uniform": ("low", "high"), "normal": ("mean", "std"), "lognormal": ("median", "sigma")}
_GRID_KEYS = ("values", "linspace", "logspace")


@dataclass(frozen=True)
class Distribution:
    """A seeded random parameter: ``kind`` with its two numbers ``a``, ``b``.

    uniform(low=a, high=b); normal(mean=a, std=b); lognormal(median=a, sigma=b), i.e. ln x is
    normal with mean ln a and standard deviation b.

    Parameters
    ----------
    kind : {"uniform", "normal", "lognormal"}
    a, b : float
        The law's two numbers, in the parameter's own unit (a lognormal's ``b`` dimensionless).
    """

    kind: Literal["uniform", "normal", "lognormal"]
    a: float
    b: float

    def sample(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """``n`` values drawn from the law, shape (n,).

        Parameters
        ----------
        rng : numpy.random.Generator
            The seeded generator.
        n : int
            Number of values.
        """
        if self.kind == "uniform":
            return rng.uniform(self.a, self.b, n)
        if self.kind == "normal":
            return rng.normal(self.a, self.b, n)
        return rng.lognormal(np.log(self.a), self.b, n)


@dataclass(frozen=True, eq=False)
class SweepParameter:
    """One varied number of the model.

    Attributes
    ----------
    path : str
        Its address in the model's TOML, e.g. ``"structure.modes[0].zeta"``.
    base : float
        Its value in the base model, in the unit of the model file at ``path``.
    unit : str
        Display unit (free text, e.g. ``"N/m^2"``).
    grid : ndarray, shape (n_values,), or None
        The values of a grid parameter, in the unit of ``base``.
    distribution : Distribution or None
        The law of a Monte Carlo parameter.
    """

    path: str
    base: float
    unit: str = ""
    grid: np.ndarray | None = None
    distribution: Distribution | None = None

    def to_dict(self) -> dict:
        return {
            "path": self.path,
            "base": self.base,
            "unit": self.unit,
            "grid": None if self.grid is None else self.grid.tolist(),
            "distribution": None if self.distribution is None else vars(self.distribution),
        }


def _spacing(value, where: str, geometric: bool) -> np.ndarray:
    form = "[first, last, n] with first, last > 0" if geometric else "[first, last, n]"
    if not isinstance(value, list) or len(value) != 3:
        raise ConfigError(f"{where}: expected {form}, got {value!r}")
    first = finite_number(value[0], where, form)
    last = finite_number(value[1], where, form)
    n = value[2]
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise ConfigError(f"{where}: the count n must be an integer >= 1, got {n!r}")
    _limits.check(f"{where}: a count n = {n}", memory_bytes=_limits.FLOAT_BYTES * float(n))
    if geometric:
        if first <= 0 or last <= 0:
            raise ConfigError(f"{where}: expected {form}, got {value!r}")
        return np.geomspace(first, last, n)
    return np.linspace(first, last, n)


_PARAMETER_KEYS = ("path", "unit", "distribution", *_GRID_KEYS, *(k for a in _DISTRIBUTION_ARGS.values() for k in a))


def _parameter(table, where: str, model_data: Mapping, model_name: str) -> SweepParameter:
    if not isinstance(table, Mapping):
        raise ConfigError(f"{where}: expected a table with 'path' and a grid or a distribution")
    t = Table.at_location(table, where, _PARAMETER_KEYS, all_unknown=True)
    path = t.raw("path", None)
    if not isinstance(path, str):
        raise t.fail("path", "a string such as 'cut.c0'", path)
    try:
        base = get_path(model_data, path)
    except ConfigError as exc:
        raise ConfigError(f"{where}.path (model {model_name}): {exc}") from None
    unit = t.raw("unit", "")
    if not isinstance(unit, str):
        raise t.fail("unit", "a string", unit)
    grids = [k for k in _GRID_KEYS if k in table]
    has_dist = "distribution" in table
    if len(grids) + has_dist != 1:
        given = grids + ["distribution"] * has_dist
        raise ConfigError(f"{where}: expected exactly one of values, linspace, logspace or distribution, got {given}")
    if has_dist:
        kind = table["distribution"]
        if kind not in _DISTRIBUTION_ARGS:
            raise ConfigError(f"{where}.distribution: expected one of {list(_DISTRIBUTION_ARGS)}, got {kind!r}")
        names = _DISTRIBUTION_ARGS[kind]
        for key in (k for a in _DISTRIBUTION_ARGS.values() for k in a):
            if key in table and key not in names:
                raise ConfigError(f"{where}.{key}: not an argument of a {kind} distribution; it takes {list(names)}")
        needs = f"a number ({kind} needs {names[0]} and {names[1]})"
        a, b = (finite_number(table.get(k), f"{where}.{k}", needs) for k in names)
        if kind == "uniform" and not b > a:
            raise ConfigError(f"{where}: uniform needs low < high, got low={a:g}, high={b:g}")
        if kind != "uniform" and b <= 0:
            raise ConfigError(f"{where}.{names[1]}: expected a number > 0, got {b:g}")
        if kind == "lognormal" and a <= 0:
            raise ConfigError(f"{where}.median: expected a number > 0, got {a:g}")
        return SweepParameter(path, base, unit, distribution=Distribution(kind, a, b))
    key = grids[0]
    if key == "values":
        values = table["values"]
        if not isinstance(values, list) or not values:
            raise ConfigError(f"{where}.values: expected a non-empty list of numbers, got {values!r}")
        grid = np.array([finite_number(x, f"{where}.values", "numbers") for x in values])
    else:
        grid = _spacing(table[key], f"{where}.{key}", geometric=key == "logspace")
    grid.setflags(write=False)
    return SweepParameter(path, base, unit, grid=grid)


def _grid(p: SweepParameter) -> np.ndarray:
    """The grid of a parameter of a grid or one_at_a_time study (:func:`_sampling` checks it has one)."""
    assert p.grid is not None
    return p.grid


def _distribution(p: SweepParameter) -> Distribution:
    """The distribution of a parameter of a monte_carlo study (:func:`_sampling` checks it has one)."""
    assert p.distribution is not None
    return p.distribution


def _sampling(study: Table, combination: str, params: tuple[SweepParameter, ...]) -> tuple[int, int | None]:
    """``(samples, seed)`` of a monte_carlo study, ``(0, None)`` otherwise; the parameters must fit."""
    if combination != "monte_carlo":
        random = [p.path for p in params if p.grid is None]
        if random:
            raise ConfigError(
                f"[[parameters]]: a {combination} study needs values/linspace/logspace; {random} have distributions"
            )
        for key in ("samples", "seed"):
            if key in study:
                raise ConfigError(f"[study].{key}: only used by combination = 'monte_carlo'")
        return 0, None
    gridded = [p.path for p in params if p.distribution is None]
    if gridded:
        raise ConfigError(
            f"[[parameters]]: a monte_carlo study needs a distribution for every parameter; {gridded} have grids"
        )
    samples, seed = study.raw("samples", None), study.raw("seed", None)
    if isinstance(samples, bool) or not isinstance(samples, int) or samples < 1:
        raise study.fail("samples", "an integer >= 1 for monte_carlo", samples)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise study.fail("seed", "an integer >= 0 for monte_carlo (results must reproduce)", seed)
    return samples, seed


_POINT_LIST_BYTES = 64  # a point as a tuple in the list itertools.product builds, besides its values


def _check_size(combination: str, params: tuple[SweepParameter, ...], samples: int, record: Record) -> None:
    """Refuse a study whose points and store would not fit in memory (:mod:`chatterlab._limits`).

    Per point: its values (twice while the grid is built, plus the list of tuples), and the
    largest dataset of the store, which is created filled in memory (the 500-byte message fields,
    or the widest output).
    """
    sizes = [_grid(p).size for p in params] if combination != "monte_carlo" else []
    if combination == "grid":
        n_points, how = float(np.prod(sizes, dtype=float)), " × ".join(str(n) for n in sizes) + " = "
    elif combination == "one_at_a_time":
        n_points, how = float(sum(sizes)), " + ".join(str(n) for n in sizes) + " = "
    else:
        n_points, how = float(samples), ""
    widest = max([float(np.prod(record.shape(c), dtype=float)) for c in record.columns()] + [1.0])
    per_point = (
        2 * _limits.FLOAT_BYTES * len(params) + _POINT_LIST_BYTES + max(ERROR_BYTES, _limits.FLOAT_BYTES * widest)
    )
    _limits.check(
        f"a {combination} study of {how}{n_points:.6g} points",
        memory_bytes=per_point * n_points,
        steps=n_points,
        step_name="points",
    )


def _canonical_hash(obj) -> str:
    text = json.dumps(obj, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


@dataclass(frozen=True, eq=False)
class Sweep:
    """A parameter study: a base model, the parameters varied over it, and what to record.

    Build it with :meth:`from_toml` (or :meth:`from_dict`).  ``points()`` is the array of every
    point's parameter values, shape (n_points, n_parameters), in a fixed order; point ``i`` is
    the model ``set_path(model_data, {path_j: points()[i, j]})``.

    Parameters
    ----------
    name : str
        Name of the study.
    model : str
        The base model as written: a model file or a built-in name.
    model_data : mapping
        Parsed data of the base model.
    parameters : tuple of SweepParameter
        The varied numbers.
    record : Record
        What to record per point.
    combination : {"grid", "one_at_a_time", "monte_carlo"}
        How the parameters' values combine into points.
    samples : int
        Number of Monte Carlo points.
    seed : int or None
        Seed of the Monte Carlo generator.
    source, model_source : str
        The study file and the model file, for messages.
    builder : str
        ``"file"`` (a model file read by :mod:`chatterlab.io`) or the name of a built-in model.
    """

    name: str
    model: str
    model_data: Mapping
    parameters: tuple[SweepParameter, ...]
    record: Record
    combination: Combination = "grid"
    samples: int = 0
    seed: int | None = None
    source: str = "<dict>"
    model_source: str = "<dict>"
    builder: str = FILE_MODEL

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_toml(cls, path: str | Path) -> Sweep:
        """Read a study file; a relative ``model`` path is taken from the study file's folder.

        Parameters
        ----------
        path : str or Path
            The study file.
        """
        file = Path(path)
        data = read_toml(file, STUDY_FILE)
        return cls.from_dict(data, source=str(file), base_dir=file.parent)

    @classmethod
    def from_dict(cls, data: Mapping, *, source: str = "<dict>", base_dir: str | Path = ".") -> Sweep:
        """A study from its parsed TOML ``data`` (errors name ``source``, the table and the key).

        Parameters
        ----------
        data : mapping
            Parsed study file.
        source : str
            The study file, named in errors.
        base_dir : str or Path
            Folder a relative ``model`` path is taken from.
        """
        try:
            return cls._from_dict(data, source, Path(base_dir))
        except ConfigError as exc:
            message = str(exc)
            raise ConfigError(message if message.startswith(source) else f"{source}: {message}") from None

    @classmethod
    def _from_dict(cls, data: Mapping, source: str, base_dir: Path) -> Sweep:
        extra = sorted(set(data) - {"study", "parameters", "record"})
        if extra:
            raise ConfigError(f"unknown table(s) {extra}; expected [study], [[parameters]], [record]")
        if not isinstance(data.get("study"), Mapping):
            raise ConfigError("[study]: missing table; it needs at least model = 'FILE.toml' or a built-in name")
        study = Table.at_location(
            data["study"], "[study]", ("name", "model", "combination", "samples", "seed"), all_unknown=True
        )
        model_ref = study.raw("model", None)
        if not isinstance(model_ref, str) or not model_ref:
            raise study.fail("model", "a model file path or a built-in name", model_ref)
        model_data, model_source, builder, cuts = _load_base_model(model_ref, base_dir)
        combination = cast(Combination, study.string("combination", choices=_COMBINATIONS, default="grid"))
        tables = data.get("parameters")
        if not isinstance(tables, list) or not tables:
            raise ConfigError("[[parameters]]: expected at least one [[parameters]] table")
        params = tuple(_parameter(t, f"[[parameters]][{i}]", model_data, model_source) for i, t in enumerate(tables))
        paths = [p.path for p in params]
        if len(set(paths)) != len(paths):
            raise ConfigError(f"[[parameters]]: each path may appear once, got {paths}")
        samples, seed = _sampling(study, combination, params)
        record_table = data.get("record", {})
        if not isinstance(record_table, Mapping):
            raise ConfigError("[record]: expected a table")
        record = _record(record_table, cuts)
        _check_size(combination, params, samples, record)
        name = study.raw("name", Path(source).stem)
        if not isinstance(name, str):
            raise study.fail("name", "a string", name)
        return cls(
            name, model_ref, model_data, params, record, combination, samples, seed, source, model_source, builder
        )

    # ------------------------------------------------------------------ points
    @property
    def paths(self) -> tuple[str, ...]:
        return tuple(p.path for p in self.parameters)

    @cached_property
    def _point_array(self) -> np.ndarray:
        if self.combination == "grid":
            pts = np.array(list(itertools.product(*(_grid(p) for p in self.parameters))), dtype=float)
        elif self.combination == "one_at_a_time":
            base = np.array([p.base for p in self.parameters])
            rows = []
            for j, p in enumerate(self.parameters):
                for value in _grid(p):
                    row = base.copy()
                    row[j] = value
                    rows.append(row)
            pts = np.array(rows)
        else:
            streams = np.random.SeedSequence(self.seed).spawn(len(self.parameters))
            pts = np.column_stack(
                [
                    _distribution(p).sample(np.random.default_rng(s), self.samples)
                    for p, s in zip(self.parameters, streams)
                ]
            )
        pts = pts.reshape(-1, len(self.parameters))
        pts.setflags(write=False)
        return pts

    def points(self) -> np.ndarray:
        """Parameter values of every point, shape (n_points, n_parameters), read-only."""
        return self._point_array

    @property
    def n_points(self) -> int:
        return self._point_array.shape[0]

    def model_data_at(self, values) -> dict:
        """The model data of a point: a copy of ``model_data`` with the parameters set to ``values``.

        Parameters
        ----------
        values : sequence of float
            One value per parameter, in the order of ``parameters`` (each in its own unit).
        """
        return set_path(self.model_data, dict(zip(self.paths, (float(x) for x in values))))

    # ------------------------------------------------------------------ identity
    def to_dict(self) -> dict:
        """The study definition (without the model data), JSON-ready."""
        return {
            "name": self.name,
            "model": self.model,
            "combination": self.combination,
            "samples": self.samples,
            "seed": self.seed,
            "parameters": [p.to_dict() for p in self.parameters],
            "record": self.record.to_dict(),
            "units": self.record.units(),
        }

    @cached_property
    def model_hash(self) -> str:
        """SHA-256 of the base model's parsed TOML (canonical JSON)."""
        return _canonical_hash(self.model_data)

    @cached_property
    def study_hash(self) -> str:
        """SHA-256 of what determines the results: the definition (not its name) and the model."""
        definition = self.to_dict()
        definition.pop("name")
        return _canonical_hash({"definition": definition, "model": self.model_hash})


def _record(table: Mapping, model_cut_names: tuple[str, ...]) -> Record:
    keys = ("outputs", "speed_rpm", "n_modes", "with_drive", "cuts", "method", "harmonics")
    Table.at_location(table, "[record]", keys, all_unknown=True)
    speed = table.get("speed_rpm")
    if speed is not None:
        speed = _spacing(speed, "[record].speed_rpm", geometric=False)
    outputs = table.get("outputs", ["b_lim_min", "chatter_freq_hz"])
    if not isinstance(outputs, list):
        raise ConfigError(f"[record].outputs: expected a list of names from {list(OUTPUT_UNITS)}, got {outputs!r}")
    cuts = table.get("cuts", list(model_cut_names))
    if not isinstance(cuts, list) or any(c not in model_cut_names for c in cuts):
        raise ConfigError(f"[record].cuts: expected a list of the model's cuts {list(model_cut_names)}, got {cuts!r}")
    if any(o in LOBE_OUTPUTS for o in outputs) and not cuts:
        raise ConfigError("[record].outputs: lobe outputs need a cut, and the model has none (add a [cut] table)")
    try:
        return Record(
            tuple(outputs),
            speed,
            table.get("n_modes", 3),
            table.get("with_drive", True),
            tuple(cuts),
            table.get("method", "spectral"),
            table.get("harmonics", 2),
        )
    except ModelError as exc:  # the speed grid, checked by chatterlab._validation
        raise ConfigError(f"[record]: {exc}") from None


def _load_base_model(ref: str, base_dir: Path) -> tuple[dict, str, str, tuple[str, ...]]:
    """The base model's parsed TOML, a name for messages, its builder and the names of its cuts.

    A reference ending in ``.toml`` is a model file relative to the study's folder, read by
    :func:`chatterlab.io.load_model`; anything else names a built-in model of
    :mod:`chatterlab.models` (a function returning the model, called again with ``data=`` for
    each point).  Building the base model here checks it before any point runs.
    """
    if ref.endswith(".toml"):
        file = Path(ref) if Path(ref).is_absolute() else base_dir / ref
        if not file.is_file():
            raise ConfigError(f"[study].model: model file {str(file)!r} does not exist")
        from chatterlab.io import load_model

        model = load_model(file)
        return dict(model.data), str(file), FILE_MODEL, tuple(model_cuts(model))
    from chatterlab.models import built_in

    model = built_in(ref, what="[study].model")
    data = dict(model.data)
    model = build_model(data, builder=ref)  # the data alone must rebuild the model
    return data, f"built-in {ref!r}", ref, tuple(model_cuts(model))
