"""The results store of a study: one HDF5 file, written point by point, resumable.

Layout of ``study.h5`` (h5py, imported lazily; the ``store`` extra)::

    attrs      format, study_hash, model_hash, study (JSON definition), model (JSON model data), source
    parameters (n_points, n_parameters) float   every planned point, written at creation
    status     (n_points,) int8                 0 pending, 1 finished, 2 failed — the truth
    error      (n_points,) str                  message of a failed point
    seconds    (n_points,) float                evaluation time of the point, s
    outputs/NAME (n_points, *shape) float       NaN until finished; attrs["unit"]
    speed_rpm  (n_speed,) float                 speeds of ``outputs/envelope`` (if recorded)

Crash safety: a point's outputs are written before its status, and the file is flushed after
each batch; only finished points (status ≠ 0) count, so a study killed at any moment resumes
with exactly the unfinished points, and a point is never stored twice (its row is its index).
The file is written in HDF5's single-writer/multiple-reader mode (``libver="latest"``), whose
ordered metadata flushes keep the file readable if the writer dies; only the main process of
a study writes.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from chatterlab.errors import ConfigError, DataFormatError

__all__ = ["PENDING", "FINISHED", "FAILED", "PointResult", "SweepStore", "SweepResults", "read_store", "STORE_NAME"]

STORE_NAME = "study.h5"
FORMAT = "chatterlab-sweep/1"
PENDING, FINISHED, FAILED = 0, 1, 2


@dataclass(frozen=True, eq=False)
class PointResult:
    """The outcome of one point: its index, its outputs (or the error message) and its cost, s."""

    index: int
    outputs: Mapping[str, np.ndarray] = field(default_factory=dict)
    error: str = ""
    seconds: float = 0.0


def _h5py():
    try:
        import h5py
    except ImportError:  # pragma: no cover - h5py is in the test environment
        raise ConfigError("the study store needs h5py: pip install 'chatterlab[store]'") from None
    return h5py


class SweepStore:
    """Open (or create) the store of ``sweep`` at ``path`` for writing; use as a context manager.

    Opening an existing store of another study (different ``study_hash``) raises ConfigError.
    """

    def __init__(self, path: str | os.PathLike, sweep) -> None:
        h5py = _h5py()
        self.path = Path(path)
        if self.path.exists():
            self._file = h5py.File(self.path, "r+", libver="latest")
            found = self._file.attrs.get("study_hash", "")
            if found != sweep.study_hash:
                self._file.close()
                raise ConfigError(
                    f"{self.path}: holds another study (hash {str(found)[:12]}…, this one {sweep.study_hash[:12]}…); "
                    "choose another --out folder or delete the file"
                )
        else:
            self._file = h5py.File(self.path, "w", libver="latest")
            self._create(sweep)
        self._file.swmr_mode = True
        self._outputs = {name: self._file["outputs"][name] for name in self._file["outputs"]}

    def _create(self, sweep) -> None:
        h5py = _h5py()
        f, n = self._file, sweep.n_points
        f.attrs["format"] = FORMAT
        f.attrs["study_hash"] = sweep.study_hash
        f.attrs["model_hash"] = sweep.model_hash
        f.attrs["study"] = json.dumps(sweep.to_dict())
        f.attrs["model"] = json.dumps(sweep.model_data, default=str)
        f.attrs["source"] = sweep.source
        params = f.create_dataset("parameters", data=np.asarray(sweep.points(), dtype=float))
        params.attrs["paths"] = json.dumps(list(sweep.paths))
        params.attrs["units"] = json.dumps([p.unit for p in sweep.parameters])
        f.create_dataset("status", shape=(n,), dtype=np.int8, fillvalue=PENDING)
        f.create_dataset("error", shape=(n,), dtype=h5py.string_dtype())
        f.create_dataset("seconds", shape=(n,), dtype=float, fillvalue=np.nan)
        group = f.create_group("outputs")
        for name, unit in sweep.to_dict()["units"].items():
            ds = group.create_dataset(name, shape=(n, *sweep.record.shape(name)), dtype=float, fillvalue=np.nan)
            ds.attrs["unit"] = unit
        if sweep.record.speed_rpm is not None:
            f.create_dataset("speed_rpm", data=sweep.record.speed_rpm)
        f.flush()

    def status(self) -> np.ndarray:
        """Status of every point, shape (n_points,): PENDING, FINISHED or FAILED."""
        return self._file["status"][:]

    def pending(self) -> np.ndarray:
        """Indices of the points not yet finished (nor failed), ascending."""
        return np.flatnonzero(self.status() == PENDING)

    def write(self, results: Sequence[PointResult]) -> None:
        """Store finished points (outputs first, status last) and flush the file."""
        results = sorted(results, key=lambda r: r.index)
        if not results:
            return
        index = np.array([r.index for r in results])
        if np.any(np.diff(index) == 0):
            raise DataFormatError(f"{self.path}: a batch holds point {int(index[np.argmax(np.diff(index) == 0)])} twice")
        failed = np.array([bool(r.error) for r in results])
        for name, ds in self._outputs.items():
            rows = np.full((len(results), *ds.shape[1:]), np.nan)
            for k, r in enumerate(results):
                if not r.error:
                    rows[k] = r.outputs[name]
            ds[index] = rows
        if np.any(failed):
            self._file["error"][index[failed]] = [r.error for r in results if r.error]
        self._file["seconds"][index] = [r.seconds for r in results]
        self._file["status"][index] = np.where(failed, FAILED, FINISHED).astype(np.int8)
        self._file.flush()

    def close(self) -> None:
        if self._file.id.valid:
            self._file.close()

    def __enter__(self) -> "SweepStore":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


@dataclass(frozen=True, eq=False)
class SweepResults:
    """A study's store read back (finished and failed points alike).

    Attributes
    ----------
    study : dict
        The definition (``Sweep.to_dict()``): name, combination, parameters with base values, record.
    parameters : ndarray, shape (n_points, n_parameters)
    paths, parameter_units : tuple of str
    outputs : dict of str to ndarray (n_points, *shape)
    output_units : dict of str to str
    status : ndarray (n_points,) int8, errors : ndarray (n_points,) of str, seconds : ndarray
    speed_rpm : ndarray (n_speed,) or None
    study_hash, model_hash : str
    """

    study: dict
    parameters: np.ndarray
    paths: tuple[str, ...]
    parameter_units: tuple[str, ...]
    outputs: dict
    output_units: dict
    status: np.ndarray
    errors: np.ndarray
    seconds: np.ndarray
    speed_rpm: np.ndarray | None
    study_hash: str
    model_hash: str

    @property
    def finished(self) -> np.ndarray:
        """Mask of the points evaluated without error, shape (n_points,)."""
        return self.status == FINISHED

    @property
    def base(self) -> np.ndarray:
        """Base-model value of each parameter, shape (n_parameters,)."""
        return np.array([p["base"] for p in self.study["parameters"]])

    def to_dict(self) -> dict:
        """Summary: counts per status and the range of each recorded output (JSON-ready)."""
        summary = {
            "name": self.study["name"],
            "combination": self.study["combination"],
            "n_points": int(self.status.size),
            "n_finished": int(np.sum(self.status == FINISHED)),
            "n_failed": int(np.sum(self.status == FAILED)),
            "n_pending": int(np.sum(self.status == PENDING)),
            "study_hash": self.study_hash,
            "model_hash": self.model_hash,
            "outputs": {},
        }
        for name, values in self.outputs.items():
            ok = values[self.finished]
            finite = ok[np.isfinite(ok)]
            summary["outputs"][name] = {
                "unit": self.output_units[name],
                "min": float(finite.min()) if finite.size else None,
                "max": float(finite.max()) if finite.size else None,
            }
        return summary


def read_store(path: str | os.PathLike) -> SweepResults:
    """Read a store (a ``study.h5`` file or the folder holding it) into memory."""
    h5py = _h5py()
    file = Path(path)
    if file.is_dir():
        file = file / STORE_NAME
    if not file.is_file():
        raise ConfigError(f"{file}: no study store here (run `chatterlab sweep STUDY.toml --out DIR` first)")
    with h5py.File(file, "r", libver="latest", swmr=True) as f:
        if f.attrs.get("format") != FORMAT:
            raise DataFormatError(f"{file}: not a chatterlab study store (format {f.attrs.get('format')!r}, expected {FORMAT!r})")
        outputs = {name: ds[:] for name, ds in f["outputs"].items()}
        units = {name: str(ds.attrs["unit"]) for name, ds in f["outputs"].items()}
        return SweepResults(
            study=json.loads(f.attrs["study"]),
            parameters=f["parameters"][:],
            paths=tuple(json.loads(f["parameters"].attrs["paths"])),
            parameter_units=tuple(json.loads(f["parameters"].attrs["units"])),
            outputs=outputs,
            output_units=units,
            status=f["status"][:],
            errors=f["error"].asstr()[:],
            seconds=f["seconds"][:],
            speed_rpm=f["speed_rpm"][:] if "speed_rpm" in f else None,
            study_hash=str(f.attrs["study_hash"]),
            model_hash=str(f.attrs["model_hash"]),
        )
