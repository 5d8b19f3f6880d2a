"""Error hierarchy of chatterlab.

Every error is a ``ValueError`` so that callers can catch bad input generically.  Messages name
the argument, field, file or line at fault and the value that was expected.
"""

from __future__ import annotations

__all__ = ["ChatterlabError", "ModelError", "DataFormatError", "ConfigError"]


class ChatterlabError(ValueError):
    """Base class of all chatterlab input errors."""


class ModelError(ChatterlabError):
    """A physical model is inconsistent: a matrix is not symmetric, a mass is negative, a body unknown."""


class DataFormatError(ChatterlabError):
    """A data file (FRF, matrices, results) cannot be read: it names the file and the line."""


class ConfigError(ChatterlabError):
    """A model or study file (TOML) or a command-line option holds an invalid value."""
