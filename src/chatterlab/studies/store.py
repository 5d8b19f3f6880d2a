"""The results store of a study: one HDF5 file, written point by point, resumable.

Layout of ``study.h5`` (h5py, imported lazily; the ``store`` extra)::

    attrs      format, study_hash, model_hash, study (JSON definition), model (JSON model data), source
    parameters (n_points, n_parameters) float   every planned point, written at creation
    status     (n_points,) int8                 0 pending, 1 finished, 2 failed — the truth
    error      (n_points,) bytes (UTF-8, ≤ 500) message of a failed point
    warning    (n_points,) bytes (UTF-8, ≤ 500) first warning of the point's evaluation, if any
    seconds    (n_points,) float                evaluation time of the point, s
    outputs/NAME (n_points, *shape) float       NaN until finished; attrs["unit"]
    speed_rpm  (n_speed,) float                 speeds of ``outputs/envelope`` (if recorded)

Crash safety: the file is created complete — every dataset contiguous, fixed-size and filled
(NaN, 0, empty messages) — in a temporary file renamed into place, so afterwards a run only
overwrites raw data in place and never changes HDF5 metadata; a process killed at any moment
leaves a readable file.  A point's outputs are written before its status and the file is
flushed after each batch; only finished points (status ≠ 0) count, so a killed study resumes
with exactly the unfinished points, and a point is never stored twice (its row is its index).
Only the main process of a study writes.  (HDF5's SWMR mode is not used: a writer that dies
leaves SWMR's consistency flags set, and the file cannot be reopened for writing without
``h5clear``.)
"""

from __future__ import annotations

import errno
import json
import os
import re
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from chatterlab.errors import ChatterlabError, ConfigError, DataFormatError

__all__ = ["PENDING", "FINISHED", "FAILED", "PointResult", "SweepStore", "SweepResults", "read_store", "STORE_NAME"]

STORE_NAME = "study.h5"
FORMAT = "chatterlab-sweep/2"  # /2: per-point warnings
PENDING, FINISHED, FAILED = 0, 1, 2
ERROR_BYTES = 500  # longest stored error message, bytes of UTF-8


def _message_bytes(message: str) -> bytes:
    """``message`` as UTF-8 cut to ERROR_BYTES without splitting a character."""
    return message.encode("utf-8")[:ERROR_BYTES].decode("utf-8", errors="ignore").encode("utf-8")


@dataclass(frozen=True, eq=False)
class PointResult:
    """The outcome of one point.

    Parameters
    ----------
    index : int
        Index of the point in ``Sweep.points()``.
    outputs : mapping of str to ndarray
        Recorded columns (empty for a failed point), shapes :meth:`Record.shape`.
    error : str
        The error message of a failed point.
    seconds : float
        Evaluation time, s.
    warning : str
        The first warning its evaluation raised (with the number of warnings).
    """

    index: int
    outputs: Mapping[str, np.ndarray] = field(default_factory=dict)
    error: str = ""
    seconds: float = 0.0
    warning: str = ""


def _h5py():
    try:
        import h5py
    except ImportError:  # pragma: no cover - h5py is in the test environment
        raise ConfigError("the study store needs h5py: pip install 'chatterlab[store]'") from None
    return h5py


def _create(f, sweep) -> None:
    """Every dataset of the store, contiguous and filled (see the module docstring)."""
    n = sweep.n_points
    f.attrs["format"] = FORMAT
    f.attrs["study_hash"] = sweep.study_hash
    f.attrs["model_hash"] = sweep.model_hash
    f.attrs["study"] = json.dumps(sweep.to_dict())
    f.attrs["model"] = json.dumps(sweep.model_data, default=str)
    f.attrs["source"] = sweep.source
    params = f.create_dataset("parameters", data=np.asarray(sweep.points(), dtype=float))
    params.attrs["paths"] = json.dumps(list(sweep.paths))
    params.attrs["units"] = json.dumps([p.unit for p in sweep.parameters])
    f.create_dataset("status", data=np.full(n, PENDING, dtype=np.int8))
    f.create_dataset("error", data=np.zeros(n, dtype=f"S{ERROR_BYTES}"))
    f.create_dataset("warning", data=np.zeros(n, dtype=f"S{ERROR_BYTES}"))
    f.create_dataset("seconds", data=np.full(n, np.nan))
    group = f.create_group("outputs")
    for name, unit in sweep.record.units().items():
        ds = group.create_dataset(name, data=np.full((n, *sweep.record.shape(name)), np.nan))
        ds.attrs["unit"] = unit
    if sweep.record.speed_rpm is not None:
        f.create_dataset("speed_rpm", data=sweep.record.speed_rpm)


def _open(h5py, path: Path, mode: str):
    """``h5py.File(path, mode)``, with HDF5's file-lock failures as one line naming the store."""
    try:
        return h5py.File(path, mode)
    except OSError as exc:
        if exc.errno in (errno.EAGAIN, errno.EWOULDBLOCK):
            raise ConfigError(
                f"{path}: another process holds this study store open (HDF5 file lock); wait until its "
                "sweep ends, or choose another --out folder"
            ) from None
        if re.search(r"\block", str(exc)):  # "unable to lock file", not a truncated file's "sblock"
            raise ConfigError(
                f"{path}: cannot lock the study store ({exc.strerror or exc}); on a file system without "
                "file locks set HDF5_USE_FILE_LOCKING=FALSE, and run one sweep per store at a time"
            ) from None
        raise


