"""Parameter studies: sweeps and uncertainty over a model's TOML, on local processes or a Dask cluster.

``Sweep.from_toml(path)`` reads a study; ``run_sweep(sweep, out_dir)`` evaluates it into a
resumable HDF5 store; ``read_store(out_dir)`` reads the results back; the figures of
:mod:`chatterlab.studies.figures` draw sensitivity, tornado and stability-probability plots.
"""

from chatterlab.paths import get_path, parse_path, set_path
from chatterlab.studies.definition import Distribution, Sweep, SweepParameter
from chatterlab.studies.evaluate import OUTPUT_UNITS, Record, evaluate_model
from chatterlab.studies.execute import RunSummary, pin_blas_threads, run_sweep
from chatterlab.studies.store import PointResult, SweepResults, read_store

__all__ = [
    "OUTPUT_UNITS",
    "Distribution",
    "PointResult",
    "Record",
    "RunSummary",
    "Sweep",
    "SweepParameter",
    "SweepResults",
    "evaluate_model",
    "get_path",
    "parse_path",
    "pin_blas_threads",
    "read_store",
    "run_sweep",
    "set_path",
]
