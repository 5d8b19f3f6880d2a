"""A module imported at the first use of one of its names, not when the module naming it is imported.

``linalg = lazy_module("scipy.linalg")`` at the top of a module stands for ``from scipy import
linalg``: the import (scipy.linalg ~0.1 s of CPU, most of it scipy's array-API layer) is paid by
the first ``linalg.eig`` call, so that a process whose work never calls it never pays — a study
worker evaluating points of a modal model (issue 17: its start-up is on the critical path of every
parallel run).  Each attribute read looks the name up on the real module, so a test that patches
``scipy.linalg.eig`` is seen, and so is one that patches the lazy module's own attribute.
"""

from __future__ import annotations

import importlib
import types

__all__ = ["lazy_module"]


class _LazyModule(types.ModuleType):
    """Stands for the module ``__name__``; imports it at the first attribute read it cannot answer."""

    def __getattr__(self, name: str):
        target = self.__dict__.get("_lazy_target")
        if target is None:
            target = importlib.import_module(self.__name__)
            self.__dict__["_lazy_target"] = target
        return getattr(target, name)

    def __repr__(self) -> str:
        state = "imported" if "_lazy_target" in self.__dict__ else "not imported yet"
        return f"<lazy module {self.__name__!r} ({state})>"


def lazy_module(name: str) -> types.ModuleType:
    """The module ``name`` (dotted), imported when one of its attributes is first read.

    Parameters
    ----------
    name : str
        Absolute module name, e.g. ``"scipy.linalg"``.
    """
    return _LazyModule(name)