@contextmanager
def _reading(file: Path) -> Iterator[None]:
    """Whatever the HDF5 layer raises while ``file`` is opened and read as a store, as one
    DataFormatError line naming the file and what was expected.

    h5py's messages name no file: not HDF5 at all or truncated (OSError), a dataset or attribute
    missing (KeyError), a stored JSON text cut short (ValueError).  Our own errors (the file lock,
    a wrong format) pass through.
    """
    try:
        yield
    except ChatterlabError:
        raise
    except (OSError, KeyError, ValueError) as exc:
        reason = str(exc.args[0] if isinstance(exc, KeyError) and exc.args else exc).splitlines()
        raise DataFormatError(
            f"{file}: not a readable chatterlab study store (expected an HDF5 file of format {FORMAT!r}"
            f"{'; ' + reason[0] if reason else ''})"
        ) from None


def _check_format(f, file: Path) -> None:
    found = f.attrs.get("format")
    if found != FORMAT:
        raise DataFormatError(f"{file}: not a chatterlab study store (format {found!r}, expected {FORMAT!r})")


class SweepStore:
    """Open (or create) the store of ``sweep`` at ``path`` for writing; use as a context manager.

    Opening an existing store of another study (different ``study_hash``) raises ConfigError.
    """

    def __init__(self, path: str | os.PathLike, sweep) -> None:
        h5py = _h5py()
        self.path = Path(path)
        if not self.path.exists():
            tmp = self.path.with_name(f".{self.path.name}.creating")
            with _open(h5py, tmp, "w") as f:
                _create(f, sweep)
            os.replace(tmp, self.path)
        with _reading(self.path):
            self._file = _open(h5py, self.path, "r+")
            try:
                _check_format(self._file, self.path)
                found = self._file.attrs.get("study_hash", "")
                if found != sweep.study_hash:
                    raise ConfigError(
                        f"{self.path}: holds another study (hash {str(found)[:12]}…, this one "
                        f"{sweep.study_hash[:12]}…); choose another --out folder or delete the file"
                    )
                self._outputs = {name: self._file["outputs"][name] for name in self._file["outputs"]}
                self._file["status"][:]  # a resumed run starts from it: readable, or refused here
            except BaseException:
                self._file.close()
                raise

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
            raise DataFormatError(
                f"{self.path}: a batch holds point {int(index[np.argmax(np.diff(index) == 0)])} twice"
            )
        failed = np.array([bool(r.error) for r in results])
        # A batch is usually a run of consecutive points: a slice is much faster than a point list.
        consecutive = index[-1] - index[0] + 1 == index.size
        rows_at = slice(int(index[0]), int(index[-1]) + 1) if consecutive else index
        for name, ds in self._outputs.items():
            rows = np.full((len(results), *ds.shape[1:]), np.nan)
            for k, r in enumerate(results):
                if not r.error:
                    rows[k] = r.outputs[name]
            ds[rows_at] = rows
        for name in ("error", "warning"):
            texts = [getattr(r, name) for r in results]
            if any(texts):
                self._file[name][rows_at] = np.array([_message_bytes(t) for t in texts], dtype=f"S{ERROR_BYTES}")
        self._file["seconds"][rows_at] = np.array([r.seconds for r in results])
        self._file["status"][rows_at] = np.where(failed, FAILED, FINISHED).astype(np.int8)
        self._file.flush()

    def close(self) -> None:
        if self._file.id.valid:
            self._file.close()

    def __enter__(self) -> SweepStore:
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
        Parameter values of every point, in the units of ``parameter_units``.
    paths, parameter_units : tuple of str
        Model-file path and unit of each parameter.
    outputs : dict of str to ndarray (n_points, *shape)
        Recorded columns, in the units of ``output_units`` (NaN where a point has none).
    output_units : dict of str to str
    status : ndarray of int, shape (n_points,)
        0 pending, 1 finished, 2 failed.
    errors, warnings : ndarray of str, shape (n_points,)
        A failed point's error message; the first warning of a point.
    seconds : ndarray, shape (n_points,)
        Evaluation time of each point, s.
    speed_rpm : ndarray (n_speed,) or None
        Speed grid of the ``envelope`` column, rpm.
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
    warnings: np.ndarray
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
            "n_with_warnings": int(np.sum(self.warnings != "")),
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
    """Read a store (a ``study.h5`` file or the folder holding it) into memory.

    Parameters
    ----------
    path : str or os.PathLike
        A ``study.h5`` file or the folder holding it.
    """
    h5py = _h5py()
    file = Path(path)
    if file.is_dir():
        file = file / STORE_NAME
    if not file.is_file():
        raise ConfigError(f"{file}: no study store here (run `chatterlab sweep STUDY.toml --out DIR` first)")
    # No file lock: a running study holds the file open for writing; what is read is the state
    # of its last flush (the metadata never changes after creation).
    with _reading(file), h5py.File(file, "r", locking=False) as f:
        _check_format(f, file)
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
            errors=np.array([e.decode("utf-8") for e in f["error"][:]], dtype=object),
            warnings=np.array([w.decode("utf-8") for w in f["warning"][:]], dtype=object),
            seconds=f["seconds"][:],
            speed_rpm=f["speed_rpm"][:] if "speed_rpm" in f else None,
            study_hash=str(f.attrs["study_hash"]),
            model_hash=str(f.attrs["model_hash"]),
        )
