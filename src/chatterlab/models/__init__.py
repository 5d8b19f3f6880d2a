"""Built-in machines: the paper's cross slide (model file ``data/cross_slide.toml`` and its builder).

Every built-in machine is named in :data:`BUILT_IN`: that name stands for a model file wherever one
is taken (``--model cross_slide`` on the command line, ``model = "cross_slide"`` in a study file).
Its builder returns the model and, called again as ``builder(data=...)``, rebuilds it from edited data.
Importing this package registers the model-file format ``"cross-slide"`` with :mod:`chatterlab.machine`.
The cross slide's calibration (:mod:`chatterlab.models.calibration`) and the paper's analyses on it
(:mod:`chatterlab.models.paper`: ``paper_results``, Table V, the δ and stroke studies) are submodules
that this package does not import, so loading a model stays light.
"""

from chatterlab.errors import ConfigError
from chatterlab.machine import register_format
from chatterlab.models.cross_slide import (
    CrossSlide,
    build_assembly,
    build_structure,
    cross_slide,
    load_data,
    machine_model,
)

__all__ = ["BUILT_IN", "CrossSlide", "build_assembly", "build_structure", "built_in", "cross_slide", "load_data"]

BUILT_IN = {"cross_slide": cross_slide}

register_format("cross-slide", machine_model)  # `[model] format = "cross-slide"` in any model file


def built_in(name: str, *, what: str = "model"):
    """The built-in model ``name`` (a key of :data:`BUILT_IN`); ``what`` names the option in the error.

    Parameters
    ----------
    name : str
        Name of the built-in model, e.g. ``"cross_slide"``.
    what : str
        The option or key named in the error.
    """
    try:
        builder = BUILT_IN[name]
    except KeyError:
        raise ConfigError(
            f"{what}: {name!r} is neither a .toml file nor a built-in model; built-ins are {sorted(BUILT_IN)}"
        ) from None
    return builder()
