"""chatterlab — regenerative chatter of machine tools before the cut.

Layers (lower never imports higher, checked by ``tests/test_imports.py``): ``dynamics`` → ``fe`` →
``mechanics``/``drive``/``process`` → ``simulation``/``machine`` → ``why`` → ``identification``/``io`` →
``models`` → ``studies``/``report`` → ``cli``/``web``.

``machine`` holds the one machine type (``Machine``) and the registry of model-file formats, which
``models`` fills (``"cross-slide"``) and ``io.load_model`` dispatches through.  Below every layer:
``errors``, ``paths``, ``units`` and the package's private shared modules (``_config``, the one
TOML table checker; ``_files``, ``_reading``, ``_limits``, ``_validation``), which any part may import.
"""

__version__ = "0.1.0"

# The main entry points, imported on first use (PEP 562) so that ``import chatterlab`` stays cheap:
# no numpy/scipy/matplotlib until a name is asked for.  Name → the public module that defines it.
# (``chatterlab.why.why`` is not among them: ``chatterlab.why`` is its package, which an import binds.)
_EXPORTS = {
    "read_frf": "chatterlab.io",
    "write_frf": "chatterlab.io",
    "load_model": "chatterlab.io",
    "lobes": "chatterlab.process",
    "OrthogonalCut": "chatterlab.process",
    "LobeDiagram": "chatterlab.process",
    "modes": "chatterlab.dynamics",
    "frf": "chatterlab.dynamics",
    "Structure": "chatterlab.dynamics",
    "FRF": "chatterlab.dynamics",
    "simulate": "chatterlab.simulation",
    "simulate_chatter": "chatterlab.simulation",
    "fit_modes": "chatterlab.identification",
    "estimate_frf": "chatterlab.identification",
}

__all__ = [  # the keys of _EXPORTS, written out for linters and type checkers
    "__version__",
    "read_frf",
    "write_frf",
    "load_model",
    "lobes",
    "OrthogonalCut",
    "LobeDiagram",
    "modes",
    "frf",
    "Structure",
    "FRF",
    "simulate",
    "simulate_chatter",
    "fit_modes",
    "estimate_frf",
]

# The same names for type checkers and editors; ``typing.TYPE_CHECKING`` would import typing (~20 ms).
TYPE_CHECKING = False
if TYPE_CHECKING:
    from chatterlab.dynamics import FRF, Structure
    from chatterlab.dynamics.frf import frf
    from chatterlab.dynamics.modes import modes
    from chatterlab.identification import estimate_frf, fit_modes
    from chatterlab.io import load_model, read_frf, write_frf
    from chatterlab.process import LobeDiagram, OrthogonalCut
    from chatterlab.process.lobes import lobes
    from chatterlab.simulation import simulate_chatter
    from chatterlab.simulation.simulate import simulate


def __getattr__(name: str):
    """Import an entry point of :data:`__all__` from its module on first access (PEP 562)."""
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'chatterlab' has no attribute {name!r}")
    import importlib

    value = getattr(importlib.import_module(module), name)
    globals()[name] = value  # cached: the next access does not come here
    return value


def __dir__() -> list[str]:
    """The module's names and the entry points not yet imported."""
    return sorted({*globals(), *_EXPORTS})
