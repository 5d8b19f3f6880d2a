"""Error hierarchy of chatterlab.

Every error is a ``ValueError`` so that callers can catch bad input generically.  Messages name
the argument, field, file or line at fault and the value that was expected.

Which class — one rule (docs/conventions.md, "Errors"), by where the bad value came from:

* :class:`ModelError` — the computing packages (``dynamics``, ``fe``, ``mechanics``, ``drive``,
  ``process``, ``simulation``, ``identification``): a bad argument of a function or of a model or
  option dataclass (``fit_modes(n_modes=0)``, ``StabilizationCriteria(n_stable=0)``,
  ``lobes(speed_rpm=[-1])``), or a physically inconsistent model (a matrix not symmetric, a
  negative mass, an unstable machine).  The message starts with the argument's name.
* :class:`DataFormatError` — the content of a data file (FRF, matrices, results): file and line.
* :class:`ConfigError` — what a user wrote, as the packages that read it (``io``, ``models``,
  ``studies``, ``cli`` and the shared TOML, unit, path and output helpers) see it: a model or study
  file, an option of a reader or of a study (``read_frf(form=...)``, ``run_sweep(batch_size=...)``),
  a command-line flag, an output path, a parameter path into a model file's data; and a run refused
  by the size limits (:mod:`chatterlab._limits`).  A reader that calls a computing package
  re-raises its ``ModelError`` as a ``ConfigError`` naming the file, table and key.
"""

from __future__ import annotations

__all__ = ["ChatterlabError", "ModelError", "DataFormatError", "ConfigError"]


class ChatterlabError(ValueError):
    """Base class of all chatterlab input errors."""


class ModelError(ChatterlabError):
    """A bad value given to the Python API: an argument of a function, or an inconsistent physical model."""


class DataFormatError(ChatterlabError):
    """A data file (FRF, matrices, results) cannot be read: it names the file and the line."""


class ConfigError(ChatterlabError):
    """A model or study file (TOML), a study's settings or a command-line option holds an invalid value."""
